"""``foldopt report``: the scene a page draws, the page files, the command.

What a page does in a browser (draws, links, loads offline) is in
``test_report_browser.py``; here are the numbers and files behind it.
"""

from __future__ import annotations

import base64
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import SMALL_NATURAL_SPEC
from typer.testing import CliRunner

from foldopt import export
from foldopt.cli import app
from foldopt.report import figures as fg
from foldopt.report import scene as sc
from foldopt.report.page import assets_name, write_report

runner = CliRunner()

#: A cheap sweep: two widths (1.2 is impossible on the unit circle: that point fails)
#: by two preset fold angles.
CHEAP_SWEEP = """\
name: cheap
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.5}
material: {K: 10, gamma0: pi/2}
fold: {mode: uniform}
basis: {degree: 2, nodes: 16}
solver: {grid_points: 41}
"""


#: A fixed fold with torsion: its end rulings lean away from the end segments, which
#: leaves planar pieces that no ruling reaches.
TILTED = """\
name: tilted
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.5}
material: {K: 10, gamma0: pi/2}
fold: {mode: fixed, tau: [0.4], gamma: [1.3]}
basis: {degree: 2, nodes: 16}
solver: {grid_points: 81}
"""


@pytest.fixture(scope="module")
def tilted_result():
    from foldopt.pipeline import run
    from foldopt.spec import spec_from_yaml

    return run(spec_from_yaml(TILTED))


def _polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def _grid_area(xy: np.ndarray) -> float:
    """Flat area of a structured (rows, columns) grid of quads, as two triangles each."""
    a, b, c, d = xy[:-1, :-1], xy[1:, :-1], xy[1:, 1:], xy[:-1, 1:]

    def tri(p, q, r):
        u, v = q - p, r - p
        return 0.5 * np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])

    return float(np.sum(tri(a, b, c) + tri(a, c, d)))


# ---------------------------------------------------------------------------
# The scene
# ---------------------------------------------------------------------------


def test_scene_fields_match_the_closed_form_cones(synthetic_quarter_circle):
    """Quarter circle folded planar-uniform (conftest): v0 = +1 on the left, -1 on the
    right, kappa_p = tan(gamma/2); so Upsilon = 1 - v/v0 and kappa = kappa_p / Upsilon
    in closed form at every vertex, and e_R = kappa_p^2 * (-v0 ln(1 - w/v0))."""
    r = synthetic_quarter_circle
    gamma, width = 1.3, 0.8
    scene = sc.scene_from_result(r, segments=4)
    t = np.linspace(0, 1, 5)
    for surface, v0 in zip(scene.surfaces, (1.0, -1.0), strict=True):
        v = width * t
        upsilon = 1 - v / v0
        np.testing.assert_allclose(surface.values["upsilon"], np.broadcast_to(upsilon, (401, 5)))
        np.testing.assert_allclose(surface.values["kappa"],
                                   np.broadcast_to(math.tan(gamma / 2) / upsilon, (401, 5)))
        e_r = math.tan(gamma / 2) ** 2 * (-v0 * math.log1p(-width / v0))
        np.testing.assert_allclose(surface.values["ruling_energy"], e_r)
        # Folded vertices on the cone: distance from the z axis = cos(gamma/2) - v (left)
        # ... measured along the ruling from the crease point, both copies alike.
        lengths3 = np.linalg.norm(surface.xyz - surface.xyz[:, :1], axis=2)
        lengths2 = np.linalg.norm(surface.xy - surface.xy[:, :1], axis=2)
        np.testing.assert_allclose(lengths3, lengths2, atol=1e-12)
        np.testing.assert_allclose(lengths2, np.broadcast_to(v, (401, 5)), atol=1e-12)
    assert scene.pieces == ()  # every point of this sheet is reached by a ruling


