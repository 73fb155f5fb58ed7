"""Meshes, SVG patterns and FOLD files (foldopt.export) and the ``export`` command."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import typer
from conftest import make_quarter_circle_result
from typer.testing import CliRunner

from foldopt import cli_figures, export
from foldopt.result import SIDES

INKSCAPE = "{http://www.inkscape.org/namespaces/inkscape}"
SVG = "{http://www.w3.org/2000/svg}"

#: Keys of the FOLD 1.1 specification (https://github.com/edemaine/fold/blob/main/doc/spec.md).
FOLD_KEYS = {
    "file_spec", "file_creator", "file_author", "file_title", "file_description",
    "file_classes", "file_frames", "frame_author", "frame_title", "frame_description",
    "frame_classes", "frame_attributes", "frame_unit", "frame_parent", "frame_inherit",
    "vertices_coords", "vertices_vertices", "vertices_edges", "vertices_faces",
    "edges_vertices", "edges_faces", "edges_assignment", "edges_foldAngle", "edges_length",
    "edgeOrders", "faces_vertices", "faces_edges", "faces_faces", "faceOrders",
}  # fmt: skip


def _mesh_edges(mesh: export.Mesh) -> tuple[np.ndarray, np.ndarray]:
    f = mesh.faces
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    l3 = np.linalg.norm(mesh.xyz[e[:, 0]] - mesh.xyz[e[:, 1]], axis=1)
    l2 = np.linalg.norm(mesh.xy[e[:, 0]] - mesh.xy[e[:, 1]], axis=1)
    return l3, l2


def _on_solved_surface(result, mesh: export.Mesh) -> float:
    """Largest distance of a mesh vertex from the solved surface at its flat point.

    Each flat vertex is located on the flat ruling it lies on (found by search
    over all rulings of both sides), which fixes (s_i, v); the folded vertex
    must be ``crease_xyz[i] + v * ruling_xyz[i]``.
    """
    cfg = result.solution
    f = cfg.fields
    worst = 0.0
    found = np.zeros(len(mesh.xy), dtype=bool)
    for name in SIDES:
        side = cfg.side(name)
        rel = mesh.xy[:, None, :] - f.crease_xy[None]  # (m, n, 2)
        v = np.einsum("mnk,nk->mn", rel, side.ruling_xy)
        perp = np.linalg.norm(rel - v[..., None] * side.ruling_xy[None], axis=2)
        inside = (v >= -1e-12) & (v <= side.v_exit[None] + 1e-12)
        perp = np.where(inside, perp, np.inf)
        i = np.argmin(perp, axis=1)
        rows = np.arange(len(mesh.xy))
        mine = perp[rows, i] < 1e-9
        target = f.crease_xyz[i] + v[rows, i][:, None] * side.ruling_xyz[i]
        if np.any(mine):
            worst = max(worst, float(np.abs(mesh.xyz[mine] - target[mine]).max()))
        found |= mine
    assert found.all(), "some vertices lie on no ruling"
    return worst


# ---------------------------------------------------------------------------
# Mesh
# ---------------------------------------------------------------------------


def test_mesh_vertices_on_closed_form_cones(synthetic_quarter_circle):
    r = synthetic_quarter_circle
    mesh = export.build_mesh(r, segments=8)
    h = math.sin(r.solution.fields.gamma[0] / 2)
    rho = np.linalg.norm(mesh.xy, axis=1)  # flat distance to the circle's centre
    left = rho <= 1.0 + 1e-12
    # Left flap: cone with apex (0, 0, h); right: apex (0, 0, -h); slant = flat radius.
    d_left = np.linalg.norm(mesh.xyz - [0, 0, h], axis=1)
    d_right = np.linalg.norm(mesh.xyz - [0, 0, -h], axis=1)
    np.testing.assert_allclose(d_left[left], rho[left], atol=1e-12)
    np.testing.assert_allclose(d_right[~left], rho[~left], atol=1e-12)
    assert len(mesh.xyz) == 401 * (1 + 2 * 8)
    assert len(mesh.faces) == 2 * 2 * 8 * 400


def test_mesh_vertices_on_solved_surface(synthetic_quarter_circle, real_small_result):
    for r in (synthetic_quarter_circle, real_small_result):
        mesh = export.build_mesh(r, segments=4, rulings=101, planar=False)
        assert _on_solved_surface(r, mesh) < 1e-12


def test_mesh_flat_copy_is_isometric_closed_form(synthetic_quarter_circle):
    # Between two rulings the surface is only approximately planar: a chord
    # across rulings differs from its flat length by ~ k^2 h^2 / 24.
    mesh = export.build_mesh(synthetic_quarter_circle)  # 401 rulings, 8 segments
    l3, l2 = _mesh_edges(mesh)
    assert np.max(np.abs(l3 - l2) / l2) < 1e-6


def test_mesh_flat_copy_is_isometric_real(real_small_result):
    # A solved quarter circle at the default grid of 401 points: the largest
    # relative difference is ~1.3e-6 (absolute < 1e-8), on the short edges at
    # the crease ends. It falls as h^2; every other ruling (201) gives ~5e-6.
    mesh = export.build_mesh(real_small_result)
    l3, l2 = _mesh_edges(mesh)
    rel = np.abs(l3 - l2) / l2
    assert rel.max() < 2e-6
    assert np.abs(l3 - l2).max() < 2e-8
    coarse = export.build_mesh(real_small_result, rulings=201)
    l3c, l2c = _mesh_edges(coarse)
    ratio = (np.abs(l3c - l2c) / l2c).max() / rel.max()
    assert 3.0 < ratio < 5.0  # second order in the ruling spacing


def test_planar_map_is_rigid():
    # The map used for the planar end pieces: flat plane -> tangent plane of a ruling.
    r = make_quarter_circle_result(width_left=0.5, width_right=0.5)
    cfg = r.solution
    f = cfg.fields
    side = cfg.right
    layout = export._side_layout(cfg, side, np.array([0, len(f.s) - 1]))
    assert len(layout.planar_start) == 0  # perpendicular rulings reach everything
    # Planar map of the end ruling: an isometry onto the tangent plane.
    to3 = export._planar_map(cfg, side, 0)
    pts = f.crease_xy[0] + np.array([[0.1, 0.0], [0.3, -0.2], [1.0, 0.4]])
    q = to3(pts)
    d2 = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    d3 = np.linalg.norm(q[:, None] - q[None], axis=2)
    np.testing.assert_allclose(d3, d2, atol=1e-12)
    normal = np.cross(f.frame_xyz[0, 0], side.ruling_xyz[0])
    np.testing.assert_allclose((q - f.crease_xyz[0]) @ normal, 0, atol=1e-12)


def test_mesh_planar_pieces_of_real_result(real_small_result):
    mesh = export.build_mesh(real_small_result, rulings=101, segments=4)
    l3, l2 = _mesh_edges(mesh)
    assert np.max(np.abs(l3 - l2) / l2) < 1e-4
    if mesh.planar.any():
        tri = mesh.faces[mesh.planar]
        p = mesh.xyz[tri]
        for t in range(3):
            a, b = tri[:, t], tri[:, (t + 1) % 3]
            np.testing.assert_allclose(
                np.linalg.norm(mesh.xyz[a] - mesh.xyz[b], axis=1),
                np.linalg.norm(mesh.xy[a] - mesh.xy[b], axis=1),
                rtol=1e-9,
            )
        assert p.shape[1] == 3


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply"])
def test_write_mesh_files(tmp_path, synthetic_quarter_circle, suffix):
    path = tmp_path / f"sheet{suffix}"
    mesh = export.write_mesh(synthetic_quarter_circle, path, rulings=41, segments=3)
    assert mesh.path == path
    text = path.read_text(encoding="ascii")
    nv, nf = len(mesh.xyz), len(mesh.faces)
    if suffix == ".obj":
        lines = text.splitlines()
        v = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
        vt = [ln for ln in lines if ln.startswith("vt ")]
        faces = [ln for ln in lines if ln.startswith("f ")]
        assert v.shape == (nv, 3) and len(vt) == nv and len(faces) == nf
        np.testing.assert_allclose(v, mesh.xyz, atol=1e-9)
        idx = np.array([[int(t.split("/")[0]) for t in ln.split()[1:]] for ln in faces])
        assert idx.min() == 1 and idx.max() <= nv
    elif suffix == ".stl":
        assert text.startswith("solid ")
        assert text.rstrip().endswith("endsolid synthetic-quarter-circle")
        assert text.count("facet normal") == nf
        assert text.count("vertex ") == 3 * nf
    else:
        header, body = text.split("end_header\n")
        assert f"element vertex {nv}" in header and f"element face {nf}" in header
        rows = body.strip().splitlines()
        assert len(rows) == nv + nf
        assert all(row.startswith("3 ") for row in rows[nv:])


def test_write_mesh_rejects_unknown_suffix(tmp_path, synthetic_quarter_circle):
    with pytest.raises(ValueError, match="unknown mesh format"):
        export.write_mesh(synthetic_quarter_circle, tmp_path / "sheet.dxf")


# ---------------------------------------------------------------------------
# SVG
# ---------------------------------------------------------------------------


def _path_points(d: str) -> np.ndarray:
    nums = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", d)]
    return np.array(nums).reshape(-1, 2)


def test_pattern_svg(tmp_path, synthetic_quarter_circle):
    r = synthetic_quarter_circle
    path = export.write_pattern_svg(r, tmp_path / "pattern.svg", unit_mm=25.0)
    root = ET.parse(path).getroot()
    assert root.tag == f"{SVG}svg"
    width = float(root.get("width").removesuffix("mm"))
    height = float(root.get("height").removesuffix("mm"))
    vb = [float(x) for x in root.get("viewBox").split()]
    assert vb[2] == pytest.approx(width) and vb[3] == pytest.approx(height)
    # Sheet: x from 0 to 1.8, y from 0 to 1.8, plus 5 % margins, at 25 mm per unit.
    assert width == pytest.approx(1.8 * 1.1 * 25.0, abs=1e-3)
    layers = {g.get("id"): g for g in root.findall(f"{SVG}g")}
    assert set(layers) == {"outline", "crease", "rulings-left", "rulings-right"}
    for name, g in layers.items():
        assert g.get(f"{INKSCAPE}groupmode") == "layer"
        assert g.get(f"{INKSCAPE}label") == name
        assert g.findall(f"{SVG}path"), name
    outline = layers["outline"].find(f"{SVG}path").get("d")
    assert outline.rstrip().endswith("Z")
    # True scale: the crease's chord is sqrt(2) units.
    crease = _path_points(layers["crease"].find(f"{SVG}path").get("d"))
    assert len(crease) == 401
    chord = np.linalg.norm(crease[-1] - crease[0])
    assert chord == pytest.approx(math.sqrt(2) * 25.0, abs=1e-3)
    # Rulings (hinge lines) run from the crease to the edge: length = width.
    for side in ("left", "right"):
        segs = layers[f"rulings-{side}"].findall(f"{SVG}path")
        assert 35 <= len(segs) <= 40
        for seg in segs:
            p = _path_points(seg.get("d"))
            assert np.linalg.norm(p[1] - p[0]) == pytest.approx(0.8 * 25.0, abs=1e-3)
    # Seen as in the plots (y up): the flat point (1, 0) is at the bottom.
    assert crease[0][1] > crease[-1][1]


# ---------------------------------------------------------------------------
# FOLD
# ---------------------------------------------------------------------------


def _check_fold(data: dict, result) -> None:
    assert set(data) <= FOLD_KEYS
    assert data["file_spec"] == 1.1
    assert data["file_creator"] == "foldopt"
    assert data["frame_classes"] == ["creasePattern"]
    nv = len(data["vertices_coords"])
    ne = len(data["edges_vertices"])
    assert all(len(c) == 2 for c in data["vertices_coords"])
    assert len(data["edges_assignment"]) == ne and len(data["edges_foldAngle"]) == ne
    edges = np.array(data["edges_vertices"])
    assert edges.min() >= 0 and edges.max() < nv
    assert np.all(edges[:, 0] != edges[:, 1])
    assert len({tuple(sorted(e)) for e in data["edges_vertices"]}) == ne
    assert set(data["edges_assignment"]) <= {"B", "M", "V", "F"}
    for face in data["faces_vertices"]:
        assert len(face) >= 3 and min(face) >= 0 and max(face) < nv
    # Every edge of a face is a listed edge, and vice versa.
    listed = {tuple(sorted(e)) for e in data["edges_vertices"]}
    used = {
        tuple(sorted((a, b)))
        for face in data["faces_vertices"]
        for a, b in zip(face, face[1:] + face[:1], strict=True)
    }
    assert used == listed
    # A disc: V - E + F = 1 (inner faces only).
    assert nv - ne + len(data["faces_vertices"]) == 1
    # Faces counterclockwise.
    xy = np.array(data["vertices_coords"])
    for face in data["faces_vertices"]:
        x, y = xy[face, 0], xy[face, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) > 0
    # The crease: one V/M edge per grid interval, fold angle = gamma in degrees.
    a = np.array(data["edges_assignment"])
    angle = np.array(data["edges_foldAngle"])
    crease = np.isin(a, ["V", "M"])
    n = len(result.solution.fields.s)
    assert crease.sum() == n - 1
    gamma = np.degrees(result.solution.fields.gamma)
    assert np.all(np.abs(angle[crease]) <= gamma.max() + 1e-9)
    assert np.all(np.abs(angle[crease]) >= gamma.min() - 1e-9)
    assert np.all(angle[~crease] == 0)


def test_fold_file(tmp_path, synthetic_quarter_circle):
    r = synthetic_quarter_circle
    path = export.write_fold(r, tmp_path / "pattern.fold")
    data = json.loads(path.read_text())
    _check_fold(data, r)
    a = np.array(data["edges_assignment"])
    # Both flaps rise to +z (towards the binormal): a valley seen from +z.
    assert set(a[np.isin(a, ["V", "M"])]) == {"V"}
    assert np.allclose(np.array(data["edges_foldAngle"])[a == "V"], np.degrees(1.3))
    # Hinge rulings: 40 per side, minus the two end rulings, which bound the sheet.
    assert (a == "F").sum() == 2 * 38


def test_fold_file_real(tmp_path, real_small_result):
    data = json.loads(export.write_fold(real_small_result, tmp_path / "r.fold").read_text())
    _check_fold(data, real_small_result)


# ---------------------------------------------------------------------------
# The export command
# ---------------------------------------------------------------------------


@pytest.fixture()
def figures_app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    cli_figures.register(app)
    return app


def test_export_command(tmp_path, figures_app, synthetic_quarter_circle_h5):
    # the folders are made, as solve and plot make theirs
    mesh, svg, fold = tmp_path / "a" / "m.obj", tmp_path / "b" / "p.svg", tmp_path / "p.fold"
    res = CliRunner().invoke(
        figures_app,
        ["export", str(synthetic_quarter_circle_h5), "--mesh", str(mesh), "--pattern",
         str(svg), "--fold", str(fold), "--unit", "5", "--segments", "2"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert res.stdout.split() == [str(mesh), str(svg), str(fold)]
    assert mesh.read_text().count("\nf ") == 2 * 2 * 2 * 400
    assert ET.parse(svg).getroot().get("width").endswith("mm")
    json.loads(fold.read_text())
    assert "note:" not in res.stderr  # --unit given: the scale is the user's


def test_export_says_the_scale_of_a_nondimensional_pattern(tmp_path, figures_app,
                                                           synthetic_quarter_circle_h5):
    svg, mesh = tmp_path / "p.svg", tmp_path / "m.obj"
    res = CliRunner().invoke(figures_app, ["export", str(synthetic_quarter_circle_h5),
                                           "--pattern", str(svg)])
    assert res.exit_code == 0, res.output
    assert res.stdout.split() == [str(svg)]  # stdout: the files written, only
    assert res.stderr == ("note: the pattern is drawn at 10 mm a model unit (the result has "
                          "no units); --unit sets it\n")
    res = CliRunner().invoke(figures_app, ["export", str(synthetic_quarter_circle_h5),
                                           "--mesh", str(mesh)])
    assert res.exit_code == 0 and res.stderr == ""  # a mesh keeps the model's units


def test_export_of_a_result_with_units_is_true_size_without_a_note(tmp_path, figures_app):
    from foldopt.pipeline import run
    from foldopt.spec import spec_from_yaml
    from foldopt.store import write_result

    h5 = write_result(run(spec_from_yaml(
        "units: {length: mm}\ncrease: {kappa_g: 1/100, s: [0, 50*pi]}\nsheet: {width: 40}\n"
        "material: {name: polypropylene-0.25mm, gamma0: 90 deg}\n"
        "basis: {degree: 2, nodes: 16}\nsolver: {grid_points: 41}\n")), tmp_path / "pp.h5")
    svg = tmp_path / "pp.svg"
    res = CliRunner().invoke(figures_app, ["export", str(h5), "--pattern", str(svg)])
    assert res.exit_code == 0 and res.stderr == "", res.output
    width = float(ET.parse(svg).getroot().get("width").removesuffix("mm"))
    assert 140 < width < 160  # 140 mm across the sheet, and the margins


def test_export_command_errors(tmp_path, figures_app, synthetic_quarter_circle_h5):
    runner = CliRunner()
    res = runner.invoke(figures_app, ["export", str(synthetic_quarter_circle_h5)])
    assert res.exit_code == 2
    assert "nothing to export" in res.stderr
    res = runner.invoke(figures_app, ["export", str(tmp_path / "missing.h5"), "--mesh", "m.obj"])
    assert res.exit_code == 2
    assert "no such file" in res.stderr and "Traceback" not in res.output
    res = runner.invoke(
        figures_app, ["export", str(synthetic_quarter_circle_h5), "--mesh", "m.dxf"]
    )
    assert res.exit_code == 2 and ".obj" in res.stderr


def test_fold_leaves_out_crossing_rulings(synthetic_quarter_circle):
    r = synthetic_quarter_circle
    side = r.solution.right
    exit_xy = side.exit_xy.copy()
    exit_xy[[100, 130]] = exit_xy[[130, 100]]  # two rulings that now cross
    bad = dataclasses.replace(side, exit_xy=exit_xy)
    r2 = dataclasses.replace(r, solution=dataclasses.replace(r.solution, right=bad))
    with pytest.warns(export.CrossingRulingsWarning, match="right ruling"):
        data = export.fold_data(r2, rulings=None)
    _check_fold(data, r2)


SHIPPED = sorted(p for p in (Path(__file__).resolve().parents[1] / "configs").rglob("*.yaml")
                 if "study" not in p.name)


@pytest.mark.parametrize("config", SHIPPED, ids=lambda p: p.stem)
def test_the_mesh_of_every_shipped_config_covers_its_sheet_once(config):
    """The flat copy of the mesh tiles the sheet: its triangles' areas add up to the
    area of the sheet's outline (shoelace, independent of the triangulation), to the
    chord error of the grid. Triangles folded over each other (rulings crossing,
    e.g. a wrong ruling at an inflection) add area; a collapsed ruling leaves a gap.
    A closed crease's sheet is a band between two edge loops: its area is the sum of
    the loops' signed areas (outer minus inner)."""
    from foldopt.export import build_mesh, sheet_loops
    from foldopt.pipeline import run
    from foldopt.spec import load_spec

    spec = load_spec(config)
    if spec.creases is not None:  # several creases: a given fold (the flat mesh is the check)
        spec = load_spec(config, ["fold.mode=fixed", "basis.degree=2", "basis.nodes=16",
                                  "solver.grid_points=81"])
    result = run(spec)

    def signed(p):
        return 0.5 * (p[:, 0] @ np.roll(p[:, 1], -1) - p[:, 1] @ np.roll(p[:, 0], -1))

    if result.creases:  # several creases: the mesh of every strip, the pattern's outline
        from foldopt.export_pattern import build_pattern_mesh, pattern_outline

        mesh = build_pattern_mesh(result)
        loops = pattern_outline(result)  # closed: the inner and outer edge, both along s
        area = abs(signed(loops[0])) if len(loops) == 1 else \
            abs(signed(loops[1]) - signed(loops[0]))
    else:
        mesh = build_mesh(result)
        loops = sheet_loops(result.solution, closed=result.closed)
        assert len(loops) == (2 if result.closed else 1)
        area = abs(sum(signed(p) for p in loops))
    e1 = mesh.xy[mesh.faces[:, 1]] - mesh.xy[mesh.faces[:, 0]]
    e2 = mesh.xy[mesh.faces[:, 2]] - mesh.xy[mesh.faces[:, 0]]
    covered = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    assert covered == pytest.approx(area, rel=1e-3)


