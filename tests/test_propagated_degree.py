"""The propagated degree of a closed pattern's later circles
(:func:`foldopt.pattern_energy.propagated_degrees`,
:func:`foldopt.continuation.raise_propagated_degree`).

The raising is driven first by a stand-in pattern whose seam gaps, feasibility and
convergence are set by hand, so that where it stops and what it keeps can be checked
exactly; then on a real hat, where the seam gaps it compares are checked against the
result's own 3-D circles (built by another path: each circle placed on the strip before
it and integrated on the output grid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from test_pattern_growth import _hat as _shipped_hat

from foldopt import pipeline
from foldopt.continuation import Widening, raise_propagated_degree
from foldopt.crease import SheetError
from foldopt.optimize import InfeasibleStartError, Solution
from foldopt.pattern_energy import propagated_degree, propagated_degrees
from foldopt.pipeline import result_of, solve_spec
from foldopt.result import crossed_rulings
from foldopt.spec import parse_spec


def test_a_closed_pattern_is_solved_from_two_and_a_half_times_the_degree_up():
    """Closed: from 2.5 x crease 0's degree in steps of half of it (both rounded up) to the
    full degree (4 x, or what the fit points allow), with no last step shorter than half
    of one; open: the full degree only."""
    assert propagated_degrees(6, 64, True) == [15, 18, 21, 24]
    assert propagated_degrees(6, 32, True) == [15]  # 32 nodes allow 15 at most
    assert propagated_degrees(4, 32, True) == [10, 12, 14, 15]
    assert propagated_degrees(2, 16, True) == [5, 6, 7]
    assert propagated_degrees(5, 64, True) == [13, 16, 20]  # not 19: one short of 20
    assert propagated_degrees(10, 64, True) == [25, 31]
    assert propagated_degrees(6, 64, False) == [propagated_degree(6, 64, False)] == [24]
    for degree, nodes in ((2, 16), (4, 24), (6, 64), (8, 64)):
        ladder = propagated_degrees(degree, nodes, True)
        assert ladder[-1] == propagated_degree(degree, nodes, True)
        assert ladder == sorted(set(ladder)) and ladder[0] >= degree


# --- the raising, on a stand-in ------------------------------------------------------

@dataclass(frozen=True)
class _Evaluation:
    gaps: tuple[float, ...]


@dataclass(frozen=True)
class _Model:
    """A pattern whose later series have ``degree``; a fold's seam gaps are what the
    solve on it put into the evaluation."""

    degree: int

    def seam_gaps(self, ev: _Evaluation) -> np.ndarray:
        return np.array([np.nan, *ev.gaps])


def _fold(model: _Model, largest: float, message: str = "Optimization terminated "
          "successfully") -> Solution:
    x = np.array([float(model.degree)])
    return Solution(x, x.copy(), _Evaluation((largest / 10, largest)),
                    not message.startswith(("time limit", "Iteration limit")), message,
                    1, 1, 0.0)


def _solve_on(ends: dict[int, float | str], starts: list):
    """A solve on the degree-n stand-in that ends with largest seam gap ``ends[n]`` (a
    number), a refused start ("infeasible") or a message; it records its starts."""
    def solve_on(model, tau, gamma, *, margin=None, start_margin=None, reach=False):
        starts.append((model.degree, float(tau[0]), start_margin))
        end = ends[model.degree]
        if end == "infeasible":
            raise InfeasibleStartError(
                "the starting fold is infeasible: on crease 4's right side the ruling at "
                "s = 0.7 reaches its edge of regression inside the sheet (upsilon_exit = "
                "-2 < margin 1e-06); start from another fold, or narrow that strip")
        if end == "too few":
            raise SheetError("creases 3 and 4: only 40 of the 256 rulings of crease 3 that "
                             "carry its fold reach crease 4 (its series needs 41)")
        if isinstance(end, str):
            return _fold(model, 1.0, end)
        return _fold(model, end)
    return solve_on


def _raise(ends, first_gap=5e-3, degrees=(15, 18, 21, 24), **kw):
    starts: list = []
    first = _Model(degrees[0])
    raised = raise_propagated_degree(_Model, degrees, _solve_on(ends, starts),
                                     _fold(first, first_gap), first, **kw)
    return raised, starts


def test_the_degree_is_raised_while_the_circles_close_better():
    """Each step from the last fold kept, with a start that only has to be short of its
    edge of regression; all the way where every step closes better."""
    raised, starts = _raise({18: 3e-3, 21: 1.5e-3, 24: 7e-4})
    assert raised.model.degree == 24 and raised.kept == 4 and raised.stop == ""
    assert [s[:2] for s in starts] == [(18, 15.0), (21, 18.0), (24, 21.0)]
    assert all(s[2] == pytest.approx(1e-6) for s in starts)
    assert raised.gaps == (5e-3, 3e-3, 1.5e-3, 7e-4)
    assert raised.solution.iterations == 4 and raised.solution.evaluations == 4  # all
    assert raised.describe() == ("the later circles' series raised from degree 15 to 24 "
                                 "(the circles' largest seam gap at degree 15, 18, 21, 24: "
                                 "5.0e-03, 3.0e-03, 1.5e-03, 7.0e-04)")


def test_the_raising_stops_where_the_circles_close_no_better():
    """5 circles of the hat: 18 closes worse than 15 (2.4e-3 against 1.7e-3); 15 is kept
    and 21 never tried. An equal gap is no better either."""
    raised, starts = _raise({18: 2.4e-3, 21: 1e-4, 24: 1e-5}, first_gap=1.7e-3)
    assert raised.model.degree == 15 and raised.kept == 1
    assert raised.solution.tau_coeffs[0] == 15.0
    assert [s[0] for s in starts] == [18]
    assert raised.stop == "at degree 18 the circles close no better (2.4e-03)"
    assert raised.describe().startswith("the later circles' series of degree 15 (the "
                                        "circles' largest seam gap 1.7e-03); at degree 18")
    equal, _ = _raise({18: 3e-3, 21: 3e-3, 24: 1e-5})
    assert equal.model.degree == 18


def test_the_raising_stops_at_an_infeasible_start_or_a_failed_solve():
    """An infeasible start (the next series put an edge of regression into a strip) keeps
    the fold before it, and says where; so does a solve that does not converge."""
    raised, _ = _raise({18: 3e-3, 21: "infeasible", 24: 1e-5})
    assert raised.model.degree == 18
    assert raised.stop == ("at degree 21 that fold is infeasible: on crease 4's right side "
                           "the ruling at s = 0.7 reaches its edge of regression inside the "
                           "sheet (upsilon_exit = -2 < margin 1e-06)")
    raised, _ = _raise({18: 3e-3, 21: "too few", 24: 1e-5})
    assert raised.model.degree == 18
    assert raised.stop.startswith("at degree 21 the pattern cannot be solved: creases 3 and "
                                  "4: only 40 of the 256 rulings")
    for message in ("Iteration limit reached", "time limit reached (solver.time_limit)"):
        raised, _ = _raise({18: message, 21: 1e-4, 24: 1e-5})
        assert raised.model.degree == 15
        assert raised.stop == f"at degree 18 the solve did not converge ({message})"


def test_the_raising_stops_at_the_time_limit():
    """No step starts after the deadline; the fold kept is the last one solved."""
    now = [0.0]

    def clock() -> float:
        now[0] += 1.0  # one second a look
        return now[0]

    raised, starts = _raise({18: 3e-3, 21: 1e-3, 24: 1e-5}, deadline=2.5, clock=clock)
    assert [s[0] for s in starts] == [18, 21]  # looked at 1 and 2 s; at 3 s it stops
    assert raised.model.degree == 21
    assert raised.stop == "the time limit came before degree 24"


# --- the lowest degree first, the full one where it fails ---------------------------

def _widening(outcome: str, degree: int) -> Widening:
    """A stand-in widening at ``degree``: "whole" (converged on the whole pattern),
    "failed" (not converged), "stopped" (short of the whole pattern) or "flat"."""
    fold = _fold(_Model(degree), 1e-3, "Optimization terminated successfully"
                 if outcome in ("whole", "flat", "stopped") else "Iteration limit reached")
    return Widening(fold, _Model(degree), (1.0,), flat=outcome == "flat",
                    stopped=outcome == "stopped")


def _widen(outcomes: dict[int, str], tried: list[int]):
    def widen(rung: int) -> Widening:
        tried.append(rung)
        if outcomes[rung] == "infeasible":
            raise InfeasibleStartError(f"the starting fold is infeasible at {rung}; more")
        return _widening(outcomes[rung], rung)
    return widen


@pytest.mark.parametrize("low, full, tried, kept, note", [
    ("whole", "whole", [15], 15, ""),  # raised after: Raised says the degree
    ("flat", "whole", [15], 15, ""),  # nothing folds at any degree
    ("infeasible", "whole", [15, 24], 24, "the later circles' series of degree 24 (at "
     "degree 15: the starting fold is infeasible at 15)"),
    ("failed", "whole", [15, 24], 24, "the later circles' series of degree 24 (at "
     "degree 15: Iteration limit reached)"),
    ("stopped", "failed", [15, 24], 15, "the later circles' series of degree 15"),
    ("failed", "infeasible", [15, 24], 15, "the later circles' series of degree 15"),
    ("infeasible", "failed", [15, 24], 24, "the later circles' series of degree 24 (at "
     "degree 15: the starting fold is infeasible at 15)"),
])
def test_where_the_lowest_degree_gives_no_fold_the_full_degree_is_solved(low, full, tried,
                                                                         kept, note):
    """As before the degree was raised, the full degree from the spec's start: kept where
    it converges on the whole pattern, or where the lowest gave no fold at all."""
    seen: list[int] = []
    widening, said = pipeline._widen_rungs(_widen({15: low, 24: full}, seen),
                                           [15, 18, 21, 24], deadline=float("inf"))
    assert seen == tried and widening.model.degree == kept and said == note


def test_without_time_or_a_fold_at_either_degree():
    """No time left: the lowest degree's outcome, not the full degree tried; no fold at
    either: the lowest degree's refusal. One degree (open patterns): it alone."""
    seen: list[int] = []
    widening, said = pipeline._widen_rungs(_widen({15: "failed", 24: "whole"}, seen),
                                           [15, 24], deadline=0.0)
    assert seen == [15] and widening.model.degree == 15
    assert said == "the later circles' series of degree 15"
    with pytest.raises(InfeasibleStartError, match="infeasible at 15"):
        pipeline._widen_rungs(_widen({15: "infeasible", 24: "infeasible"}, []), [15, 24],
                              deadline=float("inf"))
    seen = []
    widening, said = pipeline._widen_rungs(_widen({24: "failed"}, seen), [24],
                                           deadline=float("inf"))
    assert seen == [24] and said == ""


