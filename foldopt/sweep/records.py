"""What a sweep knows about its points: one row per finished point, and the state of all.

- :class:`PointRow`: what a finished point contributes to the summaries (from a
  full :class:`~foldopt.result.Result`, or computed directly by a compact sweep).
- :class:`Records`: the state of every point, column by column (a few hundred
  bytes a point: a sweep of 10,000 points holds no result in memory).
- :class:`PointRecord`: one point's state as an object (for progress and reports).
- :class:`SweepReport`: how a sweep ended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from foldopt.conventions import FREE_FIELDS

if TYPE_CHECKING:
    from foldopt.convergence import DegreeStudy
    from foldopt.result import Result
    from foldopt.sweep.plan import Point, SweepPlan

#: Point states.
PENDING, DONE, NOT_CONVERGED, FAILED = "pending", "done", "not converged", "failed"
STATUS_CODES = {PENDING: 0, DONE: 1, NOT_CONVERGED: 2, FAILED: 3}
_STATUS_NAME = {code: name for name, code in STATUS_CODES.items()}

#: Which start coefficients a warm start may set, per fold mode (``uniform``
#: keeps the spec's fold angle: it is part of the problem there).
WARM_KEYS = FREE_FIELDS

ENERGY_PARTS = ("bending_left", "bending_right", "crease", "total")
#: The shape numbers of a point besides ``gamma_min`` / ``gamma_max``
#: (:func:`foldopt.result.fold_shape`).
SHAPE_NUMBERS = ("gamma_mean", "tau_max_abs", "tau_max_abs_s")
#: The basis degree of a point and the estimate of its truncation error
#: (:class:`foldopt.convergence.DegreeStudy`): the errors and ``degree_converged``
#: (1 or 0) are NaN where the point has no estimate (a fixed degree).
DEGREE_NUMBERS = ("degree", "degree_energy_error", "degree_energy_error_relative",
                  "degree_gamma_error", "degree_beta_error", "degree_converged")

#: The numbers :class:`Records` keeps per point, one column each.
NUMBERS = (
    *(f"energy/{p}" for p in ENERGY_PARTS), *(f"baseline/{p}" for p in ENERGY_PARTS),
    "reduction", "gamma_min", "gamma_max", "upsilon_min", "beta_left_min", "beta_left_max",
    "beta_right_min", "beta_right_max", "solve_seconds", "seconds",
    *SHAPE_NUMBERS, *DEGREE_NUMBERS, "energy_scale",
)
_COLUMN = {name: i for i, name in enumerate(NUMBERS)}


def degree_numbers(degree: int, study: DegreeStudy | None) -> dict[str, float]:
    """A point's :data:`DEGREE_NUMBERS`: its basis ``degree`` and, when it has a degree
    ``study``, the study's error estimates and whether it converged."""
    out = dict.fromkeys(DEGREE_NUMBERS, math.nan)
    out["degree"] = float(degree)
    if study is not None:
        out.update(degree_energy_error=study.energy_error,
                   degree_energy_error_relative=study.energy_error_relative,
                   degree_gamma_error=study.gamma_error, degree_beta_error=study.beta_error,
                   degree_converged=float(study.converged))
    return out


def reduction(energy: dict[str, float], baseline: dict[str, float]) -> float:
    """``1 - total / baseline total`` (0 when the baseline energy is 0), as ``Result.reduction``."""
    base = baseline["total"]
    return float(1.0 - energy["total"] / base) if base != 0 else 0.0


