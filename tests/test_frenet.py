"""The folded crease by the Magnus method (:func:`foldopt.surface.fold_crease`).

Independent checks: a helix (constant curvature and torsion) against its closed form,
the frame turning about the fixed Darboux axis; varying fields against scipy's
adaptive DOP853 (:func:`foldopt.surface.fold_crease_ode`) at a tight tolerance, both
ways along the crease; the order of convergence (4) from two step sizes; the scan of
the step rotations against their product one at a time.
"""

from __future__ import annotations

import numpy as np
import pytest

from foldopt.frenet import exp_and_jacobian, prefix_products
from foldopt.surface import fold_crease, fold_crease_ode


def _constant(value: float):
    return lambda s: np.full(np.shape(s), float(value))


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _helix(s: np.ndarray, kappa: float, tau: float, frame: np.ndarray):
    """Position and frame rows of the curve of constant ``kappa``, ``tau`` from the
    origin with the frame rows ``frame``: the frame turns about the fixed axis
    ``(tau T0 + kappa b0) / c`` at the rate ``c = sqrt(kappa^2 + tau^2)``."""
    T0, n0, b0 = frame
    c = np.hypot(kappa, tau)
    cs, sn = np.cos(c * s)[:, None], np.sin(c * s)[:, None]
    axis = tau * T0 + kappa * b0
    T = T0 * cs + (kappa / c) * n0 * sn + (tau / c**2) * axis * (1 - cs)
    dT = -c * T0 * sn + kappa * n0 * cs + (tau / c) * axis * sn
    n = dT / kappa
    xyz = (T0 * sn / c + kappa * n0 * (1 - cs) / c**2
           + (tau / c**2) * axis * (s[:, None] - sn / c))
    return xyz, np.stack([T, n, np.cross(T, n)], axis=1)


def _fields():
    """Curvature, torsion and fold angle that all vary along the crease."""
    return (lambda s: 1.0 + 0.5 * np.cos(s), lambda s: 0.7 * np.sin(2.0 * s),
            lambda s: 1.0 + 0.3 * np.asarray(s))


def test_a_helix_matches_its_closed_form():
    kappa_g, gamma, tau = 0.8, 1.0, 0.6
    kappa = kappa_g / np.cos(0.5 * gamma)
    s = np.linspace(0.0, 9.0, 57)
    frame = _rotation(3)
    xyz, rows = fold_crease(s, _constant(kappa_g), _constant(tau), _constant(gamma),
                            frame=frame)
    ref_xyz, ref_rows = _helix(s, kappa, tau, frame)
    np.testing.assert_allclose(rows, ref_rows, atol=1e-13)
    np.testing.assert_allclose(xyz, ref_xyz, atol=1e-12)


@pytest.mark.parametrize("backwards", [False, True])
def test_varying_fields_match_an_adaptive_runge_kutta_integration(backwards):
    kappa_g, tau, gamma = _fields()
    rng = np.random.default_rng(7)
    s = np.sort(np.concatenate([[0.0, 2 * np.pi], rng.uniform(0.0, 2 * np.pi, 60)]))
    s = s[::-1] if backwards else s
    origin, frame = np.array([0.3, -1.0, 2.0]), _rotation(5)
    xyz, rows = fold_crease(s, kappa_g, tau, gamma, origin=origin, frame=frame)
    ref_xyz, ref_rows = fold_crease_ode(s, kappa_g, tau, gamma, origin=origin, frame=frame,
                                        rtol=1e-13)
    length = 2 * np.pi
    assert np.abs(xyz - ref_xyz).max() < 1e-11 * length
    assert np.abs(rows - ref_rows).max() < 1e-11
    # the frame stays orthonormal along the whole product of step rotations
    np.testing.assert_allclose(rows @ np.swapaxes(rows, 1, 2),
                               np.broadcast_to(np.eye(3), rows.shape), atol=1e-13)


def test_the_error_falls_with_the_fourth_power_of_the_step():
    kappa_g, tau, gamma = _fields()
    s = np.linspace(0.0, 2 * np.pi, 241)
    ref_xyz, ref_rows = fold_crease_ode(s, kappa_g, tau, gamma, rtol=1e-13)
    errors = []
    for max_turn in (0.08, 0.04):
        xyz, rows = fold_crease(s, kappa_g, tau, gamma, max_turn=max_turn)
        errors.append(max(np.abs(xyz - ref_xyz).max(), np.abs(rows - ref_rows).max()))
    assert errors[1] > 1e-12  # well above the reference's own error
    assert 10.0 < errors[0] / errors[1] < 24.0  # 2^4 = 16


