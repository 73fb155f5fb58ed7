"""S pleats: patterns of parallel offsets of a crease with inflections.

The crease ``kappa_g = 0.5 cos s`` on ``[0, 2 pi]`` turns left, right, left; its
parallel offsets 0.3 apart have inflections too (on the same normal lines). Crease 0
gets ``tau = gamma' = 0`` at its inflections (linear conditions, as a single crease);
a later crease's left ``tau_side`` vanishes there by itself (the strip's rulings cross
it where ``kappa_n = 0``), its right one only under
:meth:`foldopt.pattern_energy.PatternModel.equalities`. Checked here on cheap solves
(degree 3-4, 16 nodes): that condition, the rulings it keeps inside the sheet, the
exact gradient of the later crease's energy, and the independent checks of
``tests/test_multi_crease_edge.py`` (every strip isometric to its flat strip, the
strips meeting at each crease at its fold angle) and
``tests/test_multi_crease_independent.py`` (every strip developable,
``det(T, d, d') = 0`` by finite differences).
"""

from __future__ import annotations

import numpy as np
import pytest
import test_multi_crease_edge as edge
import test_multi_crease_independent as independent

from foldopt.basis import LegendreBasis
from foldopt.conventions import SIGMAS
from foldopt.export import build_mesh
from foldopt.pattern_energy import PatternModel
from foldopt.pipeline import build_pattern, build_sheet, result_of, solve_spec
from foldopt.result import pattern_creases, strips
from foldopt.spec import parse_spec


def _spec(count: int, degree: int, grid_points: int = 201):
    return parse_spec({
        "name": f"s_pleat_{count}",
        "crease": {"kappa_g": "0.5*cos(s)", "s": [0, "2*pi"]},
        "sheet": {"width": 0.3},
        "creases": {"count": count, "family": "parallel", "spacing": 0.3},
        "material": {"K": 20, "gamma0": "pi/2"},
        "fold": {"mode": "natural"},
        "basis": {"degree": degree, "nodes": 16},
        "solver": {"grid_points": grid_points},
    })


