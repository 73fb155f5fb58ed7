"""Figures of a solved fold (matplotlib, Agg backend).

Only the ``plot``/``export`` commands import this module, never the solve
path. Every figure function takes :class:`~foldopt.result.Result` objects and
returns a :class:`matplotlib.figure.Figure`; :func:`plot_files` reads result
files and writes the figures next to them.

Figures (paper: Badger et al. 2019):

- :func:`fields_figure`: torsion and fold angle along the crease (Figs. 10-11).
- :func:`rulings_figure`: the flat sheet and its ruling field (Figs. 5, 7, 9).
- :func:`folded_figure`: the folded sheet in 3-D.
- :func:`regression_figure`: distance to the edge of regression and ruling
  energy along the crease (Fig. 12).
- :func:`deviation_figure`: distance of the folded crease from its best-fit
  plane (Figs. 6, 8).
- :func:`summary_figure`: rulings, folded shape and fields on one page.

The fields, regression and deviation figures also overlay several results,
labelled by what differs between them (:func:`run_labels`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.ticker
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon
from matplotlib.transforms import offset_copy
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from foldopt.export import _planar_map, _side_layout, sheet_loops
from foldopt.figure_files import draw_all
from foldopt.result import (
    FLAT,
    SIDES,
    Configuration,
    DrawnCurve,
    Result,
    in_physical_units,
    length_unit,
)

#: The colour of each side, everywhere (Okabe-Ito blue and orange).
SIDE_COLORS = {"left": "#0072B2", "right": "#E69F00"}
SIDE_LABELS = {"left": "left", "right": "right"}
CREASE_COLOR = "#000000"
#: the drawn curve a crease was fitted to (Okabe-Ito reddish purple), over the crease
DRAWN_COLOR = "#CC79A7"
#: drawn points are marked when they lie at least this fraction of the sheet's size apart
#: (a few points from a file); closer ones (a sampled SVG path) make a line only
DRAWN_MARKED_SPACING = 1 / 80
PLANAR_COLOR = "#d9d9d9"
BASELINE_STYLE = {"color": "#7f7f7f", "linestyle": "--", "linewidth": 1.2}
GAMMA0_STYLE = {"color": "#2ca02c", "linestyle": ":", "linewidth": 1.5}
#: Colours of overlaid results (not the side colours).
RESULT_COLORS = ("#000000", "#CC79A7", "#009E73", "#D55E00", "#56B4E9", "#F0E442", "#8c564b")

S_LABEL = "s (nondimensional)"


def _unit(results: Result | Sequence[Result]) -> str | None:
    """The length unit of the results' arrays (None: nondimensional)."""
    units = {length_unit(r) for r in _as_list(results)}
    return units.pop() if len(units) == 1 else None


def _in(unit: str | None, power: int = 1) -> str:
    """An axis label's unit: ``" (mm)"``, ``" (1/mm)"``; nothing when nondimensional."""
    if unit is None:
        return ""
    return f" ({unit})" if power == 1 else f" (1/{unit})"


def _s_label(results: Result | Sequence[Result]) -> str:
    unit = _unit(results)
    return S_LABEL if unit is None else f"arc length s ({unit})"


def _ruling_energy_unit(results: Sequence[Result]) -> tuple[float, str]:
    """``(divide by, label unit)`` of the ruling energy density, e.g. ``(1e-6, " (µJ/mm)")``."""
    from foldopt.units import energy_unit

    unit = _unit(results)
    if unit is None:
        return 1.0, ""
    peak = max(float(np.max(c.side(n).ruling_energy, initial=0.0))
               for r in results for c in (r.solution, r.baseline) for n in SIDES)
    factor, name = energy_unit(peak)
    return factor, f" ({name}/{unit})"


def _energy(value: float, result: Result) -> str:
    """An energy of ``result`` as its figures print it: nondimensional, or in the unit
    (J, mJ, ...) the summary prints it in, that of the larger of the result's and the
    planar-uniform total, so that one figure's energies, and the summary's, share it."""
    from foldopt.units import energy_unit

    if not length_unit(result):
        return f"{value:.4g}"
    factor, name = energy_unit(max(abs(result.energy.total),
                                   abs(result.baseline_energy.total)))
    return f"{value / factor:.4g} {name}"
FORMATS = ("png", "svg", "pdf")
FIGURES = ("fields", "rulings", "folded", "regression", "deviation", "summary")
COMPARE_FIGURES = ("fields", "regression", "deviation")
#: the figures of a result with several creases (:mod:`foldopt.plots_pattern`)
PATTERN_FIGURES = ("pattern", "folded", "creases")
MAX_RULINGS = 40


def _as_list(results: Result | Iterable[Result]) -> list[Result]:
    if isinstance(results, Result):
        return [results]
    out = list(results)
    if not out:
        raise ValueError("no results to plot")
    return out


def _result_color(k: int) -> str:
    return RESULT_COLORS[k % len(RESULT_COLORS)]


def _ruling_subset(n: int, count: int = MAX_RULINGS) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, n - 1, min(n, count))).astype(int))


def _pastel(color: str, amount: float = 0.22) -> tuple[float, float, float]:
    """``color`` mixed with white (opaque, so what lies below is hidden)."""
    rgb = np.array(matplotlib.colors.to_rgb(color))
    return tuple(amount * rgb + (1.0 - amount))


def _energy_text(result: Result) -> str:
    e, b = result.energy, result.baseline.energy

    def show(value: float) -> str:
        return _energy(value, result)

    return (
        f"E = {show(e.total)} (bending L {show(e.bending_left)}, R {show(e.bending_right)}, "
        f"crease {show(e.crease)}); planar-uniform {show(b.total)}; "
        f"reduction {100 * result.reduction:.1f} %"
    )


# ---------------------------------------------------------------------------
# Telling overlaid runs apart
# ---------------------------------------------------------------------------


def _flatten(data, prefix: str = "") -> dict[str, object]:
    """A nested spec mapping as ``{"material.K": 10.0, ...}``."""
    out: dict[str, object] = {}
    for key, value in (data or {}).items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, path + "."))
        else:
            out[path] = value
    return out


def _spec_keys(result: Result) -> dict[str, object]:
    import yaml

    try:
        data = yaml.safe_load(result.spec_yaml) if result.spec_yaml else {}
    except yaml.YAMLError:
        data = {}
    flat = _flatten(data if isinstance(data, dict) else {})
    gamma = flat.get("fold.gamma")
    if isinstance(gamma, list) and gamma and gamma[0] == flat.get("material.gamma0") \
            and not any(gamma[1:]):
        flat.pop("fold.gamma")  # the default start: the preset angle, implied by gamma0
    return flat