def test_an_open_pattern_keeps_the_one_full_degree():
    """The 3-crease pleat of conftest (open arcs): its later creases' series have the
    full degree, solved once, and the message says nothing of raising it."""
    from conftest import PLEAT

    spec = parse_spec(PLEAT)
    solved = solve_spec(spec)
    assert solved.model.propagated == propagated_degree(spec.basis.degree, spec.basis.nodes,
                                                        False)
    assert "later circles" not in solved.solution.message
    from foldopt.report.result_page import crease_table
    from foldopt.result import crease_rows

    result = result_of(spec, solved)
    assert "seam gap" not in crease_table(result)
    assert all(np.isnan(r["seam_gap"]) for r in crease_rows(result))


# --- on a real hat -------------------------------------------------------------------

def _hat(count: int) -> dict:
    """configs/bauhaus_hat.yaml with ``count`` circles (``tests/test_pattern_growth.py``)
    at degree 4, 32 nodes: propagated degrees 10, 12, 14, 15."""
    spec = _shipped_hat(count)
    spec["basis"] = {"degree": 4, "nodes": 32}
    spec["solver"] = {"grid_points": 241}
    return spec


@pytest.fixture(scope="module")
def hat3():
    spec = parse_spec(_hat(3))
    solved = solve_spec(spec)
    return solved, result_of(spec, solved)


