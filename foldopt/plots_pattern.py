"""Figures of a pattern of several creases (``docs/multi-crease.md``).

- ``pattern``: the flat sheet, every crease coloured by mountain (red) or valley
  (blue), every strip's rulings;
- ``folded``: the folded sheet in 3-D, every strip (the mesh of
  :func:`foldopt.export_pattern.build_pattern_mesh`), the creases drawn over it;
- ``creases``: the fold angle and the torsion of every crease along its length.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from foldopt.export import MV_COLORS, MV_WORDS
from foldopt.export_pattern import (
    BAND_COLOR,
    BAND_RULING_COLOR,
    build_pattern_mesh,
    pattern_outline,
    strip_color,
)
from foldopt.plots import (
    MAX_RULINGS,
    _camera,
    _in,
    _s_label,
    _shade,
    _unit,
    _view_angles,
    equal_box,
    equal_ticks,
)
from foldopt.result import Result, pattern_creases, strips

#: The folded figure's legend names the strips' colours up to this many strips.
MAX_STRIP_LEGEND = 8


def _strip_color(strip) -> str:
    return strip_color(strip.index, strip.kind)


def _mv_handles() -> list[Line2D]:
    return [Line2D([], [], color=MV_COLORS[a], linewidth=2.2, label=MV_WORDS[a])
            for a in "MV"]


def pattern_figure(result: Result) -> Figure:
    """The flat crease pattern: outline, creases coloured M/V, every strip's rulings."""
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot()
    unit = _unit(result)
    for loop in pattern_outline(result):
        closed = np.vstack([loop, loop[:1]])
        ax.plot(*closed.T, color="black", linewidth=1.0)
    cs = pattern_creases(result)
    for st in strips(result):
        f = cs[st.crease].solution.fields
        n = len(f.s)
        sel = np.unique(np.round(np.linspace(0, n - 1, min(n, 2 * MAX_RULINGS))).astype(int))
        r = st.rulings
        color = BAND_RULING_COLOR if st.kind == "band" else _strip_color(st)
        for i in sel:
            if r.v_exit[i] > 0:
                ax.plot([f.crease_xy[i, 0], r.exit_xy[i, 0]],
                        [f.crease_xy[i, 1], r.exit_xy[i, 1]], color=color, linewidth=0.6)
    for c in cs:
        xy = c.solution.fields.crease_xy
        ax.plot(*xy.T, color=MV_COLORS[c.assignment], linewidth=2.2)
        k = len(xy) // 4
        ax.annotate(str(c.index), xy[k], fontsize="small", ha="center", va="center",
                    bbox={"boxstyle": "circle,pad=0.15", "fc": "white",
                          "ec": MV_COLORS[c.assignment], "lw": 0.8})
    ax.set_aspect("equal")
    ax.set_xlabel("x" + _in(unit))
    ax.set_ylabel("y" + _in(unit))
    handles = [*_mv_handles(), Line2D([], [], color="#7f7f7f", linewidth=0.8,
                                      label="rulings (colour: strip)")]
    ax.legend(handles=handles, fontsize="small", loc="best")
    ax.set_title(f"{result.name}: crease pattern, {len(cs)} creases (numbered)")
    return fig


