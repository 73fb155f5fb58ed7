"""The widening continuation (foldopt.continuation) and the time limit inside a solve.

The widening tests drive :func:`solve_by_widening` with a stand-in model whose
feasibility and energy are known in closed form, so that what it returns can be
checked exactly without a real solve.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

from foldopt.continuation import solve_by_widening
from foldopt.crease import FlatCrease, Sheet
from foldopt.energy import EnergyModel
from foldopt.optimize import InfeasibleStartError, Solution, solve

#: the energy the stand-in gives a fold past its edge of regression (what the
#: real model's barrier gives such a fold: millions, meaningless)
ABSURD = 3.0e6


@dataclass(frozen=True)
class _Crease:
    gamma: np.ndarray


@dataclass(frozen=True)
class _Evaluation:
    total: float
    min_upsilon: float
    crease: _Crease


@dataclass(frozen=True)
class _Model:
    """A sheet at ``scale`` of its width: the fold ``x = tau[0]`` has
    ``upsilon = 1 - 4 scale x`` and energy ``scale x^2`` (``ABSURD`` past its edge of
    regression)."""

    scale: float

    def evaluate(self, tau: np.ndarray, gamma: np.ndarray) -> _Evaluation:
        x = float(tau[0])
        upsilon = 1.0 - 4.0 * self.scale * x
        total = self.scale * x * x if upsilon > 0 else ABSURD
        return _Evaluation(total, upsilon, _Crease(np.full(4, float(gamma[0]))))


def _solution(model: _Model, x: float, message: str, success: bool) -> Solution:
    tau, gamma = np.array([x]), np.array([1.0])
    return Solution(tau, gamma, model.evaluate(tau, gamma), success, message, 1, 1, 0.0)


def _solve_on(ends: dict[float, tuple[float, str]]):
    """A solve that ends at ``ends[scale] = (x, message)`` ("time limit ..." for one
    the time limit stopped; x = 0.2, converged, at any other), refusing starts below
    their margin."""
    def solve_on(model, tau, gamma, *, margin=None, start_margin=None, reach=False):
        required = 1e-3 if margin is None else margin
        required = required if start_margin is None else start_margin
        if model.evaluate(tau, gamma).min_upsilon < required:
            raise InfeasibleStartError(f"start infeasible at {model.scale}")
        x, message = ends.get(model.scale, (0.2, "Optimization terminated successfully"))
        return _solution(model, x, message, not message.startswith("time limit"))
    return solve_on


def test_the_widening_reaches_the_full_sheet_in_steps():
    """Start x = 0.5 is infeasible at widths 1 and 0.5 (upsilon -1, 0), feasible at
    0.25; each solve ends at x = 0.2 (upsilon 0.2 on the full sheet)."""
    ends = {f: (0.2, "Optimization terminated successfully") for f in (0.25, 0.5, 1.0)}
    w = solve_by_widening(_Model, _solve_on(ends), np.array([0.5]), np.array([1.0]))
    assert w.scales == (0.25, 0.5, 1.0)
    assert w.model.scale == 1.0 and not w.stopped
    assert w.solution.evaluation.total == pytest.approx(0.04)


def test_a_time_limit_while_widening_does_not_report_an_absurd_energy():
    """Issue 12: the step to 0.5 of the width is stopped by the time limit at an
    iterate past its edge of regression (x = 2). The fold written must be a fold
    that exists (the start of that step, x = 0.3, on the sheet at 0.5: E = 0.045),
    said to be of the narrower sheet -- not that iterate carried to the full sheet
    (E = 3e6, what was reported before)."""
    ends = {0.25: (0.3, "Optimization terminated successfully"),
            0.5: (2.0, "time limit reached: stopped after 1 iterations and 9 s"),
            1.0: (0.2, "Optimization terminated successfully")}
    w = solve_by_widening(_Model, _solve_on(ends), np.array([0.5]), np.array([1.0]))
    sol = w.solution
    assert sol.evaluation.total == pytest.approx(0.5 * 0.3**2)
    assert sol.evaluation.min_upsilon > 0
    assert w.stopped and w.model.scale == 0.5 and w.scales == (0.25, 0.5)
    assert not sol.success
    assert "not of the full sheet" in sol.message and "0.5 of the sheet's width" in sol.message
    assert f"E = {0.5 * 0.3**2:.6g}" in sol.message


def test_a_time_limited_iterate_that_is_a_fold_is_kept():
    ends = {0.25: (0.3, "Optimization terminated successfully"),
            0.5: (0.25, "time limit reached: stopped after 3 iterations and 9 s")}
    w = solve_by_widening(_Model, _solve_on(ends), np.array([0.5]), np.array([1.0]))
    assert w.solution.evaluation.total == pytest.approx(0.5 * 0.25**2)
    assert "the last iterate" in w.solution.message and w.stopped


def test_a_step_that_ends_past_its_edge_of_regression_is_not_widened_from():
    """A solve that ends (not by the time limit) at a fold past its edge of
    regression is no start for the next step: the step is retried narrower."""
    ends = {0.25: (0.3, "Optimization terminated successfully"),
            0.5: (2.0, "Iteration limit reached")}
    w = solve_by_widening(_Model, _solve_on(ends), np.array([0.5]), np.array([1.0]))
    assert w.scales == (0.25, 0.375, 0.75, 1.0)
    assert w.solution.evaluation.total == pytest.approx(0.04)


def _quarter_circle_model() -> EnergyModel:
    def constant(v):
        return lambda s: np.full(np.shape(s), float(v))
    crease = FlatCrease.from_curvature(constant(1.0), constant(0.0), 0.0, np.pi / 2)
    sheet = Sheet(crease, constant(0.9), constant(0.0), constant(0.9), constant(0.0))
    return EnergyModel(sheet, degree=4, nodes=32, K=0.0, gamma0=1.0, crease_energy=False)


def test_the_time_limit_is_checked_inside_an_iteration(monkeypatch):
    """Issue 12: the limit was checked between SLSQP iterations only, so one long
    iteration (a line search of slow evaluations) ran past it. With the limit spent
    before SLSQP starts, no energy-and-gradient evaluation may follow."""
    model = _quarter_circle_model()
    gradients = []
    evaluate = model.evaluate

    def counting(tau, gamma, *, gradient=False):
        gradients.append(gradient)
        return evaluate(tau, gamma, gradient=gradient)

    monkeypatch.setattr(model, "evaluate", counting)
    tau, gamma = np.zeros(5), np.array([np.pi / 2, 0, 0, 0, 0])
    sol = solve(model, mode="uniform", tau_coeffs=tau, gamma_coeffs=gamma, time_limit=1e-12)
    assert not any(gradients), "an evaluation for SLSQP ran after the time limit"
    assert sol.message.startswith("time limit reached") and not sol.success
    np.testing.assert_array_equal(sol.tau_coeffs, tau)  # the start: no iterate yet


def test_each_width_of_a_widening_is_built_once(monkeypatch):
    """The annulus's start is infeasible on the full band, so the widening tries the
    full width, solves at half of it and comes back to the full width: the full
    width's energy model (seconds to build for a drawn crease) is built once."""
    from pathlib import Path

    import foldopt.pipeline as pipeline
    from foldopt.spec import load_spec

    widths = []

    class Counting(pipeline.EnergyModel):
        def __init__(self, sheet, **kw):
            widths.append(float(sheet.width("left", np.array([0.0]))[0]))
            super().__init__(sheet, **kw)

    monkeypatch.setattr(pipeline, "EnergyModel", Counting)
    spec = load_spec(Path(__file__).resolve().parents[1] / "configs" / "annulus_circle.yaml")
    result = pipeline.run(spec)
    assert "widening" in result.optimizer.message
    assert len(widths) == len(set(widths)) >= 2, widths