@pytest.mark.parametrize("which", ["tilted", "real"])
def test_scene_covers_the_flat_sheet(which, tilted_result, real_small_result):
    """The ruled grids and the planar pieces together tile the flat sheet: their areas
    add up to the area inside the sheet's outline (independent: the polygon formula)."""
    result = tilted_result if which == "tilted" else real_small_result
    scene = sc.scene_from_result(result)
    if which == "tilted":
        assert len(scene.pieces) == 2, "the leaning end rulings leave two planar pieces"
    covered = sum(_grid_area(s.xy) for s in scene.surfaces)
    covered += sum(_polygon_area(p.xy) for p in scene.pieces)
    outline = _polygon_area(export.sheet_outline(result.solution))
    assert covered == pytest.approx(outline, rel=2e-3)


@pytest.mark.parametrize("which", ["tilted", "real"])
def test_scene_is_isometric_and_on_the_solved_surface(which, tilted_result, real_small_result):
    """Along every ruling the folded and flat copies keep lengths, and every folded
    vertex is ``crease_xyz + v * ruling_xyz`` of its grid point."""
    r = tilted_result if which == "tilted" else real_small_result
    scene = sc.scene_from_result(r, rows=50)
    for surface in scene.surfaces:
        side = r.solution.side(sc.SIDES[surface.side])
        f = r.solution.fields
        i = surface.index
        v = np.linalg.norm(surface.xy - f.crease_xy[i][:, None], axis=2)
        expected = f.crease_xyz[i][:, None] + v[..., None] * side.ruling_xyz[i][:, None]
        np.testing.assert_allclose(surface.xyz, expected, atol=1e-12)
        np.testing.assert_allclose(v[:, -1], side.v_exit[i], atol=1e-12)
    for piece in scene.pieces:  # planar pieces stay rigid (pairwise distances)
        d3 = np.linalg.norm(piece.xyz[:, None] - piece.xyz[None], axis=2)
        d2 = np.linalg.norm(piece.xy[:, None] - piece.xy[None], axis=2)
        np.testing.assert_allclose(d3, d2, atol=1e-9)


def test_pattern_scene_has_every_strip_and_crease_and_covers_the_sheet(small_pleat_h5):
    """Several creases: one surface per strip, one crease per crease with the ruling
    families that start on it; the surfaces are isometric and on each crease's solved
    surface, and with the planar pieces they tile the pattern's flat outline (its area
    by the polygon formula)."""
    from foldopt.export_pattern import pattern_outline
    from foldopt.result import strips
    from foldopt.store import read_result

    r = read_result(small_pleat_h5)
    scene = sc.scene_from_result(r, rows=50)
    assert [s.label for s in scene.surfaces] == [f"strip {k}" for k in range(4)]
    assert [c.label for c in scene.creases] == ["crease 0 (mountain)", "crease 1 (valley)",
                                                "crease 2 (mountain)"]
    assert [c.assignment for c in scene.creases] == [c.assignment for c in r.creases]
    assert [len(c.families) for c in scene.creases] == [2, 1, 1]
    for surface, st in zip(scene.surfaces, strips(r), strict=True):
        f = r.creases[st.crease].solution.fields
        assert surface.crease == st.crease
        i = surface.index
        v = np.linalg.norm(surface.xy - f.crease_xy[i][:, None], axis=2)
        expected = f.crease_xyz[i][:, None] + v[..., None] * st.rulings.ruling_xyz[i][:, None]
        np.testing.assert_allclose(surface.xyz, expected, atol=1e-12)
        np.testing.assert_allclose(v[:, -1], st.rulings.v_exit[i], atol=1e-12)
    full = sc.scene_from_result(r)
    covered = sum(_grid_area(s.xy) for s in full.surfaces)
    covered += sum(_polygon_area(p.xy) for p in full.pieces)
    (outline,) = pattern_outline(r)
    assert covered == pytest.approx(_polygon_area(outline), rel=2e-3)


