"""A drawn crease's result file (format 1.6, ``/curve``) and what reads it: info, the
figures and the SVG pattern overlay the drawn points, all without the curve's file.

The points recorded are checked against the file read again independently
(:func:`foldopt.curve_io.read_curve`), the fit's numbers against a fresh fit.
"""

from __future__ import annotations

import json
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from matplotlib.lines import Line2D
from typer.testing import CliRunner

from foldopt import export, h5format, plots
from foldopt.cli import app
from foldopt.curve_io import load_curve, read_curve
from foldopt.spec import SpecError, apply_overrides, load_spec
from foldopt.store import read_result, write_result

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SVG = "{http://www.w3.org/2000/svg}"
runner = CliRunner()


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """The shipped S-curve spec and its SVG copied to a folder of their own, solved."""
    from foldopt.pipeline import run

    folder = tmp_path_factory.mktemp("drawn")
    shutil.copy(CONFIGS / "drawn_s_curve.yaml", folder)
    (folder / "shapes").mkdir()
    shutil.copy(CONFIGS / "shapes" / "s_curve.svg", folder / "shapes")
    result = run(load_spec(folder / "drawn_s_curve.yaml"))
    path = write_result(result, folder / "drawn_s_curve.h5")
    return folder, result, path


def test_the_result_records_the_curve_its_fit_and_its_points(drawn):
    folder, result, path = drawn
    svg = folder / "shapes" / "s_curve.svg"
    points = read_curve(svg, element="crease").points
    _, fitted = load_curve(svg, element="crease")
    with h5py.File(path, "r") as f:
        assert (int(f.attrs["format_version"]), int(f.attrs["format_version_minor"])) \
            == h5format.RESULT.version == (2, 2)
        a = f["curve"].attrs
        assert Path(a["file"]) == svg.resolve()
        assert a["element"] == "crease" and a["unit"] == 1.0 and np.isnan(a["smoothing"])
        assert "s_curve.svg#crease" in a["source"]
        for key, value in fitted.summary().items():
            assert a[f"fit_{key}"] == pytest.approx(value), key
        np.testing.assert_array_equal(f["curve/points"][()], points)
    back = read_result(path).curve
    assert back is not None and back.name == "s_curve.svg"
    assert back.fit == pytest.approx(result.curve.fit)
    np.testing.assert_array_equal(back.points, points)
    # the drawn points lie on the flat crease (the fit's residual is ~1e-14 here)
    crease = read_result(path).solution.fields.crease_xy
    gap = np.min(np.linalg.norm(points[:, None] - crease[None], axis=2), axis=1)
    spacing = np.max(np.linalg.norm(np.diff(crease, axis=0), axis=1))
    assert gap.max() < spacing
    summary = result.summary("x")["curve"]
    assert summary["element"] == "crease" and summary["smoothing"] is None
    assert summary["fit"]["n_points"] == len(points)
    json.dumps(summary)  # plain JSON