def _derived(spec: dict[str, object], key: str) -> bool:
    """Whether ``key`` of a flattened spec is a pattern's per-crease value copied from
    the material's (``creases.K`` from ``material.K``): the user wrote the one only."""
    value = spec.get(key)
    base = spec.get("material." + key.split(".", 1)[1]) if key.startswith("creases.") \
        else None
    return isinstance(value, list) and bool(value) and base is not None \
        and all(v == base for v in value)


def _crease_words(results: Sequence[Result], what: str = "crease") -> str:
    """What the one-crease figures of ``results`` draw: ``the crease``, or for patterns
    ``crease 0`` (their other creases are in the pattern's own figures)."""
    return f"{what} 0" if any(r.creases for r in results) else f"the {what}"


def _differing_keys(results: Sequence[Result]) -> list[str]:
    """The spec keys whose values are not the same in all ``results`` (``name`` only if
    nothing else differs)."""
    specs = [_spec_keys(r) for r in results]
    keys = sorted({k for spec in specs for k in spec})
    differ = [k for k in keys if len({repr(spec.get(k)) for spec in specs}) > 1
              and not all(_derived(spec, k) for spec in specs)]
    if differ != ["name"]:
        differ = [k for k in differ if k != "name"]
    return differ


def _pretty(value: object) -> str:
    """A spec value as a short label: ``pi/2`` for angles that are simple fractions of
    pi, 4 significant digits otherwise; a list of Legendre coefficients by its first."""
    from fractions import Fraction

    if isinstance(value, list):
        if value and not any(value[1:]):
            return _pretty(value[0])
        return "[" + ", ".join(_pretty(v) for v in value) + "]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    ratio = Fraction(float(value) / math.pi).limit_denominator(12)
    if value != 0 and abs(float(ratio) * math.pi - value) < 1e-9 * max(1.0, abs(value)):
        top = {1: "", -1: "-"}.get(ratio.numerator, f"{ratio.numerator}*")
        return f"{top}pi" + ("" if ratio.denominator == 1 else f"/{ratio.denominator}")
    return f"{float(value):.4g}"


def run_labels(results: Sequence[Result], stems: Sequence[str] | None = None) -> list[str]:
    """One legend label per result, from what differs between them.

    The spec keys whose values differ (``K=10``; the last part of the key where that
    is unambiguous), else, when the specs are the same, the file names (``stems``) or
    the result names; a flat outcome is marked ``(flat)``.
    """
    differ = _differing_keys(results)
    specs = [_spec_keys(r) for r in results]
    short = {k: k.rsplit(".", 1)[-1] for k in differ}
    if len(set(short.values())) < len(short):
        short = {k: k for k in differ}
    labels = [", ".join(f"{short[k]}={_pretty(spec.get(k))}" for k in differ)
              for spec in specs]
    if not differ or len(set(labels)) < len(labels):
        labels = list(stems) if stems is not None else [r.name for r in results]
        if len(set(labels)) < len(labels):
            labels = [f"{label} ({k + 1})" for k, label in enumerate(labels)]
    return [f"{label} (flat)" if r.status == FLAT else label
            for label, r in zip(labels, results, strict=True)]


# ---------------------------------------------------------------------------
# 1. Fields
# ---------------------------------------------------------------------------


def _shared_starts(results: Sequence[Result]) -> dict[int, list[int]]:
    """The planar-uniform starts to draw: each distinct one once, keyed by the first
    result that has it, with every result that shares it (runs that differ only in
    ``K``, say, start from the same fold)."""
    def key(r: Result) -> list[np.ndarray]:  # the start's fields and its sheet
        b = r.baseline
        return [b.fields.s, b.fields.tau, b.fields.gamma, b.fields.crease_xy,
                *(b.side(n).edge_xy for n in SIDES)]

    groups: dict[int, list[int]] = {}
    for k, r in enumerate(results):
        mine = key(r)
        for first, members in groups.items():
            theirs = key(results[first])
            if all(a.shape == b.shape and np.allclose(a, b) for a, b in zip(
                    mine, theirs, strict=True)):
                members.append(k)
                break
        else:
            groups[k] = [k]
    return groups


def _start_style(members: list[int], labels: Sequence[str], color: str,
                 count: int) -> tuple[dict, str]:
    """Line style and legend label of a planar-uniform start shared by ``members``."""
    style = dict(BASELINE_STYLE)
    if count == 1:
        return style, "planar-uniform start"
    if len(members) == count:
        return style, "planar-uniform start (all runs)"
    style.update(color=color, linewidth=1.0, alpha=0.7)
    return style, f"{', '.join(labels[m] for m in members)}: planar-uniform start"


def _draw_fields(ax_tau, ax_gamma, results: list[Result], *, baseline: bool = True,
                 labels: Sequence[str] | None = None) -> None:
    single = len(results) == 1
    if labels is None:
        labels = ["result"] if single else run_labels(results)
    gamma0_drawn: set[float] = set()
    starts = _shared_starts(results)
    for k, r in enumerate(results):
        f, fb = r.solution.fields, r.baseline.fields
        color = _result_color(k)
        label = labels[k]
        ax_tau.plot(f.s, f.tau, color=color, linewidth=1.8, label=label)
        ax_gamma.plot(f.s, f.gamma, color=color, linewidth=1.8, label=label)
        g0 = round(float(r.gamma0), 12)
        lab = rf"$\gamma_0$ = {r.gamma0:.4g}" if not single else r"$\gamma_0$ (preset)"
        if baseline and k in starts:
            style, blabel = _start_style(starts[k], labels, color, len(results))
            ax_tau.plot(fb.s, fb.tau, label=blabel, **style)
            at_gamma0 = np.allclose(fb.gamma, r.gamma0, rtol=0.0, atol=1e-9)
            if at_gamma0 and g0 not in gamma0_drawn:  # one line, not two on top of another
                gamma0_drawn.add(g0)
                blabel = f"{blabel}, at {lab}"
            ax_gamma.plot(fb.s, fb.gamma, label=blabel, **style)
        if g0 not in gamma0_drawn:
            gamma0_drawn.add(g0)
            ax_gamma.axhline(r.gamma0, label=lab, **GAMMA0_STYLE)
    ax_tau.set_ylabel(r"torsion $\tau$" + _in(_unit(results), -1))
    ax_gamma.set_ylabel(r"fold angle $\gamma$ (rad)")
    ax_gamma.set_xlabel(_s_label(results))
    for ax in (ax_tau, ax_gamma):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
        ax.margins(x=0)
    # A constant field would get an unreadable offset axis: give it some room.
    for ax in (ax_tau, ax_gamma):
        lo, hi = ax.get_ylim()
        if hi - lo < 1e-6:
            ax.set_ylim(lo - 0.1, hi + 0.1)


