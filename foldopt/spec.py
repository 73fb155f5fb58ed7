"""Spec files: YAML -> validated, frozen dataclasses, with ``--set`` overrides.

A spec describes one curved-crease fold problem (see the "Spec (YAML)" section
of the contract)::

    name: quarter-circle          # optional, default: the file stem
    units: {length: mm}           # optional: real sizes and a physical material
    crease: {kappa_g: 1, s: [0, pi/2]}
    sheet: {width: 0.8}           # or {width_left: ..., width_right: ...}
    material: {K: 50, gamma0: pi/2}
    fold: {mode: natural, gamma: pi/2, tau: 0}
    basis: {degree: 6, nodes: 64}
    solver: {margin: 1.0e-3, maxiter: 300, ftol: 1.0e-12, grid_points: 401}

Every problem is reported as a :class:`SpecError` whose ``key`` is the dotted
path of the offending entry and whose message says what is wrong and what is
expected. A YAML ``null`` (an empty entry) counts as "not given".

With a ``units`` section the spec's lengths are in ``units.length`` and the
material is physical (``material.name`` from the shipped table, or
``thickness``, ``youngs_modulus``, ``poisson_ratio``, ``crease_stiffness``
with their units); the parsed :class:`Spec` is nondimensional all the same
(what the core solves), with :attr:`Spec.units` recording the mapping
(:mod:`foldopt.units`, ``docs/units.md``).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import reprlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from foldopt import units as un
from foldopt.conventions import MODES, is_valid_name, sanitize_name
from foldopt.convergence import ANGLE_TOLERANCE, AUTO_DEGREES, ENERGY_TOLERANCE
from foldopt.expr import (
    Expression,
    ExpressionError,
    compile_expression,
    evaluate_constant,
    rescaled,
)

__all__ = [
    "FOLD_MODES",
    "SCHEMA",
    "BasisSpec",
    "CreaseSpec",
    "FoldSpec",
    "MaterialSpec",
    "SheetSpec",
    "SolverSpec",
    "Spec",
    "SpecError",
    "UnitsSpec",
    "apply_overrides",
    "load_spec",
    "parse_overrides",
    "parse_spec",
    "spec_from_yaml",
    "with_overrides",
]

FOLD_MODES: tuple[str, ...] = MODES
"""Accepted values of ``fold.mode``."""

SCHEMA: dict[str, tuple[str, ...] | None] = {
    "name": None,
    "crease": ("kappa_g", "s", "closed", "curve"),
    "sheet": ("width", "width_left", "width_right"),
    "material": ("K", "gamma0", "name", "thickness", "youngs_modulus", "poisson_ratio",
                 "crease_stiffness"),
    "fold": ("mode", "gamma", "tau", "lobes"),
    "basis": ("degree", "nodes", "max_degree"),
    "solver": ("margin", "maxiter", "ftol", "grid_points", "time_limit", "tolerance",
               "angle_tolerance"),
    "units": ("length", "scale"),
    "creases": ("count", "family", "spacing", "K", "gamma0", "assignment"),
}
"""Known top-level keys; for a section, its known keys (``None``: a plain value)."""

SUBSECTIONS: dict[tuple[str, str], tuple[str, ...]] = {
    ("crease", "curve"): ("file", "element", "unit", "smoothing"),
}
"""The keys of the sections inside a section (``crease.curve.file``, ...)."""

CREASE_FAMILIES = ("concentric", "parallel")
"""Shorthands of ``creases.family``: offsets of ``crease`` along its right normal, closed
(concentric) or open (parallel pleats)."""
MAX_CREASES = 16

PHYSICAL_MATERIAL = ("name", "thickness", "youngs_modulus", "poisson_ratio", "crease_stiffness")
"""The ``material`` keys of a physical material (a spec with ``units``)."""

DEFAULT_DEGREE = 6
DEFAULT_LOBES = 2
DEFAULT_NODES = 64
DEFAULT_MARGIN = 1e-3
DEFAULT_MAXITER = 300
DEFAULT_FTOL = 1e-12
DEFAULT_GRID_POINTS = 401

MAX_DEGREE = 64
"""Largest ``basis.degree``: 130 unknowns, far past where the energies converge."""
MAX_NODES = 2048
"""Largest ``basis.nodes`` (64 converge the quadrature to ~1e-5; 2048 take tens of s)."""
DEFAULT_TIME_LIMIT = 600.0
DEFAULT_MAX_DEGREE = 32
MAX_TIME_LIMIT = 1.0e6
MAX_MAXITER = 1_000_000
MAX_GRID_POINTS = 100_001
CHECK_POINTS = 201
"""Number of points in [s0, s1] on which kappa_g and the widths are checked."""

MAX_SPEC_BYTES = 1_000_000
"""Largest accepted spec file / text, in bytes (a spec is a few hundred)."""
MAX_YAML_DEPTH = 40
"""Deepest accepted nesting of YAML collections (a spec needs 3)."""
MAX_ABS_S = 1.0e6
"""Largest accepted ``|s0|``, ``|s1|`` (the problem is nondimensional)."""
MIN_LENGTH = 1.0e-9
"""Shortest accepted crease ``s1 - s0``, absolute ..."""
MIN_RELATIVE_LENGTH = 1.0e-6
"""... and relative to ``max(|s0|, |s1|)`` (shorter cannot be resolved in float64)."""
MAX_TURNING = 2000.0
"""Largest accepted turning of the crease frame over [s0, s1], in radians:
``max |kappa_g| * (s1 - s0)`` and ``sum |fold.tau coefficients| * (s1 - s0)``.
(2000 radians are over 300 full turns; the cost of a solve grows with it.)"""

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = 4
_REPR.maxtuple = 4
_REPR.maxdict = 4
_REPR.maxset = 4
_REPR.maxstring = 30
_REPR.maxother = 30



class SpecError(ValueError):
    """A spec (or override) that is malformed or invalid.

    Parameters
    ----------
    key : str
        Dotted path of the offending entry, e.g. ``"material.gamma0"``; ``""``
        when the problem is not tied to one entry (unreadable file, ...).
    problem : str
        What is wrong and what is expected.

    override : str, optional
        The ``KEY=VALUE`` override (``--set``) the problem comes from, if it does.

    Attributes
    ----------
    key : str
        Dotted path of the offending entry, or ``""``.
    problem : str
        The message without the key.
    override : str or None
        The override the problem comes from, or None (the spec's own text).
    """

    def __init__(self, key: str, problem: str, *, override: str | None = None) -> None:
        super().__init__(f"override {override!r}: {self.located(key, problem)}"
                         if override is not None else self.located(key, problem))
        self.key = key
        self.problem = problem
        self.override = override

    @staticmethod
    def located(key: str, problem: str) -> str:
        """``key: problem`` (just ``problem`` without a key)."""
        shown = key if key.isprintable() else repr(key)  # control characters, visibly
        return f"{shown}: {problem}" if key else problem

    def where(self, source: str) -> str:
        """The message for a command line, prefixed by where the problem is: the
        ``--set`` option it comes from, else ``source`` (the spec file)."""
        if self.override is not None:
            shown = self.override if self.override.isprintable() else repr(self.override)
            return f"--set {shown}: {self.located(self.key, self.problem)}"
        text = str(self)
        return text if text.startswith(source) else f"{source}: {text}"


# --------------------------------------------------------------------------------------
# Dataclasses
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CreaseSpec:
    """The crease curve.

    Attributes
    ----------
    kappa_g : Expression
        Geodesic curvature as an expression in the arc length ``s``.
    s0, s1 : float
        Start and end arc length, ``s1 > s0``.
    """

    kappa_g: Expression
    s0: float
    s1: float
    #: a closed crease: ``[s0, s1]`` is one loop (``docs/closed-creases.md``)
    closed: bool = False
    #: a drawn crease: the curve it was fitted to (``docs/drawn-creases.md``), else None
    curve: CurveSpec | None = None


@dataclass(frozen=True)
class SheetSpec:
    """The sheet on both sides of the crease.

    Attributes
    ----------
    width_left, width_right : Expression
        Width of the sheet on each side, expressions in ``s`` (positive on
        ``[s0, s1]``).
    """

    width_left: Expression
    width_right: Expression


@dataclass(frozen=True)
class MaterialSpec:
    """Material parameters.

    Attributes
    ----------
    K : float
        Nondimensional crease stiffness, ``>= 0``.
    gamma0 : float
        Preset (rest) fold angle, in ``(0, pi)``.
    """

    K: float
    gamma0: float


@dataclass(frozen=True)
class FoldSpec:
    """What to solve for, and the start (or given) fields.

    Attributes
    ----------
    mode : str
        One of ``"natural"``, ``"uniform"``, ``"fixed"``.
    gamma, tau : tuple of float
        Coefficients of the fold angle and the torsion in the basis: Legendre
        (lowest degree first, in ``t = 2 (s - s0)/(s1 - s0) - 1``;
        ``basis.degree + 1`` of them) on an open crease, Fourier on a closed one
        (``1, cos, sin`` of each harmonic up to ``basis.degree``:
        ``2 basis.degree + 1`` of them).
    """

    mode: str
    gamma: tuple[float, ...]
    tau: tuple[float, ...]
    #: closed creases: torsion lobes of the start when no ``fold.tau`` is given
    lobes: int = DEFAULT_LOBES


@dataclass(frozen=True)
class BasisSpec:
    """Discretization of the fields along the crease.

    Attributes
    ----------
    degree : int
        Degree of ``tau`` and ``gamma`` (Legendre; Fourier harmonics on a
        closed crease), ``>= 0``; with ``auto`` the first degree tried.
    nodes : int
        Number of Gauss-Legendre nodes along the crease, ``>= 8``.
    auto : bool
        ``basis.degree: auto``: raise the degree until the answer converges
        (:mod:`foldopt.convergence`), up to ``max_degree``.
    max_degree : int
        The cap of ``auto``.
    """

    degree: int = DEFAULT_DEGREE
    nodes: int = DEFAULT_NODES
    auto: bool = False
    max_degree: int = DEFAULT_MAX_DEGREE


@dataclass(frozen=True)
class SolverSpec:
    """Optimizer settings.

    Attributes
    ----------
    margin : float
        Feasibility margin, ``>= 0``.
    maxiter : int
        Maximum number of optimizer iterations, ``>= 1``.
    ftol : float
        Optimizer tolerance on the objective, ``> 0``.
    grid_points : int
        Number of points of the output grid along the crease, ``>= 3``.
    time_limit : float
        Seconds after which the optimizer stops (the result is written, not
        converged, and says so).
    tolerance, angle_tolerance : float
        Convergence in the basis degree: relative in the total energy, and in
        radians in the fold and ruling angles.
    """

    margin: float = DEFAULT_MARGIN
    maxiter: int = DEFAULT_MAXITER
    ftol: float = DEFAULT_FTOL
    grid_points: int = DEFAULT_GRID_POINTS
    time_limit: float = DEFAULT_TIME_LIMIT
    tolerance: float = ENERGY_TOLERANCE
    angle_tolerance: float = ANGLE_TOLERANCE


@dataclass(frozen=True)
class UnitsSpec:
    """The physical side of a spec with ``units``: the mapping and the spec as given.

    The :class:`Spec`'s own sections are nondimensional (lengths over the
    length scale ``L``, ``K`` from the material); this keeps what the user
    gave, in the spec's length unit, so that :meth:`Spec.to_dict` writes it back.

    Attributes
    ----------
    system : foldopt.units.UnitSystem
        Length unit, length scale, material; the derived scales.
    scale : float or None
        ``units.scale`` as given, in the spec's length unit (None: the crease length).
    kappa_g, width_left, width_right : Expression
        The crease curvature (per length unit) and widths, in ``s`` in the length unit.
    s0, s1 : float
        The arc-length range in the length unit.
    one_width : bool
        The sheet was given by ``width`` (both sides).
    tau : tuple of float
        ``fold.tau`` coefficients per length unit.
    material : dict
        The ``material`` section to write back (name, values in SI with their units).
    spacing : tuple of float
        ``creases.spacing`` in the length unit (several creases; empty for one).
    """

    system: un.UnitSystem
    scale: float | None
    kappa_g: Expression
    s0: float
    s1: float
    width_left: Expression
    width_right: Expression
    one_width: bool
    tau: tuple[float, ...]
    material: dict
    spacing: tuple[float, ...] = ()


@dataclass(frozen=True)
class CurveSpec:
    """A drawn crease (``crease.curve``): the file, the SVG element, the length of one
    file unit in spec units, the smoothing length (spec units), and the fitted curve;
    ``points`` the drawn points as read (y up) and ``source`` what was read (file,
    element, kind), kept for the result file. The fitted curve and the points are in the
    model's units: the spec's, or for a spec with units, over its length scale ``L``."""

    file: str
    element: str | None
    unit: float
    smoothing: float | None
    fitted: Any = field(compare=False, repr=False)
    points: Any = field(default=None, compare=False, repr=False)
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"file": self.file, "unit": self.unit}
        if self.element is not None:
            out["element"] = self.element
        if self.smoothing is not None:
            out["smoothing"] = self.smoothing
        return out


class _DrawnCurvature:
    """``kappa_g`` of a drawn crease, callable like an expression (with ``derivative``)."""

    def __init__(self, fitted: Any) -> None:
        self.fitted = fitted
        self.text = f"the curvature of {fitted.source}" if hasattr(fitted, "source") else \
            "the drawn curve's curvature"
        self.derivative = fitted.kappa_g_prime

    def __call__(self, s: Any) -> np.ndarray:
        return self.fitted.kappa_g(np.asarray(s, dtype=float))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _DrawnCurvature) and other.fitted is self.fitted

    __hash__ = object.__hash__


@dataclass(frozen=True)
class CreasesSpec:
    """Several creases in one sheet (``docs/multi-crease.md``): ``count`` offsets of the
    spec's ``crease`` along its right normal, ``spacing[k]`` between crease ``k`` and
    ``k + 1``; per crease ``K``, ``gamma0`` and the mountain/valley ``assignment``
    (``"M"`` / ``"V"``). ``sheet.width_left`` and ``width_right`` are the bands inside
    the first and outside the last crease.
    """

    count: int
    family: str
    spacing: tuple[float, ...]
    K: tuple[float, ...]
    gamma0: tuple[float, ...]
    assignment: tuple[str, ...]

    @property
    def signs(self) -> tuple[int, ...]:
        """Each crease's fold direction relative to the first: +1 alike, -1 the other way."""
        return tuple(1 if a == self.assignment[0] else -1 for a in self.assignment)

    def to_dict(self) -> dict[str, Any]:
        return {"count": self.count, "family": self.family, "spacing": list(self.spacing),
                "K": list(self.K), "gamma0": list(self.gamma0),
                "assignment": list(self.assignment)}


