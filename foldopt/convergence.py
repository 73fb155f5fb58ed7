"""How accurate a fold is in the basis degree: the degree sequence and the estimate.

foldopt's quadrature is converged by design (``basis.nodes``), but ``tau`` and
``gamma`` are series of a finite degree, and the answer depends on it (the
paper's degree 6 is off by half on a narrow sheet, ``docs/paper-comparison.md``).
With ``basis.degree: auto`` the fold is solved at increasing degrees, each
started from the last (the series embed exactly: higher coefficients 0),
until two successive degrees agree to the tolerance; the answer is the lower
one of that pair, and the estimate of its truncation error is its difference
to the higher one (for a series converging faster than geometrically, the
next degree's difference bounds the error of the last). With a fixed degree,
``--check-degree`` solves the next degree too, for the same estimate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The degrees ``auto`` tries, in order (Legendre degree; Fourier harmonics for a
#: closed crease), up to ``basis.max_degree``: doubling, so that each estimate
#: compares a degree with twice it (a conservative estimate where the series
#: converge slowly: the shipped creases' torsion has layers at the ends and
#: inflections, and converges algebraically, ``docs/dev/degree.md``).
AUTO_DEGREES = (4, 8, 16, 32, 64)

#: Default tolerances: relative in the total energy, and in radians in the fold angle
#: ``gamma`` and the ruling angles ``beta``, root mean square along the crease
#: (0.01 rad = 0.6 degrees: finer than a fold by hand; the ruling angles at the very
#: ends converge slowest, and a maximum would always ask for the cap).
ENERGY_TOLERANCE = 1e-3
ANGLE_TOLERANCE = 1e-2


def degree_sequence(start: int, cap: int, *, auto: bool, check: bool) -> list[int]:
    """The degrees to solve: ``auto``: from :data:`AUTO_DEGREES` between ``start`` and
    ``cap`` (``start`` itself first when it is not one); fixed: ``[start]``, and with
    ``check`` twice it as well."""
    if auto:
        seq = [d for d in AUTO_DEGREES if start <= d <= cap]
        return seq if seq and seq[0] == start else [start, *seq]
    if not check:
        return [start]
    return [start, max(2 * start, start + 2)]


@dataclass(frozen=True)
class Comparable:
    """What two degrees are compared by: the total energy, and ``gamma`` and ``beta``
    (per side) on one grid along the crease."""

    degree: int
    energy: float
    gamma: np.ndarray
    beta: np.ndarray  # (sides, n)
    folded: np.ndarray  # (n,): where the fold angle is large enough for beta to mean much


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def differences(a: Comparable, b: Comparable) -> tuple[float, float, float]:
    """``|E_a - E_b|`` and the RMS along the crease of ``gamma_a - gamma_b`` and of
    ``beta_a - beta_b`` (both sides, where both are folded)."""
    d_energy = abs(a.energy - b.energy)
    both = a.folded & b.folded
    return d_energy, _rms(a.gamma - b.gamma), _rms((a.beta - b.beta)[:, both])


def agree(a: Comparable, b: Comparable, *, tolerance: float, angle_tolerance: float) -> bool:
    """Whether two degrees agree to the tolerances."""
    d_energy, d_gamma, d_beta = differences(a, b)
    scale = max(abs(a.energy), abs(b.energy), 1e-300)
    return d_energy <= tolerance * scale and max(d_gamma, d_beta) <= angle_tolerance


@dataclass(frozen=True)
class DegreeStudy:
    """The degree of a result and the estimate of its truncation error.

    ``degree`` is the reported solution's; ``compared_with`` the degree its
    estimate comes from; ``converged`` whether the two agree to the tolerances
    (``None``-free: with one degree only there is no study at all).
    """

    auto: bool
    degree: int
    compared_with: int
    degrees: tuple[int, ...]
    energies: tuple[float, ...]
    energy_error: float
    energy_error_relative: float
    gamma_error: float
    beta_error: float
    converged: bool
    tolerance: float
    angle_tolerance: float
    #: the optimizer's seconds at each degree of ``degrees`` (the reported one's is the
    #: result's ``/optimizer``); empty in a file before result format 2.2
    seconds: tuple[float, ...] = ()

    @classmethod
    def of(cls, reported: Comparable, other: Comparable, tried: Sequence[Comparable], *,
           auto: bool, tolerance: float, angle_tolerance: float) -> DegreeStudy:
        d_energy, d_gamma, d_beta = differences(reported, other)
        scale = max(abs(reported.energy), 1e-300)
        return cls(auto=auto, degree=reported.degree, compared_with=other.degree,
                   degrees=tuple(c.degree for c in tried),
                   energies=tuple(float(c.energy) for c in tried), energy_error=d_energy,
                   energy_error_relative=d_energy / scale, gamma_error=d_gamma,
                   beta_error=d_beta,
                   converged=agree(reported, other, tolerance=tolerance,
                                   angle_tolerance=angle_tolerance),
                   tolerance=tolerance, angle_tolerance=angle_tolerance)

    def describe(self) -> str:
        """The estimate in words (the summary's line)."""
        how = "auto" if self.auto else "fixed"
        numbers = (f"energy to {self.energy_error_relative:.2g} relative, fold angle to "
                   f"{self.gamma_error:.2g} rad and ruling angles to {self.beta_error:.2g} rad "
                   f"RMS along the crease (against degree {self.compared_with})")
        if self.converged:
            return (f"degree {self.degree} ({how}): converged in degree: {numbers}; within "
                    f"the tolerance {self.tolerance:g} / {self.angle_tolerance:g} rad")
        return (f"degree {self.degree} ({how}): NOT converged in degree: {numbers}; the "
                f"tolerance is {self.tolerance:g} / {self.angle_tolerance:g} rad"
                + ("; raise basis.max_degree" if self.auto else
                   "; use basis.degree: auto, or a higher degree"))

    def as_dict(self) -> dict:
        return {"auto": self.auto, "degree": self.degree, "compared_with": self.compared_with,
                "degrees": list(self.degrees), "energies": list(self.energies),
                "energy_error": self.energy_error,
                "energy_error_relative": self.energy_error_relative,
                "gamma_error": self.gamma_error, "beta_error": self.beta_error,
                "converged": self.converged, "tolerance": self.tolerance,
                "angle_tolerance": self.angle_tolerance, "seconds": list(self.seconds)}