def test_one_point_is_the_start():
    xyz, rows = fold_crease(np.array([1.5]), *_fields(), origin=np.ones(3))
    np.testing.assert_array_equal(xyz, np.ones((1, 3)))
    np.testing.assert_array_equal(rows, np.eye(3)[None])


@pytest.mark.parametrize("n", [0, 1, 2, 7, 16, 1000, 1025])
def test_the_prefix_products_are_the_running_product(n):
    """The scan in blocks against the product taken one rotation at a time."""
    w = np.random.default_rng(n).normal(size=(n, 3))
    E = exp_and_jacobian(w)[0] if n else np.zeros((0, 3, 3))
    running = [np.eye(3)]
    for e in E:
        running.append(running[-1] @ e)
    np.testing.assert_allclose(prefix_products(E), np.array(running), atol=1e-12)


def test_a_two_point_grid_follows_fields_that_vary_between_its_points():
    """The steps are set by the angular speed between the grid's points too: ``kappa_g``
    vanishes at both ends and midpoint of ``[0, pi]`` and is 3 between."""
    kappa_g = lambda s: 3.0 * np.sin(2.0 * np.asarray(s)) ** 2  # noqa: E731
    tau, gamma = _constant(0.2), _constant(0.5)
    s = np.array([0.0, np.pi])
    xyz, rows = fold_crease(s, kappa_g, tau, gamma)
    ref_xyz, ref_rows = fold_crease_ode(s, kappa_g, tau, gamma, rtol=1e-13)
    assert np.abs(xyz - ref_xyz).max() < 1e-11 * np.pi
    assert np.abs(rows - ref_rows).max() < 1e-11


def test_scalar_fields_a_repeated_point_and_a_straight_crease():
    """Constant fields given as plain numbers, and a grid that repeats a point, give the
    helix; no curvature and no torsion give the straight line ``X = s T0``."""
    kappa_g, tau, gamma = 0.8, 0.6, 1.0
    s = np.array([0.0, 1.0, 1.0, 2.5])
    xyz, rows = fold_crease(s, lambda x: kappa_g, lambda x: tau, lambda x: gamma)
    ref_xyz, ref_rows = _helix(s, kappa_g / np.cos(0.5 * gamma), tau, np.eye(3))
    np.testing.assert_allclose(xyz, ref_xyz, atol=1e-12)
    np.testing.assert_allclose(rows, ref_rows, atol=1e-13)
    frame = _rotation(2)
    xyz, rows = fold_crease(np.linspace(0, 3, 7), _constant(0.0), _constant(0.0),
                            _constant(1.0), frame=frame)
    np.testing.assert_allclose(xyz, np.linspace(0, 3, 7)[:, None] * frame[0], atol=1e-15)
    np.testing.assert_allclose(rows, np.broadcast_to(frame, rows.shape), atol=1e-15)


def test_fields_that_are_not_finite_are_refused_and_a_fold_angle_near_pi_stays_bounded():
    s = np.linspace(0.0, 1.0, 11)
    with pytest.raises(RuntimeError, match="not finite"):
        fold_crease(s, lambda x: np.where(x > 0.5, np.inf, 1.0), _constant(0.0),
                    _constant(1.0))
    with pytest.raises(ValueError, match="at least one point"):
        fold_crease(np.array([]), *_fields())
    with pytest.raises(RuntimeError, match="turns too fast"):
        fold_crease(s, _constant(1.0), _constant(1e300), _constant(1.0))
    # kappa = 1 / cos((pi - 1e-4) / 2) = 2e4: 4e6 steps capped at MAX_STEPS, the frame
    # stays a frame
    xyz, rows = fold_crease(s, _constant(1.0), _constant(0.0), _constant(np.pi - 1e-4))
    assert np.all(np.isfinite(xyz))
    np.testing.assert_allclose(rows @ np.swapaxes(rows, 1, 2),
                               np.broadcast_to(np.eye(3), rows.shape), atol=1e-10)
