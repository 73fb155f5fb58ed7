"""The fast paths (tables, both sides at once, Newton corner search) against the exact ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_fold
from reference import corner_breakpoints

from foldopt.basis import FourierBasis, LegendreBasis
from foldopt.conventions import SIGMA
from foldopt.crease import FlatCrease, Sheet
from foldopt.domain import exits, ruling_exits
from foldopt.energy import EnergyModel
from foldopt.fields import side_fields
from foldopt.optimize import single_threaded_blas


def _constant(value: float):
    return lambda s: np.full(np.shape(s), float(value))


def _sheets() -> dict[str, Sheet]:
    circle = FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, np.pi / 2)
    varying = FlatCrease.from_curvature(lambda s: 0.8 + 0.4 * np.sin(2 * s),
                                        lambda s: 0.8 * np.cos(2 * s), 0.0, 1.8)
    cosine = FlatCrease.from_curvature(np.cos, lambda s: -np.sin(s), 0.0, 3 * np.pi)
    return {
        "circle": Sheet(circle, _constant(0.8), _constant(0.0), _constant(0.8), _constant(0.0)),
        "varying": Sheet(varying, lambda s: 0.35 + 0.05 * s, _constant(0.05),
                         lambda s: 0.5 - 0.1 * s, _constant(-0.1)),
        "cosine": Sheet(cosine, lambda s: 0.5 + 0.1 * np.sin(s), lambda s: 0.1 * np.cos(s),
                        _constant(0.7), _constant(0.0)),
    }


SHEETS = _sheets()
ROOT = Path(__file__).resolve().parents[1]




@pytest.mark.parametrize("name", list(SHEETS))
def test_tables_match_the_exact_crease_and_edges(name):
    sheet = SHEETS[name]
    crease = sheet.crease
    assert crease.table is not None and sheet.edge_table is not None
    u = np.random.default_rng(3).uniform(crease.s0, crease.s1, 5000)
    u[:2] = crease.s0, crease.s1
    theta, f = crease.evaluate(u)
    r = crease.table(u)
    scale = max(1.0, crease.length)
    np.testing.assert_allclose(r[:, 0], theta, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(r[:, 1:3], f, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(r[:, 3], crease.kappa_g(u), rtol=0, atol=1e-11)
    for k, side in enumerate(SIGMA):
        chi, dchi = sheet.edge_and_derivative(side, u)
        e = sheet.edge_table(u, np.full(u.shape, k))
        np.testing.assert_allclose(e[:, :2], chi, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(e[:, 2:4], dchi, rtol=0, atol=1e-11)
        # chi'' (a guide for the exit search's first guess) against central differences
        h = 1e-5
        inner = (u > crease.s0 + h) & (u < crease.s1 - h)
        rows = np.full(inner.sum(), k)
        fd = (sheet.edge_table(u[inner] + h, rows)[:, 2:4]
              - sheet.edge_table(u[inner] - h, rows)[:, 2:4]) / (2 * h)
        np.testing.assert_allclose(e[inner, 4:6], fd, rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", list(SHEETS))
def test_sheet_table_matches_the_crease_the_edges_and_kappa(name):
    """The sheet table (crease, edge and kappa_g per side, one evaluation) against
    the exact functions, and the edge table is its edge columns."""
    sheet = SHEETS[name]
    crease = sheet.crease
    u = np.random.default_rng(5).uniform(crease.s0, crease.s1, 3000)
    theta, f = crease.evaluate(u)
    scale = max(1.0, crease.length)
    for k, side in enumerate(SIGMA):
        rows = np.full(u.shape, k)
        r = sheet.sheet_table(u, rows)
        assert r.shape == (u.size, 18)
        chi, dchi = sheet.edge_and_derivative(side, u)
        np.testing.assert_allclose(r[:, 0], theta, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(r[:, 1:3], f, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(r[:, 3:5], chi, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(r[:, 5], crease.kappa_g(u), rtol=0, atol=1e-13)
        np.testing.assert_allclose(r[:, 11], crease.kappa_g_prime(u), rtol=0, atol=1e-11)
        np.testing.assert_allclose(r[:, 9:11], dchi, rtol=0, atol=1e-11)
        edge = sheet.edge_table(u, rows)
        np.testing.assert_allclose(edge, r[:, [3, 4, 9, 10, 15, 16]], rtol=1e-14, atol=1e-14)


def test_first_guess_is_exact_for_a_circular_edge(monkeypatch):
    """A circular crease of constant width has circular edges: the exit search's
    first guess (the edge's osculating circle) is the exit up to the table's
    ``chi''`` (a guide, ~1e-10 here), so one Newton evaluation completes it
    (checked on the outer side, where every ruling here reaches the edge)."""
    import foldopt.domain as domain

    sheet = SHEETS["circle"]
    crease = sheet.crease
    rng = np.random.default_rng(11)
    s = rng.uniform(crease.s0, crease.s1, 400)
    rows = np.repeat([0, 1], 200)
    beta = np.pi / 2 + rng.uniform(-0.6, 0.6, size=s.size)
    theta, f = crease.evaluate(s)
    edge_at_s = domain.edge_points(sheet, rows, s)
    with np.errstate(all="ignore"):
        ex = exits(sheet, rows, s, beta, theta, f, edge_at_s=edge_at_s)
    angle = theta + (1.0 - 2.0 * rows) * beta
    e_x, e_y = np.cos(angle), np.sin(angle)
    guess = domain._first_guess(edge_at_s, s, f[:, 0], f[:, 1], e_x, e_y,
                                f[:, 0] * e_y - f[:, 1] * e_x, crease.s0, crease.s1)
    edge = np.isfinite(ex.u_edge)  # rulings that reach the edge
    assert edge[:200].sum() > 30 and edge[200:].sum() > 100
    np.testing.assert_allclose(guess[edge], ex.u_edge[edge], rtol=0, atol=1e-9)
    # the exits are those of the exact edge (no table)
    for k, side in enumerate(SIGMA):
        part = slice(200 * k, 200 * (k + 1))
        exact = ruling_exits(sheet, side, s[part], beta[part])
        np.testing.assert_allclose(ex.v_exit[part], exact.v_exit, rtol=1e-13, atol=1e-14)
    # one evaluation of the edge where every ruling reaches it
    outer = edge & (rows == 1)
    calls = []
    real = domain.edge_points
    monkeypatch.setattr(domain, "edge_points", lambda *a: calls.append(1) or real(*a))
    with np.errstate(all="ignore"):
        exits(sheet, rows[outer], s[outer], beta[outer], theta[outer], f[outer],
              edge_at_s=edge_at_s[outer])
    assert len(calls) == 1


def test_hermite_root_of_a_known_cubic():
    """The bracketed root of the cubic Hermite interpolant, and Newton's constant."""
    from foldopt.breakpoints import hermite_root

    def p(x):  # (x - 0.3)(x + 2)(x - 5): one root in [0, 1]
        return (x - 0.3) * (x + 2.0) * (x - 5.0)

    def dp(x):
        return (x + 2.0) * (x - 5.0) + (x - 0.3) * (x - 5.0) + (x - 0.3) * (x + 2.0)

    root, ratio = hermite_root(p(0.0), p(1.0), dp(0.0), dp(1.0), 0.0, 1.0)
    assert root == pytest.approx(0.3, abs=1e-14)
    d2 = 6.0 * 0.3 - 2.0 * 3.3  # p'' = 6x - 2 (0.3 - 2 + 5)
    assert ratio == pytest.approx(abs(d2) / (2.0 * abs(dp(0.3))), rel=1e-12)


def test_flat_untwisted_points_take_the_ruling_normal_to_the_crease():
    """Where kappa_n = tau_side = 0 the documented limits hold, with and without
    such points in the same call (the fast path skips the guards)."""
    from foldopt.fields import crease_fields_from_values

    n = 5
    k = np.full(n, 0.8)
    zero = np.zeros(n)
    gamma = np.array([0.0, 0.4, 0.0, 1.0, 0.2])
    tau = np.array([0.0, 0.1, 0.0, -0.2, 0.3])
    cf = crease_fields_from_values(k, zero, tau, zero, gamma, zero, zero)
    sf = side_fields(cf, 1.0)
    flat = (gamma == 0) & (tau == 0)
    np.testing.assert_array_equal(sf.sin_beta[flat], 1.0)
    np.testing.assert_array_equal(sf.cos_beta[flat], 0.0)
    np.testing.assert_array_equal(sf.kappa_p[flat], 0.0)
    np.testing.assert_array_equal(sf.kappa_p_sq_sin_beta[flat], 0.0)
    np.testing.assert_allclose(sf.beta[flat], np.pi / 2)
    d = side_fields(cf, 1.0, derivatives=True).d
    for rows in (d.beta, d.inv_v0, d.kappa_p_sq_sin_beta):
        np.testing.assert_array_equal(rows[:, flat], 0.0)
    # the other points are what they are without the flat ones
    cf2 = crease_fields_from_values(k[~flat], zero[~flat], tau[~flat], zero[~flat],
                                    gamma[~flat], zero[~flat], zero[~flat])
    sf2 = side_fields(cf2, 1.0)
    np.testing.assert_array_equal(sf.beta[~flat], sf2.beta)
    np.testing.assert_array_equal(sf.inv_v0[~flat], sf2.inv_v0)
    np.testing.assert_array_equal(sf.kappa_p[~flat], sf2.kappa_p)


def test_rough_width_falls_back_to_exact_evaluation():
    """A kinked width cannot be tabulated to 1e-14: the edge is then evaluated exactly."""
    zero = _constant(0.0)
    crease = FlatCrease.from_curvature(zero, zero, 0.0, 2.0)
    width = (lambda s: 0.3 + 0.1 * np.abs(np.asarray(s) - 0.7),
             lambda s: 0.1 * np.sign(np.asarray(s) - 0.7))
    sheet = Sheet(crease, *width, *width)
    assert sheet.edge_table is None
    s = np.linspace(0.05, 1.95, 39)
    for side in SIGMA:
        ex = ruling_exits(sheet, side, s, np.full(s.shape, np.pi / 2))
        np.testing.assert_allclose(ex.v_exit, width[0](s), rtol=1e-12)


@pytest.mark.parametrize("name", list(SHEETS))
def test_both_sides_at_once_equal_one_side_at_a_time(name):
    sheet = SHEETS[name]
    crease = sheet.crease
    rng = np.random.default_rng(7)
    s = np.sort(rng.uniform(crease.s0, crease.s1, 40))
    s[0], s[-1] = crease.s0, crease.s1
    beta = np.clip(np.pi / 2 + 0.4 * rng.normal(size=(2, s.size)), 0.1, np.pi - 0.1)
    theta, f = crease.evaluate(s)
    rows = np.repeat([0, 1], s.size)
    with np.errstate(all="ignore"):
        both = exits(sheet, rows, np.tile(s, 2), beta.ravel(), np.tile(theta, 2),
                     np.tile(f, (2, 1)))
    for k, side in enumerate(SIGMA):
        one = ruling_exits(sheet, side, s, beta[k])
        part = both.take(slice(k * s.size, (k + 1) * s.size))
        np.testing.assert_array_equal(part.through, one.through)
        np.testing.assert_allclose(part.v_exit, one.v_exit, rtol=1e-13, atol=1e-15)
        # (the tangent is taken before Newton's last step, |du| <= 1e-12; the
        # batches may stop one step apart)
        np.testing.assert_allclose(part.dv_dbeta, one.dv_dbeta, rtol=1e-10, atol=1e-12)


CASES = [("circle", 4, 0.3), ("circle", 6, 0.0), ("varying", 4, 0.2), ("varying", 1, 0.0),
         ("varying", 3, -0.2), ("cosine", 2, 0.0)]


@pytest.mark.parametrize(("name", "seed", "tilt"), CASES)
def test_corner_search_matches_corner_breakpoints(name, seed, tilt):
    """The model's corner search (cubic Hermite + one Newton step, from the node
    fields) finds every point of corner_breakpoints (Illinois on the exit
    classes), to 1e-11; any further split is a ruling through a corner whose
    view is blocked (h = 0 there), which splits a smooth integrand."""
    model = EnergyModel(SHEETS[name], degree=6, nodes=64, K=30.0, gamma0=np.pi / 2)
    tau, gamma = random_fold(seed, tilt)
    ev = model.evaluate(tau, gamma)
    crease = model.sheet.crease
    total = 0
    for side, sigma in SIGMA.items():

        def beta_at(x, sigma=sigma):
            with np.errstate(all="ignore"):
                return side_fields(model.crease_fields_at(x, tau, gamma), sigma).beta

        slow = corner_breakpoints(model.sheet, side, model.s, ev.exits[side].through, beta_at)
        fast = ev.breakpoints[side]
        for x in slow:
            assert np.min(np.abs(fast - x)) <= 1e-11
        for x in fast:
            if np.min(np.abs(slow - x), initial=np.inf) <= 1e-11:
                continue
            theta, f = crease.evaluate(np.array([x]))
            e = np.stack([np.cos(theta + sigma * beta_at(np.array([x]))),
                          np.sin(theta + sigma * beta_at(np.array([x])))], axis=-1)[0]
            rel = model.sheet.corners[side][:, 1] - f[0]
            assert np.min(np.abs(rel[:, 0] * e[1] - rel[:, 1] * e[0])) <= 1e-11
        total += slow.size
    assert total > 0 or name == "cosine"


@pytest.mark.parametrize(("name", "seed", "tilt"), CASES)
def test_energy_without_tables_is_the_same(name, seed, tilt, monkeypatch):
    """With the tables switched off (exact evaluation everywhere) nothing changes."""
    sheet = SHEETS[name]
    tau, gamma = random_fold(seed, tilt)
    fast = EnergyModel(sheet, degree=6, nodes=48, K=30.0, gamma0=np.pi / 2)
    ev_fast = fast.evaluate(tau, gamma, gradient=True)
    exact_sheet = Sheet(FlatCrease(sheet.crease.s0, sheet.crease.s1, sheet.crease.kappa_g,
                                   sheet.crease.kappa_g_prime, sheet.crease.theta_series,
                                   sheet.crease.x_series, sheet.crease.y_series),
                        sheet.width_left, sheet.width_left_prime, sheet.width_right,
                        sheet.width_right_prime)
    exact_sheet.crease.__dict__["table"] = None
    exact_sheet.__dict__["edge_table"] = None
    exact_sheet.__dict__["sheet_table"] = None
    exact = EnergyModel(exact_sheet, degree=6, nodes=48, K=30.0, gamma0=np.pi / 2)
    assert not exact.fast_crease and not exact.fast_edges
    ev = exact.evaluate(tau, gamma, gradient=True)
    for side in SIGMA:
        assert ev_fast.bending[side] == pytest.approx(ev.bending[side], rel=1e-11)
        np.testing.assert_array_equal(ev_fast.exits[side].through, ev.exits[side].through)
    np.testing.assert_allclose(ev_fast.gradient, ev.gradient, rtol=1e-9,
                               atol=1e-10 * np.abs(ev.gradient).max())


def test_single_threaded_blas_restores_the_thread_count():
    """Every BLAS pool (numpy's and scipy's, whichever are loaded) runs on one thread
    inside the block, and gets its own count back after it."""
    import scipy.linalg  # noqa: F401 - load scipy's BLAS too
    from threadpoolctl import threadpool_info

    def blas_threads() -> list[tuple[str, int]]:
        return sorted((p["filepath"], p["num_threads"]) for p in threadpool_info()
                      if p["user_api"] == "blas")

    before = blas_threads()
    assert before, "no BLAS found"
    with single_threaded_blas():
        assert all(n == 1 for _, n in blas_threads())
    assert blas_threads() == before


def test_every_shipped_config_gets_the_fast_tables():
    """Every spec in configs/ is smooth enough for the crease, edge and sheet
    tables (a table that fails falls back to exact evaluation, ~4x slower)."""
    from pathlib import Path

    from foldopt.pipeline import build_sheet
    from foldopt.spec import parse_spec
    from foldopt.sweep import read_sweep_spec

    configs = sorted((Path(__file__).parent.parent / "configs").rglob("*.yaml"))
    assert len(configs) >= 8
    for path in configs:
        mapping, _, _ = read_sweep_spec(path)  # a sweep section, if any, set aside
        sheet = build_sheet(parse_spec(mapping, base_dir=path.parent))
        assert sheet.crease.table is not None, path.name
        if path.name == "drawn_points.yaml":
            # a fit to 160 sampled points (Chebyshev degree 120): the sheet table's
            # kappa_g column reaches 1.7e-13, not 2e-14, at the largest grid (16384
            # cells), so this config runs on exact evaluation (about 4x slower)
            assert sheet.sheet_table is None
            continue
        assert sheet.sheet_table is not None, path.name
        assert sheet.edge_table is not None, path.name


def test_no_rulings_give_no_exits():
    ex = ruling_exits(SHEETS["circle"], "left", np.empty(0), np.empty(0))
    assert ex.v_exit.size == 0 and ex.through.size == 0 and ex.fallbacks == 0


def _first_hit(origin, e, points):
    """Brute force: the distance along the ray to the first crossing of a polyline."""
    a, b = points[:-1], points[1:]
    ab = b - a
    denom = e[0] * ab[:, 1] - e[1] * ab[:, 0]
    rel = a - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (rel[:, 0] * ab[:, 1] - rel[:, 1] * ab[:, 0]) / denom
        mu = (rel[:, 0] * e[1] - rel[:, 1] * e[0]) / denom
    hit = (mu >= 0) & (mu <= 1) & (v > 1e-9)
    return v[hit].min() if hit.any() else np.inf


def test_exits_against_brute_force_ray_casting_on_a_wild_fold():
    """A wild fold of the cosine sheet (Newton on the edge parameter cycles for
    some rulings): every ruling whose first boundary is the edge or an end gets
    the distance of a brute-force ray cast against fine polylines. Rulings that
    would cross the crease again first are outside the model and not checked
    (there a Newton that cycles and stops at an end counts as pinned, v_exit 0;
    see docs/dev/robustness.md)."""
    sheet = SHEETS["cosine"]
    crease = sheet.crease
    model = EnergyModel(sheet, degree=6, nodes=64, K=30.0, gamma0=np.pi / 2)
    ev = model.evaluate(*random_fold(9, -0.6))
    u = np.linspace(crease.s0, crease.s1, 40001)
    _, f = crease.evaluate(u)
    theta_s, start = crease.evaluate(model.s)
    checked = 0
    for side, sigma in SIGMA.items():
        boundary = [sheet.edge(side, u), sheet.corners[side][0], sheet.corners[side][1]]
        beta = ev.sides[side].beta
        for i in range(model.s.size):
            angle = theta_s[i] + sigma * beta[i]
            e = np.array([np.cos(angle), np.sin(angle)])
            v = min(_first_hit(start[i], e, pts) for pts in boundary)
            away = np.abs(u - model.s[i]) > 1e-3
            crease_v = _first_hit(start[i], e, f[away])
            if np.isfinite(v) and v < crease_v:
                assert ev.exits[side].v_exit[i] == pytest.approx(v, rel=1e-6, abs=1e-8), (side, i)
                checked += 1
    assert checked > 40


def test_equal_specs_share_one_sheet_and_its_geometry():
    """A sweep's points differing only in the material reuse the sheet and the model's
    geometry (pipeline.build_sheet, energy.model_geometry), with energies and gradients
    equal to the bit to those of a sheet built anew; another width gets its own sheet."""
    from foldopt import pipeline
    from foldopt.spec import spec_from_yaml

    text = ("name: q\ncrease: {{kappa_g: 1, s: [0, pi/2]}}\nsheet: {{width: {w}}}\n"
            "material: {{K: {K}, gamma0: pi/2}}\nfold: {{mode: natural}}\n"
            "basis: {{degree: 6, nodes: 32}}\n")
    a, b, c = (spec_from_yaml(text.format(w=w, K=K), source="test")
               for w, K in ((0.8, 50), (0.8, 10), (0.7, 50)))
    sheet = pipeline.build_sheet(a)
    assert pipeline.build_sheet(b) is sheet
    assert pipeline.build_sheet(c) is not sheet
    fresh = pipeline._new_sheet(b)
    assert fresh is not sheet
    tau, gamma = random_fold(3, 0.2)
    shared = EnergyModel(sheet, degree=6, nodes=32, K=10.0, gamma0=np.pi / 2)
    again = EnergyModel(sheet, degree=6, nodes=32, K=50.0, gamma0=np.pi / 2)
    assert again.discretisation is shared.discretisation
    alone = EnergyModel(fresh, degree=6, nodes=32, K=10.0, gamma0=np.pi / 2)
    assert alone.discretisation is not shared.discretisation
    x, y = shared.evaluate(tau, gamma, gradient=True), alone.evaluate(tau, gamma, gradient=True)
    assert x.total == y.total
    assert np.array_equal(x.gradient, y.gradient)
    for name in x.upsilon_jacobian:
        assert np.array_equal(x.upsilon_jacobian[name], y.upsilon_jacobian[name])
    # the K = 50 model on the shared sheet gives the energy of a K = 50 model built anew
    fresh50 = EnergyModel(fresh, degree=6, nodes=32, K=50.0, gamma0=np.pi / 2)
    assert again.evaluate(tau, gamma).total == fresh50.evaluate(tau, gamma).total
    # the geometry lives on its sheet: a sheet built anew starts with none of it
    assert sheet.built and not pipeline._new_sheet(b).built


@pytest.mark.parametrize("change", [("s: [0, pi/2]", "s: [0, pi/3]"),
                                    ("kappa_g: 1,", "kappa_g: 1 + 0*s,"),
                                    ("width: 0.8", "width_left: 0.8, width_right: 0.7")])
def test_a_spec_with_another_crease_or_sheet_gets_another_sheet(change):
    """The sheet cache is keyed by everything a sheet depends on: another arc length,
    another curvature expression or other widths give a sheet of their own, of the
    right length and widths."""
    from foldopt import pipeline
    from foldopt.spec import spec_from_yaml

    text = ("name: q\ncrease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.8}\n"
            "material: {K: 50, gamma0: pi/2}\nfold: {mode: natural}\n")
    a = pipeline.build_sheet(spec_from_yaml(text, source="test"))
    b = pipeline.build_sheet(spec_from_yaml(text.replace(*change), source="test"))
    assert b is not a
    fresh = pipeline._new_sheet(spec_from_yaml(text.replace(*change), source="test"))
    assert b.crease.s1 == fresh.crease.s1
    s = np.linspace(b.crease.s0, b.crease.s1, 7)
    for side in ("left", "right"):
        np.testing.assert_array_equal(b.width(side, s), fresh.width(side, s))


@pytest.mark.parametrize("basis", [LegendreBasis(0.3, 2.1, d) for d in (0, 1, 2, 6, 16, 32)]
                         + [FourierBasis(0.0, 5.0, m) for m in (0, 1, 2, 12, 31)],
                         ids=lambda b: f"{b.kind}-{b.size}")
def test_one_point_vander_is_the_array_path(basis):
    """The Frenet-Serret integration evaluates the series point by point; the one-point
    path (Python floats) runs the same recurrence in the same order. Legendre's is
    arithmetic only: the same bits as the array path. Fourier's starts from ``math.cos``
    and ``sin``, which may differ from numpy's in the last bit on some processors."""
    s = np.random.default_rng(basis.size).uniform(basis.s0 - 0.2, basis.s1 + 0.2, 200)
    many = basis.vander(s)
    one = np.vstack([basis.vander(np.array([x])) for x in s])
    scalar = np.vstack([basis.vander(np.float64(x)) for x in s])
    assert one.shape == scalar.shape == many.shape == (s.size, basis.size)
    if basis.kind == "legendre":
        assert np.array_equal(one, many) and np.array_equal(scalar, many)
    else:
        np.testing.assert_allclose(one, many, rtol=0, atol=1e-13)
        np.testing.assert_array_equal(scalar, one)


#: closed creases: a circle and an oval (``kappa_g = 1 + 0.3 cos 2s`` turns once and,
#: symmetric under a half turn, closes)
CLOSED = {
    "circle": FlatCrease.from_curvature(_constant(1.0), _constant(0.0), 0.0, 2 * np.pi,
                                        closed=True),
    "oval": FlatCrease.from_curvature(lambda s: 1.0 + 0.3 * np.cos(2 * np.asarray(s)),
                                      lambda s: -0.6 * np.sin(2 * np.asarray(s)), 0.0,
                                      2 * np.pi, closed=True),
}


@pytest.mark.parametrize("crease", [SHEETS[name].crease for name in sorted(SHEETS)]
                         + list(CLOSED.values()),
                         ids=sorted(SHEETS) + [f"closed {name}" for name in CLOSED])
def test_one_point_curvature_is_the_table_at_that_point(crease):
    """``FlatCrease.curvature`` at one point (the integrators' path, on floats) against
    the table at many points at once, and against the exact ``kappa_g`` to the table's
    derivative tolerance (``foldopt.tables.DERIVATIVE_FLOOR`` times a hundred)."""
    s = np.random.default_rng(3).uniform(crease.s0, crease.s1, 300)
    many = crease.curvature(s)
    one = np.array([crease.curvature(np.array([x]))[0] for x in s])
    np.testing.assert_allclose(one, many, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(one, np.broadcast_to(crease.kappa_g(s), s.shape),
                               rtol=0, atol=1e-8)
    assert crease.curvature(np.float64(s[0])).shape == ()


def _dense_fit(V, V1, w, y, dy, du, penalty):
    """The propagation's fit written with the full ``(n, 5, n)`` derivatives of ``y``,
    term by term from the differentiated normal equations (``foldopt.strips._Fit``)."""
    n = y.size
    G = np.linalg.inv((V.T * w) @ V + np.diag(penalty))
    c = G @ ((V.T * w) @ y)
    r = y - V @ c
    dV = np.zeros((n, 5, n, V.shape[1]))  # row j of V by input l of point k
    for k in range(n):
        dV[k, :, k, :] = du[:, k, None] * V1[k]
    dc = np.zeros((V.shape[1], 5, n))
    for i in range(5):
        for k in range(n):
            dVc = dV[:, i, k, :] @ c
            dc[:, i, k] = G @ ((V.T * w) @ (dy[:, i, k] - dVc)) + G @ (dV[:, i, k, :].T @ (w * r))
    return c, dc


def test_the_propagation_fit_against_its_dense_form():
    """``_Fit`` never forms the ``(n, 5, n)`` derivatives of a value by the inputs of
    every point, nor ``(s, 5, n)`` ones of the coefficients: a value measured at its own
    point is diagonal in the points, one through an earlier fit adds ``F`` times that
    fit's Jacobian. Both against the dense normal equations, then by the coefficients,
    on random points, values and blocks."""
    from foldopt.strips import _Fit

    rng = np.random.default_rng(7)
    n, size, cols = 40, 9, 14
    basis = FourierBasis(0.0, 4.0, 4)
    u = np.sort(rng.uniform(0.0, 4.0, n))
    V, V1 = basis.matrices(u, derivatives=1)
    w, du = rng.uniform(0.5, 1.5, n), rng.normal(size=(5, n))
    blocks = rng.normal(size=(5, n, cols))
    penalty = rng.uniform(0.0, 1e-2, size)
    fit = _Fit(V, V1, w, du, blocks, penalty)
    y1, d1 = rng.normal(size=n), rng.normal(size=(5, n))
    dy1 = np.zeros((n, 5, n))
    dy1[np.arange(n), :, np.arange(n)] = d1.T
    c1, jac1 = fit(y1, d1)
    ref_c1, ref_dc1 = _dense_fit(V, V1, w, y1, dy1, du, penalty)
    np.testing.assert_allclose(c1, ref_c1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(jac1, np.einsum("slk,lkc->sc", ref_dc1, blocks), rtol=1e-12,
                               atol=1e-12)
    # a second value through the first fit's coefficients: y2 + F c1
    F = rng.normal(size=(n, size))
    y2, d2 = rng.normal(size=n), rng.normal(size=(5, n))
    dy2 = np.zeros((n, 5, n))
    dy2[np.arange(n), :, np.arange(n)] = d2.T
    dy2 += np.einsum("js,slk->jlk", F, ref_dc1)
    c2, jac2 = fit(y2, d2, (F, jac1))
    ref_c2, ref_dc2 = _dense_fit(V, V1, w, y2, dy2, du, penalty)
    np.testing.assert_allclose(c2, ref_c2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(jac2, np.einsum("slk,lkc->sc", ref_dc2, blocks), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("name", sorted(CLOSED))
def test_crossings_of_a_closed_crease_on_its_table_are_those_of_its_series(name):
    """Where rulings into the concave side meet their own closed crease again: found on
    the crease's table (``domain._crease_crossings``) and on its Chebyshev series (the
    same crease without a table), on random rulings from random points; the same rulings
    meet it, at the same place and distance."""
    from foldopt.domain import _crease_crossings

    crease = CLOSED[name]
    plain = FlatCrease.from_curvature(crease.kappa_g, crease.kappa_g_prime, crease.s0,
                                      crease.s1, closed=True)
    plain.__dict__["table"] = None  # the cached property, set: the series path
    rng = np.random.default_rng(11)
    n = 400
    s = rng.uniform(crease.s0, crease.s1, n)
    side = rng.integers(0, 2, n)
    angle = crease.theta(s) + rng.uniform(-np.pi, np.pi, n)
    ex, ey = np.cos(angle), np.sin(angle)
    out = []
    for c in (crease, plain):
        sheet = Sheet(c, _constant(0.3), _constant(0.0), _constant(0.3), _constant(0.0))
        out.append(_crease_crossings(sheet, side, s, c.position(s), ex, ey, 1e-9))
    (u_table, v_table), (u_series, v_series) = out
    hit = np.isfinite(u_series)
    assert 50 < hit.sum() < n  # rulings that meet it and rulings that do not
    np.testing.assert_array_equal(np.isfinite(u_table), hit)
    np.testing.assert_allclose(u_table[hit], u_series[hit], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_table[hit], v_series[hit], rtol=0, atol=1e-12)
    assert np.all(np.isinf(v_table[~hit]))


def test_offset_creases_made_once_are_those_made_again():
    """A pattern built with the offsets made before (``offset_pattern(...,
    offsets_made=...)``, what a solve that grows a pattern does) has the same creases as
    one built from scratch, for other counts, scales and a moved last crease."""
    from foldopt.pipeline import build_pattern, build_sheet
    from foldopt.spec import load_spec

    spec = load_spec(ROOT / "configs" / "bauhaus_hat.yaml")
    sheet = build_sheet(spec)
    made: dict = {}
    s = np.linspace(0.0, 1.0, 7)
    for scale, count, last in [(1.0, 2, 1.0), (1.0, 3, 1.0), (0.5, 3, 1.0), (1.0, 4, 0.25),
                               (1.0, None, 1.0), (1.0, 3, 1.0)]:
        kept = build_pattern(spec, sheet, scale, count=count, last=last, offsets_made=made)
        fresh = build_pattern(spec, sheet, scale, count=count, last=last)
        assert kept.offsets == fresh.offsets
        for a, b in zip(kept.creases, fresh.creases, strict=True):
            u = a.s0 + s * (a.s1 - a.s0)
            assert (a.s0, a.s1) == (b.s0, b.s1)
            np.testing.assert_array_equal(a.position(u), b.position(u))
            np.testing.assert_array_equal(a.kappa_g(u), b.kappa_g(u))
    assert len(made) == len({float(d) for d in made})  # one per distance
    assert kept.creases[1] is made[kept.offsets[1]]


@pytest.mark.parametrize("crease", [SHEETS[name].crease for name in sorted(SHEETS)]
                         + list(CLOSED.values()),
                         ids=sorted(SHEETS) + [f"closed {name}" for name in CLOSED])
def test_fast_evaluation_of_a_crease_is_its_series(crease):
    """``FlatCrease.evaluate_fast`` (its table) against ``evaluate`` (its Chebyshev
    series) on ``[s0, s1]``, in any shape of ``s``."""
    s = np.random.default_rng(5).uniform(crease.s0, crease.s1, (30, 4))
    theta, f = crease.evaluate_fast(s)
    theta_ref, f_ref = crease.evaluate(s)
    assert theta.shape == s.shape and f.shape == (*s.shape, 2)
    np.testing.assert_allclose(theta, theta_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-13)
