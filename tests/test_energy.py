"""Energy against closed forms, and the quadrature's convergence in the nodes."""

from __future__ import annotations

import numpy as np
import pytest

from foldopt.crease import FlatCrease, Sheet
from foldopt.energy import EnergyModel, ruling_length_weight


def _constant(value: float):
    return lambda s: np.full(np.shape(s), float(value))


def _quarter_circle(w_left: float, w_right: float) -> Sheet:
    crease = FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, np.pi / 2)
    return Sheet(crease, _constant(w_left), _constant(0.0), _constant(w_right), _constant(0.0))


def _uniform(gamma: float, degree: int = 4) -> tuple[np.ndarray, np.ndarray]:
    tau = np.zeros(degree + 1)
    g = np.zeros(degree + 1)
    g[0] = gamma
    return tau, g


@pytest.mark.parametrize("gamma", [0.3, 1.0, np.pi / 2, 2.5])
@pytest.mark.parametrize(("w_left", "w_right"), [(0.9, 0.9), (0.05, 0.05), (0.5, 1.7), (0.99, 0.2)])
def test_planar_uniform_quarter_circle_closed_form(gamma, w_left, w_right):
    """E_B = (pi/2) tan(gamma/2)^2 [-ln(1 - w_L) + ln(1 + w_R)] (docs/geometry.md)."""
    model = EnergyModel(_quarter_circle(w_left, w_right), degree=4, nodes=64, K=7.0,
                        gamma0=1.2, crease_energy=True)
    ev = model.evaluate(*_uniform(gamma))
    t2 = np.tan(gamma / 2) ** 2
    assert ev.bending["left"] == pytest.approx(np.pi / 2 * t2 * -np.log(1 - w_left), rel=1e-6)
    assert ev.bending["right"] == pytest.approx(np.pi / 2 * t2 * np.log(1 + w_right), rel=1e-6)
    crease = 0.5 * 7.0 * np.pi / 2 * (np.cos(gamma / 2) - np.cos(0.6)) ** 2
    assert ev.crease_energy == pytest.approx(crease, rel=1e-12, abs=1e-15)
    assert ev.total == pytest.approx(ev.bending["left"] + ev.bending["right"] + crease)


def test_published_closed_form_value():
    """4.62511 for w = 0.9, gamma = pi/2 (docs/geometry.md)."""
    model = EnergyModel(_quarter_circle(0.9, 0.9), degree=6, nodes=64, K=0, gamma0=1.0,
                        crease_energy=False)
    assert model.evaluate(*_uniform(np.pi / 2, 6)).total == pytest.approx(4.62511, abs=5e-6)


def test_ruling_length_weight_limits():
    """l = -v0 log(1 - v/v0) against the direct quadrature of 1/upsilon, and the cylinder."""
    from scipy.integrate import quad

    for v_exit, v0 in [(0.5, 1.0), (0.3, -0.4), (0.9, 0.95), (1.0, 1e9), (0.2, -3.0)]:
        direct = quad(lambda v, v0=v0: 1.0 / (1.0 - v / v0), 0.0, v_exit, epsabs=1e-14)[0]
        got = ruling_length_weight(np.array([v_exit]), np.array([1.0 / v0]))[0]
        assert got == pytest.approx(direct, rel=1e-10)
    # beyond the edge of regression it stays finite and keeps growing
    x = ruling_length_weight(np.array([0.5, 1.0, 1.5]), np.array([1.0, 1.0, 1.0]))
    assert np.all(np.isfinite(x)) and x[0] < x[1] < x[2]


def _random_fold(rng, degree, scale):
    tau = scale * rng.normal(size=degree + 1) / (1 + np.arange(degree + 1)) ** 2
    gamma = scale * rng.normal(size=degree + 1) / (1 + np.arange(degree + 1)) ** 2
    gamma[0] = 1.3
    return tau, gamma


@pytest.mark.parametrize("seed", [1, 4, 5, 8])
def test_total_energy_converged_at_default_nodes(seed):
    """At the default 64 nodes the total is within 1e-5 of a 1024-node reference.

    Random smooth torsion makes rulings tilt and leave through the ends, so this
    exercises the corner splitting of the quadrature too.
    """
    rng = np.random.default_rng(seed)
    sheet = _quarter_circle(0.6, 0.6)
    tau, gamma = _random_fold(rng, 6, 0.3)
    tau[0] += 0.3  # tilt the rulings
    ref = EnergyModel(sheet, degree=6, nodes=1024, K=50, gamma0=np.pi / 2).evaluate(tau, gamma)
    assert min(ref.upsilon_exit["left"].min(), ref.upsilon_exit["right"].min()) > 0
    model = EnergyModel(sheet, degree=6, nodes=64, K=50, gamma0=np.pi / 2)
    ev = model.evaluate(tau, gamma)
    ends = sum(int(np.count_nonzero(e.through)) for e in ev.exits.values())
    assert ends > 0, "the case should have rulings leaving through an end"
    assert ev.total == pytest.approx(ref.total, rel=1e-5)


def test_convergence_with_inflections_when_torsion_vanishes_there():
    """cos(s) on [0, 3 pi]: with tau = gamma' = 0 at the inflections the energy converges."""
    from foldopt.basis import LegendreBasis

    crease = FlatCrease.from_curvature(np.cos, lambda s: -np.sin(s), 0.0, 3 * np.pi)
    sheet = Sheet(crease, _constant(0.7), _constant(0.0), _constant(0.7), _constant(0.0))
    degree = 6
    basis = LegendreBasis(0.0, 3 * np.pi, degree)
    infl = crease.inflections()
    np.testing.assert_allclose(infl, [np.pi / 2, 3 * np.pi / 2, 5 * np.pi / 2], atol=1e-12)
    # a fold with tau = 0 and gamma' = 0 at the three inflections: project random
    # coefficients onto the null space of those linear conditions
    rng = np.random.default_rng(5)
    V, V1 = basis.matrices(infl, derivatives=1)
    null_tau = np.linalg.svd(V)[2][len(infl):].T
    null_gamma = np.linalg.svd(V1)[2][len(infl):].T
    tau = null_tau @ (0.05 * rng.normal(size=null_tau.shape[1]))
    gamma = null_gamma @ (0.02 * rng.normal(size=null_gamma.shape[1]))
    gamma[0] += 1.3
    assert np.allclose(V @ tau, 0, atol=1e-13) and np.allclose(V1 @ gamma, 0, atol=1e-13)
    energies = [EnergyModel(sheet, degree=degree, nodes=n, K=100, gamma0=np.pi / 2)
                .evaluate(tau, gamma).total for n in (64, 128, 1024)]
    assert energies[0] == pytest.approx(energies[2], rel=1e-5)
    assert energies[1] == pytest.approx(energies[2], rel=1e-5)