class _SlowBuilds:
    """A fake clock and a builder of stand-in models that takes ``cost`` seconds of it
    per build (a drawn crease's model takes about 10 s); the solves take no time."""

    def __init__(self, cost: float) -> None:
        self.now, self.cost, self.built = 0.0, cost, []

    def clock(self) -> float:
        return self.now

    def model_at(self, scale: float) -> _Model:
        self.now += self.cost
        self.built.append((scale, self.now))
        return _Model(scale)


def test_the_time_limit_covers_building_the_widths_models():
    """Issue 12: building a width's model was not counted in the time limit. Builds
    of 10 s, a limit of 45 s: the full width, 0.5 and 0.25 are built (30 s), the step to
    0.5 ends past its edge of regression, 0.375 is built (40 s) and solved; 0.75 would
    end past the limit, so it is not built and the widening stops at 0.375 with its
    solution (E = 0.375 * 0.2^2), said to be of the narrower sheet. Without the limit
    the same widening builds 0.75 and reaches the full sheet."""
    ends = {0.25: (0.3, "Optimization terminated successfully"),
            0.5: (2.0, "Iteration limit reached")}
    free = _SlowBuilds(10.0)
    w = solve_by_widening(free.model_at, _solve_on(ends), np.array([0.5]), np.array([1.0]),
                          clock=free.clock)
    assert w.scales == (0.25, 0.375, 0.75, 1.0) and not w.stopped
    assert [s for s, _ in free.built] == [1.0, 0.5, 0.25, 0.375, 0.75]  # each width once

    slow = _SlowBuilds(10.0)
    w = solve_by_widening(slow.model_at, _solve_on(ends), np.array([0.5]), np.array([1.0]),
                          deadline=45.0, clock=slow.clock)
    assert all(t <= 45.0 for _, t in slow.built), slow.built
    assert [s for s, _ in slow.built] == [1.0, 0.5, 0.25, 0.375]
    assert w.stopped and w.model.scale == 0.375 and w.scales == (0.25, 0.375)
    sol = w.solution
    assert not sol.success and sol.message.startswith("time limit reached")
    assert sol.evaluation.total == pytest.approx(0.375 * 0.2**2)
    assert "0.375 of the sheet's width" in sol.message and "not of the full sheet" in sol.message