def fields_figure(results: Result | Sequence[Result],
                  labels: Sequence[str] | None = None) -> Figure:
    """Torsion and fold angle along the crease, with gamma0 and the start
    (several results: one colour each, ``labels`` in the legend; default
    :func:`run_labels`)."""
    rs = _as_list(results)
    if len(rs) > 1 and labels is None:
        labels = run_labels(rs)
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    ax_tau, ax_gamma = fig.subplots(2, 1, sharex=True)
    _draw_fields(ax_tau, ax_gamma, rs, labels=labels)
    if len(rs) == 1:
        fig.suptitle(f"{rs[0].name}: torsion and fold angle along {_crease_words(rs)}")
    else:
        fig.suptitle(f"torsion and fold angle along {_crease_words(rs)}\n"
                     + _names(rs, labels),
                     fontsize="medium")
    return fig


# ---------------------------------------------------------------------------
# 2. Rulings on the flat sheet
# ---------------------------------------------------------------------------


def _add_polygon(ax, xy: np.ndarray, **style) -> Polygon:
    """``ax.add_patch(Polygon(xy, closed=True, **style))`` with the data limits taken from
    the vertices at once: ``add_patch`` walks a polygon's path segment by segment (most
    of the time of a rulings figure, for outlines of a few hundred points), and for
    straight segments the vertices' box is the same limits."""
    patch = Polygon(xy, closed=True, **style)
    ax.add_artist(patch)  # the transform, the clip path and the drawing order of add_patch
    ax.update_datalim(np.asarray(xy, dtype=float))
    return patch


def _draw_rulings(ax, config: Configuration, *, legend: bool = True,
                  unit: str | None = None, closed: bool = False,
                  drawn: DrawnCurve | None = None) -> None:
    """The flat sheet, its ruled part and rulings (none where the sheet is not folded).

    ``closed``: the crease is a loop with no ends (no end segments are drawn);
    ``drawn``: the drawn curve the crease was fitted to, drawn thin over it.
    """
    f = config.fields
    folded = config.folded
    for name in SIDES:
        side = config.side(name)
        # The whole sheet first as planar, then the ruled part over it.
        sheet = np.concatenate([f.crease_xy, side.edge_xy[::-1]])
        _add_polygon(ax, sheet, facecolor=PLANAR_COLOR, edgecolor="#b0b0b0", hatch="///",
                     linewidth=0)
        for part in _runs(folded):  # the ruled part, where the sheet is folded
            ruled = np.concatenate([f.crease_xy[part], side.exit_xy[part][::-1]])
            _add_polygon(ax, ruled, facecolor=_pastel(SIDE_COLORS[name]), edgecolor="none")
        sel = _ruling_subset(len(f.s))
        sel = sel[folded[sel]]
        segs = np.stack([f.crease_xy[sel], side.exit_xy[sel]], axis=1)
        ax.add_collection(LineCollection(segs, colors=SIDE_COLORS[name], linewidths=0.9, zorder=3))
        # Sheet boundary: edge and the two end segments.
        ax.plot(side.edge_xy[:, 0], side.edge_xy[:, 1], color="#404040", linewidth=1.2, zorder=4)
        for i in () if closed else (0, -1):
            ends = np.stack([f.crease_xy[i], side.edge_xy[i]])
            ax.plot(ends[:, 0], ends[:, 1], color="#404040", linewidth=1.2, zorder=4)
    ax.plot(f.crease_xy[:, 0], f.crease_xy[:, 1], color=CREASE_COLOR, linewidth=2.2, zorder=5)
    drawn_handle = _draw_drawn(ax, drawn) if drawn is not None else None
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"x (flat sheet{', ' + unit if unit else ''})")
    ax.set_ylabel(f"y (flat sheet{', ' + unit if unit else ''})")
    if config.flat:
        ax.text(0.5, 0.5, "flat: the sheet does not fold,\nso it has no rulings",
                transform=ax.transAxes, ha="center", va="center", fontsize="large",
                bbox={"facecolor": "white", "edgecolor": "#808080", "alpha": 0.9}, zorder=6)
    if legend:
        handles = [
            Line2D([], [], color=CREASE_COLOR, linewidth=2.2, label="crease"),
            Line2D([], [], color=SIDE_COLORS["left"], label="rulings, left"),
            Line2D([], [], color=SIDE_COLORS["right"], label="rulings, right"),
            Line2D([], [], color="#404040", label="sheet outline"),
            Patch(
                facecolor=PLANAR_COLOR,
                edgecolor="#b0b0b0",
                hatch="///",
                label="planar (no ruling reaches)" if not config.flat else "planar (unfolded)",
            ),
        ]
        if config.flat:
            handles = [handles[0], handles[3], handles[4]]
        if drawn_handle is not None:
            handles.insert(1, drawn_handle)
        if closed and not config.flat and config.folded.all():
            handles = [h for h in handles if not isinstance(h, Patch)]  # nothing is planar
        pts = np.concatenate([f.crease_xy, *(config.side(n).edge_xy for n in SIDES)])
        width, height = np.ptp(pts, axis=0)
        if width > 2.5 * height:  # a long strip: the legend below it, not over its end
            below = offset_copy(ax.transAxes, ax.figure, y=-40, units="points")
            ax.legend(handles=handles, fontsize="small", loc="upper center", ncols=3,
                      bbox_to_anchor=(0.5, 0.0), bbox_transform=below, framealpha=0.85)
        else:
            ax.legend(handles=handles, fontsize="small", loc="best", framealpha=0.85)


