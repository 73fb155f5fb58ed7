"""Closed creases: the periodic basis, the flat closed sheet, the closure residuals.

Independent checks: the Fourier basis against its closed-form derivative; the
energy of a planar-uniform fold of a circle in an annulus against the closed
form (four quarter circles of ``docs/geometry.md``); the closure residuals of
:mod:`foldopt.closure` against an adaptive Runge-Kutta integration of
Frenet-Serret (``foldopt.surface.fold_crease_ode``), and their Jacobian against
central differences; the closed start closes.
"""

from __future__ import annotations

import numpy as np
import pytest

from foldopt.basis import FourierBasis, basis_from_attrs
from foldopt.closure import Closure, NoClosedFoldError, closed_start, harmonic_phase
from foldopt.crease import FlatCrease, Sheet, SheetError
from foldopt.energy import EnergyModel
from foldopt.surface import fold_crease_ode


def _constant(value):
    return lambda s: np.full(np.shape(s), float(value))


CIRCLE = FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, 2 * np.pi, closed=True)
BASIS = FourierBasis(0.0, 2 * np.pi, 6)


def test_fourier_basis_values_and_derivatives_match_the_closed_form():
    rng = np.random.default_rng(4)
    basis = FourierBasis(0.3, 2.8, 4)
    c = rng.normal(size=basis.size)
    s = rng.uniform(0.3, 2.8, 50)
    u = basis.omega * (s - 0.3)
    k = np.arange(1, 5)[:, None]
    a, b = c[1::2][:, None], c[2::2][:, None]
    f = c[0] + (a * np.cos(k * u) + b * np.sin(k * u)).sum(axis=0)
    w = basis.omega
    f1 = (k * w * (-a * np.sin(k * u) + b * np.cos(k * u))).sum(axis=0)
    f2 = (-(k * w) ** 2 * (a * np.cos(k * u) + b * np.sin(k * u))).sum(axis=0)
    np.testing.assert_allclose(basis.evaluate(c, s), f, atol=1e-13)
    np.testing.assert_allclose(basis.evaluate(c, s, derivative=1), f1, atol=1e-12)
    np.testing.assert_allclose(basis.evaluate(c, s, derivative=2), f2, atol=1e-11)
    np.testing.assert_allclose(basis.evaluate(c, np.array([0.3])),
                               basis.evaluate(c, np.array([2.8])), atol=1e-13)
    assert basis_from_attrs(basis.attrs()) == basis


def test_a_crease_declared_closed_must_close():
    with pytest.raises(SheetError, match="turn once"):
        FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, 1.5 * np.pi, closed=True)
    # turns once but does not come back (a spiral-like curvature)
    k = lambda s: 1.0 + 0.3 * np.sin(np.asarray(s) / 2)  # noqa: E731
    kp = lambda s: 0.15 * np.cos(np.asarray(s) / 2)  # noqa: E731
    from scipy.integrate import quad
    length = 2 * np.pi
    turning = quad(k, 0, length)[0]
    with pytest.raises(SheetError, match=r"turn once|does not close"):
        FlatCrease.from_curvature(k, kp, 0.0, length * 2 * np.pi / turning, closed=True)


@pytest.mark.parametrize(("w_in", "w_out", "gamma"), [(0.3, 0.4, 1.1), (0.6, 0.2, 2.0),
                                                       (0.05, 0.05, 0.4)])
def test_planar_uniform_annulus_energy_matches_the_closed_form(w_in, w_out, gamma):
    """``E_B = 2 pi tan(gamma/2)^2 [-ln(1 - w_in) + ln(1 + w_out)]``: the quarter-circle
    closed form of docs/geometry.md, four times; the crease energy likewise."""
    sheet = Sheet(CIRCLE, _constant(w_in), _constant(0.0), _constant(w_out), _constant(0.0))
    sheet.check()
    model = EnergyModel(sheet, basis=BASIS, nodes=32, K=7.0, gamma0=np.pi / 2)
    ev = model.evaluate(np.zeros(BASIS.size), BASIS.constant(gamma))
    exact = 2 * np.pi * np.tan(gamma / 2) ** 2 * (-np.log(1 - w_in) + np.log(1 + w_out))
    assert sum(ev.bending.values()) == pytest.approx(exact, rel=1e-13)
    crease = 0.5 * 7.0 * 2 * np.pi * (np.cos(gamma / 2) - np.cos(np.pi / 4)) ** 2
    assert ev.crease_energy == pytest.approx(crease, rel=1e-13)


def test_closed_quadrature_converges_spectrally():
    """A wavy fold of the annulus: the periodic trapezoid rule at 16, 32 nodes against
    512 (smooth periodic integrand: error falls faster than any power)."""
    sheet = Sheet(CIRCLE, _constant(0.3), _constant(0.0), _constant(0.4), _constant(0.0))
    tau = np.zeros(BASIS.size)
    tau[3], tau[4] = 0.2, 0.05
    gamma = BASIS.constant(1.1)
    gamma[1] = 0.05
    energies = [EnergyModel(sheet, basis=BASIS, nodes=n, K=10, gamma0=1.0)
                .evaluate(tau, gamma).total for n in (12, 24, 48, 512)]
    errors = [abs(e - energies[-1]) / energies[-1] for e in energies[:-1]]
    assert errors[1] < 1e-6 and errors[2] < 1e-12
    assert errors[2] < 1e-3 * errors[1] or errors[2] < 1e-14


