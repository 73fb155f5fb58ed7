"""The ``sweep`` and ``plot-sweep`` commands (added to the main app by ``register``).

Exit codes of ``sweep``: 0 every point done and converged; 1 some points
failed or did not converge (the others are written), or the Dask cluster
went away (the finished points are written); 2 bad input (grid syntax,
unknown key, a point's spec invalid, folder not writable or not a sweep's,
results of another spec in it, Dask missing, unreachable or without
workers): nothing solved, nothing written; 128 + the signal number when
interrupted (Ctrl-C: 130, SIGTERM: 143) after writing every finished point.
"""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from foldopt.cli_common import DrawingJobs, err, fail, model_units_note, out
from foldopt.conventions import DEFAULT_RUNS

MAX_FAILURES_SHOWN = 20




def _axes_text(plan) -> str:
    joiner = " paired with " if plan.zipped else " x "
    return joiner.join(f"{a.key} ({len(a)})" for a in plan.axes)


class _Display:
    """Progress on stderr: a rich bar on a terminal, one line per point otherwise."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.total = total
        self.quiet = quiet
        self.bar = None
        self.task = None
        self.signal = signal.SIGINT

    def __call__(self, event: str, record, report) -> None:
        from foldopt import sweep as sw

        if self.quiet:
            return
        done = report.finished
        failed = report.failed
        if event == "start":
            todo = self.total - done
            if err.is_terminal:
                from rich.progress import (
                    BarColumn,
                    MofNCompleteColumn,
                    Progress,
                    SpinnerColumn,
                    TextColumn,
                    TimeElapsedColumn,
                    TimeRemainingColumn,
                )

                self.bar = Progress(
                    SpinnerColumn(), BarColumn(bar_width=16), MofNCompleteColumn(),
                    TextColumn("{task.fields[status]}"),
                    TextColumn("elapsed"), TimeElapsedColumn(),
                    TextColumn("left"), TimeRemainingColumn(),
                    console=err, transient=False,
                )
                self.task = self.bar.add_task("solving", total=max(todo, 1),
                                              status=self._status(done, failed, report))
                self.bar.start()
            return
        if event == "finished" and record is not None:
            if self.bar is not None:
                self.bar.update(self.task, advance=1,
                                status=self._status(done, failed, report))
            else:
                what = record.status
                if record.status == sw.FAILED:
                    what = f"FAILED: {record.message}"
                elif record.finished:
                    joules = ""
                    if math.isfinite(record.energy_scale):  # units: the energy in joules too
                        from foldopt.units import format_energy

                        joules = f" ({format_energy(record.energy['total'] * record.energy_scale)})"
                    status = (f"{record.status} (relaxes flat)" if record.outcome == "flat"
                              else record.status)
                    what = (f"{status}, E = {record.energy['total']:.8g}{joules}, "
                            f"reduction {100 * record.reduction:.2f} %")
                    if math.isfinite(record.degree):
                        what += f", degree {int(record.degree)}"
                        if record.degree_converged == 0:
                            what += " (not converged in degree)"
                err.print(f"[{done + failed}/{self.total}] {record.point.stem}: {what} "
                          f"({record.start}; {record.seconds:.2f} s)", soft_wrap=True,
                          markup=False)
            return
        self.stop()

    @staticmethod
    def _status(done: int, failed: int, report) -> str:
        text = f"{done} done"
        if failed:
            text += f", [red]{failed} failed[/]"
        if report.warm:
            text += f", {report.warm} warm"
        return text

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _report(report, console: Console) -> None:
    from foldopt import sweep as sw

    records = report.records
    failures = [records[k] for k in records.indices(sw.FAILED, sw.NOT_CONVERGED)]
    if failures:
        table = Table(show_header=True, header_style="bold", box=None, pad_edge=False)
        table.add_column("point")
        table.add_column("status")
        table.add_column("message", overflow="fold")
        for r in failures[:MAX_FAILURES_SHOWN]:
            table.add_row(escape(r.point.stem), r.status, escape(r.message))
        console.print(table)
        if len(failures) > MAX_FAILURES_SHOWN:
            console.print(f"... and {len(failures) - MAX_FAILURES_SHOWN} more in "
                          f"{escape(str(report.out / sw.SUMMARY_FILE))}")
    n = len(report.records)
    flat = records.outcomes().count("flat")
    parts = [f"{report.done} of {n} points done"
             + (f" ({flat} of them relax flat)" if flat else "")]
    if report.resumed:
        parts.append(f"{report.resumed} kept from before")
    if report.warm:
        parts.append(f"{report.warm} warm-started")
    if report.not_converged:
        parts.append(f"[bold red]{report.not_converged} not converged[/]")
    if report.failed:
        parts.append(f"[bold red]{report.failed} failed[/]")
    console.print(", ".join(parts) + f" in {report.seconds:.1f} s on {escape(report.executor)}")
    if unconverged := records.degree_unconverged():
        names = ", ".join(records.plan.points[k].stem for k in unconverged[:5])
        more = f" and {len(unconverged) - 5} more" if len(unconverged) > 5 else ""
        console.print(f"[yellow]{len(unconverged)} of the finished points did not converge "
                      f"in degree[/] ({escape(names)}{more}; the degree_converged column; "
                      "raise basis.max_degree)", soft_wrap=True)
    console.print(f"summary: {report.out / sw.SWEEP_FILE}, {report.out / sw.SUMMARY_FILE}",
                  markup=False, soft_wrap=True)


def sweep(
    spec_path: Annotated[Path, typer.Argument(
        metavar="SPEC", help="YAML crease spec (may hold a sweep: section).")],
    grids: Annotated[list[str] | None, typer.Option(
        "--grid", metavar="KEY=LIST",
        help="Sweep a spec key: a comma list (1,10,50) or start:stop:count (pi/4:pi/2:5); "
             "values may be expressions. Repeatable: the grids form a cartesian product.")] = None,
    zipped: Annotated[bool, typer.Option(
        "--zip", help="Pair the grids point by point instead of their product.")] = False,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Folder of the point files and summaries "
                            "(default runs/<name>-sweep).")] = None,
    jobs: Annotated[int | None, typer.Option(
        "--jobs", "-j", min=1, help="Worker processes (default: all cores); with --scheduler "
                                    "the points in flight (default: the cluster's threads).")
    ] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="ADDRESS",
        help="Run the points on a Dask cluster, e.g. tcp://HOST:8786 "
             "(pip install 'foldopt\\[dask]').")] = None,
    warm: Annotated[bool | None, typer.Option(
        "--warm/--cold", help="Start each point from its nearest finished neighbour "
                              "(default) or from the spec's own start.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", metavar="KEY=VALUE", help="Override a key of the base spec (repeatable).")
    ] = None,
    compact: Annotated[bool | None, typer.Option(
        "--compact/--files",
        help="Keep each point as one row of sweep.h5 (energies, angles, coefficients; fast "
             "for large sweeps) instead of a result file per point (default).")] = None,
    keep: Annotated[list[str] | None, typer.Option(
        "--keep", metavar="PATTERN",
        help="With --compact: also write the full result file of the points whose file "
             "stem matches PATTERN (e.g. 'K=50_*'; repeatable).")] = None,
    overwrite: Annotated[bool, typer.Option(
        "--overwrite", help="Replace the point files of another spec in --out (and write "
                            "into a folder that is not a sweep's).")] = False,
    dask_timeout: Annotated[float, typer.Option(
        "--dask-timeout", metavar="SECONDS", min=0.1,
        help="With --scheduler: how long to wait for the scheduler and for a worker.")
    ] = 30.0,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="Validate and list the points; solve nothing.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Solve a spec over a grid of parameters; resumable, in parallel or on Dask."""
    from foldopt import sweep as sw

    try:
        plan = sw.plan_sweep(spec_path, grids or (), zipped=True if zipped else None,
                             overrides=overrides or ())
    except sw.SweepError as exc:
        raise fail(str(exc)) from None
    folder, n_jobs, use_warm, use_compact = _settings(plan, spec_path, out_dir, jobs, warm,
                                                      compact)
    if keep and not use_compact:
        raise fail("--keep chooses the points of a --compact sweep that also get their "
                   "result file; add --compact (a full sweep writes every point's file)")
    if dry_run:
        try:  # the folder as the run checks it
            sw.check_folder(folder, plan)
        except sw.SweepError as exc:
            raise fail(str(exc)) from None
        _dry_run(plan, folder)
        return
    if not quiet:
        err.print(f"sweep [bold]{escape(plan.name)}[/]: {plan.size} points, "
                  f"{escape(_axes_text(plan))}; warm starts {'on' if use_warm else 'off'}; "
                  f"{'compact; ' if use_compact else ''}-> {escape(str(folder))}",
                  soft_wrap=True)
        from foldopt.kernel import COMPILED_AFTER, compiled

        compiled(COMPILED_AFTER)  # the note if the workers' fast kernel is not compiled yet
    report = _run(plan, folder, quiet, jobs=n_jobs, scheduler=scheduler, warm=use_warm,
                  overwrite=overwrite, dask_timeout=dask_timeout, compact=use_compact,
                  keep=keep or ())
    _report(report, err)
    if report.summary_error:
        err.print(f"[bold red]error:[/] {escape(report.summary_error)}; every finished point "
                  f"is written; free space and run the same command again", soft_wrap=True)
    if not report.ok:
        raise typer.Exit(1)