def test_the_time_limit_while_narrowing_to_a_feasible_start_is_an_error():
    """The start is feasible only at 0.25 of the width; with builds of 10 s and a limit
    of 25 s the 0.25 model would end past the limit: no fold exists yet, so the solve
    ends with a clear error (not a build past the limit, not a made-up fold)."""
    slow = _SlowBuilds(10.0)
    with pytest.raises(InfeasibleStartError, match="time limit"):
        solve_by_widening(slow.model_at, _solve_on({}), np.array([0.5]), np.array([1.0]),
                          deadline=25.0, clock=slow.clock)
    assert [s for s, _ in slow.built] == [1.0, 0.5]
    assert all(t <= 25.0 for _, t in slow.built)


def test_a_real_solve_counts_its_model_builds_in_the_time_limit(monkeypatch):
    """The annulus through the pipeline, each energy model's build made to cost 10 s of
    a shifted clock (real time plus 10 s per build), solver.time_limit = 15 s: the full
    band is built (10 s), its start is infeasible, and the half band's build would end
    past the limit. Before the fix the half band was built anyway (ending at 20 s)."""
    import time
    from pathlib import Path

    import foldopt.pipeline as pipeline
    from foldopt.spec import load_spec

    real = time.perf_counter
    shift = [0.0]
    ends = []
    monkeypatch.setattr(time, "perf_counter", lambda: real() + shift[0])

    class Slow(pipeline.EnergyModel):
        def __init__(self, sheet, **kw):
            super().__init__(sheet, **kw)
            shift[0] += 10.0
            ends.append(time.perf_counter())

    monkeypatch.setattr(pipeline, "EnergyModel", Slow)
    spec = load_spec(Path(__file__).resolve().parents[1] / "configs" / "annulus_circle.yaml")
    spec = dataclasses.replace(spec, solver=dataclasses.replace(spec.solver, time_limit=15.0))
    begin = time.perf_counter()
    with pytest.raises(InfeasibleStartError, match="time limit"):
        pipeline.run(spec)
    assert len(ends) == 1 and ends[0] - begin < 15.0, [e - begin for e in ends]


