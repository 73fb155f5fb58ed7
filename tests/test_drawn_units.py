"""A drawn crease in a spec with real units and a material (``docs/drawn-creases.md``).

The drawing is read in its own units, scaled by ``crease.curve.unit`` into the spec's,
and fitted again over the length scale ``L`` into the model's
(:func:`foldopt.spec._drawn_over`). Checked against the same crease written as an
expression (a circular arc: ``kappa_g = 1 / R``) with the same units and material,
and against the nondimensional drawn spec.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from foldopt.pipeline import run
from foldopt.result import in_physical_units
from foldopt.spec import load_spec

R = 50.0  # mm, the arc's radius
ARC = math.pi / 2  # a quarter circle: 78.54 mm of crease
COMMON = {"sheet": {"width": 10}, "fold": {"mode": "natural"},
          "basis": {"degree": 6, "nodes": 32}, "solver": {"grid_points": 41}}
MATERIAL = {"name": "polypropylene-0.25mm", "gamma0": "90 deg"}


def _write(path, data) -> str:
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def arcs(tmp_path_factory):
    """The arc drawn in centimetres (points on the circle, counterclockwise) with
    ``unit: 10`` into a millimetre spec, and the same arc as an expression."""
    tmp = tmp_path_factory.mktemp("arc")
    t = np.linspace(0.0, ARC, 200)
    points = np.column_stack([R * np.cos(t), R * np.sin(t)]) / 10.0  # cm
    np.savetxt(tmp / "arc.csv", points, delimiter=",", header="x,y", comments="")
    drawn = _write(tmp / "drawn.yaml", {
        "units": {"length": "mm"}, "crease": {"curve": {"file": "arc.csv", "unit": 10}},
        "material": MATERIAL, **COMMON})
    formula = _write(tmp / "formula.yaml", {
        "units": {"length": "mm"}, "crease": {"kappa_g": f"1/{R}", "s": [0, R * ARC]},
        "material": MATERIAL, **COMMON})
    nondimensional = _write(tmp / "nd.yaml", {
        "crease": {"curve": {"file": "arc.csv", "unit": 10 / (R * ARC)}},
        "material": {"K": 1.0, "gamma0": "pi/2"}, **COMMON})
    return load_spec(drawn), load_spec(formula), load_spec(nondimensional), tmp


def test_the_drawn_arc_is_in_model_units_over_the_crease_length(arcs):
    drawn, formula, nondimensional, _ = arcs
    L = drawn.units.system.length_scale
    assert L == pytest.approx(R * ARC, rel=1e-9)  # the default scale: the crease length
    assert drawn.units.system.length_scale == pytest.approx(formula.units.system.length_scale,
                                                            rel=1e-9)
    assert drawn.material.K == pytest.approx(formula.material.K, rel=1e-9)
    c = drawn.crease
    assert (c.s0, c.s1) == (0.0, pytest.approx(1.0, rel=1e-9))
    s = np.linspace(0.0, c.s1, 9)
    np.testing.assert_allclose(c.kappa_g(s), L / R, rtol=1e-7)  # L kappa_g(L s)
    # the same curve as the nondimensional spec drawn at 1 / L of a file unit
    nd = nondimensional.crease
    np.testing.assert_allclose(c.kappa_g(s), nd.kappa_g(s), rtol=1e-9)
    np.testing.assert_allclose(c.curve.points, nd.curve.points, rtol=1e-12, atol=1e-15)
    # the spec written back keeps the drawing's file and its unit, in the spec's units
    written = yaml.safe_load(drawn.to_yaml())
    assert written["units"] == {"length": "mm"}
    assert written["crease"]["curve"]["unit"] == 10


def test_a_drawn_arc_with_a_material_folds_as_its_formula(arcs):
    drawn, formula, _, _ = arcs
    a, b = run(drawn), run(formula)
    assert a.converged and b.converged
    ea, eb = (in_physical_units(r).energy.total for r in (a, b))
    assert ea == pytest.approx(eb, rel=1e-6)
    np.testing.assert_allclose(a.solution.fields.gamma, b.solution.fields.gamma, atol=1e-6)
    pa = in_physical_units(a)
    assert pa.curve.points.max() == pytest.approx(R, rel=1e-12)  # back in millimetres
    assert pa.curve.fit["length"] == pytest.approx(R * ARC, rel=1e-9)
    assert a.curve.fit["length"] == pytest.approx(1.0, rel=1e-9)  # the file: model units


def test_the_summary_gives_the_fit_in_the_spec_unit(arcs):
    from typer.testing import CliRunner

    from foldopt.cli import app

    tmp = arcs[3]
    out = CliRunner().invoke(app, ["solve", str(tmp / "drawn.yaml"), "-o", str(tmp / "d.h5")])
    assert out.exit_code == 0, out.output
    line = next(x for x in out.stdout.splitlines() if x.startswith("drawn crease:"))
    assert " mm / max " in line and line.count(" mm") >= 2
    assert "crease s in [0, 78.5398] mm" in out.stdout


def test_noisy_points_with_a_smoothing_length_fit_as_in_the_model_s_units(tmp_path):
    """Noisy points and a smoothing length in millimetres: the fit in the model's units
    is the nondimensional spec's with the points and the smoothing over L (kappa_g, and
    the residuals, which the summary prints back in millimetres)."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, ARC, 120)
    points = np.column_stack([R * np.cos(t), R * np.sin(t)]) + rng.normal(0, 0.05, (120, 2))
    np.savetxt(tmp_path / "noisy.csv", points, delimiter=",", header="x,y", comments="")
    drawn = load_spec(_write(tmp_path / "mm.yaml", {
        "units": {"length": "mm"},
        "crease": {"curve": {"file": "noisy.csv", "smoothing": 25}},
        "material": MATERIAL, **COMMON}))
    L = drawn.units.system.length_scale
    nd = load_spec(_write(tmp_path / "nd.yaml", {
        "crease": {"curve": {"file": "noisy.csv", "unit": 1 / L, "smoothing": 25 / L}},
        "material": {"K": 1.0, "gamma0": "pi/2"}, **COMMON}))
    s = np.linspace(0.0, drawn.crease.s1, 9)
    # the same fit, but for round-off steering it (the points times 1 / L, or over L)
    np.testing.assert_allclose(drawn.crease.kappa_g(s), nd.crease.kappa_g(s), rtol=1e-6)
    a, b = drawn.crease.curve.fitted.summary(), nd.crease.curve.fitted.summary()
    for key in ("length", "smoothing", "residual_rms", "residual_max"):
        assert a[key] == pytest.approx(b[key], rel=1e-6), key
    assert a["residual_rms"] * L == pytest.approx(0.05, rel=0.5)  # about the noise, in mm
    result = in_physical_units(run(drawn))
    for key in ("length", "smoothing", "residual_rms", "residual_max"):
        assert result.curve.fit[key] == pytest.approx(a[key] * L, rel=1e-12), key
