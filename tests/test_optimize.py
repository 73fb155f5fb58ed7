"""The optimizer: modes, constraints, starts."""

from __future__ import annotations

import numpy as np
import pytest

from foldopt.crease import FlatCrease, Sheet
from foldopt.energy import EnergyModel
from foldopt.optimize import GAMMA_MARGIN, InfeasibleStartError, Problem, solve


def _constant(value: float):
    return lambda s: np.full(np.shape(s), float(value))


def _quarter_circle(width: float) -> Sheet:
    crease = FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, np.pi / 2)
    return Sheet(crease, _constant(width), _constant(0.0), _constant(width), _constant(0.0))


def _start(degree: int, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    g = np.zeros(degree + 1)
    g[0] = gamma
    return np.zeros(degree + 1), g


def _assert_feasible(sol, margin):
    ev = sol.evaluation
    for side in ("left", "right"):
        assert ev.upsilon_exit[side].min() >= margin - 1e-9
    assert ev.crease.gamma.min() >= GAMMA_MARGIN - 1e-9
    assert ev.crease.gamma.max() <= np.pi - GAMMA_MARGIN + 1e-9


@pytest.fixture(scope="module")
def uniform_wide():
    model = EnergyModel(_quarter_circle(0.9), degree=4, nodes=32, K=0.0, gamma0=1.0,
                        crease_energy=False)
    tau, gamma = _start(4, np.pi / 2)
    planar = model.evaluate(tau, gamma).total
    return model, planar, solve(model, mode="uniform", tau_coeffs=tau, gamma_coeffs=gamma)


def test_uniform_wide_quarter_circle_falls_well_below_planar(uniform_wide):
    """Paper Sec. 4.1: torsion lowers the bending energy of the wide sheet a lot."""
    _, planar, sol = uniform_wide
    assert planar == pytest.approx(4.62511, abs=5e-6)  # closed form, docs/geometry.md
    assert sol.success, sol.message
    assert sol.evaluation.total < 0.5 * planar
    # uniform mode keeps gamma where it was
    np.testing.assert_array_equal(sol.gamma_coeffs, _start(4, np.pi / 2)[1])
    _assert_feasible(sol, 1e-3)


def test_uniform_solution_is_a_local_minimum(uniform_wide):
    """No random small feasible step from the optimum lowers the energy."""
    model, _, sol = uniform_wide
    rng = np.random.default_rng(0)
    e0 = sol.evaluation.total
    for _ in range(10):
        step = 1e-3 * rng.normal(size=sol.tau_coeffs.shape)
        assert model.evaluate(sol.tau_coeffs + step, sol.gamma_coeffs).total >= e0 - 1e-9


def test_natural_mode_satisfies_constraints_and_lowers_energy():
    model = EnergyModel(_quarter_circle(0.8), degree=3, nodes=24, K=50.0, gamma0=np.pi / 2)
    tau, gamma = _start(3, np.pi / 2)
    start = model.evaluate(tau, gamma).total
    sol = solve(model, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma, margin=0.05)
    assert sol.success, sol.message
    assert sol.evaluation.total < start
    _assert_feasible(sol, 0.05)


def test_fixed_mode_evaluates_the_given_fields():
    model = EnergyModel(_quarter_circle(0.5), degree=2, nodes=16, K=3.0, gamma0=1.0)
    tau = np.array([0.1, 0.05, 0.0])
    gamma = np.array([1.2, 0.0, 0.01])
    sol = solve(model, mode="fixed", tau_coeffs=tau, gamma_coeffs=gamma)
    assert sol.iterations == 0 and sol.success
    np.testing.assert_array_equal(sol.tau_coeffs, tau)
    assert sol.evaluation.total == pytest.approx(model.evaluate(tau, gamma).total, rel=1e-15)


def test_margin_constraint_is_active_when_it_binds():
    """A large margin must be met, even where the unconstrained optimum lies below it."""
    model = EnergyModel(_quarter_circle(0.9), degree=3, nodes=24, K=0.0, gamma0=1.0,
                        crease_energy=False)
    tau, gamma = _start(3, np.pi / 2)
    # planar start: upsilon_exit = 1 - 0.9 = 0.1 on the inner side
    sol = solve(model, mode="uniform", tau_coeffs=tau, gamma_coeffs=gamma, margin=0.05)
    _assert_feasible(sol, 0.05)


def test_infeasible_start_is_refused():
    model = EnergyModel(_quarter_circle(0.9), degree=2, nodes=16, K=0.0, gamma0=1.0,
                        crease_energy=False)
    tau, gamma = _start(2, np.pi / 2)
    with pytest.raises(InfeasibleStartError, match="left side"):
        solve(model, mode="uniform", tau_coeffs=tau, gamma_coeffs=gamma, margin=0.2)
    with pytest.raises(InfeasibleStartError, match="gamma"):
        solve(model, mode="natural", tau_coeffs=tau, gamma_coeffs=np.array([3.2, 0, 0]))


def test_inflection_equality_constraints_hold():
    """kappa_g = cos(s): tau = 0 and gamma' = 0 at the inflection s = pi/2."""
    crease = FlatCrease.from_curvature(np.cos, lambda s: -np.sin(s), 0.0, np.pi)
    sheet = Sheet(crease, _constant(0.4), _constant(0.0), _constant(0.4), _constant(0.0))
    model = EnergyModel(sheet, degree=3, nodes=24, K=20.0, gamma0=np.pi / 2)
    tau, gamma = _start(3, 1.2)
    sol = solve(model, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma, maxiter=100)
    assert np.all(np.isfinite(sol.evaluation.total))
    x = np.array([np.pi / 2])
    assert abs(model.basis.evaluate(sol.tau_coeffs, x)[0]) < 1e-8
    assert abs(model.basis.evaluate(sol.gamma_coeffs, x, derivative=1)[0]) < 1e-8
    _assert_feasible(sol, 1e-3)


def test_unknown_mode():
    model = EnergyModel(_quarter_circle(0.5), degree=1, nodes=8, K=1.0, gamma0=1.0)
    with pytest.raises(ValueError, match=r"fold\.mode"):
        solve(model, mode="sideways", tau_coeffs=np.zeros(2), gamma_coeffs=np.ones(2))


def test_progress_energy_is_nan_where_the_iterate_is_no_fold():
    """The callback's energy (``Problem.feasible_energy``): the energy of an iterate
    that is a fold, even inside the margin (SLSQP restores it); NaN past an edge of
    regression (there the energy is 1e9 and more, meaningless) or outside 0 < gamma < pi."""
    model = EnergyModel(_quarter_circle(0.9), degree=2, nodes=16, K=0.0, gamma0=1.0,
                        crease_energy=False)
    tau, gamma = _start(2, np.pi / 2)
    problem = Problem(model, "natural", tau, gamma, 0.2, 1.0)  # planar: upsilon 0.1 < 0.2
    planar = np.concatenate([tau, gamma])
    assert problem.feasible_energy(planar) == model.evaluate(tau, gamma).total
    twisted = np.concatenate([[0.5, 0.0, 0.0], gamma])  # the inner rulings regress
    assert problem.at(twisted).upsilon_exit["left"].min() < 0
    assert problem.at(twisted).total > 1e6
    assert np.isnan(problem.feasible_energy(twisted))
    assert np.isnan(problem.feasible_energy(np.concatenate([tau, [3.2, 0.0, 0.0]])))
    seen = []
    sol = solve(model, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma, margin=0.05,
                callback=lambda i, e: seen.append((i, e)))
    assert [i for i, _ in seen] == list(range(1, sol.iterations + 1))
    assert seen[-1][1] == pytest.approx(sol.evaluation.total, rel=1e-12)


def test_the_callback_gets_the_energy_of_feasible_energy(monkeypatch):
    """solve() hands its callback Problem.feasible_energy of each iterate (not the raw
    energy, meaningless past an edge of regression)."""
    model = EnergyModel(_quarter_circle(0.5), degree=2, nodes=16, K=3.0, gamma0=1.0)
    tau, gamma = _start(2, np.pi / 2)
    monkeypatch.setattr(Problem, "feasible_energy", lambda self, x: -123.0)
    seen = []
    sol = solve(model, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma,
                callback=lambda i, e: seen.append(e))
    assert sol.iterations >= 1 and seen == [-123.0] * sol.iterations
