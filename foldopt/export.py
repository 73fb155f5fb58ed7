"""Workshop files from a :class:`~foldopt.result.Result`: meshes, SVG patterns, FOLD.

Everything here is built from the result's arrays alone (numpy + stdlib):

- :func:`build_mesh` / :func:`write_mesh`: the folded sheet as a triangle
  mesh (``.obj``, ``.stl``, ``.ply``, all ASCII), triangulated along the
  rulings, with the flat copy of every vertex (the same mesh unfolded).
- :func:`write_pattern_svg`: the flat crease pattern at true scale, one
  Inkscape layer each for the outline, the crease and the rulings of each side.
- :func:`write_pattern_dxf`: the same pattern as a DXF drawing in millimetres
  (ezdxf), with the same layers, for laser cutters and CAD.
- :func:`write_fold`: the crease pattern as a FOLD 1.1 file.

Units. A result with units (a spec with ``units``) is drawn at its real
size: the functions take it in its physical units
(:func:`foldopt.result.in_physical_units`), so coordinates are in the spec's
length unit; the SVG and the DXF are in millimetres, the FOLD file and the
meshes in the spec's unit, and every file says which. A nondimensional
result is drawn at ``unit_mm`` millimetres per model unit (SVG, DXF) or in
model units (FOLD ``frame_unit: "unit"``, meshes).

Geometry. The ruled part of a side is ``crease + v * ruling`` for
``0 <= v <= v_exit`` (folded with ``crease_xyz``/``ruling_xyz``, flat with
``crease_xy``/``ruling_xy``). Its flat boundary is walked with one parameter
``p``: ``0..1`` along the start end segment ``crease[0] -> edge[0]``,
``1..2`` along the edge ``edge_xy``, ``2..3`` along the end segment
``edge[-1] -> crease[-1]``. The ruling exits are monotone in ``p``; what lies
between the first ruling and the start end segment (and between the last
ruling and the end segment) is reached by no ruling and stays planar: folded,
it lies in the tangent plane along that extreme ruling.
"""

from __future__ import annotations

import json
import math
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from foldopt.paths import atomic_path
from foldopt.result import (
    EXIT_END,
    EXIT_START,
    SIDES,
    Configuration,
    Result,
    SideResult,
    in_physical_units,
    length_unit,
    pattern_creases,
    valley_along,
)
from foldopt.units import FOLD_UNITS, LENGTH_UNITS

#: Millimetres per model unit of a nondimensional result, by default.
DEFAULT_UNIT_MM = 10.0

MESH_FORMATS = (".obj", ".stl", ".ply")

#: Default number of rulings per side drawn as hinge lines (SVG, FOLD).
HINGE_RULINGS = 40


def ruling_indices(n: int, count: int | None, *, closed: bool = False) -> np.ndarray:
    """Indices of ``count`` rulings spread evenly over ``n`` grid points (ends included).

    ``None`` (or ``count >= n``) selects every grid point. ``closed``: the grid is one
    loop whose last point is its first, so the indices are spread evenly around the
    loop over ``0 .. n - 2`` (the last point is the first: it is never selected).
    """
    if closed:
        loop = n - 1
        if count is None or count >= loop:
            return np.arange(loop)
        if count < 3:
            raise ValueError(f"need at least 3 rulings around a closed crease, got {count}")
        return np.unique(np.round(np.linspace(0, loop, count + 1)[:-1]).astype(int))
    if count is None or count >= n:
        return np.arange(n)
    if count < 2:
        raise ValueError(f"need at least 2 rulings, got {count}")
    return np.unique(np.round(np.linspace(0, n - 1, count)).astype(int))


# ---------------------------------------------------------------------------
# Flat boundary of one side
# ---------------------------------------------------------------------------


def _exit_parameters(fields, side: SideResult) -> np.ndarray:
    """Boundary parameter ``p`` (see module doc) of every ruling's exit point."""
    c0, c1 = fields.crease_xy[0], fields.crease_xy[-1]
    edge = side.edge_xy
    n_edge = len(edge)
    exits = side.exit_xy
    p = np.empty(len(exits))

    start = side.exit_through == EXIT_START
    end = side.exit_through == EXIT_END
    along = ~(start | end)

    len0 = np.linalg.norm(edge[0] - c0)
    len1 = np.linalg.norm(edge[-1] - c1)
    p[start] = np.linalg.norm(exits[start] - c0, axis=1) / max(len0, 1e-300)
    p[end] = 3.0 - np.linalg.norm(exits[end] - c1, axis=1) / max(len1, 1e-300)

    if np.any(along):
        # Nearest point on the edge polyline, as a fractional sample index.
        p[along] = 1.0 + _nearest_on_segments(exits[along], edge[:-1], edge[1:]) / max(
            n_edge - 1, 1)
    return p


