"""The page of a sweep: the grid, the energy and fold-angle maps, every point's shape.

The sweep is read through :func:`foldopt.sweep.read_sweep`; each finished
point's own result file (in the sweep's folder) through
:func:`foldopt.store.read_result`, for its 3-D shape.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from plotly.subplots import make_subplots

from foldopt.report import figures as fg
from foldopt.report.page import CONFIG, ReportError, esc, figure_html, relative_link, render
from foldopt.report.scene import Scene, color_range, scene_from_result

#: ``status`` codes of ``sweep.h5`` (docs/sweep.md).
STATUS = {0: "pending", 1: "done", 2: "not converged", 3: "failed"}
#: Rulings per side of each point's surface grid (within figures.MAX_GRID_RATIO of
#: the points per ruling), and rulings drawn as lines.
POINT_ROWS, POINT_SEGMENTS, POINT_RULINGS = 26, 20, 16
#: Above this many cells the maps leave the numbers out of the cells.
CELL_TEXT_LIMIT = 64
#: At most this many slices of the maps along the axes beyond the first two.
MAX_SLICES = 200

MAPS = (
    ("energy/total", "total energy E", "{:.4g}", "Viridis"),
    ("reduction", "reduction vs planar-uniform (%)", "{:.1f}", "Blues"),
    ("gamma_min", "smallest fold angle γ (°)", "{:.1f}", "Cividis"),
    ("gamma_max", "largest fold angle γ (°)", "{:.1f}", "Cividis"),
)


@dataclass(frozen=True)
class PointView:
    """One point of the sweep as the page shows it."""

    number: int
    coords: tuple[int, ...]
    label: str
    status: str
    message: str
    file: Path | None
    scene: Scene | None
    missing: str


def _leaves(keys: list[str]) -> list[str]:
    leaves = [k.rsplit(".", 1)[-1] for k in keys]
    return leaves if len(set(leaves)) == len(leaves) else keys


def _maps(data) -> tuple[tuple[str, str, str, str], ...]:
    """:data:`MAPS`, the energy's title with its unit where the sweep has one."""
    return tuple((n, data.energy_label(title) if n == "energy/total" else title, f, s)
                 for n, title, f, s in MAPS)


def _map_values(data, name: str) -> np.ndarray:
    if name.startswith(("energy/", "baseline/")):  # joules (mJ, ...) where it has units
        return data.energy(name)
    a = np.asarray(data.arrays[name], dtype=float)
    if name == "reduction":
        return 100.0 * a
    if name.startswith("gamma_"):
        return np.degrees(a)
    return a


def points_of(data, folder: Path) -> list[PointView]:
    """Every point: its label, status, message and (when finished) its scene."""
    keys = [key for key, _, _ in data.axes]
    names = _leaves(keys)
    status = np.asarray(data.arrays["status"])
    shape = status.shape
    files = np.asarray(data.arrays.get("file", np.full(shape, "", dtype=object)), dtype=object)
    messages = np.asarray(data.arrays.get("message", np.full(shape, "", dtype=object)),
                          dtype=object)
    views = []
    for number in range(status.size):
        coords = (np.unravel_index(number, shape) if not data.zipped
                  else (number,) * len(keys))
        coords = tuple(int(c) for c in coords)
        at = coords if not data.zipped else (number,)
        label = ", ".join(f"{n}={labels[c]}" for n, (_, _, labels), c
                          in zip(names, data.axes, coords, strict=True))
        code = int(status[at])
        name = str(files[at] or "")
        path = folder / name if name else None
        scene, missing = None, ""
        if code in (1, 2) and path is not None:
            scene, missing = _point_scene(path)
        elif code == 3:
            missing = "this point failed: " + (str(messages[at]) or "no message recorded")
        else:
            missing = "this point has no result yet (the sweep has not reached it)"
        views.append(PointView(number=number, coords=coords, label=label,
                               status=STATUS.get(code, str(code)), message=str(messages[at]),
                               file=path, scene=scene, missing=missing))
    return views


def _point_scene(path: Path) -> tuple[Scene | None, str]:
    from foldopt.store import ResultFileError, read_result

    try:
        result = read_result(path)
    except ResultFileError as exc:
        return None, f"its result file cannot be read: {exc}"
    return scene_from_result(result, rows=POINT_ROWS, segments=POINT_SEGMENTS), ""


