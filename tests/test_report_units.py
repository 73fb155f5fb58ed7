"""``foldopt report`` of a result with units: the page shows them (``docs/units.md``).

The page's numbers are read back from the HTML (the tables, the cards, the page
script's data, the figures) and compared with :func:`foldopt.result.in_physical_units`,
with ``foldopt info`` and with what the units make of the model independently
(positions times the model length ``L``, energies times ``B/2`` with ``B`` from the
material, the planar-uniform energy of the closed form, the arc length of the arc).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import PLEAT, SMALL_NATURAL_SPEC
from test_report import typed
from test_units import B_PP, PLEAT_MM, cone_bending, physical_yaml
from typer.testing import CliRunner

from foldopt.cli import app
from foldopt.result import crease_rows, in_physical_units, physical_units
from foldopt.store import read_result, write_result

runner = CliRunner()

#: The worked example's quarter circle (radius 100 mm, width 80 mm, polypropylene),
#: at a degree that solves in a fraction of a second.
PP = physical_yaml(degree=3, nodes=32)


def _solve(text: str, path: Path) -> Path:
    from foldopt.pipeline import run
    from foldopt.spec import spec_from_yaml

    return write_result(run(spec_from_yaml(text)), path)


def _page(h5: Path) -> str:
    res = runner.invoke(app, ["report", str(h5)])
    assert res.exit_code == 0, res.output
    return h5.with_suffix(".html").read_text(encoding="utf-8")


def _data(html: str) -> dict:
    return json.loads(re.search(r'id="foldopt-data">(.*?)</script>', html, re.S).group(1))


def _figure(html: str, div: str) -> tuple[list, dict]:
    """The traces and layout of the figure drawn into ``div`` (``Plotly.newPlot``)."""
    at = re.search(r'Plotly\.newPlot\(\s*"' + re.escape(div) + r'",\s*', html)
    decoder = json.JSONDecoder()
    traces, end = decoder.raw_decode(html, at.end())
    layout, _ = decoder.raw_decode(html, html.index("{", end))
    return traces, layout


def _title(axis: dict) -> str:
    title = axis.get("title", "")
    return title["text"] if isinstance(title, dict) else title


def _table(html: str, first_header: str) -> list[list[str]]:
    """The cells of the table whose first header is ``first_header``, header row first."""
    start = html.index(f"<th>{first_header}</th>")
    table = html[html.rindex("<table>", 0, start):html.index("</table>", start)]
    return [[re.sub(r"<[^>]+>", "", c).strip()
             for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", table, re.S)]


def _readout(link: dict) -> dict[str, list]:
    return {f"{g['group']}{label}": values for g in link["readout"]
            for label, values in g["items"]}


def _info_energies(h5: Path) -> dict[str, tuple[float, float]]:
    """``foldopt info``'s energy rows in its physical unit: name -> (solution, baseline)."""
    res = runner.invoke(app, ["info", str(h5)], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    rows = {}
    for key in ("bending left", "bending right", "crease", "total"):
        line = re.search(rf"^{key}\s+(.*)$", res.output, re.M).group(1).split()
        rows[key] = (float(line[2]), float(line[3]))
    return rows


@pytest.fixture(scope="module")
def pp_page(tmp_path_factory) -> tuple[Path, str]:
    h5 = _solve(PP, tmp_path_factory.mktemp("pp") / "pp.h5")
    return h5, _page(h5)


def test_one_crease_page_numbers_are_in_the_units(pp_page):
    h5, html = pp_page
    model = read_result(h5)
    shown = in_physical_units(model)
    system = physical_units(model)
    L = system.length_scale
    assert L == pytest.approx(50 * math.pi)  # the crease length, in mm

    # energies: the table in mJ, the values of in_physical_units, of info, of B/2 x model
    table = _table(html, "energy")
    assert table[0] == ["energy", "solution (mJ)", "planar-uniform (mJ)"]
    info = _info_energies(h5)
    sol, base = shown.energy.as_dict(), shown.baseline_energy.as_dict()
    for (name, a, b), key in zip(table[1:], ("bending_left", "bending_right", "crease",
                                             "total"), strict=True):
        assert float(a) == pytest.approx(sol[key] * 1e3, rel=1e-5)
        assert float(b) == pytest.approx(base[key] * 1e3, rel=1e-5, abs=1e-12)
        assert float(a) == pytest.approx(info[name][0], rel=1e-4)
        assert float(b) == pytest.approx(info[name][1], rel=1e-4)
        assert float(a) == pytest.approx(B_PP / 2 * model.energy.as_dict()[key] * 1e3, rel=1e-5)
    # the planar-uniform fold is two cones: its energy in closed form
    cones = B_PP / 2 * cone_bending(0.05 * math.pi, 0.1, 0.08, math.pi / 2)
    assert float(table[4][2]) == pytest.approx(cones * 1e3, rel=1e-4)
    cards = dict(re.findall(r'<div class="k">(.*?)</div><div class="v">(.*?)</div>', html))
    assert cards["total energy"] == f"{sol['total'] * 1e3:.5g} mJ"
    assert "polypropylene" not in cards and "B = 0.002371 N·m" in html
    assert "s from 0 to 157.1 mm" in html

    # lengths, torsion and the ruling energy in the page script's data
    (link,) = _data(html)["links"]
    f = shown.solution.fields
    np.testing.assert_allclose(link["s"], f.s, rtol=1e-4, atol=1e-9)
    assert link["s"][-1] == pytest.approx(100 * math.pi / 2, rel=1e-4)  # the arc, in mm
    np.testing.assert_allclose(link["families"][0]["a3"], L * model.solution.fields.crease_xyz,
                               rtol=1e-4, atol=1e-3)
    readout = _readout(link)
    assert {"s (mm)", "torsion τ (1/mm)", "fold angle γ (°)", "left:v0 (mm)",
            "left:e_R (µJ/mm)", "right:β (°)"} <= set(readout)
    np.testing.assert_allclose(readout["torsion τ (1/mm)"], model.solution.fields.tau / L,
                               rtol=1e-4)
    np.testing.assert_allclose(readout["fold angle γ (°)"], np.degrees(f.gamma), rtol=1e-4)
    # ruling energy: model energy per model length x (B/2)/L, shown in µJ per mm
    np.testing.assert_allclose(readout["right:e_R (µJ/mm)"],
                               model.solution.right.ruling_energy * B_PP / 2 / L * 1e6,
                               rtol=1e-4, atol=1e-9)
    v0 = np.array([np.inf if x == "∞" else x for x in readout["left:v0 (mm)"]], dtype=float)
    np.testing.assert_allclose(v0, shown.solution.left.v0, rtol=1e-4)


def test_one_crease_page_names_the_unit_on_every_axis(pp_page):
    _, html = pp_page
    traces, layout = _figure(html, "folded")
    assert [_title(layout["scene"][f"{a}axis"]) for a in "xyz"] == ["x (mm)", "y (mm)", "z (mm)"]
    assert _title(layout["coloraxis"]["colorbar"]) == "principal curvature κ_p(s, v) (1/mm)"
    menu = {b["label"]: b["args"][1]["coloraxis"]["colorbar"]["title"]["text"]
            for b in layout["updatemenus"][0]["buttons"]}
    assert menu["ruling energy e_R(s)"] == "ruling energy e_R(s) (µJ/mm)"
    assert menu["Υ = 1 - v/v0"] == "Υ = 1 - v/v0"  # a ratio: no unit
    crease = next(t for t in traces if (t.get("meta") or {}).get("role") == "link")
    assert re.match(r"crease \((valley|mountain) seen from \+z\), s = %\{text\} mm",
                    crease["hovertemplate"])
    _, layout = _figure(html, "pattern")
    assert _title(layout["xaxis"]) == "x (flat, mm)" and _title(layout["yaxis"]) == "y (flat, mm)"
    traces, layout = _figure(html, "fields")
    titles = [_title(layout[k]) for k in ("yaxis", "yaxis2", "yaxis3", "yaxis4", "yaxis5")]
    assert titles[0].endswith("(1/mm)") and "(rad)" in titles[1] and "(rad)" in titles[2]
    assert "mm" in titles[3] and titles[4].endswith("(µJ/mm)")
    assert "mm" in _title(layout["xaxis"])
    # the hover box names the units too: its title (s) and every row's value
    assert layout["xaxis"]["unifiedhovertitle"]["text"] == "s = %{x:.4g} mm"
    hover = {t.get("yaxis"): t["hovertemplate"] for t in traces if t["name"] == "left"}
    assert hover["y5"].endswith(" µJ/mm<extra></extra>")
    tau = next(t for t in traces if t.get("yaxis") == "y" and t["name"] == "solution")
    assert tau["hovertemplate"].endswith(" 1/mm<extra></extra>")
    v0 = next(t for t in traces if t.get("yaxis") == "y4" and t["name"] == "left")
    assert all(x.endswith(" mm") or x.startswith("∞") for x in v0["text"])
    gamma0 = next(t for t in traces if t["name"] == "γ0 (preset)")
    assert gamma0["hovertemplate"].endswith(" rad<extra></extra>")
    e_r = [t for t in traces if t.get("yaxis") == "y5"]
    model = in_physical_units(read_result(pp_page[0]))
    np.testing.assert_allclose(typed(e_r[0]["y"]), model.solution.left.ruling_energy * 1e6,
                               rtol=1e-9)
    np.testing.assert_allclose(typed(e_r[0]["x"]), model.solution.fields.s, rtol=1e-12)


@pytest.fixture(scope="module")
def pleat_h5(tmp_path_factory) -> Path:
    return _solve(PLEAT_MM, tmp_path_factory.mktemp("pleat") / "pleat.h5")


def test_scene_in_units_is_the_model_scene_times_L(pp_page, pleat_h5):
    """Everything a page draws (surfaces, planar pieces, outlines, creases and their
    rulings) of a result with units is the model's scene times the model length."""
    from foldopt.report.labels import PageUnits
    from foldopt.report.scene import scene_from_result

    for h5 in (pp_page[0], pleat_h5):
        model = read_result(h5)
        shown = in_physical_units(model)
        L = physical_units(model).length_scale
        a = scene_from_result(model)
        b = scene_from_result(shown, units=PageUnits.of(shown))
        assert len(a.surfaces) == len(b.surfaces) and len(a.pieces) == len(b.pieces)
        assert len(b.pieces) == (6 if model.creases else 0)  # a pleat's ends are planar
        for x, y in zip(a.surfaces, b.surfaces, strict=True):
            np.testing.assert_allclose(y.xyz, L * x.xyz, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(y.xy, L * x.xy, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(y.values["kappa"], x.values["kappa"] / L, rtol=1e-9)
            np.testing.assert_allclose(y.values["upsilon"], x.values["upsilon"], rtol=1e-12)
        for x, y in zip(a.pieces, b.pieces, strict=True):
            np.testing.assert_allclose(y.xyz, L * x.xyz, rtol=1e-12, atol=1e-9)
        for x, y in zip(a.outlines_xy, b.outlines_xy, strict=True):
            np.testing.assert_allclose(y, L * x, rtol=1e-12, atol=1e-9)
        for x, y in zip(a.creases, b.creases, strict=True):
            np.testing.assert_allclose(y.s, L * x.s, rtol=1e-12)
            for fx, fy in zip(x.families, y.families, strict=True):
                np.testing.assert_allclose(fy.b_xyz, L * fx.b_xyz, rtol=1e-12, atol=1e-9)


def test_pattern_page_is_in_the_units(pleat_h5):
    h5 = pleat_h5
    html = _page(h5)
    model = read_result(h5)
    shown = in_physical_units(model)
    # the creases' table: arc lengths 100, 115, 130 mm (radius 100 mm, 1 rad, 15 mm apart)
    table = _table(html, "crease")
    assert table[0][1] == "s (mm)" and table[0][6] == "|τ| max (1/mm)"
    rows = crease_rows(shown)
    for cells, row, s1 in zip(table[1:], rows, (100, 115, 130), strict=True):
        lo, hi = (float(x) for x in cells[1].split("…"))
        assert lo == 0 and hi == pytest.approx(s1, rel=1e-3)
        assert float(cells[6]) == pytest.approx(row["tau_max_abs"], rel=2e-3)
    # the energies in µJ: in_physical_units, info and B/2 x the model's, over every crease
    table = _table(html, "energy")
    assert table[0][1:] == ["solution (µJ)", "planar-uniform (µJ)"]
    info = _info_energies(h5)
    total = float(table[4][1])
    assert total == pytest.approx(shown.energy.total * 1e6, rel=1e-5)
    assert total == pytest.approx(info["total"][0], rel=1e-4)
    assert total == pytest.approx(B_PP / 2 * sum(c.solution.energy.total
                                                 for c in model.creases) * 1e6, rel=1e-5)
    assert float(table[4][2]) == pytest.approx(shown.baseline_energy.total * 1e6, rel=1e-5)
    # info's JSON and its fold-angle line: the pattern's, as the page's
    summary = json.loads(runner.invoke(app, ["info", str(h5), "--json"]).output)
    assert summary["baseline_energy_J"]["total"] * 1e6 == pytest.approx(float(table[4][2]),
                                                                         rel=1e-5)
    assert summary["energy_J"]["total"] * 1e6 == pytest.approx(total, rel=1e-5)
    text = runner.invoke(app, ["info", str(h5)], env={"COLUMNS": "200"}).output
    lo, hi = (float(x) for x in re.search(r"fold angle gamma: (\S+) to (\S+) deg", text).groups())
    cards = dict(re.findall(r'<div class="k">(.*?)</div><div class="v">(.*?)</div>', html))
    assert cards["fold angle γ"] == f"{lo:.1f}° … {hi:.1f}°"
    assert hi == pytest.approx(math.degrees(max(r["gamma_max"] for r in rows)), abs=0.01)
    # every crease's link and fields in mm, its own figure labelled
    data = _data(html)
    assert [link["s"][-1] for link in data["links"]] == pytest.approx([100, 115, 130], rel=1e-4)
    for k, c in enumerate(model.creases):
        np.testing.assert_allclose(data["links"][k]["families"][-1]["a2"],
                                   50 * c.solution.fields.crease_xy, rtol=1e-4, atol=1e-3)
        readout = _readout(data["links"][k])
        np.testing.assert_allclose(readout["torsion τ (1/mm)"],
                                   c.solution.fields.tau / 50, rtol=1e-4, atol=1e-12)
        _, layout = _figure(html, f"fields-{k}")
        assert _title(layout["yaxis"]).endswith("(1/mm)") and "mm" in _title(layout["xaxis"])
    _, layout = _figure(html, "folded")
    assert _title(layout["scene"]["zaxis"]) == "z (mm)"


def test_nondimensional_page_names_no_unit(tmp_path):
    """A result without units: model numbers, no unit on any label (a guard: the same
    page as before this change, which ``git show`` of it compares byte for byte)."""
    from foldopt.pipeline import run
    from foldopt.spec import parse_spec, spec_from_yaml

    for name, spec in (("small", spec_from_yaml(SMALL_NATURAL_SPEC)), ("pleat", parse_spec(PLEAT))):
        result = run(spec)
        h5 = write_result(result, tmp_path / f"{name}.h5")
        html = _page(h5)
        table = _table(html, "energy")
        assert table[0] == ["energy", "solution", "planar-uniform"]
        assert float(table[4][1]) == pytest.approx(result.energy.total, rel=1e-5)
        header = html[html.index("<header>"):html.index("</header>")]
        tables = html[html.index('<div class="cols">'):html.index("<h2>Spec")]
        for text in (header, tables):
            assert not re.search(r"\b(mm|[mµn]?J|N·m)\b", text)
        fields = "fields" if name == "small" else "fields-0"
        _, layout = _figure(html, fields)
        assert _title(layout["yaxis"]) == "torsion τ"
        assert _title(layout["yaxis5"]) == "ruling energy e_R"
        s = _data(html)["links"][0]["s"]
        assert s[-1] == pytest.approx(result.solution.fields.s[-1], rel=1e-5)


def test_a_figure_prints_its_energies_in_the_summary_s_unit(pp_page):
    """The summary figure's title and the summary print one energy unit, that of the
    larger of the fold's and the planar-uniform total (the title read "922 µJ" beside the
    summary's "0.922 mJ")."""
    from foldopt import plots
    from foldopt.units import energy_unit

    h5, _ = pp_page
    result = in_physical_units(read_result(h5))
    factor, name = energy_unit(max(result.energy.total, result.baseline_energy.total))
    text = plots._energy_text(result)
    assert text.startswith(f"E = {result.energy.total / factor:.4g} {name} (bending L ")
    assert f"crease {result.energy.crease / factor:.4g} {name})" in text
    assert text.count(f" {name}") == 5  # E, L, R, crease, planar-uniform: one unit
    info = runner.invoke(app, ["info", str(h5)], env={"COLUMNS": "200"}).output
    assert f"solution ({name})" in info
