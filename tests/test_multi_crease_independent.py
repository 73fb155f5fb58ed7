"""Several creases, checked against computations that share nothing with the pattern core.

A two-crease curved pleat (``configs/curved_pleat.yaml`` cut to two arcs, M/V) is
solved once; then, from the 3-D sheet the result builds (each crease's folded curve
and its rulings on the output grid, :func:`foldopt.pipeline.configuration`) and from
the flat geometry alone (the creases are concentric circular arcs, fitted here):

1. every strip is developable: ``det(T, d, d') = 0`` with ``T`` and ``d'`` by central
   finite differences of the 3-D crease and rulings, the residual falling like the
   square of the step;
2. the energy is a brute-force 2-D quadrature over the flat strips (a polar tensor
   grid with its exact area element ``r dr dphi``), the integrand ``kappa_1^2`` [Badger
   2019 eq. 19, ``E_B = int_R kappa_p^2 dA``] taken from the second fundamental form of
   the 3-D ruled surface by finite differences, plus ``K/2 int (cos(gamma/2) -
   cos(gamma0/2))^2 ds`` [eq. 20] with ``gamma`` measured between the tangent planes;
3. the propagation (:mod:`foldopt.strips`, what the code solves) against the other
   formulation of several creases, the compatibility conditions per ruling (which the
   code does not implement), evaluated here as residuals: the image of crease 1 on
   strip 1 (the 3-D end points of crease 0's right rulings) has by finite differences
   the curvature ``kappa_g / cos(gamma/2)`` and the torsion of crease 1's own fields,
   and each ruling of crease 0 arrives along crease 1's own left ruling with crease
   1's own left principal curvature.

``tests/test_multi_crease_edge.py`` checks isometry, continuity and the fold angle from
the two tangent planes; these do not repeat it.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import simpson

from foldopt.conventions import EXIT_EDGE
from foldopt.pipeline import result_of, solve_spec
from foldopt.spec import parse_spec

#: Two parallel arcs, mountain then valley: configs/curved_pleat.yaml with count 2 (and
#: the cheap basis of tests/test_multi_crease_edge.py); a dense output grid for the
#: finite differences. Solves in ~2 s.
TWO = {
    "name": "two_pleat",
    "crease": {"kappa_g": 0.5, "s": [0, 2]},
    "sheet": {"width": 0.3},
    "creases": {"count": 2, "family": "parallel", "spacing": 0.3, "assignment": ["M", "V"]},
    "material": {"K": 20, "gamma0": "pi/2"},
    "fold": {"mode": "natural"},
    "basis": {"degree": 2, "nodes": 16},
    "solver": {"grid_points": 801},
}


def _spec(grid_points: int):
    return parse_spec({**TWO, "solver": {"grid_points": grid_points}})


@pytest.fixture(scope="module")
def solved():
    return solve_spec(_spec(801))


@pytest.fixture(scope="module")
def two(solved):
    """The solved fold on the dense output grid (801 points along each crease)."""
    result = result_of(_spec(801), solved)
    assert result.converged and len(result.creases) == 2
    return result


@pytest.fixture(scope="module")
def coarse(solved):
    """The same fold (the same coefficients) on an output grid half as dense."""
    return result_of(_spec(401), solved)


# --- finite differences and flat geometry, written here ---------------------------------


def _d1(y: np.ndarray, m: int, h: float) -> np.ndarray:
    """Central first derivative with step ``m h`` at the samples ``m .. n - m - 1``."""
    return (y[2 * m:] - y[:-2 * m]) / (2 * m * h)


def _d2(y: np.ndarray, m: int, h: float) -> np.ndarray:
    return (y[2 * m:] - 2 * y[m:-m] + y[:-2 * m]) / (m * h) ** 2


def _d3(y: np.ndarray, m: int, h: float) -> np.ndarray:
    """Central third derivative with step ``m h`` at the samples ``2m .. n - 2m - 1``."""
    return (y[4 * m:] - 2 * y[3 * m:-m] + 2 * y[m:-3 * m] - y[:-4 * m]) / (2 * (m * h) ** 3)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the circle through the points (algebraic least squares)."""
    A = np.column_stack([xy, np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(A, -(xy ** 2).sum(axis=1), rcond=None)[0]
    centre = -0.5 * np.array([a, b])
    return centre, float(np.sqrt(centre @ centre - c))


def _flat(result):
    """The flat pleat: common centre, each crease's radius, the end cuts' polar angles."""
    centre, _ = _circle(result.creases[0].solution.fields.crease_xy)
    radii = []
    for c in result.creases:
        xy = c.solution.fields.crease_xy
        r = np.linalg.norm(xy - centre, axis=1)
        assert np.ptp(r) < 1e-9  # concentric arcs
        radii.append(float(r.mean()))
        p = xy - centre
        phi = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
        if c.index == 0:
            ends = (float(phi[0]), float(phi[-1]))
        # the ends are common normal lines: every crease spans the same polar angles
        np.testing.assert_allclose((phi[0], phi[-1]), ends, atol=1e-12)
    # radius 1 / kappa_g, then one spacing further out (the right side)
    np.testing.assert_allclose(radii, [2.0, 2.3], rtol=1e-12)
    return centre, radii, ends


def _families(result):
    """Per crease and side: s, the 3-D crease, the 3-D unit rulings, the flat crease and
    flat rulings (what the result holds on its output grid)."""
    out = {}
    for c in result.creases:
        f = c.solution.fields
        for side in ("left", "right"):
            r = c.solution.side(side)
            out[c.index, side] = (f.s, f.crease_xyz, _unit(r.ruling_xyz), f.crease_xy,
                                  _unit(r.ruling_xy))
    return out


# --- 1. developability -----------------------------------------------------------------


def _det_residuals(s, xyz, d) -> list[float]:
    """``max |det(T, d, d')| / max |d'|`` at difference steps h, 2h, 4h, 8h, on the same
    interior samples (8 from either end)."""
    h = s[1] - s[0]
    out = []
    for m in (1, 2, 4, 8):
        T = _unit(_d1(xyz, m, h))
        dp = _d1(d, m, h)
        det = np.einsum("ij,ij->i", np.cross(T, d[m:-m]), dp)
        inner = slice(8 - m, det.size - (8 - m))
        scale = np.abs(dp[inner]).max()
        assert scale > 0.05, scale  # the rulings turn: d' is no zero
        out.append(float(np.abs(det[inner]).max() / scale))
    return out


def test_every_strip_is_developable_by_finite_differences(two):
    """``det(T, d, d')`` along every ruling family of every strip (crease 0's left: the
    inner band; crease 0's right and crease 1's left: the strip between; crease 1's
    right: the outer band), ``T`` the unit tangent of the 3-D crease and ``d'``, both by
    central differences of the 3-D crease and rulings. Exactly developable it is 0, and
    what the differences leave falls like ``step^2``: measured max |det| / max |d'| at
    steps h, 2h, 4h, 8h (h = L/800), worst family (crease 1's right): 5.5e-8, 2.2e-7,
    8.8e-7, 3.5e-6 (ratios 4.0). A control: the same rulings turned in their tangent
    plane by 1e-3 sin(3 s) rad leave ~1e-3 at every step."""
    for (k, side), (s, xyz, d, _, _) in _families(two).items():
        residuals = _det_residuals(s, xyz, d)
        msg = f"crease {k} {side}: max|det|/max|d'| at steps 1, 2, 4, 8 h: {residuals}"
        assert residuals[0] < 1e-7, msg
        # second order in the step: each doubling multiplies by ~4
        ratios = np.array(residuals[1:]) / np.array(residuals[:-1])
        assert np.all((ratios > 3.5) & (ratios < 4.5)), msg
        # the control: a ruling field that is not developable does not pass
        n = _unit(np.cross(_unit(np.gradient(xyz, s, axis=0, edge_order=2)), d))
        eps = 1e-3 * np.sin(3 * s)[:, None]
        bad = _det_residuals(s, xyz, np.cos(eps) * d + np.sin(eps) * np.cross(n, d))
        assert min(bad) > 1e-4, (k, side, bad)


# --- 2. brute-force energy -------------------------------------------------------------


def _ruling_through(points, s, f, e):
    """For flat points ``(M, 2)``: the ruling of a family (flat feet ``f`` and unit
    directions ``e`` at ``s``) through each point, ``(j, t, v)``: between samples ``j``
    and ``j + 1`` at fraction ``t``, at distance ``v > 0`` from the crease; ``j = -1``
    where no ruling of the family reaches the point."""
    rel = points[:, None, :] - f[None]
    cross = rel[..., 0] * e[None, :, 1] - rel[..., 1] * e[None, :, 0]
    along = np.einsum("mjc,jc->mj", rel, e)
    change = (cross[:, :-1] * cross[:, 1:] <= 0) & (along[:, :-1] > 0) & (along[:, 1:] > 0)
    found = change.any(axis=1)
    j = np.where(found, np.argmax(change, axis=1), -1)
    jj = np.maximum(j, 0)
    rows = np.arange(len(points))
    c0, c1 = cross[rows, jj], cross[rows, jj + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(c0 == c1, 0.0, c0 / (c0 - c1))
    v = (1 - t) * along[rows, jj] + t * along[rows, jj + 1]
    return j, t, v


def _kappa_1(s, xyz, d, j, t, v):
    """The principal curvature of the 3-D ruled surface ``X = F(s) + v d(s)`` at the
    points, from its fundamental forms by finite differences (second order, the
    derivatives interpolated linearly between samples):
    ``kappa_1 = 2 H = (e G - 2 f F + g E) / (E G - F^2)`` with ``G = 1``, ``g = 0``."""
    h = s[1] - s[0]
    F1 = np.gradient(xyz, h, axis=0, edge_order=2)
    F2 = np.gradient(F1, h, axis=0, edge_order=2)
    D1 = np.gradient(d, h, axis=0, edge_order=2)
    D2 = np.gradient(D1, h, axis=0, edge_order=2)

    def at(a):
        return (1 - t)[:, None] * a[j] + t[:, None] * a[j + 1]

    dd = _unit(at(d))
    Xs = at(F1) + v[:, None] * at(D1)
    Xss = at(F2) + v[:, None] * at(D2)
    Xsv = at(D1)
    c = np.cross(Xs, dd)
    area_sq = np.einsum("ij,ij->i", c, c)  # E G - F^2
    n = c / np.sqrt(area_sq)[:, None]
    e_ = np.einsum("ij,ij->i", Xss, n)
    f_ = np.einsum("ij,ij->i", Xsv, n)
    F_ = np.einsum("ij,ij->i", Xs, dd)
    return (e_ - 2 * f_ * F_) / area_sq


def _crossing(f: np.ndarray, e: np.ndarray, centre: np.ndarray, r: float) -> float | None:
    """The polar angle where the flat ruling ``f + v e`` (``v > 0``) first reaches the
    circle of radius ``r`` about ``centre``, or None."""
    p = f - centre
    b, q = p @ e, p @ p - r * r
    disc = b * b - q
    if disc < 0:
        return None
    roots = [v for v in (-b - np.sqrt(disc), -b + np.sqrt(disc)) if v > 0]
    if not roots:
        return None
    x = p + min(roots) * e
    return float(np.arctan2(x[1], x[0]))


def _strip_bending(fams, region, order, n_r, n_phi):
    """``int kappa_1^2 dA`` over an annular sector of the flat sheet: Gauss-Legendre in
    ``r`` and, on each circle, in ``phi`` (``dA = r dr dphi``), the circle cut where the
    first family's extreme rulings cross it (there the integrand jumps: to the next
    family, or to a flat triangle no ruling reaches). Each point takes the first family
    in ``order`` whose rulings reach it (none: the sheet is flat there, no energy)."""
    centre, (r0, r1), (p0, p1) = region
    xr, wr = np.polynomial.legendre.leggauss(n_r)
    xp, wp = np.polynomial.legendre.leggauss(n_phi)
    _, _, _, f, e = fams[order[0]]
    pts, weights = [], []
    for x, w in zip(xr, wr, strict=True):
        r = r0 + 0.5 * (x + 1) * (r1 - r0)
        cuts = [c for c in (_crossing(f[0], e[0], centre, r), _crossing(f[-1], e[-1], centre, r))
                if c is not None]
        cuts = np.unwrap([p0, *cuts])[1:]  # the ends' branch of the angle
        edges = np.unique(np.concatenate([[p0, p1], cuts[(cuts > p0) & (cuts < p1)]]))
        for a, b in itertools.pairwise(edges):
            phi = a + 0.5 * (xp + 1) * (b - a)
            pts.append(centre + r * np.column_stack([np.cos(phi), np.sin(phi)]))
            weights.append(w * 0.5 * (r1 - r0) * wp * 0.5 * (b - a) * r)
    pts, weights = np.concatenate(pts), np.concatenate(weights)
    density = np.zeros(len(pts))
    left = np.ones(len(pts), dtype=bool)
    for key in order:
        s, xyz, d, f, e = fams[key]
        for chunk in np.array_split(np.flatnonzero(left), max(1, left.sum() // 1000)):
            j, t, v = _ruling_through(pts[chunk], s, f, e)
            hit = j >= 0
            density[chunk[hit]] = _kappa_1(s, xyz, d, j[hit], t[hit], v[hit]) ** 2
            left[chunk[hit]] = False
    return float(weights @ density), float(weights.sum())


def _measured_gamma(fams, k):
    """Crease ``k``'s fold angle from the 3-D sheet: ``pi`` minus the angle between the
    directions into its two sides normal to its 3-D tangent (by differences)."""
    s, xyz, d_left, _, _ = fams[k, "left"]
    d_right = fams[k, "right"][2]
    T = _unit(np.gradient(xyz, s[1] - s[0], axis=0, edge_order=2))

    def normal_part(d):
        return _unit(d - np.einsum("ij,ij->i", d, T)[:, None] * T)

    cos = np.einsum("ij,ij->i", normal_part(d_left), normal_part(d_right))
    return s, np.pi - np.arccos(np.clip(cos, -1.0, 1.0))


def _regions(result):
    """The three strips as annular sectors of the flat sheet, each with the ruling
    families that cover it, in order: the inner band (crease 0's left rulings), the
    strip between (crease 0's right rulings; in its corners crease 1's left ones), the
    outer band (crease 1's right rulings)."""
    centre, radii, ends = _flat(result)
    width = TWO["sheet"]["width"]
    return [((centre, (radii[0] - width, radii[0]), ends), [(0, "left")]),
            ((centre, (radii[0], radii[1]), ends), [(0, "right"), (1, "left")]),
            ((centre, (radii[1], radii[1] + width), ends), [(1, "right")])]


def _code_strips(result) -> list[float]:
    """The code's bending per strip (its per-crease, per-side shares): the strip between
    is crease 0's right side plus what of crease 1's left side leaves by an end."""
    c0, c1 = (c.solution.energy for c in result.creases)
    return [c0.bending_left, c0.bending_right + c1.bending_left, c1.bending_right]


def test_energy_against_brute_force_quadrature_over_the_flat_strips(two, coarse):
    """Per strip and in total, the code's energy (the exact inner integral along each
    ruling, Gauss-Legendre along the crease) against the 2-D quadrature of ``kappa_1^2``
    over the flat strips. The quadrature in the flat is converged at 6 x 12 nodes per
    piece (it changes by < 1e-6 to 12 x 24); what is left is the finite differences of
    the sampled 3-D sheet, second order: measured relative errors per strip 3.6e-6,
    1.8e-6, 2.4e-6 from the 401-point output grid and 8.7e-7, 9.9e-7, 9.0e-7 from the
    801-point one (1.4e-5 at 201, 2.0e-7 at 1601). The crease energies from the fold
    angle measured between the tangent planes (Simpson on the output grid) agree to
    1e-8 relative."""
    code = _code_strips(two)
    assert code == pytest.approx(_code_strips(coarse), rel=1e-15)  # the same fold
    assert min(code) > 0.05  # every strip bends: none is a vacuous comparison
    errors = {}
    for label, result, n_r, n_phi in (("401", coarse, 12, 24), ("801", two, 12, 24),
                                      ("801 coarse flat", two, 6, 12)):
        fams = _families(result)
        got = [_strip_bending(fams, reg, order, n_r, n_phi) for reg, order in _regions(result)]
        exact = [0.5 * (r1 ** 2 - r0 ** 2) * (p1 - p0)
                 for (_, (r0, r1), (p0, p1)), _ in _regions(result)]
        # the polar grid integrates the area of every strip exactly
        np.testing.assert_allclose([a for _, a in got], exact, rtol=1e-12)
        errors[label] = [abs(b - c) / c for (b, _), c in zip(got, code, strict=True)]
    msg = f"relative errors of the strips' bending: {errors}"
    assert max(errors["801"]) < 3e-6, msg
    assert max(errors["801"]) < 0.5 * max(errors["401"]), msg  # second order: ~1/4
    assert max(abs(a - b) for a, b in zip(errors["801"], errors["801 coarse flat"],
                                          strict=True)) < 2e-6, msg
    # the crease energies, from the fold angle measured between the two tangent planes
    fams = _families(two)
    K, gamma0 = TWO["material"]["K"], 0.5 * np.pi  # the spec's K and gamma0 = pi/2
    crease = []
    for k in range(2):
        s, gamma = _measured_gamma(fams, k)
        crease.append(simpson(0.5 * K * (np.cos(gamma / 2) - np.cos(gamma0 / 2)) ** 2, x=s))
    c0, c1 = (c.solution.energy for c in two.creases)
    np.testing.assert_allclose(crease, [c0.crease, c1.crease], rtol=1e-6)
    brute = sum(_strip_bending(fams, reg, order, 12, 24)[0] for reg, order in _regions(two))
    assert brute + sum(crease) == pytest.approx(two.energy.total, rel=3e-6)


# --- 3. propagation against the compatibility conditions --------------------------------


def _interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    if fp.ndim == 1:
        return np.interp(x, xp, fp)
    return np.stack([np.interp(x, xp, fp[:, c]) for c in range(fp.shape[1])], axis=1)


def _image_of_crease_1(two, m: int = 8):
    """Crease 1 as strip 1 carries it: the 3-D end points ``Y(s)`` of crease 0's right
    rulings, with their curvature and torsion by central differences (step ``m h``):
    ``kappa = |Y' x Y''| / |Y'|^3``, ``tau = det(Y', Y'', Y''') / |Y' x Y''|^2``; and
    where they arrive on crease 1 in the flat (its arc length ``u = R_1 (phi - phi_0)``
    from the polar angle of the flat end point)."""
    a = two.creases[0].solution
    assert np.all(a.right.exit_through == EXIT_EDGE)  # every ruling crosses the strip
    s, Y = a.fields.s, a.right.exit_xyz
    h = s[1] - s[0]
    Y1, Y2, Y3 = _d1(Y, m, h)[m:-m], _d2(Y, m, h)[m:-m], _d3(Y, m, h)
    c = np.cross(Y1, Y2)
    kappa = np.linalg.norm(c, axis=1) / np.linalg.norm(Y1, axis=1) ** 3
    tau = np.einsum("ij,ij->i", c, Y3) / np.einsum("ij,ij->i", c, c)
    idx = np.arange(2 * m, s.size - 2 * m)
    centre, radii, ends = _flat(two)
    p = a.right.exit_xy[idx] - centre
    u = radii[1] * (np.unwrap(np.arctan2(p[:, 1], p[:, 0])) - ends[0])
    return idx, u, kappa, tau, radii[1]


def test_crease_1_as_strip_1_carries_it_has_its_propagated_fold_and_torsion(two):
    """The fold angle and the torsion of crease 1 measured on its 3-D image in strip 1
    (``cos(gamma/2) = kappa_g / kappa``: the strip before a crease fixes its fold)
    against crease 1's propagated series, at difference steps 2h and 4h (h = L/800).
    Measured: gamma to 6.3e-6, 2.5e-5 (second order in the step), tau to 1.0e-7,
    1.5e-7 (|tau| up to 1.4e-2)."""
    b = two.creases[1].solution.fields
    errors = []
    for m in (2, 4):
        _, u, kappa, tau, R1 = _image_of_crease_1(two, m)
        gamma = 2 * np.arccos((1 / R1) / kappa)
        code_gamma = np.abs(_interp(u, b.s, b.gamma))
        code_tau = _interp(u, b.s, b.tau)
        assert np.ptp(code_tau) > 0.02  # a crease with torsion: not a vacuous comparison
        errors.append((np.abs(gamma - code_gamma).max(), np.abs(tau - code_tau).max()))
    msg = f"crease 1, 3-D image vs propagated, max |error| (gamma, tau) at 2h, 4h: {errors}"
    assert errors[0][0] < 2e-5 and errors[0][1] < 1e-6, msg
    assert errors[0][0] < 0.5 * errors[1][0], msg


def test_compatibility_conditions_hold_at_crease_1(two):
    """The two conditions per ruling of the compatibility formulation, as residuals of
    the propagated fold: crease 0's right ruling arrives at crease 1 (a) along the left
    ruling crease 1's own fields give there (3-D directions), and (b) with the principal
    curvature crease 1's own left side has there (``kappa_p / Upsilon`` carried along
    the ruling: here the strip's ``kappa_1`` at the arrival from its fundamental forms by
    differences, not the formula). Measured: (a) 1.8e-7 rad, (b) 9e-8 relative."""
    idx, u, _, _, _ = _image_of_crease_1(two, 2)
    fams = _families(two)
    s, xyz, d, _, _ = fams[0, "right"]
    a = two.creases[0].solution
    b = two.creases[1].solution
    arriving = -d[idx]
    own = _unit(_interp(u, b.fields.s, b.left.ruling_xyz))
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", arriving, own), -1.0, 1.0))
    carried = np.abs(_kappa_1(s, xyz, d, idx, np.zeros(idx.size), a.right.v_exit[idx]))
    own_kappa = np.abs(_interp(u, b.fields.s, b.left.kappa_p))
    assert own_kappa.min() > 0.1
    assert angle.max() < 2e-6, f"(a) max angle {angle.max():.3g} rad"
    np.testing.assert_allclose(carried, own_kappa, rtol=1e-6,
                               err_msg="(b) the strip's curvature at crease 1")
