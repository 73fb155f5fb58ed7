"""Figures into files: each drawn once, written whole, several side by side.

The figure modules (:mod:`foldopt.plots`, :mod:`foldopt.plots_pattern`,
:mod:`foldopt.plots_sweep`) build :class:`matplotlib.figure.Figure` objects; this
module turns a list of them into files. :func:`draw_all` draws each job ``(name,
function, arguments, path)`` in worker processes forked from this one (Linux; one
process elsewhere), the costliest first, and writes every file whole or none: a
figure that cannot be drawn is a :class:`FigureError` naming it, and no worker's
temporary is left behind (:mod:`foldopt.paths`).
"""

from __future__ import annotations

import glob
import os
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.figure import Figure

from foldopt.paths import TEMPORARY, atomic_path, new_file, place

#: A figure to draw: its name (for :func:`draw_all`'s order), the function that builds
#: it, that function's arguments, and the file to write.
Job = tuple[str, Callable[..., Figure], tuple, Path]


def save_figure(fig: Figure, target: str | os.PathLike | typing.IO[bytes], fmt: str,
                dpi: int) -> None:
    """``fig.savefig(target, format=fmt, dpi=dpi)``; a PNG drawn once and stored as RGB.

    With a layout engine, ``savefig`` first draws the whole figure without output (where
    the engine places the axes), then draws it again into the image. For a PNG this
    runs the engine alone on the same Agg renderer at the same resolution, so the axes
    land where they would, then draws once; an opaque image (every figure here: white
    background) is stored without its alpha channel, which saves a quarter of the
    compression. Same pixels as ``savefig`` (``tests/test_plots.py`` compares them),
    the same metadata and resolution. Other formats keep ``savefig``'s path (their text
    is measured by their own renderer).
    """
    if fmt != "png":
        fig.savefig(target, format=fmt, dpi=dpi)
        return
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image, PngImagePlugin

    canvas = FigureCanvasAgg(fig)
    fig.dpi = dpi
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        fig.set_layout_engine(None)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    pixels = rgba[..., :3] if bool((rgba[..., 3] == 255).all()) else rgba
    info = PngImagePlugin.PngInfo()  # what matplotlib writes
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, "
                              "https://matplotlib.org/")
    Image.fromarray(np.ascontiguousarray(pixels)).save(target, format="png", dpi=(dpi, dpi),
                                                       pnginfo=info)


class FigureError(RuntimeError):
    """A figure could not be drawn (``foldopt plot`` says which, and writes none)."""


def _write(draw: Callable[..., Figure], args: tuple, path: Path, target: Path, fmt: str,
           dpi: int) -> None:
    """Draw ``draw(*args)`` and save it to ``target`` (the file ``path`` or a temporary
    of it). A failure to draw (drawing happens in ``savefig`` too; not one to write, an
    ``OSError``) is a :class:`FigureError` that names ``path``."""
    try:
        save_figure(draw(*args), target, fmt, dpi)
    except OSError:
        raise
    except Exception as exc:
        raise FigureError(f"{path.name}: {type(exc).__name__}: {exc}") from None


#: The figures to draw, for the worker processes (they inherit it: ``fork``).
_JOBS: list[tuple] = []


def _draw(k: int) -> Path:
    """Figure ``k`` of :data:`_JOBS`, in a worker: written whole to a temporary beside
    its file, whose name goes back to the parent, which renames it into place
    (:func:`foldopt.paths.place`: at once, or with the command's other files)."""
    draw, args, path, fmt, dpi = _JOBS[k]
    tmp = new_file(path)
    try:
        _write(draw, args, path, tmp, fmt, dpi)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def _quiet_worker() -> None:
    """A drawing process leaves Ctrl-C to the parent (which stops every worker)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def plot_jobs(count: int) -> int:
    """The processes that draw ``count`` figures: every core this process may use (at
    most one per figure), where processes can start by ``fork`` (Linux); else 1."""
    import multiprocessing
    import sys

    if count < 2 or sys.platform != "linux" or \
            "fork" not in multiprocessing.get_all_start_methods():
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, min(cores, count))


def draw_all(jobs: Sequence[Job], fmt: str, dpi: int, processes: int | None,
             costs: Mapping[str, float] | None = None) -> list[Path]:
    """Draw and write every ``(name, draw, args, path)`` of ``jobs`` (in ``processes``
    processes; None: :func:`plot_jobs`); the paths in the order of ``jobs``.

    ``costs``: how long each named figure takes to draw, relative (unnamed: 3); the
    processes start the costliest first, so that they end together.
    """
    global _JOBS
    # explicit or not, more than one only where processes start by fork (Linux)
    processes = min(plot_jobs(len(jobs)) if processes is None else processes,
                    plot_jobs(len(jobs)))
    if processes <= 1:
        for _, draw, args, path in jobs:
            with atomic_path(path) as tmp:  # whole or not there (a failure, Ctrl-C)
                _write(draw, args, path, tmp, fmt, dpi)
        return [path for _, _, _, path in jobs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    costs = costs or {}
    order = sorted(range(len(jobs)), key=lambda k: -costs.get(jobs[k][0], 3))
    _JOBS = [(jobs[k][1], jobs[k][2], jobs[k][3], fmt, dpi) for k in order]
    futures: list = []
    pool = ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("fork"),
                               initializer=_quiet_worker)
    try:
        futures = [pool.submit(_draw, k) for k in range(len(order))]
        temps = [future.result() for future in futures]
        for k, tmp in zip(order, temps, strict=True):
            place(tmp, jobs[k][3])
    except BaseException as exc:  # a figure failed, or Ctrl-C: no worker's temporary left
        for future in futures:
            future.cancel()
        workers = list(getattr(pool, "_processes", {}).values())
        if isinstance(exc, KeyboardInterrupt):  # stop drawing now, not after the figure
            for process in workers:
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        for future in futures:
            if future.done() and not future.cancelled() and future.exception() is None:
                future.result().unlink(missing_ok=True)
        for _, _, _, path in jobs:  # a terminated worker's temporary
            for left in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
                named = TEMPORARY.fullmatch(left.name)
                if named and named["name"] == path.name:
                    left.unlink(missing_ok=True)
        if isinstance(exc, BrokenProcessPool):
            raise FigureError(f"a drawing process died ({exc}); try --jobs 1") from None
        raise
    finally:
        pool.shutdown(wait=True)
        _JOBS = []
    return [path for _, _, _, path in jobs]