def _settings(plan, spec_path: Path, out_dir: Path | None, jobs: int | None,
              warm: bool | None, compact: bool | None) -> tuple[Path, int | None, bool, bool]:
    """The folder, jobs, warm starts and compact: the options, else the spec's sweep
    section."""
    folder = out_dir or Path(plan.options.get("out") or DEFAULT_RUNS / f"{plan.name}-sweep")
    n_jobs = jobs if jobs is not None else plan.options.get("jobs")
    if n_jobs is not None and (isinstance(n_jobs, bool) or not isinstance(n_jobs, int)
                               or n_jobs < 1):
        raise fail(f"{spec_path}: sweep.jobs: must be an integer >= 1, got {n_jobs!r}")
    use_warm = warm if warm is not None else plan.options.get("warm", True)
    if not isinstance(use_warm, bool):
        raise fail(f"{spec_path}: sweep.warm: must be true or false, got {use_warm!r}")
    use_compact = compact if compact is not None else plan.options.get("compact", False)
    if not isinstance(use_compact, bool):
        raise fail(f"{spec_path}: sweep.compact: must be true or false, got {use_compact!r}")
    return folder, n_jobs, use_warm, use_compact


def _dry_run(plan, folder: Path) -> None:
    """List the points as an aligned table (plain text: fast for 100,000 rows)."""
    from foldopt.sweep.plan import FULL_CHECK_POINTS

    files = [f"{stem}.h5" for stem in plan.stems()]
    head = ["#", "file", *(a.key for a in plan.axes)]
    widths = [max(len(head[0]), len(str(plan.size - 1))), max(len(head[1]), *map(len, files))]
    widths += [max(len(a.key), *map(len, a.labels)) for a in plan.axes]

    def line(cells) -> str:
        first, name, *rest = cells
        return "  ".join([first.rjust(widths[0]), name.ljust(widths[1]),
                          *(c.rjust(w) for c, w in zip(rest, widths[2:], strict=True))])

    rows = [line(head)]
    for k, (name, labels) in enumerate(zip(files, plan.label_rows(), strict=True)):
        rows.append(line([str(k), name, *labels]))
    sys.stdout.write("\n".join(rows) + "\n")
    whole = plan.size <= FULL_CHECK_POINTS or plan.zipped or len(plan.axes) == 1
    impossible = _impossible_sheets(plan)
    checked = ("all specs valid" if whole else
               "every value of every axis valid (combinations are checked as they run)")
    points = f"{plan.size} point" + ("" if plan.size == 1 else "s")
    out.print(f"{points} ({_axes_text(plan)}), {checked}; would write to {folder}",
              markup=False, soft_wrap=True)
    for stem, why in impossible[:MAX_FAILURES_SHOWN]:
        err.print(f"warning: {stem}: {why}", markup=False, soft_wrap=True)
    if impossible:
        err.print(f"warning: {len(impossible)} of the points checked have a sheet that cannot "
                  f"exist; they would fail (the others run)", markup=False, soft_wrap=True)