def test_export_of_a_result_that_did_not_converge_warns(tmp_path, figures_app,
                                                        synthetic_quarter_circle):
    """A fabricator may cut from the files: an unconverged result's export says so on
    stderr, and that a widening stopped short means a narrower sheet (the files are
    still written: they are what the result holds)."""
    from foldopt.store import write_result

    r = synthetic_quarter_circle
    message = ("time limit reached: the widening stopped at 0.0893 of the sheet's width; the "
               "fold written is the start of that solve there, a fold of that narrower sheet")
    stopped = dataclasses.replace(r, optimizer=dataclasses.replace(
        r.optimizer, success=False, message=message))
    path = write_result(stopped, tmp_path / "stopped.h5")
    res = CliRunner().invoke(figures_app, ["export", str(path), "--pattern",
                                           str(tmp_path / "p.svg")])
    assert res.exit_code == 0, res.output
    assert "did not converge" in res.stderr and "narrower sheet" in res.stderr
    assert "not the part to cut" in res.stderr
    assert (tmp_path / "p.svg").exists()
    grown = dataclasses.replace(r, optimizer=dataclasses.replace(
        r.optimizer, success=False, message="time limit reached: the pattern was grown one "
        "crease at a time and stopped with its first 3 of 5 creases; the fold written is "
        "of those"))
    res = CliRunner().invoke(figures_app, ["export", str(write_result(
        grown, tmp_path / "grown.h5")), "--pattern", str(tmp_path / "g.svg")])
    assert "fewer creases than the spec's" in res.stderr and "not the part to cut" in res.stderr
    res = CliRunner().invoke(figures_app, ["export", str(write_result(
        r, tmp_path / "ok.h5")), "--pattern", str(tmp_path / "q.svg")])
    assert "did not converge" not in res.stderr


def test_the_svg_crease_is_coloured_as_the_fold_file_assigns_it(tmp_path, figures_app,
                                                                synthetic_quarter_circle_h5):
    """One crease's SVG colours it as mountain (red) or valley (blue) seen from the side
    drawn, as the FOLD file assigns it and as a pattern of several creases colours
    them; it was red (the mountain colour) for the quarter circle, a valley."""
    from foldopt.export import MV_COLORS, SVG_NS

    svg, fold = tmp_path / "p.svg", tmp_path / "p.fold"
    res = CliRunner().invoke(figures_app, ["export", str(synthetic_quarter_circle_h5),
                                           "--pattern", str(svg), "--fold", str(fold)])
    assert res.exit_code == 0, res.output
    data = json.loads(fold.read_text())
    creased = [a for a in data["edges_assignment"] if a in ("M", "V")]
    mv = max(set(creased), key=creased.count)
    layer = next(g for g in ET.parse(svg).getroot().iter(f"{{{SVG_NS}}}g")
                 if g.get("id") == "crease")
    assert f"stroke:{MV_COLORS[mv]};" in layer.get("style")
