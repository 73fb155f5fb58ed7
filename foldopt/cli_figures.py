"""The ``plot`` and ``export`` commands (added to the main app by ``register``).

matplotlib and the figure code are imported inside the commands, so that
``foldopt solve`` never imports them.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer

from foldopt.cli_common import DrawingJobs, fail, input_file, output_file, output_folder


def plot(
    results: Annotated[
        list[Path], typer.Argument(metavar="RESULT.h5...",
                                   help="One or more foldopt result files, or a sweep.h5.")
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Folder for the figures (default: next to the first)."),
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", "-f", help="Figure format: png, svg or pdf.")
    ] = "png",
    dpi: Annotated[
        int, typer.Option("--dpi", min=10, max=2400, help="Resolution of PNG figures.")
    ] = 150,
    figures: Annotated[
        list[str] | None,
        typer.Option(
            "--figure",
            metavar="NAME",
            help="Only this figure (repeatable): fields, rulings, folded, regression, "
            "deviation, summary; several creases: pattern, folded, creases.",
        ),
    ] = None,
    each: Annotated[
        bool,
        typer.Option("--each", help="With several results, also draw each one's own figures "
                     "(by default only the overlays)."),
    ] = False,
    jobs: DrawingJobs = None,
) -> None:
    """Draw the figures of a result, the overlays of several, or a sweep's figures.

    Several results: overlays labelled by what differs, named after the inputs. A
    sweep.h5: its figures, as plot-sweep draws them."""
    from foldopt import h5format
    from foldopt.store import ResultFileError

    for path in results:  # before anything opens them: a FIFO would hang the reader
        input_file(path)
    if out is not None:
        output_folder(out)
    if len(results) == 1 and h5format.is_kind(results[0], h5format.SWEEP):
        from foldopt.cli_sweep import plot_sweep

        plot_sweep(results[0], out_dir=out, fmt=fmt, dpi=dpi, jobs=jobs)
        return
    fmt = fmt.lower()
    if fmt not in ("png", "svg", "pdf"):
        raise fail(f"--format {fmt!r}: use png, svg or pdf")
    from foldopt.figure_files import FigureError
    from foldopt.paths import written_together
    from foldopt.plots import plot_files

    try:
        with written_together():  # every figure, or none
            written = plot_files(results, out_dir=out, fmt=fmt, dpi=dpi,
                                 figures=figures or None, each=each, processes=jobs)
    except ResultFileError as exc:
        raise fail(str(exc)) from None
    except ValueError as exc:
        raise fail(str(exc)) from None
    except FigureError as exc:
        raise fail(f"could not draw {exc}; no figure written") from None
    except OSError as exc:
        raise fail(f"could not write the figures ({exc.strerror or exc})") from None
    for path in written:
        typer.echo(str(path))


def export(
    result: Annotated[Path, typer.Argument(metavar="RESULT.h5", help="A foldopt result file.")],
    mesh: Annotated[
        Path | None, typer.Option("--mesh", help="Folded sheet mesh: .obj, .stl or .ply (ASCII).")
    ] = None,
    pattern: Annotated[
        Path | None,
        typer.Option("--pattern", help="True-scale crease pattern: .svg, or .dxf for CAD."),
    ] = None,
    dxf: Annotated[
        Path | None,
        typer.Option("--dxf", help="The crease pattern as DXF (mm; layers outline, crease, "
                     "rulings-left, rulings-right; one crease: for several, --pattern "
                     "x.svg)."),
    ] = None,
    fold: Annotated[
        Path | None, typer.Option("--fold", help="Crease pattern as FOLD (.fold).")
    ] = None,
    unit: Annotated[
        float | None,
        typer.Option("--unit", min=1e-6, help="Millimetres per model unit in the SVG/DXF of a "
                     "nondimensional result (default 10); a result with units is drawn at "
                     "true size."),
    ] = None,
    segments: Annotated[
        int,
        typer.Option("--segments", min=1, max=10000, help="Mesh vertices per ruling (+ crease)."),
    ] = 8,
    rulings: Annotated[
        int | None,
        typer.Option(
            "--rulings",
            min=2,
            help=("Rulings per side, spread evenly along the crease, its ends included (mesh "
                  "default: every grid point; SVG/FOLD: 40 hinge lines, of which those of "
                  "length 0, at an end of the sheet, are not drawn)."),
        ),
    ] = None,
) -> None:
    """Write a mesh, a crease pattern (SVG, DXF) and/or a FOLD file of a result."""
    from foldopt import export as ex
    from foldopt.result import in_physical_units, length_unit
    from foldopt.store import ResultFileError, read_result

    if mesh is None and pattern is None and fold is None and dxf is None:
        raise fail("nothing to export: give at least one of --mesh, --pattern, --dxf, --fold")
    if mesh is not None and mesh.suffix.lower() not in ex.MESH_FORMATS:
        raise fail(f"--mesh {mesh}: use a .obj, .stl or .ply file name")
    if pattern is not None and pattern.suffix.lower() not in (".svg", ".dxf"):
        raise fail(f"--pattern {pattern}: use a .svg or .dxf file name")
    if dxf is not None and dxf.suffix.lower() != ".dxf":
        raise fail(f"--dxf {dxf}: use a .dxf file name")
    input_file(result)
    for option, path in (("--mesh", mesh), ("--pattern", pattern), ("--dxf", dxf),
                         ("--fold", fold)):
        if path is not None:  # never the input, a link, a FIFO or a device
            output_file(path, inputs=[result], what=option)
    try:
        res = read_result(result)
    except ResultFileError as exc:
        raise fail(str(exc)) from None
    res = in_physical_units(res)
    if unit is not None and length_unit(res) is not None:
        raise fail(f"--unit: {result} has real sizes (in {length_unit(res)}); its patterns are "
                   f"drawn at true size, leave out --unit")
    svg, dxfs = None, [dxf] if dxf is not None else []
    if pattern is not None:
        if pattern.suffix.lower() == ".dxf":
            dxfs.insert(0, pattern)
        else:
            svg = pattern
    if dxfs and res.creases:
        raise fail(f"{result}: the DXF pattern draws one crease; for several creases write "
                   f"the SVG pattern (--pattern x.svg)")
    hinges = rulings if rulings is not None else ex.HINGE_RULINGS
    if not res.converged:  # a fabricator may cut from these: say what they show
        msg = res.optimizer.message
        short = ("narrower sheet" in msg or "grown one crease at a time and stopped" in msg)
        typer.echo(f"warning: {result} did not converge; the files show its last fold"
                   + (", of a narrower sheet or fewer creases than the spec's (the solve "
                      "stopped short of them): not the part to cut" if short else "")
                   + f" ({msg.split(';')[0]})", err=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ex.CrossingRulingsWarning)
        try:
            _write_exports(ex, res, result, mesh, svg, dxfs, fold, unit, segments, rulings,
                           hinges)
        finally:
            for w in caught:
                typer.echo(f"warning: {w.message}", err=True)
    if (svg is not None or dxfs) and unit is None and length_unit(res) is None:
        typer.echo(f"note: the pattern is drawn at {ex.DEFAULT_UNIT_MM:g} mm a model unit "
                   "(the result has no units); --unit sets it", err=True)


def _write_exports(ex, res, result, mesh, svg, dxfs, fold, unit, segments, rulings,
                   hinges) -> None:
    """Every file asked for, or none (:func:`foldopt.paths.written_together`): each is
    written whole to a temporary beside it, and all are renamed into place at the end."""
    from foldopt.paths import written_together

    written = []
    try:
        for path in (mesh, svg, *dxfs, fold):  # like solve and plot: make the folders
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
        with written_together():
            if mesh is not None:
                written.append(ex.write_mesh(res, mesh, rulings=rulings,
                                             segments=segments).path)
            if svg is not None:
                written.append(ex.write_pattern_svg(res, svg, unit_mm=unit, rulings=hinges))
            for path in dxfs:
                written.append(ex.write_pattern_dxf(res, path, unit_mm=unit, rulings=hinges))
            if fold is not None:
                written.append(ex.write_fold(res, fold, rulings=hinges))
        for path in written:
            typer.echo(str(path))
    except BrokenPipeError:  # the files are written; their list's reader went away
        raise
    except OSError as exc:
        raise fail(f"could not write ({exc.strerror or exc}): {exc.filename or ''}") from None
    except ValueError as exc:
        raise fail(f"{result}: {exc}") from None


def register(app: typer.Typer) -> None:
    """Add the ``plot`` and ``export`` commands to ``app``."""
    app.command("plot")(plot)
    app.command("export")(export)