def _draw_drawn(ax, drawn: DrawnCurve) -> Line2D:
    """The drawn points over the fitted crease: a thin dashed line (closed for a closed
    curve), the points marked where they are far enough apart to be told apart (see
    :data:`DRAWN_MARKED_SPACING`). Returns the legend's handle, which names the file
    and the fit."""
    pts = np.asarray(drawn.points, dtype=float)
    line = np.concatenate([pts, pts[:1]]) if drawn.fit.get("closed") else pts
    spacing = np.median(np.hypot(*np.diff(line, axis=0).T)) if len(line) > 1 else 0.0
    marked = spacing >= DRAWN_MARKED_SPACING * float(np.ptp(pts, axis=0).max())
    ax.plot(line[:, 0], line[:, 1], color=DRAWN_COLOR, linewidth=0.9, linestyle=(0, (2, 1.5)),
            zorder=6)
    if marked:
        ax.plot(pts[:, 0], pts[:, 1], linestyle="none", marker="o", markersize=2.2,
                color=DRAWN_COLOR, zorder=6)
    rms = float(drawn.fit.get("residual_rms", float("nan")))
    return Line2D([], [], color=DRAWN_COLOR, linewidth=0.9, linestyle=(0, (2, 1.5)),
                  marker="o" if marked else None, markersize=2.2,
                  label=f"drawn: {drawn.name} (fit rms {rms:.2g})")


def _runs(mask: np.ndarray) -> list[slice]:
    """The maximal runs of ``True`` in ``mask`` (at least two points long), as slices."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [slice(a, b) for a, b in zip(starts, stops, strict=True) if b - a >= 2]


def rulings_figure(result: Result) -> Figure:
    """The flat sheet and its rulings: planar-uniform start beside the result."""
    # as tall as the sheet's shape needs: two panels about 5.5 in wide, plus titles and
    # the legend (a long narrow strip no longer floats in white space)
    outline = np.concatenate(sheet_loops(result.solution, closed=result.closed))
    span = np.ptp(outline, axis=0)
    aspect = float(span[1] / span[0]) if span[0] > 0 else 1.0
    fig = Figure(figsize=(12, float(np.clip(5.5 * aspect + 2.6, 3.8, 7.5))),
                 layout="constrained")
    ax_base, ax_sol = fig.subplots(1, 2, sharex=True, sharey=True)
    unit = _unit(result)
    _draw_rulings(ax_base, result.baseline, legend=False, unit=unit, closed=result.closed)
    _draw_rulings(ax_sol, result.solution, unit=unit, closed=result.closed, drawn=result.curve)
    ax_base.set_title(f"planar-uniform start (E = {_energy(result.baseline.energy.total, result)})")
    flat = ", flat" if result.solution.flat else ""
    ax_sol.set_title(f"result{flat} (E = {_energy(result.energy.total, result)})")
    fig.suptitle(f"{result.name}: ruling field on the flat sheet")
    return fig


# ---------------------------------------------------------------------------
# 3. Folded sheet in 3-D
# ---------------------------------------------------------------------------


def equal_box(ax, pts: np.ndarray) -> np.ndarray:
    """Limits of the 3-D axes ``ax`` round ``pts`` at equal scales, no axis shorter than
    a fifth of the longest (flat or narrow folds keep a readable box and their ticks
    apart); returns the box's sides."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 0.2 * float(np.max(hi - lo)))
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    # a copy: matplotlib scales the array it is given in place (it would then no
    # longer be the box's sides, in the data's units, that the ticks are chosen from)
    ax.set_box_aspect(tuple(float(v) for v in span), zoom=0.9)  # room for the labels
    return span


def equal_ticks(ax, span: np.ndarray, cam: np.ndarray) -> None:
    """Ticks on the 3-D axes ``ax`` of sides ``span`` (:func:`equal_box`), seen from
    ``cam``: about a fifth of the longest side apart on x and y (at equal scales a short
    axis keeps its labels as far apart as a long one); on the vertical axis, seen
    foreshortened by cos(elevation) from above, a spacing widened to match, but never
    so wide that the axis shows fewer than three ticks (its range stays readable). Call
    after :func:`equal_box` has set the limits."""
    nice = matplotlib.ticker.MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10])
    ticks = nice.tick_values(0.0, float(span.max()))
    base = float(ticks[1] - ticks[0])
    vertical = math.sqrt(max(1.0 - float(cam[2]) ** 2, 0.0))
    z_step = _nice_step(base / max(vertical, 0.2))
    lo, hi = ax.get_zlim()
    while math.floor(hi / z_step) - math.ceil(lo / z_step) < 2:  # fewer than three ticks
        z_step = _nice_step(0.5 * z_step * (1 - 1e-6))
    for axis, step in ((ax.xaxis, base), (ax.yaxis, base), (ax.zaxis, z_step)):
        axis.set_major_locator(matplotlib.ticker.MultipleLocator(step))
    ax.tick_params(labelsize="small", pad=0)


def _shade(normals: np.ndarray, color: str, light: np.ndarray) -> np.ndarray:
    rgb = np.array(matplotlib.colors.to_rgb(color))
    lam = 0.3 + 0.7 * np.abs(normals @ light)
    out = np.clip(rgb[None] * lam[:, None] + 0.12 * (1 - lam[:, None]), 0, 1)
    return np.concatenate([out, np.full((len(out), 1), 0.95)], axis=1)


def _surface_polys(config: Configuration, name: str, strips: int = 60, *,
                   closed: bool = False) -> list[np.ndarray]:
    """Folded quads between consecutive drawn rulings (their edges are the rulings
    shown), plus the planar end pieces (a closed crease has no ends); none where the
    sheet is not folded."""
    f = config.fields
    side = config.side(name)
    n = len(f.s)
    sel = _ruling_subset(n, strips + 1)
    c, e = f.crease_xyz[sel], side.exit_xyz[sel]
    folded = config.folded[sel]
    polys = [np.stack([c[k], c[k + 1], e[k + 1], e[k]]) for k in range(len(sel) - 1)
             if folded[k] and folded[k + 1]]
    if closed:
        return polys
    try:
        layout = _side_layout(config, side, np.array([0, n - 1]))
    except ValueError:
        return polys
    for poly, i in ((layout.planar_start, 0), (layout.planar_end, n - 1)):
        if len(poly) >= 3 and config.folded[i]:
            polys.append(_planar_map(config, side, i)(poly))
    return polys


def _flat_polys(config: Configuration, name: str) -> list[np.ndarray]:
    """The flat sheet of one side in the plane z = 0 (a sheet that does not fold)."""
    f = config.fields
    side = config.side(name)
    outline = np.concatenate([f.crease_xy, side.edge_xy[::-1]])
    return [np.column_stack([outline, np.zeros(len(outline))])]


