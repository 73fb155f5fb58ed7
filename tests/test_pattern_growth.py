"""A pattern grown one crease at a time (:func:`foldopt.continuation.solve_by_growing`)
on real patterns: the Bauhaus hat, whose start is infeasible with more than a few
circles (``docs/multi-crease.md``).

``tests/test_continuation.py`` checks the growing itself on a stand-in model; here the
fold it reaches is checked as every other pattern's is: converged, every strip
isometric to its flat strip, the strips meeting at every crease at its fold angle
(the checks of ``tests/test_multi_crease_edge.py``), and equal to the fold solved at
once where both can be had (the whole pattern's start refused once, so that a
3-crease pleat, whose start is feasible, is grown from its first two creases).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import PLEAT
from test_multi_crease_edge import (
    test_every_strip_is_isometric_to_its_flat_strip as isometric,
)
from test_multi_crease_edge import (
    test_strips_meet_along_each_crease_at_its_fold_angle as meeting,
)

from foldopt import continuation
from foldopt.optimize import InfeasibleStartError
from foldopt.pipeline import run
from foldopt.result import crossed_rulings
from foldopt.spec import parse_spec


def _hat(count: int) -> dict:
    """configs/bauhaus_hat.yaml with ``count`` circles and a cheap basis (degree 4, 24
    nodes; about 10 s for 4 circles). At this resolution the outer creases' 3-D curves
    do not quite close (the mesh's edges across the seam of the outermost circle
    stretch by ~1 %) and the strips meet at the circles' fold angles to ~1e-3 rad only,
    so the isometry and continuity of a grown fold are checked on the pleat."""
    return {
        "name": f"hat{count}",
        "crease": {"kappa_g": 1, "s": [0, "2*pi"], "closed": True},
        "sheet": {"width_left": 0.1, "width_right": 0.05},
        "creases": {"count": count, "family": "concentric", "spacing": 0.1},
        "material": {"K": 100, "gamma0": "pi/2"},
        "fold": {"mode": "natural", "lobes": 2},
        "basis": {"degree": 4, "nodes": 24},
        "solver": {"grid_points": 161},
    }


def _grown(spec: dict, monkeypatch: pytest.MonkeyPatch):
    """``spec`` solved by growing it from its first two creases: the whole pattern's
    start (feasible) refused once, as where it is infeasible."""
    original = continuation.solve_by_growing
    calls = []

    def grow(model_at, count, solve_on, tau, gamma, **kw):
        def once_refused(model, *a, **k):
            if not calls:  # the first solve is the whole pattern's
                calls.append(len(model.models))
                raise InfeasibleStartError("the whole pattern's start, refused here")
            return solve_on(model, *a, **k)

        return original(model_at, count, once_refused, tau, gamma, **kw)

    with monkeypatch.context() as m:
        m.setattr("foldopt.pipeline.solve_by_growing", grow)
        result = run(parse_spec(spec))
    assert calls == [spec["creases"]["count"]], "the whole pattern was not tried first"
    return result


@pytest.fixture(scope="module")
def pleats():
    """The 3-crease pleat of conftest.PLEAT solved at once, and grown from its first two
    creases."""
    with pytest.MonkeyPatch.context() as mp:
        return run(parse_spec(PLEAT)), _grown(PLEAT, mp)


@pytest.fixture(scope="module")
def hats4():
    """The 4-circle hat solved at once, and grown from its first two circles."""
    with pytest.MonkeyPatch.context() as mp:
        return run(parse_spec(_hat(4))), _grown(_hat(4), mp)


def test_a_hat_grown_circle_by_circle_reaches_the_fold_solved_at_once(hats4):
    """Converged, every circle folded the way it is assigned, no rulings crossing on the
    output grid, and the fold solved at once (energy to 1e-6, fold angles to 1e-4)."""
    direct, grown = hats4
    assert grown.converged, grown.optimizer.message
    assert "adding the creases one at a time" in grown.optimizer.message
    signs = [np.sign(c.solution.fields.gamma).mean() for c in grown.creases]
    assert signs == [1.0, -1.0, 1.0, -1.0]
    assert crossed_rulings(grown) == []
    assert grown.energy.total == pytest.approx(direct.energy.total, rel=1e-6)
    for a, b in zip(grown.creases, direct.creases, strict=True):
        np.testing.assert_allclose(a.solution.fields.gamma, b.solution.fields.gamma, atol=1e-4)


def test_growing_a_pattern_reaches_the_fold_solved_at_once(pleats):
    """Energies to 1e-6 relative, every crease's fold angle to 1e-4 rad."""
    direct, grown = pleats
    assert direct.converged and "one at a time" not in direct.optimizer.message
    assert grown.converged and "adding the creases one at a time" in grown.optimizer.message
    assert grown.energy.total == pytest.approx(direct.energy.total, rel=1e-6)
    for a, b in zip(grown.creases, direct.creases, strict=True):
        np.testing.assert_allclose(a.solution.fields.gamma, b.solution.fields.gamma, atol=1e-4)