#: (creases, degree): 3 creases need degree 4 (crease 0's 4 conditions and 2 per later
#: crease must leave free coefficients)
CASES = [(2, 3), (3, 4)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{c}_creases" for c, _ in CASES])
def solved(request):
    count, degree = request.param
    spec = _spec(count, degree)
    sol = solve_spec(spec)
    result = result_of(_spec(count, degree, 801), sol)
    assert result.converged and len(result.creases) == count
    return spec, result


def test_later_creases_are_untwisted_at_their_inflections(solved):
    """Both ``tau_side`` of every later crease vanish at its inflections (the right one
    is the condition imposed, the left one follows from the strip: measured 1e-10), and
    no ruling of any side leaves the sheet with no length (``v_exit = 0``: before the
    condition, crease 1's right rulings over 0.0125 of arc beside each inflection ran
    back across the crease; ``docs/multi-crease.md``)."""
    spec, result = solved
    pattern = build_pattern(spec, build_sheet(spec))
    for c in result.creases[1:]:
        s_i = pattern.creases[c.index].inflections()
        assert s_i.size == 2
        sol = c.solution
        basis = LegendreBasis(sol.fields.s[0], sol.fields.s[-1], sol.tau_coeffs.size - 1)
        tau = basis.evaluate(sol.tau_coeffs, s_i)
        dgamma = basis.evaluate(sol.gamma_coeffs, s_i, derivative=1)
        for sigma in SIGMAS:
            assert np.abs(tau + 0.5 * sigma * dgamma).max() < 1e-5, (c.index, sigma)
        assert np.abs(dgamma).max() < 2e-5, c.index  # so gamma' = 0 there too
        for name in ("left", "right"):  # (the rulings on the ends themselves have none)
            assert sol.side(name).v_exit[1:-1].min() > 0.05, (c.index, name)


def test_the_later_creases_energy_gradient_matches_central_differences(solved):
    """Crease 1's own energy on its sheet (its left side counting only the rulings that
    leave by an end), at a generic fold near the solution's with ``tau = gamma' = 0``
    at crease 1's inflections (the solution's coefficients plus or minus 0.01 of a random vector
    that keeps them): gradient against central differences. (At the solution itself
    the end rulings lie along the ends, where the energy is not differentiable: a
    step of 1e-8 adds a corner ruling at an end.)"""
    spec, result = solved
    pattern = build_pattern(spec, build_sheet(spec))
    model = PatternModel(pattern, degree=spec.basis.degree, nodes=spec.basis.nodes)
    x = np.concatenate([result.solution.tau_coeffs, result.solution.gamma_coeffs])
    n = model.basis.size
    ev = model.evaluate(x[:n], x[n:], gradient=True)
    assert np.abs(model.equalities(ev)).max() < 1e-5
    m1 = model.models[1]
    n1 = m1.basis.size
    V, V1 = m1.basis.matrices(m1.inflections, derivatives=1)
    zero = np.zeros_like(V)
    A = np.block([[V, zero], [zero, V1]])  # tau and gamma' at the inflections
    step = np.random.default_rng(0).standard_normal(2 * n1) / (1 + np.arange(2 * n1) % n1)
    step -= np.linalg.pinv(A) @ (A @ step)
    base = np.concatenate(ev.coefficients[1])
    base = base - np.linalg.pinv(A) @ (A @ base)
    for sign in (1.0, -1.0):  # the way that tilts crease 1's left end rulings out by an end
        c1 = base + sign * 0.01 * step / np.abs(step).max()
        e1 = m1.evaluate(c1[:n1], c1[n1:], gradient=True)
        if e1.breakpoints["left"].size:
            break
    assert e1.min_upsilon > 0 and e1.bending["left"] > 0, "the left side must count"
    fd = np.zeros_like(c1)
    h = 1e-7
    for j in range(c1.size):
        cp, cm = c1.copy(), c1.copy()
        cp[j] += h
        cm[j] -= h
        fd[j] = (m1.evaluate(cp[:n1], cp[n1:]).total
                 - m1.evaluate(cm[:n1], cm[n1:]).total) / (2 * h)
    np.testing.assert_allclose(e1.gradient, fd, rtol=0, atol=1e-6 * np.abs(fd).max())


def test_every_strip_is_isometric_to_its_flat_strip(solved):
    """As ``tests/test_multi_crease_edge.py``: the edges of a fine mesh of each folded
    strip keep their flat lengths to the mesh's chord error, falling like the square of
    the ruling spacing (measured, worst strip: 9.2e-4 at 21 rulings, 2.3e-4 at 41; the
    arc pleat's bound of 2e-4 is for rulings that turn less along the crease)."""
    result = solved[1]
    cs = pattern_creases(result)
    for st in strips(result):
        errors = []
        for rulings in (21, 41):
            mesh = build_mesh(edge._one(result, cs[st.crease]), rulings=rulings, segments=8,
                              sides=(st.side,))
            e = edge._edges(mesh.faces)
            flat = np.linalg.norm(mesh.xy[e[:, 0]] - mesh.xy[e[:, 1]], axis=1)
            folded = np.linalg.norm(mesh.xyz[e[:, 0]] - mesh.xyz[e[:, 1]], axis=1)
            errors.append(np.max(np.abs(folded - flat) / flat))
        print("isometry", st.index, errors)
        assert errors[1] < 5e-4, (st.index, errors)
        assert errors[1] < 0.3 * errors[0] or errors[1] < 1e-10, (st.index, errors)


def test_strips_meet_along_each_crease_at_its_fold_angle(solved):
    edge.test_strips_meet_along_each_crease_at_its_fold_angle(solved[1])


def test_every_strip_is_developable_by_finite_differences(solved):
    """As ``tests/test_multi_crease_independent.py``: ``det(T, d, d')`` by central
    differences of the 3-D crease and rulings falls like the square of the step on
    every ruling family (measured at h = L/800: 4.9e-6 to 2.2e-5, ratios 4.0 per
    doubling), and a ruling field turned by 1e-3 sin(3 s) in its tangent plane does
    not pass. One family levels off: of 3 creases, crease 2's left (the strip from
    crease 1, fitted across two strips) at 1.4e-5, 4.0e-5, 1.6e-4, 6.4e-4 (first ratio
    2.9): a part of ~4e-6 that is not developable."""
    for (k, side), (s, xyz, d, _, _) in independent._families(solved[1]).items():
        residuals = independent._det_residuals(s, xyz, d)
        print("developable", k, side, residuals)
        msg = f"crease {k} {side}: max|det|/max|d'| at steps 1, 2, 4, 8 h: {residuals}"
        assert residuals[0] < 5e-5, msg
        ratios = np.array(residuals[1:]) / np.array(residuals[:-1])
        assert np.all((ratios[1:] > 3.5) & (ratios[1:] < 4.5)) and ratios[0] > 2.5, msg
        n = independent._unit(np.cross(independent._unit(
            np.gradient(xyz, s, axis=0, edge_order=2)), d))
        eps = 1e-3 * np.sin(3 * s)[:, None]
        bad = independent._det_residuals(s, xyz, np.cos(eps) * d + np.sin(eps) * np.cross(n, d))
        assert min(bad) > 10 * residuals[0], (k, side, bad)


def test_inflection_conditions_jacobian_matches_central_differences(solved):
    """The conditions that hold every later crease untwisted at its inflections are
    nonlinear in crease 0's coefficients (through the propagation): their exact Jacobian
    (:meth:`PatternModel.equality_jacobian`) against central differences of
    :meth:`PatternModel.equalities`, at a fold off the solution (a seeded random step of
    0.005, where the conditions are far from 0 and strongly curved). The differences'
    own error is their h^2 truncation: measured 3.1e-4 at h = 1e-6 and 3.1e-6 at
    h = 1e-7 on 2 creases, 1.3e-4 and 1.3e-6 on 3 (worst entry of each condition's
    row, relative to that row's largest), falling 100-fold for a 10-fold smaller step,
    so what is left is the differences' error, not the Jacobian's (on 2 creases
    Richardson-extrapolated differences agree to 3.5e-7)."""
    spec, result = solved
    pattern = build_pattern(spec, build_sheet(spec))
    model = PatternModel(pattern, degree=spec.basis.degree, nodes=spec.basis.nodes)
    assert model.equality_count == 2 * (len(result.creases) - 1)
    x = np.concatenate([result.solution.tau_coeffs, result.solution.gamma_coeffs])
    x = x + 0.005 * np.random.default_rng(2).standard_normal(x.size)
    n = model.basis.size
    ev = model.evaluate(x[:n], x[n:], gradient=True)
    jac = model.equality_jacobian(ev)
    assert jac.shape == (model.equality_count, x.size)

    def error(h: float) -> float:
        fd = np.zeros_like(jac)
        for j in range(x.size):
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            fd[:, j] = (model.equalities(model.evaluate(xp[:n], xp[n:]))
                        - model.equalities(model.evaluate(xm[:n], xm[n:]))) / (2 * h)
        scale = np.abs(fd).max(axis=1)  # each condition by its own largest entry
        assert scale.min() > 1e-2, "every condition must depend on crease 0"
        return float((np.abs(jac - fd).max(axis=1) / scale).max())

    coarse, fine = error(1e-6), error(1e-7)
    print(f"equality Jacobian, {len(result.creases)} creases: {coarse:.2e} at h = 1e-6, "
          f"{fine:.2e} at h = 1e-7")
    assert fine < 2e-5, fine
    assert 30 < coarse / fine < 300, (coarse, fine)  # h^2: the differences' error
