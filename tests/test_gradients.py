"""Exact gradients of the energy and of upsilon_exit against central differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_fold

from foldopt.crease import FlatCrease, Sheet
from foldopt.energy import EnergyModel


def _constant(value: float):
    return lambda s: np.full(np.shape(s), float(value))


def _sheet(kind: str) -> Sheet:
    if kind == "circle":
        crease = FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, np.pi / 2)
        return Sheet(crease, _constant(0.6), _constant(0.0), _constant(0.6), _constant(0.0))
    # a crease whose curvature and widths vary: kappa_g = 0.8 + 0.4 sin(2 s)
    crease = FlatCrease.from_curvature(lambda s: 0.8 + 0.4 * np.sin(2 * s),
                                       lambda s: 0.8 * np.cos(2 * s), 0.0, 1.8)
    return Sheet(crease, lambda s: 0.35 + 0.05 * s, _constant(0.05), lambda s: 0.5 - 0.1 * s,
                 _constant(-0.1))




CASES = [("circle", 4, 0.3), ("circle", 5, 0.3), ("circle", 8, 0.3), ("circle", 6, 0.0),
         ("varying", 4, 0.2), ("varying", 3, -0.2), ("varying", 1, 0.0)]


@pytest.mark.parametrize(("kind", "seed", "tilt"), CASES)
def test_gradient_matches_central_differences(kind, seed, tilt):
    model = EnergyModel(_sheet(kind), degree=6, nodes=64, K=30.0, gamma0=np.pi / 2)
    tau, gamma = random_fold(seed, tilt)
    ev = model.evaluate(tau, gamma, gradient=True)
    assert ev.min_upsilon > 0, "the test point must be feasible"
    x = np.concatenate([tau, gamma])
    fd = np.zeros_like(x)
    fd_jac = {side: np.zeros((model.s.size, x.size)) for side in ("left", "right")}
    for j in range(x.size):
        h = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        ep, em = model.evaluate(xp[:7], xp[7:]), model.evaluate(xm[:7], xm[7:])
        fd[j] = (ep.total - em.total) / (2 * h)
        for side in fd_jac:
            fd_jac[side][:, j] = (ep.upsilon_exit[side] - em.upsilon_exit[side]) / (2 * h)
    np.testing.assert_allclose(ev.gradient, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    for side, jac in fd_jac.items():
        np.testing.assert_allclose(ev.upsilon_jacobian[side], jac, rtol=1e-5,
                                   atol=1e-6 * np.abs(jac).max())


def test_cases_cover_end_exits():
    """The cases above include rulings that leave through the ends."""
    counts = 0
    for kind, seed, tilt in CASES:
        model = EnergyModel(_sheet(kind), degree=6, nodes=64, K=30.0, gamma0=np.pi / 2)
        ev = model.evaluate(*random_fold(seed, tilt))
        counts += sum(int(np.count_nonzero(e.through)) for e in ev.exits.values())
    assert counts > 20


@pytest.mark.parametrize("tilt", [-0.03, -0.01, 0.0])
def test_gradient_of_a_side_counting_only_end_rulings(tilt):
    """``counted=("ends", ...)`` (a pattern's covered side): the energy jumps at the
    ruling through a corner, and the gradient's Leibniz term takes the ruling energy
    there. The tilts put that ruling a few hundredths from an end, where the ruling
    energy climbs from 0 to its value across a short end panel: the term must take
    it at the root itself, not a step beside it (that step, 1e-7 of the length, made
    the gradient 1.4e-6 .. 4.2e-6 of its largest entry off here; now 1e-8 .. 4e-8)."""
    model = EnergyModel(_sheet("circle"), degree=6, nodes=64, K=30.0, gamma0=np.pi / 2,
                        counted=("ends", "all"))
    rng = np.random.default_rng(0)
    decay = (1 + np.arange(7)) ** 2
    tau = np.zeros(7)
    gamma = np.zeros(7)
    tau[0], gamma[0] = tilt, 1.3
    tau += 0.002 * rng.normal(size=7) / decay
    gamma += 0.05 * rng.normal(size=7) / decay
    ev = model.evaluate(tau, gamma, gradient=True)
    assert ev.min_upsilon > 0, "the test point must be feasible"
    assert ev.bending["left"] > 0 and ev.breakpoints["left"].size, \
        "the left side must have a corner ruling and end rulings that count"
    x = np.concatenate([tau, gamma])
    fd = np.zeros_like(x)
    for j in range(x.size):
        h = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd[j] = (model.evaluate(xp[:7], xp[7:]).total
                 - model.evaluate(xm[:7], xm[7:]).total) / (2 * h)
    np.testing.assert_allclose(ev.gradient, fd, rtol=0, atol=3e-7 * np.abs(fd).max())