@dataclass(frozen=True)
class PointRow:
    """A finished point's numbers: the summaries' row, and a compact sweep's whole record."""

    converged: bool
    message: str
    energy: dict[str, float]
    baseline: dict[str, float]
    reduction: float
    gamma_min: float
    gamma_max: float
    upsilon_min: float
    iterations: int
    evaluations: int
    solve_seconds: float
    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    beta_left: np.ndarray
    beta_right: np.ndarray
    gamma_mean: float = math.nan
    tau_max_abs: float = math.nan
    tau_max_abs_s: float = math.nan
    degree: float = math.nan
    degree_energy_error: float = math.nan
    degree_energy_error_relative: float = math.nan
    degree_gamma_error: float = math.nan
    degree_beta_error: float = math.nan
    degree_converged: float = math.nan
    #: joules per model energy unit (``B/2``, :attr:`foldopt.units.UnitSystem.energy_scale`)
    #: of a spec with units, NaN for a nondimensional one: a sweep over the thickness or
    #: the modulus changes it from point to point, so energies compare in joules only
    energy_scale: float = math.nan

    @property
    def outcome(self) -> str:
        """``folded``, ``flat`` or ``not converged`` (:attr:`foldopt.result.Result.status`)."""
        from foldopt.result import outcome

        return outcome(self.converged, self.gamma_max)

    @property
    def t(self) -> np.ndarray:
        """The normalized arc length ``(s - s0) / (s1 - s0)`` of the beta arrays."""
        return np.linspace(0.0, 1.0, self.beta_left.size)

    @classmethod
    def from_result(cls, result: Result) -> PointRow:
        from foldopt.result import physical_units

        sol = result.solution
        shape = result.shape()
        system = physical_units(result)
        return cls(
            converged=result.converged,
            message="" if result.converged else result.optimizer.message,
            energy=result.energy.as_dict(), baseline=result.baseline_energy.as_dict(),
            reduction=result.reduction, gamma_min=shape["gamma_min"],
            gamma_max=shape["gamma_max"],
            upsilon_min=float(result.optimizer.constraint_margin),
            iterations=int(result.optimizer.iterations),
            evaluations=int(result.optimizer.evaluations),
            solve_seconds=float(result.optimizer.seconds),
            tau_coeffs=np.asarray(sol.tau_coeffs, dtype=float),
            gamma_coeffs=np.asarray(sol.gamma_coeffs, dtype=float),
            beta_left=np.asarray(sol.left.beta, dtype=float),
            beta_right=np.asarray(sol.right.beta, dtype=float),
            **{name: shape[name] for name in SHAPE_NUMBERS},
            **degree_numbers(result.basis_degree, result.degree),
            energy_scale=math.nan if system is None else float(system.energy_scale),
        )

    def numbers(self) -> np.ndarray:
        """The row's :data:`NUMBERS` (``seconds``, the point's time in its worker, left
        NaN: the sweep measures it; ``solve_seconds`` is the optimizer's)."""
        out = np.full(len(NUMBERS), math.nan)
        for p in ENERGY_PARTS:
            out[_COLUMN[f"energy/{p}"]] = self.energy[p]
            out[_COLUMN[f"baseline/{p}"]] = self.baseline[p]
        for name in ("reduction", "gamma_min", "gamma_max", "upsilon_min", "solve_seconds",
                     *SHAPE_NUMBERS, *DEGREE_NUMBERS, "energy_scale"):
            out[_COLUMN[name]] = getattr(self, name)
        for side in ("left", "right"):
            beta = getattr(self, f"beta_{side}")
            out[_COLUMN[f"beta_{side}_min"]] = beta.min()
            out[_COLUMN[f"beta_{side}_max"]] = beta.max()
        return out


class Band:
    """The smallest and largest ruling angle of every finished point along the crease."""

    def __init__(self, points: int) -> None:
        self.t = np.linspace(0.0, 1.0, points)
        self.low = {side: np.full(points, np.inf) for side in ("left", "right")}
        self.high = {side: np.full(points, -np.inf) for side in ("left", "right")}
        self.count = 0

    def add(self, row: PointRow) -> None:
        for side in ("left", "right"):
            beta = getattr(row, f"beta_{side}")
            if beta.size != self.t.size:
                beta = np.interp(self.t, row.t, beta)
            np.minimum(self.low[side], beta, out=self.low[side])
            np.maximum(self.high[side], beta, out=self.high[side])
        self.count += 1