def _reference_residual(crease, basis, tau, gamma):
    """The closure residuals from an adaptive Runge-Kutta (DOP853) integration."""
    s = np.array([crease.s0, 0.5 * (crease.s0 + crease.s1), crease.s1])
    xyz, frame = fold_crease_ode(s, crease.kappa_g, lambda x: basis.evaluate(tau, x),
                                 lambda x: basis.evaluate(gamma, x), rtol=1e-13)
    P = frame[0] @ frame[-1].T
    rho = 0.5 * np.array([P[2, 1] - P[1, 2], P[0, 2] - P[2, 0], P[1, 0] - P[0, 1]])
    return rho, frame[0] @ (xyz[-1] - xyz[0]) / crease.length


def _random_fields(seed):
    rng = np.random.default_rng(seed)
    tau = rng.normal(scale=0.3, size=BASIS.size) / (1 + np.arange(BASIS.size))
    gamma = BASIS.constant(1.0)
    gamma[1:] = rng.normal(scale=0.05, size=BASIS.size - 1) / (1 + np.arange(BASIS.size - 1))
    return tau, gamma


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closure_residuals_match_a_runge_kutta_integration(seed):
    tau, gamma = _random_fields(seed)
    r = Closure(CIRCLE, BASIS, steps=1024)(tau, gamma)
    rho, position = _reference_residual(CIRCLE, BASIS, tau, gamma)
    np.testing.assert_allclose(r.residual[:3], rho, atol=1e-9)
    # the trapezoid rule is only second order while the loop is open: ~1e-7 here
    np.testing.assert_allclose(r.residual[3:], position, atol=1e-6)


@pytest.mark.parametrize("seed", [0, 3])
def test_closure_jacobian_matches_central_differences(seed):
    tau, gamma = _random_fields(seed)
    closure = Closure(CIRCLE, BASIS, steps=256)
    r = closure(tau, gamma, jacobian=True)
    x = np.concatenate([tau, gamma])
    fd = np.empty_like(r.jacobian)
    h = 1e-6
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        fd[:, i] = (closure(*np.split(x + e, 2)).residual
                    - closure(*np.split(x - e, 2)).residual) / (2 * h)
    np.testing.assert_allclose(r.jacobian, fd, atol=1e-8 * np.abs(fd).max())


@pytest.mark.parametrize("lobes", [2, 3, 4])
def test_the_closed_start_closes_to_the_runge_kutta_tolerance(lobes):
    """The n-lobed start is closed (checked with the independent integration), is
    non-planar, and has the torsion lobes it was asked for."""
    closure = Closure(CIRCLE, BASIS)
    gamma = BASIS.constant(0.8)
    tau = closed_start(closure, gamma, lobes=lobes)
    rho, position = _reference_residual(CIRCLE, BASIS, tau, gamma)
    assert np.abs(rho).max() < 1e-8 and np.abs(position).max() < 1e-8
    amplitudes = np.hypot(tau[1::2], tau[2::2])
    assert np.argmax(amplitudes) == lobes - 1
    s = np.linspace(0, 2 * np.pi, 401)
    xyz, _ = fold_crease_ode(s, CIRCLE.kappa_g, lambda x: BASIS.evaluate(tau, x),
                             lambda x: BASIS.evaluate(gamma, x))
    assert np.ptp(xyz[:, 2]) > 0.05  # Fenchel: a folded circle leaves its plane


def _oval(shift: float) -> FlatCrease:
    """``kappa_g = 1 + 0.2 cos 2(s + shift)``: one closed oval, ``s = 0`` moved along it
    by ``shift``."""
    return FlatCrease.from_curvature(
        lambda s: 1.0 + 0.2 * np.cos(2.0 * (np.asarray(s) + shift)),
        lambda s: -0.4 * np.sin(2.0 * (np.asarray(s) + shift)), 0.0, 2 * np.pi, closed=True)


def test_the_harmonic_phase_is_that_of_the_curvature():
    """``0.2 cos(2 u + 2 c) = 0.2 cos(2 u - phi)`` with ``phi = -2 c`` (mod 2 pi); none on a
    circle."""
    assert harmonic_phase(CIRCLE, 2) == 0.0
    for shift, phi in ((0.0, 0.0), (0.7, -1.4), (-1.2, 2.4)):
        assert harmonic_phase(_oval(shift), 2) == pytest.approx(phi, abs=1e-12)


