"""The units a page names: model units, or the real units of a result that has them.

A page converts its result once (:func:`foldopt.result.in_physical_units`) and
hands a :class:`PageUnits` down to every figure and table, which then only name
the unit: lengths (``s``, positions, ``v0``, widths) in the spec's length unit,
torsion and curvatures per length unit, energies in J (shown in mJ, µJ, ... as
reads best, as ``foldopt info`` prints them) and the ruling energy density
``e_R`` in J per length unit (shown likewise, e.g. µJ/mm). Angles stay in degrees
or radians, ``Upsilon`` and ``K`` are ratios. A nondimensional result gets
:data:`MODEL`, which names no unit: its page reads as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foldopt.conventions import SIDES
from foldopt.result import Result, length_unit, pattern_creases
from foldopt.units import energy_unit

#: The dimension of each quantity a page shows that has one (``PageUnits.unit``).
LENGTH, PER_LENGTH, ENERGY, DENSITY = "length", "per_length", "energy", "density"

#: The dimension of each colour field of :data:`foldopt.report.scene.COLOR_FIELDS`.
COLOR_FIELD_DIMENSIONS = {"kappa": PER_LENGTH, "ruling_energy": DENSITY}


@dataclass(frozen=True)
class PageUnits:
    """What the numbers of a page are in.

    ``length`` is the length unit of the result's arrays (None: model units, and
    every label is as for a nondimensional result); ``energy`` and ``density`` are
    ``(joules per shown unit, its name)`` for whole energies and for the ruling
    energy density (joules per length unit per shown unit, e.g. ``(1e-6, "µJ/mm")``).
    """

    length: str | None = None
    energy: tuple[float, str] = (1.0, "")
    density: tuple[float, str] = (1.0, "")

    @classmethod
    def of(cls, result: Result) -> PageUnits:
        """The units of ``result`` as :func:`~foldopt.result.in_physical_units` gives it:
        the energy prefix of the larger total (solution or baseline, as ``foldopt info``
        picks it), the density prefix of the largest ruling energy of any crease."""
        unit = length_unit(result)
        if unit is None:
            return MODEL
        total = max(result.energy.total, result.baseline_energy.total)
        peak = max(float(np.max(getattr(c, which).side(name).ruling_energy, initial=0.0))
                   for c in pattern_creases(result) for which in ("solution", "baseline")
                   for name in SIDES)
        factor, name = energy_unit(peak) if peak > 0 else (1.0, "J")
        return cls(unit, energy_unit(total), (factor, f"{name}/{unit}"))

    @property
    def physical(self) -> bool:
        return self.length is not None

    def unit(self, dimension: str) -> str:
        """The unit of a quantity of ``dimension`` (:data:`LENGTH`, ...): ``"mm"``,
        ``"1/mm"``, ``"mJ"``, ``"µJ/mm"``; ``""`` in model units."""
        if self.length is None:
            return ""
        return {LENGTH: self.length, PER_LENGTH: f"1/{self.length}",
                ENERGY: self.energy[1], DENSITY: self.density[1]}[dimension]

    def suffix(self, dimension: str) -> str:
        """A label's unit: ``" (mm)"``, nothing in model units."""
        unit = self.unit(dimension)
        return f" ({unit})" if unit else ""

    def after(self, dimension: str) -> str:
        """A unit after a number: ``" mm"``, nothing in model units."""
        unit = self.unit(dimension)
        return f" {unit}" if unit else ""

    def shown(self, dimension: str, values):
        """Values of ``dimension`` in the unit :meth:`unit` names: energies and densities
        divided by their prefix, lengths as they are (already in the unit)."""
        factor = {ENERGY: self.energy[0], DENSITY: self.density[0]}.get(dimension, 1.0)
        return values if factor == 1.0 else np.asarray(values, dtype=float) / factor

    def color_title(self, field: str, title: str) -> str:
        """A colour field's title with its unit (``title`` from ``COLOR_FIELDS``)."""
        dimension = COLOR_FIELD_DIMENSIONS.get(field)
        return title + (self.suffix(dimension) if dimension else "")


#: The units of a nondimensional result: none named.
MODEL = PageUnits()
