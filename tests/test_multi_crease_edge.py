"""Several creases at the edge: the result file (format 2), ``foldopt info``, the
exports (mesh, SVG, FOLD with its folded form) and the figures, and independent
checks of the folded pattern: every strip isometric to its flat strip, continuity
and the fold angle at every crease from the two tangent planes that meet there.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import PLEAT, cheap_spec
from typer.testing import CliRunner

from foldopt import h5format
from foldopt.cli import app
from foldopt.conventions import EXIT_EDGE
from foldopt.export import build_mesh, fold_data, write_fold, write_mesh, write_pattern_svg
from foldopt.export_pattern import build_pattern_mesh, pattern_fold_data
from foldopt.pipeline import run
from foldopt.result import arrivals_on, pattern_creases, strips
from foldopt.spec import parse_spec
from foldopt.store import read_result, write_result

DATA = Path(__file__).parent / "data"

@pytest.fixture(scope="module")
def pleat():
    return run(parse_spec(PLEAT))


@pytest.fixture(scope="module")
def pleat_h5(pleat, tmp_path_factory):
    return write_result(pleat, tmp_path_factory.mktemp("pleat") / "small_pleat.h5")


@pytest.fixture(scope="module")
def single():
    return run(parse_spec(cheap_spec("natural")))


# --- the result file -------------------------------------------------------------------


def test_pattern_file_is_format_2_with_a_group_per_crease_and_strip(pleat, pleat_h5):
    with h5py.File(pleat_h5, "r") as f:
        assert (int(f.attrs["format_version"]), int(f.attrs["format_version_minor"])) \
            == h5format.RESULT.version == (2, 2)
        assert int(f.attrs["crease_count"]) == 3
        assert sorted(f["creases"]) == ["0", "1", "2"]
        assert sorted(f["strips"]) == ["0", "1", "2", "3"]
        for k, c in enumerate(pleat.creases):
            g = f["creases"][str(k)]
            assert g.attrs["assignment"] == PLEAT["creases"]["assignment"][k]
            assert g.attrs["K"] == 20 and g.attrs["offset"] == pytest.approx(0.3 * k)
            for name in ("s", "kappa_g", "tau", "gamma", "crease_xyz", "frame_xyz"):
                np.testing.assert_array_equal(g["fields"][name][()],
                                              getattr(c.solution.fields, name))
        s1 = f["strips"]["1"]
        assert s1.attrs["kind"] == "between" and list(s1.attrs["bounded_by"]) == [0, 1]
        reached = s1["exit_through"][()] == EXIT_EDGE
        assert np.all(s1["exit_crease"][()][reached] == 1)
        assert np.all(s1["exit_s"][()][~reached] == -1)
        # the top-level energies are the pattern's
        assert f["energy"].attrs["total"] == pytest.approx(pleat.energy.total)


def test_pattern_file_reads_back(pleat, pleat_h5):
    back = read_result(pleat_h5)
    assert len(back.creases) == 3
    assert back.energy.total == pytest.approx(pleat.energy.total, rel=1e-15)
    assert back.baseline_energy.total == pytest.approx(pleat.baseline_energy.total, rel=1e-15)
    for a, b in zip(back.creases, pleat.creases, strict=True):
        assert (a.assignment, a.sign, a.K, a.gamma0) == (b.assignment, b.sign, b.K, b.gamma0)
        np.testing.assert_array_equal(a.solution.fields.gamma, b.solution.fields.gamma)
        np.testing.assert_array_equal(a.solution.right.exit_xyz, b.solution.right.exit_xyz)
    np.testing.assert_array_equal(back.solution.fields.tau, pleat.solution.fields.tau)


def test_pattern_status_and_shape_are_the_whole_patterns(pleat, pleat_h5):
    """Format 2.1: the shape numbers over every crease, against the arrays directly
    (unsigned fold angle, its mean by the trapezoid rule over all the creases' length);
    a valley crease is folded; the file holds the pattern's and each crease's numbers;
    the pattern is flat only when every crease is."""
    import dataclasses

    shape = pleat.shape()
    gammas = [np.abs(c.solution.fields.gamma) for c in pleat.creases]
    ss = [c.solution.fields.s for c in pleat.creases]
    taus = [np.abs(c.solution.fields.tau) for c in pleat.creases]
    assert shape["gamma_min"] == min(g.min() for g in gammas)
    assert shape["gamma_max"] == max(g.max() for g in gammas)
    mean = sum(np.trapezoid(g, s) for g, s in zip(gammas, ss, strict=True)) / sum(
        s[-1] - s[0] for s in ss)
    assert shape["gamma_mean"] == pytest.approx(mean, rel=1e-12)
    k = int(np.argmax([t.max() for t in taus]))
    assert shape["tau_max_abs"] == taus[k].max() and shape["tau_max_abs_crease"] == k
    assert shape["tau_max_abs_s"] == ss[k][np.argmax(taus[k])]
    valley = pleat.creases[1]
    assert valley.assignment == "V" and (valley.solution.fields.gamma < 0).all()
    assert valley.solution.folded.all() and not valley.solution.flat
    assert pleat.status == "folded"
    with h5py.File(pleat_h5, "r") as f:
        assert dict(f["shape"].attrs) == pytest.approx(shape)
        assert f.attrs["status"] == "folded"
        for c in pleat.creases:
            got = dict(f[f"creases/{c.index}/shape"].attrs)
            assert got["gamma_min"] == pytest.approx(np.abs(c.solution.fields.gamma).min())
    assert read_result(pleat_h5).shape() == pytest.approx(shape)

    def flattened(c):
        f = dataclasses.replace(c.solution.fields, gamma=np.zeros_like(c.solution.fields.gamma))
        return dataclasses.replace(c, solution=dataclasses.replace(c.solution, fields=f))

    one_flat = dataclasses.replace(pleat, creases=(flattened(pleat.creases[0]),
                                                   *pleat.creases[1:]))
    assert one_flat.status == "folded"  # crease 0 flat, the others folded
    all_flat = dataclasses.replace(pleat, creases=tuple(map(flattened, pleat.creases)))
    assert all_flat.status == "flat"


def test_single_crease_file_has_its_crease_as_creases_0(single, tmp_path):
    path = write_result(single, tmp_path / "one.h5")
    with h5py.File(path, "r") as f:
        assert int(f.attrs["crease_count"]) == 1
        for name in ("s", "tau", "gamma", "crease_xyz", "frame_xyz"):
            np.testing.assert_array_equal(f["creases"]["0"]["fields"][name][()],
                                          f["fields"][name][()])
        np.testing.assert_array_equal(f["strips"]["0"]["exit_xyz"][()],
                                      f["left"]["exit_xyz"][()])
        np.testing.assert_array_equal(f["strips"]["1"]["exit_xyz"][()],
                                      f["right"]["exit_xyz"][()])
        assert f["creases"]["0"].attrs["assignment"] in ("M", "V")
    back = read_result(path)
    assert back.creases == ()
    assert back.energy.total == single.energy.total


def test_a_format_1_5_file_written_by_the_old_code_still_reads():
    """``tests/data/result_v1_5.h5`` was written by foldopt at main 70fb351 (format 1.5):
    ``foldopt solve configs/quarter_circle_natural.yaml --set basis.degree=4
    --set solver.grid_points=41 -o tests/data/result_v1_5.h5``."""
    path = DATA / "result_v1_5.h5"
    with h5py.File(path, "r") as f:
        assert (int(f.attrs["format_version"]), int(f.attrs["format_version_minor"])) == (1, 5)
        assert "creases" not in f
        total = float(f["energy"].attrs["total"])
    r = read_result(path)
    assert r.creases == () and r.energy.total == total
    assert r.solution.fields.s.size == 41 and r.status == "folded"
    (c,) = pattern_creases(r)
    assert c.solution is r.solution
    assert [s.side for s in strips(r)] == ["left", "right"]
    data = fold_data(r)  # the exports of an old file: the folded form too
    assert data["file_frames"][0]["frame_classes"] == ["foldedForm"]


def test_info_prints_a_row_per_crease(pleat_h5):
    out = CliRunner().invoke(app, ["info", str(pleat_h5)], terminal_width=80)
    assert out.exit_code == 0, out.output
    rows = [line.split() for line in out.output.splitlines()
            if line.split()[:1] in (["0"], ["1"], ["2"])]
    assert [r[0] for r in rows] == ["0", "1", "2"]
    # crease, s range, closed, M/V, ...
    assert [r[1] for r in rows] == ["0..2", "0..2.3", "0..2.6"]
    assert [r[3] for r in rows] == ["M", "V", "M"]
    assert all(r[2] == "no" for r in rows)
    shares = [float(r[-2]) for r in rows]
    assert sum(shares) == pytest.approx(100.0, abs=0.2)


# --- independent checks of the folded pattern -----------------------------------------


def _edges(faces: np.ndarray) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def test_every_strip_is_isometric_to_its_flat_strip(pleat):
    """The edges of a fine mesh of each folded strip keep their flat lengths: to the
    mesh's chord error, which shrinks like the square of the ruling spacing."""
    cs = pattern_creases(pleat)
    for st in strips(pleat):
        errors = []
        for rulings in (21, 41):
            mesh = build_mesh(_one(pleat, cs[st.crease]), rulings=rulings, segments=8,
                              sides=(st.side,))
            e = _edges(mesh.faces)
            flat = np.linalg.norm(mesh.xy[e[:, 0]] - mesh.xy[e[:, 1]], axis=1)
            folded = np.linalg.norm(mesh.xyz[e[:, 0]] - mesh.xyz[e[:, 1]], axis=1)
            errors.append(np.max(np.abs(folded - flat) / flat))
        assert errors[1] < 2e-4, (st.index, errors)
        assert errors[1] < 0.5 * errors[0] or errors[1] < 1e-10, (st.index, errors)


def _one(result, crease):
    import dataclasses

    return dataclasses.replace(result, solution=crease.solution, baseline=crease.baseline,
                               creases=())


def _interp(s: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(at, s, values[:, j]) for j in range(values.shape[1])], axis=1)