@pytest.mark.parametrize("shift", [0.7, -1.2])
def test_the_closed_start_of_a_shifted_oval_is_the_shifted_start(shift):
    """The oval with ``s = 0`` moved by ``c`` starts from the same closed fold, moved:
    ``tau_c(s) = tau_0(s + c)``. The lobes alone are placed by the curvature's phase;
    the Newton steps from there differ a little (1e-2 of the amplitude here), where a
    start placed at ``s = 0`` would differ by the whole amplitude."""
    gamma = BASIS.constant(0.8)
    tau0 = closed_start(Closure(_oval(0.0), BASIS), gamma)
    tau = closed_start(Closure(_oval(shift), BASIS), gamma)
    s = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    amplitude = np.abs(BASIS.evaluate(tau0, s)).max()
    assert amplitude > 0.5
    # the lobes at the curvature's peaks: tau largest where kappa_g is (s = -c, pi - c)
    peaks = np.mod(np.array([-shift, np.pi - shift]), 2 * np.pi)
    assert BASIS.evaluate(tau, peaks).min() > 0.9 * amplitude
    difference = np.abs(BASIS.evaluate(tau, s) - BASIS.evaluate(tau0, s + shift)).max()
    assert difference < 0.03 * amplitude


def test_the_closed_start_of_a_crease_with_inflections_is_feasible_on_a_narrow_sheet():
    """A closed crease whose kappa_g changes sign (the bean of configs/shapes/,
    r = 1 + 0.3 cos 2phi + 0.08 cos phi, four inflections): the closed start closes
    (checked with the independent integration), has tau = 0 at every inflection
    (where the optimizer requires it, docs/geometry.md), and its rulings stop short
    of their edge of regression (upsilon_exit > 0) on a band a quarter as wide as the
    shipped 0.2. Before the start followed the turning angle, the arc-length lobes
    had |tau| ~ 2.5 at the inflections and upsilon_exit = -17 even at 1/64 of it."""
    from pathlib import Path

    from foldopt.pipeline import build_basis, build_sheet, scaled_sheet
    from foldopt.spec import parse_spec

    root = Path(__file__).resolve().parents[1]
    spec = parse_spec({"crease": {"curve": {"file": "shapes/bean_points.csv"}, "closed": True},
                       "sheet": {"width": 0.2}, "material": {"K": 100, "gamma0": "pi/2"},
                       "basis": {"degree": 6, "nodes": 64}}, base_dir=root / "configs")
    sheet = build_sheet(spec)
    crease, basis = sheet.crease, build_basis(spec)
    inflections = crease.inflections()
    assert inflections.size == 4
    gamma = basis.constant(np.pi / 2)
    tau = closed_start(Closure(crease, basis), gamma, lobes=2, inflections=inflections)
    rho, position = _reference_residual(crease, basis, tau, gamma)
    assert np.abs(rho).max() < 1e-8 and np.abs(position).max() < 1e-8
    np.testing.assert_allclose(basis.evaluate(tau, inflections), 0.0, atol=1e-12)
    model = EnergyModel(scaled_sheet(sheet, 0.25), basis=basis, nodes=64, K=100,
                        gamma0=np.pi / 2)
    assert model.evaluate(tau, gamma).min_upsilon > 0.1


def _reference_frame_turn(crease, basis, tau, gamma) -> float:
    """The angle (rad) by which the Runge-Kutta end frame misses the start frame."""
    s = np.array([crease.s0, 0.5 * (crease.s0 + crease.s1), crease.s1])
    _, frame = fold_crease_ode(s, crease.kappa_g, lambda x: basis.evaluate(tau, x),
                               lambda x: basis.evaluate(gamma, x), rtol=1e-13)
    P = frame[0] @ frame[-1].T
    return float(np.arccos(np.clip(0.5 * (np.trace(P) - 1.0), -1.0, 1.0)))


def test_a_frame_turned_over_is_not_a_closed_start():
    """Issue 12, gamma0 = 3 pi/4: the continuation in 1, 4, 16 steps used to end on a
    fold whose end frame is the start frame turned by pi (rho = vee(skew P) vanishes
    there too, and the end tangent is not the start tangent): not closed, and its
    closure Jacobian has rank 4, which froze the optimizer. Such an end is now refused,
    and the finer continuation finds a truly closed start (the Runge-Kutta frame comes
    back to itself)."""
    closure = Closure(CIRCLE, BASIS)
    gamma = BASIS.constant(0.75 * np.pi)
    with pytest.raises(NoClosedFoldError):
        closed_start(closure, gamma, lobes=2, gauge=np.array([4]), continuation=(1, 4, 16))
    tau = closed_start(closure, gamma, lobes=2, gauge=np.array([4]))
    assert _reference_frame_turn(CIRCLE, BASIS, tau, gamma) < 1e-6
    r = closure(tau, gamma, jacobian=True)
    assert not r.turned and r.rotation < 1e-12
    assert np.linalg.matrix_rank(r.jacobian, tol=1e-6) == 6


def test_the_rotation_residual_tells_a_turn_by_pi_from_closed():
    """A frame turned by pi has rho = 0; ``rotation`` is the true angle (pi)."""
    from foldopt.closure import ClosureResidual
    turned = ClosureResidual(np.zeros(6), None, cos_angle=-1.0)
    assert turned.turned and turned.rotation == pytest.approx(np.pi)
    assert ClosureResidual(np.zeros(6), None).rotation == 0.0