def _impossible_sheets(plan) -> list[tuple[str, str]]:
    """The points whose sheet cannot exist (a side wider than the crease's radius of
    curvature, a pattern over itself): those the run would record as failed. The points
    whose specs the plan checks (every one, or one per value of each axis of a large
    grid); each sheet built once (a sweep over the material has one sheet)."""
    from foldopt.crease import SheetError
    from foldopt.pipeline import build_sheet
    from foldopt.sweep.plan import checked_points

    out = []
    stems = list(plan.stems())
    for k in checked_points(plan):
        spec = plan.spec(k)
        try:
            build_sheet(spec)
        except SheetError as exc:
            out.append((stems[k], f"{exc}{model_units_note(spec)}"))
    return out


def _run(plan, folder: Path, quiet: bool, **options):
    """Run the sweep with progress; exit 2 on bad input, 128 + signal when interrupted."""
    from foldopt import sweep as sw

    display = _Display(plan.size, quiet)
    received = [signal.SIGINT]

    def on_term(signum, frame):
        received[0] = signal.SIGTERM
        raise KeyboardInterrupt

    previous = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, on_term)
    try:
        return sw.run_sweep(plan, folder, progress=display, **options)
    except sw.SweepError as exc:
        display.stop()
        raise fail(str(exc)) from None
    except sw.SweepInterrupted as exc:
        display.stop()
        rep = exc.report
        what = f"[bold red]error:[/] {escape(rep.stopped)}" if rep.stopped else \
            "[bold yellow]interrupted:[/]"
        err.print(f"{what}; {rep.finished} of {len(rep.records)} points are finished and "
                  f"written in {escape(str(rep.out))}; run the same command again to solve "
                  f"the rest", soft_wrap=True)
        raise typer.Exit(1 if rep.stopped else 128 + int(received[0])) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
        display.stop()