def test_pattern_page_has_a_table_and_fields_per_crease(small_pleat_h5, tmp_path):
    source = tmp_path / "pleat.h5"
    shutil.copy(small_pleat_h5, source)
    res = runner.invoke(app, ["report", str(source)])
    assert res.exit_code == 0, res.output
    html = source.with_suffix(".html").read_text()
    for k in range(3):
        assert f'id="fields-{k}"' in html and f'id="readout-{k}"' in html
        assert f"Along crease {k} (" in html
    assert 'id="fields"' not in html and "<h2>Creases</h2>" in html
    assert "3 creases (M V M)" in html
    data = json.loads(re.search(r'<script type="application/json" id="foldopt-data">(.*?)'
                                r"</script>", html, re.S).group(1))
    assert [link["label"] for link in data["links"]] == [
        "crease 0 (mountain)", "crease 1 (valley)", "crease 2 (mountain)"]


def test_color_range_is_robust_and_one_sided_when_it_can_be():
    def one(values):
        surface = sc.RuledSurface(label="left", crease=0, side=0, index=np.arange(1),
                                  xyz=np.zeros((1, len(values), 3)),
                                  xy=np.zeros((1, len(values), 2)),
                                  values={"kappa": np.array([values]),
                                          "upsilon": np.array([values])})
        return sc.Scene(surfaces=(surface,), pieces=(), creases=(), outlines_xy=())

    spike = [0.0] + [1.0] * 998 + [1e9]  # one vertex near an edge of regression
    assert sc.color_range("kappa", [one(spike)]) == (0.0, pytest.approx(1.0))
    lo, hi = sc.color_range("kappa", [one([-2.0, 1.0] * 50)])
    assert lo == -hi and hi == pytest.approx(2.0)
    assert sc.color_range("kappa", [one([-2.0, -1.0] * 50)])[1] == 0.0
    assert sc.color_range("upsilon", [one([np.inf, 0.5, 0.7])])[0] == 0.0


def test_compact_keeps_five_significant_digits():
    got = fg.compact([1.234567, np.inf, -1.2345678e-5, 0.3, 2.8e14 + 12345, 0.0, np.nan])
    assert got == [1.2346, None, -1.2346e-05, 0.3, 2.8e14, 0.0, None]
    assert json.dumps(fg.compact([0.1 + 0.2])) == "[0.3]"


def typed(value) -> np.ndarray:
    """A trace array of a figure dict (plotly packs numpy arrays as typed arrays)."""
    if isinstance(value, dict) and "bdata" in value:
        a = np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
        shape = value.get("shape")
        return a.reshape([int(k) for k in shape.split(",")]) if shape else a
    return np.asarray(value)


def test_fields_figure_gaps_v0_beyond_the_clip_and_names_every_point(real_small_result):
    fig = fg.fields_figure(real_small_result)
    clip = fg.v0_clip([real_small_result.solution, real_small_result.baseline])
    linked = [t for t in fig["data"] if (t.get("meta") or {}).get("role") == "link"]
    n = len(real_small_result.solution.fields.s)
    assert len(linked) == 8  # tau, gamma, and beta, v0, e_R of each side
    assert all(list(typed(t["customdata"])) == list(range(n)) for t in linked)
    v0_traces = [t for t in fig["data"] if t.get("yaxis") == "y4"]
    assert len(v0_traces) == 2
    for t, name in zip(v0_traces, sc.SIDES, strict=True):
        v0 = 1 / real_small_result.solution.side(name).inv_v0
        y = typed(t["y"]).astype(float)
        np.testing.assert_array_equal(np.isnan(y), np.abs(v0) > clip)


def test_every_figure_is_valid_plotly(tilted_result, real_small_result):
    """The layouts are written as plain dicts (plotly validates only the traces when a
    page is made): plotly's own validation of every figure, here, catches a misspelt
    property."""
    import plotly.graph_objects as go

    from foldopt.report.sweep_page import point_traces

    for r in (tilted_result, real_small_result):
        scene = sc.scene_from_result(r)
        ranges = {k: sc.color_range(k, [scene]) for k in sc.COLOR_FIELDS}
        for fig in (fg.folded_figure(scene, sc.scene_from_result(r, "baseline"), ranges),
                    fg.pattern_figure(scene), fg.fields_figure(r),
                    point_traces(scene, ranges["kappa"])):
            go.Figure(fig)