def pattern_folded_figure(result: Result) -> Figure:
    """The folded sheet, every strip, in 3-D at equal scales."""
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False
    mesh = build_pattern_mesh(result, rulings=4 * MAX_RULINGS + 1, segments=4)
    tris = mesh.xyz[mesh.faces]
    cs = pattern_creases(result)
    crease_pts = np.concatenate([c.solution.fields.crease_xyz for c in cs])
    cam = _camera(crease_pts, list(tris[:: max(1, len(tris) // 2000)]))
    up = np.array([0.0, 0.0, 1.0]) - cam[2] * cam
    up = up / (np.linalg.norm(up) or 1.0)
    light = cam + 0.8 * up + 0.4 * np.cross(cam, up)
    light /= np.linalg.norm(light)
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    colors = np.zeros((len(tris), 4))
    by_index = {st.index: st for st in strips(result)}
    for k in np.unique(mesh.strip):
        sel = mesh.strip == k
        colors[sel] = _shade(nrm[sel], _strip_color(by_index[int(k)]), light)
    ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, edgecolors=colors,
                                         linewidths=0.2,
                                         zorder=1))
    for c in cs:
        ax.plot(*c.solution.fields.crease_xyz.T, color=MV_COLORS[c.assignment],
                linewidth=2.0, zorder=5)
    span = equal_box(ax, np.concatenate([mesh.xyz, crease_pts]))
    equal_ticks(ax, span, cam)
    elev, azim = _view_angles(cam)
    ax.view_init(elev=elev, azim=azim)
    unit = _unit(result)
    ax.set_xlabel("x" + _in(unit))
    ax.set_ylabel("y" + _in(unit))
    ax.set_zlabel("z" + _in(unit))
    handles = _mv_handles()
    shown = [st for st in sorted(by_index.values(), key=lambda st: st.index)
             if st.kind != "band"]
    if len(shown) <= MAX_STRIP_LEGEND:  # else the strips' colours are in the pattern figure
        handles += [Patch(facecolor=_strip_color(st), label=f"strip {st.index}")
                    for st in shown]
    if any(st.kind == "band" for st in by_index.values()):
        handles.append(Patch(facecolor=BAND_COLOR, label="band"))
    ax.legend(handles=handles, fontsize="small", loc="upper left",
              ncol=2 if len(handles) > 6 else 1)
    ax.set_title(f"{result.name}: folded shape, {len(cs)} creases, {len(by_index)} strips")
    return fig


LINE_STYLES = ("-", "--", "-.", ":")
"""Line styles of the creases' curves, in turn (the colour says mountain or valley)."""
LINE_MARKERS = ("", "o", "s", "^", "D", "v")
"""Markers added, one per round of :data:`LINE_STYLES`, so that creases 0 and 4 differ."""


def crease_line_style(index: int, assignment: str, points: int) -> dict:
    """Matplotlib line keywords of crease ``index``: its mountain / valley colour, a line
    style in turn and, from the fifth crease on, a marker every twelfth of the line, so
    that no two of the first ``len(LINE_STYLES) * len(LINE_MARKERS)`` (24) creases look
    alike."""
    turn, style = divmod(index, len(LINE_STYLES))
    marker = LINE_MARKERS[turn % len(LINE_MARKERS)]
    kw = {"color": MV_COLORS[assignment], "linestyle": LINE_STYLES[style], "linewidth": 1.6}
    if marker:
        # markers staggered by crease so that neighbours' markers do not sit on each other
        step = max(1, points // 12)
        kw.update(marker=marker, markersize=4.5, markevery=(index % step, step))
    return kw


def _turn_degrees(s: np.ndarray, kappa_g: np.ndarray) -> np.ndarray:
    """How far a closed crease's flat tangent has turned from its start at each ``s``, in
    degrees, scaled so that the loop ends at 360 (the trapezoidal integral of ``kappa_g``
    on the grid)."""
    k = np.broadcast_to(np.asarray(kappa_g, dtype=float), s.shape)
    turn = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(s))])
    return 360.0 * turn / turn[-1]


def crease_fields_figure(result: Result) -> Figure:
    """Fold angle (unsigned) and torsion of every crease: of an open pattern along each
    crease's own arc length; of a closed one (concentric loops, each longer than the one
    inside it) against how far each loop's flat tangent has turned from its start, in
    degrees (the integral of ``kappa_g``, scaled to a full turn). Concentric offsets
    share their tangent direction along their common normals, so the lobes of
    neighbouring loops line up as they do on the sheet; for circles it is the polar
    angle. (The creases of a closed pattern turn one way: foldopt refuses inflections
    there, so the turn grows monotonically.)"""
    cs = pattern_creases(result)
    many = len(cs) > 4  # their legend beside the panels, where it covers no curve
    fig = Figure(figsize=(9.5 if many else 8, 6.5), layout="constrained")
    ax_g, ax_t = fig.subplots(2, 1, sharex=True)
    around = bool(result.closed)
    for c in cs:
        f = c.solution.fields
        x = _turn_degrees(f.s, f.kappa_g) if around else f.s
        sign = c.sign or 1
        kw = crease_line_style(c.index, c.assignment, len(f.s))
        kw["label"] = f"crease {c.index} ({MV_WORDS[c.assignment]})"
        ax_g.plot(x, np.degrees(sign * f.gamma), **kw)
        ax_t.plot(x, f.tau, **kw)
    ax_g.set_ylabel("fold angle |gamma| (deg)")
    unit = _unit(result)
    ax_t.set_ylabel("torsion tau" + (f" (1/{unit})" if unit else ""))
    if around:
        ax_t.set_xlabel("around each loop: how far its tangent has turned from the start "
                        "(deg)")
        ax_t.set_xlim(0.0, 360.0)
        ax_t.set_xticks(np.arange(0.0, 361.0, 45.0))
    else:
        ax_t.set_xlabel(_s_label(result) + ", each crease along its own arc length")
    for ax in (ax_g, ax_t):
        ax.grid(True, alpha=0.3)
    if many:
        fig.legend(*ax_g.get_legend_handles_labels(), loc="outside right upper",
                   fontsize="small")
    else:
        ax_g.legend(fontsize="small")
    lo, hi = ax_g.get_ylim()
    if hi - lo < 2.0:  # a near-constant fold angle: a readable range, not noise
        mid = 0.5 * (lo + hi)
        ax_g.set_ylim(mid - 1.0, mid + 1.0)
    ax_g.set_title(f"{result.name}: fold angle and torsion of every crease")
    return fig


PATTERN = {
    "pattern": pattern_figure,
    "folded": pattern_folded_figure,
    "creases": crease_fields_figure,
}
"""The figures of a result with several creases, by name."""

__all__ = ["PATTERN", "crease_fields_figure", "crease_line_style", "pattern_figure",
           "pattern_folded_figure"]
