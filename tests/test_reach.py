"""The ruling angles that reach the edge of the widening's target sheet (foldopt.reach).

Independent checks: the window of a circle's inner band against the closed-form
grazing angle ``cos beta = 1 - w``; a ruling just inside / outside the window
leaves by the edge / runs back to the crease (the exit search itself); the
constraint's derivative against central differences.
"""
from __future__ import annotations

import numpy as np
import pytest

from foldopt.basis import FourierBasis
from foldopt.conventions import EXIT_CREASE, EXIT_EDGE
from foldopt.crease import FlatCrease, Sheet
from foldopt.domain import ruling_exits
from foldopt.reach import ReachConstraint, reach_window


def _constant(value):
    return lambda s: np.full(np.shape(s), float(value))


def _annulus(w: float, radius: float = 1.0) -> Sheet:
    k = 1.0 / radius
    crease = FlatCrease.from_curvature(_constant(k), _constant(0.0), 0.0, 2 * np.pi * radius,
                                       closed=True)
    return Sheet(crease, _constant(w), _constant(0.0), _constant(w), _constant(0.0))


@pytest.mark.parametrize(("w", "radius"), [(0.2, 1.0), (0.5, 1.0), (0.3, 2.0)])
def test_the_inner_band_window_is_the_grazing_angle(w, radius):
    sheet = _annulus(w, radius)
    s = np.linspace(0, 2 * np.pi * radius, 7, endpoint=False)
    lo, hi = reach_window(sheet, 0, s)  # left: the inner band
    grazing = np.arccos(1.0 - w / radius)
    np.testing.assert_allclose(lo, grazing, atol=1e-7)
    np.testing.assert_allclose(hi, np.pi - grazing, atol=1e-7)
    lo, hi = reach_window(sheet, 1, s)  # the outer band: every ruling reaches its edge
    assert np.all(lo == 0.0) and np.all(hi == np.pi)


def test_rulings_either_side_of_the_window_end_leave_by_edge_and_by_crease():
    """On a non-circular crease (an ellipse-like one) the window's ends are where the
    ruling stops reaching the edge: inside it leaves by the edge, outside it runs back
    to the crease (or, near grazing, the exit search finds no crossing at all and
    reports ``v_exit = 0``: not a ruling that reaches the edge either)."""
    kappa = lambda s: 1.0 + 0.4 * np.cos(2 * np.asarray(s))  # noqa: E731  (turns 2 pi)
    kappa_p = lambda s: -0.8 * np.sin(2 * np.asarray(s))  # noqa: E731
    crease = FlatCrease.from_curvature(kappa, kappa_p, 0.0, 2 * np.pi, closed=True)
    sheet = Sheet(crease, _constant(0.25), _constant(0.0), _constant(0.25), _constant(0.0))
    s = np.linspace(0, 2 * np.pi, 9, endpoint=False)
    lo, hi = reach_window(sheet, 0, s)
    assert np.all(lo > 0.1) and np.all(hi < np.pi - 0.1)
    for bound, sign in ((lo, 1.0), (hi, -1.0)):
        inside = ruling_exits(sheet, "left", s, bound + sign * 1e-5)
        outside = ruling_exits(sheet, "left", s, bound - sign * 1e-5)
        assert np.all((inside.through == EXIT_EDGE) & (inside.v_exit > 0))
        assert np.all((outside.through == EXIT_CREASE) | (outside.v_exit == 0))


def test_the_reach_constraint_derivative_matches_central_differences():
    sheet = _annulus(0.2)
    basis = FourierBasis(0.0, 2 * np.pi, 4)
    s = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    reach = ReachConstraint.of(sheet, s, basis.matrices(s))
    assert reach.active
    rng = np.random.default_rng(3)
    tau = 0.4 * rng.normal(size=basis.size)
    gamma = basis.constant(1.2)
    gamma[1:] = 0.1 * rng.normal(size=basis.size - 1)
    x = np.concatenate([tau, gamma])
    J = reach.jacobian(tau, gamma)
    assert J.shape == (2 * s.size, x.size)  # the inner band's two ends; the outer: none
    h = 1e-6
    fd = np.array([(reach.values(*np.split(x + h * e, 2)) - reach.values(*np.split(x - h * e, 2)))
                   / (2 * h) for e in np.eye(x.size)]).T
    np.testing.assert_allclose(J, fd, atol=1e-7 * np.abs(fd).max())
    # beta itself: arccot(tau_side / kappa_n) on the inner band (sigma = +1, left)
    V, V1, _ = basis.matrices(s)
    kn = np.tan(0.5 * (V @ gamma))
    ts = V @ tau + 0.5 * (V1 @ gamma)
    np.testing.assert_allclose(reach.beta(tau, gamma)[0], np.arctan2(kn, ts), atol=1e-12)