def test_a_widening_stuck_at_a_width_is_solved_again_reaching_the_full_edge():
    """The solve at 0.25 of the width ends at a fold (x = 1 - 1e-5) from which every
    wider start is past its edge of regression. Without ``reach`` the widening gives
    up; with it, that width is solved once more with ``reach=True`` (here ending at
    x = 0.2, a fold every wider sheet can start from) and the widening reaches the
    full sheet. The re-solve is asked for once, on the stuck width."""
    stuck = 1.0 - 1e-5

    def solve_on(model, tau, gamma, *, margin=None, start_margin=None, reach=False):
        asked.append((model.scale, reach))
        required = 1e-3 if margin is None else margin
        required = required if start_margin is None else start_margin
        if model.evaluate(tau, gamma).min_upsilon < required:
            raise InfeasibleStartError(f"start infeasible at {model.scale}")
        x = stuck if model.scale == 0.25 and not reach else 0.2
        return _solution(model, x, "Optimization terminated successfully", True)

    asked = []
    with pytest.raises(InfeasibleStartError, match="infeasible"):
        solve_by_widening(_Model, solve_on, np.array([0.5]), np.array([1.0]))
    assert not any(r for _, r in asked)
    asked = []
    w = solve_by_widening(_Model, solve_on, np.array([0.5]), np.array([1.0]), reach=True)
    assert [a for a in asked if a[1]] == [(0.25, True)]
    assert w.scales[0] == 0.25 and w.scales[-1] == 1.0 and not w.stopped
    assert w.solution.evaluation.total == pytest.approx(0.04)


# --- growing a pattern one crease at a time ----------------------------------------------


@dataclass(frozen=True)
class _Grown:
    """The first ``m`` creases of a pattern, the last at ``last`` of its place, all at
    ``scale`` of the width: the fold ``x`` has ``upsilon = 1 - x e`` with the pattern's
    extent ``e = scale (m - 1 + last)`` (each crease adds to where the rulings of the
    fold reach their edge of regression), and energy ``e x^2``."""

    m: int
    scale: float
    last: float

    @property
    def extent(self) -> float:
        return self.scale * (self.m - 1 + self.last)

    def evaluate(self, tau: np.ndarray, gamma: np.ndarray) -> _Evaluation:
        x = float(tau[0])
        upsilon = 1.0 - x * self.extent
        total = self.extent * x * x if upsilon > 0 else ABSURD
        return _Evaluation(total, upsilon, _Crease(np.full(4, float(gamma[0]))))


def _grown_solve_on(stop: tuple[int, float] | None = None, log: list | None = None):
    """Every solve ends where ``upsilon = 0.1`` on its own pattern, ``x = 0.9 / e``, so
    that the next crease, added at its place, makes that fold infeasible
    (``upsilon = 0.1 - 0.9 / m``); ``stop = (m, last)``: the time limit ends that solve."""
    def solve_on(model, tau, gamma, *, margin=None, start_margin=None, reach=False):
        required = 1e-3 if margin is None else margin
        required = required if start_margin is None else start_margin
        if model.evaluate(tau, gamma).min_upsilon < required:
            raise InfeasibleStartError(f"start infeasible on {model.m} creases at {model.last}")
        if log is not None:
            log.append((model.m, model.scale, model.last))
        x = 0.9 / model.extent
        if stop == (model.m, model.last):
            return _solution(model, x, "time limit reached", False)
        return _solution(model, x, "Optimization terminated successfully", True)
    return solve_on


def _grow(count: int, x0: float, **kw):
    from foldopt.continuation import solve_by_growing

    return solve_by_growing(_Grown, count, _grown_solve_on(**kw), np.array([x0]),
                            np.array([1.0]))


def test_a_pattern_whose_start_is_feasible_is_solved_at_once():
    log = []
    w = _grow(4, 0.1, log=log)  # upsilon 0.6 on the whole pattern
    assert log == [(4, 1.0, 1.0)]
    assert w.model == _Grown(4, 1.0, 1.0) and w.describe() == ""


def test_a_pattern_is_grown_one_crease_at_a_time_from_its_first_two():
    """x0 = 0.5: infeasible on the whole pattern (extent 4) and on the first two
    creases (extent 2), feasible on those at half the width. Each next crease starts
    from the fold before it: at its place that fold is past its edge of regression
    (upsilon 0.1 - 0.9 / m < 0), so the crease is moved out from the sheet's edge, in
    steps, while the fold stays feasible (``last`` < m / 9 at the first step)."""
    log = []
    w = _grow(4, 0.5, log=log)
    assert w.model == _Grown(4, 1.0, 1.0) and not w.stopped
    assert w.first == 2 and w.scales[0] == 0.5 and w.scales[-1] == 1.0
    assert [g[-1] for g in w.grown] == [1.0, 1.0]
    assert w.grown[0][0] < 2 / 9 and w.grown[1][0] < 3 / 9
    # the creases were added in order, each from the fold of the ones before it
    assert [m for m, _, _ in log] == sorted(m for m, _, _ in log)
    assert all(scale == 1.0 for m, scale, _ in log if m > 2)
    assert w.solution.evaluation.min_upsilon == pytest.approx(0.1)
    text = w.describe()
    assert "adding the creases one at a time" in text and "creases 2 to 3" in text