def test_layout_titles_are_objects_plotly_js_reads(real_small_result):
    """A layout reaches plotly.js as written (:func:`figures.as_figure`), and plotly.js 3+
    ignores a title given as a bare string (plotly.py would have converted it): every
    title is ``{"text": ...}``."""
    def titles(node, path=""):
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "title":
                    yield path + "." + key, value
                yield from titles(value, f"{path}.{key}")
        elif isinstance(node, list):
            for k, value in enumerate(node):
                yield from titles(value, f"{path}[{k}]")

    scene = sc.scene_from_result(real_small_result)
    ranges = {k: sc.color_range(k, [scene]) for k in sc.COLOR_FIELDS}
    for fig in (fg.folded_figure(scene, None, ranges), fg.pattern_figure(scene),
                fg.fields_figure(real_small_result)):
        found = list(titles(fig["layout"]))
        assert len(found) >= 2
        for where, title in found:
            assert isinstance(title, dict) and title.get("text"), where


# ---------------------------------------------------------------------------
# Pages and the command
# ---------------------------------------------------------------------------


@pytest.fixture()
def result_copy(tmp_path, real_small_result_h5) -> Path:
    target = tmp_path / "small-natural.h5"
    shutil.copy(real_small_result_h5, target)
    return target


def _local_only(text: str) -> None:
    """No tag of the page loads anything from elsewhere (the browser test checks
    that loading it with the network blocked changes nothing)."""
    for m in re.finditer(r"<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=\s*\"([^\"]*)\"",
                         text):
        assert not re.match(r"[a-z]+:", m.group(3)), m.group(0)


def test_report_command_writes_one_self_contained_page(result_copy):
    res = runner.invoke(app, ["report", str(result_copy)])
    assert res.exit_code == 0, res.output
    page = result_copy.with_suffix(".html")
    assert res.stdout.strip() == str(page)
    text = page.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    _local_only(text)
    assert "Plotly.newPlot" in text and len(text) > 3_000_000  # plotly.js is inside
    for div in ('id="folded"', 'id="pattern"', 'id="fields"', 'id="readout-0"'):
        assert div in text
    assert "name: small-natural" in text  # the spec as YAML
    assert f'href="{result_copy.name}"' in text  # the result file, relative
    blob = re.search(r'<script type="application/json" id="foldopt-data">(.*?)</script>',
                     text, re.S).group(1)
    data = json.loads(blob)
    assert len(data["links"][0]["s"]) == 401
    assert page.stat().st_mode & 0o044  # a page is shared: readable beyond its owner
    assert list(result_copy.parent.glob(".*tmp")) == []


def test_page_links_the_files_named_after_the_result(result_copy):
    res = runner.invoke(app, ["export", str(result_copy), "--mesh",
                              str(result_copy.with_suffix(".obj")), "--pattern",
                              str(result_copy.with_suffix(".svg"))])
    assert res.exit_code == 0, res.output
    (result_copy.parent / "unrelated.svg").write_text("<svg/>")
    out = result_copy.parent / "pages" / "p.html"
    assert write_report(result_copy, out) == out
    text = out.read_text(encoding="utf-8")
    for name in ("small-natural.h5", "small-natural.obj", "small-natural.svg"):
        assert f'href="../{name}"' in text
    assert "unrelated.svg" not in text


def test_assets_folder_holds_plotly_once(result_copy, tmp_path):
    assets = tmp_path / "shared-js"
    res = runner.invoke(app, ["report", str(result_copy), "-o", str(tmp_path / "a.html"),
                              "--assets", str(assets)])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "a.html").read_text(encoding="utf-8")
    assert f'src="shared-js/{assets_name()}"' in text and len(text) < 2_000_000
    js = assets / assets_name()
    stamp = js.stat().st_mtime_ns
    runner.invoke(app, ["report", str(result_copy), "-o", str(tmp_path / "b.html"),
                        "--assets", str(assets)])
    assert js.stat().st_mtime_ns == stamp  # the same copy serves the second page