def _view_frame(cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Screen axes (right, up) of an orthographic view from direction ``cam`` (world z up)."""
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(up, cam)
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    return right, np.cross(cam, right)


def _triangles(polys: list[np.ndarray]) -> np.ndarray:
    """Fan triangles of planar polygons, ``(n, 3 vertices, 3)``."""
    tris = [np.stack([p[0], p[k], p[k + 1]]) for p in polys for k in range(1, len(p) - 1)]
    return np.array(tris) if tris else np.zeros((0, 3, 3))


def _view_score(cam: np.ndarray, tris: np.ndarray, crease: np.ndarray,
                size: float) -> tuple[float, float]:
    """How well a view from ``cam`` shows the fold: the fraction of the crease that no
    surface hides, and the surfaces' projected area over their true area (low when
    they are seen edge-on)."""
    right, up = _view_frame(cam)
    proj = np.stack([tris @ right, tris @ up], axis=-1)  # (t, 3, 2)
    depth = tris @ cam  # (t, 3): larger is nearer the camera
    a, b, c = proj[:, 0], proj[:, 1], proj[:, 2]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    area3 = np.linalg.norm(np.cross(e1, e2), axis=1)
    seen = float(np.abs(area2).sum() / max(area3.sum(), 1e-300))
    q = np.stack([crease @ right, crease @ up], axis=-1)  # (k, 2)
    qd = crease @ cam
    ok = np.abs(area2) > 1e-12 * size * size
    a, b, c, area2, depth = a[ok], b[ok], c[ok], area2[ok], depth[ok]
    # barycentric coordinates of every crease point in every triangle: (k, t)
    w1 = ((b[None, :, 0] - q[:, None, 0]) * (c[None, :, 1] - q[:, None, 1])
          - (b[None, :, 1] - q[:, None, 1]) * (c[None, :, 0] - q[:, None, 0])) / area2
    w2 = ((c[None, :, 0] - q[:, None, 0]) * (a[None, :, 1] - q[:, None, 1])
          - (c[None, :, 1] - q[:, None, 1]) * (a[None, :, 0] - q[:, None, 0])) / area2
    w3 = 1.0 - w1 - w2
    inside = (w1 > 1e-6) & (w2 > 1e-6) & (w3 > 1e-6)
    front = w1 * depth[None, :, 0] + w2 * depth[None, :, 1] + w3 * depth[None, :, 2]
    hidden = np.any(inside & (front > qd[:, None] + 1e-3 * size), axis=1)
    return 1.0 - float(hidden.mean()), seen


#: Elevations (degrees above the horizontal) of the candidate views, preferred first.
VIEW_ELEVATIONS = (30.0, 40.0, 50.0, 22.0, 60.0)
#: Azimuths of the candidate views: none within 30 degrees of an axis, so that the
#: ticks of both horizontal axes stay readable.
VIEW_AZIMUTHS = tuple(float(q + a) for q in (0, 90, 180, 270) for a in (30, 45, 60))
#: The share of the crease a view must show to be taken.
VIEW_CREASE_SHOWN = 0.97


def _camera(crease: np.ndarray, polys: list[np.ndarray]) -> np.ndarray:
    """Unit vector to the camera, chosen from the shape.

    Candidate views at the :data:`VIEW_ELEVATIONS` (matplotlib keeps z up; z is the
    flat sheet's normal at the crease's start: oblique views show how the surfaces
    rise from the crease) and :data:`VIEW_AZIMUTHS`, scored by
    :func:`_view_score`. The first elevation with a view that shows the crease
    (:data:`VIEW_CREASE_SHOWN`) is taken, at the azimuth where the surfaces are
    least edge-on; failing that, the view that shows most of the crease.
    """
    tris = _triangles(polys)
    if not len(tris):
        return np.array([0.0, -math.cos(math.radians(40)), math.sin(math.radians(40))])
    pts = np.concatenate([crease, tris.reshape(-1, 3)])
    size = float(np.max(np.ptp(pts, axis=0))) or 1.0
    sel = _ruling_subset(len(crease), 40)
    fallback, fallback_score = None, (-1.0, -1.0)
    for elev in VIEW_ELEVATIONS:
        best, best_seen = None, -1.0
        for azim in VIEW_AZIMUTHS:
            e, a = math.radians(elev), math.radians(azim)
            cam = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
            shown, seen = _view_score(cam, tris, crease[sel], size)
            if shown >= VIEW_CREASE_SHOWN and seen > best_seen:
                best, best_seen = cam, seen
            if (shown, seen) > fallback_score:
                fallback, fallback_score = cam, (shown, seen)
        if best is not None:
            return best
    return fallback


def _nice_step(step: float) -> float:
    """The smallest of 1, 2, 2.5, 5 times a power of ten that is at least ``step``."""
    power = 10.0 ** math.floor(math.log10(step))
    return next(m * power for m in (1, 2, 2.5, 5, 10) if m * power >= step * (1 - 1e-9))


def _view_angles(cam: np.ndarray) -> tuple[float, float]:
    """matplotlib's elevation and azimuth (degrees) of a camera direction."""
    elev = math.degrees(math.asin(max(-1.0, min(1.0, float(cam[2])))))
    azim = math.degrees(math.atan2(cam[1], cam[0]))
    return elev, azim


def _draw_folded(ax, config: Configuration, unit: str | None = None, *,
                 closed: bool = False) -> None:
    """Both surfaces (one depth-sorted collection; the edges of its strips are the
    rulings), the crease drawn over them, equal scales, a view chosen from the shape."""
    ax.computed_zorder = False  # the crease over the surfaces, which sort among themselves
    f = config.fields
    flat = config.flat
    surfaces = {name: (_flat_polys(config, name) if flat
                       else _surface_polys(config, name, closed=closed)) for name in SIDES}
    polys = [p for name in SIDES for p in surfaces[name]]
    pts = np.concatenate([f.crease_xyz, *polys])
    if flat:  # nothing to see but the flat sheet: from well above, at a slant
        e, a = math.radians(55.0), math.radians(-60.0)
        cam = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    else:
        cam = _camera(f.crease_xyz, polys)
    # Light from above the camera, a little to the side.
    up = np.array([0.0, 0.0, 1.0]) - cam[2] * cam
    up = up / (np.linalg.norm(up) or 1.0)
    light = cam + 0.8 * up + 0.4 * np.cross(cam, up)
    light /= np.linalg.norm(light)
    faces, edges = [], []
    for name in SIDES:
        nrm = []
        for p in surfaces[name]:
            v = np.cross(p[1] - p[0], p[-1] - p[0])
            if np.linalg.norm(v) < 1e-300 and len(p) > 3:
                v = np.cross(p[2] - p[0], p[-1] - p[0])
            nrm.append(v / (np.linalg.norm(v) or 1.0))
        if not nrm:
            continue
        colors = _shade(np.array(nrm), SIDE_COLORS[name], light)
        faces.append(colors)
        edge = colors.copy()
        edge[:, :3] *= 0.55  # the rulings: a darker shade of the face
        edges.append(edge)
    if polys:
        ax.add_collection3d(Poly3DCollection(
            polys, facecolors=np.concatenate(faces), edgecolors=np.concatenate(edges),
            linewidths=0.35 if not flat else 0.8, zorder=1))
    ax.plot(*f.crease_xyz.T, color=CREASE_COLOR, linewidth=2.4, label="crease", zorder=5)
    span = equal_box(ax, pts)
    equal_ticks(ax, span, cam)
    elev, azim = _view_angles(cam)
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x" + _in(unit))
    ax.set_ylabel("y" + _in(unit))
    ax.set_zlabel("z" + _in(unit))
    handles = [
        Line2D([], [], color=CREASE_COLOR, linewidth=2, label="crease"),
        Patch(facecolor=SIDE_COLORS["left"], label="left surface"),
        Patch(facecolor=SIDE_COLORS["right"], label="right surface"),
    ]
    if not flat:
        handles.append(Line2D([], [], color="#303030", linewidth=0.6, label="rulings"))
    ax.legend(handles=handles, fontsize="small", loc="upper left")
    if flat:
        ax.text2D(0.5, 0.03, "flat: the sheet does not fold", transform=ax.transAxes,
                  ha="center", fontsize="large")


