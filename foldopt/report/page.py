"""The HTML around the figures: one self-contained page, written atomically.

A page is one ``.html`` file holding plotly.js, the figures, their data and
the small script of :file:`page.js` (the hover link, the sweep's point
selector): it opens with no network. With ``assets=DIR`` plotly.js goes to
``DIR/plotly-<version>.min.js`` instead (one copy shared by every page that
names the same folder) and the page loads it by a relative link.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import plotly
import plotly.io as pio
from plotly.offline import get_plotlyjs, get_plotlyjs_version

from foldopt import __version__, paths
from foldopt.store import atomic_path

#: The plotly config of every figure: no logo, no trip to a web service.
CONFIG = {"displaylogo": False, "responsive": True,
          "toImageButtonOptions": {"format": "png", "scale": 2}}

PAGE_SUFFIXES = (".html", ".htm")



class ReportError(ValueError):
    """Bad input for a report (no such file, not a result or sweep, bad output name)."""


def esc(text: object) -> str:
    return html.escape(str(text), quote=True)


def figure_html(fig, div_id: str) -> str:
    """A figure (a plotly ``Figure`` or a figure dict, already valid) as a ``<div>`` and
    the script that draws it (plotly.js not included).

    No plotly.py template: the figures set their own style over plotly.js's plain
    defaults (a template costs a second to load and copy, and its size on the page).
    """
    if not isinstance(fig, dict):
        fig = fig.to_dict()
    fig["layout"].pop("template", None)
    return pio.to_html(fig, full_html=False, include_plotlyjs=False, div_id=div_id,
                       config=CONFIG, default_width="100%", validate=False)


def plotly_versions() -> str:
    return f"plotly {plotly.__version__} (plotly.js {get_plotlyjs_version()})"


def assets_name() -> str:
    return f"plotly-{get_plotlyjs_version()}.min.js"


def _script_json(data: dict) -> str:
    """JSON for a ``<script type="application/json">`` (no ``</`` can end it early)."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def render(title: str, header: str, body: str, data: dict, *, plotly_src: str | None) -> str:
    """The whole page. ``plotly_src`` is a relative link to plotly.js, or None to embed it."""
    here = resources.files("foldopt.report")
    script = here.joinpath("page.js").read_text(encoding="utf-8")
    css = here.joinpath("page.css").read_text(encoding="utf-8")
    if plotly_src is None:
        plotly_tag = f'<script type="text/javascript">{get_plotlyjs()}</script>'
    else:
        plotly_tag = f'<script type="text/javascript" src="{esc(plotly_src)}"></script>'
    generator = f"foldopt {__version__}, {plotly_versions()}"
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f'<meta name="generator" content="{esc(generator)}">\n'
        f"<title>{esc(title)}</title>\n<style>{css}</style>\n{plotly_tag}\n</head>\n<body>\n"
        f"<header>{header}</header>\n<main>\n{body}\n</main>\n"
        f"<footer>Written by {esc(generator)}. Everything this page needs is inside it"
        f"{'' if plotly_src is None else ' and ' + esc(plotly_src)}; it needs no network."
        "</footer>\n"
        f'<script type="application/json" id="foldopt-data">{_script_json(data)}</script>\n'
        f"<script>{script}</script>\n</body>\n</html>\n"
    )


def check_output(path: Path) -> None:
    """Refuse an output name that is no page or whose folder cannot take it."""
    if path.suffix.lower() not in PAGE_SUFFIXES:
        raise ReportError(f"output {path}: give a file name ending in .html")
    if path.is_dir():
        raise ReportError(f"output {path} is a folder; give a file name ending in .html")
    folder = path.parent
    if folder.exists() and not folder.is_dir():
        raise ReportError(f"output {path}: {folder} is not a folder")
    if folder.exists() and not os.access(folder, os.W_OK | os.X_OK):
        raise ReportError(f"output {path}: cannot write to folder {folder}; choose another with -o")


def relative_link(target: Path, page: Path) -> str:
    """``target`` as a link from the folder of ``page`` (POSIX separators)."""
    rel = os.path.relpath(Path(target).resolve(), Path(page).resolve().parent)
    return Path(rel).as_posix()


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, readable as a new file normally is (the
    temporary file is private until renamed; a page is meant to be shared)."""
    mask = os.umask(0)
    os.umask(mask)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
        os.chmod(tmp, 0o666 & ~mask)


def write_assets(folder: Path) -> Path:
    """Write plotly.js into ``folder`` (once: an identical copy is left as it is)."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / assets_name()
    text = get_plotlyjs()
    if target.is_file() and target.stat().st_size == len(text.encode("utf-8")):
        return target
    _write_text(target, text)
    return target


def write_page(build: Callable[[str | None], str], path: Path, *,
               assets: Path | None = None) -> Path:
    """Write the page ``build(plotly_src)`` to ``path`` atomically (and plotly.js into
    ``assets`` first when given). Nothing is left half-written on failure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    src = None if assets is None else relative_link(Path(assets) / assets_name(), path)
    text = build(src)
    if assets is not None:
        write_assets(Path(assets))
    _write_text(path, text)
    return path


def write_report(source: str | os.PathLike, output: str | os.PathLike | None = None, *,
                 assets: str | os.PathLike | None = None) -> Path:
    """Write the page of a result file or of a sweep (``sweep.h5`` or its folder).

    The default output is the source with ``.html`` (``runs/a.h5`` ->
    ``runs/a.html``). Raises :class:`ReportError` for bad input, before
    anything is written.
    """
    source = Path(source)
    if source.is_dir():
        from foldopt.sweep import SWEEP_FILE

        if (source / SWEEP_FILE).is_file():
            source = source / SWEEP_FILE
    if not source.exists():
        raise ReportError(f"{source}: no such file")
    if not source.is_file():
        raise ReportError(f"{source}: not a result file or a sweep (.h5)")
    out = Path(output) if output is not None else source.with_suffix(".html")
    check_output(out)
    if out.resolve() == source.resolve():
        raise ReportError(f"output {out} is the source itself; choose another with -o")
    try:  # never a link, a FIFO or a device (the checks every command makes)
        paths.check_output(out, inputs=[source])
    except paths.PathError as exc:
        raise ReportError(str(exc)) from None
    if assets is not None and Path(assets).exists() and not Path(assets).is_dir():
        raise ReportError(f"--assets {assets}: not a folder")
    from foldopt.store import ResultFileError, read_result

    try:  # a result (the sweep code is imported only for what is not one)
        result = read_result(source)
    except ResultFileError as exc:
        from foldopt import h5format

        if not h5format.is_kind(source, h5format.SWEEP):
            raise ReportError(str(exc)) from None
        from foldopt.report.sweep_page import sweep_page

        build = sweep_page(source, out)
    else:
        from foldopt.report.result_page import page_for

        build = page_for(result, source, out)
    try:
        return write_page(build, out, assets=None if assets is None else Path(assets))
    except OSError as exc:
        raise ReportError(f"output {out}: could not write the page "
                          f"({exc.strerror or exc}); nothing was written") from None
