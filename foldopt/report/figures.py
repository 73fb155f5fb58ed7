"""The plotly figures of a report: the folded sheet, the flat pattern, the fields.

Every function takes a :class:`~foldopt.report.scene.Scene` (or the lists in
it), so a scene with more surfaces or creases draws more traces the same way.
Traces a page script must find carry ``meta`` (``{"role": ..., "crease": k}``):
the markers of the hover link (``"marker"``) and the traces whose points name
a ruling by its grid index in ``customdata`` (``"link"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.colors import get_colorscale

from foldopt.conventions import SIDES
from foldopt.export import MV_COLORS, ruling_indices
from foldopt.export_pattern import BAND_RULING_COLOR, strip_color
from foldopt.report.labels import DENSITY, LENGTH, MODEL, PER_LENGTH, PageUnits
from foldopt.report.scene import COLOR_FIELDS, Crease, FlatPiece, RuledSurface, RulingFamily, Scene
from foldopt.result import Configuration, Result

#: Side colours (the same as the PNG figures of foldopt.plots).
SIDE_COLORS = ("#0072B2", "#E69F00")
#: The solution's curves along a crease (the creases themselves: :func:`crease_color`).
CREASE_COLOR = "#000000"
RULING_COLOR = "#2b2b2b"
BASELINE_COLOR = "#8c8c8c"
#: The linked marker: a colour no colour scale here uses.
MARKER_COLOR = "#ff00ff"
FONT = dict(family="system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif", size=13)
#: Small tick numbers as powers of ten (``2×10⁻⁴``): plotly's default SI prefixes
#: (``200µ``) read as units next to a unit such as 1/mm.
EXPONENTS = "power"
#: Rulings drawn as lines per family.
DRAWN_RULINGS = 30
#: plotly.js looks up a surface's hover values (``%{surfacecolor}``, text, customdata)
#: at wrong indices when one side of its grid is about twice the other or more
#: (seen with plotly.js 4.1: 60 x 40 works, 80 x 40 shows "-"): surface grids keep
#: their rows (rulings) and columns (points along a ruling) within this ratio.
MAX_GRID_RATIO = 1.5

#: Colour scales by kind, as explicit lists: layouts reach plotly.js unvalidated
#: (:func:`as_figure`), and plotly.js reads some names the other way round from
#: plotly.py (its "YlOrRd" runs from red to yellow) and knows no "_r" suffix.
COLOR_SCALES = {
    "signed": get_colorscale("RdBu_r"),
    "signed_positive": get_colorscale("YlOrRd"),
    "signed_negative": get_colorscale("YlGnBu_r"),
    "positive": get_colorscale("Viridis"),
    "upsilon": get_colorscale("Inferno"),
    "side": [[0.0, SIDE_COLORS[0]], [0.5, SIDE_COLORS[0]], [0.5, SIDE_COLORS[1]],
             [1.0, SIDE_COLORS[1]]],
}


def compact(a, digits: int = 5):
    """A float array as nested lists of numbers rounded to ``digits`` significant
    digits each (short in JSON), NaN and infinities as None."""
    a = np.asarray(a, dtype=float)
    finite = np.isfinite(a) & (a != 0)
    exp = np.zeros(a.shape, dtype=int)
    exp[finite] = digits - 1 - np.floor(np.log10(np.abs(a[finite]))).astype(int)
    r = np.where(np.isfinite(a), a, 0.0)
    # Divide or multiply by an exact power of ten: the result is the double nearest
    # to the rounded decimal, which prints as that decimal.
    up, down = exp >= 0, exp < 0
    r = np.where(up, np.round(r * 10.0 ** np.where(up, exp, 0)) / 10.0 ** np.where(up, exp, 0), r)
    r = np.where(down, np.round(r / 10.0 ** np.where(down, -exp, 0))
                 * 10.0 ** np.where(down, -exp, 0), r)
    if np.isfinite(a).all():
        return r.tolist()
    obj = r.astype(object)
    obj[~np.isfinite(a)] = None
    return obj.tolist()


def as_figure(traces: Sequence, layout: dict) -> dict:
    """A figure dict: the traces validated by plotly (and their arrays packed as typed
    arrays), the layout as given. Validating layouts costs plotly.py about a second a
    page (it copies them over and over); the tests validate every page's layouts
    instead (``go.Figure(figure_dict)``)."""
    return {"data": go.Figure(data=list(traces)).to_dict()["data"], "layout": layout}


def _segments(a: np.ndarray, b: np.ndarray, index: np.ndarray) -> list[list]:
    """Coordinates of segments ``a[i] -> b[i]`` for ``i`` in ``index``, None-separated."""
    dim = a.shape[1]
    pts = np.full((len(index), 3, dim), np.nan)
    pts[:, 0], pts[:, 1] = a[index], b[index]
    flat = pts.reshape(-1, dim)
    return [compact(flat[:, d]) for d in range(dim)]


# ---------------------------------------------------------------------------
# The folded sheet in 3-D
# ---------------------------------------------------------------------------


def _fan_grid(piece: FlatPiece) -> np.ndarray:
    """A fan polygon as a 2 x (p - 1) surface grid: the apex row, then the rim."""
    rim = piece.xyz[1:]
    return np.stack([np.repeat(piece.xyz[:1], len(rim), axis=0), rim])


def _grid(item: RuledSurface | FlatPiece) -> np.ndarray:
    """The folded grid of a coloured item, in single precision (a page, not a file)."""
    grid = item.xyz if isinstance(item, RuledSurface) else _fan_grid(item)
    return grid.astype(np.float32)


def _color_grid(item: RuledSurface | FlatPiece, field: str) -> np.ndarray:
    if isinstance(item, FlatPiece):
        return np.full((2, len(item.xyz) - 1), item.values[field])
    return np.asarray(item.values[field])


def _hover_text(item: RuledSurface | FlatPiece, field: str, units: PageUnits = MODEL) -> str:
    title = units.color_title(field, COLOR_FIELDS[field][0])
    where = (f"{SIDES[item.side]} side, planar (no ruling reaches it)"
             if isinstance(item, FlatPiece) else f"{item.label} side")
    if field == "side":
        return f"{where}<extra></extra>"
    if isinstance(item, FlatPiece):  # one value; a fan grid is too long for the lookup
        return f"{where}<br>{title} = {item.values[field]:g}<extra></extra>"
    return f"{where}<br>{title} = %{{surfacecolor:.4g}}<extra></extra>"


def crease_color(crease: Crease, several: bool) -> str:
    """A crease's colour in both views, as in ``foldopt plot``'s figures: of several
    creases red mountain, blue valley (``foldopt.export.MV_COLORS``); a single
    crease black (mountain or valley only as seen from one face, and its left side's
    rulings are blue)."""
    return MV_COLORS[crease.assignment] if several else CREASE_COLOR


def ruling_color(fam: RulingFamily, several: bool) -> str:
    """The colour of a ruling family in the flat pattern: by side for a single crease
    (as ``foldopt plot``'s pattern of one crease), by strip for several (as its pattern
    of several: ``foldopt.export_pattern.strip_color``, the bands grey)."""
    if not several:
        return SIDE_COLORS[fam.side % len(SIDE_COLORS)]
    return BAND_RULING_COLOR if fam.kind == "band" else strip_color(fam.strip, fam.kind)


def colored_items(scene: Scene) -> list[RuledSurface | FlatPiece]:
    """The pieces a colour field paints, in trace order."""
    return [*scene.surfaces, *scene.pieces]


def surface_traces(scene: Scene, field: str, *, coloraxis: str = "coloraxis",
                   name: str = "folded sheet", units: PageUnits = MODEL) -> list[go.Surface]:
    """One ``Surface`` per ruled surface and per planar piece, sharing ``coloraxis``."""
    traces = []
    for k, item in enumerate(colored_items(scene)):
        grid = _grid(item)
        traces.append(go.Surface(
            x=grid[..., 0], y=grid[..., 1], z=grid[..., 2],
            surfacecolor=_color_grid(item, field).astype(np.float32),
            coloraxis=coloraxis, name=name, legendgroup="sheet", showlegend=k == 0,
            hovertemplate=_hover_text(item, field, units),
            lighting=dict(ambient=0.65, diffuse=0.6, specular=0.05, roughness=0.9),
            contours=dict(x=dict(highlight=False), y=dict(highlight=False),
                          z=dict(highlight=False)),
        ))
    return traces


def baseline_traces(scene: Scene) -> list:
    """The planar-uniform baseline: grey translucent surfaces and its crease, hidden
    until its legend entry is clicked."""
    traces: list = []
    grey = [[0.0, BASELINE_COLOR], [1.0, BASELINE_COLOR]]
    for k, item in enumerate(colored_items(scene)):
        grid = _grid(item)
        traces.append(go.Surface(
            x=grid[..., 0], y=grid[..., 1], z=grid[..., 2],
            surfacecolor=np.zeros(grid.shape[:2], dtype=np.float32), colorscale=grey,
            showscale=False, opacity=0.45, name="planar-uniform baseline",
            legendgroup="baseline", showlegend=k == 0, visible="legendonly",
            hovertemplate="planar-uniform baseline<extra></extra>",
        ))
    for crease in scene.creases:
        traces.append(go.Scatter3d(
            x=crease.xyz[:, 0], y=crease.xyz[:, 1], z=crease.xyz[:, 2], mode="lines",
            line=dict(color="#555555", width=5, dash="dash"), name="baseline crease",
            legendgroup="baseline", showlegend=False, visible="legendonly", hoverinfo="skip",
        ))
    return traces


def line_traces_3d(scene: Scene, *, rulings: int = DRAWN_RULINGS, link: bool = True,
                   units: PageUnits = MODEL) -> list:
    """The drawn rulings of every family and every crease (hover on the crease links)."""
    traces: list = []
    s_unit = units.after(LENGTH)
    several = len(scene.creases) > 1
    for c, crease in enumerate(scene.creases):
        n = len(crease.s)
        index = ruling_indices(n, rulings)
        for fam in crease.families:
            x, y, z = _segments(fam.a_xyz, fam.b_xyz, index)
            traces.append(go.Scatter3d(
                x=x, y=y, z=z, mode="lines", line=dict(color=RULING_COLOR, width=3),
                name="rulings", legendgroup="rulings",
                showlegend=c == 0 and fam is crease.families[0],
                hoverinfo="skip",
            ))
        traces.append(go.Scatter3d(
            x=crease.xyz[:, 0], y=crease.xyz[:, 1], z=crease.xyz[:, 2], mode="lines",
            line=dict(color=crease_color(crease, several), width=9), name=crease.label,
            customdata=np.arange(n), meta={"role": "link", "crease": c} if link else None,
            hovertemplate=f"{crease.label}, s = %{{text}}{s_unit}<extra></extra>",
            text=[f"{s:.4g}" for s in crease.s],
        ))
    return traces


def marker_traces_3d(scene: Scene) -> list[go.Scatter3d]:
    """Empty traces the page script fills with the marked ruling of each crease."""
    return [go.Scatter3d(
        x=[], y=[], z=[], mode="lines+markers", name="marked ruling",
        line=dict(color=MARKER_COLOR, width=12), marker=dict(color=MARKER_COLOR, size=5),
        hoverinfo="skip", showlegend=False, meta={"role": "marker", "crease": c},
    ) for c in range(len(scene.creases))]


def coloraxis_layout(field: str, lo: float, hi: float, units: PageUnits = MODEL) -> dict:
    """The shared colour axis of ``field`` over ``[lo, hi]``: a signed field of one
    sign gets a one-sided scale, one of both signs a diverging scale centred on 0."""
    kind = COLOR_FIELDS[field][1]
    if kind == "signed" and lo >= 0:
        kind = "signed_positive"
    elif kind == "signed" and hi <= 0:
        kind = "signed_negative"
    return dict(
        colorscale=COLOR_SCALES[kind], cmin=lo, cmax=hi, showscale=kind != "side",
        colorbar=dict(title=dict(text=units.color_title(field, COLOR_FIELDS[field][0]),
                                 side="right"), thickness=14,
                      len=0.75, exponentformat=EXPONENTS),
    )


def camera_eye(crease: np.ndarray, points: np.ndarray, aspect: np.ndarray,
               distance: float = 1.3) -> dict:
    """The first view: from the side the surfaces rise to (the normal of the crease's
    best-fit plane, turned that way), tilted 45 degrees towards the bulge of the
    crease, so that both sides and the crease between them are in sight. plotly's
    eye is in the box of the scene, drawn at one scale on every axis, which keeps
    directions."""
    def plane(p):
        c = p.mean(axis=0)
        _, sv, vt = np.linalg.svd(p - c, full_matrices=False)
        return c, sv, vt

    c, sv, vt = plane(crease)
    if len(sv) < 2 or sv[1] < 1e-6 * sv[0]:  # a straight crease: the sheet's plane
        c, _, vt = plane(points)
    normal, minor = vt[2], vt[1]
    if float(np.mean((points - c) @ normal)) < 0:
        normal = -normal
    if float((crease[len(crease) // 2] - c) @ minor) < 0:
        minor = -minor
    direction = normal + minor
    # Stand back by the diagonal of the box (``aspect``: its sides, the longest 1).
    eye = direction / np.linalg.norm(direction) * distance * float(np.linalg.norm(aspect))
    return dict(eye=dict(x=float(eye[0]), y=float(eye[1]), z=float(eye[2])))


def scene_box(points: np.ndarray, floor: float = 0.2) -> tuple[list[list[float]], np.ndarray]:
    """Axis ranges at one scale for all three axes, each at least ``floor`` of the
    largest extent (a nearly flat sheet gets a box, not a slab plotly cannot frame),
    and the matching aspect ratio (largest 1)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = hi - lo
    size = float(extent.max()) or 1.0
    half = 0.52 * np.maximum(extent, floor * size)
    centre = 0.5 * (lo + hi)
    ranges = [[float(c - h), float(c + h)] for c, h in zip(centre, half, strict=True)]
    return ranges, half / half.max()


