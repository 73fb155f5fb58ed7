"""The exact derivatives of a pattern of several creases against central differences.

:class:`foldopt.pattern_energy.PatternModel` differentiates its total energy and its
constraints through the propagation: crease ``k + 1``'s series are fitted to what the
rulings of crease ``k`` carry across the strip, so ``d E_k+1 / d x`` is the chain of
every fit before it (and, where a crease's covered side counts only the rulings that
leave by an end, the Leibniz terms of the moving corners). Checked here with nothing but
the model's own values: central differences of ``evaluate(...).total`` and of
``inequalities`` in crease 0's coefficients, at a fold off the start (random, seeded),
on an open pleat (Legendre, three creases, corners that move) and a closed hat (Fourier,
two concentric circles).
"""

from __future__ import annotations

import numpy as np
import pytest

from foldopt.pattern_energy import PatternModel
from foldopt.pipeline import build_pattern, build_sheet, start_coefficients
from foldopt.spec import parse_spec

CASES = {
    # configs/curved_pleat.yaml with a cheap basis
    "pleat": {"name": "pleat", "crease": {"kappa_g": 0.5, "s": [0, 2]},
              "sheet": {"width": 0.3},
              "creases": {"count": 3, "family": "parallel", "spacing": 0.3},
              "material": {"K": 20, "gamma0": "pi/2"}, "fold": {"mode": "natural"},
              "basis": {"degree": 3, "nodes": 16}},
    # configs/bauhaus_hat.yaml with two circles and a cheap basis
    "hat": {"name": "hat", "crease": {"kappa_g": 1, "s": [0, "2*pi"], "closed": True},
            "sheet": {"width_left": 0.1, "width_right": 0.05},
            "creases": {"count": 2, "family": "concentric", "spacing": 0.1},
            "material": {"K": 100, "gamma0": "pi/2"}, "fold": {"mode": "natural", "lobes": 2},
            "basis": {"degree": 4, "nodes": 32}},
}

#: central-difference step; the differences' own error is ~h^2 (truncation) + 1e-16 / h
H = 1e-6


def _model_and_point(name: str) -> tuple[PatternModel, np.ndarray]:
    spec = parse_spec(CASES[name])
    model = PatternModel(build_pattern(spec, build_sheet(spec)), degree=spec.basis.degree,
                         nodes=spec.basis.nodes)
    tau, gamma = start_coefficients(spec, model.basis.size, None)
    x = np.concatenate([tau, gamma])
    return model, x + 0.02 * np.random.default_rng(1).standard_normal(x.size)


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    model, x = _model_and_point(request.param)
    n = model.basis.size
    ev = model.evaluate(x[:n], x[n:], gradient=True)
    g0 = model.inequalities(ev, 0.0)
    assert g0.min() > 0, "the test fold must be feasible"
    fd = np.zeros(x.size)
    fd_jac = np.zeros((g0.size, x.size))
    same_masks = True
    for j in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[j] += H
        xm[j] -= H
        ep, em = model.evaluate(xp[:n], xp[n:]), model.evaluate(xm[:n], xm[n:])
        fd[j] = (ep.total - em.total) / (2 * H)
        fd_jac[:, j] = (model.inequalities(ep, 0.0) - model.inequalities(em, 0.0)) / (2 * H)
        same_masks &= all(np.array_equal(a, b) and np.array_equal(a, c) for a, b, c in
                          zip(ev.masks, ep.masks, em.masks, strict=True))
    assert same_masks, "a step changed which rulings count: move the test point"
    return request.param, model, ev, fd, fd_jac


def test_pattern_energy_gradient_matches_central_differences(case):
    """Measured (relative to the largest component): pleat 3e-7, hat 3e-10."""
    name, _, ev, fd, _ = case
    err = np.max(np.abs(ev.gradient - fd)) / np.max(np.abs(fd))
    assert err < {"pleat": 3e-6, "hat": 1e-8}[name], (name, err)


def test_pattern_constraint_jacobian_matches_central_differences(case):
    """Every row: upsilon at the counted exits and the signed fold angles, of every crease.
    Measured worst row (relative to the largest entry): pleat 3e-6, hat 2e-9."""
    name, model, ev, _, fd_jac = case
    jac = model.inequality_jacobian(ev)
    err = np.max(np.abs(jac - fd_jac)) / np.max(np.abs(fd_jac))
    assert err < {"pleat": 2e-5, "hat": 5e-8}[name], (name, err)


def test_the_cases_reach_past_crease_0():
    """The checks mean something: each case has several creases whose fields change with
    crease 0's (the chain is not zero), and the pleat's later creases count rulings that
    leave by an end (the Leibniz terms of the covered sides are exercised)."""
    for name in CASES:
        model, x = _model_and_point(name)
        n = model.basis.size
        ev = model.evaluate(x[:n], x[n:], gradient=True)
        assert len(ev.evaluations) >= 2
        for chain in ev.chains[1:]:
            assert np.abs(chain).max() > 1e-3, name
        if name == "pleat":
            ends = sum(int(np.count_nonzero(m)) for m in ev.masks[2::2])  # left sides, k >= 1
            assert ends > 0