def _nearest_on_segments(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each point ``q[k]``, ``j + t``: its nearest point lies on segment ``j`` (from
    ``a[j]`` to ``b[j]``) at the fraction ``t`` of its length."""
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    q = q[:, None, :]
    t = np.clip(np.einsum("kij,ij->ki", q - a[None], ab) / ab2[None], 0.0, 1.0)
    dist = np.linalg.norm(q - (a[None] + t[..., None] * ab[None]), axis=2)
    j = np.argmin(dist, axis=1)
    return j + t[np.arange(len(j)), j]


def _loop_parameters(side: SideResult) -> np.ndarray:
    """Closed crease: where every ruling exits on its side's edge loop, in edge samples.

    The edge of a closed crease is a loop (``edge_xy[-1]`` is ``edge_xy[0]``) of
    ``M = n - 1`` samples; the exit of ruling ``i`` is at ``p_i``, ``k <= p_i < k + 1``
    on the segment from sample ``k`` to ``k + 1`` (mod ``M``), unwrapped along the
    crease so that rulings that do not cross have non-decreasing ``p``, and the
    ruling at ``s1`` (the one at ``s0``) exits at ``p_0 + M``.
    """
    edge = side.edge_xy[:-1]
    loop = len(edge)
    frac = np.mod(_nearest_on_segments(side.exit_xy, edge, np.roll(edge, -1, axis=0)), loop)
    return np.unwrap(frac, period=loop)


class CrossingRulingsWarning(UserWarning):
    """Some rulings of a result cross inside the flat sheet and were left out."""


def _non_crossing(selected: np.ndarray, p: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The selected rulings that cross no earlier kept one.

    Two rulings (chords of the flat sheet from the crease to the boundary)
    cross exactly when their order along the crease differs from the order of
    their exits along the boundary, so the kept ones have non-decreasing ``p``.
    """
    keep, last = [], -np.inf
    for i in selected:
        if p[i] >= last - tol:
            keep.append(i)
            last = max(last, p[i])
    return np.array(keep, dtype=int)


@dataclass(frozen=True)
class _SideLayout:
    """Flat faces of one side between consecutive selected rulings."""

    polygons: list[np.ndarray]  # each (k, 2), flat vertices in boundary order
    planar_start: np.ndarray  # (k, 2) polygon reached by no ruling at s0 (may be empty)
    planar_end: np.ndarray  # same at s1


def _dedupe(poly: np.ndarray, tol: float) -> np.ndarray:
    """Drop consecutive (cyclic) duplicate points of a polygon."""
    if len(poly) == 0:
        return poly
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(poly, axis=0), axis=1) > tol
    poly = poly[keep]
    while len(poly) > 1 and np.linalg.norm(poly[-1] - poly[0]) <= tol:
        poly = poly[:-1]
    return poly


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _scale(config: Configuration) -> float:
    pts = np.concatenate([config.fields.crease_xy, config.left.edge_xy, config.right.edge_xy])
    return float(np.ptp(pts, axis=0).max()) or 1.0


def _warn_crossing(f, selected: np.ndarray, kept: np.ndarray, name: str) -> None:
    if len(kept) == len(selected):
        return
    dropped = np.setdiff1d(selected, kept)
    where = ", ".join(f"{f.s[i]:.4g}" for i in dropped[:8])
    more = " ..." if len(dropped) > 8 else ""
    warnings.warn(
        CrossingRulingsWarning(
            f"{len(dropped)} {name + ' ' if name else ''}ruling(s) cross other rulings "
            f"inside the flat sheet and were left out (at s = {where}{more}); "
            "the ruling field is not valid there"
        ),
        stacklevel=4,
    )


def _side_layout(
    config: Configuration, side: SideResult, selected: np.ndarray, *, name: str = "",
    closed: bool = False,
) -> _SideLayout:
    """Cut one side's flat sheet along the selected rulings.

    Returns the polygons between consecutive selected rulings (and the two
    end pieces, which reach to the end segments), each as crease samples from
    ruling A to ruling B, B's exit, the boundary back to A's exit.

    ``closed``: the crease is a loop (the grid's last point is its first) and the
    side a band with no ends: the cut lines are the selected rulings alone
    (indices below ``n - 1``, see :func:`ruling_indices`), the last polygon runs
    from the last of them round to the first, and every polygon's points at the
    seam are the very points at ``s0`` (the seam is no cut). No planar pieces.
    """
    f = config.fields
    n = len(f.s)
    tol = 1e-9 * _scale(config)
    selected = np.asarray(selected)
    empty = np.empty((0, 2))
    if closed:
        loop = n - 1
        selected = selected[selected < loop]
        p_exit = _loop_parameters(side)
        kept = _non_crossing(selected, p_exit)
        # the last rulings must not cross the first one either (its exit is p_0 + M)
        kept = kept[p_exit[kept] <= p_exit[kept[0]] + loop + tol]
        _warn_crossing(f, selected, kept, name)
        laps = np.arange(math.floor(p_exit[kept].min() / loop) - 1,
                         math.ceil(p_exit[kept].max() / loop) + 2)
        edge_p = (np.arange(loop)[None, :] + loop * laps[:, None]).ravel()
        edge_xy = np.tile(side.edge_xy[:loop], (len(laps), 1))
        idx = np.concatenate([kept, [kept[0] + loop]])
        par = np.concatenate([p_exit[kept], [p_exit[kept[0]] + loop]])
        pts = side.exit_xy[idx % loop]

        def crease(a: int, b: int) -> np.ndarray:
            return f.crease_xy[np.arange(a, b + 1) % loop]
    else:
        p_exit = _exit_parameters(f, side)
        kept = _non_crossing(selected, p_exit)
        _warn_crossing(f, selected, kept, name)
        selected = kept
        edge_p = 1.0 + np.arange(len(side.edge_xy)) / max(len(side.edge_xy) - 1, 1)
        edge_xy = side.edge_xy
        # Cut lines: the start end segment (p = 0 at crease[0]), the selected
        # rulings, the end end segment (p = 3 at crease[-1]).
        idx = np.concatenate([[0], selected, [n - 1]])
        pts = np.concatenate([f.crease_xy[:1], side.exit_xy[selected], f.crease_xy[-1:]])
        par = np.concatenate([[0.0], p_exit[selected], [3.0]])

        def crease(a: int, b: int) -> np.ndarray:
            return f.crease_xy[a : b + 1]

    polygons = []
    for k in range(len(idx) - 1):
        ia, ib = idx[k], idx[k + 1]
        pa, pb = par[k], par[k + 1]
        inside = (edge_p > pa + 1e-12) & (edge_p < pb - 1e-12)
        boundary = edge_xy[inside][::-1]
        poly = np.concatenate([crease(ia, ib), pts[k + 1 : k + 2], boundary, pts[k : k + 1]])
        polygons.append(_dedupe(poly, tol))
    if closed:
        return _SideLayout(polygons=polygons, planar_start=empty, planar_end=empty)

    def usable(poly):
        return poly if len(poly) >= 3 and abs(_area(poly)) > tol**2 else np.empty((0, 2))

    return _SideLayout(
        polygons=polygons,
        planar_start=usable(polygons[0]) if selected[0] == 0 else empty,
        planar_end=usable(polygons[-1]) if selected[-1] == n - 1 else empty,
    )