@dataclass(frozen=True)
class Spec:
    """A complete, validated problem description.

    Attributes
    ----------
    name : str
        Label, also the output file name ``runs/<name>.h5``.
    crease : CreaseSpec
    sheet : SheetSpec
    material : MaterialSpec
    fold : FoldSpec
    basis : BasisSpec
    solver : SolverSpec
    units : UnitsSpec or None
        The physical reading (a spec with ``units``), None for a nondimensional spec.
    """

    name: str
    crease: CreaseSpec
    sheet: SheetSpec
    material: MaterialSpec
    fold: FoldSpec
    basis: BasisSpec
    solver: SolverSpec
    units: UnitsSpec | None = None
    creases: CreasesSpec | None = None

    def to_dict(self) -> dict[str, Any]:
        """The resolved spec as plain data (all sections, defaults filled in).

        Returns
        -------
        dict
            Mapping in the YAML layout; expressions appear as their text (or as
            a number when the text is a plain number).
        """
        sheet: dict[str, Any]
        u = self.units
        left, right = (u.width_left, u.width_right) if u else (self.sheet.width_left,
                                                               self.sheet.width_right)
        if (u.one_width if u else left == right):
            sheet = {"width": _expression_out(left)}
        else:
            sheet = {"width_left": _expression_out(left), "width_right": _expression_out(right)}
        crease = u if u else self.crease
        if self.crease.curve is not None:
            crease_out: dict[str, Any] = {"curve": self.crease.curve.to_dict(),
                                          "closed": bool(self.crease.closed)}
        else:
            crease_out = {
                "kappa_g": _expression_out(crease.kappa_g),
                "s": [float(crease.s0), float(crease.s1)],
            }
        fold: dict[str, Any] = {
            "mode": self.fold.mode,
            "gamma": [float(c) for c in self.fold.gamma],
            "tau": [float(c) for c in (u.tau if u else self.fold.tau)],
        }
        if self.crease.closed:
            crease_out["closed"] = True
            fold["lobes"] = int(self.fold.lobes)
        data: dict[str, Any] = {"name": self.name}
        if u:
            data["units"] = {"length": u.system.length_unit}
            if u.scale is not None:
                data["units"]["scale"] = float(u.scale)
        data.update({
            "crease": crease_out,
            "sheet": sheet,
            "material": dict(u.material) if u else {
                "K": float(self.material.K), "gamma0": float(self.material.gamma0)},
            "fold": fold,
            "basis": ({"degree": "auto", "max_degree": int(self.basis.max_degree)}
                      if self.basis.auto else {"degree": int(self.basis.degree)})
            | {"nodes": int(self.basis.nodes)},
            "solver": {
                "margin": float(self.solver.margin),
                "maxiter": int(self.solver.maxiter),
                "ftol": float(self.solver.ftol),
                "grid_points": int(self.solver.grid_points),
                "time_limit": float(self.solver.time_limit),
                "tolerance": float(self.solver.tolerance),
                "angle_tolerance": float(self.solver.angle_tolerance),
            },
        })
        if self.creases is not None:
            data["creases"] = self.creases.to_dict()
            if u:  # the spacing as given, in the length unit; K follows from the material
                data["creases"]["spacing"] = list(u.spacing)
                del data["creases"]["K"]
        return data

    def to_yaml(self) -> str:
        """The resolved spec as YAML text; loading it again gives an equal Spec.

        Returns
        -------
        str
            YAML document.
        """
        return yaml.safe_dump(
            self.to_dict(), sort_keys=False, default_flow_style=None, allow_unicode=True
        )


