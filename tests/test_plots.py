"""Figures (foldopt.plots) and the ``plot`` command."""

from __future__ import annotations

import dataclasses
import itertools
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
from matplotlib.collections import LineCollection
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from typer.testing import CliRunner

from foldopt import cli_figures, figure_files, plots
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
    """The planar-uniform start and gamma0: one line where the start is at gamma0 (two
    lines on top of another were one line of two dash patterns), two where not."""
    import dataclasses

    fig = plots.fields_figure(synthetic_quarter_circle)
    _, ax_gamma = fig.axes
    labels = [line.get_label() for line in ax_gamma.get_lines()]
    assert labels == ["result", r"planar-uniform start, at $\gamma_0$ (preset)"]
    ys = {round(float(line.get_ydata()[0]), 6) for line in ax_gamma.get_lines()}
    assert {1.3, round(np.pi / 2, 6)} <= ys
    other = dataclasses.replace(synthetic_quarter_circle, gamma0=1.0)
    _, ax_gamma = plots.fields_figure(other).axes
    lines = {line.get_label(): line for line in ax_gamma.get_lines()}
    assert set(lines) == {"result", "planar-uniform start", r"$\gamma_0$ (preset)"}
    assert float(lines[r"$\gamma_0$ (preset)"].get_ydata()[0]) == 1.0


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


@pytest.mark.parametrize("name", list(plots.SINGLE))
def test_png_saved_in_one_pass_has_matplotlibs_pixels(synthetic_quarter_circle, name):
    """figure_files.save_figure (the layout engine run alone, one drawing, RGB) gives the pixels
    of matplotlib's own savefig (layout by a drawing without output, then the drawing),
    and its resolution and metadata."""
    import io

    from PIL import Image

    theirs, mine = io.BytesIO(), io.BytesIO()
    plots.SINGLE[name](synthetic_quarter_circle).savefig(theirs, format="png", dpi=DPI)
    figure_files.save_figure(plots.SINGLE[name](synthetic_quarter_circle), mine, "png", DPI)
    a, b = Image.open(theirs), Image.open(mine)
    assert b.mode == "RGB" and a.info == b.info
    pa, pb = np.asarray(a), np.asarray(b.convert("RGBA"))
    assert pa.shape == pb.shape
    assert np.array_equal(pa, pb)