@pytest.mark.parametrize(("args", "message"), [
    (["nowhere.h5"], "no such file"),
    (["notes.txt"], "not an HDF5 file"),
    (["{result}", "-o", "page.txt"], "ending in .html"),
    (["{result}", "-o", "{result}"], "ending in .html"),
    (["{dir}"], "not a result file or a sweep"),
    (["{result}", "-o", "{dir}"], "ending in .html"),
])
def test_report_bad_input_exit_2_nothing_written(tmp_path, result_copy, args, message):
    (tmp_path / "notes.txt").write_text("not a result")
    (tmp_path / "sub").mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    argv = [a.format(result=result_copy, dir=tmp_path / "sub") for a in args]
    argv = [str(tmp_path / a) if a in ("nowhere.h5", "notes.txt", "page.txt") else a
            for a in argv]
    res = runner.invoke(app, ["report", *argv])
    assert res.exit_code == 2, res.output
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.output
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_report_refuses_an_output_that_is_its_source(tmp_path, result_copy):
    same = tmp_path / "same.html"
    shutil.copy(result_copy, same)
    res = runner.invoke(app, ["report", str(same)])
    assert res.exit_code == 2 and "is the source itself" in res.stderr


def test_solve_report_writes_the_page_beside_the_result(tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(SMALL_NATURAL_SPEC)
    out = tmp_path / "runs" / "s.h5"
    res = runner.invoke(app, ["solve", str(spec), "-o", str(out), "--report"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "runs" / "s.html").is_file()
    assert "page:" in res.stdout and "s.html" in res.stdout
    res = runner.invoke(app, ["solve", str(spec), "-o", str(tmp_path / "r.html"), "--report"])
    assert res.exit_code == 2 and "ending in .h5" in res.stderr
    assert not (tmp_path / "r.html").exists()


def test_solve_path_imports_neither_plotly_nor_matplotlib(tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(SMALL_NATURAL_SPEC.replace("degree: 3", "degree: 2"))
    code = (
        "import sys\n"
        "from foldopt.cli import app\n"
        f"try:\n    app(['solve', {str(spec)!r}, '-o', {str(tmp_path / 'a.h5')!r}, '--json'])\n"
        "except SystemExit as exc:\n    assert exc.code in (0, None), exc.code\n"
        "print('plotly' in sys.modules, 'matplotlib' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False False"


# ---------------------------------------------------------------------------
# Sweep pages
# ---------------------------------------------------------------------------


def run_cheap_sweep(folder: Path) -> Path:
    """Four points in ``folder/out``, two of them failed (width 1.2 cannot exist on the
    unit circle)."""
    spec = folder / "cheap.yaml"
    spec.write_text(CHEAP_SWEEP)
    res = runner.invoke(app, ["sweep", str(spec), "--grid", "material.gamma0=pi/3,pi/2",
                              "--grid", "sheet.width=0.4,1.2", "--jobs", "1", "--quiet",
                              "--out", str(folder / "out")])
    assert res.exit_code == 1, res.output  # the two failed points
    return folder / "out"


@pytest.fixture(scope="module")
def cheap_sweep(tmp_path_factory) -> Path:
    return run_cheap_sweep(tmp_path_factory.mktemp("sweep"))


def test_sweep_page_names_the_failed_points_and_carries_every_shape(cheap_sweep, tmp_path):
    out = tmp_path / "kg.html"
    res = runner.invoke(app, ["report", str(cheap_sweep / "sweep.h5"), "-o", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text(encoding="utf-8")
    _local_only(text)
    data = json.loads(re.search(r'id="foldopt-data">(.*?)</script>', text, re.S).group(1))
    assert len(data["points"]) == 4
    shown = [p["traces"] is not None for p in data["points"]]
    assert shown == [True, False, True, False]  # C order: gamma0 x width
    assert "self-intersects" in data["points"][1]["missing"]
    failed = re.search(r"<h2>Failed points</h2><ul>(.*?)</ul>", text, re.S).group(1)
    assert failed.count("<li>") == 2 and "width=1.2" in failed and "self-intersects" in failed
    # the links from the page (in another folder) reach the point files
    for name in re.findall(r'href="([^"]+\.h5)"', text):
        assert (out.parent / name).resolve().is_file(), name


def test_sweep_folder_is_accepted_and_a_zipped_sweep_draws_lines(tmp_path):
    spec = tmp_path / "cheap.yaml"
    spec.write_text(CHEAP_SWEEP)
    res = runner.invoke(app, ["sweep", str(spec), "--zip", "--grid", "material.gamma0=pi/3,pi/2",
                              "--grid", "sheet.width=0.3,0.4", "--jobs", "1", "--quiet",
                              "--out", str(tmp_path / "z")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["report", str(tmp_path / "z")])
    assert res.exit_code == 0, res.output
    page = tmp_path / "z" / "sweep.html"
    assert res.stdout.strip() == str(page)
    from foldopt.report.sweep_page import maps_figure, points_of
    from foldopt.sweep import read_sweep

    data = read_sweep(tmp_path / "z" / "sweep.h5")
    fig = maps_figure(data, points_of(data, tmp_path / "z"))
    assert {t.type for t in fig.data} == {"scatter"}
    assert "(paired)" in fig.layout.xaxis3.title.text  # the bottom row carries the titles


def test_sweep_page_says_which_point_file_is_missing(cheap_sweep, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(cheap_sweep, folder)
    gone = sorted(folder.glob("*=*.h5"))[0]
    gone.unlink()
    (folder / "width=0.4_x.h5").write_text("stray file, not of the sweep")
    page = write_report(folder)
    data = json.loads(re.search(r'id="foldopt-data">(.*?)</script>',
                                page.read_text(encoding="utf-8"), re.S).group(1))
    missing = [p["missing"] for p in data["points"] if p["traces"] is None]
    assert len(missing) == 3  # two failed, one whose file is gone
    assert any("cannot be read" in m and "no such file" in m for m in missing)


def test_surface_grids_keep_plotlys_hover_lookup():
    """plotly.js misreads hover values on surface grids much longer than wide."""
    from foldopt.report import result_page, sweep_page

    for rows, segments in ((result_page.SURFACE_ROWS, result_page.SURFACE_SEGMENTS),
                           (sweep_page.POINT_ROWS, sweep_page.POINT_SEGMENTS)):
        ratio = max(rows, segments + 1) / min(rows, segments + 1)
        assert ratio <= fg.MAX_GRID_RATIO


# --- colours as the PNG figures draw them, the reduction's caveat, the spec box ---


def test_pattern_page_colours_creases_by_mountain_valley_and_strips_apart(small_pleat_h5):
    """Several creases: each crease red (mountain) or blue (valley) in the 3-D view and
    the pattern, as ``foldopt plot`` draws them (``MV_COLORS``), its legend naming which;
    the rulings of the strips between creases one distinct colour each
    (``strip_color``, the palette of the PNG pattern), the bands grey."""
    from foldopt.export import MV_COLORS, MV_WORDS
    from foldopt.export_pattern import BAND_RULING_COLOR, strip_color
    from foldopt.store import read_result

    r = read_result(small_pleat_h5)
    scene = sc.scene_from_result(r)
    ranges = {key: sc.color_range(key, [scene]) for key in sc.COLOR_FIELDS}
    for fig in (fg.folded_figure(scene, None, ranges), fg.pattern_figure(scene)):
        creases = [t for t in fig["data"] if (t.get("meta") or {}).get("role") == "link"]
        assert [t["line"]["color"] for t in creases] == [MV_COLORS[c.assignment]
                                                         for c in r.creases]
        assert [t["name"] for t in creases] == [f"crease {c.index} ({MV_WORDS[c.assignment]})"
                                                for c in r.creases]
    assert {MV_COLORS[c.assignment] for c in r.creases} == {"#d00000", "#0050d0"}
    rulings = {t["name"]: t["line"]["color"] for t in fg.pattern_figure(scene)["data"]
               if t["name"].endswith(" rulings")}
    between = [rulings[f"strip {k} rulings"] for k in range(1, len(r.creases))]
    assert len(set(between)) == len(between) == 2
    assert between == [strip_color(k, "between") for k in range(1, len(r.creases))]
    assert rulings["strip 0 rulings"] == rulings[f"strip {len(r.creases)} rulings"] \
        == BAND_RULING_COLOR
    assert BAND_RULING_COLOR not in between and not set(between) & set(MV_COLORS.values())


def test_strip_palette_is_the_png_pattern_figures():
    """One place picks the strip colours: the PNG pattern figure uses the same."""
    from foldopt import plots_pattern
    from foldopt.export_pattern import STRIP_COLORS, strip_color
    from foldopt.result import Strip

    assert len(set(STRIP_COLORS)) == len(STRIP_COLORS)
    for k in range(1, 9):
        st = Strip(k, k - 1, "right", (k - 1, k), None)
        assert plots_pattern._strip_color(st) == strip_color(k, "between")
    assert strip_color(1, "between") != strip_color(2, "between")


def test_one_crease_page_draws_its_crease_black_and_rulings_by_side(real_small_result):
    """A single crease as ``foldopt plot`` draws it: the crease black (its legend says
    mountain or valley as seen from +z), the rulings blue left, orange right."""
    from foldopt.result import pattern_creases

    scene = sc.scene_from_result(real_small_result)
    (crease,) = [t for t in fg.pattern_figure(scene)["data"]
                 if (t.get("meta") or {}).get("role") == "link"]
    assert crease["line"]["color"] == fg.CREASE_COLOR
    word = {"M": "mountain", "V": "valley"}[pattern_creases(real_small_result)[0].assignment]
    assert crease["name"] == f"crease ({word} seen from +z)"
    rulings = {t["name"]: t["line"]["color"] for t in fg.pattern_figure(scene)["data"]
               if t["name"].endswith(" rulings")}
    assert rulings == {"left rulings": fg.SIDE_COLORS[0], "right rulings": fg.SIDE_COLORS[1]}


@pytest.mark.parametrize("closed", [False, True])
def test_header_explains_the_reduction_of_a_closed_crease(real_small_result, closed):
    """A closed crease's reduction (often far below 0) is explained on the page, as the
    CLI explains it; an open crease's needs no note."""
    import dataclasses

    from foldopt.report.result_page import energy_table, header_html

    r = dataclasses.replace(real_small_result, closed=closed)
    html = header_html(r, Path("x.h5")) + energy_table(r)
    caveat = "the planar-uniform fold does not close, and is a reference only"
    assert html.count(caveat) == (2 if closed else 0)  # the note and the card's tooltip
    assert ('class="note"' in html) == closed and ("title=" in html) == closed
    # the energy table's comparison points to the note (its asterisk) rather than repeat
    # it; a closed crease's is a ratio, not a (large negative) reduction
    ratio = r.energy.total / r.baseline_energy.total
    if closed:
        assert f"<b>{ratio:.3g} times the planar-uniform energy</b> *." in energy_table(r)
        assert f"{ratio:.3g} ×" in header_html(r, Path("x.h5"))
    else:
        assert f"<b>{100 * r.reduction:.2f} %</b> (Badger 2019 eq. 21)." in energy_table(r)
    assert "Reduction" not in energy_table(r) or not closed
    assert caveat not in energy_table(r)


def test_spec_box_wraps_long_lines():
    """The spec box wraps long YAML lines (lists of floats) instead of cutting them off."""
    from foldopt.report.page import render

    html = render("t", "", "<pre>x</pre>", {}, plotly_src="plotly.min.js")
    rule = re.search(r"(?m)^pre \{([^}]*)\}", html).group(1)
    assert "white-space: pre-wrap" in rule and "overflow-wrap: anywhere" in rule
    from foldopt.report.result_page import spec_html

    box = spec_html("a:\n  gamma: [1.0, 2.0]\n")
    assert box.count("<span") == 2 and "display: block" in html  # a block per line
    assert 'padding-left:6ch;text-indent:-6ch">  gamma: [1.0, 2.0]</span>' in box