def _expression_out(expression: Expression) -> str | int | float:
    """An expression's text, as a number if the text is exactly that number's str()."""
    text = expression.text
    for kind in (int, float):
        try:
            number = kind(text)
        except ValueError:
            continue
        if str(number) == text and math.isfinite(number):
            return number
    return text


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------


def _describe(value: Any) -> str:
    """Short description of a YAML value for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"string {text!r}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        # bounded: a YAML alias bomb is a small document but an exponential repr()
        text = _REPR.repr(list(value))
        return f"a list {text if len(text) <= 40 else text[:37] + '...'}"
    if isinstance(value, int):
        return repr(value) if abs(value) < 10**30 else "a very large integer"
    if isinstance(value, float):
        return repr(value)
    return type(value).__name__


def _suggest(key: Any, known: Sequence[str]) -> str:
    word = str(key)
    lowered = {k.lower(): k for k in known}
    if word.lower() in lowered:
        return f"unknown key; did you mean {lowered[word.lower()]!r}?"
    close = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
    if close:
        return f"unknown key; did you mean {lowered[close[0]]!r}?"
    return f"unknown key; expected one of: {', '.join(known)}"


def _join(prefix: str, key: Any) -> str:
    return f"{prefix}.{key}" if prefix else str(key)


def _check_keys(mapping: Mapping, known: Sequence[str], prefix: str) -> None:
    for key in mapping:
        if not isinstance(key, str) or key not in known:
            raise SpecError(_join(prefix, key), _suggest(key, known))


def _section(mapping: Mapping, name: str) -> dict:
    value = mapping.get(name)
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise SpecError(name, f"must be a mapping of keys to values, got {_describe(value)}")
    return dict(value)


def _number(value: Any, key: str) -> float:
    """A finite number, or a constant expression such as ``"pi/2"``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise SpecError(key, f"must be a number or a constant expression, got {_describe(value)}")
    if isinstance(value, str):
        try:
            return evaluate_constant(value)
        except ExpressionError as error:
            raise SpecError(key, str(error)) from error
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise SpecError(key, f"must be a finite number, got {value!r}")
    return number


def _quantity(value: Any, key: str, dims, *, bare: float | None, example: str = "") -> float:
    """A number with a unit (see :func:`foldopt.units.quantity`), as SI."""
    try:
        return un.quantity(value, dims, bare=bare, example=example)
    except un.UnitError as error:
        raise SpecError(key, str(error)) from None


def _with_unit(value: Any, key: str, dims, bare: float, example: str) -> float:
    """A number or constant expression (``_number``), or a number with a unit of ``dims``.

    A bare number is multiplied by ``bare``; messages for what is neither
    are those of ``_number``.
    """
    if not isinstance(value, str):
        return _number(value, key) * bare
    try:
        return _number(value, key) * bare
    except SpecError as first:
        try:
            un.parse_quantity(value)
        except un.NotAQuantity:
            raise first from None
        except un.UnitError as error:
            raise SpecError(key, str(error)) from None
        return _quantity(value, key, dims, bare=bare, example=example)


def _angle(value: Any, key: str) -> float:
    """An angle in radians: a number (radians), ``pi/2``, ``90 deg``, ``1.2 rad``."""
    return _with_unit(value, key, un.ANGLE, 1.0, "90 deg")


