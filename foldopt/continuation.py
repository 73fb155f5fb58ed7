"""Reaching a feasible fold by continuation in the sheet's width.

A closed crease cannot start from the planar-uniform fold (it does not
close, ``docs/closed-creases.md``); its closed start (:func:`foldopt.closure.closed_start`)
has torsion lobes whose rulings tilt, and on a wide sheet they can reach
their edge of regression inside the sheet (``Upsilon <= 0`` at an exit,
eq. 22): the start is infeasible. On a narrower sheet the same start is
feasible (``v_exit`` shrinks with the width, ``v0`` does not), and the
solution there is a start for a wider sheet. :func:`solve_by_widening`
halves the width until the start is feasible, solves, and widens again in
steps (halved where a step's start is infeasible) up to the full sheet.

A pattern of several creases (:mod:`foldopt.pattern_energy`) can be infeasible at
every width of the whole pattern: its outermost creases' fields follow from every
strip before them, and their rulings reach an edge of regression first (the
Bauhaus hat of 5 circles, ``docs/multi-crease.md``). :func:`solve_by_growing`
adds the creases one at a time instead: the first two by widening, then each
next crease from the fold of the ones before it (only crease 0's fields are
unknowns, so that fold is a start of the larger pattern), the new crease moved
out from the edge of the sheet that fold was solved on to its place.

A closed pattern's later circles are series fitted to what the strip before gives
(:mod:`foldopt.pattern_energy`), and the degree they can keep falls with every strip
crossed. :func:`raise_propagated_degree` continues a fold in that degree: from a low
one up, each from the last fold, while the circles close better
(:func:`foldopt.pattern_energy.propagated_degrees`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from foldopt.crease import SheetError
from foldopt.energy import GAMMA_MARGIN, EnergyModel
from foldopt.optimize import InfeasibleStartError, Solution

#: The narrowest fraction of the sheet's width tried.
SMALLEST_SCALE = 1.0 / 64.0
#: The smallest widening step (in fractions of the full width) before giving up.
SMALLEST_STEP = 1e-3
#: The ``upsilon_exit`` the solves on the way keep, so that they can be widened.
STEP_MARGIN = 0.25
#: A widening step's start needs only rulings short of their edge of regression.
START_MARGIN = 1e-6
#: A solution whose fold angle stays below this everywhere has relaxed flat.
FLAT_GAMMA = 2.0 * GAMMA_MARGIN


@dataclass(frozen=True)
class Widening:
    """A solve reached by widening: the final solution, its model, and the width
    fractions solved on the way (the last one is 1)."""

    solution: Solution
    model: EnergyModel
    scales: tuple[float, ...]

    #: the fold relaxed flat on the way (the solution is then the flat sheet)
    flat: bool = False
    #: the time limit ended the widening short of the full sheet: ``model`` is the
    #: narrower sheet the solution is a fold of
    stopped: bool = False
    #: a pattern grown one crease at a time (:func:`solve_by_growing`): the number of
    #: creases solved first, and the places (``last`` of :func:`solve_by_growing`) solved
    #: on the way at every next crease (``scales`` are those of the first creases' widening)
    first: int = 0
    grown: tuple[tuple[float, ...], ...] = ()

    def describe(self) -> str:
        if self.first and not self.flat and not self.stopped:
            start = (f"the first {self.first} on a sheet widened from {self.scales[0]:.3g} of "
                     f"its width in {len(self.scales) - 1} steps" if len(self.scales) > 1
                     else f"the first {self.first} directly")
            last = self.first + len(self.grown) - 1
            steps = ", ".join(str(len(g) - 1) for g in self.grown)
            which = (f"crease {last}" if last == self.first else
                     f"creases {self.first} to {last} each")
            return (f"reached by adding the creases one at a time: {start}, then {which} "
                    f"from the fold before it, moved to its place in {steps} steps (0: at "
                    f"once)")
        if self.flat:
            return (f"the sheet relaxes flat (at {self.scales[-1]:.3g} of its width the fold "
                    f"angle reached its lower bound everywhere): the result is the flat "
                    f"sheet, gamma = tau = 0")
        if len(self.scales) == 1 or self.stopped:
            return ""
        return (f"reached by widening the sheet from {self.scales[0]:.3g} of its width in "
                f"{len(self.scales) - 1} steps")


def _is_flat(solution: Solution) -> bool:
    return bool(np.all(solution.evaluation.crease.gamma <= FLAT_GAMMA))


def _timed_out(solution: Solution) -> bool:
    return solution.message.startswith("time limit")


def _is_fold(solution: Solution) -> bool:
    """``solution`` is a fold that exists: finite energy, every ruling short of its
    edge of regression (a time-limited iterate may be neither)."""
    ev = solution.evaluation
    return bool(np.isfinite(ev.total) and np.isfinite(ev.min_upsilon) and ev.min_upsilon > 0)


def _state(model: EnergyModel, tau: np.ndarray, gamma: np.ndarray, like: Solution,
           message: str) -> Solution:
    """The fold ``(tau, gamma)`` evaluated on ``model`` (not converged: ``message``)."""
    ev = model.evaluate(tau, gamma)
    return Solution(np.array(tau, dtype=float), np.array(gamma, dtype=float), ev, False, message,
                    like.iterations, like.evaluations, like.seconds)


def _flat(model: EnergyModel, solution: Solution) -> Solution:
    """The flat sheet (``gamma = tau = 0``: no rulings, only crease energy) on ``model``."""
    zero = np.zeros(model.basis.size)
    ev = model.evaluate(zero, zero)
    return Solution(zero, zero.copy(), ev, solution.success, solution.message,
                    solution.iterations, solution.evaluations, solution.seconds)


def _stopped(model: EnergyModel, scale: float, solution: Solution, start: Solution,
             scales: list[float]) -> Widening:
    """The time limit ended ``solution`` (a solve on ``model``, ``scale`` of the width,
    from ``start``, a fold): the last fold that exists, on the sheet it exists on.

    The iterate if it is a fold, else the start of that solve. It is *not* evaluated
    on the full sheet: a narrow band's fold carried to the full band can have its
    rulings past their edge of regression and an energy that means nothing (issue 12).
    """
    fold = solution if _is_fold(solution) else start
    which = ("the last iterate" if fold is solution and solution.iterations else
             "the start of that solve")
    reason = solution.message.split(";")[0]
    if scale < 1.0:
        message = (f"{reason}: the widening stopped at {scale:.3g} of the sheet's width; "
                   f"the fold written is {which} there, a fold of that narrower sheet "
                   f"(E = {fold.evaluation.total:.6g}), not of the full sheet")
    else:
        message = f"{reason}; the fold written is {which} (E = {fold.evaluation.total:.6g})"
    return Widening(_state(model, fold.tau_coeffs, fold.gamma_coeffs, solution, message),
                    model, tuple(scales), stopped=scale < 1.0)


class _Builds:
    """The models of the widths a widening visits, each built once, and the time limit
    over building them (``deadline`` on ``clock``; ``None``: no limit).

    A width's model costs seconds for a drawn crease (its tables); a build that could
    not end before the deadline (it would take as long as the longest build so far) is
    not started, so that the time limit covers the building as well as the solves.
    """

    def __init__(self, model_at: Callable[[float], EnergyModel], deadline: float | None,
                 clock: Callable[[], float]) -> None:
        self.model_at, self.deadline, self.clock = model_at, deadline, clock
        self.models: dict[float, EnergyModel] = {}
        self.longest = 0.0

    def __call__(self, scale: float) -> EnergyModel:
        if scale not in self.models:
            t0 = self.clock()
            self.models[scale] = self.model_at(scale)
            self.longest = max(self.longest, self.clock() - t0)
        return self.models[scale]

    def no_time_for(self, scale: float) -> bool:
        """The time left would not cover building (if needed) the model at ``scale``."""
        if self.deadline is None:
            return False
        cost = 0.0 if scale in self.models else self.longest
        return self.clock() + cost >= self.deadline


def _out_of_time(model: EnergyModel, scale: float, solution: Solution, target: float,
                 scales: list[float]) -> Widening:
    """The time limit left no time to build (or solve on) the sheet at ``target`` of the
    width: the fold written is ``solution``, the last widening step's (a fold of the
    sheet at ``scale``, ``model``)."""
    message = (f"time limit reached (solver.time_limit) before building and solving the "
               f"sheet at {target:.3g} of its width: the widening stopped at {scale:.3g} of "
               f"the sheet's width; the fold written is the solution there, a fold of that "
               f"narrower sheet (E = {solution.evaluation.total:.6g}), not of the full sheet")
    return Widening(dataclasses.replace(solution, success=False, message=message), model,
                    tuple(scales), stopped=True)


class _Counted:
    """``solve_on`` adding up the iterations, evaluations and seconds of its solves, which
    :meth:`report` puts on a continuation's fold (its last solve's alone say little of
    what the continuation cost)."""

    def __init__(self, solve_on: Callable[..., Solution]) -> None:
        self.solve_on = solve_on
        self.spent = [0, 0, 0.0]

    def __call__(self, *args, **kwargs) -> Solution:
        solution = self.solve_on(*args, **kwargs)
        self.spent[0] += solution.iterations
        self.spent[1] += solution.evaluations
        self.spent[2] += solution.seconds
        return solution

    def report(self, widening: Widening) -> Widening:
        iterations, evaluations, seconds = self.spent
        return dataclasses.replace(widening, solution=dataclasses.replace(
            widening.solution, iterations=iterations, evaluations=evaluations,
            seconds=seconds))


def solve_by_widening(
    model_at: Callable[[float], EnergyModel],
    solve_on: Callable[..., Solution],
    tau: np.ndarray, gamma: np.ndarray, *, step_margin: float = STEP_MARGIN,
    deadline: float | None = None, clock: Callable[[], float] | None = None,
    reach: bool = False, start_margin: float | None = None,
) -> Widening:
    """Solve on the full sheet (``model_at(1.0)``), or, where that start is infeasible,
    on a narrower one first and widen (see the module docstring).

    ``model_at(f)``: the energy of the sheet with both widths times ``f``;
    ``solve_on(model, tau, gamma, margin=..., start_margin=...)``: a solve from
    that start with a required ``upsilon_exit`` (``None``: the spec's), raising
    :class:`~foldopt.optimize.InfeasibleStartError` for a start below
    ``start_margin``; with ``reach=True`` its rulings must also reach the full sheet's
    edge (:mod:`foldopt.reach`). On the way the solves keep ``upsilon_exit >= step_margin``,
    so that the next, wider sheet's start is still feasible (a solution whose
    rulings touch the margin cannot be widened at all); a step only has to
    start with ``upsilon_exit > 0``. The steps double while they succeed and
    halve where their start is infeasible; the last solve, on the full sheet,
    has the spec's margin.

    ``reach``: where every step from a fold fails (down to :data:`SMALLEST_STEP`), that
    width is solved once more with ``reach=True`` and the widening goes on from there:
    a ruling that would run back to the crease on the full sheet makes every wider
    start infeasible. It is a last resort, not a constraint of every narrow solve: it
    would keep a fold from relaxing flat (as ``gamma -> 0`` the rulings turn into the
    crease, ``cot beta = tau_side / kappa_n``) and slows the circles' widening.

    ``start_margin``: what the first solve's start needs (``None``: that solve's
    margin); a start that is a fold of another sheet (:func:`solve_by_growing`) may be
    below the margin a narrower sheet's solves keep.

    ``deadline`` (on ``clock``, default ``time.perf_counter``): the time limit of the
    whole solve, building the widths' models included (``solve_on`` keeps it inside a
    solve). No model is built that could not be ready before it (:class:`_Builds`); when
    it comes, the widening stops with the last fold it has, said to be of the narrower
    sheet (``Widening.stopped``).

    Raises
    ------
    InfeasibleStartError
        The start is infeasible even at :data:`SMALLEST_SCALE` of the width, or a
        widening step below :data:`SMALLEST_STEP` still is (the message says where), or
        the time limit came before a narrower sheet with a feasible start was solved.

    The fold reports the iterations, evaluations and seconds of every solve on the way.
    """
    counted = _Counted(solve_on)
    return counted.report(_widen(model_at, counted, tau, gamma, step_margin=step_margin,
                                 deadline=deadline, clock=clock, reach=reach,
                                 start_margin=start_margin))


def _widen(
    model_at: Callable[[float], EnergyModel],
    solve_on: Callable[..., Solution],
    tau: np.ndarray, gamma: np.ndarray, *, step_margin: float,
    deadline: float | None, clock: Callable[[], float] | None,
    reach: bool, start_margin: float | None,
) -> Widening:
    """:func:`solve_by_widening`, with ``solve_on`` counted by it."""
    model_at = _Builds(model_at, deadline, time.perf_counter if clock is None else clock)
    scale = 1.0
    while True:
        model = model_at(scale)
        try:
            solution = solve_on(model, tau, gamma, margin=None if scale == 1.0 else step_margin,
                                start_margin=start_margin)
            break
        except InfeasibleStartError as exc:
            if scale / 2 < SMALLEST_SCALE:
                raise InfeasibleStartError(
                    f"{exc} (also on the sheet narrowed to {scale:.3g} of its width)") from None
            if model_at.no_time_for(scale / 2):
                raise InfeasibleStartError(
                    f"{exc}; the time limit (solver.time_limit) came before a narrower sheet "
                    f"with a feasible start was solved (tried down to {scale:.3g} of the "
                    f"width)") from None
            scale /= 2
    scales = [scale]
    if _timed_out(solution):
        start = _state(model, tau, gamma, solution, "the start")
        return _stopped(model, scale, solution, start, scales)
    if _is_flat(solution):
        return Widening(_flat(model_at(1.0), solution), model_at(1.0), tuple(scales), True)
    growth = 1.0
    last_error = ""
    failed: set[float] = set()  # targets whose start was infeasible from this scale
    solved_model = model
    reached: set[float] = set()  # the scales re-solved with the reach constraint
    while scale < 1.0:
        if scale * growth < SMALLEST_STEP:  # every step from this fold failed
            if not reach or scale in reached:
                raise InfeasibleStartError(last_error)
            reached.add(scale)  # once more at this width, reaching the full sheet's edge
            try:
                again = solve_on(solved_model, solution.tau_coeffs, solution.gamma_coeffs,
                                 margin=step_margin, start_margin=START_MARGIN, reach=True)
            except InfeasibleStartError:
                raise InfeasibleStartError(last_error) from None
            if _timed_out(again):
                return _stopped(solved_model, scale, again, solution, scales)
            if not _is_fold(again):
                raise InfeasibleStartError(
                    f"{last_error}; re-solved there with every ruling reaching the full "
                    f"sheet's edge, it ended past an edge of regression ({again.message})")
            solution, growth, failed = again, 1.0, set()
        target = min(1.0, scale * (1.0 + growth))
        if target in failed:  # the clipped step is the one that just failed
            growth /= 2
            continue
        if model_at.no_time_for(target):
            return _out_of_time(solved_model, scale, solution, target, scales)
        model = model_at(target)
        try:
            step = solve_on(model, solution.tau_coeffs, solution.gamma_coeffs,
                            margin=None if target == 1.0 else step_margin,
                            start_margin=START_MARGIN)
        except InfeasibleStartError as exc:
            step = None
            last_error = f"{exc} (widening the sheet stopped at {scale:.3g} of its width)"
        if step is not None and _timed_out(step):  # the start passed: it is a fold
            start = _state(model, solution.tau_coeffs, solution.gamma_coeffs, step, "the start")
            return _stopped(model, target, step, start, [*scales, target])
        if step is None or not _is_fold(step):  # no fold of the wider sheet from here
            if step is not None:
                last_error = (f"widening the sheet stopped at {scale:.3g} of its width: the "
                              f"solve at {target:.3g} ended past an edge of regression "
                              f"({step.message})")
            failed.add(target)
            growth /= 2
            continue
        solution, scale, solved_model = step, target, model
        scales.append(scale)
        failed = set()
        if _is_flat(solution):
            return Widening(_flat(model_at(1.0), solution), model_at(1.0), tuple(scales), True)
        growth = min(1.0, 2.0 * growth)
    return Widening(solution, model, tuple(scales))


def solve_by_growing(
    model_at: Callable[[int, float, float], EnergyModel], count: int,
    solve_on: Callable[..., Solution], tau: np.ndarray, gamma: np.ndarray, *,
    first: int = 2, deadline: float | None = None, clock: Callable[[], float] | None = None,
) -> Widening:
    """Solve a pattern of ``count`` creases from ``(tau, gamma)`` (crease 0's fields), one
    crease at a time where its start is infeasible (see the module docstring).

    ``model_at(m, scale, last)``: the energy of the pattern's first ``m`` creases, every
    width times ``scale``, its last crease placed at ``last``
    (:func:`foldopt.pipeline.build_pattern`: 1 its own place; toward 0 it moves to the
    outer edge of the creases before it, its outer band narrowing to nothing);
    ``solve_on`` as for :func:`solve_by_widening`.

    The whole pattern is solved at once where the start is feasible on it. Else its
    first ``first`` creases are solved by widening (:func:`solve_by_widening`), and then
    each next crease's pattern from the fold before it, moving the new crease out from
    the edge of the sheet that fold was solved on (``last`` widened from small, as
    :func:`solve_by_widening` widens a sheet): the strip before the new crease grows
    from the old outer band to its spacing, and the new band beyond it from nothing.

    Where a step is stopped by the time limit, or ends not converged, short of the whole
    pattern, the result is the fold of the creases solved so far (``Widening.stopped``;
    its model is that smaller pattern, its message says so).

    The fold reports the iterations, evaluations and seconds of every solve on the way.

    Raises
    ------
    InfeasibleStartError
        As :func:`solve_by_widening`, for the first creases or for adding one (the
        message says which).
    """
    counted = _Counted(solve_on)
    return counted.report(_grow(model_at, count, counted, tau, gamma, first=first,
                                deadline=deadline, clock=clock))


def _grow(
    model_at: Callable[[int, float, float], EnergyModel], count: int,
    solve_on: Callable[..., Solution], tau: np.ndarray, gamma: np.ndarray, *,
    first: int, deadline: float | None, clock: Callable[[], float] | None,
) -> Widening:
    """:func:`solve_by_growing`, with ``solve_on`` counted by it."""
    clock = time.perf_counter if clock is None else clock
    whole = model_at(count, 1.0, 1.0)
    try:
        return Widening(solve_on(whole, tau, gamma), whole, (1.0,))
    except InfeasibleStartError:
        pass
    widening = solve_by_widening(lambda f: model_at(first, f, 1.0), solve_on, tau, gamma,
                                 deadline=deadline, clock=clock)
    base, grown = widening, []
    for m in range(first + 1, count + 1):
        sol = widening.solution
        if widening.flat:  # nothing folds: neither does a crease beyond
            flat = model_at(count, 1.0, 1.0)
            return Widening(_flat(flat, sol), flat, widening.scales, True)
        if widening.stopped or _timed_out(sol):  # an iteration limit is still a fold
            return _partial(widening, m - 1, count, base, grown, first,
                            placing=widening.stopped and m - 1 > first)
        if deadline is not None and clock() >= deadline:
            return _partial(widening, m - 1, count, base, grown, first, reason=_TIME)
        try:
            widening = solve_by_widening(lambda f, m=m: model_at(m, 1.0, f), solve_on,
                                         sol.tau_coeffs, sol.gamma_coeffs, deadline=deadline,
                                         clock=clock, start_margin=START_MARGIN)
        except InfeasibleStartError as exc:
            if deadline is not None and clock() >= deadline:  # the limit, not the fold
                return _partial(widening, m - 1, count, base, grown, first, reason=_TIME)
            raise InfeasibleStartError(
                f"adding crease {m - 1} of {count} to the fold of the ones before it: "
                f"{exc}") from None
        grown.append(widening.scales)
    if widening.flat:
        return widening
    if widening.stopped:
        return _partial(widening, count, count, base, grown, first, placing=True)
    return Widening(widening.solution, widening.model, base.scales, first=first,
                    grown=tuple(grown))


_TIME = "time limit reached (solver.time_limit)"


def _partial(widening: Widening, m: int, count: int, base: Widening,
             grown: list[tuple[float, ...]], first: int, *, placing: bool = False,
             reason: str = "") -> Widening:
    """The fold of a pattern's first ``m`` creases (of ``count``) where growing it stopped:
    with ``placing``, while its last crease was still being moved to its place."""
    sol = widening.solution
    if not reason:  # a narrower sheet of the first creases keeps its own message
        reason = (sol.message if widening.stopped and not placing else
                  sol.message.split(";")[0].split(":")[0])
    if placing:
        what = (f"stopped while adding crease {m - 1} of {count}, before it reached its "
                f"place; the fold written is of its first {m} creases as they were then")
    else:
        what = f"stopped with its first {m} of {count} creases; the fold written is of those"
    message = (f"{reason}: the pattern was grown one crease at a time and {what} "
               f"(E = {sol.evaluation.total:.6g}), not of the spec's pattern")
    return Widening(dataclasses.replace(sol, success=False, message=message), widening.model,
                    base.scales, stopped=True, first=first, grown=tuple(grown))


@dataclass(frozen=True)
class Raised:
    """A closed pattern's fold continued in its propagated degree
    (:func:`raise_propagated_degree`): the fold kept, its model, every degree solved and
    its circles' largest seam gap, how many of them were kept (the last kept is the fold),
    and why the raising stopped short of the last degree ("" where it did not)."""

    solution: Solution
    model: EnergyModel
    degrees: tuple[int, ...]
    gaps: tuple[float, ...]
    kept: int
    stop: str = ""

    def describe(self) -> str:
        kept = self.degrees[self.kept - 1]
        gaps = ", ".join(f"{g:.1e}" for g in self.gaps[:self.kept])
        if self.kept == 1:
            out = (f"the later circles' series of degree {kept} (the circles' largest "
                   f"seam gap {gaps})")
        else:
            at = ", ".join(str(d) for d in self.degrees[:self.kept])
            out = (f"the later circles' series raised from degree {self.degrees[0]} to "
                   f"{kept} (the circles' largest seam gap at degree {at}: {gaps})")
        return f"{out}; {self.stop}" if self.stop else out


def raise_propagated_degree(
    model_at: Callable[[int], EnergyModel], degrees: Sequence[int],
    solve_on: Callable[..., Solution], solution: Solution, model: EnergyModel, *,
    deadline: float | None = None, clock: Callable[[], float] | None = None,
) -> Raised:
    """Continue ``solution`` (a converged fold of ``model``, a closed
    :class:`~foldopt.pattern_energy.PatternModel` whose later circles' series have
    ``degrees[0]``) to the next propagated degrees, each solved from the last fold on
    ``model_at(degree)``; keep the last whose circles close better than the one before.

    The criterion is the largest seam gap of the circles
    (:meth:`~foldopt.pattern_energy.PatternModel.seam_gaps`): an exact propagation of a
    closed crease closes, so the gap measures how well the series follow their strips,
    without the optimizer. A higher degree follows them more closely where the strips
    carry its harmonics; where they are amplified past what the fit can hold
    (``docs/dev/propagation.md``) the fold's start at the next degree is infeasible, or
    its circles close worse. The raising stops at the first degree whose start is
    infeasible (``upsilon_exit <= 0``: its series put an edge of regression into a
    strip), or too few rulings reach a circle for its series, whose solve does not
    converge, or whose circles close no better, and when the time limit (``deadline``
    on ``clock``) comes. The fold kept reports the iterations, evaluations and seconds
    of every solve (``solution``'s and the steps').
    """
    clock = time.perf_counter if clock is None else clock
    gaps = [float(np.nanmax(model.seam_gaps(solution.evaluation)))]
    kept, stop = (solution, model), ""
    spent = [solution.iterations, solution.evaluations, solution.seconds]
    for degree in degrees[1:]:
        if deadline is not None and clock() >= deadline:
            stop = f"the time limit came before degree {degree}"
            break
        nxt = model_at(degree)
        try:
            step = solve_on(nxt, kept[0].tau_coeffs, kept[0].gamma_coeffs,
                            start_margin=START_MARGIN)
        except InfeasibleStartError as exc:  # its first clause says where
            where = str(exc).split("infeasible: ", 1)[-1].split(";")[0]
            stop = f"at degree {degree} that fold is infeasible: {where}"
            break
        except SheetError as exc:  # too few rulings reach a circle for that series
            stop = f"at degree {degree} the pattern cannot be solved: {exc}"
            break
        spent = [a + b for a, b in zip(spent, (step.iterations, step.evaluations,
                                                step.seconds), strict=True)]
        if not step.success or _timed_out(step):
            stop = f"at degree {degree} the solve did not converge ({step.message})"
            break
        gap = float(np.nanmax(nxt.seam_gaps(step.evaluation)))
        if not gap < gaps[-1]:
            stop = f"at degree {degree} the circles close no better ({gap:.1e})"
            break
        gaps.append(gap)
        kept = (step, nxt)
    fold = dataclasses.replace(kept[0], iterations=spent[0], evaluations=spent[1],
                               seconds=spent[2])  # every step's, as the solve's
    return Raised(fold, kept[1], tuple(degrees), tuple(gaps), len(gaps), stop)
