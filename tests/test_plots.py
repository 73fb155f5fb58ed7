"""Figures (foldopt.plots) and the ``plot`` command."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET

import matplotlib.colors as mcolors
import matplotlib.image as mpimg
import numpy as np
import pytest
import typer
from conftest import make_quarter_circle_result
from typer.testing import CliRunner

from foldopt import cli_figures, plots
from foldopt.store import write_result

DPI = 60  # small figures keep the tests fast


def _assert_png_not_blank(path) -> None:
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    gray = img[..., :3].mean(axis=2)
    assert gray.var() > 1e-3, f"{path} looks blank"
    assert (gray < 0.5).mean() > 0.002, f"{path} has almost no ink"


def _axes_2d(fig):
    return [ax for ax in fig.axes if ax.name != "3d"]


def _check_labelled(fig) -> None:
    assert fig.get_suptitle() or any(ax.get_title() for ax in fig.axes)
    for ax in _axes_2d(fig):
        spec = ax.get_subplotspec()
        # Shared axes are labelled once: x on the bottom row, y on the first column.
        if spec.is_last_row() or not ax.get_shared_x_axes().get_siblings(ax)[1:]:
            assert ax.get_xlabel(), ax.get_title()
        if spec.is_first_col() or not ax.get_shared_y_axes().get_siblings(ax)[1:]:
            assert ax.get_ylabel(), ax.get_title()
        if len(ax.get_lines()) > 1:  # a legend on it, or one for the whole figure
            assert any(a.get_legend() for a in fig.axes) or fig.legends, ax.get_title()


@pytest.mark.parametrize("name", list(plots.SINGLE))
def test_single_figures(synthetic_quarter_circle, name):
    fig = plots.SINGLE[name](synthetic_quarter_circle)
    _check_labelled(fig)
    if name in ("fields", "regression", "deviation"):
        labels = [ax.get_xlabel() for ax in fig.axes]
        assert plots.S_LABEL in labels


def test_side_colours_everywhere(synthetic_quarter_circle):
    left = mcolors.to_rgba(plots.SIDE_COLORS["left"])
    right = mcolors.to_rgba(plots.SIDE_COLORS["right"])
    fig = plots.regression_figure(synthetic_quarter_circle)
    colours = {mcolors.to_rgba(line.get_color()) for ax in fig.axes for line in ax.get_lines()}
    assert left in colours and right in colours
    fig = plots.rulings_figure(synthetic_quarter_circle)
    ruling_colours = {
        tuple(c.get_colors()[0]) for ax in fig.axes for c in ax.collections if len(c.get_colors())
    }
    assert left in ruling_colours and right in ruling_colours


def test_fields_figure_draws_reference_lines(synthetic_quarter_circle):
    fig = plots.fields_figure(synthetic_quarter_circle)
    _, ax_gamma = fig.axes
    labels = [line.get_label() for line in ax_gamma.get_lines()]
    assert any("gamma_0" in lab for lab in labels)
    assert "planar-uniform start" in labels
    ys = {round(float(line.get_ydata()[0]), 6) for line in ax_gamma.get_lines()}
    assert {1.3, round(np.pi / 2, 6)} <= ys


def test_regression_handles_cylinders(synthetic_quarter_circle):
    r = synthetic_quarter_circle
    v0 = r.solution.right.v0.copy()
    v0[:50] = -np.inf
    v0[50:60] = np.inf
    v0[60:70] = 1e12
    right = dataclasses.replace(r.solution.right, v0=v0)
    r2 = dataclasses.replace(r, solution=dataclasses.replace(r.solution, right=right))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plots.regression_figure(r2)
        fig.canvas.draw()
    ax = fig.axes[2]  # result row, v0
    assert ax.get_yscale() == "symlog"
    lo, hi = ax.get_ylim()
    assert np.isfinite([lo, hi]).all() and hi < 1e5
    assert any("clipped" in t.get_text() for t in ax.texts)
    fig = plots.regression_compare_figure([r, r2])
    fig.canvas.draw()


def test_planar_deviation_closed_form(synthetic_quarter_circle):
    assert plots.planar_deviation(synthetic_quarter_circle.solution).max() < 1e-12
    # A helix leaves its best-fit plane.
    r = synthetic_quarter_circle
    xyz = r.solution.fields.crease_xyz.copy()
    xyz[:, 2] = 0.1 * r.solution.fields.s
    fields = dataclasses.replace(r.solution.fields, crease_xyz=xyz)
    cfg = dataclasses.replace(r.solution, fields=fields)
    assert plots.planar_deviation(cfg).max() > 1e-3


def test_plot_files_single(tmp_path, synthetic_quarter_circle_h5):
    out = tmp_path / "figs"
    written = plots.plot_files([synthetic_quarter_circle_h5], out_dir=out, dpi=DPI)
    names = sorted(p.name for p in written)
    assert names == sorted(f"quarter_{n}.png" for n in plots.FIGURES)
    for p in written:
        _assert_png_not_blank(p)


def test_plot_files_default_folder_and_overlay(tmp_path, synthetic_quarter_circle):
    a = write_result(synthetic_quarter_circle, tmp_path / "a.h5")
    b = write_result(
        make_quarter_circle_result(gamma=1.0, width_left=0.5, width_right=0.3, name="narrow"),
        tmp_path / "b.h5",
    )
    written = plots.plot_files([a, b], dpi=DPI, figures=plots.COMPARE_FIGURES)
    assert all(p.parent == tmp_path for p in written)
    names = {p.name for p in written}
    assert {f"compare_{n}.png" for n in plots.COMPARE_FIGURES} <= names
    assert {f"b_{n}.png" for n in plots.COMPARE_FIGURES} <= names
    assert len(written) == 3 * len(plots.COMPARE_FIGURES)
    for p in written:
        _assert_png_not_blank(p)
    fig = plots.fields_figure([synthetic_quarter_circle, synthetic_quarter_circle])
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert labels.count(synthetic_quarter_circle.name) == 2


def test_plot_formats(tmp_path, synthetic_quarter_circle_h5):
    some = ("fields", "folded")
    written = plots.plot_files(
        [synthetic_quarter_circle_h5], out_dir=tmp_path, fmt="svg", figures=some
    )
    assert [p.name for p in written] == ["quarter_fields.svg", "quarter_folded.svg"]
    for p in written:
        ET.parse(p)
    pdf = plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path, fmt="pdf", figures=some)
    assert all(p.read_bytes().startswith(b"%PDF") for p in pdf)
    with pytest.raises(ValueError, match="format"):
        plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path, fmt="bmp")
    with pytest.raises(ValueError, match="unknown figure"):
        plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path, figures=["nope"])


def test_plot_real_result(tmp_path, real_small_result_h5):
    written = plots.plot_files([real_small_result_h5], out_dir=tmp_path, dpi=DPI)
    assert len(written) == len(plots.FIGURES)
    for p in written:
        _assert_png_not_blank(p)


def test_figures_stay_off_the_solve_path():
    code = (
        "import sys, foldopt.cli_figures, foldopt.export, foldopt.store;"
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


# ---------------------------------------------------------------------------
# The plot command
# ---------------------------------------------------------------------------


@pytest.fixture()
def plot_app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    cli_figures.register(app)
    return app


def test_plot_command(tmp_path, plot_app, synthetic_quarter_circle_h5):
    res = CliRunner().invoke(
        plot_app, ["plot", str(synthetic_quarter_circle_h5), "--out", str(tmp_path), "--dpi", "40"]
    )
    assert res.exit_code == 0, res.output
    lines = res.stdout.split()
    assert [p.rsplit("/", 1)[-1] for p in lines] == [f"quarter_{n}.png" for n in plots.FIGURES]
    for line in lines:
        _assert_png_not_blank(line)


def test_plot_command_overlay(
    tmp_path, plot_app, synthetic_quarter_circle_h5, synthetic_quarter_circle_narrow_h5
):
    res = CliRunner().invoke(
        plot_app,
        ["plot", str(synthetic_quarter_circle_h5), str(synthetic_quarter_circle_narrow_h5),
         "--out", str(tmp_path), "--dpi", "40", "--figure", "deviation"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    names = [p.rsplit("/", 1)[-1] for p in res.stdout.split()]
    assert names == ["quarter_deviation.png", "narrow_deviation.png", "compare_deviation.png"]


def test_plot_command_errors(tmp_path, plot_app):
    runner = CliRunner()
    res = runner.invoke(plot_app, ["plot", str(tmp_path / "missing.h5")])
    assert res.exit_code == 2
    assert "no such file" in res.stderr
    assert "Traceback" not in res.output
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    res = runner.invoke(plot_app, ["plot", str(junk)])
    assert res.exit_code == 2 and "not an HDF5 file" in res.stderr
    assert res.stderr.count("\n") == 1
    res = runner.invoke(plot_app, ["plot", str(junk), "--format", "bmp"])
    assert res.exit_code == 2 and "--format" in res.stderr