def test_the_grown_pleat_is_isometric_and_continuous(pleats):
    """The checks of tests/test_multi_crease_edge.py on the grown fold: every strip's mesh
    keeps its flat edge lengths to its chord error, and the strips meet at every crease
    at its fold angle."""
    isometric(pleats[1])
    meeting(pleats[1])


# --- rulings that cross between the nodes ------------------------------------------------


def _moved(result, crease: int, side: str, i: int, exit_xy: np.ndarray):
    """``result`` with ruling ``i`` of ``crease``'s ``side`` ending at ``exit_xy``."""
    import dataclasses

    c = result.creases[crease]
    r = c.solution.side(side)
    xy = r.exit_xy.copy()
    xy[i] = exit_xy
    sol = dataclasses.replace(c.solution, **{side: dataclasses.replace(r, exit_xy=xy)})
    creases = list(result.creases)
    creases[crease] = dataclasses.replace(c, solution=sol)
    return dataclasses.replace(result, creases=tuple(creases))


def test_crossed_rulings_finds_rulings_that_meet_inside_the_sheet(pleats):
    """A valid fold has none; a ruling turned to cross its neighbour inside the sheet is
    found, on its crease and side, with where along the crease; the summary warns."""
    from typer.testing import CliRunner

    from foldopt.cli import app
    from foldopt.store import write_result

    direct = pleats[0]
    assert crossed_rulings(direct) == []
    c = direct.creases[1]
    f, r = c.solution.fields, c.solution.right
    i = f.s.size // 2
    # ruling i turned to end past where ruling i + 1 ends: it crosses it inside the sheet
    bad = _moved(direct, 1, "right", i, 2 * r.exit_xy[i + 1] - r.exit_xy[i])
    found = crossed_rulings(bad)
    assert [(x.crease, x.side) for x in found] == [(1, "right")]
    assert abs(found[0].s - f.s[i]) <= f.s[1] - f.s[0]
    path = write_result(bad, Path(tempfile.mkdtemp()) / "bad.h5")
    out = CliRunner().invoke(app, ["info", str(path)])
    assert "crease 1's right side: its rulings cross inside the sheet" in out.output


def test_where_growing_fails_the_whole_pattern_is_widened(monkeypatch, pleats):
    """A pattern that cannot be grown (refused here) is solved as before growing was
    tried: the whole pattern, narrowed and widened; its fold is the one solved at once."""
    def refuse(*a, **k):
        raise InfeasibleStartError("adding crease 2 of 3: refused here")

    monkeypatch.setattr("foldopt.pipeline.solve_by_growing", refuse)
    result = run(parse_spec(PLEAT))
    assert result.converged
    assert result.energy.total == pytest.approx(pleats[0].energy.total, rel=1e-9)
