"""Figures of a sweep summary (``sweep.h5``; matplotlib, Agg backend).

Only ``foldopt plot-sweep`` (and ``foldopt plot SWEEP.h5``) imports this module.

- :func:`axis_figure`: total energy (with the planar-uniform baseline),
  reduction and fold-angle range against one axis, one line per value of
  the other axes (a median and a min-max band when there are many).
- :func:`heatmap_figure`: the same three quantities over two axes.
- :func:`rulings_spread_figure`: the ruling angles of every point along the
  crease, and their spread across the sweep against the paper's 0.02 rad
  [Badger 2019, quarter circle, K in [1, 100], gamma0 in [pi/4, pi]].
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from foldopt.figure_files import Job, draw_all
from foldopt.sweep import DONE, NOT_CONVERGED, STATUS_CODES, SweepData, read_sweep

#: The paper's bound on the spread of the natural ruling angles (rad).
PAPER_SPREAD = 0.02
MAX_LINES = 8

QUANTITIES = (
    ("energy/total", "total energy"),
    ("reduction", "reduction vs planar-uniform (%)"),
    ("gamma_range", "fold-angle range max - min (rad)"),
)


#: Quantities drawn scaled (the file stores the reduction as a fraction; figures, like the
#: summary, say per cent).
SCALE = {"reduction": 100.0}


def _shown(data: SweepData, name: str) -> np.ndarray:
    """Quantity ``name`` of the sweep as the figures draw it (:data:`SCALE`; energies in
    joules, mJ, ... where the spec has units: :meth:`SweepData.energy`)."""
    if name.startswith(("energy/", "baseline/")):
        return data.energy(name)
    return np.asarray(data.arrays[name], float) * SCALE.get(name, 1.0)


def _title(data: SweepData, name: str, title: str) -> str:
    """A panel's title, with the energies' unit where the spec has one."""
    return data.energy_label(title) if name == "energy/total" else title


def _flat(data: SweepData) -> np.ndarray:
    """Whether each point relaxed flat (outcome ``flat``), grid-shaped; all False for
    files without outcomes (sweep summaries before 2.0)."""
    outcome = data.arrays.get("outcome")
    shape = data.arrays["status"].shape
    if outcome is None:
        return np.zeros(shape, dtype=bool)
    return (np.asarray(outcome).astype(str) == "flat").reshape(shape)


def _axis_values(data: SweepData, k: int) -> tuple[np.ndarray, list[str] | None]:
    _key, numbers, labels = data.axes[k]
    if numbers is not None:
        return np.asarray(numbers, dtype=float), None
    return np.arange(len(labels), dtype=float), list(labels)


def _lines(data: SweepData, name: str, k: int) -> list[tuple[str, np.ndarray]]:
    """The quantity along axis ``k``: one (label, values) per combination of the others."""
    return _lines_of(data, _shown(data, name), k)


def _lines_of(data: SweepData, arr: np.ndarray, k: int) -> list[tuple[str, np.ndarray]]:
    """Grid-shaped ``arr`` along axis ``k``, one (label, values) per combination of the
    others."""
    if data.zipped or len(data.axes) == 1:
        return [("", arr.reshape(-1))]
    moved = np.moveaxis(arr, k, -1)
    others = [i for i in range(len(data.axes)) if i != k]
    rest = moved.reshape(-1, moved.shape[-1])
    out = []
    for j, idx in enumerate(np.ndindex(*moved.shape[:-1])):
        label = ", ".join(f"{data.axes[i][0].rsplit('.', 1)[-1]}={data.axes[i][2][c]}"
                          for i, c in zip(others, idx, strict=True))
        out.append((label, rest[j]))
    return out


def _spans_decades(x: np.ndarray, ratio: float = 30.0) -> bool:
    """Whether an axis's values, all positive, span ``ratio`` or more (a log axis reads
    them; a linear one crowds the small ones)."""
    x = np.asarray(x, dtype=float)
    return bool(x.size >= 3 and np.all(np.isfinite(x)) and np.all(x > 0)
                and x.max() / x.min() >= ratio)


def axis_figure(data: SweepData, k: int) -> Figure:
    """Energy, reduction and fold-angle range against axis ``k``."""
    key = data.axes[k][0]
    x, ticks = _axis_values(data, k)
    fig = Figure(figsize=(12, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (name, title) in zip(axes, QUANTITIES, strict=True):
        flagged = False
        lines = _lines(data, name, k)
        if len(lines) <= MAX_LINES:
            flats = _lines_of(data, _flat(data), k)
            for (label, y), (_, flat) in zip(lines, flats, strict=True):
                ax.plot(x, y, "o-", ms=3, label=label or None)
                if flat.any():
                    ax.plot(x[flat], y[flat], "o", ms=7, mfc="none", mec="0.3")
                    flagged = True
            if flagged:  # one legend entry, after the lines (not between two of them)
                ax.plot([], [], "o", ms=7, mfc="none", mec="0.3", label="relaxes flat")
            if name == "energy/total" and len(lines) == 1:
                base = _lines(data, "baseline/total", k)[0][1]
                ax.plot(x, base, "--", color="0.5", label="planar-uniform")
        else:
            ys = np.array([y for _, y in lines])
            with np.errstate(all="ignore"):
                ax.fill_between(x, np.nanmin(ys, 0), np.nanmax(ys, 0), alpha=0.25,
                                label=f"min-max over {len(lines)}")
                ax.plot(x, np.nanmedian(ys, 0), "o-", ms=3, label="median")
        ax.set_xlabel(data.axis_label(k))
        ax.set_title(_title(data, name, title), fontsize=10)
        if ticks is None and _spans_decades(x):  # K = 1, 5, 10, 50, 100: on a log axis,
            ax.set_xscale("log")  # where 1 and 5 would share one tick's room
            if len(x) <= 12:
                ax.set_xticks(x, [f"{v:g}" for v in x])
                ax.minorticks_off()
        elif ticks is not None:
            ax.set_xticks(x, ticks)
        elif np.all(np.isfinite(x)) and np.allclose(x, np.round(x)):  # an integer axis
            if len(x) <= 12:
                ax.set_xticks(x, [f"{v:.0f}" for v in x])
            else:
                ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    _, labels = axes[0].get_legend_handles_labels()
    if labels:
        axes[0].legend(fontsize=7)
    fig.suptitle(f"{data.name}: against {key}")
    return fig


def heatmap_figure(data: SweepData, i: int = 0, j: int = 1) -> Figure:
    """The three quantities over axes ``i`` (rows) and ``j`` (columns); others at index 0."""
    fig = Figure(figsize=(13, 4.2), layout="constrained")
    axes = fig.subplots(1, 3)
    ki, kj = data.axes[i][0], data.axes[j][0]
    note = ""
    if len(data.axes) > 2:
        fixed = [f"{data.axes[m][0]}={data.axes[m][2][0]}" for m in range(len(data.axes))
                 if m not in (i, j)]
        note = " (" + ", ".join(fixed) + ")"
    for ax, (name, title) in zip(axes, QUANTITIES, strict=True):
        arr = _shown(data, name)
        index = [0] * arr.ndim
        index[i], index[j] = slice(None), slice(None)
        grid = arr[tuple(index)]
        if i > j:
            grid = grid.T
        image = ax.imshow(grid, origin="lower", aspect="auto", interpolation="nearest")
        flat = _flat(data)[tuple(index)]
        if i > j:
            flat = flat.T
        rows, cols = np.nonzero(flat)
        if rows.size:
            ax.plot(cols, rows, "x", color="w", mec="k", ms=7, mew=1.5,
                    label="relaxes flat")
            ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
        ax.set_yticks(range(len(data.axes[i][2])), data.axes[i][2], fontsize=7)
        ax.set_xticks(range(len(data.axes[j][2])), data.axes[j][2], fontsize=7, rotation=45)
        ax.set_ylabel(data.axis_label(i))
        ax.set_xlabel(data.axis_label(j))
        ax.set_title(_title(data, name, title), fontsize=10)
        fig.colorbar(image, ax=ax, shrink=0.85)
    fig.suptitle(f"{data.name}: {ki} x {kj}{note}")
    return fig


#: Above this many points the rulings figure draws their range instead of every curve.
MAX_CURVES = 200


def _rulings(data: SweepData) -> dict[str, tuple[np.ndarray | None, np.ndarray, np.ndarray]]:
    """Per side: the finished points' curves (or ``None``), and the lowest and highest
    ruling angle along t (the file's band; format 1 files: from the curves)."""
    out = {}
    for side, beta in (("left", data.beta_left), ("right", data.beta_right)):
        curves = None
        if beta is not None:
            curves = beta.reshape(-1, beta.shape[-1])
            keep = np.all(np.isfinite(curves), axis=1) & ~_flat(data).reshape(-1)
            curves = curves[keep]
        if curves is not None and curves.size:  # the folded points' own band
            low, high = curves.min(0), curves.max(0)
        elif data.band is not None:
            low, high = data.band[side]
        else:
            continue
        out[side] = (curves, low, high)
    return out


def _pattern(data: SweepData) -> bool:
    """Whether the sweep is of a pattern of several creases (its points' ruling angles
    are those of crease 0, the only ones a sweep summary keeps)."""
    return (re.search(r"^creases:", data.base_yaml, re.MULTILINE) is not None
            or any(key.startswith("creases.") for key, _n, _l in data.axes))


def rulings_spread_figure(data: SweepData) -> Figure:
    """Ruling angles along the crease over the whole sweep, and their spread; for a
    pattern, crease 0's (said in the title), without the paper's bound, which is
    about one crease (a quarter circle)."""
    rulings = _rulings(data) if data.t is not None else {}
    if not rulings:
        raise ValueError("the sweep has no finished point: no ruling angles to draw")
    t = data.t
    codes = [STATUS_CODES[DONE], STATUS_CODES[NOT_CONVERGED]]
    finished = int(np.count_nonzero(np.isin(data.arrays["status"], codes)))
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_beta, ax_spread = fig.subplots(1, 2)
    worst, title = 0.0, "ruling angles of every point"
    for side, color, style in (("left", "C0", "-"), ("right", "C3", "--")):
        if side not in rulings:
            continue
        curves, low, high = rulings[side]
        if curves is not None and 0 < len(curves) <= MAX_CURVES:
            for row in curves:
                ax_beta.plot(t, row, color=color, ls=style, lw=0.6, alpha=0.4)
            ax_beta.plot([], [], color=color, ls=style, label=f"{side} ({len(curves)} points)")
        else:
            title = "range of the ruling angles over the points"
            ax_beta.fill_between(t, low, high, color=color, alpha=0.3, lw=0,
                                 label=f"{side}: range over {finished} points")
            ax_beta.plot(t, low, color=color, ls=style, lw=0.8)
            ax_beta.plot(t, high, color=color, ls=style, lw=0.8)
        spread = high - low
        worst = max(worst, float(spread.max()))
        ax_spread.plot(t, spread, color=color, ls=style,
                       label=f"{side}: max {spread.max():.3g} rad")
    pattern = _pattern(data)
    if not pattern:
        ax_spread.axhline(PAPER_SPREAD, color="k", ls="--", lw=1, label="paper: 0.02 rad")
    ax_beta.set_xlabel("(s - s0) / (s1 - s0)")
    ax_beta.set_ylabel("ruling angle beta (rad)")
    ax_beta.set_title(title, fontsize=10)
    ax_beta.legend(fontsize=8)
    ax_spread.set_xlabel("(s - s0) / (s1 - s0)")
    ax_spread.set_ylabel("max - min over the sweep (rad)")
    ax_spread.set_title(f"spread across the sweep (largest {worst:.3g} rad)", fontsize=10)
    ax_spread.legend(fontsize=8)
    for ax in (ax_beta, ax_spread):
        ax.grid(alpha=0.3)
    flat = int(np.count_nonzero(_flat(data)))
    fig.suptitle(f"{data.name}: ruling angles" + (" of crease 0" if pattern else "") + (
        f" ({flat} points that relax flat left out: a flat sheet has no rulings)"
        if flat and data.beta_left is not None else ""))
    return fig


#: How long each sweep figure takes to draw, relative (measured, 42 points): the
#: processes start the longest first.
_COST = {"heatmap": 5, "axis": 4, "rulings": 4}


def plot_sweep_file(
    path: str | os.PathLike,
    *,
    out_dir: str | os.PathLike | None = None,
    fmt: str = "png",
    dpi: int = 150,
    processes: int | None = 1,
) -> list[Path]:
    """Write the figures of ``sweep.h5``: ``sweep_<leaf>``, ``sweep_heatmap`` (two or
    more grid axes) and ``sweep_rulings``, drawn side by side in ``processes``
    processes (None: every core, as ``foldopt plot-sweep`` does; see
    :func:`foldopt.figure_files.draw_all`). Raises ``ValueError`` if it is no sweep,
    :class:`foldopt.figure_files.FigureError` naming a figure that cannot be drawn."""
    path = Path(path)
    data = read_sweep(path)
    folder = Path(out_dir) if out_dir is not None else path.parent
    folder.mkdir(parents=True, exist_ok=True)
    return draw_all(sweep_jobs(data, folder, fmt), fmt, dpi, processes, _COST)


def sweep_jobs(data: SweepData, folder: Path, fmt: str) -> list[Job]:
    """The figures of a sweep, as :func:`foldopt.figure_files.draw_all` takes them:
    ``sweep_<leaf>`` per axis, ``sweep_heatmap`` (two or more grid axes, not zipped),
    ``sweep_rulings`` (where the sweep kept its ruling angles)."""
    leaves = [key.rsplit(".", 1)[-1] for key, _, _ in data.axes]
    if len(set(leaves)) < len(leaves):
        leaves = [key.replace(".", "_") for key, _, _ in data.axes]
    jobs: list[Job] = [("axis", axis_figure, (data, k), folder / f"sweep_{leaf}.{fmt}")
                       for k, leaf in enumerate(leaves)]
    if not data.zipped and len(data.axes) >= 2:
        jobs.append(("heatmap", heatmap_figure, (data, 0, 1), folder / f"sweep_heatmap.{fmt}"))
    if data.t is not None:
        jobs.append(("rulings", rulings_spread_figure, (data,), folder / f"sweep_rulings.{fmt}"))
    return jobs