def _ticks(aspect: float) -> int:
    """At most this many ticks on a 3-D axis drawn ``aspect`` of the box's longest side
    (plotly.js crowds the labels of a short axis seen at a slant)."""
    return max(3, round(8 * aspect))


def scene_layout(scene: Scene, *also: Scene, units: PageUnits = MODEL) -> dict:
    """The 3-D scene: true aspect ratio (:func:`scene_box`) and the first view."""
    unit = units.suffix(LENGTH)
    axis = dict(showbackground=True, backgroundcolor="#f6f7f9", gridcolor="#dde1e6",
                zerolinecolor="#c4c9d0", showspikes=False)
    points = np.concatenate([s.points_xyz() for s in (scene, *also)])
    crease = np.concatenate([c.xyz for c in scene.creases])
    ranges, aspect = scene_box(points)
    return dict(aspectmode="manual",
                aspectratio=dict(x=float(aspect[0]), y=float(aspect[1]), z=float(aspect[2])),
                camera=camera_eye(crease, points, aspect),
                **{f"{a}axis": dict(axis, title=dict(text=a + unit), range=ranges[i],
                                    nticks=_ticks(float(aspect[i])), exponentformat=EXPONENTS)
                   for i, a in enumerate("xyz")})


def folded_figure(scene: Scene, baseline: Scene | None, ranges: dict[str, tuple[float, float]],
                  *, field: str = "kappa", height: int = 560, units: PageUnits = MODEL) -> dict:
    """The folded sheet coloured by ``field`` (a menu switches among :data:`COLOR_FIELDS`),
    its rulings and crease, the baseline as a toggleable second surface, the link marker;
    axes, colour bars and hovers name ``units``.

    The menu holds every field's colours for every surface (a figure dict,
    :func:`as_figure`).
    """
    colored = surface_traces(scene, field, units=units)
    traces = [*colored, *line_traces_3d(scene, units=units),
              *(baseline_traces(baseline) if baseline is not None else []),
              *marker_traces_3d(scene)]
    items = colored_items(scene)
    idx = list(range(len(colored)))
    buttons = []
    for key, (title, _) in COLOR_FIELDS.items():
        colors = [compact(_color_grid(it, key), 4) for it in items]
        buttons.append(dict(
            label=title, method="update",
            args=[{"surfacecolor": colors,
                   "hovertemplate": [_hover_text(it, key, units) for it in items]},
                  {"coloraxis": coloraxis_layout(key, *ranges[key], units)}, idx],
        ))
    return as_figure(traces, dict(
        height=height, margin=dict(l=0, r=0, t=36, b=0), font=FONT,
        paper_bgcolor="white",
        scene=scene_layout(scene, *([baseline] if baseline else []), units=units),
        coloraxis=coloraxis_layout(field, *ranges[field], units),
        legend=dict(orientation="h", x=0.01, y=0.01, xanchor="left", yanchor="bottom",
                    bgcolor="rgba(255,255,255,0.85)", itemclick="toggle"),
        uirevision="keep",
        updatemenus=[dict(
            buttons=buttons, type="dropdown", x=0.01, y=1.0, xanchor="left",
            yanchor="bottom", active=list(COLOR_FIELDS).index(field), showactive=True,
            bgcolor="white", pad=dict(t=2, b=2))],
    ))


