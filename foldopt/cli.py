"""The ``foldopt`` command line: ``solve``, ``info``, ``plot``, ``export``.

Exit codes (contract): 0 done; 1 the solve ran but did not converge or
ended infeasible (the result is still written); 2 bad input (spec,
override, path, infeasible sheet or start): nothing written, one message on
stderr, no traceback.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from foldopt import __version__, cli_figures, cli_materials, cli_report, cli_sweep
from foldopt.cli_common import Group, err, fail, input_file, model_units_note, out, output_file
from foldopt.conventions import default_output

if TYPE_CHECKING:  # the result module loads numpy: only when a command needs it
    from foldopt.result import Result

app = typer.Typer(
    name="foldopt",
    help="Predict the natural (lowest-energy) shape of a curved-crease fold.",
    no_args_is_help=True,
    add_completion=False,
    cls=Group,
    rich_markup_mode="rich",
    pretty_exceptions_enable=False,
)





#: File name endings of a result file (``-o``).
RESULT_SUFFIXES = (".h5", ".hdf5")


def _check_writable(path: Path) -> None:
    """Create the folder of ``path`` and prove it writable, before any work."""
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".foldopt-probe-"):
            pass
    except OSError as exc:
        raise fail(f"output {path}: cannot write to folder {folder} ({exc.strerror or exc}); "
                    f"choose another with -o") from None
    if path.is_dir():
        raise fail(f"output {path} is a folder; give a file name ending in .h5")


def _energy_table(result, system=None) -> Table:
    """Nondimensional energies; with units, the same in joules (mJ, ... as reads best)."""
    from foldopt.units import energy_unit

    table = Table(show_header=True, header_style="bold", box=None, pad_edge=False)
    table.add_column("energy")
    table.add_column("solution", justify="right")
    table.add_column("planar-uniform", justify="right")
    sol, base = result.energy.shown(), result.baseline_energy.shown()
    if system is not None:
        factor, name = energy_unit(system.energy(max(base["total"], sol["total"])))
        table.add_column(f"solution ({name})", justify="right")
        table.add_column(f"planar-uniform ({name})", justify="right")
    for key in ("bending_left", "bending_right", "crease", "total"):
        row = [key.replace("_", " "), f"{sol[key]:.6g}", f"{base[key]:.6g}"]
        if system is not None:
            row += [f"{system.energy(sol[key]) / factor:.5g}",
                    f"{system.energy(base[key]) / factor:.5g}"]
        table.add_row(*row)
    return table


def _outcome_line(result) -> str:
    """What the solve found, in words (the first thing a user reads)."""
    from foldopt.conventions import FLAT, FLAT_GAMMA, FOLDED

    if result.status == FOLDED:
        if result.degree is not None and not result.degree.converged:
            return ("outcome: [green]folded[/] (converged), [bold yellow]but not converged in "
                    "degree[/]: the fold may still change at a higher degree (basis, below)")
        return "outcome: [green]folded[/] (converged)"
    if result.status == FLAT:
        return ("outcome: [bold yellow]flat[/]: the sheet relaxes flat (the fold angle is at "
                f"its lower bound, at most {FLAT_GAMMA:g} rad, all along the crease); there is "
                "no fold and no ruling field")
    return "outcome: [bold red]NOT converged[/] (see optimizer below)"


def _largest_at(s, values, closed: bool = False, digits: float = 1e-3) -> list[float]:
    """Where ``|values|`` is largest, to the digits the summary prints: the largest
    point of each stretch of the grid within ``digits`` (relative) of the maximum. Two
    ends that tie (the quarter circle's torsion, 1.00039 and 1.00039) are both named,
    where ``argmax`` named the one the last digits favour. ``closed``: the grid's last
    point is its first, and a stretch may run through it."""
    import numpy as np

    s, a = np.asarray(s, dtype=float), np.abs(np.asarray(values, dtype=float))
    if closed:
        s, a = s[:-1], a[:-1]
    near = a >= a.max() * (1.0 - digits)
    starts = np.flatnonzero(near & ~np.concatenate([[False], near[:-1]]))
    ends = np.flatnonzero(near & ~np.concatenate([near[1:], [False]]))
    best = [i + int(np.argmax(a[i:j + 1])) for i, j in zip(starts, ends, strict=True)]
    if closed and len(best) > 1 and near[0] and near[-1]:  # one stretch through s = 0
        first, last = best[0], best.pop()
        best[0] = first if a[first] >= a[last] else last
    return sorted(float(s[i]) for i in best)


def _shape_line(result, system=None) -> str:
    """The fold's shape in numbers: fold angle, torsion, planar deviation (lengths in the
    spec's unit when it has units)."""
    shape = result.shape()
    scale, unit = (system.length(1.0), f" {system.length_unit}") if system is not None \
        else (1.0, "")
    per = f" 1/{system.length_unit}" if system is not None else ""
    places = ([shape["tau_max_abs_s"]] if result.creases
              else _largest_at(result.solution.fields.s, result.solution.fields.tau,
                               closed=result.closed))
    return (f"shape: fold angle gamma min {shape['gamma_min']:.4g} / mean "
            f"{shape['gamma_mean']:.4g} / max {shape['gamma_max']:.4g} rad; largest torsion "
            f"|tau| {shape['tau_max_abs'] / scale:.3g}{per} at s = "
            + " and ".join(f"{s * scale:.4g}" for s in places) + unit
            + (f" of crease {int(shape['tau_max_abs_crease'])}" if result.creases else "")
            + f"; {'every crease' if result.creases else 'crease'} at most "
            f"{shape['planar_deviation_max'] * scale:.3g}{unit} from its best-fit plane")


def crease_table(result: Result) -> Table:
    """One row per crease of a pattern (:func:`foldopt.result.crease_rows`): its
    arc-length range, closed or open, mountain or valley, its fold angle (min / mean /
    max, unsigned), its largest torsion, its share of the pattern's total energy and, on
    closed creases, how far its folded curve misses closing (``seam gap``). A result with
    units shows its lengths and torsions in its length unit."""
    from foldopt.result import crease_rows, in_physical_units, length_unit

    result = in_physical_units(result)
    unit = length_unit(result)
    title = f"creases (s in {unit}, tau in 1/{unit})" if unit else "creases"
    table = Table(show_header=True, header_style="bold", box=None, pad_edge=False,
                  title=title, title_justify="left", collapse_padding=True)
    columns = [("crease", "right"), ("s", "left"), ("closed", "left"), ("M/V", "left"),
               ("gamma min", "right"), ("mean", "right"), ("max (rad)", "right"),
               ("|tau| max", "right"), ("E share", "right")]
    if result.closed:
        columns.append(("seam gap", "right"))
    for name, justify in columns:
        table.add_column(name, justify=justify, no_wrap=True)
    for r in crease_rows(result):
        table.add_row(str(r["index"]), f"{r['s0']:.4g}..{r['s1']:.4g}",
                      "yes" if r["closed"] else "no", r["assignment"],
                      f"{r['gamma_min']:.4g}", f"{r['gamma_mean']:.4g}",
                      f"{r['gamma_max']:.4g}", f"{r['tau_max_abs']:.3g}",
                      f"{100 * r['share']:.1f} %",
                      *((f"{r['seam_gap']:.1e}",) if result.closed else ()))
    return table


def _physical_lines(result, system) -> list[str]:
    """The summary's lines on lengths, the material and the model's limit (with units)."""
    import math

    from foldopt.units import MODEL_LIMIT, format_quantity

    unit = system.length_unit
    shape = result.shape()  # every crease of a pattern, unsigned
    name = f"{system.material}: " if system.material else ""
    return [
        f"lengths in {unit}: crease s in [{system.length(result.s0):.6g}, "
        f"{system.length(result.s1):.6g}] {unit}, narrowest sheet width "
        f"{system.min_width:.4g} {unit}; model length unit L = {system.length_scale:.6g} {unit}",
        f"material {name}t = {format_quantity(system.thickness, unit)}, "
        f"E = {format_quantity(system.youngs_modulus, 'GPa')}, nu = {system.poisson_ratio:g}, "
        f"crease k = {system.crease_stiffness:.4g} N*m/m; B = E t^3/(12(1-nu^2)) = "
        f"{system.bending_modulus:.4g} N*m; K = {system.K:.6g}; 1 energy unit = B/2 = "
        f"{system.energy_scale:.4g} J",
        f"fold angle gamma: {math.degrees(shape['gamma_min']):.4g} to "
        f"{math.degrees(shape['gamma_max']):.4g} deg along the "
        f"{'creases' if result.creases else 'crease'} "
        f"(gamma0 = {math.degrees(system.gamma0):.4g} deg)",
        f"{MODEL_LIMIT}; thickness / narrowest width = {system.thickness_ratio:.3g}",
    ]


def _curve_line(curve, unit: str | None = None) -> str:
    """Where a drawn crease came from and how well the fit follows it (lengths in
    ``unit``, else in model units)."""
    fit = curve.fit
    u = f" {unit}" if unit else ""
    smoothing = (f"smoothing {fit['smoothing']:.3g}{u}" if fit["smoothing"] > 0
                 else "no smoothing")
    how = "given" if curve.smoothing is not None else "chosen by the fit"
    return (f"drawn crease: {curve.source}; fit to {fit['n_points']} points, residual rms "
            f"{fit['residual_rms']:.3g}{u} / max {fit['residual_max']:.3g}{u}, "
            f"{'Fourier modes' if fit['closed'] else 'Chebyshev degree'} {fit['modes']} "
            f"({smoothing}, {how})"
            + ("; reversed to turn counterclockwise" if fit["reoriented"] else ""))


def _per_crease_text(result) -> str:
    """``K = 50  gamma0 = 1.5708``, or per crease where the creases of a pattern differ."""
    def values(name: str, single: float, fmt: str) -> str:
        per = [getattr(c, name) for c in result.creases] or [single]
        if len(set(per)) == 1:
            return f"{name} = {per[0]:{fmt}}"
        return f"{name} = {', '.join(f'{v:{fmt}}' for v in per)} (creases 0..{len(per) - 1})"

    return f"{values('K', result.K, 'g')}  {values('gamma0', result.gamma0, '.6g')}"


def _auto_basis(result) -> dict | None:
    """The result's spec's ``basis`` section where it let foldopt choose the degree
    (``basis.degree: auto``), else None."""
    import yaml

    try:
        basis = (yaml.safe_load(result.spec_yaml) or {}).get("basis")
    except (yaml.YAMLError, AttributeError):  # not a mapping: a file from elsewhere
        return None
    return basis if isinstance(basis, dict) and basis.get("degree") == "auto" else None


def print_summary(result, output: str, console: Console = out) -> None:
    """The rich summary of a result (``solve`` and ``info`` print the same)."""
    from foldopt.result import crossed_rulings, in_physical_units, length_unit, physical_units

    opt = result.optimizer
    system = physical_units(result)
    status = "[green]converged[/]" if opt.success else "[bold red]NOT converged[/]"
    console.print(f"[bold]{escape(result.name)}[/]  mode [cyan]{escape(result.mode)}[/]  "
                  f"{_per_crease_text(result)}  s in "
                  + escape(f"[{result.s0:.6g}, {result.s1:.6g}]")
                  + (" (model units)" if system is not None else "")
                  + ("  closed crease" if result.closed else "  open crease"))
    if result.curve is not None:  # its fit's lengths in the spec's unit, where it has one
        shown = result if system is None else in_physical_units(result)
        console.print(escape(_curve_line(shown.curve, length_unit(shown))), soft_wrap=True)
    console.print(_outcome_line(result))
    console.print(_energy_table(result, system))
    if system is not None:
        for line in _physical_lines(result, system):
            console.print(escape(line))
        for warning in system.warnings():
            err.print(f"[yellow]warning:[/] {escape(warning)}", soft_wrap=True)
    console.print(("energy" if result.closed else "reduction vs planar-uniform")
                  + f": [bold]{escape(result.against_baseline)}[/]"
                  + (f" ({result.reduction_note})" if result.reduction_note else ""))
    console.print(_shape_line(result, system))
    if result.creases:
        console.print(crease_table(result))
    several = len(result.creases) > 1  # the later creases' series: the optimizer's line
    first, later = (("crease 0's fields, ", "; the later creases' follow from them, crease "
                     "by crease") if several else ("", ""))
    if result.degree is not None:
        console.print(f"basis: {first}{escape(result.degree.describe())}{later}")
    elif (basis := _auto_basis(result)) is not None:  # auto, one degree solved: why
        from foldopt.conventions import FLAT

        top = basis.get("max_degree")
        why = ("the sheet relaxes flat, at any degree" if result.status == FLAT else
               "the solve did not converge at it" if not result.converged else
               "it is basis.max_degree" if isinstance(top, int)
               and result.basis_degree >= top else "the time limit came first")
        console.print(f"basis: {first}degree {result.basis_degree} (auto, not raised: "
                      f"{why}){later}")
    else:
        console.print(f"basis: {first}degree {result.basis_degree} (fixed; --check-degree "
                      f"estimates its error){later}")
    study = result.degree
    every = (f" (at degree {study.degree}; every degree solved, "
             f"{', '.join(str(d) for d in study.degrees)}: {sum(study.seconds):.2f} s)"
             if study is not None and len(study.seconds) > 1 else "")
    console.print(f"optimizer: {status} ({escape(opt.message)}); {opt.iterations} iterations, "
                  f"{opt.evaluations} evaluations, {opt.seconds:.2f} s{every}")
    console.print(f"smallest upsilon at the exits: {opt.constraint_margin:.4g} "
                  f"(required >= {opt.margin_required:g})")
    for crossing in crossed_rulings(result):
        err.print(f"[yellow]warning:[/] {escape(crossing.describe())}", soft_wrap=True)
    console.print(f"output: {escape(output)}", soft_wrap=True)


@app.command()
def solve(
    spec_path: Annotated[Path, typer.Argument(metavar="SPEC", help="YAML crease spec.")],
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="Result file (default runs/<name>.h5).")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", metavar="KEY=VALUE",
        help="Override a spec key by dotted path, value as YAML (repeatable).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the JSON summary only.")] = False,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="No progress (the line on a terminal, the degrees' lines in "
        "a log); the summary is printed still (--json: the JSON summary only).")] = False,
    check_degree: Annotated[bool, typer.Option(
        "--check-degree", help="With a fixed basis.degree, also solve the next degree and "
        "report how far the answer is from converged in degree.")] = False,
    report: Annotated[bool, typer.Option(
        "--report", help="Also write the result's HTML page beside it (foldopt report).")] = False,
    force: Annotated[bool, typer.Option(
        "--force", help="Replace an existing output file that is not a foldopt result.")] = False,
) -> None:
    """Solve a crease spec and write its HDF5 result."""
    try:
        _solve(spec_path, output, overrides, as_json, quiet, check_degree, report, force)
    except KeyboardInterrupt:
        # the result is written atomically (store.atomic_hdf5): interrupted, it is not there
        from foldopt.launch import EXIT_INTERRUPTED, INTERRUPTED

        raise fail(f"{INTERRUPTED}; nothing was written", EXIT_INTERRUPTED) from None