def _integer(value: Any, key: str, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(key, f"must be an integer >= {minimum}, got {_describe(value)}")
    if value < minimum:
        raise SpecError(key, f"must be an integer >= {minimum}, got {value}")
    if value > maximum:
        raise SpecError(key, f"must be an integer <= {maximum}, got {value}")
    return value


def _expression(value: Any, key: str, length: float | None = None,
                power: int = 1) -> Expression:
    """An expression in ``s`` (a number or a string).

    With ``length`` (metres per spec length unit), a constant may also carry
    a unit of length to the ``power`` (``80 mm``, ``0.01 1/mm``): it is
    converted to the spec's unit.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise SpecError(key, f"must be a number or an expression in s, got {_describe(value)}")
    try:
        return compile_expression(value, variables=("s",))
    except ExpressionError as error:
        if not isinstance(value, str):
            raise SpecError(key, str(error)) from error
        if length is None:  # "0.8 mm" in a nondimensional spec: say why it is refused
            refusal = _unit_without_units(value, key)
            if refusal is not None:
                raise refusal from None
            raise SpecError(key, str(error)) from error
        try:
            un.parse_quantity(value)
        except un.NotAQuantity:
            raise SpecError(key, str(error)) from error
        except un.UnitError as unit_error:
            raise SpecError(key, str(unit_error)) from None
        dims = (power, 0, 0)
        example = "80 mm" if power == 1 else "0.01 1/mm"
        number = _quantity(value, key, dims, bare=None, example=example) / length**power
        return compile_expression(repr(number), variables=("s",))


def _unit_without_units(value: str, key: str) -> SpecError | None:
    """The refusal of ``value`` (which failed as a number or an expression) in a spec
    without ``units:`` where it is a quantity with a unit: that it has one, and for a
    length what to add; None where it is no quantity (the caller's error stands)."""
    try:
        q = un.parse_quantity(value)
    except un.UnitError:
        return None
    if q.unit is None:
        return None
    length, force, angle = q.unit.dims
    if length and not force and not angle:
        return SpecError(key, f"{value!r} has a unit, but this spec has no units: section "
                              "(its lengths are numbers in one model unit); add units: "
                              "{length: mm} (docs/units.md), or give a number")
    return SpecError(key, f"{value!r} has a unit that is not a length; in a spec without "
                          "units: this is a number (docs/units.md)")


def _plain_number(value: Any, key: str) -> float:
    """:func:`_number` in a spec without units, where ``10 mm`` is refused saying why."""
    try:
        return _number(value, key)
    except SpecError:
        refusal = _unit_without_units(value, key) if isinstance(value, str) else None
        if refusal is None:
            raise
        raise refusal from None


def _length(value: Any, key: str, length: float, power: int = 1) -> float:
    """A length in the spec's unit (``power`` 1), or its inverse (-1: a torsion): a number
    (in that unit) or a number with a unit of length to ``power`` (``80 mm``, ``0.01
    1/mm``); ``length``: metres per length unit of the spec."""
    if isinstance(value, str):
        try:
            q = un.parse_quantity(value)
        except un.NotAQuantity:
            return _number(value, key)
        except un.UnitError as error:
            raise SpecError(key, str(error)) from None
        if q.unit is not None:
            example = "" if power == 1 else "0.01 1/mm"
            return _quantity(value, key, (power, 0, 0), bare=None,
                             example=example) / length**power
    return _number(value, key)


def _show(value: float) -> str:
    return f"{value:.6g}"


def _exact(value: float) -> str:
    return f"{value:.10g}"


def _degrees_hint(value: float) -> str:
    """``"; angles are in radians: 90 degrees is pi/2"`` for a fold angle outside
    ``(0, pi)`` that reads as degrees (``10 <= value <= 360``; a value just above pi
    is more likely radians gone too far), else ``""``."""
    from fractions import Fraction

    if not 10 <= value <= 360:
        return ""
    ratio = Fraction(value / 180).limit_denominator(36)
    if abs(float(ratio) - value / 180) > 1e-12:
        return (f"; angles are in radians: {value:g} degrees is {math.radians(value):.6g} "
                f"(or write {value:g} deg)")
    top = "" if ratio.numerator == 1 else f"{ratio.numerator}*"
    bottom = "" if ratio.denominator == 1 else f"/{ratio.denominator}"
    return (f"; angles are in radians: {value:g} degrees is {top}pi{bottom} "
            f"(or write {value:g} deg)")


def _check_on_crease(
    expression: Expression, key: str, grid: list[float], *, positive: bool
) -> None:
    """Check an expression is finite (and positive, if asked) on the crease."""
    values = expression(grid).tolist()
    for s, value in zip(grid, values, strict=True):
        if not math.isfinite(value):
            raise SpecError(
                key, f"{expression.text!r} is not finite at s = {_show(s)} (value {value})"
            )
        if positive and value <= 0:
            if expression.is_constant:
                raise SpecError(key, f"must be > 0, got {_show(value)}")
            raise SpecError(
                key,
                f"must be > 0 on [s0, s1] = [{_show(grid[0])}, {_show(grid[-1])}], "
                f"got {_show(value)} at s = {_show(s)}",
            )


def _coefficients(value: Any, key: str, count: int, default: float,
                  read=_number) -> tuple[float, ...]:
    if value is None:
        coefficients = [default]
    elif isinstance(value, (list, tuple)):
        if not value:
            raise SpecError(key, "must be a number or a non-empty list of coefficients, got []")
        coefficients = [read(item, f"{key}[{i}]") for i, item in enumerate(value)]
    else:
        coefficients = [read(value, key)]
    if len(coefficients) > count:
        raise SpecError(
            key,
            f"has {len(coefficients)} coefficients but the basis (basis.degree) "
            f"allows at most {count}",
        )
    return tuple(coefficients) + (0.0,) * (count - len(coefficients))


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------


def _parse_name(mapping: Mapping, default_name: str) -> str:
    name = mapping.get("name")
    if name is None:
        return sanitize_name(default_name)
    if not isinstance(name, str):
        raise SpecError("name", f"must be a string, got {_describe(name)}")
    if not is_valid_name(name):
        raise SpecError(
            "name",
            f"must be 1 to 100 letters, digits, '-', '_' or '.', not starting with '.' "
            f"or '-' (it names the output file runs/<name>.h5), got {name!r}",
        )
    return name


def _parse_curve(section: Mapping, base_dir: Path | None) -> CreaseSpec:
    """A drawn crease: ``crease.curve`` read and fitted (``foldopt.curve_io``)."""
    from foldopt.curve_fit import CurveError
    from foldopt.curve_io import load_curve

    for key in ("kappa_g", "s"):
        if section.get(key) is not None:
            raise SpecError(f"crease.{key}", "give either crease.curve (a drawn crease) or "
                            "crease.kappa_g and crease.s, not both (with --set, set the "
                            "others to null: --set crease.kappa_g=null --set crease.s=null)")
    curve = section["curve"]
    if not isinstance(curve, Mapping):
        raise SpecError("crease.curve", f"must be a mapping with file (and element, unit, "
                        f"smoothing), got {_describe(curve)}")
    _check_keys(curve, SUBSECTIONS["crease", "curve"], "crease.curve")
    name = curve.get("file")
    if not isinstance(name, str) or not name:
        raise SpecError("crease.curve.file", "required: the .svg or .csv file of the curve")
    path = Path(name)
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    element = curve.get("element")
    if element is not None and not isinstance(element, str):
        raise SpecError("crease.curve.element", f"must be an SVG id, got {_describe(element)}")
    unit = 1.0 if curve.get("unit") is None else _number(curve["unit"], "crease.curve.unit")
    if not unit > 0:
        raise SpecError("crease.curve.unit", f"must be > 0, got {_exact(unit)}")
    smoothing = curve.get("smoothing")
    if smoothing is not None:
        smoothing = _number(smoothing, "crease.curve.smoothing")
        if not smoothing > 0:
            raise SpecError("crease.curve.smoothing", f"must be > 0, got {_exact(smoothing)}")
    closed = section.get("closed")
    if closed is not None and not isinstance(closed, bool):
        raise SpecError("crease.closed", f"must be true or false, got {_describe(closed)}")
    try:
        drawn, fitted = load_curve(path, element=element, unit_scale=unit, closed=closed,
                                   smoothing=smoothing)
    except CurveError as exc:
        raise SpecError("crease.curve", str(exc)) from None
    spec = CurveSpec(str(path.resolve()), element, unit, smoothing, fitted,
                     points=drawn.points, source=drawn.source)
    return CreaseSpec(kappa_g=_DrawnCurvature(fitted), s0=0.0, s1=float(fitted.length),
                      closed=bool(fitted.closed), curve=spec)


def _parse_crease(section: Mapping, length: float | None = None,
                  base_dir: Path | None = None) -> CreaseSpec:
    """The crease; with ``length`` (metres per spec unit) values may carry length units."""
    if section.get("curve") is not None:  # in the spec's units (with units: see
        return _parse_curve(section, base_dir)  # _drawn_over, for the model's)
    if section.get("kappa_g") is None:
        raise SpecError("crease.kappa_g", "required: the geodesic curvature, an expression in s")
    kappa_g = _expression(section["kappa_g"], "crease.kappa_g", length, -1)
    bounds = section.get("s")
    if bounds is None:
        raise SpecError("crease.s", "required: a list [s0, s1] of start and end arc length")
    if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
        raise SpecError(
            "crease.s", f"must be a list [s0, s1] of two numbers, got {_describe(bounds)}"
        )
    if length is None:
        s0 = _plain_number(bounds[0], "crease.s")
        s1 = _plain_number(bounds[1], "crease.s")
    else:
        s0, s1 = (_length(b, "crease.s", length) for b in bounds)
    if not s1 > s0:
        raise SpecError(
            "crease.s", f"the end must be greater than the start, got [{_show(s0)}, {_show(s1)}]"
        )
    if length is None:
        _check_bounds(s0, s1)
    closed = section.get("closed", False)
    if not isinstance(closed, bool):
        raise SpecError("crease.closed", f"must be true or false, got {_describe(closed)}")
    return CreaseSpec(kappa_g=kappa_g, s0=s0, s1=s1, closed=closed)


def _check_bounds(s0: float, s1: float) -> None:
    """The (nondimensional) arc-length range is resolvable in float64."""
    if max(abs(s0), abs(s1)) > MAX_ABS_S:
        raise SpecError(
            "crease.s",
            f"|s0| and |s1| must be at most {MAX_ABS_S:g} (the problem is nondimensional; "
            f"rescale it), got [{_show(s0)}, {_show(s1)}]",
        )
    shortest = max(MIN_LENGTH, MIN_RELATIVE_LENGTH * max(abs(s0), abs(s1)))
    if s1 - s0 < shortest:
        raise SpecError(
            "crease.s",
            f"the crease is too short to resolve: s1 - s0 = {_show(s1 - s0)}, at least "
            f"{_show(shortest)} here (>= {MIN_LENGTH:g} and >= {MIN_RELATIVE_LENGTH:g} x "
            f"max(|s0|, |s1|)); rescale the problem or shift s towards 0",
        )


def _parse_sheet(section: Mapping, length: float | None = None) -> SheetSpec:
    width = section.get("width")
    left = section.get("width_left")
    right = section.get("width_right")
    if width is not None:
        if left is not None or right is not None:
            side = "width_left" if left is not None else "width_right"
            raise SpecError(
                "sheet.width",
                f"give either width (both sides) or width_left and width_right, not both "
                f"width and {side}",
            )
        expression = _expression(width, "sheet.width", length, 1)
        return SheetSpec(width_left=expression, width_right=expression)
    if left is None and right is None:
        raise SpecError(
            "sheet.width",
            "required: the sheet width (an expression in s), or width_left and width_right",
        )
    if left is None:
        raise SpecError("sheet.width_left", "required when sheet.width_right is given")
    if right is None:
        raise SpecError("sheet.width_right", "required when sheet.width_left is given")
    return SheetSpec(
        width_left=_expression(left, "sheet.width_left", length, 1),
        width_right=_expression(right, "sheet.width_right", length, 1),
    )


def _parse_material(section: Mapping) -> MaterialSpec:
    if section.get("K") is None:
        raise SpecError("material.K", "required: the nondimensional crease stiffness, >= 0")
    value = section["K"]
    try:
        stiffness = _number(value, "material.K")
    except SpecError:
        if isinstance(value, str) and _unit_without_units(value, "material.K") is not None:
            raise SpecError("material.K", f"{value!r} has a unit, but K is a number (the "
                            "nondimensional crease stiffness); a spec with units: takes the "
                            "material instead (material.name, or thickness, youngs_modulus, "
                            "poisson_ratio, crease_stiffness; docs/units.md)") from None
        raise
    if not stiffness >= 0:
        raise SpecError("material.K", f"must be >= 0, got {_exact(stiffness)}")
    if section.get("gamma0") is None:
        raise SpecError("material.gamma0", "required: the preset fold angle, in (0, pi)")
    gamma0 = _angle(section["gamma0"], "material.gamma0")
    if not 0 < gamma0 < math.pi:
        raise SpecError("material.gamma0",
                        f"must be in (0, pi), got {_exact(gamma0)}{_degrees_hint(gamma0)}")
    return MaterialSpec(K=stiffness, gamma0=gamma0)


_EXAMPLES = {"thickness": "0.25 mm", "youngs_modulus": "1.5 GPa", "poisson_ratio": "0.42",
             "crease_stiffness": "0.02 N*m/m"}
_WHAT = {"thickness": "the sheet's thickness", "youngs_modulus": "Young's modulus",
         "poisson_ratio": "Poisson's ratio", "crease_stiffness":
         "the crease's stiffness at its rest angle, moment per length per radian"}


def _parse_physical_material(section: Mapping) -> tuple[dict[str, float], str, str]:
    """The four material properties in SI (table entry, then the spec's own values),
    the table name, and the material's description (the name, and what the spec changed)."""
    from foldopt import materials

    if section.get("K") is not None:
        raise SpecError("material.K", "give either K (a nondimensional spec, no units) or the "
                        "physical material (units, and material.name or thickness, "
                        "youngs_modulus, poisson_ratio, crease_stiffness), not both; with "
                        "units, K follows from the material")
    values: dict[str, float] = {}
    name = section.get("name")
    if name is not None:
        if not isinstance(name, str):
            raise SpecError("material.name", f"must be a material name (see `foldopt "
                            f"materials`), got {_describe(name)}")
        try:
            entry = materials.lookup(name)
        except KeyError as error:
            raise SpecError("material.name", error.args[0]) from None
        name = entry.name
        values = {key: getattr(entry, key).si for key in materials.PROPERTIES}
    table = dict(values)
    for key, dims in materials.PROPERTIES.items():
        given = section.get(key)
        if given is not None:
            bare = 1.0 if key == "poisson_ratio" else None
            values[key] = _quantity(given, f"material.{key}", dims, bare=bare,
                                    example=_EXAMPLES[key])
        if key not in values:
            raise SpecError(f"material.{key}", f"required: {_WHAT[key]}, e.g. {_EXAMPLES[key]} "
                            f"(or material.name from `foldopt materials`)")
    for key, ok, expected in (
        ("thickness", values["thickness"] > 0, "> 0"),
        ("youngs_modulus", values["youngs_modulus"] > 0, "> 0"),
        ("poisson_ratio", -1 < values["poisson_ratio"] < 0.5, "in (-1, 0.5)"),
        ("crease_stiffness", values["crease_stiffness"] >= 0, ">= 0"),
    ):
        if not ok:
            raise SpecError(f"material.{key}", f"must be {expected}, got "
                            f"{_exact(values[key])} (SI)")
    changed = [key.replace("_", " ") for key in table if values[key] != table[key]]
    described = f"{name} with its {' and '.join(changed)} changed" if changed else name
    return values, name or "", described or ""


def _parse_units(mapping: Mapping, sections: dict[str, dict]) -> tuple[str, float] | None:
    """``(length unit, metres per unit)`` of a spec with units, None for a nondimensional one."""
    given = {k: v for k, v in sections["units"].items() if v is not None}
    physical = [k for k in PHYSICAL_MATERIAL if sections["material"].get(k) is not None]
    if not given and not physical:
        return None
    if given.get("length") is None:
        where = f"material.{physical[0]}" if physical else "units"
        raise SpecError("units.length", f"required with {where}: the unit of the spec's "
                        f"lengths, one of {', '.join(un.LENGTH_UNITS)} (e.g. units: "
                        f"{{length: mm}})")
    try:
        name = un.length_unit(given["length"])
    except un.UnitError as error:
        raise SpecError("units.length", str(error)) from None
    return name, un.LENGTH_UNITS[name]


def _parse_basis(section: Mapping) -> BasisSpec:
    degree = section.get("degree")
    nodes = section.get("nodes")
    cap = section.get("max_degree")
    auto = degree is None or degree == "auto"
    # two degrees at least: the estimate of the error compares the last two
    max_degree = (DEFAULT_MAX_DEGREE if cap is None
                  else _integer(cap, "basis.max_degree", AUTO_DEGREES[1], MAX_DEGREE))
    if cap is not None and not auto:
        raise SpecError("basis.max_degree", "only with basis.degree: auto")
    if isinstance(degree, str) and degree != "auto":
        raise SpecError("basis.degree", f"must be an integer >= 0 or 'auto', got {degree!r}")
    return BasisSpec(
        degree=AUTO_DEGREES[0] if auto else _integer(degree, "basis.degree", 0, MAX_DEGREE),
        nodes=DEFAULT_NODES if nodes is None else _integer(nodes, "basis.nodes", 8, MAX_NODES),
        auto=auto, max_degree=max_degree,
    )


def _torsion_reader(metres: float | None) -> Callable[[Any, str], float]:
    """How a ``fold.tau`` coefficient is read: a number per length unit of the spec; with
    ``units:`` (``metres`` per length unit) also with a unit of 1/length (``0.01 1/mm``);
    without, a unit is refused saying why."""
    if metres is None:
        return _plain_number
    return lambda value, key: _length(value, key, metres, -1)


def _parse_fold(section: Mapping, size: int, gamma0: float, closed: bool,
                metres: float | None = None) -> FoldSpec:
    mode = section.get("mode")
    if mode is None:
        mode = "natural"
    if not isinstance(mode, str) or mode not in FOLD_MODES:
        hint = ""
        if isinstance(mode, str):
            close = difflib.get_close_matches(mode.lower(), FOLD_MODES, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SpecError(
            "fold.mode", f"must be one of {', '.join(FOLD_MODES)}, got {_describe(mode)}{hint}"
        )
    gamma = _coefficients(section.get("gamma"), "fold.gamma", size, gamma0, _angle)
    tau = _coefficients(section.get("tau"), "fold.tau", size, 0.0, _torsion_reader(metres))
    lobes = section.get("lobes")
    if lobes is not None and not closed:
        raise SpecError("fold.lobes", "only for a closed crease (crease.closed: true)")
    lobes = DEFAULT_LOBES if lobes is None else _integer(lobes, "fold.lobes", 1, MAX_DEGREE)
    return FoldSpec(mode=mode, gamma=gamma, tau=tau, lobes=lobes)


def _parse_solver(section: Mapping) -> SolverSpec:
    margin = section.get("margin")
    maxiter = section.get("maxiter")
    ftol = section.get("ftol")
    grid_points = section.get("grid_points")
    time_limit = section.get("time_limit")
    limit_value = (DEFAULT_TIME_LIMIT if time_limit is None
                   else _number(time_limit, "solver.time_limit"))
    if not 0 < limit_value <= MAX_TIME_LIMIT:
        raise SpecError("solver.time_limit", f"must be in (0, {MAX_TIME_LIMIT:g}] seconds, "
                        f"got {_exact(limit_value)}")
    tolerances = []
    for key, default in (("tolerance", ENERGY_TOLERANCE), ("angle_tolerance", ANGLE_TOLERANCE)):
        value = section.get(key)
        value = default if value is None else _number(value, f"solver.{key}")
        if not 0 < value < 1:
            raise SpecError(f"solver.{key}", f"must be in (0, 1), got {_exact(value)}")
        tolerances.append(value)
    margin_value = DEFAULT_MARGIN if margin is None else _number(margin, "solver.margin")
    if not margin_value >= 0:
        raise SpecError("solver.margin", f"must be >= 0, got {_exact(margin_value)}")
    ftol_value = DEFAULT_FTOL if ftol is None else _number(ftol, "solver.ftol")
    if not ftol_value > 0:
        raise SpecError("solver.ftol", f"must be > 0, got {_exact(ftol_value)}")
    return SolverSpec(
        margin=margin_value,
        maxiter=(
            DEFAULT_MAXITER
            if maxiter is None
            else _integer(maxiter, "solver.maxiter", 1, MAX_MAXITER)
        ),
        ftol=ftol_value,
        grid_points=(
            DEFAULT_GRID_POINTS
            if grid_points is None
            else _integer(grid_points, "solver.grid_points", 3, MAX_GRID_POINTS)
        ),
        time_limit=limit_value,
        tolerance=tolerances[0],
        angle_tolerance=tolerances[1],
    )


def parse_spec(mapping: Mapping, *, default_name: str = "foldopt",
               base_dir: Path | None = None) -> Spec:
    """Validate a spec mapping (as loaded from YAML) and resolve it.

    Parameters
    ----------
    mapping : Mapping
        The spec as plain data.
    default_name : str, optional
        Name used when the spec has no ``name`` (made file-name safe).

    Returns
    -------
    Spec
        The validated spec with all defaults filled in.

    Raises
    ------
    SpecError
        On the first problem found, naming its key.
    """
    if not isinstance(mapping, Mapping):
        raise SpecError(
            "", f"the spec must be a YAML mapping of sections, got {_describe(mapping)}"
        )
    _check_keys(mapping, list(SCHEMA), "")
    sections: dict[str, dict] = {}
    for name, keys in SCHEMA.items():
        if keys is None:
            continue
        sections[name] = _section(mapping, name)
        _check_keys(sections[name], keys, name)

    spec_name = _parse_name(mapping, default_name)
    unit = _parse_units(mapping, sections)
    metres = unit[1] if unit else None  # per length unit of the spec
    crease = _parse_crease(sections["crease"], metres, base_dir)
    sheet = _parse_sheet(sections["sheet"], metres)
    if unit is None:
        material = _parse_material(sections["material"])
    else:
        values, material_name, described = _parse_physical_material(sections["material"])
        section = dict(sections["material"])
        section["K"] = 0.0  # a placeholder for the check of gamma0; K follows below
        material = _parse_material(section)
    basis = _parse_basis(sections["basis"])
    # a Legendre basis of degree d has d + 1 coefficients; a Fourier basis of d modes 2 d + 1
    top = basis.max_degree if basis.auto else basis.degree
    size = 2 * top + 1 if crease.closed else top + 1
    fold = _parse_fold(sections["fold"], size, material.gamma0, crease.closed, metres)
    if crease.closed and fold.lobes > top:
        raise SpecError("fold.lobes", f"{fold.lobes} torsion lobes need basis.degree >= "
                        f"{fold.lobes} Fourier modes, got {top}")
    solver = _parse_solver(sections["solver"])

    step = (crease.s1 - crease.s0) / (CHECK_POINTS - 1)
    grid = [crease.s0 + i * step for i in range(CHECK_POINTS - 1)] + [crease.s1]
    _check_on_crease(crease.kappa_g, "crease.kappa_g", grid, positive=False)
    length = crease.s1 - crease.s0
    turning = max(abs(v) for v in crease.kappa_g(grid).tolist()) * length
    if turning > MAX_TURNING:
        raise SpecError(
            "crease.kappa_g",
            f"the crease turns by up to {_show(turning)} radians from s0 to s1 "
            f"(max |kappa_g| x (s1 - s0)); at most {MAX_TURNING:g} are accepted",
        )
    twist = sum(abs(c) for c in fold.tau) * length
    if twist > MAX_TURNING:
        raise SpecError(
            "fold.tau",
            f"the torsion turns the crease's frame by up to {_show(twist)} radians from s0 "
            f"to s1 (sum |coefficients| x (s1 - s0)); at most {MAX_TURNING:g} are accepted",
        )
    if sheet.width_left == sheet.width_right and "width" in sections["sheet"]:
        _check_on_crease(sheet.width_left, "sheet.width", grid, positive=True)
    else:
        _check_on_crease(sheet.width_left, "sheet.width_left", grid, positive=True)
        _check_on_crease(sheet.width_right, "sheet.width_right", grid, positive=True)

    units_spec = None
    if unit is not None:
        crease, sheet, material, fold, units_spec = _nondimensional(
            unit[0], sections, crease, sheet, material, fold, values, material_name, grid,
            described)
    creases = _parse_creases(sections["creases"], crease, sheet, material, grid, units_spec)
    if creases is not None and units_spec is not None:  # the spacings as given, and over L
        given = creases.spacing
        system = dataclasses.replace(units_spec.system,
                                     min_width=min(units_spec.system.min_width, *given))
        units_spec = dataclasses.replace(units_spec, system=system, spacing=given)
        creases = dataclasses.replace(
            creases, spacing=tuple(d / units_spec.system.length_scale for d in given))
    return Spec(
        name=spec_name,
        crease=crease,
        sheet=sheet,
        material=material,
        fold=fold,
        basis=basis,
        solver=solver,
        units=units_spec,
        creases=creases,
    )


def _per_crease(value: Any, key: str, count: int, default: float, read,
                per: str = "crease") -> tuple[float, ...]:
    """A number for every crease (or every gap between neighbouring creases: ``per``),
    or a list of ``count``."""
    if value is None:
        return (default,) * count
    if isinstance(value, (list, tuple)):
        if len(value) != count:
            raise SpecError(key, f"needs one value per {per} ({count}), got {len(value)}")
        return tuple(read(item, f"{key}[{i}]") for i, item in enumerate(value))
    return (read(value, key),) * count


def _parse_creases(section: Mapping, crease: CreaseSpec, sheet: SheetSpec,
                   material: MaterialSpec, grid: list[float],
                   units: UnitsSpec | None) -> CreasesSpec | None:
    """The ``creases`` section, or None for one crease (today's single-crease spec).

    With ``units`` the spacings are lengths (a number in the spec's unit, or with its
    own unit), returned in the spec's unit (:func:`parse_spec` divides them by the length
    scale with the other lengths), and ``K`` is the material's for every crease."""
    if not section:
        return None
    count = section.get("count")
    count = 1 if count is None else _integer(count, "creases.count", 1, MAX_CREASES)
    if count == 1:
        return None  # one crease: exactly the single-crease spec
    family = section.get("family", "concentric" if crease.closed else "parallel")
    if family not in CREASE_FAMILIES:
        raise SpecError("creases.family", f"must be one of {', '.join(CREASE_FAMILIES)}, "
                        f"got {_describe(family)}")
    if (family == "concentric") != crease.closed:
        need = "a closed crease (crease.closed: true)" if family == "concentric" else \
            "an open crease"
        raise SpecError("creases.family", f"{family} creases are offsets of {need}")
    spacing = section.get("spacing")
    if spacing is None:
        raise SpecError("creases.spacing", "required: the distance between neighbouring "
                        "creases, a number or a list of count - 1")
    gap = "gap between neighbouring creases"
    if units is None:
        spacings = _per_crease(spacing, "creases.spacing", count - 1, 0.0, _number, gap)
    else:
        metres = units.system.metres_per_unit
        spacings = _per_crease(spacing, "creases.spacing", count - 1, 0.0,
                               lambda v, k: _length(v, k, metres), gap)
    if any(not d > 0 for d in spacings):
        given = spacing if isinstance(spacing, (list, tuple)) else [spacing]
        raise SpecError("creases.spacing", f"every spacing must be > 0, got "
                        f"{', '.join(str(v) for v in given)}")
    for key, width in (("sheet.width_left", sheet.width_left),
                       ("sheet.width_right", sheet.width_right)):
        values = width(grid)
        if np.ptp(values) > 1e-12 * max(1.0, float(np.max(np.abs(values)))):
            raise SpecError(key, "with several creases the bands inside the first and "
                            "outside the last crease are constant widths (numbers)")
    if units is not None and section.get("K") is not None:
        raise SpecError("creases.K", "with units every crease's K follows from the material "
                        "(material.crease_stiffness); per-crease K needs a nondimensional spec")
    K = _per_crease(section.get("K"), "creases.K", count, material.K, _number)
    if any(not k >= 0 for k in K):
        raise SpecError("creases.K", f"every K must be >= 0, got {list(K)}")
    gamma0 = _per_crease(section.get("gamma0"), "creases.gamma0", count, material.gamma0,
                         _angle)
    if any(not 0 < g < math.pi for g in gamma0):
        raise SpecError("creases.gamma0", f"every gamma0 must be in (0, pi), got "
                        f"{list(gamma0)}")
    assignment = section.get("assignment")
    if assignment is None:
        assignment = tuple("MV"[k % 2] for k in range(count))
    else:
        if not isinstance(assignment, (list, tuple)) or len(assignment) != count:
            raise SpecError("creases.assignment", f"a list of {count} 'M' / 'V' (one per "
                            f"crease), got {_describe(assignment)}; left out, the creases "
                            "alternate M, V, M, ... whatever their count")
        assignment = tuple(str(a).upper()[:1] for a in assignment)
        if any(a not in "MV" for a in assignment):
            raise SpecError("creases.assignment", f"each entry is M (mountain) or V (valley), "
                            f"got {list(section.get('assignment'))}")
    return CreasesSpec(count=count, family=family, spacing=spacings, K=K, gamma0=gamma0,
                       assignment=assignment)


def _drawn_over(crease: CreaseSpec, L: float) -> CreaseSpec:
    """A drawn crease (fitted in the spec's length unit) in the model's: its drawn points
    and its smoothing length over ``L``, fitted again. The fit is a function of the
    points and the smoothing as lengths alike, so this is the same curve ``L`` times
    smaller (``tests/test_drawn_units.py``)."""
    from foldopt.curve_fit import CurveError, fit_curve

    curve = crease.curve
    points = np.asarray(curve.points, dtype=float) / L
    try:
        fitted = fit_curve(points, closed=crease.closed, source=curve.source,
                           smoothing=None if curve.smoothing is None else curve.smoothing / L)
    except CurveError as exc:
        raise SpecError("crease.curve", str(exc)) from None
    return CreaseSpec(kappa_g=_DrawnCurvature(fitted), s0=0.0, s1=float(fitted.length),
                      closed=bool(fitted.closed),
                      curve=dataclasses.replace(curve, fitted=fitted, points=points))


def _nondimensional(unit: str, sections: dict[str, dict], crease: CreaseSpec, sheet: SheetSpec,
                    material: MaterialSpec, fold: FoldSpec, values: dict[str, float],
                    material_name: str, grid: list[float], described: str):
    """The model's (nondimensional) sections of a spec with units, and its :class:`UnitsSpec`.

    Lengths are divided by the length scale ``L`` (``units.scale``, default
    the crease length), curvatures and torsions multiplied by it, and ``K``
    follows from the material (:mod:`foldopt.units`, ``docs/units.md``).
    """
    metres = un.LENGTH_UNITS[unit]
    given_scale = sections["units"].get("scale")
    scale = None
    if given_scale is not None:
        scale = _length(given_scale, "units.scale", metres)
        if not scale > 0:
            raise SpecError("units.scale", f"must be a length > 0, got {_exact(scale)}")
    L = scale if scale is not None else crease.s1 - crease.s0
    if crease.curve is not None:
        nd_crease = _drawn_over(crease, L)
    else:
        nd_crease = CreaseSpec(kappa_g=rescaled(crease.kappa_g, L, L), s0=crease.s0 / L,
                               s1=crease.s1 / L, closed=crease.closed)
    _check_bounds(nd_crease.s0, nd_crease.s1)
    nd_sheet = SheetSpec(width_left=rescaled(sheet.width_left, 1.0 / L, L),
                         width_right=rescaled(sheet.width_right, 1.0 / L, L))
    widths = [*sheet.width_left(grid).tolist(), *sheet.width_right(grid).tolist()]
    system = un.UnitSystem(
        length_unit=unit, length_scale=L, thickness=values["thickness"],
        youngs_modulus=values["youngs_modulus"], poisson_ratio=values["poisson_ratio"],
        crease_stiffness=values["crease_stiffness"], gamma0=material.gamma0,
        material=described, min_width=min(widths),
    )
    K = system.K
    if not math.isfinite(K):
        raise SpecError("material.crease_stiffness", f"gives a K that is not finite ({K})")
    written: dict[str, Any] = {"name": material_name} if material_name else {}
    written.update({
        "thickness": f"{values['thickness']!r} m",
        "youngs_modulus": f"{values['youngs_modulus']!r} Pa",
        "poisson_ratio": float(values["poisson_ratio"]),
        "crease_stiffness": f"{values['crease_stiffness']!r} N*m/m",
        "gamma0": float(material.gamma0),
    })
    units_spec = UnitsSpec(
        system=system, scale=scale, kappa_g=crease.kappa_g, s0=crease.s0, s1=crease.s1,
        width_left=sheet.width_left, width_right=sheet.width_right,
        one_width="width" in sections["sheet"] and sections["sheet"]["width"] is not None,
        tau=fold.tau, material=written,
    )
    nd_fold = FoldSpec(mode=fold.mode, gamma=fold.gamma, tau=tuple(c * L for c in fold.tau))
    return nd_crease, nd_sheet, MaterialSpec(K=K, gamma0=material.gamma0), nd_fold, units_spec


# --------------------------------------------------------------------------------------
# YAML and overrides
# --------------------------------------------------------------------------------------


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe loader that refuses duplicate keys in a mapping."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(
                    key_node, yaml.ScalarNode
                ):
                    continue
                key = self.construct_object(key_node)
                try:
                    hash(key)
                except TypeError:  # e.g. "!!set kappa_g:" makes the key a set
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        "found unhashable key",
                        key_node.start_mark,
                    ) from None
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found duplicate key {key!r}",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 reads "1:30" as the base-60 integer 90 and needs a dot in "1e-3";
# numbers here follow YAML 1.2 (decimal, no sexagesimal), so that
# "--set material.K=1:30" is refused instead of silently becoming K = 90.
_INT, _FLOAT = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
_UniqueKeyLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT, _FLOAT)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_UniqueKeyLoader.add_implicit_resolver(
    _INT, re.compile(r"^[-+]?(?:0|[1-9][0-9_]*)$|^0x[0-9a-fA-F_]+$|^0o[0-7_]+$"),
    list("-+0123456789"))