def test_polygon_limits_as_add_patch():
    """The rulings figure's polygons take add_patch's data limits from their vertices."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    rng = np.random.default_rng(3)
    xy = np.cumsum(rng.normal(size=(300, 2)), axis=0)
    ax_a, ax_b = Figure().subplots(1, 2)
    ax_a.add_patch(Polygon(xy, closed=True))
    plots._add_polygon(ax_b, xy)
    assert np.array_equal(ax_a.dataLim.get_points(), ax_b.dataLim.get_points())
    ax_a.autoscale_view()
    ax_b.autoscale_view()
    assert ax_a.get_xlim() == ax_b.get_xlim() and ax_a.get_ylim() == ax_b.get_ylim()


def test_figures_drawn_side_by_side_are_the_same_files(tmp_path, synthetic_quarter_circle_h5,
                                                      monkeypatch):
    """Two processes draw the same bytes as one, returned in the same order; a figure
    that fails in a worker process fails the call."""
    if figure_files.plot_jobs(6) < 2:
        pytest.skip("one core, or no fork: figures are drawn in this process")
    one = plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path / "one", dpi=DPI,
                           processes=1)
    two = plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path / "two", dpi=DPI,
                           processes=2)
    assert [p.name for p in two] == [p.name for p in one]
    for a, b in zip(one, two, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name

    def broken(result):
        raise RuntimeError("this figure cannot be drawn")

    monkeypatch.setitem(plots.SINGLE, "deviation", broken)
    with pytest.raises(figure_files.FigureError,
                       match=r"quarter_deviation\.png: .*cannot be drawn"):
        plots.plot_files([synthetic_quarter_circle_h5], out_dir=tmp_path / "bad", dpi=DPI,
                         processes=2)
    # the command: one line naming the figure, exit 2, and no figure at all
    from foldopt.cli import app

    for jobs in ("1", "2"):
        out = tmp_path / f"cli{jobs}"
        res = CliRunner().invoke(app, ["plot", str(synthetic_quarter_circle_h5),
                                       "--out", str(out), "--jobs", jobs])
        assert res.exit_code == 2, res.output
        assert "could not draw quarter_deviation.png" in res.output
        assert not out.exists() or not list(out.iterdir())


def test_plot_files_default_folder_and_overlay(tmp_path, synthetic_quarter_circle):
    a = write_result(synthetic_quarter_circle, tmp_path / "a.h5")
    b = write_result(
        make_quarter_circle_result(gamma=1.0, width_left=0.5, width_right=0.3, name="narrow"),
        tmp_path / "b.h5",
    )
    written = plots.plot_files([a, b], dpi=DPI)
    assert all(p.parent == tmp_path for p in written)
    # only the overlays, named after the inputs
    assert [p.name for p in written] == [f"compare_a_vs_b_{n}.png"
                                         for n in plots.COMPARE_FIGURES]
    for p in written:
        _assert_png_not_blank(p)
    written = plots.plot_files([a, b], dpi=DPI, figures=["deviation"], each=True)
    assert [p.name for p in written] == ["a_deviation.png", "b_deviation.png",
                                         "compare_a_vs_b_deviation.png"]
    # a figure that has no overlay, asked for by name: each run's own
    written = plots.plot_files([a, b], dpi=DPI, figures=["rulings"])
    assert [p.name for p in written] == ["a_rulings.png", "b_rulings.png"]
    fig = plots.fields_figure([synthetic_quarter_circle, synthetic_quarter_circle])
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    name = synthetic_quarter_circle.name
    assert f"{name} (1)" in labels and f"{name} (2)" in labels  # the same run twice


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
    assert names == ["compare_quarter_vs_narrow_deviation.png"]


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


# ---------------------------------------------------------------------------
# Issue 16 item 4: overlays that tell runs apart (the README's loop, real solves)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def k_runs(tmp_path_factory):
    """The README's loop on a cheap spec: ``solve --set material.K=$K -o runs/K$K.h5``."""
    import yaml
    from conftest import cheap_spec

    from foldopt.cli import app

    folder = tmp_path_factory.mktemp("loop")
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump(cheap_spec("natural")))
    runs = folder / "runs"
    for K in (10, 50, 100):
        res = CliRunner().invoke(app, ["solve", str(spec), "--set", f"material.K={K}",
                                       "-o", str(runs / f"K{K}.h5"), "-q"])
        assert res.exit_code == 0, res.output
    return runs


def _legend_texts(fig) -> set[str]:
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
    return {t.get_text() for legend in legends for t in legend.get_texts()}


def test_overlay_labels_say_what_differs(k_runs):
    from foldopt.store import read_result

    runs = [read_result(k_runs / f"K{K}.h5") for K in (10, 100)]
    assert plots.run_labels(runs) == ["K=10", "K=100"]
    for make in (plots.fields_figure, plots.regression_compare_figure,
                 plots.deviation_figure):
        fig = make(runs)
        texts = _legend_texts(fig)
        assert any(t.startswith("K=10") for t in texts), (make.__name__, texts)
        assert any(t.startswith("K=100") for t in texts), (make.__name__, texts)
        assert "material.K" in fig.get_suptitle()
    # the same spec twice: the file names tell them apart
    assert plots.run_labels([runs[0], runs[0]], ["a", "b"]) == ["a", "b"]


def test_readme_loop_overlays_do_not_overwrite(k_runs, tmp_path):
    from foldopt.cli import app

    runner = CliRunner()
    first = runner.invoke(app, ["plot", str(k_runs / "K10.h5"), str(k_runs / "K100.h5"),
                                "--dpi", "40"])
    assert first.exit_code == 0, first.output
    second = runner.invoke(app, ["plot", str(k_runs / "K10.h5"), str(k_runs / "K50.h5"),
                                 "--dpi", "40"])
    assert second.exit_code == 0, second.output
    a, b = first.stdout.split(), second.stdout.split()
    assert len(a) == len(b) == len(plots.COMPARE_FIGURES)  # only the comparisons
    assert not set(a) & set(b)  # the second overlay did not overwrite the first
    assert all("K10_vs_K100" in p for p in a) and all("K10_vs_K50" in p for p in b)
    for p in a + b:
        _assert_png_not_blank(p)


# ---------------------------------------------------------------------------
# Issue 16 items 2 and 9: a flat sheet draws no rulings; a readable 3-D view
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def flat_real():
    """A real solve that relaxes flat (a soft crease, K = 1)."""
    from conftest import cheap_spec

    from foldopt.pipeline import run
    from foldopt.spec import parse_spec

    data = cheap_spec("natural")
    data["material"]["K"] = 1
    result = run(parse_spec(data))
    assert result.status == "flat"
    return result


