"""Closed creases end to end: a circle (and an oval) folded in an annulus.

Independent checks of a solved closed fold, against what the solver does not use:
- closure: the folded crease of the result file (integrated on the output grid,
  not by the optimizer's closure constraints; and against an adaptive Runge-Kutta
  integration, which shares no code with them) comes back to its start, frame and
  position, to 1e-8;
- a folded circle is not planar (Fenchel): its height profile is not zero;
- developability: ``det(T, d, d') = 0`` along the crease, by finite differences
  of the stored rulings;
- the bending energy against a brute-force 2-D quadrature of ``kappa^2`` over
  the flat annulus (each point located on its ruling, the curvature from the
  fundamental forms of the stored surface);
- symmetry: a rotated copy of a closed curve (its arc length shifted) folds
  with the same energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

from foldopt.closure import Closure
from foldopt.pipeline import build_basis, build_sheet, run
from foldopt.spec import parse_spec
from foldopt.surface import fold_crease_ode


def annulus(**changes) -> dict:
    spec = {
        "crease": {"kappa_g": 1, "s": [0, "2*pi"], "closed": True},
        "sheet": {"width": 0.1},
        "material": {"K": 100, "gamma0": "pi/2"},
        "fold": {"mode": "natural"},
        "basis": {"degree": 4, "nodes": 32},
        "solver": {"grid_points": 401},
    }
    for key, value in changes.items():
        section, _, leaf = key.partition("__")
        spec[section][leaf] = value
    return spec


@pytest.fixture(scope="module")
def circle():
    return run(parse_spec(annulus()))


def test_the_annulus_folds_and_closes(circle):
    assert circle.optimizer.success, circle.optimizer.message
    assert circle.closed
    f = circle.solution.fields
    gamma = f.gamma
    assert gamma.min() > 0.3  # folded everywhere: not the flat sheet
    # the stored folded crease is a Magnus integration on the output grid
    # (surface.fold_crease), independent of the optimizer's closure constraints (1024
    # equal steps, trapezoid rule)
    L = circle.s1 - circle.s0
    assert np.abs(f.crease_xyz[-1] - f.crease_xyz[0]).max() / L < 1e-8
    assert np.abs(f.frame_xyz[-1] - f.frame_xyz[0]).max() < 1e-8
    # and the optimizer's own residual is what it claims
    spec = parse_spec(annulus())
    r = Closure(build_sheet(spec).crease, build_basis(spec))(circle.solution.tau_coeffs,
                                                            circle.solution.gamma_coeffs)
    assert np.abs(r.residual).max() < 1e-9


def test_a_folded_circle_leaves_its_plane(circle):
    """Fenchel: total curvature int kappa ds = int 1 / cos(gamma/2) ds > 2 pi, so the
    closed crease cannot be planar; with two lobes it is a saddle (height ~ cos 2 phi)."""
    f = circle.solution.fields
    normal = np.linalg.svd(f.crease_xyz - f.crease_xyz.mean(axis=0))[2][-1]
    height = (f.crease_xyz - f.crease_xyz.mean(axis=0)) @ normal
    assert np.ptp(height) > 0.05
    total = np.trapezoid(f.kappa_g / np.cos(f.gamma / 2), f.s)
    assert total > 2 * math.pi * 1.05
    lobes = np.abs(np.fft.rfft(height[:-1]))
    assert np.argmax(lobes[1:]) + 1 == 2, lobes[:5]  # the saddle: height ~ cos 2 phi


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_closed_fold_is_developable(circle, side):
    """det(T, d, d') = 0 along the crease: d the stored rulings, T the folded crease's
    tangent, d' by a periodic spline of the stored d."""
    f = circle.solution.fields
    d = circle.solution.side(side).ruling_xyz
    T = f.frame_xyz[:, 0]
    spline = _periodic(f.s, d)
    det = np.einsum("ij,ij->i", np.cross(T, d), spline.derivative()(f.s))
    assert np.abs(det).max() < 1e-6 * np.abs(spline.derivative()(f.s)).max()


def _periodic(s, y):
    """A periodic quintic spline through ``y`` (its last row, the loop's first point
    again to ~1e-10, set to the first exactly)."""
    y = np.array(y, dtype=float)
    y[-1] = y[0]
    return make_interp_spline(s, y, k=5, bc_type="periodic")


def _brute_force_bending(result, side: str, h: float) -> float:
    """int kappa^2 dA over one band of the flat annulus, on a square grid of spacing h.

    Each grid point is located on the ruling through it (bisection on the side of
    the ruling it lies on, among rulings from the crease's grid points), and its
    curvature comes from the fundamental forms of S(s, v) = F(s) + v d(s), with F
    and d periodic quintic splines of the stored folded crease and rulings.
    """
    sol = result.solution
    f = sol.fields
    sr = sol.side(side)
    s = f.s
    flat_f = _periodic(s, f.crease_xy)
    e = sr.ruling_xy
    angle = np.unwrap(np.arctan2(e[:, 1], e[:, 0]))
    angle_s = _periodic(s, angle - angle[0] - (angle[-1] - angle[0]) * (s - s[0])
                        / (s[-1] - s[0]))
    slope = (angle[-1] - angle[0]) / (s[-1] - s[0])

    def direction(x):
        a = angle[0] + slope * (x - s[0]) + angle_s(x)
        return np.stack([np.cos(a), np.sin(a)], -1)

    F, D, v_exit = (_periodic(s, y) for y in (f.crease_xyz, sr.ruling_xyz, sr.v_exit))
    # grid points in the band: between the crease (r = 1) and the edge
    ticks = np.arange(-1.3, 1.3, h) + 0.37 * h
    X, Y = np.meshgrid(ticks, ticks)
    p = np.stack([X.ravel(), Y.ravel()], -1) + np.array([0.0, 1.0])  # centre (0, 1)
    r = np.linalg.norm(p - [0.0, 1.0], axis=1)
    w = 0.1
    band = (r < 1) & (r > 1 - w) if side == "left" else (r > 1) & (r < 1 + w)
    p = p[band]
    # which ruling: g(x) = cross(e(x), p - f(x)) changes sign across the one through p;
    # near the radial direction of p (its polar angle around the centre)
    phi = np.arctan2(p[:, 1] - 1.0, p[:, 0]) + math.pi / 2  # s of the nearest crease point
    phi = np.mod(phi, 2 * math.pi)

    def g(x):
        ex = direction(x)
        rel = p - flat_f(np.mod(x, 2 * math.pi))
        return ex[:, 0] * rel[:, 1] - ex[:, 1] * rel[:, 0]

    lo, hi = phi - 0.8, phi + 0.8
    glo = g(lo)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        gm = g(mid)
        same = np.sign(gm) == np.sign(glo)
        lo, glo, hi = np.where(same, mid, lo), np.where(same, gm, glo), np.where(same, hi, mid)
    x = np.mod(0.5 * (lo + hi), 2 * math.pi)
    v = np.einsum("ij,ij->i", p - flat_f(x), direction(x))
    on = (v >= 0) & (v <= v_exit(x))
    x, v = x[on], v[on]
    F1, F2 = F.derivative(1)(x), F.derivative(2)(x)
    d0, d1, d2 = D(x), D.derivative(1)(x), D.derivative(2)(x)
    Ss, Sv, Sss, Ssv = F1 + v[:, None] * d1, d0, F2 + v[:, None] * d2, d1
    m = np.cross(Ss, Sv)
    m /= np.linalg.norm(m, axis=1)[:, None]
    E, Fm, G = (np.einsum("ij,ij->i", a, b) for a, b in ((Ss, Ss), (Ss, Sv), (Sv, Sv)))
    e2, f2 = np.einsum("ij,ij->i", Sss, m), np.einsum("ij,ij->i", Ssv, m)
    det = E * G - Fm * Fm
    mean2 = (e2 * G - 2 * f2 * Fm) / det
    gauss = -f2 * f2 / det
    return h * h * (mean2 * mean2 - 2 * gauss).sum()


@pytest.mark.parametrize("side", ["left", "right"])
def test_bending_energy_against_a_brute_force_quadrature(circle, side):
    energy = circle.energy.as_dict()[f"bending_{side}"]
    brute = _brute_force_bending(circle, side, h=2.5e-3)
    assert brute == pytest.approx(energy, rel=2e-3)  # the grid gives ~1e-4 here


def test_a_rotated_copy_of_a_closed_curve_folds_the_same():
    """kappa_g = 1 + 0.2 cos 2s is a closed oval; shifting its arc length by c
    rotates it in the plane and moves where s = 0 sits: the same fold."""
    spec = dict(sheet__width=0.05)
    a = run(parse_spec(annulus(crease__kappa_g="1 + 0.2*cos(2*s)", **spec)))
    b = run(parse_spec(annulus(crease__kappa_g="1 + 0.2*cos(2*(s + 0.7))", **spec)))
    assert a.optimizer.success and b.optimizer.success
    assert b.energy.total == pytest.approx(a.energy.total, rel=1e-6)


def test_closed_start_and_solution_match_an_independent_frenet_integration(circle):
    """The result's crease (the Magnus integration on the output grid) against an
    adaptive DOP853 integration from the stored coefficients."""
    from foldopt.basis import basis_from_attrs

    basis = basis_from_attrs(circle.basis)
    f = circle.solution.fields
    spec = parse_spec(annulus())
    crease = build_sheet(spec).crease
    frame0 = f.frame_xyz[0]
    xyz, _ = fold_crease_ode(f.s, crease.kappa_g,
                             lambda x: basis.evaluate(circle.solution.tau_coeffs, x),
                             lambda x: basis.evaluate(circle.solution.gamma_coeffs, x),
                             origin=f.crease_xyz[0], frame=frame0, rtol=1e-13)
    np.testing.assert_allclose(xyz, f.crease_xyz, atol=1e-8)