_UniqueKeyLoader.add_implicit_resolver(
    _FLOAT, re.compile(r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9_]+|[0-9][0-9_]*)"
                       r"(?:[eE][-+]?[0-9]+)?$|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"),
    list("-+0123456789."))


def _yaml_depth_check(text: str, where: str) -> None:
    """Refuse deeply nested YAML before composing it (PyYAML composes recursively).

    The event parser is iterative, so this is safe for any nesting.
    """
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                mark = event.start_mark
                raise SpecError(
                    "",
                    f"{where}: YAML nested too deeply at line {mark.line + 1}, column "
                    f"{mark.column + 1} (more than {MAX_YAML_DEPTH} levels)",
                )
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def _yaml_load(text: str, where: str) -> Any:
    if len(text) > MAX_SPEC_BYTES:
        raise SpecError(
            "", f"{where}: too large ({len(text)} characters, at most {MAX_SPEC_BYTES})"
        )
    try:
        _yaml_depth_check(text, where)
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = " ".join(str(getattr(error, "problem", None) or error).split())
        position = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SpecError("", f"{where}: YAML syntax error{position}: {problem}") from None
    except SpecError:
        raise
    except RecursionError:
        raise SpecError("", f"{where}: YAML nested too deeply") from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        problem = _short_text(str(error))
        raise SpecError("", f"{where}: YAML value not readable: {problem}") from None