def test_flat_sheet_draws_no_rulings(flat_real):
    fig = plots.rulings_figure(flat_real)
    ax_base, ax_sol = fig.axes[:2]
    segments = [len(c.get_segments()) for c in ax_sol.collections
                if isinstance(c, LineCollection)]
    assert segments and not any(segments)  # the result: no ruling lines
    assert any(len(c.get_segments()) for c in ax_base.collections
               if isinstance(c, LineCollection))  # its folded start has them
    assert any("no rulings" in t.get_text() for t in ax_sol.texts)
    fig = plots.regression_figure(flat_real)
    assert any("flat" in t.get_text() for ax in fig.axes for t in ax.texts)
    result_v0 = fig.axes[2]
    assert all(np.isnan(np.asarray(line.get_ydata(), float)).all()
               for line in result_v0.get_lines()[:4])
    fig = plots.summary_figure(flat_real)
    assert "FLAT" in fig.get_suptitle()
    fig = plots.folded_figure(flat_real)
    ax = fig.axes[0]
    assert not any(isinstance(c, LineCollection) and len(c.get_segments()) > 2
                   for c in ax.collections if not isinstance(c, Poly3DCollection))


def _tick_boxes(fig, axis):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    return [t.get_window_extent(renderer) for t in axis.get_ticklabels()
            if t.get_visible() and t.get_text()]


@pytest.mark.parametrize("width", [0.8, 0.05])
def test_3d_view_is_readable(width, real_small_result):
    """The crease over the surfaces, an oblique view, equal scales, ticks apart."""
    results = [make_quarter_circle_result(width_left=width, width_right=width)]
    if width == 0.8:
        results.append(real_small_result)
    for r in results:
        fig = plots.folded_figure(r)
        ax = fig.axes[0]
        assert ax.computed_zorder is False
        crease = [line for line in ax.get_lines() if line.get_label() == "crease"]
        surfaces = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
        assert crease and surfaces
        assert crease[0].get_zorder() > max(c.get_zorder() for c in surfaces)
        assert 15 <= ax.elev <= 62  # oblique, not top-down
        limits = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
        spans = limits[:, 1] - limits[:, 0]
        aspect = np.asarray(ax.get_box_aspect(), float)
        np.testing.assert_allclose(aspect / aspect.max(), spans / spans.max(), rtol=1e-6)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            boxes = _tick_boxes(fig, axis)
            for a, b in itertools.pairwise(boxes):
                assert not a.overlaps(b), (width, r.name, [t.get_text()
                                                           for t in axis.get_ticklabels()])