class Coefficients:
    """Every finished point's ``tau`` and ``gamma`` coefficients, as two NaN-padded tables
    of one row a point (the basis size may vary from point to point, as with
    ``basis.degree: auto``; a table widens when a larger one arrives). About 130 bytes a
    point at degree 6, where one pair of arrays per point in a dict took about 450."""

    def __init__(self, points: int) -> None:
        self.sizes = np.zeros((points, 2), dtype=np.int64)
        self.has = np.zeros(points, dtype=bool)
        self.tables = [np.full((points, 0), math.nan), np.full((points, 0), math.nan)]

    def set(self, k: int, tau: np.ndarray, gamma: np.ndarray) -> None:
        for which, values in enumerate((tau, gamma)):
            c = np.asarray(values, dtype=float).ravel()
            table = self.tables[which]
            if c.size > table.shape[1]:
                wider = np.full((table.shape[0], c.size), math.nan)
                wider[:, :table.shape[1]] = table
                self.tables[which] = table = wider
            table[k, :c.size] = c
            table[k, c.size:] = math.nan
            self.sizes[k, which] = c.size
        self.has[k] = True

    def get(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Point ``k``'s ``(tau, gamma)`` coefficients (copies), or ``None``."""
        if not self.has[k]:
            return None
        tau, gamma = (self.tables[w][k, :self.sizes[k, w]].copy() for w in (0, 1))
        return tau, gamma

    def table(self, which: int) -> np.ndarray:
        """All points' coefficients of ``tau`` (``which = 0``) or ``gamma`` (1), one
        NaN-padded row a point (NaN rows for the points without), as wide as the largest
        point's."""
        width = int(self.sizes[self.has, which].max(initial=0))
        return self.tables[which][:, :width].copy()


@dataclass(frozen=True)
class PointRecord:
    """The state of one point, as summarised in ``sweep.h5`` and ``summary.csv``."""

    point: Point
    status: str = PENDING
    start: str = ""
    message: str = ""
    resumed: bool = False
    seconds: float = math.nan
    energy: dict[str, float] = field(default_factory=dict)
    baseline: dict[str, float] = field(default_factory=dict)
    reduction: float = math.nan
    gamma_min: float = math.nan
    gamma_max: float = math.nan
    iterations: int = -1
    evaluations: int = -1
    upsilon_min: float = math.nan
    beta_left: np.ndarray | None = None
    beta_right: np.ndarray | None = None
    tau_coeffs: np.ndarray | None = None
    gamma_coeffs: np.ndarray | None = None
    gamma_mean: float = math.nan
    tau_max_abs: float = math.nan
    degree: float = math.nan
    #: 1 or 0: whether the degree study converged; NaN without one (a fixed degree)
    degree_converged: float = math.nan
    #: joules per model energy unit (a spec with units), else NaN (:class:`PointRow`)
    energy_scale: float = math.nan

    @property
    def finished(self) -> bool:
        return self.status in (DONE, NOT_CONVERGED)

    @property
    def outcome(self) -> str:
        """``folded``, ``flat`` or ``not converged`` for a finished point, else ``""``."""
        if not self.finished:
            return ""
        from foldopt.result import outcome

        return outcome(self.status == DONE, self.gamma_max)

    @property
    def warm(self) -> bool:
        return self.start.startswith("warm")


class Records:
    """The state of every point of a plan, column by column.

    A full sweep keeps every finished point's ruling angles (for ``sweep.h5``);
    a ``compact`` one only their :class:`Band`.
    """

    def __init__(self, plan: SweepPlan, *, compact: bool = False) -> None:
        n = plan.size
        self.plan = plan
        self.status = np.zeros(n, dtype=np.int8)
        self.numbers = np.full((n, len(NUMBERS)), math.nan)
        self.counts = np.full((n, 2), -1, dtype=np.int64)  # iterations, evaluations
        self.start = [""] * n
        self.message = [""] * n
        self.resumed = np.zeros(n, dtype=bool)
        #: whether a finished point has its result file (every one, unless compact)
        self.has_file = np.zeros(n, dtype=bool)
        self.coeffs = Coefficients(n)
        self.compact = compact
        self.curves: dict[int, tuple[np.ndarray, np.ndarray]] | None = None if compact else {}
        self.band = Band(plan.grid_points)
        #: points solved from a warm start in this run (resumed ones not counted)
        self.warm_started = 0

    def __len__(self) -> int:
        return self.status.size

    def __getitem__(self, k: int) -> PointRecord:
        values = dict(zip(NUMBERS, self.numbers[k].tolist(), strict=True))
        finished = self.is_finished(k)
        tau, gamma = self.coeffs.get(k) or (None, None)
        left, right = (self.curves or {}).get(k, (None, None))
        return PointRecord(
            point=self.plan.points[k], status=_STATUS_NAME[int(self.status[k])],
            start=self.start[k], message=self.message[k], resumed=bool(self.resumed[k]),
            seconds=values["seconds"],
            energy={p: values[f"energy/{p}"] for p in ENERGY_PARTS} if finished else {},
            baseline={p: values[f"baseline/{p}"] for p in ENERGY_PARTS} if finished else {},
            reduction=values["reduction"], gamma_min=values["gamma_min"],
            gamma_max=values["gamma_max"], upsilon_min=values["upsilon_min"],
            iterations=int(self.counts[k, 0]), evaluations=int(self.counts[k, 1]),
            beta_left=left, beta_right=right, tau_coeffs=tau, gamma_coeffs=gamma,
            gamma_mean=values["gamma_mean"], tau_max_abs=values["tau_max_abs"],
            degree=values["degree"], degree_converged=values["degree_converged"],
            energy_scale=values["energy_scale"],
        )

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    @property
    def finished_mask(self) -> np.ndarray:
        return (self.status == STATUS_CODES[DONE]) | (self.status == STATUS_CODES[NOT_CONVERGED])

    def count(self, status: str) -> int:
        return int(np.count_nonzero(self.status == STATUS_CODES[status]))

    def indices(self, *statuses: str) -> list[int]:
        """The points in any of ``statuses``, in index order."""
        mask = np.isin(self.status, [STATUS_CODES[s] for s in statuses])
        return [int(k) for k in np.flatnonzero(mask)]

    def is_finished(self, k: int) -> bool:
        return int(self.status[k]) in (STATUS_CODES[DONE], STATUS_CODES[NOT_CONVERGED])

    def degree_unconverged(self) -> list[int]:
        """The finished points whose degree study did not converge, in index order."""
        mask = self.finished_mask & (self.numbers[:, _COLUMN["degree_converged"]] == 0)
        return [int(k) for k in np.flatnonzero(mask)]

    def code(self, k: int) -> str:
        return _STATUS_NAME[int(self.status[k])]

    def outcomes(self) -> list[str]:
        """Every point's outcome: ``folded``, ``flat``, ``not converged``, or ``""``
        (pending or failed)."""
        from foldopt.result import outcome

        done, nc = STATUS_CODES[DONE], STATUS_CODES[NOT_CONVERGED]
        gmax = self.numbers[:, _COLUMN["gamma_max"]]
        return [outcome(code == done, g) if code in (done, nc) else ""
                for code, g in zip(self.status.tolist(), gmax.tolist(), strict=True)]

    def fill(self, k: int, row: PointRow, *, start: str, seconds: float,
             resumed: bool = False, file: bool = True) -> None:
        """Point ``k`` finished with ``row`` (and has a result file if ``file``)."""
        self.status[k] = STATUS_CODES[DONE if row.converged else NOT_CONVERGED]
        self.numbers[k] = row.numbers()
        if resumed and not math.isfinite(row.energy_scale):  # a journal row from before
            spec = self.plan.points[k].spec  # 2.2: the scale is the spec's (NaN: none)
            self.numbers[k, _COLUMN["energy_scale"]] = (
                math.nan if spec.units is None else float(spec.units.system.energy_scale))
        self.numbers[k, _COLUMN["seconds"]] = seconds if math.isfinite(seconds) else math.nan
        self.counts[k] = (row.iterations, row.evaluations)
        self.start[k], self.message[k] = start, row.message
        self.resumed[k] = resumed
        self.has_file[k] = file
        self.warm_started += start.startswith("warm") and not resumed
        self.coeffs.set(k, row.tau_coeffs, row.gamma_coeffs)
        if self.curves is not None:
            self.curves[k] = (row.beta_left, row.beta_right)
        self.band.add(row)

    def fail(self, k: int, message: str, *, start: str, seconds: float) -> None:
        """Point ``k`` failed with ``message``."""
        self.status[k] = STATUS_CODES[FAILED]
        self.message[k], self.start[k] = message, start
        self.numbers[k, _COLUMN["seconds"]] = seconds


@dataclass
class SweepReport:
    """How a sweep ended."""

    plan: SweepPlan
    out: Path
    records: Records
    executor: str
    seconds: float
    interrupted: bool = False
    #: why ``sweep.h5`` / ``summary.csv`` could not be written (a full disk ...)
    summary_error: str = ""
    #: why the sweep stopped before its end other than an interrupt (a lost cluster)
    stopped: str = ""

    def count(self, status: str) -> int:
        return self.records.count(status)

    @property
    def finished(self) -> int:
        return self.done + self.not_converged

    @property
    def done(self) -> int:
        return self.count(DONE)

    @property
    def failed(self) -> int:
        return self.count(FAILED)

    @property
    def not_converged(self) -> int:
        return self.count(NOT_CONVERGED)

    @property
    def resumed(self) -> int:
        return int(np.count_nonzero(self.records.resumed))

    @property
    def warm(self) -> int:
        return self.records.warm_started

    @property
    def ok(self) -> bool:
        return (not self.interrupted and not self.summary_error
                and self.done == len(self.records))