def _short_text(text: str, limit: int = 120) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def parse_overrides(items: Sequence[str]) -> list[tuple[str, Any]]:
    """Parse ``KEY=VALUE`` override strings, the value as YAML.

    Parameters
    ----------
    items : sequence of str
        E.g. ``["material.K=10", "crease.s=[0, pi/2]"]``.

    Returns
    -------
    list of (str, object)
        Dotted key and parsed value, e.g. ``[("material.K", 10)]``.

    Raises
    ------
    SpecError
        If an item is not ``KEY=VALUE`` or its value is not valid YAML.
    """
    overrides: list[tuple[str, Any]] = []
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise SpecError("", "expected KEY=VALUE, e.g. material.K=10", override=str(item))
        key, _, text = item.partition("=")
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            raise SpecError("", "expected KEY=VALUE, e.g. material.K=10", override=item)
        if not text.strip():
            raise SpecError(key, "empty value", override=item)
        try:
            value = _yaml_load(text, "value")
        except SpecError as error:
            raise SpecError(key, error.problem, override=item) from None
        overrides.append((key, value))
    return overrides


def with_overrides(mapping: Mapping | None, items: Sequence[str], *,
                   default_name: str = "foldopt", base_dir: Path | None = None) -> Spec:
    """The spec ``mapping`` with the ``KEY=VALUE`` overrides ``items`` applied, validated.

    A problem that comes from an override (its text, its key, or the value it sets) is
    a :class:`SpecError` whose ``override`` names it; the others are the spec's own.
    """
    pairs = []
    for item in items:
        key, value = parse_overrides([item])[0]
        try:
            mapping = apply_overrides(mapping, [(key, value)])
        except SpecError as error:
            raise SpecError(error.key, error.problem, override=item) from None
        pairs.append((key, item))
    try:
        return parse_spec(mapping or {}, default_name=default_name, base_dir=base_dir)
    except SpecError as error:
        for key, item in reversed(pairs):  # the last override of a key is what counts
            if _same_entry(error.key, key):
                raise SpecError(error.key, error.problem, override=item) from None
        raise