def test_3d_view_shows_the_crease(real_small_result, monkeypatch):
    """The view chosen shows the whole crease: no surface hides it (checked on the
    rendered picture, with the crease drawn in a colour of its own: the pixels where
    it projects are that colour)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from mpl_toolkits.mplot3d import proj3d

    monkeypatch.setattr(plots, "CREASE_COLOR", "#ff0000")
    fig = plots.folded_figure(real_small_result)
    ax = fig.axes[0]
    ax.get_legend().remove()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3] / 255.0
    xyz = real_small_result.solution.fields.crease_xyz
    x, y, _ = proj3d.proj_transform(*xyz[10:-10:10].T, ax.get_proj())
    pix = ax.transData.transform(np.column_stack([x, y]))
    height = img.shape[0]
    shown = []
    for px, py in pix:
        patch = img[round(height - py) - 1: round(height - py) + 2,
                    round(px) - 1: round(px) + 2].reshape(-1, 3)
        shown.append(bool(np.any((patch[:, 0] > 0.8) & (patch[:, 1] < 0.25)
                                 & (patch[:, 2] < 0.25))))
    assert np.mean(shown) > 0.9, shown


def _in_mm(result, scale: float = 50.0):
    """``result`` read at real size: one model length is ``scale`` mm."""
    from foldopt.result import in_physical_units
    from foldopt.units import UnitSystem

    system = UnitSystem("mm", scale, 2e-4, 4e9, 0.3, 0.1, float(result.gamma0))
    return in_physical_units(dataclasses.replace(result, units=system))


def _tick_counts(fig) -> list[int]:
    ax = next(a for a in fig.axes if a.name == "3d")
    return [len(_tick_boxes(fig, axis)) for axis in (ax.xaxis, ax.yaxis, ax.zaxis)]


@pytest.mark.parametrize("scale", [None, 50.0, 0.02])
def test_3d_ticks_few_at_any_size(scale, real_small_result, small_pleat_h5):
    """The folded figures of one crease and of several keep a few tick labels on every
    3-D axis, the vertical one at least three, whatever the length unit (before, a
    result in mm had hundreds: the tick spacing was taken from the box's sides after
    matplotlib had normalised them in place). Labels do not overlap."""
    from foldopt.plots_pattern import pattern_folded_figure
    from foldopt.store import read_result

    pleat = read_result(small_pleat_h5)
    cases = [(plots.folded_figure, real_small_result), (pattern_folded_figure, pleat)]
    for draw, result in cases:
        r = result if scale is None else _in_mm(result, scale)
        fig = draw(r)
        counts = _tick_counts(fig)
        assert all(2 <= n <= 9 for n in counts[:2]), (draw.__name__, scale, counts)
        assert 3 <= counts[2] <= 9, (draw.__name__, scale, counts)
        ax = next(a for a in fig.axes if a.name == "3d")
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            boxes = _tick_boxes(fig, axis)
            assert not any(a.overlaps(b) for a, b in itertools.pairwise(boxes)), (
                draw.__name__, scale, [t.get_text() for t in axis.get_ticklabels()])


def test_pattern_folded_legend_names_the_strips(small_pleat_h5):
    from foldopt.plots_pattern import pattern_folded_figure
    from foldopt.store import read_result

    fig = pattern_folded_figure(read_result(small_pleat_h5))
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts[:2] == ["mountain", "valley"]
    assert "strip 1" in texts and "strip 2" in texts


def _sweep_data():
    """A 3 x 2 sweep over material.K and creases.count, made up (only the figures read it)."""
    from foldopt.sweep import SweepData

    shape = (3, 2)
    reduction = np.array([[0.25, 0.30], [0.20, 0.22], [0.10, 0.12]])
    arrays = {"energy/total": np.ones(shape), "baseline/energy/total": 1.2 * np.ones(shape),
              "reduction": reduction, "gamma_range": 0.1 * np.ones(shape),
              "status": np.zeros(shape, int)}
    axes = (("material.K", np.array([5.0, 20.0, 50.0]), ("5", "20", "50")),
            ("creases.count", np.array([2.0, 3.0]), ("2", "3")))
    return SweepData("pleat", False, axes, arrays, None, None, None)


def test_sweep_figures_integer_axis_and_reduction_in_percent():
    """An integer axis (creases.count) has integer ticks only (before: 2.0, 2.2, ...,
    3.0); the reduction is drawn in per cent, as its title says (before: a fraction)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from foldopt.plots_sweep import axis_figure, heatmap_figure

    data = _sweep_data()
    fig = axis_figure(data, 1)
    FigureCanvasAgg(fig).draw()
    for ax in fig.axes:
        assert [t.get_text() for t in ax.get_xticklabels()] == ["2", "3"]
    red = fig.axes[1]
    assert "%" in red.get_title()
    ys = np.concatenate([ln.get_ydata() for ln in red.get_lines()])
    np.testing.assert_allclose(np.sort(ys), np.sort(100 * data.arrays["reduction"].ravel()))
    heat = heatmap_figure(data)
    assert "%" in heat.axes[1].get_title()
    np.testing.assert_allclose(heat.axes[1].images[0].get_array(), 100 * data.arrays["reduction"])


@pytest.mark.parametrize("pattern", [True, False])
def test_sweep_rulings_of_a_pattern_say_crease_0(pattern):
    """A pattern's sweep keeps crease 0's ruling angles: the title says so and the
    paper's one-crease bound (0.02 rad) is not drawn; one crease's sweep keeps it."""
    from foldopt.plots_sweep import rulings_spread_figure

    data = _sweep_data()
    t = np.linspace(0.0, 1.0, 11)
    beta = 1.5 + 0.01 * np.arange(6).reshape(3, 2, 1) * t
    axes = data.axes if pattern else (data.axes[0], ("crease.kappa_g", np.array([0.5, 1.0]),
                                                     ("0.5", "1")))
    data = dataclasses.replace(data, axes=axes, t=t, beta_left=beta, beta_right=beta,
                               base_yaml="name: p\n")
    fig = rulings_spread_figure(data)
    labels = fig.axes[1].get_legend_handles_labels()[1]
    assert ("crease 0" in fig.get_suptitle()) is pattern
    assert any(lab.startswith("paper") for lab in labels) is not pattern