# ---------------------------------------------------------------------------
# The flat pattern
# ---------------------------------------------------------------------------


def pattern_traces(scene: Scene, *, rulings: int = DRAWN_RULINGS,
                   units: PageUnits = MODEL) -> list:
    """The flat sheet: planar pieces shaded, rulings by side, outline, creases, markers."""
    traces: list = []
    s_unit = units.after(LENGTH)
    several = len(scene.creases) > 1
    for k, piece in enumerate(scene.pieces):
        poly = np.concatenate([piece.xy, piece.xy[:1]])
        traces.append(go.Scatter(
            x=poly[:, 0], y=poly[:, 1], mode="lines", fill="toself",
            fillcolor="rgba(150,150,150,0.25)", line=dict(width=0), name="planar (no ruling)",
            legendgroup="planar", showlegend=k == 0, hoverinfo="skip",
        ))
    for c, crease in enumerate(scene.creases):
        index = ruling_indices(len(crease.s), rulings)
        for fam in crease.families:
            x, y = _segments(fam.a_xy, fam.b_xy, index)
            traces.append(go.Scatter(
                x=x, y=y, mode="lines", name=f"{fam.label} rulings", hoverinfo="skip",
                line=dict(color=ruling_color(fam, several), width=1.2),
            ))
        del c
    for k, outline in enumerate(scene.outlines_xy):
        poly = np.concatenate([outline, outline[:1]])
        traces.append(go.Scatter(
            x=poly[:, 0], y=poly[:, 1], mode="lines", line=dict(color="#333333", width=1.5),
            name="sheet outline", showlegend=k == 0, hoverinfo="skip",
        ))
    for c, crease in enumerate(scene.creases):
        n = len(crease.s)
        traces.append(go.Scatter(
            x=crease.xy[:, 0], y=crease.xy[:, 1], mode="lines",
            line=dict(color=crease_color(crease, several), width=3.5), name=crease.label,
            customdata=np.arange(n), meta={"role": "link", "crease": c},
            text=[f"{s:.4g}" for s in crease.s],
            hovertemplate=f"s = %{{text}}{s_unit}<extra></extra>",
        ))
    for c in range(len(scene.creases)):
        traces.append(go.Scatter(
            x=[], y=[], mode="lines+markers", line=dict(color=MARKER_COLOR, width=4),
            marker=dict(color=MARKER_COLOR, size=8), name="marked ruling", showlegend=False,
            hoverinfo="skip", meta={"role": "marker", "crease": c},
        ))
    return traces