def test_strips_meet_along_each_crease_at_its_fold_angle(pleat):
    """Where the rulings of strip k (from crease k) arrive at crease k + 1, their 3-D
    end points lie on crease k + 1 as placed in 3-D, and the angle between strip k's
    tangent plane and the tangent plane of the strip beyond (crease k + 1's right
    rulings) is crease k + 1's fold angle: gamma = pi - angle(U_L, U_R), the directions
    into either strip normal to the crease."""
    cs = pleat.creases
    for k in range(len(cs) - 1):
        a, b = cs[k].solution, cs[k + 1].solution
        reached = a.right.exit_through == EXIT_EDGE
        u, dist = arrivals_on(b.fields.crease_xy, b.fields.s, a.right.exit_xy[reached])
        # in the flat they arrive on crease k + 1 (the polyline of its samples: to its
        # chord sag h^2 kappa_g / 8)
        h = np.max(np.linalg.norm(np.diff(b.fields.crease_xy, axis=0), axis=1))
        assert dist.max() < 1.05 * h**2 * np.abs(b.fields.kappa_g).max() / 8 + 1e-12
        inside = (u > b.fields.s[0] + 0.05) & (u < b.fields.s[-1] - 0.05)
        u = u[inside]
        there = _interp(b.fields.s, b.fields.crease_xyz, u)
        gap = np.linalg.norm(a.right.exit_xyz[reached][inside] - there, axis=1)
        assert gap.max() < 1e-3, (k, gap.max())  # measured 4e-5, 3e-4 (degree 2, 41 points)
        T = _interp(b.fields.s, b.fields.frame_xyz[:, 0], u)
        T /= np.linalg.norm(T, axis=1, keepdims=True)

        def normal_part(d, T=T):
            d = d - np.einsum("ij,ij->i", d, T)[:, None] * T
            return d / np.linalg.norm(d, axis=1, keepdims=True)

        u_left = normal_part(-a.right.ruling_xyz[reached][inside])
        u_right = normal_part(_interp(b.fields.s, b.right.ruling_xyz, u))
        angle = np.arccos(np.clip(np.einsum("ij,ij->i", u_left, u_right), -1, 1))
        gamma = np.abs(np.interp(u, b.fields.s, b.fields.gamma))
        np.testing.assert_allclose(np.pi - angle, gamma, atol=1e-3,  # measured 8e-6, 6e-5
                                   err_msg=f"crease {k + 1}")