def plot_sweep(
    sweep_file: Annotated[Path, typer.Argument(metavar="SWEEP.h5", help="A sweep summary.")],
    out_dir: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Folder for the figures (default: next to SWEEP.h5).")] = None,
    fmt: Annotated[str, typer.Option("--format", "-f", help="png, svg or pdf.")] = "png",
    dpi: Annotated[int, typer.Option("--dpi", min=10, max=2400,
                                     help="Resolution of PNG figures.")] = 150,
    jobs: DrawingJobs = None,
) -> None:
    """Draw a sweep: energy, reduction and fold-angle range per axis, heat maps, rulings."""
    fmt = fmt.lower()
    if fmt not in ("png", "svg", "pdf"):
        raise fail(f"--format {fmt!r}: use png, svg or pdf")
    from foldopt.figure_files import FigureError
    from foldopt.paths import written_together
    from foldopt.plots_sweep import plot_sweep_file

    try:
        with written_together():  # every figure, or none
            written = plot_sweep_file(sweep_file, out_dir=out_dir, fmt=fmt, dpi=dpi,
                                      processes=jobs)
    except ValueError as exc:
        raise fail(str(exc)) from None
    except FigureError as exc:
        raise fail(f"could not draw {exc}; no figure written") from None
    except OSError as exc:
        raise fail(f"could not write the figures ({exc.strerror or exc})") from None
    for path in written:
        typer.echo(str(path))


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` and ``plot-sweep`` commands to ``app``."""
    app.command("sweep")(sweep)
    app.command("plot-sweep")(plot_sweep)
