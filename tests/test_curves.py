"""Drawn creases: the fit (foldopt.curve_fit) and the reader (foldopt.curve_io).

Independent checks: curves whose curvature is known in closed form as a function of
arc length (circle; ellipse through its parametric formula and a quadrature of its
speed; the clothoid through Fresnel integrals, kappa = s / a^2; a cubic Bezier
through its parametric formula), sampled exactly and with noise; invariance under
a rigid motion; every refusal.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import fresnel

from foldopt.crease import Sheet
from foldopt.curve_fit import CurveError, _periodic_interpolate, fit_curve
from foldopt.curve_io import load_curve, read_curve

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "curves"
SHAPES = ROOT / "configs" / "shapes"


# -- curves with known curvature ---------------------------------------------------------

def clothoid(n: int, a: float = 1.0, length: float = 3.0):
    """Points at equal arc-length steps; kappa(s) = s / a^2 (Fresnel integrals)."""
    s = np.linspace(0.0, length, n)
    scale = a * np.sqrt(np.pi)
    sin, cos = fresnel(s / scale)
    return scale * np.c_[cos, sin], (lambda x: x / a ** 2), length


def ellipse(n: int, a: float = 2.0, b: float = 1.0):
    """Points at equal steps of the angle t from (a, 0); kappa(t) and s(t) exact."""
    def s_of_t(t):
        return np.array([quad(lambda x: np.hypot(a * np.sin(x), b * np.cos(x)), 0.0, ti,
                              epsabs=1e-13, epsrel=1e-13, limit=200)[0]
                         for ti in np.atleast_1d(t)])

    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    def kappa(t):
        return a * b / (a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2) ** 1.5

    return np.c_[a * np.cos(t), b * np.sin(t)], s_of_t, kappa


BEZIER = np.array([(0.0, 0.0), (1.0, 1.0), (2.0, -1.0), (3.0, 0.0)])


def bezier(t: np.ndarray, m: int = 0) -> np.ndarray:
    P = BEZIER
    t = np.asarray(t, dtype=float)[:, None]
    if m == 0:
        return ((1 - t) ** 3 * P[0] + 3 * (1 - t) ** 2 * t * P[1] + 3 * (1 - t) * t ** 2 * P[2]
                + t ** 3 * P[3])
    if m == 1:
        return 3 * ((1 - t) ** 2 * (P[1] - P[0]) + 2 * (1 - t) * t * (P[2] - P[1])
                    + t ** 2 * (P[3] - P[2]))
    return 6 * ((1 - t) * (P[2] - 2 * P[1] + P[0]) + t * (P[3] - 2 * P[2] + P[1]))


def bezier_exact(t: np.ndarray):
    """Arc length s(t) by adaptive quadrature, kappa(t) by the parametric formula."""
    speed = lambda x: float(np.hypot(*bezier(np.array([x]), 1)[0]))  # noqa: E731
    s = np.array([quad(speed, 0.0, ti, epsabs=1e-13, epsrel=1e-13, limit=200)[0] for ti in t])
    d1, d2 = bezier(t, 1), bezier(t, 2)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(*d1.T) ** 3
    return s, kappa


# -- exact samples -------------------------------------------------------------------------

@pytest.mark.parametrize("n", [16, 256])
def test_circle_curvature_and_length(n):
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    fit = fit_curve(np.c_[3.0 + 2.0 * np.cos(t), -1.0 + 2.0 * np.sin(t)], closed=True)
    s = np.linspace(0.0, fit.length, 500)
    assert fit.length == pytest.approx(4 * np.pi, abs=1e-12)
    assert np.abs(fit.kappa_g(s) - 0.5).max() < 1e-11
    assert np.abs(fit.kappa_g_prime(s)).max() < 1e-10
    assert fit.total_turning == pytest.approx(2 * np.pi, abs=1e-12)
    assert fit.smoothing == 0.0 and fit.residual_max < 1e-12 and not fit.reoriented
    # s = 0 at the first point, s increasing with the points
    np.testing.assert_allclose(fit.position(np.array([0.0, np.pi, 2 * np.pi])),
                               [[5.0, -1.0], [3.0, 1.0], [1.0, -1.0]],
                               atol=1e-12)


@pytest.mark.parametrize("n", [64, 256])
def test_ellipse_curvature_as_a_function_of_arc_length(n):
    points, s_of_t, kappa = ellipse(n)
    fit = fit_curve(points, closed=True)
    t = np.linspace(0.0, 2 * np.pi, 121)
    assert fit.length == pytest.approx(s_of_t(2 * np.pi)[0], abs=1e-11)
    assert np.abs(fit.kappa_g(s_of_t(t)) - kappa(t)).max() < 1e-10


def test_ellipse_sampled_at_equal_arc_length_steps():
    # the harder case: in arc length the ellipse is no trigonometric polynomial
    _, s_of_t, kappa = ellipse(8)
    length = s_of_t(2 * np.pi)[0]
    grid = np.linspace(0.0, 2 * np.pi, 4001)
    t = np.interp(np.linspace(0.0, length, 256, endpoint=False), s_of_t(grid), grid)
    fit = fit_curve(np.c_[2.0 * np.cos(t), np.sin(t)], closed=True)
    tt = np.linspace(0.0, 2 * np.pi, 61)
    assert np.abs(fit.kappa_g(s_of_t(tt)) - kappa(tt)).max() < 1e-7


@pytest.mark.parametrize("n", [128, 512])
def test_clothoid_curvature_is_linear_in_arc_length(n):
    points, kappa, length = clothoid(n)
    fit = fit_curve(points, closed=False)
    s = np.linspace(0.0, length, 400)
    assert fit.length == pytest.approx(length, abs=1e-12)
    assert np.abs(fit.kappa_g(s) - kappa(s)).max() < 1e-8
    assert np.abs(fit.kappa_g_prime(s) - 1.0).max() < 1e-6
    assert fit.theta(np.array([length]))[0] == pytest.approx(length ** 2 / 2, abs=1e-10)


@pytest.mark.parametrize("spacing", ["parameter", "chebyshev"])
def test_cubic_bezier_exact_curvature(spacing):
    n = 256
    t = (np.linspace(0.0, 1.0, n) if spacing == "parameter"
         else 0.5 - 0.5 * np.cos(np.pi * np.arange(n) / (n - 1)))
    fit = fit_curve(bezier(t), closed=False)
    tt = np.linspace(0.0, 1.0, 101)
    s, kappa = bezier_exact(tt)
    assert fit.length == pytest.approx(s[-1], abs=1e-11)
    assert np.abs(fit.kappa_g(s) - kappa).max() < 1e-8
    # an S-curve: one inflection, at the middle (by symmetry)
    crease = fit.flat_crease()
    np.testing.assert_allclose(crease.inflections(), [fit.length / 2], atol=1e-9)


def test_curvature_derivative_against_finite_differences():
    fit = fit_curve(bezier(np.linspace(0.0, 1.0, 200)), closed=False)
    s, h = np.linspace(0.2, fit.length - 0.2, 50), 1e-5
    fd = (fit.kappa_g(s + h) - fit.kappa_g(s - h)) / (2 * h)
    assert np.abs(fit.kappa_g_prime(s) - fd).max() < 1e-7


def test_rigid_motion_leaves_curvature_unchanged():
    t = 0.5 - 0.5 * np.cos(np.pi * np.arange(300) / 299)
    points = bezier(t)
    angle = 1.1
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = points @ rot.T + [40.0, -7.0]
    a, b = fit_curve(points, closed=False), fit_curve(moved, closed=False)
    s = np.linspace(0.0, a.length, 300)
    assert b.length == pytest.approx(a.length, abs=1e-11)
    assert np.abs(a.kappa_g(s) - b.kappa_g(s)).max() < 1e-8
    assert np.abs((a.theta(s) + angle) - b.theta(s)).max() < 1e-9
    np.testing.assert_allclose(a.position(s) @ rot.T + [40.0, -7.0], b.position(s), atol=1e-10)


def test_clockwise_closed_curve_is_reoriented():
    t = np.linspace(0.0, 2 * np.pi, 100, endpoint=False)
    fit = fit_curve(np.c_[np.cos(-t), np.sin(-t)], closed=True)
    assert fit.reoriented
    s = np.linspace(0.0, fit.length, 50)
    assert np.abs(fit.kappa_g(s) - 1.0).max() < 1e-11
    assert fit.total_turning == pytest.approx(2 * np.pi, abs=1e-12)
    np.testing.assert_allclose(fit.position(np.array([0.0]))[0], [1.0, 0.0], atol=1e-12)


def test_flat_crease_of_a_closed_fit_stays_closed():
    points, _, _ = ellipse(200)
    fit = fit_curve(points, closed=True)
    crease = fit.flat_crease()
    assert fit.closure_gap(crease) < 1e-12
    s = np.linspace(0.0, fit.length, 400)
    # the crease's series agree with the fit: position, tangent, curvature and its derivative
    np.testing.assert_allclose(crease.position(s), fit.position(s), atol=1e-12)
    np.testing.assert_allclose(crease.tangent(s), fit.tangent(s), atol=1e-12)
    assert np.abs(crease.kappa_g(s) - fit.kappa_g(s)).max() < 1e-10
    # (kappa_g' of a Chebyshev series loses digits at the ends of [0, L]: 2.4e-7 measured)
    assert np.abs(crease.kappa_g_prime(s) - fit.kappa_g_prime(s)).max() < 1e-6


def test_drawn_quarter_circle_has_the_energy_of_the_formula():
    """An SVG arc of radius 1 gives the planar energy of kappa_g = 1 on [0, pi/2]
    (closed form 4.62511, docs/geometry.md; the same check as tests/test_optimize.py)."""
    from foldopt.energy import EnergyModel

    _, fit = load_curve(DATA / "quarter_arc.svg")
    assert fit.length == pytest.approx(np.pi / 2, abs=1e-13)

    def const(v):
        return lambda s: np.full(np.shape(s), v)

    sheet = Sheet(fit.flat_crease(), const(0.9), const(0.0), const(0.9), const(0.0))
    assert sheet.sheet_table is not None  # the fast path of the solver is taken
    model = EnergyModel(sheet, degree=4, nodes=32, K=0.0, gamma0=1.0, crease_energy=False)
    gamma = np.zeros(5)
    gamma[0] = np.pi / 2
    assert model.evaluate(np.zeros(5), gamma).total == pytest.approx(4.62511, abs=5e-6)


# -- noisy samples -------------------------------------------------------------------------

def test_noisy_circle_is_smoothed_automatically():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 2 * np.pi, 400, endpoint=False)
    noise = 1e-3
    fit = fit_curve(np.c_[np.cos(t), np.sin(t)] + noise * rng.standard_normal((400, 2)),
                    closed=True)
    s = np.linspace(0.0, fit.length, 400)
    assert fit.smoothing > 0.0
    assert fit.residual_rms == pytest.approx(noise, rel=0.3)  # the fit passes at the noise
    assert abs(fit.length - 2 * np.pi) < 2e-3
    assert np.abs(fit.kappa_g(s) - 1.0).max() < 0.1
    assert fit.total_turning == pytest.approx(2 * np.pi, abs=1e-9)


def test_noisy_clothoid_curvature_inside_and_explicit_smoothing():
    rng = np.random.default_rng(3)
    points, kappa, length = clothoid(400)
    noisy = points + 1e-4 * rng.standard_normal(points.shape)
    fit = fit_curve(noisy, closed=False)
    s = np.linspace(0.1 * length, 0.9 * length, 200)  # away from the ends (see the docs)
    assert fit.smoothing > 0.0 and fit.residual_rms < 2e-4
    assert np.abs(fit.kappa_g(s) - kappa(s)).max() < 0.05
    # a longer smoothing, given: smoother still, the residual grows but stays small
    wide = fit_curve(noisy, closed=False, smoothing=0.6)
    assert wide.smoothing == pytest.approx(0.6)
    assert wide.residual_rms < 1e-3


# -- SVG and CSV ---------------------------------------------------------------------------

def test_svg_circle_of_radius_one():
    curve, fit = load_curve(SHAPES / "circle_r1.svg")
    assert curve.closed
    s = np.linspace(0.0, fit.length, 1000)
    assert fit.length == pytest.approx(2 * np.pi, abs=1e-8)
    assert np.abs(fit.kappa_g(s) - 1.0).max() < 1e-8
    assert np.abs(fit.kappa_g_prime(s)).max() < 1e-7


def test_svg_transforms_and_viewbox_are_applied():
    # circle of radius 0.5 scaled by 2, turned and moved; the viewBox makes 1 unit = 1 mm
    curve, fit = load_curve(DATA / "circle_transformed.svg", unit_scale=0.1)
    assert curve.user_unit_mm == pytest.approx(1.0)
    assert fit.length == pytest.approx(2 * np.pi * 0.1, abs=1e-10)
    assert np.abs(fit.kappa_g(np.linspace(0, fit.length, 100)) - 10.0).max() < 1e-6
    # y up: the centre (15 + cos 35, 15 + sin 35) in SVG coordinates comes out at y < 0
    centre = curve.points.mean(axis=0) / 0.1
    turn = np.radians(35)
    np.testing.assert_allclose(centre, [15 + np.cos(turn), -(15 + np.sin(turn))], atol=1e-9)


def test_svg_ellipse_shape():
    _, fit = load_curve(SHAPES / "ellipse.svg")
    s = np.linspace(0.0, fit.length, 2001)
    k = fit.kappa_g(s)
    # semi-axes 1.5 and 1: curvature from b / a^2 to a / b^2
    assert k.min() == pytest.approx(1.0 / 1.5 ** 2, abs=1e-9)
    assert k.max() == pytest.approx(1.5, abs=1e-7)
    assert fit.total_turning == pytest.approx(2 * np.pi, abs=1e-10)


def test_user_shapes_read_and_fit():
    _, s_curve = load_curve(SHAPES / "s_curve.svg")
    assert not s_curve.closed and s_curve.smoothing == 0.0
    sheet = Sheet(s_curve.flat_crease(), *(lambda s: np.full(np.shape(s), 0.4),
                                          lambda s: np.zeros(np.shape(s))) * 2)
    sheet.check()  # a sheet 0.4 wide on each side is legal
    assert len(sheet.crease.inflections()) == 1
    _, wave = load_curve(SHAPES / "wave_points.csv")
    assert not wave.closed and wave.residual_max < 1e-6  # the file's 6 decimals
    _, bean = load_curve(SHAPES / "bean_points.csv")
    k = bean.kappa_g(np.linspace(0.0, bean.length, 2001))
    assert bean.closed and k.min() < 0 < k.max()  # non-convex
    assert bean.total_turning == pytest.approx(2 * np.pi, abs=1e-9)


def test_csv_closed_by_a_repeated_point():
    curve = read_curve(DATA / "closed_circle.csv")
    assert curve.closed and len(curve.points) == 99


# -- refusals ------------------------------------------------------------------------------

@pytest.mark.parametrize("name, kwargs, message", [
    ("two_paths.svg", {}, r"3 curves and no element id; pick one with its id: first, second, box"),
    ("two_paths.svg", {"element": "zz"}, r"no element with id 'zz'; its curves are: first"),
    ("two_paths.svg", {"element": "layer"}, r"'layer' is a <group>, not a path"),
    ("no_path.svg", {}, r"no path, circle, .* in it"),
    ("two_pieces.svg", {}, r"2 separate pieces"),
    ("figure_eight.svg", {}, r"crosses itself at \(0, 0\), at arc length 0 and 6\.53"),
    ("loop.csv", {}, r"crosses itself at \(-0\.66\d+, 0\.22\d+\), at arc length 0\.70\d+ and"),
    ("open_arc.svg", {"closed": True}, r"declared closed but the curve is open: its ends are 2 "
                                       r"apart \(63\.66% of its length\)"),
    ("gap.csv", {"closed": True}, r"declared closed but the curve is open"),
    ("square.svg", {"closed": False}, r"the curve is closed but was declared open"),
    ("closed_circle.csv", {"closed": False}, r"the curve is closed but was declared open"),
    ("square.svg", {}, r"too rough to fit: resolving its curvature needs smoothing over"),
    ("nan.csv", {}, r"line 4 is not finite: '2,nan'"),
    ("few.csv", {}, r"5 points; at least 8 are needed"),
    ("missing.svg", {}, r"no such file"),
])
def test_refusals_name_the_file_and_what_to_do(name, kwargs, message):
    with pytest.raises(CurveError, match=message) as info:
        load_curve(DATA / name, **kwargs)
    text = str(info.value)
    assert text.startswith(str(DATA / name)) and "\n" not in text


def test_periodic_interpolation_of_a_symmetric_function_is_not_fooled_by_its_zero_modes():
    """``sum_k q^k sin(4 k s) = q sin 4s / (1 - 2 q cos 4s + q^2)``: only every fourth
    mode, all sines, so at 64 samples the trailing modes are zero and the Nyquist term
    sees no sine, while the modes beyond alias into the ones kept. The coefficients
    must be the closed form's, ``b_4k = q^k``."""
    q = 0.5

    def func(s):
        return (q * np.sin(4 * s) / (1 - 2 * q * np.cos(4 * s) + q * q))[:, None]

    coef = _periodic_interpolate(func, 2 * np.pi)[:, 0]
    modes = (coef.size - 1) // 2
    exact = np.zeros(2 * modes + 1)
    k = np.arange(1, modes // 4 + 1)
    exact[2 * 4 * k] = q**k  # b_m at index 2 m
    np.testing.assert_allclose(coef, exact, atol=1e-14)
    assert modes >= 4 * 45  # q^45 ~ 3e-14: the series was followed that far


def test_refusals_of_the_fit():
    t = np.linspace(0.0, 1.0, 50)
    with pytest.raises(CurveError, match="too short"):
        fit_curve(np.c_[t, t] * 1e-12, closed=False)
    with pytest.raises(CurveError, match="not finite"):
        fit_curve(np.c_[t, np.where(t > 0.5, np.inf, t)], closed=False)
    with pytest.raises(CurveError, match="too rough to fit"):  # a staircase
        fit_curve(np.array([(0, 0), (1, 0), (1, 1), (2, 1), (2, 2), (3, 2), (3, 3), (4, 3)]),
                  closed=False)
    square = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    dense = np.concatenate([a + np.linspace(0, 1, 50, endpoint=False)[:, None] * (b - a)
                            for a, b in zip(square, np.roll(square, -1, axis=0), strict=True)])
    with pytest.raises(CurveError, match=r"smoothing 0\.01 is too small .* use about"):
        fit_curve(dense, closed=True, smoothing=0.01)
    with pytest.raises(CurveError, match="too rough to fit without smoothing"):
        fit_curve(dense, closed=True, smoothing=0.0)
    rounded = fit_curve(dense, closed=True, smoothing=0.6)  # rounded corners, accepted
    # the corners are cut by about a tenth of the smoothing length
    assert 0.01 < rounded.residual_max < 0.1
    assert rounded.total_turning == pytest.approx(2 * np.pi)


def test_a_formula_spec_does_not_import_the_svg_library(tmp_path):
    code = (
        "import sys\n"
        "from foldopt.cli import main\n"
        f"sys.argv = ['foldopt', 'solve', {str(ROOT / 'configs/quarter_circle_uniform.yaml')!r},"
        f" '-o', {str(tmp_path / 'a.h5')!r}]\n"
        "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
        "import foldopt.curve_io\n"
        "print('svgelements' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False"
    assert (tmp_path / "a.h5").exists()


# -- the spec's crease.curve --------------------------------------------------------------


def _annulus(crease: dict) -> dict:
    return {"crease": crease, "sheet": {"width": 0.2},
            "material": {"K": 100, "gamma0": "pi/2"},
            "fold": {"mode": "natural", "lobes": 2},
            "basis": {"degree": 6, "nodes": 64}}


def test_svg_circle_folds_like_the_formula_circle():
    """``crease.curve: circle_r1.svg`` (closed) solves to the energy of ``kappa_g: 1`` on
    ``[0, 2 pi]`` (configs/annulus_circle.yaml) to 1e-6: the drawn route (SVG, fit,
    flat crease) adds nothing a user would see."""
    from foldopt.pipeline import run
    from foldopt.spec import parse_spec

    drawn = parse_spec(_annulus({"curve": {"file": "circle_r1.svg", "element": "crease"}}),
                       base_dir=SHAPES)
    assert drawn.crease.closed and drawn.crease.s1 == pytest.approx(2 * np.pi, abs=1e-12)
    formula = parse_spec(_annulus({"kappa_g": 1, "s": [0, "2*pi"], "closed": True}))
    e_drawn = run(drawn).energy.total
    e_formula = run(formula).energy.total
    assert e_drawn == pytest.approx(e_formula, rel=1e-6)


def test_drawn_crease_spec_round_trips_and_refuses():
    """The spec written back (a result's spec_yaml) reads again to the same crease; a
    curve beside kappa_g, a missing file, a bad unit are one-line errors."""
    from foldopt.spec import SpecError, parse_spec, spec_from_yaml

    spec = parse_spec({"crease": {"curve": {"file": "wave_points.csv", "unit": 2}},
                       "sheet": {"width": 0.2}, "material": {"K": 50, "gamma0": 1.0}},
                      base_dir=SHAPES)
    again = spec_from_yaml(spec.to_yaml())
    assert again.crease.s1 == pytest.approx(spec.crease.s1, rel=1e-14)
    s = np.linspace(0, spec.crease.s1, 7)
    assert np.allclose(again.crease.kappa_g(s), spec.crease.kappa_g(s), rtol=0, atol=1e-12)
    base = {"sheet": {"width": 0.2}, "material": {"K": 50, "gamma0": 1.0}}
    for crease, where in [({"curve": {"file": "wave_points.csv"}, "kappa_g": 1}, "kappa_g"),
                          ({"curve": {"file": "nowhere.csv"}}, "crease.curve"),
                          ({"curve": {"file": "wave_points.csv", "unit": -1}}, "unit")]:
        with pytest.raises(SpecError, match=where):
            parse_spec({**base, "crease": crease}, base_dir=SHAPES)