def test_a_drawn_result_reads_plots_and_exports_without_its_file(drawn, tmp_path):
    """Moved away from the curve's file (or the file gone), every reader still works
    and the overlays come from the points in the result."""
    folder, result, path = drawn
    moved = shutil.copy(path, tmp_path / "moved.h5")
    gone = folder / "shapes" / "s_curve.svg"
    kept = tmp_path / "kept.svg"
    shutil.move(gone, kept)
    try:
        res = runner.invoke(app, ["info", str(moved)])
        assert res.exit_code == 0, res.output
        assert "open crease" in res.output and "drawn crease: " in res.output
        assert re.search(r"residual rms [0-9.e+-]+ / max", res.output)
        res = runner.invoke(app, ["plot", str(moved), "-o", str(tmp_path / "figs"),
                                  "--figure", "rulings"])
        assert res.exit_code == 0, res.output
        svg, fold, obj = (tmp_path / n for n in ("p.svg", "p.fold", "p.obj"))
        res = runner.invoke(app, ["export", str(moved), "--pattern", str(svg),
                                  "--fold", str(fold), "--mesh", str(obj)])
        assert res.exit_code == 0, res.output
        res = runner.invoke(app, ["report", str(moved), "-o", str(tmp_path / "p.html")])
        assert res.exit_code == 0, res.output
    finally:
        shutil.move(kept, gone)
    layers = {g.get("id"): g for g in ET.parse(svg).getroot().findall(f"{SVG}g")}
    assert list(layers)[-1] == "drawn-curve"  # drawn last: over the crease
    d = layers["drawn-curve"].find(f"{SVG}path").get("d")
    nums = np.array([float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", d)]).reshape(-1, 2)
    assert len(nums) == len(result.curve.points)
    assert not d.rstrip().endswith("Z")  # an open curve
    # 10 mm per model unit, y flipped: the drawn curve's extent at that scale
    np.testing.assert_allclose(np.ptp(nums, axis=0), 10 * np.ptp(result.curve.points, axis=0),
                               atol=2e-3)


def test_the_flat_pattern_figure_draws_the_drawn_points(drawn):
    _, result, _ = drawn
    fig = plots.rulings_figure(result)
    ax = fig.axes[1]  # the result's panel
    lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == len(result.curve.points)]
    assert lines, "no line through the drawn points"
    np.testing.assert_array_equal(np.column_stack(lines[0].get_data()), result.curve.points)
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert any(lab.startswith("drawn: s_curve.svg") for lab in labels)
    # the start panel has no overlay (it is the reference fold of the same crease)
    assert not any(len(ln.get_xdata()) == len(result.curve.points)
                   for ln in fig.axes[0].get_lines())
    assert all(isinstance(h, Line2D) or h.get_label().startswith("planar")
               for h in ax.get_legend().legend_handles)


def test_a_format_1_5_file_without_a_curve_still_reads(drawn, tmp_path):
    _, _, path = drawn
    old = shutil.copy(path, tmp_path / "old.h5")
    with h5py.File(old, "a") as f:
        del f["curve"]
        f.attrs["format_version_minor"] = 5
    back = read_result(old)
    assert back.curve is None and "curve" not in back.summary()
    res = runner.invoke(app, ["info", str(old)])
    assert res.exit_code == 0 and "drawn crease" not in res.output
    svg = export.write_pattern_svg(back, tmp_path / "old.svg")
    assert "drawn-curve" not in {g.get("id") for g in ET.parse(svg).getroot()}


def test_set_reaches_the_keys_of_crease_curve():
    spec = {"crease": {"curve": {"file": "a.svg", "element": "crease"}}}
    out = apply_overrides(spec, ["crease.curve.file=b.csv", "crease.curve.smoothing=0.1"])
    assert out["crease"]["curve"] == {"file": "b.csv", "element": "crease", "smoothing": 0.1}
    assert spec["crease"]["curve"]["file"] == "a.svg"  # not modified
    assert apply_overrides({}, ["crease.curve.file=c.svg"])["crease"] == {
        "curve": {"file": "c.svg"}}
    with pytest.raises(SpecError, match="did you mean 'file'"):
        apply_overrides(spec, ["crease.curve.fiel=x"])
    with pytest.raises(SpecError, match=r"crease\.curve: must be a mapping"):
        apply_overrides({"crease": {"curve": "a.svg"}}, ["crease.curve.file=b.svg"])
    with pytest.raises(SpecError, match="is a value, not a section"):
        apply_overrides(spec, ["crease.closed.x=1"])


@pytest.mark.parametrize(("config", "override", "message"), [
    ("drawn_s_curve", "crease.curve.file=shapes/nope.svg", "shapes/nope.svg: no such file"),
    ("drawn_s_curve", "crease.closed=true", "declared closed but the curve is open"),
    ("drawn_s_curve", "crease.closed=maybe", "crease.closed: must be true or false"),
    ("cosine_crease", "crease.curve.file=shapes/s_curve.svg", "set the others to null"),
])
def test_set_on_a_crease_curve_refuses_clearly(tmp_path, config, override, message):
    out = tmp_path / "x.h5"
    res = runner.invoke(app, ["solve", str(CONFIGS / f"{config}.yaml"), "--set", override,
                              "-q", "-o", str(out)])
    assert res.exit_code == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_set_crease_curve_file_solves_the_other_curve(tmp_path):
    """--set crease.curve.file swaps the drawing (relative to the spec, as in the file):
    the wave's points instead of the S path, with its own fit recorded."""
    spec = load_spec(CONFIGS / "drawn_s_curve.yaml",
                     ["crease.curve.file=shapes/wave_points.csv", "crease.curve.element=null"])
    assert spec.crease.curve.file == str((CONFIGS / "shapes" / "wave_points.csv").resolve())
    assert len(spec.crease.curve.points) == len(read_curve(
        CONFIGS / "shapes" / "wave_points.csv").points)