def _same_entry(problem_key: str, override_key: str) -> bool:
    """Whether a problem at ``problem_key`` lies in what ``override_key`` sets."""
    if not problem_key:
        return False
    return (problem_key == override_key or problem_key.startswith(override_key + ".")
            or problem_key.startswith(override_key + "["))


def apply_overrides(mapping: Mapping | None, overrides: Sequence) -> dict:
    """Set values by dotted path, returning a new mapping.

    Intermediate sections are created as needed. Setting ``sheet.width``
    replaces ``width_left``/``width_right``; setting one side of a sheet given
    by ``width`` keeps ``width`` for the other side.

    Parameters
    ----------
    mapping : Mapping or None
        The spec as loaded from YAML (not modified).
    overrides : sequence
        ``(key, value)`` pairs as from :func:`parse_overrides` (``KEY=VALUE``
        strings are parsed first).

    Returns
    -------
    dict
        A new mapping with the overrides applied.

    Raises
    ------
    SpecError
        For an unknown path (with the nearest known key suggested).
    """
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, Mapping):
        raise SpecError(
            "", f"the spec must be a YAML mapping of sections, got {_describe(mapping)}"
        )
    result = copy.deepcopy(dict(mapping))
    pairs = [
        parse_overrides([item])[0] if isinstance(item, str) else tuple(item) for item in overrides
    ]
    for path, value in pairs:
        parts = str(path).split(".")
        top = parts[0]
        if top not in SCHEMA:
            raise SpecError(top, _suggest(top, list(SCHEMA)))
        keys = SCHEMA[top]
        if len(parts) == 1:
            result[top] = copy.deepcopy(value)
            continue
        inner = SUBSECTIONS.get((top, parts[1])) if len(parts) == 3 else None
        if keys is None or (len(parts) > 2 and inner is None):
            where = top if keys is None else f"{top}.{parts[1]}"
            raise SpecError(str(path), f"unknown key; {where!r} is a value, not a section")
        if inner is not None:  # crease.curve.file: a key of a section in a section
            if parts[2] not in inner:
                raise SpecError(str(path), _suggest(parts[2], inner))
            value = {**_inner_section(result, top, parts[1]), parts[2]: value}
        leaf = parts[1]
        if leaf not in keys:
            raise SpecError(str(path), _suggest(leaf, keys))
        section = result.get(top)
        if section is None:
            section = {}
        elif not isinstance(section, Mapping):
            raise SpecError(top, f"must be a mapping of keys to values, got {_describe(section)}")
        section = dict(section)
        if top == "sheet":
            if leaf == "width":
                section.pop("width_left", None)
                section.pop("width_right", None)
            elif section.get("width") is not None:
                both = section.pop("width")
                section.setdefault("width_left", both)
                section.setdefault("width_right", both)
        section[leaf] = copy.deepcopy(value)
        result[top] = section
    return result