def folded_figure(result: Result) -> Figure:
    """Both fold surfaces of the result in 3-D, at equal aspect."""
    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    _draw_folded(ax, result.solution, _unit(result), closed=result.closed)
    ax.set_title(f"{result.name}: folded shape")
    return fig


# ---------------------------------------------------------------------------
# 4. Edge of regression and ruling energy
# ---------------------------------------------------------------------------


def _v0_scale(results: list[Result]) -> tuple[float, float]:
    """Linear threshold (the sheet's width scale) and the clip level for v0."""
    width = max(
        float(np.max(c.side(n).v_exit, initial=0.0))
        for r in results
        for c in (r.solution, r.baseline)
        for n in SIDES
    )
    if not width > 0:
        return 1.0, 1e3
    # The linear range: the next 1-2-5 number above the longest ruling.
    base = 10.0 ** math.floor(math.log10(width))
    lin = next(m * base for m in (1, 2, 5, 10) if m * base >= width * (1 - 1e-12))
    return lin, 1e3 * lin


def _clip_v0(v0: np.ndarray, clip: float) -> tuple[np.ndarray, bool]:
    v = np.where(
        np.isnan(v0), np.nan, np.clip(np.nan_to_num(v0, posinf=clip, neginf=-clip), -clip, clip)
    )
    return v, bool(np.any(np.abs(v0) > clip))


