"""From a validated spec to a :class:`~foldopt.result.Result`.

The one place where the spec's objects meet the numerical core::

    Spec -> Sheet (crease) -> EnergyModel (fields, domain, energy)
         -> solve (optimize) -> Configuration on the output grid -> Result
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy

from foldopt import __version__
from foldopt.basis import Basis, FourierBasis, LegendreBasis
from foldopt.closure import Closure, NoClosedFoldError, closed_start
from foldopt.continuation import (
    Widening,
    raise_propagated_degree,
    solve_by_growing,
    solve_by_widening,
)
from foldopt.conventions import SIDES, SIGMAS
from foldopt.convergence import Comparable, DegreeStudy, agree, degree_sequence
from foldopt.crease import FlatCrease, Sheet
from foldopt.domain import ruling_direction
from foldopt.energy import EnergyModel, Evaluation
from foldopt.optimize import BasisTooSmallError, InfeasibleStartError, Solution, solve
from foldopt.pattern import OffsetCache, Pattern, offset_pattern
from foldopt.pattern_energy import PatternModel, pattern_basis, propagated_degrees
from foldopt.reach import ReachConstraint
from foldopt.result import (
    Configuration,
    CreaseResult,
    DrawnCurve,
    Energy,
    Fields,
    OptimizerReport,
    Result,
    SideResult,
)
from foldopt.spec import MAX_DEGREE, Spec
from foldopt.surface import fold_crease, ruling_vectors

#: How many sheets :func:`build_sheet` keeps for the specs of later calls, the most recent.
SHEET_CACHE = 32

#: A pattern of more creases than this whose start is infeasible is solved one crease
#: at a time from its first ones (:func:`foldopt.continuation.solve_by_growing`).
GROWN_FROM = 2

_sheets: OrderedDict[tuple, Sheet] = OrderedDict()
_sheets_lock = threading.Lock()


def build_sheet(spec: Spec) -> Sheet:
    """The flat crease and sheet of ``spec``, checked (raises ``SheetError``).

    A sheet is a function of ``spec.crease`` and ``spec.sheet`` alone (expressions compare
    by their text), so one built for an equal pair in this process is returned again
    (a sweep varying the material or the fold builds each sheet once per process;
    the tables, the overlap check and the model geometry,
    :func:`foldopt.energy.model_geometry`, with it). Drawn creases (read from a file)
    are always built anew.
    """
    c = spec.crease
    key = None if c.curve is not None else (c, spec.sheet)
    if key is not None:
        with _sheets_lock:  # sweep points may run in threads of one process (Dask)
            sheet = _sheets.get(key)
            if sheet is not None:
                _sheets.move_to_end(key)
                return sheet
    sheet = _new_sheet(spec)
    if key is not None:
        with _sheets_lock:
            _sheets[key] = sheet
            if len(_sheets) > SHEET_CACHE:
                _sheets.popitem(last=False)
    return sheet


def _new_sheet(spec: Spec) -> Sheet:
    c = spec.crease
    if c.curve is not None:  # a drawn crease: its fitted curve, where it was drawn
        crease = c.curve.fitted.flat_crease()
    else:
        crease = FlatCrease.from_curvature(c.kappa_g, c.kappa_g.derivative, c.s0, c.s1,
                                           closed=c.closed)
    w = spec.sheet
    sheet = Sheet(crease, w.width_left, w.width_left.derivative,
                  w.width_right, w.width_right.derivative)
    sheet.check()
    return sheet


def build_pattern(spec: Spec, sheet: Sheet, scale: float = 1.0, *, count: int | None = None,
                  last: float = 1.0,
                  offsets_made: OffsetCache | None = None) -> Pattern:
    """The crease pattern of a spec with ``creases`` (its ``crease`` is the first), every
    width times ``scale``; raises ``SheetError`` for creases that touch.

    ``count`` (default: all) keeps the first creases only, with the spec's outer band
    beyond the last one. ``last`` < 1 moves the last crease toward the outer edge of
    the creases before it (their outer band ``b``; the spacing ``D``):
    ``b + last (D - b)`` beyond the crease before it, with a band ``last b`` beyond it.
    As ``last -> 0`` the sheet is that of the creases before it with one more crease
    along its edge (the pattern grown one crease at a time,
    :func:`foldopt.continuation.solve_by_growing`). ``offsets_made``: the offset creases
    made before (:func:`~foldopt.pattern.offset_pattern`)."""
    cs = spec.creases
    m = cs.count if count is None else count
    inner = float(np.ravel(sheet.width("left", np.array([sheet.crease.s0])))[0])
    outer = float(np.ravel(sheet.width("right", np.array([sheet.crease.s0])))[0])
    spacings = list(cs.spacing[:m - 1])
    if last != 1.0 and spacings:
        spacings[-1] = outer + last * (spacings[-1] - outer)
    return offset_pattern(sheet.crease, [d * scale for d in spacings],
                          inner=inner * scale, outer=outer * scale * (last if spacings else 1.0),
                          signs=cs.signs[:m], K=cs.K[:m], gamma0=cs.gamma0[:m],
                          offsets_made=offsets_made)


def scaled_sheet(sheet: Sheet, scale: float) -> Sheet:
    """``sheet`` with both widths times ``scale`` (the same sheet for 1)."""
    if scale == 1.0:
        return sheet

    def times(f):
        return lambda s: scale * np.asarray(f(s), dtype=float)

    return Sheet(sheet.crease, times(sheet.width_left), times(sheet.width_left_prime),
                 times(sheet.width_right), times(sheet.width_right_prime))


def build_basis(spec: Spec, degree: int | None = None) -> Basis:
    """The basis of ``tau`` and ``gamma`` that ``spec`` asks for (of ``degree``, default
    the spec's): Legendre on an open crease, Fourier (periodic) on a closed one."""
    c = spec.crease
    degree = spec.basis.degree if degree is None else degree
    if c.closed:
        return FourierBasis(c.s0, c.s1, degree)
    return LegendreBasis(c.s0, c.s1, degree)


def rotation_gauge(sheet: Sheet, basis: Basis, lobes: int) -> np.ndarray | None:
    """For a sheet that a shift along its closed crease maps onto itself (a circle of
    constant widths), the row on ``concatenate([tau, gamma])`` that fixes the
    phase of the torsion's ``lobes``-th harmonic (its sine coefficient is 0): the
    shift is a free direction of the energy that the optimizer must not see.
    ``None`` for any other sheet."""
    crease = sheet.crease
    if not crease.closed:
        return None
    s = np.linspace(crease.s0, crease.s1, 257)
    samples = [np.broadcast_to(crease.kappa_g(s), s.shape)]
    samples += [sheet.width(side, s) for side in SIDES]
    if any(np.ptp(x) > 1e-12 * max(1.0, float(np.abs(x).max())) for x in samples):
        return None
    row = np.zeros((1, 2 * basis.size))
    row[0, 2 * lobes] = 1.0  # b_lobes of tau (coefficients a_0, a_1, b_1, a_2, b_2, ...)
    return row


def configuration(
    model: EnergyModel, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *, grid_points: int,
    evaluation: Evaluation | None = None,
    start: tuple[float, np.ndarray, np.ndarray] | None = None,
) -> Configuration:
    """Evaluate a fold on the uniform output grid (energies from the nodes).

    ``start``: ``(s, position, frame)``: the folded crease's position and Frenet frame
    (rows ``T, n, b``) at one ``s`` (default: at ``s0``, where the flat crease is, in
    the plane ``z = 0``); the crease is integrated from there both ways.
    """
    ev = evaluation if evaluation is not None else model.evaluate(tau_coeffs, gamma_coeffs)
    sheet, basis = model.sheet, model.basis
    crease = sheet.crease
    s = np.linspace(crease.s0, crease.s1, grid_points)
    per_side = model.rulings_at(s, tau_coeffs, gamma_coeffs)
    cf = per_side[0].crease
    theta = crease.theta(s)
    xy = crease.position(s)
    t0 = theta[0]
    frame0 = np.array([[np.cos(t0), np.sin(t0), 0.0], [-np.sin(t0), np.cos(t0), 0.0],
                       [0.0, 0.0, 1.0]])
    s_start, origin = crease.s0, np.array([xy[0, 0], xy[0, 1], 0.0])
    if start is not None:
        s_start, origin, frame0 = start
    xyz, frame = _fold_both_ways(s, s_start, crease.curvature,
                                 lambda x: basis.evaluate(tau_coeffs, x),
                                 lambda x: basis.evaluate(gamma_coeffs, x), origin, frame0)
    sides = {}
    for k, (name, r) in enumerate(zip(SIDES, per_side, strict=True)):
        sigma, sf, ex = SIGMAS[k], r.side, r.exits
        e_xy = ruling_direction(theta, sf.beta, sigma)
        d_xyz = ruling_vectors(frame, sf.beta, cf.gamma, sigma)
        sides[name] = SideResult(
            sigma=sigma,
            beta=sf.beta,
            v0=sf.v0,
            inv_v0=sf.inv_v0,
            v_exit=ex.v_exit,
            kappa_p=sf.kappa_p,
            ruling_energy=r.density,
            upsilon_exit=r.upsilon,
            exit_through=ex.through,
            exit_xy=xy + ex.v_exit[:, None] * e_xy,
            exit_xyz=xyz + ex.v_exit[:, None] * d_xyz,
            ruling_xy=e_xy,
            ruling_xyz=d_xyz,
            edge_xy=sheet.edge(name, s),
        )
    fields = Fields(s=s, tau=cf.tau, gamma=cf.gamma, kappa_g=cf.kappa_g, kappa_n=cf.kappa_n,
                    crease_xy=xy, crease_xyz=xyz, frame_xyz=frame)
    energy = Energy(ev.bending["left"], ev.bending["right"], ev.crease_energy)
    return Configuration(np.asarray(tau_coeffs, float), np.asarray(gamma_coeffs, float),
                         energy, fields, sides["left"], sides["right"])


def start_coefficients(spec: Spec, size: int,
                       warm: Mapping[str, Sequence[float]] | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The start ``(tau, gamma)`` coefficients of a solve of ``spec``.

    The spec's own ``fold.tau`` / ``fold.gamma``, or for the fields ``warm``
    carries (a neighbour's solution, in a sweep) those, truncated or padded
    with zeros to ``size`` coefficients.
    """
    out = []
    for key in ("tau", "gamma"):
        values = np.array((warm or {}).get(key, getattr(spec.fold, key)), dtype=float)[:size]
        out.append(np.concatenate([values, np.zeros(size - values.size)]))
    return out[0], out[1]


def planar_uniform(spec: Spec, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The planar-uniform baseline of ``spec``: ``tau = 0`` and ``gamma`` constant at the
    spec's start fold angle (contract: ``/baseline``; its own start, never a warm one)."""
    _, gamma = start_coefficients(spec, size)
    base_gamma = np.zeros(size)
    base_gamma[0] = gamma[0]
    return np.zeros(size), base_gamma


@dataclass
class _Solved:
    """One degree's solve: its solution, model and what degrees are compared by."""

    solution: Solution
    model: EnergyModel
    comparable: Comparable


def _comparable(model: EnergyModel, sol: Solution, degree: int, grid: np.ndarray) -> Comparable:
    if isinstance(model, PatternModel):  # crease 0's fields stand for the pattern's
        model = model.models[0]
    per_side = model.rulings_at(grid, sol.tau_coeffs, sol.gamma_coeffs)
    gamma = per_side[0].crease.gamma
    return Comparable(degree, sol.evaluation.total, gamma,
                      np.array([r.side.beta for r in per_side]), gamma > 0.05)


def _fold_both_ways(s, s_start, kappa_g, tau, gamma, origin, frame):
    """:func:`~foldopt.surface.fold_crease` on the grid ``s`` from ``(origin, frame)`` at
    ``s_start``: backwards to ``s[0]`` and forwards to ``s[-1]``."""
    before, after = s[s < s_start], s[s >= s_start]
    parts_x, parts_f = [], []
    if before.size:
        x, f = fold_crease(np.concatenate([[s_start], before[::-1]]), kappa_g, tau, gamma,
                           origin=origin, frame=frame)
        parts_x.append(x[1:][::-1])
        parts_f.append(f[1:][::-1])
    if after.size:
        grid = after if after[0] == s_start else np.concatenate([[s_start], after])
        x, f = fold_crease(grid, kappa_g, tau, gamma, origin=origin, frame=frame)
        skip = 0 if after[0] == s_start else 1
        parts_x.append(x[skip:])
        parts_f.append(f[skip:])
    return np.concatenate(parts_x), np.concatenate(parts_f)


def strip_start(model: EnergyModel, config: Configuration, point: np.ndarray,
                tangent: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """The position and Frenet frame of the next crease where it starts, on the strip of
    ``model``'s right side (``config``: its fold): the flat point ``point`` with the next
    crease's flat tangent ``tangent`` and fold angle ``gamma`` there.

    The right ruling through ``point`` (Newton on ``cross(point - f(s), e(s)) = 0``
    from the nearest output-grid ruling) carries ``point`` to
    ``X = F(s) + v d(s)``; the strip maps flat vectors by ``t -> T``,
    ``-N -> U_R`` (the tangent plane is constant along a ruling), which gives the
    next crease's ``T'`` and its left direction ``U_L'``; then
    ``n' = cos(gamma/2) U_L' - sin(gamma/2) m``, ``b' = sin(gamma/2) U_L' + cos(gamma/2) m``
    with ``m = T' x U_L'`` (``U_L' = cos(gamma/2) n' + sin(gamma/2) b'``, ``docs/geometry.md``).
    """
    crease, basis = model.sheet.crease, model.basis
    f, right = config.fields, config.right
    rel = point[None, :] - f.crease_xy
    g = rel[:, 0] * right.ruling_xy[:, 1] - rel[:, 1] * right.ruling_xy[:, 0]
    ahead = np.einsum("ij,ij->i", rel, right.ruling_xy) > 0
    j = int(np.argmin(np.where(ahead, np.abs(g), np.inf)))
    x = float(f.s[j])

    def cross_at(x: float) -> tuple[float, np.ndarray, float, np.ndarray]:
        r = model.rulings_at(np.array([crease.wrap(x)]), config.tau_coeffs,
                             config.gamma_coeffs)[1]
        theta, pos = crease.evaluate(np.array([crease.wrap(x)]))
        angle = theta[0] - r.side.beta[0]
        e = np.array([np.cos(angle), np.sin(angle)])
        d = point - pos[0]
        return d[0] * e[1] - d[1] * e[0], e, float(r.side.beta[0]), pos[0]

    h = 1e-7 * max(1.0, crease.length)
    for _ in range(30):
        value, e, beta, pos = cross_at(x)
        slope = (cross_at(x + h)[0] - cross_at(x - h)[0]) / (2 * h)
        step = value / slope
        x -= step
        if abs(step) < 1e-13 * max(1.0, crease.length):
            break
    value, e, beta, pos = cross_at(x)
    v = float((point - pos) @ e)
    s_end = crease.wrap(x)
    theta_s = float(crease.theta(np.array([s_end]))[0])
    grid = np.array([crease.s0, s_end]) if s_end > crease.s0 else np.array([crease.s0])
    xyz, frames = fold_crease(grid, crease.curvature,
                              lambda y: basis.evaluate(config.tau_coeffs, y),
                              lambda y: basis.evaluate(config.gamma_coeffs, y),
                              origin=f.crease_xyz[0], frame=f.frame_xyz[0])
    F, (T, n, b) = xyz[-1], frames[-1]
    half = 0.5 * float(basis.evaluate(config.gamma_coeffs, np.array([s_end]))[0])
    U_R = -np.cos(half) * n + np.sin(half) * b
    d = np.cos(beta) * T + np.sin(beta) * U_R
    X = F + v * d
    t_a = np.array([np.cos(theta_s), np.sin(theta_s)])
    minus_n = np.array([np.sin(theta_s), -np.cos(theta_s)])  # -N of the crease before

    def carried(w: np.ndarray) -> np.ndarray:
        return (w @ t_a) * T + (w @ minus_n) * U_R

    T2 = carried(tangent)
    U_L = carried(np.array([-tangent[1], tangent[0]]))
    m = np.cross(T2, U_L)
    c, s_ = np.cos(0.5 * gamma), np.sin(0.5 * gamma)
    return X, np.array([T2, c * U_L - s_ * m, s_ * U_L + c * m])


def pattern_configurations(model: PatternModel, sol: Solution, grid_points: int
                           ) -> list[Configuration]:
    """Every crease's fold on its output grid, each crease placed in 3-D on the strip of
    the crease before it (:func:`strip_start`)."""
    ev = sol.evaluation
    out: list[Configuration] = []
    for k, (mdl, coeffs, e) in enumerate(zip(model.models, ev.coefficients, ev.evaluations,
                                              strict=True)):
        start = None
        if k:  # placed where the strip before it certainly reaches: its middle
            crease = mdl.sheet.crease
            middle = 0.5 * (crease.s0 + crease.s1)
            theta, pos = crease.evaluate(np.array([middle]))
            gamma0 = float(mdl.basis.evaluate(coeffs[1], np.array([middle]))[0])
            start = (middle, *strip_start(model.models[k - 1], out[-1], pos[0],
                                          np.array([np.cos(theta[0]), np.sin(theta[0])]),
                                          gamma0))
        out.append(configuration(mdl, *coeffs, grid_points=grid_points, evaluation=e,
                                 start=start))
    return out


def _widen_rungs(widen: Callable[[int | None], Widening], rungs: list[int | None],
                 deadline: float) -> tuple[Widening, str]:
    """``widen(rungs[0])``: the fold at a pattern's lowest propagated degree. Where it
    gives no converged fold of the whole pattern (and is not flat) and there is time
    (``deadline`` on ``time.perf_counter``), ``widen`` at the full degree from the same
    start, as foldopt solved before it raised the degree, kept where that converges on
    the whole pattern or the lowest degree gave no fold at all. Also what the message
    says of the degree ("" for the lowest one where it converged: it is raised after,
    and :class:`~foldopt.continuation.Raised` says it)."""
    if len(rungs) == 1:
        return widen(rungs[0]), ""
    low, low_error = None, None
    try:
        low = widen(rungs[0])
    except InfeasibleStartError as exc:
        low_error = exc
    if low is not None and (_whole(low) or low.flat):  # flat: nothing folds at any
        return low, ""
    said = f"the later circles' series of degree {rungs[0]}"
    if time.perf_counter() >= deadline:
        if low is None:
            raise low_error
        return low, said
    why = (str(low_error) if low is None else low.solution.message).split(";")[0]
    try:
        full = widen(rungs[-1])
    except InfeasibleStartError:
        if low is None:
            raise low_error from None
        return low, said
    if _whole(full) or low is None:
        return full, (f"the later circles' series of degree {rungs[-1]} (at degree "
                      f"{rungs[0]}: {why})")
    return low, said


def _whole(widening: Widening) -> bool:
    """A converged fold of the whole pattern on the full sheet (not flat, not stopped)."""
    return bool(widening.solution.success and not widening.flat and not widening.stopped)


def _pad(coeffs: np.ndarray, size: int) -> np.ndarray:
    out = np.zeros(size)
    n = min(size, coeffs.size)
    out[:n] = coeffs[:n]
    return out


class _Solver:
    """The solves of one spec on one sheet: any degree, from any start, within one
    time budget (:func:`run` drives it)."""

    def __init__(self, spec: Spec, sheet: Sheet, callback) -> None:
        self.spec, self.sheet, self.callback = spec, sheet, callback
        self.deadline = time.perf_counter() + spec.solver.time_limit  # for all the solves
        self._patterns: dict[tuple[float, int | None, float], Pattern] = {}
        self._offsets: OffsetCache = {}  # the offset creases, by distance

    def pattern(self, scale: float = 1.0, count: int | None = None,
                last: float = 1.0) -> Pattern:
        """The spec's crease pattern with every width times ``scale``, or its first
        ``count`` creases with the last one placed at ``last`` (:func:`build_pattern`;
        cached)."""
        key = (scale, count, last)
        if key not in self._patterns:
            self._patterns[key] = build_pattern(self.spec, self.sheet, scale, count=count,
                                                last=last, offsets_made=self._offsets)
        return self._patterns[key]

    def _models(self, degree: int, propagated: int | None = None):
        """The basis, ``model_at(scale)`` and the crease and sheet that closure and the
        rotation gauge see (crease 0 of a pattern); a pattern's later creases' series of
        degree ``propagated`` (``None``: :func:`~foldopt.pattern_energy.propagated_degree`'s)."""
        spec, sheet = self.spec, self.sheet
        uniform = spec.fold.mode == "uniform"
        if spec.creases is None:
            basis = build_basis(spec, degree)
            models: dict[float, EnergyModel] = {}

            def model_at(scale: float) -> EnergyModel:
                """The model of the sheet at ``scale`` of its width, built once (a drawn
                crease's tables cost seconds, and a widening visits a scale again)."""
                if scale not in models:
                    models[scale] = EnergyModel(
                        scaled_sheet(sheet, scale), basis=basis, nodes=spec.basis.nodes,
                        K=spec.material.K, gamma0=spec.material.gamma0,
                        crease_energy=not uniform)
                return models[scale]

            return basis, model_at, sheet
        first = self.pattern(1.0)
        basis = pattern_basis(first, 0, degree)

        def pattern_at(scale: float, count: int | None = None,
                       last: float = 1.0) -> PatternModel:
            if count == spec.creases.count:
                count = None
            return PatternModel(self.pattern(scale, count, last), degree=degree,
                                nodes=spec.basis.nodes, crease_energy=not uniform,
                                propagated=propagated)

        return basis, pattern_at, first.sheets[0]

    def at(self, degree: int, start: tuple[np.ndarray, np.ndarray] | None,
           warm: Mapping[str, Sequence[float]] | None) -> tuple[Solution, EnergyModel]:
        """Solve at ``degree``, from ``start`` (a lower degree's solution, padded) or the
        spec's start (with ``warm``)."""
        spec = self.spec
        basis, model_at, sheet = self._models(degree)
        if start is not None:
            tau_start, gamma_start = (_pad(c, basis.size) for c in start)
        else:
            tau_start, gamma_start = start_coefficients(spec, basis.size, warm)
        closure = gauge = None
        if sheet.closed:
            closure = Closure(sheet.crease, basis)
            gauge = rotation_gauge(sheet, basis, spec.fold.lobes)
            if spec.fold.mode != "fixed" and not np.any(tau_start):  # no torsion: close it
                try:
                    tau_start = closed_start(closure, gamma_start, lobes=spec.fold.lobes,
                                             gauge=None if gauge is None else np.flatnonzero(
                                                 gauge[0, :basis.size]),
                                             inflections=sheet.crease.inflections())
                except NoClosedFoldError as exc:
                    raise InfeasibleStartError(str(exc)) from None

        reaches: dict[int, ReachConstraint] = {}

        def reach_of(model: EnergyModel) -> ReachConstraint | None:
            """On a narrower sheet, the ruling angles that reach the full sheet's edge
            (one crease; :mod:`foldopt.reach`)."""
            if spec.creases is not None:
                return None
            if id(model) not in reaches:
                reaches[id(model)] = ReachConstraint.of(sheet, model.s, model.matrices)
            return reaches[id(model)]

        def solve_on(model: EnergyModel, tau: np.ndarray, gamma: np.ndarray, *,
                     margin: float | None = None, start_margin: float | None = None,
                     reach: bool = False) -> Solution:
            return solve(model, mode=spec.fold.mode, tau_coeffs=tau, gamma_coeffs=gamma,
                         margin=spec.solver.margin if margin is None else margin,
                         maxiter=spec.solver.maxiter, ftol=spec.solver.ftol,
                         callback=self.callback, closure=closure, gauge=gauge,
                         start_margin=start_margin, reach=reach_of(model) if reach else None,
                         time_limit=max(0.0, self.deadline - time.perf_counter()))

        if (closure is not None or spec.creases is not None) and spec.fold.mode != "fixed":
            rungs: list[int | None] = [None]
            if spec.creases is not None:
                rungs = list(propagated_degrees(degree, spec.basis.nodes,
                                                self.pattern(1.0).closed))

            def widen(rung: int | None) -> Widening:
                model_at = self._models(degree, rung)[1]
                if spec.creases is not None and spec.creases.count > GROWN_FROM:
                    try:
                        return solve_by_growing(lambda m, f, last: model_at(f, m, last),
                                                spec.creases.count, solve_on, tau_start,
                                                gamma_start, first=GROWN_FROM,
                                                deadline=self.deadline)
                    except InfeasibleStartError as grown:  # the whole pattern narrowed
                        try:
                            return solve_by_widening(model_at, solve_on, tau_start,
                                                     gamma_start, deadline=self.deadline)
                        except InfeasibleStartError:
                            raise grown from None
                return solve_by_widening(model_at, solve_on, tau_start, gamma_start,
                                         deadline=self.deadline, reach=spec.creases is None)

            widening, note = _widen_rungs(widen, rungs, self.deadline)
            sol, model = widening.solution, widening.model
            notes = [widening.describe(), note]
            if _whole(widening) and len(rungs) > 1 and model.propagated == rungs[0]:
                raised = raise_propagated_degree(
                    lambda n: self._models(degree, n)[1](1.0), rungs, solve_on, sol, model,
                    deadline=self.deadline)
                sol, model = raised.solution, raised.model
                notes[1] = raised.describe()
            message = "; ".join([sol.message, *filter(None, notes)])
            return dataclasses.replace(sol, message=message), model
        model = model_at(1.0)
        return solve_on(model, tau_start, gamma_start), model


#: Called as ``on_degree(degree, solution)`` when a degree's solve ends (the degrees of
#: ``basis.degree: auto`` or ``--check-degree``): a long solve's progress.
DegreeCallback = Callable[[int, Solution], None]


def _solve_degrees(spec: Spec, sheet: Sheet, callback, warm, check_degree: bool,
                   on_degree: DegreeCallback | None = None
                   ) -> tuple[_Solved, DegreeStudy | None]:
    """Solve at the degrees :func:`foldopt.convergence.degree_sequence` gives, each from
    the last, until two agree (``auto``); the solve reported and the study."""
    b = spec.basis
    s = spec.solver
    first = b.degree
    if b.auto and spec.fold.mode == "fixed":  # the given fields fix the lowest degree
        given = [np.flatnonzero(np.asarray(c, dtype=float)) for c in (spec.fold.tau,
                                                                       spec.fold.gamma)]
        top = max((int(i[-1]) for i in given if i.size), default=0)
        first = max(first, (top + 1) // 2 if sheet.closed else top)
    degrees = degree_sequence(first, b.max_degree if b.auto else MAX_DEGREE,
                              auto=b.auto, check=check_degree)
    grid = np.linspace(spec.crease.s0, spec.crease.s1, 201)
    solver = _Solver(spec, sheet, callback)
    solved: list[_Solved] = []
    for degree in degrees:
        start = None if not solved else (solved[-1].solution.tau_coeffs,
                                         solved[-1].solution.gamma_coeffs)
        try:
            sol, model = solver.at(degree, start, warm)
        except BasisTooSmallError:
            if b.auto and degree != degrees[-1]:
                continue  # too few coefficients for the inflections: the next degree
            raise
        solved.append(_Solved(sol, model, _comparable(model, sol, degree, grid)))
        if on_degree is not None:
            on_degree(degree, sol)
        if len(solved) >= 2 and (b.auto and agree(solved[-2].comparable,
                                                 solved[-1].comparable, tolerance=s.tolerance,
                                                 angle_tolerance=s.angle_tolerance)):
            break
        if not sol.success or sol.message.startswith("time limit"):
            break  # a degree that did not converge is no basis for the next
        if not np.any(solved[-1].comparable.gamma):
            break  # the flat sheet (gamma = tau = 0, a closed crease's): flat at every
            # degree, and no start for the next (gamma must be inside its bounds)
        if time.perf_counter() >= solver.deadline:
            break  # the time limit came with this degree's fold (a pattern's raising)
    if len(solved) < 2:
        return solved[-1], None
    # auto and converged, or fixed and checked: the lower degree of the last pair,
    # its error estimated by the higher; auto and not converged: the highest degree
    converged = agree(solved[-2].comparable, solved[-1].comparable,
                      tolerance=s.tolerance, angle_tolerance=s.angle_tolerance)
    if b.auto and not converged:
        reported, other = solved[-1], solved[-2]
    elif b.auto:
        reported, other = solved[-2], solved[-1]
    else:
        reported, other = solved[0], solved[1]
    study = DegreeStudy.of(reported.comparable, other.comparable,
                           [x.comparable for x in solved], auto=b.auto,
                           tolerance=s.tolerance, angle_tolerance=s.angle_tolerance)
    if b.auto and not converged:  # the study says it, and so does the status
        study = dataclasses.replace(study, converged=False)
    study = dataclasses.replace(study, seconds=tuple(float(x.solution.seconds)
                                                     for x in solved))
    return reported, study


@dataclass(frozen=True)
class SolvedSpec:
    """A spec solved, before its result is evaluated on the output grid: the solution
    reported, its model (an :class:`EnergyModel`, or a :class:`PatternModel` for several
    creases), the degree study (``basis.degree: auto`` or ``check_degree``) and whether
    the crease is closed."""

    solution: Solution
    model: EnergyModel | PatternModel
    study: DegreeStudy | None
    closed: bool


def solve_spec(spec: Spec, *, callback: Callable[[int, float], None] | None = None,
               warm: Mapping[str, Sequence[float]] | None = None,
               check_degree: bool = False,
               on_degree: DegreeCallback | None = None) -> SolvedSpec:
    """The solve of :func:`run` (every degree, continuation, time limit) without the
    result: what a compact sweep evaluates itself (``foldopt.sweep.compact``).

    Raises
    ------
    SheetError, InfeasibleStartError
        As :func:`run`.
    """
    sheet = build_sheet(spec)
    reported, study = _solve_degrees(spec, sheet, callback, warm, check_degree, on_degree)
    return SolvedSpec(reported.solution, reported.model, study, sheet.closed)


def run(spec: Spec, *, callback: Callable[[int, float], None] | None = None,
        warm: Mapping[str, Sequence[float]] | None = None,
        check_degree: bool = False, on_degree: DegreeCallback | None = None) -> Result:
    """Solve ``spec``: its fold in the spec's mode, and the planar-uniform baseline.

    ``warm`` (optional) replaces the spec's start fields by a neighbour's
    solution (see :func:`start_coefficients`); the baseline stays the spec's own.
    With ``basis.degree: auto`` the degree is raised until the answer converges;
    ``check_degree`` estimates the truncation error of a fixed degree
    (:mod:`foldopt.convergence`). ``callback`` is the optimizer's, after each iteration
    (:func:`foldopt.optimize.solve`); ``on_degree(degree, solution)`` is called as each
    degree's solve ends.

    Raises
    ------
    SheetError
        The sheet cannot exist.
    InfeasibleStartError
        The starting fold violates the constraints.
    """
    return result_of(spec, solve_spec(spec, callback=callback, warm=warm, on_degree=on_degree,
                                      check_degree=check_degree))


def result_of(spec: Spec, solved: SolvedSpec) -> Result:
    """The :class:`Result` of ``solved``: the solution and the planar-uniform baseline
    on the output grid, each with its folded 3-D crease."""
    sol, model, study = solved.solution, solved.model, solved.study
    grid = spec.solver.grid_points
    creases: tuple[CreaseResult, ...] = ()
    if isinstance(model, PatternModel):
        base = model.evaluate(*planar_uniform(spec, model.basis.size))
        configs = pattern_configurations(model, sol, grid)
        base_configs = pattern_configurations(model, dataclasses.replace(sol, evaluation=base),
                                              grid)
        cs, pattern = spec.creases, model.pattern
        creases = tuple(CreaseResult(k, cs.assignment[k], pattern.signs[k], pattern.offsets[k],
                                     pattern.K[k], pattern.gamma0[k], c, b)
                        for k, (c, b) in enumerate(zip(configs, base_configs, strict=True)))
        solution, baseline = configs[0], base_configs[0]
    else:
        solution = configuration(model, sol.tau_coeffs, sol.gamma_coeffs, grid_points=grid,
                                 evaluation=sol.evaluation)
        baseline = configuration(model, *planar_uniform(spec, model.basis.size),
                                 grid_points=grid)
    report = OptimizerReport(
        success=sol.success, message=sol.message, iterations=sol.iterations,
        evaluations=sol.evaluations, seconds=sol.seconds,
        constraint_margin=sol.evaluation.min_upsilon, margin_required=spec.solver.margin,
    )
    return Result(
        name=spec.name, mode=spec.fold.mode, s0=spec.crease.s0, s1=spec.crease.s1,
        K=spec.material.K, gamma0=spec.material.gamma0, solution=solution, baseline=baseline,
        optimizer=report, spec_yaml=spec.to_yaml(),
        metadata={"foldopt_version": __version__, "numpy_version": np.__version__,
                  "scipy_version": scipy.__version__},
        basis=model.basis.attrs(), closed=solved.closed, degree=study, creases=creases,
        curve=_drawn_curve(spec),
    )


def _drawn_curve(spec: Spec) -> DrawnCurve | None:
    """What the result records of a drawn crease (``/curve``), or None."""
    curve = spec.crease.curve
    if curve is None:
        return None
    return DrawnCurve(file=curve.file, source=curve.source, element=curve.element,
                      unit=float(curve.unit), smoothing=curve.smoothing,
                      fit=dict(curve.fitted.summary()),
                      points=np.asarray(curve.points, dtype=float))
