"""The result of a solve: the one object everything downstream reads.

Plots, exports and the CLI read a :class:`Result` (from memory or from the
HDF5 file written by :mod:`foldopt.store`), never the optimizer's internals.
All arrays of one result share the output grid ``fields.s`` along the crease.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from foldopt.conventions import (
    EXIT_EDGE,
    EXIT_END,
    EXIT_START,
    FLAT,
    FLAT_GAMMA,
    FOLDED,
    NOT_CONVERGED,
    SIDES,
)
from foldopt.convergence import DegreeStudy
from foldopt.units import UnitSystem

__all__ = ["EXIT_EDGE", "EXIT_END", "EXIT_START", "FLAT", "FOLDED", "NOT_CONVERGED", "SIDES"]


@dataclass(frozen=True)
class Energy:
    """Energies of one configuration [Badger 2019 eqs. 19-21]."""

    bending_left: float
    bending_right: float
    crease: float

    @property
    def total(self) -> float:
        """Total energy, Eq. (21)."""
        return self.bending_left + self.bending_right + self.crease

    def as_dict(self) -> dict[str, float]:
        return {
            "bending_left": float(self.bending_left),
            "bending_right": float(self.bending_right),
            "crease": float(self.crease),
            "total": float(self.total),
        }

    def shown(self) -> dict[str, float]:
        """:meth:`as_dict` for printing: a part below ``ROUND_OFF`` of the largest one is
        0 (a zero energy computed in floating point, such as the crease energy of a fold
        at its preset angle ``gamma0``: ``2.6e-26`` of a total of 2.5)."""
        values = self.as_dict()
        largest = max(abs(v) for v in values.values())
        return {k: 0.0 if abs(v) < ROUND_OFF * largest else v for k, v in values.items()}


#: Relative size below which a printed energy is round-off (:meth:`Energy.shown`).
ROUND_OFF = 1e-12


@dataclass(frozen=True)
class SideResult:
    """Per-ruling quantities of one side, on the output grid.

    Attributes
    ----------
    sigma : +1 on the left, -1 on the right.
    beta : ruling angle in (0, pi), from T towards the side.
    v0 : signed distance to the edge of regression [eq. 7]; +-inf exactly where
        ``inv_v0 == 0`` (parallel rulings: a cylinder, no edge of regression).
    inv_v0 : ``1 / v0 = (sigma kappa_g + beta') / sin(beta)``, always finite.
    v_exit : length of the ruling inside the sheet.
    kappa_p : principal curvature on the crease [eq. 13].
    ruling_energy : bending energy density per unit crease length [eq. 23].
    upsilon_exit : normalized coordinate at the exit point [eq. 11].
    exit_through : EXIT_EDGE, EXIT_START or EXIT_END per ruling.
    exit_xy, exit_xyz : exit point in the flat plane (n, 2) and folded (n, 3).
    ruling_xy, ruling_xyz : unit ruling direction, flat (n, 2) and folded (n, 3).
    edge_xy : the free edge chi(s) of this side in the flat plane (n, 2) [eq. 15].
    """

    sigma: int
    beta: np.ndarray
    v0: np.ndarray
    v_exit: np.ndarray
    kappa_p: np.ndarray
    ruling_energy: np.ndarray
    upsilon_exit: np.ndarray
    exit_through: np.ndarray
    exit_xy: np.ndarray
    exit_xyz: np.ndarray
    ruling_xy: np.ndarray
    ruling_xyz: np.ndarray
    edge_xy: np.ndarray
    inv_v0: np.ndarray


def fold_shape(s: np.ndarray, gamma: np.ndarray, tau: np.ndarray) -> dict[str, float]:
    """The fold's shape from its fields on a grid ``s``: ``gamma_min``, ``gamma_mean``
    (the arc-length mean, trapezoid rule), ``gamma_max``; ``tau_max_abs`` (largest
    ``|tau|``) and ``tau_max_abs_s`` (where). :meth:`Configuration.shape` adds the
    planar deviation, which needs the folded crease."""
    s = np.asarray(s, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    tau = np.abs(np.asarray(tau, dtype=float))
    i = int(np.argmax(tau))
    return {
        "gamma_min": float(gamma.min()),
        "gamma_mean": float(0.5 * np.sum((gamma[1:] + gamma[:-1]) * np.diff(s))
                            / (s[-1] - s[0])),
        "gamma_max": float(gamma.max()),
        "tau_max_abs": float(tau[i]),
        "tau_max_abs_s": float(s[i]),
    }


def outcome(converged: bool, gamma_max: float) -> str:
    """:attr:`Result.status` from whether the solve converged and the largest fold angle
    on the output grid: flat when it is at most ``FLAT_GAMMA`` all along the crease."""
    if not converged:
        return NOT_CONVERGED
    return FLAT if not gamma_max > FLAT_GAMMA else FOLDED


@dataclass(frozen=True)
class Fields:
    """Crease quantities on the output grid.

    ``crease_xy`` is the flat crease f(s), ``crease_xyz`` the folded crease,
    ``frame_xyz`` its Frenet frame (n, 3, 3) with rows T, n, b.
    """

    s: np.ndarray
    tau: np.ndarray
    gamma: np.ndarray
    kappa_g: np.ndarray
    kappa_n: np.ndarray
    crease_xy: np.ndarray
    crease_xyz: np.ndarray
    frame_xyz: np.ndarray


@dataclass(frozen=True)
class Configuration:
    """One fold state: coefficients, energies, and everything on the grid."""

    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    energy: Energy
    fields: Fields
    left: SideResult
    right: SideResult

    def side(self, name: str) -> SideResult:
        return {"left": self.left, "right": self.right}[name]

    @property
    def folded(self) -> np.ndarray:
        """Per grid point, whether the sheet is folded there: ``|gamma| > FLAT_GAMMA``
        (a valley crease of a pattern folds the other way: its ``gamma`` is negative).

        Where the fold angle sits at the optimizer's lower bound the sheet is unfolded
        (``gamma = 0`` is the flat sheet: ``kappa_n = 0``) and it has no rulings.
        """
        return np.abs(np.asarray(self.fields.gamma, dtype=float)) > FLAT_GAMMA

    @property
    def flat(self) -> bool:
        """Whether the sheet is unfolded all along the crease (see :attr:`folded`)."""
        return not bool(np.any(self.folded))

    def planar_deviation(self) -> np.ndarray:
        """Distance of each point of the folded crease from the crease's best-fit plane
        (the plane of least squares, by SVD) [Badger 2019 Figs. 6, 8]."""
        pts = np.asarray(self.fields.crease_xyz, dtype=float)
        centred = pts - pts.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        return np.abs(centred @ vt[-1])

    def shape(self) -> dict[str, float]:
        """What shape the fold settles into, in numbers (the summary's ``shape``).

        ``gamma_min``, ``gamma_mean`` (the arc-length mean), ``gamma_max`` of the fold
        angle; ``tau_max_abs``, the largest torsion ``|tau|``, and ``tau_max_abs_s``,
        where it is; ``planar_deviation_max``, how far the folded crease leaves its
        best-fit plane (0 for a planar crease).
        """
        f = self.fields
        return {**fold_shape(f.s, f.gamma, f.tau),
                "planar_deviation_max": float(self.planar_deviation().max())}


@dataclass(frozen=True)
class CreaseResult:
    """One crease of a pattern of several (``docs/multi-crease.md``): its fold and its
    planar-uniform baseline on its own grid, its own ``K``, ``gamma0``, mountain/valley
    ``assignment`` (``sign``: its fold direction relative to crease 0) and ``offset``
    (distance from crease 0 along crease 0's right normal). Its ``energy`` counts its
    right side, its crease and, of its left side, what no other crease covers."""

    index: int
    assignment: str
    sign: int
    offset: float
    K: float
    gamma0: float
    solution: Configuration
    baseline: Configuration

    def unsigned(self) -> CreaseResult:
        """This crease with its fold angle unsigned (``sign * gamma`` in its solution and
        baseline: positive for mountain and valley alike), as pages and tables show it."""
        if self.sign >= 0:
            return self

        def flip(config: Configuration) -> Configuration:
            f = config.fields
            return dataclasses.replace(config, fields=dataclasses.replace(f, gamma=-f.gamma))

        return dataclasses.replace(self, sign=1, solution=flip(self.solution),
                                   baseline=flip(self.baseline))

    def shape(self) -> dict[str, float]:
        """:meth:`Configuration.shape` of the crease's fold, its fold angle unsigned
        (:meth:`unsigned`)."""
        return self.unsigned().solution.shape()


def pattern_shape(creases: tuple[CreaseResult, ...]) -> dict[str, float]:
    """The shape numbers of a pattern, over every crease (:meth:`CreaseResult.shape`):
    the smallest and largest fold angle, its arc-length mean over all the creases'
    length, the largest torsion, where it is (``tau_max_abs_s``) and on which crease
    (``tau_max_abs_crease``), and the largest planar deviation of any crease."""
    shapes = [c.shape() for c in creases]
    lengths = [float(c.solution.fields.s[-1] - c.solution.fields.s[0]) for c in creases]
    k = int(np.argmax([sh["tau_max_abs"] for sh in shapes]))
    return {
        "gamma_min": min(sh["gamma_min"] for sh in shapes),
        "gamma_mean": float(sum(sh["gamma_mean"] * n for sh, n in zip(shapes, lengths,
                                                                        strict=True))
                            / sum(lengths)),
        "gamma_max": max(sh["gamma_max"] for sh in shapes),
        "tau_max_abs": shapes[k]["tau_max_abs"],
        "tau_max_abs_s": shapes[k]["tau_max_abs_s"],
        "tau_max_abs_crease": int(creases[k].index),
        "planar_deviation_max": max(sh["planar_deviation_max"] for sh in shapes),
    }


@dataclass(frozen=True)
class Strip:
    """One strip of the flat sheet (``docs/contract.md``, result format 2): the ruled
    region of ``side`` of crease ``crease``. Strip 0 is the band inside (left of) crease
    0, strip ``k`` (``1 <= k <= m``) lies between creases ``k - 1`` and ``k`` and is
    spanned by crease ``k - 1``'s right rulings, strip ``m + 1`` is the band outside
    (right of) the last crease. ``bounded_by`` are the creases on either side (-1: the
    sheet's edge)."""

    index: int
    crease: int
    side: str
    bounded_by: tuple[int, int]
    rulings: SideResult

    @property
    def kind(self) -> str:
        return "band" if -1 in self.bounded_by else "between"


def pattern_creases(result: Result) -> tuple[CreaseResult, ...]:
    """Every crease of ``result``: its ``creases``, or for a single-crease result that one
    crease as crease 0 (sign +1, offset 0, the result's ``K`` and ``gamma0``, mountain or
    valley as its fold is seen from +z: :func:`valley_along`)."""
    if result.creases:
        return result.creases
    valley = bool(np.mean(valley_along(result.solution)) >= 0.5)
    return (CreaseResult(0, "V" if valley else "M", 1, 0.0, float(result.K), float(result.gamma0),
                         result.solution, result.baseline),)


def crease_rows(result: Result) -> list[dict[str, Any]]:
    """One row per crease of a pattern (``foldopt info`` and the report page): ``index``,
    arc-length range ``s0``, ``s1``, ``closed``, ``assignment`` (M/V), the unsigned fold
    angle's ``gamma_min``, ``gamma_mean`` (arc-length mean) and ``gamma_max``,
    ``tau_max_abs``, ``share``, its part of the pattern's total energy
    (``CreaseResult.solution.energy``; NaN when the total is 0), and ``seam_gap``: on a
    closed crease the distance between the two ends of its folded 3-D curve
    (``crease_xyz``), 0 for a fold that closes (crease 0 closes by a constraint of the
    solve, a later circle only as well as its series follows the strip before it,
    ``docs/multi-crease.md``); NaN on an open crease."""
    total = result.energy.total
    rows = []
    for c in pattern_creases(result):
        f = c.solution.fields
        shape = c.shape()
        rows.append({
            "index": c.index, "s0": float(f.s[0]), "s1": float(f.s[-1]),
            "closed": bool(result.closed), "assignment": c.assignment,
            **{k: shape[k] for k in ("gamma_min", "gamma_mean", "gamma_max", "tau_max_abs")},
            "share": c.solution.energy.total / total if total else float("nan"),
            "seam_gap": (float(np.linalg.norm(f.crease_xyz[-1] - f.crease_xyz[0]))
                         if result.closed else float("nan")),
        })
    return rows


def crease_view(result: Result, crease: CreaseResult, *, unsigned: bool = False) -> Result:
    """``result`` seen as the single-crease result of ``crease`` (its fold, baseline,
    ``K`` and ``gamma0``): what a figure, mesh or page of one crease takes; ``unsigned``:
    with its fold angle unsigned (:meth:`CreaseResult.unsigned`), as a page shows it."""
    if unsigned:
        crease = crease.unsigned()
    return dataclasses.replace(result, solution=crease.solution, baseline=crease.baseline,
                               K=crease.K, gamma0=crease.gamma0, creases=())


def strips(result: Result, configuration: str = "solution") -> tuple[Strip, ...]:
    """The strips of ``result``'s sheet in order from inside to outside (see
    :class:`Strip`), from ``configuration`` (``"solution"`` or ``"baseline"``) of each
    crease; a single crease has two, its left and its right side."""
    cs = pattern_creases(result)
    m = len(cs) - 1
    out = [Strip(0, 0, "left", (-1, 0), getattr(cs[0], configuration).left)]
    for k, c in enumerate(cs):
        out.append(Strip(k + 1, k, "right", (k, k + 1 if k < m else -1),
                         getattr(c, configuration).right))
    return tuple(out)


@dataclass(frozen=True)
class Crossing:
    """Where the rulings of a strip cross inside the flat sheet: an edge of regression
    the optimizer's constraint (``upsilon_exit >= margin`` at the quadrature nodes) did
    not see between its nodes. ``s`` is on crease ``crease``; ``upsilon`` the smallest
    ``upsilon_exit`` of the strip on the output grid (negative: a ruling past its edge
    of regression)."""

    strip: int
    crease: int
    side: str
    s: float
    upsilon: float

    def describe(self) -> str:
        return (f"crease {self.crease}'s {self.side} side: its rulings cross inside the sheet "
                f"near s = {self.s:.4g} (smallest upsilon on the output grid "
                f"{self.upsilon:.3g}): an edge of regression between the quadrature nodes, "
                f"where the fold is not a fold of the sheet; raise basis.nodes (and "
                f"solver.grid_points to see it)")


def _segments_cross(p0: np.ndarray, d0: np.ndarray, p1: np.ndarray, d1: np.ndarray,
                    tol: float = 1e-9) -> np.ndarray:
    """Whether segments ``p0 + a d0`` and ``p1 + b d1`` (rows) cross at ``0 < a, b < 1``."""
    det = d0[:, 0] * (-d1[:, 1]) - d0[:, 1] * (-d1[:, 0])
    r = p1 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (r[:, 0] * (-d1[:, 1]) - r[:, 1] * (-d1[:, 0])) / det
        b = (d0[:, 0] * r[:, 1] - d0[:, 1] * r[:, 0]) / det
    return (np.abs(det) > 0) & (a > tol) & (a < 1 - tol) & (b > tol) & (b < 1 - tol)


def crossed_rulings(result: Result) -> list[Crossing]:
    """The strips of ``result``'s solution whose rulings cross inside the flat sheet, on
    its output grid: a ruling past its edge of regression (``upsilon_exit < 0``) or two
    neighbouring rulings that meet before their exits (the edge of regression crossed
    between two grid points). Empty for a valid fold. Independent of the optimizer:
    from the flat rulings alone (their feet on the crease and their exits)."""
    cs = pattern_creases(result)
    out = []
    for st in strips(result):
        r = st.rulings
        foot = cs[st.crease].solution.fields.crease_xy
        s = cs[st.crease].solution.fields.s
        d = r.exit_xy - foot
        # a ruling of no length is no ruling; at an inflection (kappa_g = 0) a grid point's
        # ruling is a 0/0 limit (upsilon non-finite or huge, its direction a guess)
        kappa = cs[st.crease].solution.fields.kappa_g
        long = ((np.linalg.norm(d, axis=1) > 1e-12) & (np.abs(kappa) > 1e-9)
                & np.isfinite(r.upsilon_exit) & (np.abs(r.upsilon_exit) < 1e6))
        cross = np.zeros(s.size, dtype=bool)
        both = long[:-1] & long[1:]
        cross[:-1] = both & _segments_cross(foot[:-1], d[:-1], foot[1:], d[1:])
        bad = cross | (long & (r.upsilon_exit < 0))
        if bad.any():
            i = int(np.argmax(bad))
            out.append(Crossing(st.index, st.crease, st.side, float(s[i]),
                                float(np.min(r.upsilon_exit[long], initial=np.inf))))
    return out


def valley_along(config: Configuration) -> np.ndarray:
    """Per grid point, whether the crease of ``config`` is a valley seen from +z (the side
    the flat pattern is drawn on, x right, y up): the right flap lies on the top side of
    the left flap, ``det(T, U_L, U_R) > 0`` with ``U`` the unit direction into each flap
    normal to the tangent ``T``."""
    T = config.fields.frame_xyz[:, 0]

    def into(side: SideResult) -> np.ndarray:
        d = side.ruling_xyz - np.einsum("ij,ij->i", side.ruling_xyz, T)[:, None] * T
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)

    return np.einsum("ij,ij->i", T, np.cross(into(config.left), into(config.right))) >= 0


def arrivals_on(crease_xy: np.ndarray, s: np.ndarray, points: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Where flat ``points`` (n, 2) lie along a flat crease polyline ``crease_xy`` sampled
    at ``s``: the arc-length parameter of the nearest point of the polyline (linear
    between samples) and the distance to it."""
    a, b = crease_xy[:-1], crease_xy[1:]
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    q = np.asarray(points, dtype=float)[:, None, :]
    t = np.clip(np.einsum("kij,ij->ki", q - a[None], ab) / ab2[None], 0.0, 1.0)
    dist = np.linalg.norm(q - (a[None] + t[..., None] * ab[None]), axis=2)
    j = np.argmin(dist, axis=1)
    rows = np.arange(len(j))
    tj = t[rows, j]
    return s[j] + tj * (s[j + 1] - s[j]), dist[rows, j]


@dataclass(frozen=True)
class DrawnCurve:
    """Where a drawn crease came from and how it was fitted (``docs/drawn-creases.md``).

    ``file``, ``element``, ``unit`` and ``smoothing`` are the spec's ``crease.curve``
    (``file`` resolved to where it was when solved; ``smoothing`` None: chosen
    automatically); ``source`` says what was read; ``fit`` is
    :meth:`foldopt.curve_fit.FittedCurve.summary` (``length``, ``closed``,
    ``reoriented``, ``smoothing`` used, ``residual_rms``, ``residual_max``,
    ``n_points``, ``modes``, ``parameter``; lengths in model units); ``points`` the
    drawn points (k, 2) as read, in model units on the flat sheet (y up), so that a
    figure can draw them under the fitted crease without the file.
    """

    file: str
    source: str
    element: str | None
    unit: float
    smoothing: float | None
    fit: dict[str, Any]
    points: np.ndarray = field(repr=False)

    @property
    def name(self) -> str:
        """The file's name, without its folder."""
        return self.file.replace("\\", "/").rsplit("/", 1)[-1]

    def summary(self) -> dict[str, Any]:
        """The JSON summary's ``curve``: the source as the spec gave it and the ``fit``."""
        return {"file": self.file, "source": self.source, "element": self.element,
                "unit": float(self.unit), "smoothing": self.smoothing,
                "fit": {k: (v.item() if isinstance(v, np.generic) else v)
                        for k, v in self.fit.items()}}


@dataclass(frozen=True)
class OptimizerReport:
    """How the optimizer ended; ``constraint_margin`` is min upsilon_exit reached."""

    success: bool
    message: str
    iterations: int
    evaluations: int
    seconds: float
    constraint_margin: float
    margin_required: float = 0.0


@dataclass(frozen=True)
class Result:
    """A solved fold, its planar-uniform baseline and the run's metadata.

    Arrays and energies are nondimensional (the model's); ``units`` (None for
    a nondimensional spec) says what they are physically: see
    :func:`physical_units` and :func:`in_physical_units`.
    """

    name: str
    mode: str
    s0: float
    s1: float
    K: float
    gamma0: float
    solution: Configuration
    baseline: Configuration
    optimizer: OptimizerReport
    spec_yaml: str = ""
    metadata: dict[str, str] = field(default_factory=dict)
    #: the basis the coefficients belong to (:meth:`foldopt.basis.Basis.attrs`)
    basis: dict[str, Any] = field(default_factory=dict)
    units: UnitSystem | None = None
    #: a closed crease: ``[s0, s1]`` is one loop, the grid's last point is its first
    closed: bool = False
    #: the basis degree and the estimate of its truncation error, when there is one
    #: (``basis.degree: auto`` or ``--check-degree``; :mod:`foldopt.convergence`)
    degree: DegreeStudy | None = None
    #: several creases: every crease (crease 0's fold is also ``solution``); () for one
    creases: tuple[CreaseResult, ...] = ()
    #: a drawn crease: the curve it was fitted to and the fit (``/curve``), else None
    curve: DrawnCurve | None = None

    @property
    def energy(self) -> Energy:
        """The fold's energies (of all the creases of a pattern)."""
        if self.creases:
            return _sum_energies([c.solution.energy for c in self.creases])
        return self.solution.energy

    @property
    def baseline_energy(self) -> Energy:
        """The planar-uniform baseline's energies (of all the creases of a pattern)."""
        if self.creases:
            return _sum_energies([c.baseline.energy for c in self.creases])
        return self.baseline.energy

    @property
    def basis_degree(self) -> int:
        """The degree of the basis as the spec names it (``basis.degree``; the
        harmonics of a closed crease's Fourier basis)."""
        return int(self.basis.get("degree", self.basis.get("modes", -1)))

    @property
    def reduction(self) -> float:
        """``1 - total / baseline total`` (0 when the baseline energy is 0)."""
        base = self.baseline_energy.total
        return float(1.0 - self.energy.total / base) if base != 0 else 0.0

    @property
    def reduction_note(self) -> str:
        """What the reduction means where it needs saying (empty otherwise): a closed
        crease's planar-uniform fold does not close, so it is a reference only (the CLI
        and the report page print this)."""
        if not self.closed:
            return ""
        return ("a folded closed crease cannot be planar: the planar-uniform fold does not "
                "close, and is a reference only")

    @property
    def baseline_ratio(self) -> float | None:
        """For a closed crease (whose planar-uniform fold does not close, so that the
        folded crease's energy is mostly above it): how many times the planar-uniform
        energy the solution's is; None for an open crease (or a baseline energy of 0),
        which compares by :attr:`reduction`."""
        base = self.baseline_energy.total
        return float(self.energy.total / base) if self.closed and base > 0 else None

    @property
    def against_baseline(self) -> str:
        """The solution's energy against the planar-uniform fold's, as the summary and the
        report page print it: the reduction in percent, or :attr:`baseline_ratio`."""
        ratio = self.baseline_ratio
        if ratio is not None:
            return f"{ratio:.3g} times the planar-uniform energy"
        return f"{100 * self.reduction:.2f} %"

    @property
    def converged(self) -> bool:
        return bool(self.optimizer.success)

    @property
    def status(self) -> str:
        """The outcome: ``"folded"`` (converged, a fold), ``"flat"`` (converged, but the
        sheet relaxes flat: its fold angle is at the lower bound all along the crease,
        so there is no fold and no ruling field) or ``"not converged"``."""
        if not self.converged:
            return NOT_CONVERGED
        flat = (all(c.solution.flat for c in self.creases) if self.creases
                else self.solution.flat)
        return FLAT if flat else FOLDED

    def shape(self) -> dict[str, float]:
        """The shape numbers (``/shape``, the summary's ``shape``): the solution's
        (:meth:`Configuration.shape`) or, with several creases, the whole pattern's
        (:func:`pattern_shape`, which adds ``tau_max_abs_crease``)."""
        if self.creases:
            return pattern_shape(self.creases)
        shape = self.solution.shape()
        return {**{k: v for k, v in shape.items() if k != "planar_deviation_max"},
                "tau_max_abs_crease": 0,
                "planar_deviation_max": shape["planar_deviation_max"]}

    def shape_summary(self) -> dict[str, float | str]:
        """:attr:`status` and :meth:`shape` in one flat mapping (what a sweep records
        per point)."""
        return {"status": self.status, **self.shape()}

    def summary(self, output: str = "") -> dict:
        """The contract's JSON summary."""
        return {
            "name": self.name,
            "output": output,
            "mode": self.mode,
            "status": self.status,
            "shape": self.shape(),
            "energy": self.energy.as_dict(),
            "baseline": {"energy": self.baseline_energy.as_dict()},
            "reduction": self.reduction,
            "optimizer": {
                "success": bool(self.optimizer.success),
                "message": self.optimizer.message,
                "iterations": int(self.optimizer.iterations),
                "evaluations": int(self.optimizer.evaluations),
                "seconds": float(self.optimizer.seconds),
            },
            "upsilon_exit_min": float(self.optimizer.constraint_margin),
            "basis": {"kind": self.basis.get("kind", "legendre"),
                      "degree": self.basis_degree,
                      "closed": bool(self.closed)},
            **({"degree_study": self.degree.as_dict()} if self.degree is not None else {}),
            **({"curve": self.curve.summary()} if self.curve is not None else {}),
            **_units_summary(self),
        }


def _sum_energies(parts: list[Energy]) -> Energy:
    return Energy(sum(e.bending_left for e in parts), sum(e.bending_right for e in parts),
                  sum(e.crease for e in parts))


def physical_units(result: Result) -> UnitSystem | None:
    """The unit system of ``result``: its ``units``, else the one its spec implies.

    A result from :func:`foldopt.pipeline.run` carries its spec's YAML but no
    ``units``; this reads them from the spec (once per spec text).
    """
    if result.units is not None:
        return result.units
    if not re.search(r"^units:", result.spec_yaml, re.MULTILINE):
        return None  # a nondimensional spec: no parse needed (nor a drawn curve's file)
    return _units_of_spec(result.spec_yaml)


def _physical_side(side: SideResult, L: float, per_length_energy: float) -> SideResult:
    from dataclasses import replace

    return replace(
        side, v0=side.v0 * L, inv_v0=side.inv_v0 / L, v_exit=side.v_exit * L,
        kappa_p=side.kappa_p / L, ruling_energy=side.ruling_energy * per_length_energy,
        exit_xy=side.exit_xy * L, exit_xyz=side.exit_xyz * L, edge_xy=side.edge_xy * L,
    )


def _physical_configuration(config: Configuration, system: UnitSystem) -> Configuration:
    from dataclasses import replace

    L = system.length_scale
    f = config.fields
    fields = replace(f, s=f.s * L, tau=f.tau / L, kappa_g=f.kappa_g / L, kappa_n=f.kappa_n / L,
                     crease_xy=f.crease_xy * L, crease_xyz=f.crease_xyz * L)
    e = config.energy
    energy = Energy(system.energy(e.bending_left), system.energy(e.bending_right),
                    system.energy(e.crease))
    # ruling energy: nondimensional energy per nondimensional crease length ->
    # joules per length unit of crease
    density = system.energy_scale / L
    return replace(config, tau_coeffs=config.tau_coeffs / L, energy=energy, fields=fields,
                   left=_physical_side(config.left, L, density),
                   right=_physical_side(config.right, L, density))


def in_physical_units(result: Result) -> Result:
    """``result`` in its physical units, for figures and workshop files.

    Lengths (``s``, positions, ``v0``, ``v_exit``, ...) in the spec's length
    unit, curvatures and torsion per length unit, energies in joules and the
    ruling energy in joules per length unit; angles and ``upsilon`` as they
    are. The copy's ``units`` is set and its ``metadata["arrays"]`` is
    ``"physical"``. A result without units comes back unchanged.
    """
    from dataclasses import replace

    system = physical_units(result)
    if system is None or result.metadata.get("arrays") == "physical":
        return result
    L = system.length_scale
    creases = tuple(
        replace(c, offset=c.offset * L, solution=_physical_configuration(c.solution, system),
                baseline=_physical_configuration(c.baseline, system))
        for c in result.creases)
    return replace(
        result, s0=result.s0 * L, s1=result.s1 * L,
        solution=_physical_configuration(result.solution, system),
        baseline=_physical_configuration(result.baseline, system), creases=creases,
        metadata={**result.metadata, "arrays": "physical"}, units=system,
        curve=None if result.curve is None else replace(
            result.curve, points=result.curve.points * L,
            fit={k: v * L if k in _FIT_LENGTHS else v for k, v in result.curve.fit.items()}),
    )


#: The lengths among a drawn crease's fit numbers (:attr:`DrawnCurve.fit`).
_FIT_LENGTHS = ("length", "smoothing", "residual_rms", "residual_max")


def length_unit(result: Result) -> str | None:
    """The length unit of ``result``'s arrays: the spec's unit for a result from
    :func:`in_physical_units`, None where they are nondimensional."""
    if result.metadata.get("arrays") == "physical" and result.units is not None:
        return result.units.length_unit
    return None


@functools.lru_cache(maxsize=64)
def _units_of_spec(spec_yaml: str) -> UnitSystem | None:
    from foldopt.spec import SpecError, spec_from_yaml

    try:
        spec = spec_from_yaml(spec_yaml)
    except SpecError:
        return None
    return spec.units.system if spec.units is not None else None


def _units_summary(result: Result) -> dict:
    """The JSON summary's additions for a result with units (contract: ``units``,
    ``energy_J``, ``baseline.energy_J``)."""
    system = physical_units(result)
    if system is None:
        return {}
    joules = {k: system.energy(v) for k, v in result.energy.as_dict().items()}
    base = {k: system.energy(v) for k, v in result.baseline_energy.as_dict().items()}
    return {"units": system.summary(), "energy_J": joules, "baseline_energy_J": base}