def pattern_figure(scene: Scene, *, height: int = 560, units: PageUnits = MODEL) -> dict:
    """The flat pattern at true aspect ratio (one unit of x is one unit of y)."""
    flat = f"(flat, {units.length})" if units.physical else "(flat)"
    return as_figure(pattern_traces(scene, units=units), dict(
        height=height, margin=dict(l=50, r=10, t=36, b=40), font=FONT,
        xaxis=dict(title=dict(text=f"x {flat}"), zeroline=False, constrain="domain"),
        yaxis=dict(title=dict(text=f"y {flat}"), zeroline=False, scaleanchor="x", scaleratio=1,
                   constrain="domain"),
        legend=dict(orientation="h", x=0.0, y=1.0, xanchor="left", yanchor="bottom"),
        hovermode="closest", hoverdistance=12, uirevision="keep",
    ))


# ---------------------------------------------------------------------------
# Fields along a crease
# ---------------------------------------------------------------------------


def v0_clip(configs: Sequence[Configuration]) -> float:
    """Where the v0 panel clips: five times the next 1-2-5 number above the longest
    ruling (beyond that the surface is nearly cylindrical there)."""
    width = max((float(np.max(c.side(n).v_exit, initial=0.0)) for c in configs for n in SIDES),
                default=0.0)
    if not width > 0:
        return 10.0
    base = 10.0 ** math.floor(math.log10(width))
    lin = next(m * base for m in (1, 2, 5, 10) if m * base >= width * (1 - 1e-12))
    return 5.0 * lin