def _planar_map(config: Configuration, side: SideResult, i: int):
    """Isometry of the flat plane onto the folded tangent plane along ruling ``i``.

    The tangent plane along a ruling is spanned by the ruling and the crease
    tangent. Orthonormal frames (ruling, the tangent's part normal to it)
    flat and folded make the map exactly rigid; the flat tangent is the
    ruling turned back by ``beta``.
    """
    f = config.fields
    d2, d3 = side.ruling_xy[i], side.ruling_xyz[i]
    ang = -side.sigma * side.beta[i]
    ca, sa = math.cos(ang), math.sin(ang)
    t2 = np.array([ca * d2[0] - sa * d2[1], sa * d2[0] + ca * d2[1]])
    t3 = f.frame_xyz[i, 0]
    e2 = t2 - (t2 @ d2) * d2
    e3 = t3 - (t3 @ d3) * d3
    basis2 = np.stack([d2, e2 / np.linalg.norm(e2)])
    basis3 = np.stack([d3, e3 / np.linalg.norm(e3)])
    c2, c3 = f.crease_xy[i], f.crease_xyz[i]

    def to3(xy: np.ndarray) -> np.ndarray:
        coef = (np.asarray(xy) - c2) @ basis2.T
        return c3 + coef @ basis3

    return to3


