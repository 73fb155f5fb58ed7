"""Workshop files of a pattern of several creases (``docs/multi-crease.md``), and the
folded form of every FOLD file.

A pattern's sheet is its strips (:func:`foldopt.result.strips`): the band inside
crease 0, one strip between each two neighbouring creases (spanned by the right
rulings of the crease before it) and the band outside the last crease. Each strip
is exported like one side of a single crease (:mod:`foldopt.export`):

- :func:`build_pattern_mesh`: a triangle mesh of every strip along its rulings
  (the strips are separate pieces of one mesh; ``Mesh.strip`` says which face is of
  which strip);
- :func:`write_pattern_svg`: the flat pattern, the creases coloured by mountain and
  valley, every strip's hinge rulings;
- :func:`pattern_fold_data`: the FOLD file, faces between consecutive hinge rulings of
  every strip, edges assigned ``M`` / ``V`` with their fold angles, and the folded
  form as a second frame (``foldedForm``) of the same vertices, edges and faces.

A FOLD hinge of a strip runs from a sample of its crease to the sample of the next
crease (or of the band's edge) nearest to where the ruling arrives, so that the two
strips on either side of a crease share its samples: every facet is a polygon of the
one planar graph of the pattern.
"""

from __future__ import annotations

import itertools
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from foldopt.conventions import EXIT_EDGE
from foldopt.export import (
    INKSCAPE_NS,
    MV_COLORS,
    MV_WORDS,  # noqa: F401 (here too, where the patterns' figures took it from)
    SVG_NS,
    Mesh,
    _area,
    build_mesh,
    pattern_scale,
    ruling_indices,
)
from foldopt.paths import atomic_path
from foldopt.result import (
    Result,
    arrivals_on,
    crease_view,
    pattern_creases,
    strips,
    valley_along,
)

#: Colours of the strips between two creases, inside to outside (a qualitative palette,
#: Okabe-Ito without black; the figures and the report pages share it).
STRIP_COLORS = ("#56B4E9", "#E69F00", "#009E73", "#CC79A7", "#F0E442", "#0072B2", "#D55E00")
#: A band (a strip one crease and the sheet's edge bound): its faces and its rulings.
BAND_COLOR = "#bdbdbd"
BAND_RULING_COLOR = "#7f7f7f"


def strip_color(index: int, kind: str) -> str:
    """The colour of strip ``index`` (:class:`foldopt.result.Strip`) of ``kind``
    ``"band"`` or ``"between"``: a band grey, strip ``k`` between two creases
    ``STRIP_COLORS[k - 1]`` (in turn)."""
    return BAND_COLOR if kind == "band" else STRIP_COLORS[(index - 1) % len(STRIP_COLORS)]


def build_pattern_mesh(result: Result, *, rulings: int | None = None, segments: int = 8,
                       planar: bool = True, configuration: str = "solution") -> Mesh:
    """One mesh of every strip of the pattern (a single crease: both sides), each strip
    triangulated along its rulings by :func:`foldopt.export.build_mesh` (with the planar
    end pieces of open creases; closed creases have no ends)."""
    cs = pattern_creases(result)
    xyz, xy, faces, side, flat, strip = [], [], [], [], [], []
    offset = 0
    for st in strips(result, configuration):
        mesh = build_mesh(crease_view(result, cs[st.crease]), rulings=rulings,
                          segments=segments, planar=planar and not result.closed,
                          configuration=configuration, sides=(st.side,))
        used = np.unique(mesh.faces)  # drop the other side's crease-only vertices
        remap = np.full(len(mesh.xy), -1)
        remap[used] = np.arange(used.size) + offset
        xyz.append(mesh.xyz[used])
        xy.append(mesh.xy[used])
        faces.append(remap[mesh.faces])
        side.append(mesh.side)
        flat.append(mesh.planar)
        strip.append(np.full(len(mesh.faces), st.index))
        offset += used.size
    return Mesh(np.concatenate(xyz), np.concatenate(xy), np.concatenate(faces),
                np.concatenate(side), np.concatenate(flat), strip=np.concatenate(strip))


def pattern_outline(result: Result) -> list[np.ndarray]:
    """The flat outline of the pattern's sheet: one closed polygon (open creases: the
    inner edge, the end cut, the outer edge back, the start cut), or two loops (closed
    creases: the inner and the outer edge)."""
    cs = pattern_creases(result)
    inner, outer = cs[0].solution.left.edge_xy, cs[-1].solution.right.edge_xy
    if result.closed:
        return [inner, outer]
    return [np.concatenate([inner, outer[::-1]])]