def test_the_time_limit_while_growing_gives_the_fold_of_the_creases_so_far():
    w = _grow(5, 0.5, stop=(3, 1.0))  # the third crease's solve at its place is stopped
    assert w.stopped and w.model == _Grown(3, 1.0, 1.0)
    assert "first 3 of 5 creases" in w.solution.message
    assert not w.solution.success


def test_a_crease_that_cannot_be_added_says_which():
    """A pattern whose first two creases fold but whose third cannot be added (every
    start on three creases refused): the error names the crease and the count."""
    from foldopt.continuation import solve_by_growing

    def solve_on(model, tau, gamma, **kw):
        if model.m == 3:
            raise InfeasibleStartError("the start is past its edge of regression")
        return _grown_solve_on()(model, tau, gamma, **kw)

    with pytest.raises(InfeasibleStartError, match="adding crease 2 of 3"):
        solve_by_growing(_Grown, 3, solve_on, np.array([0.5]), np.array([1.0]))


def test_the_time_limit_between_two_creases_gives_the_fold_so_far():
    """Wherever the deadline falls (each solve takes 1 s on a fake clock, every half second
    tried), also right after a crease is added: the whole fold or the fold of the
    creases solved so far, said so; never an error once the first creases folded."""
    from foldopt.continuation import solve_by_growing

    now = [0.0]
    inner = _grown_solve_on()

    def solve_on(model, tau, gamma, **kw):
        now[0] += 1.0
        return inner(model, tau, gamma, **kw)

    for deadline in np.arange(0.5, 60.0, 0.5):  # the whole growth takes 53 s
        now[0] = 0.0
        try:
            w = solve_by_growing(_Grown, 5, solve_on, np.array([0.5]), np.array([1.0]),
                                 deadline=deadline, clock=lambda: now[0])
        except InfeasibleStartError as exc:  # only before the first two creases folded
            assert "adding crease" not in str(exc), (deadline, str(exc))
            continue
        assert w.stopped or w.model == _Grown(5, 1.0, 1.0), deadline
        if w.stopped:
            assert "grown one crease at a time and stopped" in w.solution.message
            assert not w.solution.success


def _counting(solve_on):
    """``solve_on`` that also counts the solves that returned (each stand-in solve
    reports 1 iteration, 1 evaluation and 0.25 s)."""
    calls = []

    def counted(*args, **kwargs):
        sol = solve_on(*args, **kwargs)
        calls.append(sol)
        return dataclasses.replace(sol, seconds=0.25)
    return counted, calls


def test_a_widened_or_grown_fold_reports_every_solve_on_the_way():
    """The iterations, evaluations and seconds of the fold are those of all the solves
    that ran (the widening's steps, a retried step, every crease added), not of the
    last one alone."""
    ends = {0.25: (0.3, "Optimization terminated successfully"),
            0.5: (2.0, "Iteration limit reached")}
    solve_on, calls = _counting(_solve_on(ends))
    w = solve_by_widening(_Model, solve_on, np.array([0.5]), np.array([1.0]))
    assert w.scales == (0.25, 0.375, 0.75, 1.0) and len(calls) == 5  # 0.5 failed
    assert (w.solution.iterations, w.solution.evaluations) == (5, 5)
    assert w.solution.seconds == pytest.approx(5 * 0.25)
    from foldopt.continuation import solve_by_growing

    solve_on, calls = _counting(_grown_solve_on())
    w = solve_by_growing(_Grown, 4, solve_on, np.array([0.5]), np.array([1.0]))
    assert w.first == 2 and len(calls) > 4
    assert (w.solution.iterations, w.solution.evaluations) == (len(calls), len(calls))
    assert w.solution.seconds == pytest.approx(0.25 * len(calls))