def _inner_section(spec: Mapping, top: str, key: str) -> dict:
    """A copy of the section ``spec[top][key]`` (empty where there is none yet)."""
    section = spec.get(top)
    inner = section.get(key) if isinstance(section, Mapping) else None
    if inner is None:
        return {}
    if not isinstance(inner, Mapping):
        raise SpecError(f"{top}.{key}", f"must be a mapping of keys to values, got "
                        f"{_describe(inner)}")
    return copy.deepcopy(dict(inner))


def spec_from_yaml(
    text: str,
    overrides: Sequence[str] = (),
    *,
    default_name: str = "foldopt",
    source: str = "<spec>",
    base_dir: Path | None = None,
) -> Spec:
    """Parse spec YAML text (e.g. the ``spec_yaml`` attribute of a result file).

    Parameters
    ----------
    text : str
        YAML text.
    overrides : sequence of str, optional
        ``KEY=VALUE`` overrides applied before validation.
    default_name : str, optional
        Name used when the spec has no ``name``.
    source : str, optional
        Where the text came from, for messages.

    Returns
    -------
    Spec
        The validated spec.
    """
    parse_overrides(list(overrides))  # malformed overrides first: before reading the text
    data = _yaml_load(text, source)
    if data is None:
        raise SpecError(
            "", f"{source}: the spec is empty; expected a mapping with crease, sheet, material"
        )
    if not isinstance(data, Mapping):
        raise SpecError(
            "", f"{source}: the spec must be a YAML mapping of sections, got {_describe(data)}"
        )
    return with_overrides(data, list(overrides), default_name=default_name,
                          base_dir=base_dir)


def load_spec(path: str | Path, overrides: Sequence[str] = ()) -> Spec:
    """Read, override and validate a spec file.

    Parameters
    ----------
    path : str or Path
        The YAML spec file; its stem is the default name.
    overrides : sequence of str, optional
        ``KEY=VALUE`` overrides (``--set``), values parsed as YAML.

    Returns
    -------
    Spec
        The validated spec.

    Raises
    ------
    SpecError
        If the file cannot be read, is not valid YAML, or the spec is invalid.
    """
    file = Path(path)
    try:
        if not file.is_file():  # a folder, a FIFO, /dev/zero, ... (is_file follows links)
            if not file.exists():
                raise FileNotFoundError(2, "No such file or directory")
            raise SpecError("", f"cannot read spec file '{file}': not a regular file")
        with open(file, "rb") as handle:
            data = handle.read(MAX_SPEC_BYTES + 1)
        if len(data) > MAX_SPEC_BYTES:
            raise SpecError(
                "", f"cannot read spec file '{file}': larger than {MAX_SPEC_BYTES} bytes"
            )
        text = data.decode("utf-8")
    except OSError as error:
        reason = error.strerror or str(error)
        raise SpecError("", f"cannot read spec file '{file}': {reason}") from None
    except UnicodeDecodeError:
        raise SpecError("", f"cannot read spec file '{file}': not UTF-8 text") from None
    return spec_from_yaml(text, overrides, default_name=file.stem, source=str(file),
                          base_dir=file.parent)