def test_pattern_overlay_labels_and_titles(small_pleat_h5):
    """Two pattern results that differ in material.K only: labelled ``K=...`` (before:
    ``creases.K=[50, 50, 50], material.K=50``, creases.K being copied from material.K),
    and the one-crease overlays say they draw crease 0."""
    import yaml

    from foldopt.store import read_result

    pleat = read_result(small_pleat_h5)
    spec = yaml.safe_load(pleat.spec_yaml)
    assert spec["creases"]["K"] == [spec["material"]["K"]] * 3  # the derived copy
    other = dict(spec, material=dict(spec["material"], K=50.0),
                 creases=dict(spec["creases"], K=[50.0] * 3))
    stiff = dataclasses.replace(pleat, spec_yaml=yaml.safe_dump(other))
    assert plots.run_labels([pleat, stiff]) == ["K=20", "K=50"]
    hand = dict(other, creases=dict(spec["creases"], K=[20.0, 50.0, 20.0]))
    mixed = dataclasses.replace(pleat, spec_yaml=yaml.safe_dump(hand))
    # per-crease values the user wrote stay in the label
    assert plots.run_labels([pleat, mixed]) == ["creases.K=[20, 20, 20], material.K=20",
                                                "creases.K=[20, 50, 20], material.K=50"]
    rs = [pleat, stiff]
    assert "crease 0" in plots.fields_figure(rs).get_suptitle()
    assert "crease 0" in plots.deviation_figure(rs).get_suptitle()
    assert "crease 0" in plots.regression_compare_figure(rs).get_suptitle()
    single = make_quarter_circle_result()
    assert "crease 0" not in plots.fields_figure(single).get_suptitle()


def test_v0_is_not_drawn_across_the_figure_where_it_passes_through_infinity():
    """Where the rulings turn parallel, v0 = 1 / (1/v0) goes from +big to -big: a gap
    there, not a vertical line; a v0 passing through 0 (small both sides) is drawn."""
    s = np.linspace(0.0, 1.0, 11)
    through_infinity = 1.0 / (s - 0.55)  # +-20 about s = 0.55
    gap_s, gap_v = plots._through_infinity(s, through_infinity, lin=1.0)
    assert np.isnan(gap_v).sum() == 1 and np.isnan(gap_s[6])
    np.testing.assert_array_equal(gap_v[~np.isnan(gap_v)], through_infinity)
    through_zero = s - 0.55
    same_s, same_v = plots._through_infinity(s, through_zero, lin=1.0)
    assert same_v is through_zero or np.array_equal(same_v, through_zero)
    assert not np.isnan(same_s).any()


def test_sweep_axis_over_decades_is_logarithmic_and_flat_is_last_in_the_legend():
    """K = 1, 5, 10, 50, 100 on a linear axis put 1 and 5 into one tick's room: a log
    axis, ticks at the values; the "relaxes flat" entry follows the lines (it sat
    between the first and the second)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from foldopt.plots_sweep import axis_figure
    from foldopt.sweep import SweepData

    K = np.array([1.0, 5.0, 10.0, 50.0, 100.0])
    shape = (5, 2)
    outcome = np.full(shape, "folded", dtype=object)
    outcome[0] = "flat"
    arrays = {"energy/total": np.ones(shape), "baseline/total": np.ones(shape),
              "reduction": np.ones(shape), "gamma_range": np.ones(shape),
              "status": np.ones(shape, int), "outcome": outcome}
    axes = (("material.K", K, tuple(f"{k:g}" for k in K)),
            ("sheet.width", np.array([0.4, 0.6]), ("0.4", "0.6")))
    fig = axis_figure(SweepData("qc", False, axes, arrays, None, None, None), 0)
    FigureCanvasAgg(fig).draw()
    for ax in fig.axes:
        assert ax.get_xscale() == "log"
        assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "5", "10", "50", "100"]
    assert fig.axes[0].get_legend_handles_labels()[1] == ["width=0.4", "width=0.6",
                                                          "relaxes flat"]
    narrow = (("sheet.width", np.array([0.2, 0.4, 0.6]), ("0.2", "0.4", "0.6")),)
    small = {k: v[:3, 0] for k, v in arrays.items()}
    assert axis_figure(SweepData("qc", False, narrow, small, None, None, None),
                       0).axes[0].get_xscale() == "linear"