def _through_infinity(s: np.ndarray, v0: np.ndarray, lin: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(s, v0)`` with a gap (NaN) where ``v0`` passes through infinity (the rulings
    turn parallel there and the edge of regression goes round by infinity: the sign
    changes between two values beyond the linear range ``lin``), so that the line is not
    drawn straight across the figure from +big to -big."""
    v0 = np.asarray(v0, dtype=float)
    jump = np.flatnonzero((np.sign(v0[1:]) * np.sign(v0[:-1]) < 0)
                          & (np.minimum(np.abs(v0[1:]), np.abs(v0[:-1])) > lin))
    if not jump.size:
        return s, v0
    return (np.insert(np.asarray(s, dtype=float), jump + 1, np.nan),
            np.insert(v0, jump + 1, np.nan))


def _plain(value: float, _pos=None) -> str:
    return f"{value:.0e}" if abs(value) >= 1e5 else f"{value:.6g}"


def _style_v0_axis(ax, lin: float, clip: float, clipped: bool, unit: str | None = None) -> None:
    ax.set_yscale("symlog", linthresh=lin, linscale=0.6)
    # Ticks: 0, the linear threshold and the decades beyond, in plain numbers.
    data = [np.asarray(line.get_ydata(), float) for line in ax.get_lines()]
    values = np.concatenate([d[np.isfinite(d)] for d in data] + [np.zeros(1)])
    lo, hi = float(values.min()), float(values.max())
    decades = [lin] + [10.0**k for k in range(math.ceil(math.log10(lin) + 1e-9) + 1, 19)]
    ticks = [0.0] + [t for d in decades for t in (d, -d) if lo <= t <= hi]
    if len(ticks) < 4:  # all within the linear range (0 and -1 only): its halves too
        ticks += [t for t in (0.5 * lin, -0.5 * lin) if lo <= t <= hi]
    ax.set_yticks(sorted(ticks))
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_plain))
    ax.yaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.axhline(0.0, color="#000000", linewidth=0.6)
    ax.set_ylabel(r"$v_0$ (symlog" + (f", {unit})" if unit else ")"))
    if clipped:
        ax.text(
            0.01,
            0.02,
            rf"$|v_0|$ clipped at {clip:.3g} (beyond: nearly cylindrical)",
            transform=ax.transAxes,
            fontsize="x-small",
            color="#555555",
        )


def regression_figure(result: Result) -> Figure:
    """v0 and ruling energy per side: planar-uniform start (top) vs result (bottom)."""
    lin, clip = _v0_scale([result])
    e_factor, e_unit = _ruling_energy_unit([result])
    fig = Figure(figsize=(12, 8), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for row, (config, title) in enumerate(
        ((result.baseline, "planar-uniform start"), (result.solution, "result"))
    ):
        ax_v0, ax_e = axes[row]
        f = config.fields
        clipped = False
        folded = config.folded  # no rulings, so no v0, where the sheet is not folded
        for name in SIDES:
            side = config.side(name)
            v0, c = _clip_v0(np.where(folded, side.v0, 0.0), clip)
            clipped |= c
            ax_v0.plot(*_through_infinity(f.s, np.where(folded, v0, np.nan), lin),
                       color=SIDE_COLORS[name], linewidth=1.6)
            ax_v0.plot(
                f.s,
                np.where(folded, side.sigma * side.v_exit, np.nan),
                color=SIDE_COLORS[name],
                linestyle=":",
                linewidth=1.2,
            )
            ax_e.plot(f.s, side.ruling_energy / e_factor, color=SIDE_COLORS[name], linewidth=1.6)
        if config.flat:
            title += " (flat)"
            ax_v0.text(0.5, 0.5, "flat: the sheet does not fold, so it has\nno rulings "
                       "and no edge of regression", transform=ax_v0.transAxes, ha="center",
                       va="center", bbox={"facecolor": "white", "edgecolor": "#808080"})
        unit = _unit(result)
        _style_v0_axis(ax_v0, lin, clip, clipped, unit)
        ax_v0.set_title(f"{title}: distance to the edge of regression $v_0$")
        ax_e.set_title(f"{title}: ruling energy (total energy "
                       f"{_energy(config.energy.total, result)})")
        ax_e.set_ylabel("ruling energy density $e_R$" + e_unit)
        for ax in (ax_v0, ax_e):
            ax.grid(True, alpha=0.3)
            ax.margins(x=0)
    # Same energy scale in both rows.
    hi = max(axes[0, 1].get_ylim()[1], axes[1, 1].get_ylim()[1])
    lo = min(axes[0, 1].get_ylim()[0], axes[1, 1].get_ylim()[0])
    for ax in axes[:, 1]:
        ax.set_ylim(lo, hi)
    for ax in axes[1]:
        ax.set_xlabel(_s_label(result))
    handles = []
    for name in SIDES:
        handles += [
            Line2D([], [], color=SIDE_COLORS[name], linewidth=1.6, label=f"{name} side"),
            Line2D(
                [],
                [],
                color=SIDE_COLORS[name],
                linestyle=":",
                linewidth=1.2,
                label=rf"{name}: ruling length $\sigma\,v_{{exit}}$ (the sheet's end)",
            ),
        ]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize="small")
    fig.suptitle(f"{result.name}: edge of regression and ruling energy")
    return fig


def _names(results: Sequence[Result], labels: Sequence[str] | None = None) -> str:
    """What tells the results apart, wrapped to fit a figure title."""
    import textwrap

    if labels is None:
        labels = run_labels(results)
    differ = _differing_keys(results)
    head = f"runs differ in {', '.join(differ)}: " if differ else ""
    return "\n".join(textwrap.wrap(head + "; ".join(labels), 100))


def regression_compare_figure(results: Sequence[Result],
                              labels: Sequence[str] | None = None) -> Figure:
    """v0 and ruling energy of several results, one column per side (a flat result
    has no rulings: only its planar-uniform start is drawn)."""
    rs = _as_list(results)
    labels = list(labels) if labels is not None else run_labels(rs)
    lin, clip = _v0_scale(rs)
    e_factor, e_unit = _ruling_energy_unit(rs)
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    clipped = {n: False for n in SIDES}
    starts = _shared_starts(rs)
    for k, r in enumerate(rs):
        color = _result_color(k)
        drawn = [(r.solution, {"linewidth": 1.6}, labels[k])]
        if k in starts:
            style, label = _start_style(starts[k], labels, color, len(rs))
            drawn.append((r.baseline, {**style, "linewidth": 1.0}, label))
        for col, name in enumerate(SIDES):
            for config, style, label in drawn:
                if config.flat:
                    continue
                side = config.side(name)
                s = config.fields.s
                v0, c = _clip_v0(np.where(config.folded, side.v0, 0.0), clip)
                clipped[name] |= c
                v0 = np.where(config.folded, v0, np.nan)
                axes[0, col].plot(*_through_infinity(s, v0, lin), label=label,
                                  **{"color": color, **style})
                axes[1, col].plot(s, side.ruling_energy / e_factor, label=label,
                                  **{"color": color, **style})
    for col, name in enumerate(SIDES):
        unit = _unit(rs)
        _style_v0_axis(axes[0, col], lin, clip, clipped[name], unit)
        axes[0, col].set_title(f"{name} side: distance to the edge of regression")
        axes[1, col].set_title(f"{name} side: ruling energy")
        axes[1, col].set_ylabel("ruling energy density $e_R$" + e_unit)
        axes[1, col].set_xlabel(_s_label(rs))
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
            for spine in ("left", "right", "top", "bottom"):
                ax.spines[spine].set_edgecolor(SIDE_COLORS[name])
    handles, entries = axes[1, 0].get_legend_handles_labels()
    fig.legend(
        handles, entries, loc="outside lower center", ncols=min(4, len(entries)),
        fontsize="small",
    )
    of = " of crease 0" if any(r.creases for r in rs) else ""
    fig.suptitle(f"edge of regression and ruling energy{of} (dashed: planar-uniform start)\n"
                 + _names(rs, labels), fontsize="medium")
    return fig


# ---------------------------------------------------------------------------
# 5. Planar deviation
# ---------------------------------------------------------------------------


def planar_deviation(config: Configuration) -> np.ndarray:
    """Distance of each folded crease point from the crease's best-fit plane (SVD)."""
    return config.planar_deviation()


def deviation_figure(results: Result | Sequence[Result],
                     labels: Sequence[str] | None = None) -> Figure:
    """Distance of the folded crease from its best-fit plane along the crease."""
    rs = _as_list(results)
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    single = len(rs) == 1
    if not single and labels is None:
        labels = run_labels(rs)
    starts = _shared_starts(rs)
    for k, r in enumerate(rs):
        color = _result_color(k)
        d = planar_deviation(r.solution)
        label = f"result (max {d.max():.3g})" if single else f"{labels[k]} (max {d.max():.3g})"
        ax.plot(r.solution.fields.s, d, color=color, linewidth=1.8, label=label)
        if k in starts:
            style, blabel = _start_style(starts[k], labels or ["result"], color, len(rs))
            ax.plot(r.baseline.fields.s, planar_deviation(r.baseline), label=blabel, **style)
    ax.set_xlabel(_s_label(rs))
    ax.set_ylabel("distance from best-fit plane" + _in(_unit(rs)))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    ax.margins(x=0)
    lo, hi = ax.get_ylim()
    if hi - lo < 1e-9:
        ax.set_ylim(-0.05, 1.0)
    which = _crease_words(rs, "folded crease")
    if single:
        fig.suptitle(f"{rs[0].name}: planar deviation of {which}")
    else:
        fig.suptitle(f"planar deviation of {which}\n" + _names(rs, labels),
                     fontsize="medium")
    return fig


# ---------------------------------------------------------------------------
# 6. Summary page
# ---------------------------------------------------------------------------


def summary_figure(result: Result) -> Figure:
    """Rulings, folded shape and fields on one page, energies in the title."""
    fig = Figure(figsize=(14, 10), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1.25, 1])
    ax_flat = fig.add_subplot(grid[0, 0])
    ax_3d = fig.add_subplot(grid[0, 1], projection="3d")
    sub = grid[1, :].subgridspec(1, 2)
    ax_tau = fig.add_subplot(sub[0, 0])
    ax_gamma = fig.add_subplot(sub[0, 1])
    unit = _unit(result)
    _draw_rulings(ax_flat, result.solution, unit=unit, closed=result.closed,
                  drawn=result.curve)
    ax_flat.set_title("ruling field on the flat sheet")
    _draw_folded(ax_3d, result.solution, unit, closed=result.closed)
    ax_3d.set_title("folded shape")
    _draw_fields(ax_tau, ax_gamma, [result])
    ax_tau.set_xlabel(_s_label(result))
    ax_tau.set_title("torsion")
    ax_gamma.set_title("fold angle")
    status = {FLAT: "converged, FLAT: the sheet does not fold"}.get(
        result.status, "converged" if result.converged else "NOT converged")
    fig.suptitle(f"{result.name} ({result.mode}, {status})\n{_energy_text(result)}")
    return fig


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------