def test_the_seam_gaps_are_those_of_the_results_circles(hat3):
    """``PatternModel.seam_gaps`` (each circle integrated from its own fields, 1024
    Magnus steps) against the distance between the ends of the result's 3-D circles
    (placed on the strip before them, integrated on the 241-point output grid): to
    1e-6, and crease 0 closed to round-off (a constraint of the solve)."""
    solved, result = hat3
    gaps = solved.model.seam_gaps(solved.solution.evaluation)
    ends = [np.linalg.norm(c.solution.fields.crease_xyz[-1] - c.solution.fields.crease_xyz[0])
            for c in result.creases]
    assert gaps[0] < 1e-10
    np.testing.assert_allclose(gaps, ends, atol=1e-6)
    assert max(gaps) > 1e-5  # the outer circles' gaps are no round-off: a real comparison


def test_a_hat_keeps_the_degree_it_says_and_its_circles_close_no_worse(hat3):
    """The optimizer's message says which degrees were solved; the result's later circles
    have the kept degree's series, crease 0 its own; the fold kept closes at least as
    well as the first degree's; it converged and no rulings cross."""
    solved, result = hat3
    message = result.optimizer.message
    assert result.converged, message
    assert "the later circles' series" in message
    kept = solved.model.propagated
    assert kept in (10, 12, 14, 15)
    said = (f"raised from degree 10 to {kept}" if kept > 10 else "series of degree 10")
    assert said in message
    # regression guard, the code's own output (2026-12-17, `solve_spec(parse_spec(
    # _hat(3)))`): raised all the way, largest seam gaps 5.0e-2, 2.4e-2, 1.2e-2, 9.3e-3
    assert kept == 15 and ("(the circles' largest seam gap at degree 10, 12, 14, 15: "
                           "5.0e-02, 2.4e-02, 1.2e-02, 9.3e-03)") in message
    sizes = [m.basis.size for m in solved.model.models]
    assert sizes == [2 * 4 + 1] + [2 * kept + 1] * 2
    assert crossed_rulings(result) == []
    shown = message.split("largest seam gap at degree ")[1].split(")")[0].split(": ")[1]
    gaps = [float(g) for g in shown.split(", ")]
    assert gaps == sorted(gaps, reverse=True) and len(set(gaps)) == len(gaps)
    assert max(solved.model.seam_gaps(solved.solution.evaluation)) == pytest.approx(
        gaps[-1], rel=0.06)  # printed to 2 digits