class SolveProgress:
    """The progress line of a solve: the optimizer's iterations counted over every
    solve of the run (the degrees of ``basis.degree: auto``, the steps of a widening),
    and the last iterate's energy, where it is a fold (the optimizer's callback gives
    NaN past an edge of regression or a bound of ``gamma``,
    :meth:`foldopt.optimize.Problem.feasible_energy`)."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.iterations = 0
        self.energy = math.nan
        #: the last degree whose solve ended (None: none yet)
        self.degree: int | None = None

    def __call__(self, iteration: int, energy: float) -> None:
        self.iterations += 1  # the optimizer's own count starts again with each solve
        self.energy = energy

    @property
    def text(self) -> str:
        energy = (f"energy {self.energy:.8g}" if math.isfinite(self.energy)
                  else "this iterate outside the constraints")
        done = "" if self.degree is None else f" (degree {self.degree} done)"
        return f"{self.what}: {self.iterations} iterations, {energy}{done}"


def _solve(spec_path: Path, output: Path | None, overrides: list[str] | None, as_json: bool,
           quiet: bool, check_degree: bool, report: bool, force: bool) -> None:
    from foldopt.crease import SheetError
    from foldopt.optimize import InfeasibleStartError
    from foldopt.pipeline import run
    from foldopt.spec import SpecError, load_spec
    from foldopt.store import is_result_file, write_result

    try:
        spec = load_spec(spec_path, overrides or ())
    except SpecError as exc:  # named by the --set it comes from, else by the spec file
        raise fail(exc.where(str(spec_path))) from None
    path = output if output is not None else default_output(spec.name)
    output_file(path, inputs=[spec_path], replaceable=is_result_file, force=force)
    if path.suffix.lower() not in RESULT_SUFFIXES:
        raise fail(f"output {path}: a result is an HDF5 file; give a file name ending in .h5")
    _check_writable(path)
    if report and path.suffix.lower() in (".html", ".htm"):
        raise fail(f"output {path}: with --report the page is the result's name with .html; "
                   "give the result a name ending in .h5")

    show = not quiet and not as_json and err.is_terminal
    status = err.status(f"solving {spec.name} ({spec.fold.mode})") if show else None
    counter = SolveProgress(f"solving {spec.name} ({spec.fold.mode})")

    def progress(iteration: int, energy: float) -> None:
        counter(iteration, energy)
        if status is not None:
            status.update(counter.text)

    # into a log (no terminal for the progress line): a line as each degree ends, where
    # there are several (a solve of minutes says what it is doing)
    several = spec.basis.auto or check_degree
    logged = not quiet and not as_json and not err.is_terminal and several

    def degree_done(degree: int, solution) -> None:
        counter.degree = degree
        if logged:
            err.print(f"{spec.name}: degree {degree} solved, E = "
                      f"{solution.evaluation.total:.8g} ({solution.iterations} iterations, "
                      f"{solution.seconds:.2f} s)", markup=False, soft_wrap=True)

    try:
        if status is not None:
            status.start()
        result = run(spec, callback=progress, check_degree=check_degree,
                     on_degree=degree_done)
    except (SheetError, InfeasibleStartError) as exc:  # its numbers are the model's
        raise fail(f"{spec_path}: {exc}{model_units_note(spec)}") from None
    finally:
        if status is not None:
            status.stop()
    try:
        write_result(result, path)
    except OSError as exc:
        raise fail(f"output {path}: could not write the result ({exc.strerror or exc}); "
                    f"nothing was written") from None
    except ValueError as exc:  # a number that is not finite: the contract has none
        raise fail(f"{spec_path}: the solve gave a result that cannot be written: {exc}; "
                   "nothing was written") from None
    page = cli_report.write_page(path) if report else None
    if as_json:
        typer.echo(json.dumps(result.summary(str(path))))
    else:
        print_summary(result, str(path))
        if page is not None:
            out.print(f"page: {escape(str(page))}")
    if not result.converged:
        if not as_json:
            err.print("[bold red]the solve did not converge; the result is written and "
                      "says so in /optimizer[/]")
        raise typer.Exit(1)


@app.command()
def info(
    result_path: Annotated[Path, typer.Argument(metavar="RESULT", help="foldopt result (.h5).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the JSON summary only.")] = False,
) -> None:
    """Print the summary of a result file."""
    from foldopt.store import ResultFileError, read_result

    input_file(result_path)
    if _is_sweep_summary(result_path):
        _sweep_pointer(result_path, as_json)
        return
    try:
        result = read_result(result_path)
    except ResultFileError as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(result.summary(str(result_path))))
    else:
        print_summary(result, str(result_path))


def _is_sweep_summary(path: Path) -> bool:
    from foldopt import h5format

    if not path.is_file():
        return False
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return h5format.file_type(f.attrs) == h5format.SWEEP.name
    except OSError:
        return False


def _sweep_degrees(arrays: dict) -> dict:
    """The basis degrees of a sweep's finished points (sweep summary 2.1): smallest,
    largest, how many have an estimate of their error and how many of those did not
    converge; empty for an older summary or no finished point."""
    import numpy as np

    if "degree" not in arrays:
        return {}
    degree = np.asarray(arrays["degree"], dtype=float)
    done = np.isfinite(degree)
    if not done.any():
        return {}
    converged = np.asarray(arrays["degree_converged"], dtype=float)[done]
    estimated = np.isfinite(converged)
    return {"min": int(degree[done].min()), "max": int(degree[done].max()),
            "estimated": int(estimated.sum()),
            "not_converged": int(np.count_nonzero(converged[estimated] == 0))}


def _sweep_pointer(path: Path, as_json: bool) -> None:
    """``info`` of a sweep summary: what it holds and where to look (it is not a result).
    The file is read, and so checked, by :func:`foldopt.sweep.read_sweep` (a damaged one:
    one line, exit 2); the counts are its points' statuses."""
    import numpy as np

    from foldopt.sweep import STATUS_CODES, read_sweep

    try:
        data = read_sweep(path)
    except ValueError as exc:
        raise fail(str(exc)) from None
    status = data.arrays["status"]
    counts = {"points": int(status.size)}
    for key in ("done", "not converged", "failed"):
        counts[key.replace(" ", "_")] = int(np.count_nonzero(status == STATUS_CODES[key]))
    outcome = data.arrays.get("outcome")  # 2.0 on: how many of the done relax flat
    flat = (None if outcome is None
            else int(np.count_nonzero(np.asarray(outcome).astype(str) == "flat")))
    name, axes, compact = data.name, [key for key, _, _ in data.axes], data.compact
    files = data.arrays.get("file")
    kept = 0 if files is None else int(sum(1 for x in files.ravel() if x))
    csv = path.with_name("summary.csv")
    degree = _sweep_degrees(data.arrays)
    if as_json:
        typer.echo(json.dumps({"name": name, "sweep": str(path), "summary_csv": str(csv),
                               "axes": axes, "compact": compact, "result_files": kept,
                               **counts, **({"flat": flat} if flat is not None else {}),
                               **({"degree": degree} if degree else {})}))
        return
    out.print(f"[bold]{escape(name)}[/]: a sweep summary (not a single result) over "
              f"{escape(', '.join(axes)) or 'no axes'}: {counts['points']} points, "
              f"{counts['done']} done"
              + (f" ({flat} of them relax flat)" if flat else "")
              + f", {counts['not_converged']} not converged, {counts['failed']} failed")
    if degree:
        span = (str(degree["min"]) if degree["min"] == degree["max"]
                else f"{degree['min']}..{degree['max']}")
        checked = (f"; {degree['not_converged']} of the {degree['estimated']} points with an "
                   "estimate of its error did not converge in degree" if degree["estimated"]
                   else " (fixed: no estimate of its error)")
        out.print(f"basis degree {span}{checked}")
    out.print(f"one row per point (energies, outcome, shape, status, file): "
              f"{escape(str(csv))}", soft_wrap=True)
    if compact and not kept:
        out.print("a compact sweep: no result file per point (--keep PATTERN writes the "
                  "full result of matching points); figures: foldopt plot "
                  + escape(str(path)), soft_wrap=True)
        return
    which = f"{kept} kept by --keep, " if compact else ""
    out.print(f"each point's result ({which}the file column): foldopt info "
              f"{escape(str(path.parent))}/<file>; figures: foldopt plot " + escape(str(path)),
              soft_wrap=True)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"foldopt {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option(
        "--version", callback=_version, is_eager=True, help="Show the version and exit.")] = False,
) -> None:
    """Predict the natural (lowest-energy) shape of a curved-crease fold."""


cli_figures.register(app)
cli_materials.register(app)
cli_report.register(app)
cli_sweep.register(app)


def main() -> None:
    """Console entry point."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    from foldopt.cli_common import show_notices
    from foldopt.kernel import KernelChoiceError, kernel_setting

    show_notices()
    try:  # FOLDOPT_KERNEL checked before any work (numba is not imported here)
        kernel_setting()
    except KernelChoiceError as exc:
        fail(str(exc))
        sys.exit(2)
    app()