def test_one_crease_in_the_creases_spec_is_todays_single_crease(single):
    spec = cheap_spec("natural")
    spec["creases"] = {"count": 1}
    same = run(parse_spec(spec))
    assert same.creases == ()
    assert same.energy.total == single.energy.total
    np.testing.assert_array_equal(same.solution.tau_coeffs, single.solution.tau_coeffs)
    np.testing.assert_array_equal(same.solution.gamma_coeffs, single.solution.gamma_coeffs)
    np.testing.assert_array_equal(same.solution.fields.crease_xyz,
                                  single.solution.fields.crease_xyz)


# --- exports ---------------------------------------------------------------------------


def _fold_checks(data: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    (frame,) = data["file_frames"]
    assert frame["frame_classes"] == ["foldedForm"] and frame["frame_parent"] == 0
    v2, v3 = np.array(data["vertices_coords"]), np.array(frame["vertices_coords"])
    assert v2.shape[1] == 2 and v3.shape == (len(v2), 3)
    assert frame["edges_vertices"] == data["edges_vertices"]
    assert frame["faces_vertices"] == data["faces_vertices"]
    e = np.array(data["edges_vertices"])
    flat = np.linalg.norm(v2[e[:, 0]] - v2[e[:, 1]], axis=1)
    folded = np.linalg.norm(v3[e[:, 0]] - v3[e[:, 1]], axis=1)
    return flat, folded, v3


def _newell(points: np.ndarray) -> np.ndarray:
    n = np.sum(np.cross(points, np.roll(points, -1, axis=0)), axis=0)
    return n / np.linalg.norm(n)


def test_fold_file_keeps_every_edge_length_and_the_assignments(pleat, tmp_path):
    path = write_fold(pleat, tmp_path / "p.fold")
    data = json.loads(path.read_text())
    flat, folded, v3 = _fold_checks(data)
    assert np.max(np.abs(folded - flat) / flat) < 1e-3
    a = np.array(data["edges_assignment"])
    angle = np.array(data["edges_foldAngle"])
    assert set(a) == {"B", "F", "M", "V"}
    assert np.all(angle[a == "V"] > 0) and np.all(angle[a == "M"] < 0)
    # every crease's edges carry its assignment (the flat vertices lie on its samples)
    v2 = np.array(data["vertices_coords"])
    e = np.array(data["edges_vertices"])
    mid = 0.5 * (v2[e[:, 0]] + v2[e[:, 1]])
    for c in pleat.creases:
        f = c.solution.fields
        _, dist = arrivals_on(f.crease_xy, f.s, mid)
        on = (dist < 1e-3) & np.isin(a, ["M", "V"])
        assert on.sum() >= 20 and set(a[on]) == {c.assignment}, c.index
    # and the folded geometry agrees, face by face: seen from +z a valley brings the
    # two faces' top sides together, (n1 x n2) . e < 0 with face 1 left of e
    faces = data["faces_vertices"]
    left_of: dict[tuple[int, int], int] = {}
    for m, face in enumerate(faces):
        for p, q in zip(face, face[1:] + face[:1], strict=True):
            left_of[(p, q)] = m  # faces wind counterclockwise in the flat
    checked = 0
    for (p, q), kind in zip(map(tuple, e), a, strict=True):
        if kind not in "MV" or (p, q) not in left_of or (q, p) not in left_of:
            continue
        n1 = _newell(v3[faces[left_of[(p, q)]]])
        n2 = _newell(v3[faces[left_of[(q, p)]]])
        sign = np.cross(n1, n2) @ (v3[q] - v3[p])
        assert (sign < 0) == (kind == "V")
        checked += 1
    assert checked == int(np.isin(a, ["M", "V"]).sum())


def test_single_crease_fold_file_has_its_folded_form(single, tmp_path):
    data = json.loads(write_fold(single, tmp_path / "one.fold").read_text())
    flat, folded, _ = _fold_checks(data)
    assert np.max(np.abs(folded - flat) / flat) < 1e-3


def test_mesh_of_every_strip(pleat, tmp_path):
    mesh = write_mesh(pleat, tmp_path / "p.obj")
    assert set(np.unique(mesh.strip)) == {0, 1, 2, 3}
    again = build_pattern_mesh(pleat)
    np.testing.assert_array_equal(mesh.faces, again.faces)
    text = (tmp_path / "p.obj").read_text()
    assert text.count("\nf ") == len(mesh.faces)
    for suffix in (".stl", ".ply"):
        assert write_mesh(pleat, tmp_path / f"p{suffix}").path.stat().st_size > 0
    # the mesh maps flat points of the sheet into the folded sheet: crease 1's samples
    f = pleat.creases[1].solution.fields
    np.testing.assert_allclose(mesh.fold(f.crease_xy[5:-5]), f.crease_xyz[5:-5], atol=2e-3)


def test_svg_pattern_draws_creases_by_assignment(pleat, tmp_path):
    path = write_pattern_svg(pleat, tmp_path / "p.svg")
    ns = {"s": "http://www.w3.org/2000/svg"}
    root = ET.parse(path).getroot()
    layers = {g.get("id"): g for g in root.findall("s:g", ns)}
    assert set(layers) == {"outline", "mountain", "valley", "rulings"}
    assert [p.get("id") for p in layers["mountain"].findall("s:path", ns)] == \
        ["crease-0", "crease-2"]
    assert [p.get("id") for p in layers["valley"].findall("s:path", ns)] == ["crease-1"]
    assert len(layers["rulings"].findall("s:g", ns)) == 4


def test_pattern_figures(pleat, tmp_path):
    from foldopt.plots import plot_results

    written = plot_results([pleat], ["p"], tmp_path)
    assert sorted(p.name for p in written) == ["p_creases.png", "p_folded.png",
                                               "p_pattern.png"]
    assert all(p.stat().st_size > 10_000 for p in written)


def test_no_two_creases_are_drawn_alike(pleat):
    """The fields figure tells the creases apart by colour (mountain / valley), line
    style and, from the fifth crease on, a marker: up to 24 creases, even all of one
    assignment, never share all three (before, creases 0 and 4 were drawn alike)."""
    from foldopt.plots_pattern import crease_fields_figure, crease_line_style

    def look(kw):
        return kw["color"], kw["linestyle"], kw.get("marker", "")

    for assignment in (lambda i: "M", lambda i: "MV"[i % 2]):
        looks = [look(crease_line_style(i, assignment(i), 201)) for i in range(24)]
        assert len(set(looks)) == 24
    fig = crease_fields_figure(pleat)
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["crease 0 (mountain)", "crease 1 (valley)",
                                                "crease 2 (mountain)"]
    drawn = {(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in lines}
    assert len(drawn) == 3


def test_export_command_writes_every_file_and_refuses_dxf(pleat_h5, tmp_path):
    runner = CliRunner()
    files = [tmp_path / n for n in ("h.obj", "h.svg", "h.fold")]
    out = runner.invoke(app, ["export", str(pleat_h5), "--mesh", str(files[0]),
                              "--pattern", str(files[1]), "--fold", str(files[2])])
    assert out.exit_code == 0, out.output
    assert all(p.stat().st_size > 1000 for p in files)
    dxf = tmp_path / "h.dxf"
    out = runner.invoke(app, ["export", str(pleat_h5), "--mesh", str(tmp_path / "x.obj"),
                              "--dxf", str(dxf)])
    assert out.exit_code == 2 and "SVG" in out.output
    assert not dxf.exists() and not (tmp_path / "x.obj").exists()


#: Three concentric circles, a fold given (not solved: the exports only need a fold).
RINGS = {
    "name": "small_hat",
    "crease": {"kappa_g": 1, "s": [0, "2*pi"], "closed": True},
    "sheet": {"width": 0.15},
    "creases": {"count": 3, "family": "concentric", "spacing": 0.2},
    "material": {"K": 20, "gamma0": "pi/2"},
    "fold": {"mode": "fixed", "gamma": 0.8, "tau": 0},
    "basis": {"degree": 2, "nodes": 32},
    "solver": {"grid_points": 81},
}


@pytest.fixture(scope="module")
def rings():
    return run(parse_spec(RINGS))


def test_the_creases_figure_lines_up_concentric_loops_and_keeps_open_arc_lengths(rings,
                                                                                  pleat):
    """Concentric loops are each longer than the one inside: the creases figure draws
    them against how far each one's flat tangent has turned from its start (degrees),
    which concentric offsets share along their common normals, so every loop spans
    [0, 360] and, for circles, it is the polar angle; an open pattern keeps each
    crease's own arc length. The turn is exact for a loop that is not a circle too
    (``kappa_g = 1 + 0.3 cos 2s`` turns by ``s + 0.15 sin 2s``)."""
    from foldopt.plots_pattern import _turn_degrees, crease_fields_figure
    from foldopt.result import pattern_creases

    fig = crease_fields_figure(rings)
    lengths = []
    for line, c in zip(fig.axes[1].get_lines(), pattern_creases(rings), strict=True):
        x, s = np.asarray(line.get_xdata()), c.solution.fields.s
        assert x[0] == 0.0 and x[-1] == pytest.approx(360.0, abs=1e-12)
        xy = c.solution.fields.crease_xy  # the flat circle: the turn is the polar angle
        xy = xy - xy[:-1].mean(axis=0)  # about its centre
        turn = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
        np.testing.assert_allclose(np.degrees(np.abs(turn - turn[0])), x, atol=1e-4)
        lengths.append(s[-1] - s[0])
    assert lengths == sorted(lengths) and lengths[0] < lengths[-1]
    assert "tangent has turned" in fig.axes[1].get_xlabel()
    s = np.linspace(0.0, 2 * np.pi, 2001)
    np.testing.assert_allclose(_turn_degrees(s, 1 + 0.3 * np.cos(2 * s)),
                               np.degrees(s + 0.15 * np.sin(2 * s)), atol=1e-4)
    fig = crease_fields_figure(pleat)
    for line, c in zip(fig.axes[1].get_lines(), pattern_creases(pleat), strict=True):
        np.testing.assert_array_equal(line.get_xdata(), c.solution.fields.s)
    assert "own arc length" in fig.axes[1].get_xlabel()


def _shoelace(p: np.ndarray) -> float:
    return 0.5 * float(p[:, 0] @ np.roll(p[:, 1], -1) - p[:, 1] @ np.roll(p[:, 0], -1))


def test_concentric_mesh_and_fold_faces_tile_the_annulus(rings):
    """The flat mesh of every strip, and the FOLD file's faces, cover the annulus
    between radii 1 - 0.15 and 1 + 0.4 + 0.15 once (to the grid's chord error)."""
    area = np.pi * ((1.55) ** 2 - (0.85) ** 2)
    mesh = build_pattern_mesh(rings)
    tri = mesh.xy[mesh.faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    covered = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    assert covered == pytest.approx(area, rel=2e-3)
    data = pattern_fold_data(rings)
    v2 = np.array(data["vertices_coords"])
    faces = [v2[f] for f in data["faces_vertices"]]
    assert all(_shoelace(p) > 0 for p in faces)  # counterclockwise, none folded over
    assert sum(_shoelace(p) for p in faces) == pytest.approx(area, rel=2e-3)
    a = np.array(data["edges_assignment"])
    n = RINGS["solver"]["grid_points"] - 1  # segments per loop
    assert (a == "B").sum() == 2 * n  # the inner and the outer edge
    assert (a == "M").sum() == 2 * n and (a == "V").sum() == n  # M, V, M


def test_concentric_svg_has_two_outline_loops(rings, tmp_path):
    root = ET.parse(write_pattern_svg(rings, tmp_path / "r.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    outline = next(g for g in root.findall("s:g", ns) if g.get("id") == "outline")
    assert [p.get("id") for p in outline.findall("s:path", ns)] == ["outline-0", "outline-1"]


@pytest.mark.parametrize("config", ["bauhaus_hat.yaml", "curved_pleat.yaml"])
def test_a_sweep_over_the_count_of_the_shipped_patterns_is_valid(config, tmp_path):
    """``foldopt sweep configs/bauhaus_hat.yaml --grid creases.count=2,3,4,6`` (the
    issue's command) plans every point: the shipped configs leave the assignment to
    its default, which alternates whatever the count. An explicit list of the wrong
    length is refused in one line that says so, with nothing written."""
    spec = Path(__file__).resolve().parents[1] / "configs" / config
    runner = CliRunner()
    out = runner.invoke(app, ["sweep", str(spec), "--grid", "material.K=5,20,50",
                              "--grid", "creases.count=2,3,4,6", "--dry-run",
                              "--out", str(tmp_path / "a")])
    assert out.exit_code == 0, out.output
    assert "12 points" in out.output and "all specs valid" in out.output
    out = runner.invoke(app, ["sweep", str(spec), "--grid", "creases.count=2,3",
                              "--set", "creases.assignment=[M,V,M,V,M]",
                              "--out", str(tmp_path / "b")])
    assert out.exit_code == 2
    assert "creases.assignment" in out.output and "left out" in out.output
    assert not (tmp_path / "b").exists()


# --- bad input found only while solving -------------------------------------------------


@pytest.mark.parametrize(("spec", "message"), [
    # a closed crease that turns both ways (it closes: the curvature has 2-fold symmetry)
    ({"crease": {"kappa_g": "1 + 1.5*cos(2*s)", "s": [0, "2*pi"], "closed": True},
      "sheet": {"width": 0.05},
      "creases": {"count": 2, "family": "concentric", "spacing": 0.05}},
     "crease 0 has inflections (kappa_g = 0 at s = "),
    # arcs curving the other way, far apart: crease 1's rulings meet before crease 2
    ({"crease": {"kappa_g": -0.5, "s": [0, 2]}, "sheet": {"width": 0.3},
      "creases": {"count": 3, "family": "parallel", "spacing": 0.8}},
     "creases 1 and 2: only "),
])
def test_a_pattern_that_cannot_fold_is_refused_in_one_line(spec, message, tmp_path):
    """Exit 2, one line naming the creases and what to change, nothing written (these
    were a traceback and exit 1)."""
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps({"name": "bad", "material": {"K": 50, "gamma0": "pi/2"},
                                **spec}))
    out = CliRunner().invoke(app, ["solve", str(path), "-o", str(tmp_path / "bad.h5"), "-q"])
    assert out.exit_code == 2, out.output
    assert message in out.output and "Traceback" not in out.output
    assert not (tmp_path / "bad.h5").exists()


def test_spacing_refusals_say_what_a_spacing_is():
    """``creases.spacing`` lists one value per gap between neighbouring creases; a zero
    spacing is named as given."""
    from foldopt.spec import SpecError

    base = {**PLEAT, "creases": {**PLEAT["creases"]}}
    with pytest.raises(SpecError, match=r"one value per gap between neighbouring creases \(2\)"):
        parse_spec({**base, "creases": {**base["creases"], "spacing": [0.3]}})
    with pytest.raises(SpecError, match=r"every spacing must be > 0, got 0$"):
        parse_spec({**base, "creases": {**base["creases"], "spacing": 0}})


def test_the_summary_names_each_creases_K_where_they_differ(pleat_h5, tmp_path):
    out = CliRunner().invoke(app, ["info", str(pleat_h5)])
    assert "K = 20  gamma0 = 1.5708" in out.output
    spec = {**PLEAT, "creases": {**PLEAT["creases"], "K": [10, 20, 30]}}
    res = run(parse_spec(spec))
    path = write_result(res, tmp_path / "k.h5")
    out = CliRunner().invoke(app, ["info", str(path)])
    assert "K = 10, 20, 30 (creases 0..2)" in out.output