def _v0_text(inv_v0: np.ndarray, unit: str = "") -> list[str]:
    """``v0`` as a hover shows it, with ``unit`` (``" mm"``; "∞ (cylinder)" where the
    rulings are parallel)."""
    return ["∞ (cylinder)" if x == 0 else f"{1.0 / x:.4g}{unit}" for x in inv_v0]


def fields_figure(result: Result, *, crease: int = 0, height: int = 860,
                  units: PageUnits = MODEL) -> dict:
    """Torsion, fold angle, ruling angles, ``v0`` and ruling energy along the crease,
    stacked on one ``s`` axis; every point names its ruling (``customdata``). The
    result's arrays are in ``units`` (:func:`foldopt.result.in_physical_units`), which
    the axes name; the ruling energy is shown in ``units``' density unit."""
    sol, base = result.solution, result.baseline
    f, fb = sol.fields, base.fields
    n = len(f.s)
    idx = np.arange(n)
    clip = v0_clip([sol, base])
    # Titles of one line that fit the height of a row (about 20 characters).
    rows = ["torsion τ" + units.suffix(PER_LENGTH), "fold angle γ (rad)", "ruling angle β (rad)",
            f"v0 ({units.length}), |v0| ≤ {clip:g}" if units.physical
            else f"v0 (where |v0| ≤ {clip:g})",
            f"energy e_R{units.suffix(DENSITY)}" if units.physical else "ruling energy e_R"]
    traces: list = []
    link = {"role": "link", "crease": crease}

    symbols = {1: "τ", 2: "γ", 3: "β", 4: "v0", 5: "e_R"}
    # The unit after a hovered number (a hover text names its own: "rad = °", "mm").
    after = {1: units.after(PER_LENGTH), 2: " rad", 3: " rad", 4: units.after(LENGTH),
             5: units.after(DENSITY)}

    def line(row, y, name, color, *, dash=None, width=2.2, text=None, fmt=".4g", group=None,
             legend=True, linked=True):
        what = f"{symbols[row]} {name}" if not name.startswith(symbols[row]) else name
        traces.append(go.Scatter(
            x=f.s, y=y, mode="lines", name=name, line=dict(color=color, width=width, dash=dash),
            customdata=idx if linked else None, meta=link if linked else None,
            text=text, legendgroup=group or name, showlegend=legend,
            hovertemplate=(f"{what}: %{{text}}" if text is not None else
                           f"{what}: %{{y:{fmt}}}{after[row]}") + "<extra></extra>",
            xaxis="x", yaxis="y" if row == 1 else f"y{row}",
        ))

    line(1, f.tau, "solution", CREASE_COLOR, group="solution")
    line(1, fb.tau, "planar-uniform", BASELINE_COLOR, dash="dash", width=1.6,
         group="baseline", linked=False)
    line(2, f.gamma, "solution", CREASE_COLOR, group="solution", legend=False,
         text=[f"{g:.4g} rad = {math.degrees(g):.2f}°" for g in f.gamma])
    line(2, fb.gamma, "planar-uniform", BASELINE_COLOR, dash="dash", width=1.6,
         group="baseline", legend=False, linked=False)
    line(2, np.full(n, result.gamma0), "γ0 (preset)", "#009E73", dash="dot", width=1.4,
         linked=False)
    for k, name in enumerate(SIDES):
        side, color = sol.side(name), SIDE_COLORS[k]
        line(3, side.beta, f"{name}", color, group=name,
             text=[f"{b:.4g} rad = {math.degrees(b):.2f}°" for b in side.beta])
        with np.errstate(divide="ignore"):
            v0 = 1.0 / side.inv_v0
        # Beyond the clip the edge of regression is far away (nearly cylindrical):
        # a gap, not a wall at the clip.
        line(4, np.where(np.abs(v0) <= clip, v0, np.nan), f"{name}", color, group=name,
             legend=False, text=_v0_text(side.inv_v0, units.after(LENGTH)))
        line(5, units.shown(DENSITY, side.ruling_energy), f"{name}", color, group=name,
             legend=False)
    # One x axis, the rows stacked as y axes on it: hovering one row shows every row
    # (``hoversubplots="axis"``) and names one grid point for the link.
    gap, count = 0.03, len(rows)
    size = (1.0 - gap * (count - 1)) / count
    layout: dict = {}
    for r, title in enumerate(rows, start=1):
        top = 1.0 - (r - 1) * (size + gap)
        layout["yaxis" if r == 1 else f"yaxis{r}"] = dict(
            domain=[top - size, top], title=dict(text=title, font=dict(size=12)),
            anchor="x", zeroline=False, exponentformat=EXPONENTS, automargin=True)
    layout.update(
        xaxis=dict(title=dict(text="s (arc length along the crease"
                              + (f", {units.length})" if units.physical else ")")),
                   anchor="y" + str(count),
                   hoverformat=".4g",
                   unifiedhovertitle=dict(text="s = %{x:.4g}" + units.after(LENGTH)),
                   showspikes=True, spikemode="across", spikesnap="data", spikethickness=1,
                   spikecolor="#888", spikedash="solid"),
        height=height, margin=dict(l=70, r=20, t=30, b=50), font=FONT,
        hovermode="x unified", hoversubplots="axis", hoverlabel=dict(namelength=-1),
        legend=dict(orientation="h", x=0.0, y=1.0, xanchor="left", yanchor="bottom"),
        uirevision="keep",
    )
    return as_figure(traces, layout)