def test_info_and_the_page_show_each_circles_seam_gap(hat3, tmp_path, monkeypatch):
    """``crease_rows`` gives each circle's seam gap (the result's curve, as above); ``foldopt
    info`` prints it as a last column of a closed pattern's table, whole even into a pipe
    80 columns wide, and the page's table has it too. An open pattern has no such column
    (``tests/test_multi_crease_edge.py``: its last column is the energy share)."""
    from typer.testing import CliRunner

    from foldopt.cli import app
    from foldopt.report.result_page import crease_table
    from foldopt.result import crease_rows
    from foldopt.store import write_result

    solved, result = hat3
    rows = crease_rows(result)
    np.testing.assert_allclose([r["seam_gap"] for r in rows],
                               solved.model.seam_gaps(solved.solution.evaluation), atol=1e-6)
    path = tmp_path / "hat3.h5"
    write_result(result, path)
    monkeypatch.delenv("COLUMNS", raising=False)  # a pipe, as wide as the table needs
    out = CliRunner().invoke(app, ["info", str(path)], terminal_width=80)
    assert out.exit_code == 0, out.output
    header = next(line for line in out.output.splitlines() if "M/V" in line)
    assert header.split()[-2:] == ["seam", "gap"]
    printed = [float(line.split()[-1]) for line in out.output.splitlines()
               if line.split()[:1] in (["0"], ["1"], ["2"])]
    np.testing.assert_allclose(printed, [r["seam_gap"] for r in rows], rtol=0.06, atol=1e-9)
    page = crease_table(result)
    assert "seam gap" in page
    for r in rows:
        assert f'<td class="num">{r["seam_gap"]:.1e}</td></tr>' in page