def _hinges(strip, a_xy: np.ndarray, b_xy: np.ndarray, rulings: int | None, closed: bool,
            tol: float) -> tuple[np.ndarray, np.ndarray]:
    """The hinge rulings of a strip that reach its other boundary ``b_xy`` (by index into
    the crease's grid) and the index of the sample of ``b_xy`` nearest to where each
    arrives; crossing ones (whose arrivals go back) are left out."""
    r = strip.rulings
    n, nb = len(a_xy), len(b_xy)
    sel = ruling_indices(n, rulings)
    sel = sel[(r.exit_through[sel] == EXIT_EDGE) & (r.v_exit[sel] > tol)]
    if sel.size == 0:
        return sel, sel
    at, _ = arrivals_on(b_xy, np.arange(nb, dtype=float), r.exit_xy[sel])
    j = np.rint(at).astype(int)
    if closed:  # the first and last sample are one point: keep the arrivals in order
        j[(sel == 0) & (j > nb // 2)] = 0
        j[(sel == n - 1) & (j < nb // 2)] = nb - 1
    keep, last = [], -1
    for k in range(sel.size):
        if j[k] >= last:
            keep.append(k)
            last = j[k]
    return sel[keep], j[keep]


def pattern_fold_data(result: Result, *, rulings: int | None = 40) -> dict:
    """The FOLD 1.1 dictionary of a pattern (see the module docstring). Frame 0 is the
    crease pattern (2-D), ``file_frames[0]`` the folded form (3-D), mirrored if need be so
    that crease 0 folds the way its assignment says, seen from the side the pattern is
    drawn on (+z); every crease's edges carry the assignment its folded geometry has."""
    from foldopt.export import face_edges, fold_document, fold_edge, length_unit_name

    cs = pattern_creases(result)
    closed = result.closed
    scale = float(np.ptp(np.concatenate([o for o in pattern_outline(result)]), axis=0).max())
    tol = 1e-9 * (scale or 1.0)
    coords2: dict[tuple, np.ndarray] = {}
    coords3: dict[tuple, np.ndarray] = {}
    polys: list[list[tuple]] = []
    for k, c in enumerate(cs):
        f = c.solution.fields
        n = len(f.s)
        for i in range(n):
            key = ("C", k, 0 if closed and i == n - 1 else i)
            coords2.setdefault(key, f.crease_xy[i])
            coords3.setdefault(key, f.crease_xyz[i])
    for st in strips(result):
        f = cs[st.crease].solution.fields
        n = len(f.s)
        nxt = st.bounded_by[1] if st.side == "right" else -1
        if nxt >= 0:
            b_xy, b_tag = cs[nxt].solution.fields.crease_xy, ("C", nxt)
        else:
            b_xy, b_tag = st.rulings.edge_xy, ("E", st.index)
            mesh = build_mesh(crease_view(result, cs[st.crease]), sides=(st.side,),
                              planar=not closed)  # a closed crease has no end pieces
            folded = mesh.fold(b_xy)
            for j in range(len(b_xy)):
                key = (*b_tag, 0 if closed and j == len(b_xy) - 1 else j)
                coords2.setdefault(key, b_xy[j])
                coords3.setdefault(key, folded[j])
        nb = len(b_xy)
        a_tag = ("C", st.crease)

        def key_of(tag: tuple, i: int, size: int) -> tuple:
            return (*tag, 0 if closed and i == size - 1 else i)

        sel, arr = _hinges(st, f.crease_xy, b_xy, rulings, closed, tol)
        if sel.size == 0:
            continue
        cuts = list(zip(sel.tolist(), arr.tolist(), strict=True))
        if not closed:  # the end pieces reach the end cuts
            if cuts[0] != (0, 0):
                cuts.insert(0, (0, 0))
            if cuts[-1] != (n - 1, nb - 1):
                cuts.append((n - 1, nb - 1))
        for (ia, ja), (ib, jb) in itertools.pairwise(cuts):
            poly = [key_of(a_tag, i, n) for i in range(ia, ib + 1)] + \
                [key_of(b_tag, j, nb) for j in range(jb, ja - 1, -1)]
            clean = [v for m, v in enumerate(poly) if v != poly[m - 1]]
            if len(clean) >= 3:
                polys.append(clean)

    keys = list(coords2)
    index = {key: m for m, key in enumerate(keys)}
    xy = np.array([coords2[key] for key in keys])
    xyz = np.array([coords3[key] for key in keys])
    faces = []
    for poly in polys:
        ids = [index[v] for v in poly]
        if abs(_area(xy[ids])) <= tol**2:
            continue
        faces.append(ids if _area(xy[ids]) > 0 else ids[::-1])

    # mountain or valley from the folded geometry, seen from +z; mirror the folded form
    # if crease 0 folds the other way than its assignment says
    valleys = [valley_along(c.solution) for c in cs]
    mirror = (np.mean(valleys[0]) >= 0.5) != (cs[0].assignment == "V")
    if mirror:
        xyz = xyz * np.array([1.0, 1.0, -1.0])
        valleys = [~v for v in valleys]
    count = face_edges(faces)
    edges, assignment, angle = [], [], []
    for (a, b), c in sorted(count.items()):
        ka, kb = keys[a], keys[b]
        edges.append([a, b])
        crease_edge = (ka[0] == kb[0] == "C" and ka[1] == kb[1]
                       and (abs(ka[2] - kb[2]) == 1 or (closed and {ka[2], kb[2]} == {
                           0, len(cs[ka[1]].solution.fields.s) - 2})))
        fold = None
        if crease_edge and c == 2:
            k = ka[1]
            i = min(ka[2], kb[2]) if abs(ka[2] - kb[2]) == 1 else max(ka[2], kb[2])
            g = cs[k].solution.fields.gamma
            fold = (float(np.degrees(abs(0.5 * (g[i] + g[i + 1])))),
                    bool(valleys[k][i] or valleys[k][i + 1]))
        label, value = fold_edge(c, fold)
        assignment.append(label)
        angle.append(value)
    title = f"{result.name}: folded form" + (
        " (mirrored: seen from +z, crease 0 folds as assigned)" if mirror else "")
    return fold_document(result.name, f"{result.name}: crease pattern of {len(cs)} creases",
                         length_unit_name(result), xy, edges, assignment, angle, faces, xyz,
                         title)


def write_pattern_svg(result: Result, path: str | os.PathLike, *,
                      unit_mm: float | None = None, rulings: int | None = 40,
                      margin: float = 0.05) -> Path:
    """The flat pattern of several creases as a true-scale SVG (like
    :func:`foldopt.export.write_pattern_svg`): layers ``outline`` (the cut), ``mountain``
    and ``valley`` (the creases, red and blue, each path ``crease-<k>``) and
    ``rulings`` (every strip's hinge rulings, dashed, one group ``strip-<k>`` each)."""
    result, unit_mm, unit = pattern_scale(result, unit_mm)
    path = Path(path)
    cs = pattern_creases(result)
    outline = pattern_outline(result)
    pts = np.concatenate(outline)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    width, height = (hi - lo) * unit_mm

    def d_poly(p: np.ndarray, close: bool = False) -> str:
        q = np.stack([(p[:, 0] - lo[0]) * unit_mm, (hi[1] - p[:, 1]) * unit_mm], axis=1)
        return "M " + " L ".join(f"{x:.4f},{y:.4f}" for x, y in q) + (" Z" if close else "")

    ET.register_namespace("", SVG_NS)
    ET.register_namespace("inkscape", INKSCAPE_NS)
    svg = ET.Element(f"{{{SVG_NS}}}svg", {"width": f"{width:.4f}mm",
                                         "height": f"{height:.4f}mm",
                                         "viewBox": f"0 0 {width:.4f} {height:.4f}",
                                         "version": "1.1"})
    scale = "true size" if unit != "model unit" else f"1 model unit = {unit_mm:g} mm"
    ET.SubElement(svg, f"{{{SVG_NS}}}title").text = (
        f"foldopt crease pattern: {result.name}, {len(cs)} creases (lengths in mm, {scale})")
    ET.SubElement(svg, f"{{{SVG_NS}}}desc").text = (
        f"Units: millimetres; one user unit of the viewBox is 1 mm ({scale}). Layers: "
        "outline (cut), mountain (red), valley (blue), rulings (hinge lines, one group "
        "per strip).")

    def layer(name: str, style: str) -> ET.Element:
        return ET.SubElement(svg, f"{{{SVG_NS}}}g", {
            "id": name, f"{{{INKSCAPE_NS}}}groupmode": "layer",
            f"{{{INKSCAPE_NS}}}label": name, "style": style})

    g = layer("outline", "fill:none;stroke:#000000;stroke-width:0.25")
    for m, loop in enumerate(outline):
        ET.SubElement(g, f"{{{SVG_NS}}}path", {"id": f"outline-{m}",
                                              "d": d_poly(loop, True)})
    for mv, name, dash in (("M", "mountain", "3,1,0.6,1"), ("V", "valley", "2,1")):
        g = layer(name, f"fill:none;stroke:{MV_COLORS[mv]};stroke-width:0.35;"
                        f"stroke-dasharray:{dash}")
        for c in cs:
            if c.assignment == mv:
                ET.SubElement(g, f"{{{SVG_NS}}}path", {
                    "id": f"crease-{c.index}", "d": d_poly(c.solution.fields.crease_xy)})
    g = layer("rulings", "fill:none;stroke:#707070;stroke-width:0.15;stroke-dasharray:1,1")
    tol = 1e-9 * float(np.max(hi - lo))
    for st in strips(result):
        f = cs[st.crease].solution.fields
        sub = ET.SubElement(g, f"{{{SVG_NS}}}g", {"id": f"strip-{st.index}"})
        for i in ruling_indices(len(f.s), rulings):
            if st.rulings.v_exit[i] > tol:
                seg = np.stack([f.crease_xy[i], st.rulings.exit_xy[i]])
                ET.SubElement(sub, f"{{{SVG_NS}}}path", {
                    "id": f"ruling-{st.index}-{i}", "d": d_poly(seg)})
    tree = ET.ElementTree(svg)
    ET.indent(tree)
    with atomic_path(path) as tmp:
        tree.write(tmp, encoding="utf-8", xml_declaration=True)
    return path