# ---------------------------------------------------------------------------
# Maps
# ---------------------------------------------------------------------------


def _slices(shape: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Index tuples of the axes beyond the first two (one slice of the maps each)."""
    rest = [range(n) for n in shape[2:]]
    return list(itertools.islice(itertools.product(*rest), MAX_SLICES))


#: Marks over the maps: status code -> (word, marker symbol, colour).
MARKS = {3: ("failed", "x-thin", "#c0262d"), 2: ("not converged", "circle-open", "#a15c00")}


def _marks(status: np.ndarray, number: np.ndarray, label: np.ndarray, x: list, y: list | None,
           code: int) -> dict:
    """Where the points of status ``code`` are on a map (2-D: ``[row, column]`` arrays
    with ``x`` the column labels, ``y`` the row labels; 1-D: ``y`` None, at height 0)."""
    word = MARKS[code][0]
    if y is None:
        at = np.nonzero(status == code)[0]
        return dict(x=[x[i] for i in at], y=[0.0] * len(at),
                    customdata=[int(number[i]) for i in at],
                    text=[f"{label[i]}: {word}" for i in at])
    rows, cols = np.nonzero(status == code)
    return dict(x=[x[c] for c in cols], y=[y[r] for r in rows],
                customdata=[int(number[r, c]) for r, c in zip(rows, cols, strict=True)],
                text=[f"{label[r, c]}: {word}" for r, c in zip(rows, cols, strict=True)])


def _mark_trace(code: int, marks: dict, point_meta: dict) -> go.Scatter:
    word, symbol, color = MARKS[code]
    return go.Scatter(**marks, mode="markers", name=word, showlegend=False, meta=point_meta,
                      marker=dict(symbol=symbol, size=18, line=dict(width=3, color=color)),
                      hovertemplate="%{text}<extra></extra>")


def maps_figure(data, views: list[PointView]) -> go.Figure:
    """The energy and fold-angle maps: heatmaps over the first two grid axes (a menu
    picks the slice along further axes), or lines for one axis or a zipped sweep.
    Failed points are crossed out, unconverged ones ringed, both named on hover; a
    click on any point shows its folded sheet."""
    status = np.asarray(data.arrays["status"])
    number = np.arange(status.size).reshape(status.shape)
    label = np.array([v.label for v in views], dtype=object).reshape(status.shape)
    maps = _maps(data)  # with the energy's unit, where the sweep has one
    fig = make_subplots(rows=2, cols=2, subplot_titles=[m[1] for m in maps],
                        horizontal_spacing=0.14, vertical_spacing=0.16)
    keys = [key for key, _, _ in data.axes]
    point_meta = {"role": "point"}
    menus, annotations = [], []
    per_map = 1 + len(MARKS)
    if not data.zipped and len(keys) >= 2:
        xs, ys = list(data.axes[0][2]), list(data.axes[1][2])
        slices = _slices(status.shape)

        def cut(a, sl):
            return a[(slice(None), slice(None), *sl)].T  # rows: axis 1, columns: axis 0

        def restyle(sl) -> dict:
            """Every trace's data for the slice ``sl``, in trace order."""
            out: dict[str, list] = {"z": [], "customdata": [], "text": [], "x": [], "y": []}
            for name, *_ in maps:
                out["z"].append(fg.compact(cut(_map_values(data, name), sl)))
                out["customdata"].append(cut(number, sl).tolist())
                out["text"].append(cut(label, sl).tolist())
                out["x"].append(xs)
                out["y"].append(ys)
                for code in MARKS:
                    m = _marks(cut(status, sl), cut(number, sl), cut(label, sl), xs, ys, code)
                    out["z"].append(None)
                    for key in ("customdata", "text", "x", "y"):
                        out[key].append(m[key])
            return out

        text_cells = status.shape[0] * status.shape[1] <= CELL_TEXT_LIMIT
        for k, (name, title, _fmt, scale) in enumerate(maps):
            row, col = divmod(k, 2)
            sl = slices[0]
            fig.add_trace(go.Heatmap(
                x=xs, y=ys, z=cut(_map_values(data, name), sl), colorscale=scale,
                customdata=cut(number, sl), text=cut(label, sl),
                texttemplate="%{z:.4g}" if text_cells else None, xgap=1, ygap=1,
                hovertemplate="%{text}<br>" + title + " = %{z:.4g}<extra></extra>",
                colorbar=dict(len=0.38, thickness=12, x=0.43 + 0.57 * col,
                              y=0.81 - 0.62 * row), meta=point_meta,
            ), row=row + 1, col=col + 1)
            for code in MARKS:
                marks = _marks(cut(status, sl), cut(number, sl), cut(label, sl), xs, ys, code)
                fig.add_trace(_mark_trace(code, marks, point_meta), row=row + 1, col=col + 1)
            # the maps share their axes: titles on the outer edges only
            fig.update_xaxes(title_text=keys[0] if row == 1 else None, type="category",
                             row=row + 1, col=col + 1)
            fig.update_yaxes(title_text=keys[1] if col == 0 else None, type="category",
                             row=row + 1, col=col + 1)
        if len(slices) > 1:
            names = _leaves(keys)[2:]
            buttons = [dict(
                label=", ".join(f"{n} = {data.axes[2 + d][2][i]}"
                                for d, (n, i) in enumerate(zip(names, sl, strict=True))),
                method="restyle", args=[restyle(sl), list(range(per_map * len(maps)))],
            ) for sl in slices]
            menus.append(dict(buttons=buttons, type="dropdown", x=0.1, y=1.1,
                              xanchor="left", yanchor="bottom"))
            annotations.append(dict(text="maps at", x=0.095, y=1.1, xref="paper",
                                    yref="paper", xanchor="right", yanchor="bottom",
                                    showarrow=False, yshift=4))
    else:
        numbers = data.axes[0][1]
        x = list(numbers) if numbers is not None else list(data.axes[0][2])
        flat_status = status.reshape(-1)
        labels = label.reshape(-1)
        for k, (name, title, _fmt, _scale) in enumerate(maps):
            row, col = divmod(k, 2)
            fig.add_trace(go.Scatter(
                x=x, y=_map_values(data, name).reshape(-1), mode="lines+markers",
                marker=dict(size=8, color="#1f4e89"), line=dict(color="#1f4e89"),
                customdata=np.arange(len(x)), text=list(labels), showlegend=False,
                hovertemplate="%{text}<br>" + title + " = %{y:.4g}<extra></extra>",
                meta=point_meta,
            ), row=row + 1, col=col + 1)
            for code in MARKS:
                marks = _marks(flat_status, np.arange(len(x)), labels, x, None, code)
                fig.add_trace(_mark_trace(code, marks, point_meta), row=row + 1, col=col + 1)
            fig.update_xaxes(title_text=keys[0] + (" (paired)" if data.zipped else "")
                             if row == 1 else None, row=row + 1, col=col + 1)
    for a in fig.layout.annotations:  # the subplot titles
        a.font = dict(size=14)
    fig.update_layout(height=720, margin=dict(l=70, r=30, t=100 if menus else 60, b=60),
                      font=fg.FONT, updatemenus=menus,
                      hovermode="closest")
    for a in annotations:
        fig.add_annotation(a)
    return fig


# ---------------------------------------------------------------------------
# Each point's shape
# ---------------------------------------------------------------------------


def point_traces(scene: Scene, ranges: tuple[float, float]) -> dict:
    """A point's folded sheet (coloured by principal curvature on the sweep's common
    scale) as figure JSON for the page script."""
    traces = fg.surface_traces(scene, "kappa") + fg.line_traces_3d(
        scene, rulings=POINT_RULINGS, link=False)
    return json.loads(pio.to_json(fg.as_figure(traces, {}), validate=False))


def point_layout(views: list[PointView], ranges: tuple[float, float]) -> dict:
    scenes = [v.scene for v in views if v.scene is not None]
    layout = dict(
        height=540, margin=dict(l=0, r=0, t=10, b=0), font=fg.FONT,
        paper_bgcolor="white", showlegend=False, uirevision="points",
        coloraxis=fg.coloraxis_layout("kappa", *ranges),
    )
    if scenes:
        layout["scene"] = fg.scene_layout(scenes[0])
    return json.loads(pio.to_json({"data": [], "layout": layout}, validate=False))["layout"]


def point_scene_layout(scene: Scene) -> dict:
    """The axis ranges and aspect of one point's box (the camera stays the sweep's)."""
    full = fg.scene_layout(scene)
    return {k: full[k] for k in ("aspectratio", "xaxis", "yaxis", "zaxis")}


def point_info(view: PointView, out: Path, numbers: dict[str, float]) -> str:
    """The side card of a point: its name, status, numbers, file and page."""
    chip = {"done": "chip", "not converged": "chip warn", "failed": "chip bad"}.get(
        view.status, "chip warn")
    rows = [(numbers.get("energy word", "total energy"), _num(numbers["energy/total"])),
            (numbers.get("baseline word", "planar-uniform"), _num(numbers["baseline/total"])),
            ("reduction", _num(100 * numbers["reduction"], "{:.2f} %")),
            ("fold angle γ", _num(math.degrees(numbers["gamma_min"]), "{:.1f}°") + " … "
             + _num(math.degrees(numbers["gamma_max"]), "{:.1f}°")),
            ("smallest Υ at the exits", _num(numbers["upsilon_min"], "{:.4g}"))]
    html_rows = "".join(f"<tr><td>{esc(k)}</td><td class='num'>{esc(v)}</td></tr>"
                        for k, v in rows)
    parts = [f'<p><b>{esc(view.label)}</b> <span class="{chip}">{esc(view.status)}</span></p>',
             f"<table>{html_rows}</table>"]
    if view.file is not None and view.file.is_file():
        links = [f'<a href="{esc(relative_link(view.file, out))}">{esc(view.file.name)}</a>']
        page = view.file.with_suffix(".html")
        if page.is_file():
            links.append(f'<a href="{esc(relative_link(page, out))}">its page</a>')
        else:
            links.append(f"its page: <code>foldopt report {esc(view.file.name)}</code>")
        parts.append("<p>" + "<br>".join(links) + "</p>")
    if view.message and view.status == "not converged":  # a failed one's is in the view
        parts.append(f"<p>{esc(view.message)}</p>")
    return "".join(parts)


def _num(x: float, fmt: str = "{:.5g}") -> str:
    return fmt.format(x) if math.isfinite(x) else "—"


def points_table(data, views: list[PointView], out: Path) -> str:
    keys = _leaves([key for key, _, _ in data.axes])
    flat = {name: _map_values(data, name).reshape(-1) if name == "energy/total" else
            np.asarray(data.arrays[name], dtype=float).reshape(-1)
            for name in ("energy/total", "reduction", "gamma_min", "gamma_max", "upsilon_min")}
    outcome = data.arrays.get("outcome")  # 2.0 on
    flat_k = (np.zeros(len(views), dtype=bool) if outcome is None
              else np.asarray(outcome).astype(str).reshape(-1) == "flat")
    head = "".join(f"<th>{esc(k)}</th>" for k in keys) + (
        f"<th>status</th><th class='num'>{esc(data.energy_label('E total'))}</th>"
        "<th class='num'>reduction</th>"
        "<th class='num'>γ min (°)</th><th class='num'>γ max (°)</th>"
        "<th class='num'>Υ min</th><th>file</th><th>message</th>")
    rows = []
    for v in views:
        k = v.number
        cls = {"failed": " class='failed'", "not converged": " class='notconv'"}.get(v.status, "")
        cells = "".join(f"<td>{esc(data.axes[d][2][c])}</td>" for d, c in enumerate(v.coords))
        link = (f'<a href="{esc(relative_link(v.file, out))}">{esc(v.file.name)}</a>'
                if v.file is not None and v.file.is_file() else "")
        rows.append(
            f"<tr{cls}>{cells}<td><a href='#points' onclick='foldoptShowPoint({k})'>"
            f"{esc(v.status + (' (relaxes flat)' if flat_k[k] else ''))}</a></td>"
            f"<td class='num'>{_num(flat['energy/total'][k])}</td>"
            f"<td class='num'>{_num(100 * flat['reduction'][k], '{:.2f} %')}</td>"
            f"<td class='num'>{_num(math.degrees(flat['gamma_min'][k]), '{:.2f}')}</td>"
            f"<td class='num'>{_num(math.degrees(flat['gamma_max'][k]), '{:.2f}')}</td>"
            f"<td class='num'>{_num(flat['upsilon_min'][k], '{:.4g}')}</td>"
            f"<td>{link}</td><td>{esc(v.message if v.status != 'done' else '')}</td></tr>")
    return f"<div class='scroll'><table><tr>{head}</tr>{''.join(rows)}</table></div>"


def grid_table(data) -> str:
    rows = "".join(
        f"<tr><td><code>{esc(key)}</code></td><td class='num'>{len(labels)}</td>"
        f"<td>{esc(', '.join(labels))}</td></tr>" for key, _, labels in data.axes)
    how = "paired point by point (zip)" if data.zipped else "every combination (grid)"
    return (f"<table><tr><th>key</th><th class='num'>values</th><th></th></tr>{rows}</table>"
            f"<p class='hint'>The axes are taken {how}.</p>")


def failed_html(views: list[PointView]) -> str:
    failed = [v for v in views if v.status == "failed"]
    if not failed:
        return "<p>No point failed.</p>"
    items = "".join(f"<li><b>{esc(v.label)}</b>: {esc(v.message or 'no message recorded')}</li>"
                    for v in failed)
    return f"<ul>{items}</ul>"


def sweep_page(source: Path, out: Path) -> Callable[[str | None], str]:
    """Read the sweep and its points; return the function that renders the page."""
    from foldopt.sweep import read_sweep

    try:
        data = read_sweep(source)
    except (ValueError, OSError, KeyError) as exc:
        raise ReportError(f"{source}: not a readable sweep ({exc})") from None
    views = points_of(data, source.parent)
    scenes = [v.scene for v in views if v.scene is not None]
    ranges = color_range("kappa", scenes) if scenes else (0.0, 1.0)
    counts = {s: sum(v.status == s for v in views) for s in STATUS.values()}
    first = next((v.number for v in views if v.scene is not None), 0)
    options = "".join(
        f"<option value='{v.number}'{' selected' if v.number == first else ''}>"
        f"{esc(v.label)} — {esc(v.status)}</option>" for v in views)
    flat = {name: (_map_values(data, name) if name.startswith(("energy/", "baseline/"))
                   else np.asarray(a, dtype=float)).reshape(-1)
            for name, a in data.arrays.items()
            if name in ("energy/total", "baseline/total", "reduction", "gamma_min",
                        "gamma_max", "upsilon_min")}
    word = data.energy_label("total energy")
    points = [{"info": point_info(v, out, {"energy word": word,
                                           "baseline word": data.energy_label("planar-uniform"),
                                           **{k: a[v.number] for k, a in flat.items()}}),
               "traces": point_traces(v.scene, ranges) if v.scene is not None else None,
               "scene": point_scene_layout(v.scene) if v.scene is not None else None,
               "missing": v.missing} for v in views]
    data_blob = {"points": points, "point_layout": point_layout(views, ranges),
                 "config": CONFIG}
    maps = figure_html(maps_figure(data, views), "maps")
    chips = (f'<span class="chip">{counts["done"]} done</span> '
             + (f'<span class="chip warn">{counts["not converged"]} not converged</span> '
                if counts["not converged"] else "")
             + (f'<span class="chip bad">{counts["failed"]} failed</span> '
                if counts["failed"] else "")
             + (f'<span class="chip warn">{counts["pending"]} pending</span>'
                if counts["pending"] else ""))
    header = (f"<h1>{esc(data.name)} — sweep</h1><div class='sub'>{chips} {len(views)} points · "
              + esc(" × ".join(f"{k} ({len(labels)})" for k, _, labels in data.axes))
              + f" · {esc(source.name)}</div>")
    body = f"""
<h2>The grid</h2>{grid_table(data)}
<h2>Failed points</h2>{failed_html(views)}
<h2>Maps</h2>
<p class="hint">Click a cell (or a point) to show that point's folded sheet below;
failed points are crossed out in red.</p>
<div class="panel">{maps}</div>
<h2 id="points">Each point's shape</h2>
<div class="controls"><button id="point-prev" type="button">◀</button>
<select id="point-select">{options}</select><button id="point-next" type="button">▶</button>
</div>
<p class="hint">Coloured by principal curvature on one scale for the whole sweep
({ranges[0]:.3g} to {ranges[1]:.3g}). Drag to turn, scroll to zoom; the view is kept
from point to point.</p>
<div class="row"><div class="panel"><div id="point-view" style="height:540px;width:100%"></div>
<div id="point-empty"></div></div><div class="card" id="point-info"></div></div>
<h2>All points</h2>{points_table(data, views, out)}
"""

    def build(plotly_src: str | None) -> str:
        return render(f"{data.name} sweep — foldopt", header, body, data_blob,
                      plotly_src=plotly_src)

    return build