# ---------------------------------------------------------------------------
# Triangle mesh of the folded sheet
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh of the folded sheet and its flat copy.

    ``xyz[k]`` (folded) and ``xy[k]`` (flat) are the same material point;
    ``faces`` index both. ``side[f]`` is 0 (left) or 1 (right) per face,
    ``planar[f]`` marks faces of the planar pieces no ruling reaches.
    """

    xyz: np.ndarray
    xy: np.ndarray
    faces: np.ndarray
    side: np.ndarray
    planar: np.ndarray
    path: Path | None = None
    #: several creases: the strip of each face (:func:`foldopt.result.strips`), else None
    strip: np.ndarray | None = None

    def fold(self, xy: np.ndarray) -> np.ndarray:
        """The folded position of flat points ``xy`` (k, 2) of the sheet: linear in the
        flat triangle that holds each (the nearest one, extrapolated, for a point just
        outside the mesh, such as a sample of a convex edge between two rulings)."""
        from scipy.spatial import cKDTree

        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        tri = self.xy[self.faces]  # (F, 3, 2)
        tree = cKDTree(tri.mean(axis=1))
        _, cand = tree.query(xy, k=min(24, len(self.faces)))
        cand = np.atleast_2d(cand).reshape(len(xy), -1)
        a, b, c = (tri[cand, i] for i in range(3))  # (k, m, 2)
        v0, v1, v2 = b - a, c - a, xy[:, None, :] - a
        d00, d01, d11 = (np.einsum("kmi,kmi->km", x, y) for x, y in
                         ((v0, v0), (v0, v1), (v1, v1)))
        d20, d21 = np.einsum("kmi,kmi->km", v2, v0), np.einsum("kmi,kmi->km", v2, v1)
        den = d00 * d11 - d01 * d01
        den = np.where(den == 0, np.inf, den)
        w1 = (d11 * d20 - d01 * d21) / den
        w2 = (d00 * d21 - d01 * d20) / den
        w0 = 1.0 - w1 - w2
        best = np.argmax(np.minimum(np.minimum(w0, w1), w2), axis=1)
        rows = np.arange(len(xy))
        f = self.faces[cand[rows, best]]
        w = np.stack([w0[rows, best], w1[rows, best], w2[rows, best]], axis=1)
        return np.einsum("ki,kij->kj", w, self.xyz[f])


def build_mesh(
    result: Result,
    *,
    rulings: int | None = None,
    segments: int = 8,
    planar: bool = True,
    configuration: str = "solution",
    sides: tuple[str, ...] = SIDES,
) -> Mesh:
    """Triangulate both sides (or ``sides``) of the folded sheet along the rulings.

    Each selected ruling (``rulings`` of them, default every grid point)
    carries ``segments + 1`` vertices at ``v = k / segments * v_exit``; the
    strips between consecutive rulings are split into two triangles per cell.
    The crease vertices are shared by the two sides. With ``planar``, the end
    pieces no ruling reaches are added as fans, placed in the tangent plane of
    their extreme ruling.

    A closed crease (``result.closed``) has no ends and no end pieces: the rulings
    are spread around the loop (:func:`ruling_indices` with ``closed``) and the last
    strip joins the last ruling to the first, so the mesh closes on itself with no
    seam: the vertices at ``s1`` are those at ``s0``.
    """
    if segments < 1:
        raise ValueError(f"segments must be >= 1, got {segments}")
    config: Configuration = getattr(result, configuration)
    f = config.fields
    n = len(f.s)
    closed = bool(result.closed)
    sel = ruling_indices(n, rulings, closed=closed)
    m = len(sel)
    k = np.arange(segments + 1) / segments
    # the strips: from ruling i to ruling i + 1 (and round from the last to the first)
    first = np.arange(m if closed else m - 1)
    second = (first + 1) % m

    xyz = [f.crease_xyz[sel]]
    xy = [f.crease_xy[sel]]
    faces, face_side, face_planar = [], [], []
    offset = m
    scale = _scale(config)
    for side_id, name in enumerate(SIDES):
        if name not in sides:
            continue
        side = config.side(name)
        v = side.v_exit[sel][:, None] * k[None, 1:]  # (m, segments)
        pts3 = f.crease_xyz[sel][:, None] + v[..., None] * side.ruling_xyz[sel][:, None]
        pts2 = f.crease_xy[sel][:, None] + v[..., None] * side.ruling_xy[sel][:, None]
        xyz.append(pts3.reshape(-1, 3))
        xy.append(pts2.reshape(-1, 2))

        def vid(i, j, offset=offset):
            # vertex id of ruling i (in sel), segment j (0 = crease)
            return np.where(j == 0, i, offset + i * segments + (j - 1))

        ii, jj = np.meshgrid(np.arange(len(first)), np.arange(segments), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        a, b = vid(first[ii], jj), vid(second[ii], jj)
        c, d = vid(second[ii], jj + 1), vid(first[ii], jj + 1)
        tri = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        faces.append(tri)
        face_side.append(np.full(len(tri), side_id))
        face_planar.append(np.zeros(len(tri), dtype=bool))
        offset += m * segments

        if planar and not closed:
            layout = _side_layout(config, side, np.array([0, n - 1]))
            for poly, i in ((layout.planar_start, 0), (layout.planar_end, n - 1)):
                if len(poly) < 3:
                    continue
                to3 = _planar_map(config, side, i)
                base = offset
                xy.append(poly)
                xyz.append(to3(poly))
                offset += len(poly)
                # Fan from the crease point (vertex 0 of the polygon).
                j = np.arange(1, len(poly) - 1)
                tri = np.stack([np.full(len(j), base), base + j, base + j + 1], axis=1)
                faces.append(tri)
                face_side.append(np.full(len(tri), side_id))
                face_planar.append(np.ones(len(tri), dtype=bool))

    xyz_all = np.concatenate(xyz)
    xy_all = np.concatenate(xy)
    tri = np.concatenate(faces)
    # Drop degenerate triangles (rulings of zero length at the ends).
    e1 = xy_all[tri[:, 1]] - xy_all[tri[:, 0]]
    e2 = xy_all[tri[:, 2]] - xy_all[tri[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    keep = area > 1e-14 * scale**2
    # Orient every triangle counterclockwise in the flat copy.
    tri = tri[keep]
    e1, e2 = e1[keep], e2[keep]
    cw = (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) < 0
    tri[cw] = tri[cw][:, [0, 2, 1]]
    return Mesh(
        xyz=xyz_all,
        xy=xy_all,
        faces=tri,
        side=np.concatenate(face_side)[keep],
        planar=np.concatenate(face_planar)[keep],
    )


def _unit_words(result: Result) -> str:
    """What the coordinates of ``result`` (as exported) are in."""
    unit = length_unit(result)
    return unit if unit else "model units (nondimensional)"


def _write_obj(mesh: Mesh, fh, name: str, units: str) -> None:
    fh.write(f"# foldopt folded sheet: {name}\n")
    fh.write(f"# units: {units}\n")
    fh.write("# v: folded position; vt: the same point on the flat sheet\n")
    fh.write(f"o {name}\n")
    for x, y, z in mesh.xyz:
        fh.write(f"v {x:.12g} {y:.12g} {z:.12g}\n")
    for u, v in mesh.xy:
        fh.write(f"vt {u:.12g} {v:.12g}\n")
    for a, b, c in mesh.faces + 1:
        fh.write(f"f {a}/{a} {b}/{b} {c}/{c}\n")


def _normals(mesh: Mesh) -> np.ndarray:
    p = mesh.xyz[mesh.faces]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    return np.divide(nrm, length, out=np.zeros_like(nrm), where=length > 0)


def _write_stl(mesh: Mesh, fh, name: str, units: str) -> None:
    # ASCII STL has no comments: a real unit goes on the solid's line
    if not units.startswith("model"):
        name = f"{name} units={units}"
    fh.write(f"solid {name}\n")
    for tri, nrm in zip(mesh.faces, _normals(mesh), strict=True):
        fh.write(f"  facet normal {nrm[0]:.9g} {nrm[1]:.9g} {nrm[2]:.9g}\n    outer loop\n")
        for x, y, z in mesh.xyz[tri]:
            fh.write(f"      vertex {x:.12g} {y:.12g} {z:.12g}\n")
        fh.write("    endloop\n  endfacet\n")
    fh.write(f"endsolid {name}\n")


def _write_ply(mesh: Mesh, fh, name: str, units: str) -> None:
    fh.write("ply\nformat ascii 1.0\n")
    fh.write(f"comment foldopt folded sheet: {name}\n")
    fh.write(f"comment units: {units}\n")
    fh.write("comment u v: the same point on the flat sheet\n")
    fh.write(f"element vertex {len(mesh.xyz)}\n")
    fh.write("property double x\nproperty double y\nproperty double z\n")
    fh.write("property double u\nproperty double v\n")
    fh.write(f"element face {len(mesh.faces)}\n")
    fh.write("property list uchar int vertex_indices\nend_header\n")
    for (x, y, z), (u, v) in zip(mesh.xyz, mesh.xy, strict=True):
        fh.write(f"{x:.12g} {y:.12g} {z:.12g} {u:.12g} {v:.12g}\n")
    for a, b, c in mesh.faces:
        fh.write(f"3 {a} {b} {c}\n")


def _safe_name(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "foldopt"


def write_mesh(
    result: Result,
    path: str | os.PathLike,
    *,
    rulings: int | None = None,
    segments: int = 8,
    planar: bool = True,
) -> Mesh:
    """Write the folded sheet as ``.obj``, ``.stl`` or ``.ply`` (ASCII, by suffix).

    Returns the :class:`Mesh` written, with the flat copy of its vertices
    (``Mesh.xy``; the OBJ and PLY files carry it too, as ``vt`` / ``u v``).
    Coordinates are in the result's length unit (model units without one);
    the file says which (a comment, or ``units=`` on STL's ``solid`` line).
    """
    path = Path(path)
    result = in_physical_units(result)
    suffix = path.suffix.lower()
    writers = {".obj": _write_obj, ".stl": _write_stl, ".ply": _write_ply}
    if suffix not in writers:
        raise ValueError(
            f"{path}: unknown mesh format {suffix!r}; use one of {', '.join(MESH_FORMATS)}"
        )
    if result.creases:
        from foldopt.export_pattern import build_pattern_mesh

        mesh = build_pattern_mesh(result, rulings=rulings, segments=segments, planar=planar)
    else:
        mesh = build_mesh(result, rulings=rulings, segments=segments, planar=planar)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="ascii", newline="\n") as fh:
        writers[suffix](mesh, fh, _safe_name(result.name), _unit_words(result))
    return Mesh(mesh.xyz, mesh.xy, mesh.faces, mesh.side, mesh.planar, path, mesh.strip)


# ---------------------------------------------------------------------------
# SVG crease pattern
# ---------------------------------------------------------------------------

SVG_NS = "http://www.w3.org/2000/svg"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"

#: Mountain and valley colours (the usual origami ones: red mountain, blue valley), of
#: the crease in every crease pattern (one crease or several) and the pattern figures.
MV_COLORS = {"M": "#d00000", "V": "#0050d0"}
#: What ``M`` and ``V`` stand for (legends).
MV_WORDS = {"M": "mountain", "V": "valley"}

_SVG_STYLE = {
    "outline": "fill:none;stroke:#000000;stroke-width:{w}",
    # twice the other lines: its colour (a valley's blue) is near the left rulings'
    "crease": "fill:none;stroke:{c};stroke-width:0.5",
    "rulings-left": "fill:none;stroke:#0072b2;stroke-width:{w};stroke-dasharray:{d}",
    "rulings-right": "fill:none;stroke:#e69f00;stroke-width:{w};stroke-dasharray:{d}",
    # a drawn crease's drawn points, over the fitted crease: thin, dotted, a reference
    "drawn-curve": "fill:none;stroke:#5e2a84;stroke-width:0.1;stroke-dasharray:0.5,0.35",
}


def sheet_outline(config: Configuration) -> np.ndarray:
    """Closed flat outline of the sheet of an open crease: left edge, end, right edge
    back, start (:func:`sheet_loops` for any crease)."""
    f = config.fields
    return np.concatenate(
        [f.crease_xy[:1], config.left.edge_xy, f.crease_xy[-1:], config.right.edge_xy[::-1]]
    )


def sheet_loops(config: Configuration, *, closed: bool = False) -> list[np.ndarray]:
    """The flat sheet's boundary as closed loops (the last point is not repeated).

    An open crease: one loop, :func:`sheet_outline`. A closed crease: the sheet is a
    band with two edges and no ends, so two loops, the left edge (forward) and the
    right edge (backward), walked as the open outline walks them. Either way the
    loops are oriented alike, so the sum of their signed (shoelace) areas is the
    signed area of the sheet: ``inside - outside`` for the band of a closed crease.
    """
    if not closed:
        return [sheet_outline(config)]
    return [config.left.edge_xy[:-1], config.right.edge_xy[:-1][::-1]]


def _d_loops(loops: list[np.ndarray], d_poly) -> str:
    return " ".join(d_poly(loop, True) for loop in loops)


def pattern_scale(result: Result, unit_mm: float | None = None) -> tuple[Result, float, str]:
    """``(result to draw, millimetres per its length unit, what that unit is)``.

    A result with units is drawn in its physical units at true size
    (``unit_mm`` must then be None); a nondimensional one at ``unit_mm``
    (default :data:`DEFAULT_UNIT_MM`) millimetres per model unit.
    """
    drawn = in_physical_units(result)
    unit = length_unit(drawn)
    if unit is not None:
        if unit_mm is not None:
            raise ValueError(f"the result has real sizes (in {unit}); its pattern is drawn at "
                             f"true size, so leave out the millimetres per unit")
        return drawn, LENGTH_UNITS[unit] * 1e3, unit
    unit_mm = DEFAULT_UNIT_MM if unit_mm is None else unit_mm
    if not unit_mm > 0:
        raise ValueError(f"unit_mm must be > 0, got {unit_mm}")
    return drawn, float(unit_mm), "model unit"


def _pattern_lines(config: Configuration, rulings: int | None, closed: bool = False):
    """The pattern's polylines: the outline loops (:func:`sheet_loops`), the crease
    (a closed crease's last point, its first, left out: it is a loop) and the rulings
    of each side."""
    f = config.fields
    sel = ruling_indices(len(f.s), rulings, closed=closed)
    tol = 1e-9 * _scale(config)
    lines = {}
    for name in SIDES:
        side = config.side(name)
        lines[name] = [(i, np.stack([f.crease_xy[i], side.exit_xy[i]]))
                       for i in sel if side.v_exit[i] > tol]
    crease = f.crease_xy[:-1] if closed else f.crease_xy
    return sheet_loops(config, closed=closed), crease, lines


def write_pattern_svg(
    result: Result,
    path: str | os.PathLike,
    *,
    unit_mm: float | None = None,
    rulings: int | None = HINGE_RULINGS,
    margin: float = 0.05,
) -> Path:
    """Write the flat crease pattern as a true-scale SVG.

    ``width``/``height`` are given in mm and the ``viewBox`` in mm too (one
    SVG user unit is one millimetre), so shown or printed at 100 % the
    pattern has its true size: a result with units at its real size (see
    :func:`pattern_scale`), a nondimensional one at ``unit_mm`` millimetres
    per model unit (default 10). Seen from the same side as the plots (y up;
    the SVG's y axis is flipped). Layers (Inkscape): ``outline``, ``crease``,
    ``rulings-left``, ``rulings-right``; rulings are the hinge lines,
    ``rulings`` per side (dashed). A closed crease's outline path has two closed
    subpaths (the inner and the outer edge) and its crease path is one closed
    loop (``Z``: no seam). A drawn crease (``result.curve``) has one more layer,
    ``drawn-curve``, over the crease: the drawn points it was fitted to (thin,
    dotted, so that the fitted crease shows round it: a reference for the eye,
    not a line to cut or score).
    """
    if result.creases:
        from foldopt.export_pattern import write_pattern_svg as several

        return several(result, path, unit_mm=unit_mm, rulings=rulings, margin=margin)
    result, unit_mm, unit = pattern_scale(result, unit_mm)
    path = Path(path)
    config = result.solution
    closed = bool(result.closed)
    loops, crease, ruling_lines = _pattern_lines(config, rulings, closed)
    outline = np.concatenate(loops)
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    pad = margin * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    width, height = (hi - lo) * unit_mm

    def tr(p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        return np.stack([(p[:, 0] - lo[0]) * unit_mm, (hi[1] - p[:, 1]) * unit_mm], axis=1)

    def d_poly(p: np.ndarray, close: bool = False) -> str:
        q = tr(p)
        d = "M " + " L ".join(f"{x:.4f},{y:.4f}" for x, y in q)
        return d + (" Z" if close else "")

    ET.register_namespace("", SVG_NS)
    ET.register_namespace("inkscape", INKSCAPE_NS)
    svg = ET.Element(
        f"{{{SVG_NS}}}svg",
        {
            "width": f"{width:.4f}mm",
            "height": f"{height:.4f}mm",
            "viewBox": f"0 0 {width:.4f} {height:.4f}",
            "version": "1.1",
        },
    )
    title = ET.SubElement(svg, f"{{{SVG_NS}}}title")
    scale = "true size" if unit != "model unit" else f"1 model unit = {unit_mm:g} mm"
    title.text = f"foldopt crease pattern: {result.name} (lengths in mm, {scale})"
    # mountain or valley seen from +z, the side drawn (as the FOLD file and the patterns
    # of several creases): coloured so
    mv = pattern_creases(result)[0].assignment
    desc = ET.SubElement(svg, f"{{{SVG_NS}}}desc")
    desc.text = (f"Units: millimetres; one user unit of the viewBox is 1 mm ({scale}). "
                 f"Layers: outline (cut), crease (a {MV_WORDS[mv]} seen from this side: "
                 f"{'blue' if mv == 'V' else 'red'}), rulings-left, rulings-right (hinge "
                 f"lines)"
                 + (", drawn-curve (the drawn points the crease was fitted to, from "
                    f"{result.curve.source}: a reference, not to cut)"
                    if result.curve is not None else "") + ".")
    stroke = f"{0.25:g}"
    dash = "1.5,1"

    def layer(name: str) -> ET.Element:
        return ET.SubElement(
            svg,
            f"{{{SVG_NS}}}g",
            {
                "id": name,
                f"{{{INKSCAPE_NS}}}groupmode": "layer",
                f"{{{INKSCAPE_NS}}}label": name,
                "style": _SVG_STYLE[name].format(w=stroke, d=dash, c=MV_COLORS[mv]),
            },
        )

    g = layer("outline")
    ET.SubElement(g, f"{{{SVG_NS}}}path", {"id": "outline-path", "d": _d_loops(loops, d_poly)})
    g = layer("crease")
    ET.SubElement(g, f"{{{SVG_NS}}}path", {"id": "crease-path", "d": d_poly(crease, closed)})
    for name, segments in ruling_lines.items():
        g = layer(f"rulings-{name}")
        for i, seg in segments:
            ET.SubElement(g, f"{{{SVG_NS}}}path", {"id": f"ruling-{name}-{i}", "d": d_poly(seg)})
    if result.curve is not None:  # last: drawn over the crease
        g = layer("drawn-curve")
        ET.SubElement(g, f"{{{SVG_NS}}}path", {
            "id": "drawn-curve-path",
            "d": d_poly(result.curve.points, bool(result.curve.fit.get("closed")))})
    tree = ET.ElementTree(svg)
    ET.indent(tree)
    with atomic_path(path) as tmp:
        tree.write(tmp, encoding="utf-8", xml_declaration=True)
    return path


# ---------------------------------------------------------------------------
# DXF crease pattern (ezdxf)
# ---------------------------------------------------------------------------

#: DXF layer of each part of the pattern, with its AutoCAD colour index and line type.
DXF_LAYERS = {
    "outline": (7, "Continuous"),
    "crease": (1, "Continuous"),
    "rulings-left": (5, "DASHED"),
    "rulings-right": (30, "DASHED"),
}


def write_pattern_dxf(
    result: Result,
    path: str | os.PathLike,
    *,
    unit_mm: float | None = None,
    rulings: int | None = HINGE_RULINGS,
) -> Path:
    """Write the flat crease pattern as a DXF drawing in millimetres.

    Drawn like :func:`write_pattern_svg` (true size for a result with units,
    ``unit_mm`` mm per model unit otherwise), x right and y up, with the
    drawing units set to millimetres (``$INSUNITS = 4``, ``$MEASUREMENT`` metric) and its
    extents (``$EXTMIN``, ``$EXTMAX``, and the view) on the pattern.
    Layers (:data:`DXF_LAYERS`): ``outline`` (a closed polyline, two for a closed
    crease: the cut),
    ``crease`` (a polyline), ``rulings-left`` and ``rulings-right`` (one line
    per hinge ruling, dashed). Written by ezdxf (imported here only).
    """
    if result.creases:
        raise ValueError("the DXF pattern draws one crease; for several creases write the "
                         "SVG pattern (--pattern x.svg)")
    import ezdxf
    from ezdxf import units as dxf_units
    from ezdxf import zoom

    result, unit_mm, unit = pattern_scale(result, unit_mm)
    path = Path(path)
    closed = bool(result.closed)
    loops, crease, lines = _pattern_lines(result.solution, rulings, closed)
    doc = ezdxf.new("R2010", setup=True, units=dxf_units.MM)
    doc.header["$MEASUREMENT"] = 1
    scale = "true size" if unit != "model unit" else f"1 model unit = {unit_mm:g} mm"
    doc.header["$PROJECTNAME"] = f"foldopt {result.name}: lengths in mm, {scale}"
    for name, (color, linetype) in DXF_LAYERS.items():
        doc.layers.add(name, color=color, linetype=linetype)
    msp = doc.modelspace()

    def mm(points: np.ndarray) -> list[tuple[float, float]]:
        return [(float(x) * unit_mm, float(y) * unit_mm) for x, y in points]

    for loop in loops:
        msp.add_lwpolyline(mm(loop), close=True, dxfattribs={"layer": "outline"})
    msp.add_lwpolyline(mm(crease), close=closed, dxfattribs={"layer": "crease"})
    for name, segments in lines.items():
        for _, seg in segments:
            a, b = mm(seg)
            msp.add_line(a, b, dxfattribs={"layer": f"rulings-{name}"})
    # the drawing's extents, the modelspace's (ezdxf copies them into $EXTMIN and $EXTMAX
    # when it saves; left alone they are +-1e20, which some CAD programs read as they
    # are), and a view on them
    drawn = np.concatenate([*loops, crease, *(seg for segs in lines.values() for _, seg in segs)])
    low, high = drawn.min(axis=0) * unit_mm, drawn.max(axis=0) * unit_mm
    msp.dxf.extmin = (float(low[0]), float(low[1]), 0.0)
    msp.dxf.extmax = (float(high[0]), float(high[1]), 0.0)
    zoom.window(msp, tuple(low), tuple(high))
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
    return path


# ---------------------------------------------------------------------------
# FOLD crease pattern
# ---------------------------------------------------------------------------


def fold_data(result: Result, *, rulings: int | None = HINGE_RULINGS) -> dict:
    """The crease pattern as a FOLD 1.1 dictionary (flat, 2-D vertices).

    Faces are the flat pieces between consecutive hinge rulings (and the end
    pieces up to the end segments), both sides; a closed crease's faces go round the
    loop, the seam no edge. Edge assignments: ``B`` on the
    sheet boundary, ``V``/``M`` on the crease, ``F`` (flat hinge) on rulings.
    Coordinates are in the result's length unit, named by ``frame_unit``
    (``"mm"``, ...; ``"unit"`` for a nondimensional result).
    """
    result = in_physical_units(result)
    unit = length_unit(result)
    config = result.solution
    f = config.fields
    closed = bool(result.closed)
    n = len(f.s)
    sel = ruling_indices(n, rulings, closed=closed)
    scale = _scale(config)
    tol = 1e-9 * scale

    polys = []
    for name in SIDES:
        polys += _side_layout(config, config.side(name), sel, name=name,
                              closed=closed).polygons
    polys = [p for p in polys if len(p) >= 3 and abs(_area(p)) > tol**2]

    # Shared vertex list: merge points that coincide (to tol). A closed crease's
    # last grid point is its first: the loop has n - 1 crease vertices.
    n = n - 1 if closed else n
    allpts = np.concatenate([f.crease_xy[:n], *polys])
    key = np.round(allpts / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first)  # keep the crease vertices first, in order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    vid = rank[inverse]
    vertices = allpts[first[order]]
    crease_ids = vid[:n]

    faces = []
    start = n
    for p in polys:
        ids = list(vid[start : start + len(p)])
        start += len(p)
        clean = [v for j, v in enumerate(ids) if v != ids[j - 1]]
        if len(clean) < 3:
            continue
        if _area(vertices[clean]) < 0:
            clean = clean[::-1]
        faces.append([int(v) for v in clean])

    count = face_edges(faces)
    crease_pos = {int(v): i for i, v in enumerate(crease_ids)}
    back = n - 1 if closed else -1  # the step back along the crease (round the seam)

    # Mountain or valley, from the folded geometry, seen from +z
    valley = valley_along(config)

    edges, assignment, angle = [], [], []
    for (a, b), c in sorted(count.items()):
        edges.append([a, b])
        ia, ib = crease_pos.get(a), crease_pos.get(b)
        step = None
        if ia is not None and ib is not None:
            step = (ib - ia) % n if closed else ib - ia
        fold = None
        if step in (1, back):  # neighbours along the crease
            i = ia if step == 1 else ib
            fold = (float(np.degrees(0.5 * (f.gamma[i] + f.gamma[i + 1]))),
                    bool(valley[i] or valley[i + 1]))
        label, value = fold_edge(c, fold)
        assignment.append(label)
        angle.append(value)

    # the folded form: every vertex where the fine mesh of the folded sheet carries it
    # (the crease samples exactly: they are vertices of the mesh)
    folded = build_mesh(result).fold(vertices)
    folded[:n] = f.crease_xyz[:n]
    return fold_document(result.name, f"{result.name}: crease pattern",
                         FOLD_UNITS[unit] if unit else "unit", vertices, edges, assignment,
                         angle, faces, folded, f"{result.name}: folded form")


def face_edges(faces: list[list[int]]) -> dict[tuple[int, int], int]:
    """The edges of ``faces`` (vertex pairs, smaller first) and how many faces each
    borders (1 on the boundary, 2 inside)."""
    count: dict[tuple[int, int], int] = {}
    for face in faces:
        for a, b in zip(face, face[1:] + face[:1], strict=True):
            e = (min(a, b), max(a, b))
            count[e] = count.get(e, 0) + 1
    return count


def fold_edge(faces: int, fold: tuple[float, bool] | None) -> tuple[str, float]:
    """A FOLD edge's assignment and ``edges_foldAngle``: on a crease (``fold``: its fold
    angle in degrees and whether it is a valley) ``V`` positive or ``M`` negative (the
    FOLD convention), else ``B`` on the boundary (one face) or ``F`` (a flat hinge), 0."""
    if fold is not None:
        degrees, is_valley = fold
        return ("V", degrees) if is_valley else ("M", -degrees)
    return ("B", 0.0) if faces == 1 else ("F", 0.0)


def fold_document(name: str, title: str, unit: str, xy: np.ndarray, edges: list,
                  assignment: list[str], angle: list[float], faces: list,
                  xyz: np.ndarray, folded_title: str) -> dict:
    """A FOLD file: the crease pattern (``xy``, the key frame) and its folded form
    (``xyz``, a ``foldedForm`` frame of the same vertices, edges and faces)."""
    data = {
        "file_spec": 1.1,
        "file_creator": "foldopt",
        "file_title": name,
        "file_classes": ["singleModel"],
        "frame_title": title,
        "frame_classes": ["creasePattern"],
        "frame_attributes": ["2D"],
        "frame_unit": unit,
        "vertices_coords": [[float(x), float(y)] for x, y in xy],
        "edges_vertices": edges,
        "edges_assignment": assignment,
        "edges_foldAngle": angle,
        "faces_vertices": faces,
    }
    data["file_frames"] = [fold_frame(data, xyz, folded_title)]
    return data


def length_unit_name(result: Result) -> str:
    """The FOLD ``frame_unit`` of ``result`` (in its physical units where it has some)."""
    unit = length_unit(in_physical_units(result))
    return FOLD_UNITS[unit] if unit else "unit"


def fold_frame(data: dict, xyz: np.ndarray, title: str) -> dict:
    """The FOLD frame of the folded form of the crease pattern ``data``: 3-D coordinates
    of the same vertices, with the same edges (and their assignments) and faces, written
    out and inherited from the key frame (``frame_parent: 0``, ``frame_inherit``)."""
    return {
        "frame_title": title,
        "frame_classes": ["foldedForm"],
        "frame_attributes": ["3D"],
        "frame_parent": 0,
        "frame_inherit": True,
        "frame_unit": data["frame_unit"],
        "vertices_coords": [[float(x), float(y), float(z)] for x, y, z in xyz],
        "edges_vertices": data["edges_vertices"],
        "edges_assignment": data["edges_assignment"],
        "edges_foldAngle": data["edges_foldAngle"],
        "faces_vertices": data["faces_vertices"],
    }


def write_fold(
    result: Result, path: str | os.PathLike, *, rulings: int | None = HINGE_RULINGS
) -> Path:
    """Write the crease pattern as a FOLD 1.1 JSON file (see :func:`fold_data`)."""
    path = Path(path)
    if result.creases:
        from foldopt.export_pattern import pattern_fold_data

        data = pattern_fold_data(result, rulings=rulings)
    else:
        data = fold_data(result, rulings=rulings)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return path