SINGLE = {
    "fields": fields_figure,
    "rulings": rulings_figure,
    "folded": folded_figure,
    "regression": regression_figure,
    "deviation": deviation_figure,
    "summary": summary_figure,
}
COMPARE = {
    "fields": fields_figure,
    "regression": regression_compare_figure,
    "deviation": deviation_figure,
}


#: How long each figure takes to draw, relative (measured: ``benchmarks/bench_plot.py``):
#: :func:`foldopt.figure_files.draw_all` starts the longest first, so the processes end
#: together.
_COST = {"summary": 6, "regression": 5, "rulings": 4, "fields": 2.5, "pattern": 2.5,
         "creases": 2, "deviation": 1.5, "folded": 1.5}

def _selected(figures: Sequence[str] | None, known: dict) -> list[str]:
    if figures is None:
        return list(known)
    unknown = [f for f in figures if f not in SINGLE and f not in PATTERN_FIGURES]
    if unknown:
        raise ValueError(f"unknown figure {unknown[0]!r}; known: {', '.join(SINGLE)}; "
                         f"several creases: {', '.join(PATTERN_FIGURES)}")
    return [f for f in known if f in figures]


def overlay_stem(stems: Sequence[str]) -> str:
    """The file stem of an overlay of the results ``stems``: ``compare_<a>_vs_<b>``; for
    many or long names the first and a digest of all, so that another set of inputs
    never overwrites it."""
    import hashlib

    joined = "_vs_".join(stems)
    if len(joined) <= 80:
        return f"compare_{joined}"
    digest = hashlib.sha1("\0".join(stems).encode()).hexdigest()[:8]
    return f"compare_{stems[0][:40]}_and_{len(stems) - 1}_more_{digest}"


def plot_results(
    results: Sequence[Result],
    stems: Sequence[str],
    out_dir: str | os.PathLike,
    *,
    fmt: str = "png",
    dpi: int = 150,
    figures: Sequence[str] | None = None,
    each: bool = False,
    processes: int | None = 1,
) -> list[Path]:
    """Write the figures of one result (``<stem>_<figure>.<fmt>``) or the overlays of
    several (``<overlay_stem(stems)>_<figure>.<fmt>``, labelled by :func:`run_labels`),
    drawn side by side in ``processes`` processes (None:
    :func:`foldopt.figure_files.plot_jobs`, as ``foldopt plot`` does; forked processes,
    so not from a threaded program such as a notebook kernel). Raises
    :class:`foldopt.figure_files.FigureError` naming a figure that cannot be drawn.

    ``figures`` selects by name (:data:`FIGURES`; default all). With several results
    only the overlays (:data:`COMPARE_FIGURES`) are drawn, plus each result's own
    figures with ``each`` (or those of ``figures`` that have no overlay).
    """
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; use one of {', '.join(FORMATS)}")
    single = _selected(figures, SINGLE)
    compare: list[str] = []
    if len(results) > 1:
        compare = _selected(figures, COMPARE)
        if not each:
            single = [] if figures is None else [f for f in single if f not in COMPARE]
    # Real sizes on the axes when every result has the same length unit.
    physical = [in_physical_units(r) for r in results]
    if len({length_unit(r) for r in physical}) == 1:
        results = physical
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs: list[tuple] = []  # (figure name, function, its arguments, path)
    for r, stem in zip(results, stems, strict=True):
        if r.creases:  # several creases: their own figures (foldopt.plots_pattern)
            from foldopt.plots_pattern import PATTERN

            chosen = [n for n in PATTERN if (figures is None and (single or len(results) == 1))
                      or (figures is not None and n in figures)]
            jobs += [(name, PATTERN[name], (r,), out / f"{stem}_{name}.{fmt}")
                     for name in chosen]
            continue
        jobs += [(name, SINGLE[name], (r,), out / f"{stem}_{name}.{fmt}") for name in single]
    if compare:
        labels = run_labels(results, stems)
        overlay = overlay_stem(stems)
        jobs += [(name, COMPARE[name], (list(results), labels),
                  out / f"{overlay}_{name}.{fmt}") for name in compare]
    return draw_all(jobs, fmt, dpi, processes, _COST)


def plot_files(
    paths: Sequence[str | os.PathLike],
    *,
    out_dir: str | os.PathLike | None = None,
    fmt: str = "png",
    dpi: int = 150,
    figures: Sequence[str] | None = None,
    each: bool = False,
    processes: int | None = 1,
) -> list[Path]:
    """Read result files and write their figures; return the paths written.

    Figures go to ``out_dir`` (default: the folder of the first result). One
    result: all its figures, ``<stem>_<figure>.<fmt>``. Two or more: overlays of
    the fields, regression and deviation figures, ``compare_<a>_vs_<b>_<figure>.<fmt>``
    (:func:`overlay_stem`), and with ``each`` every result's own figures too.
    ``figures`` selects by name (default all); ``processes`` as :func:`plot_results`.
    Raises :class:`foldopt.store.ResultFileError` for a file that is not a result.
    """
    from foldopt.store import read_result

    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no result files given")
    results = [read_result(p) for p in paths]
    stems = [p.stem for p in paths]
    if len(set(stems)) < len(stems):  # same stem from different folders
        stems = [f"{p.stem}-{k}" for k, p in enumerate(paths)]
    folder = Path(out_dir) if out_dir is not None else paths[0].parent
    return plot_results(results, stems, folder, fmt=fmt, dpi=dpi, figures=figures, each=each,
                        processes=processes)
