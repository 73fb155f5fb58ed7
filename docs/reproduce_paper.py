"""Regenerate every paper case, its figures, and the numbers of docs/paper-comparison.md.

    python docs/reproduce_paper.py                 # all cases into runs/paper/
    python docs/reproduce_paper.py --quick         # skip the K / gamma0 sweep and the experiments
    python docs/reproduce_paper.py --update-docs   # also rewrite the tables and figures in docs/

Each case is solved as ``foldopt solve`` solves it (the same functions: the spec
read with its ``--set`` overrides, solved, written), each solve in a fresh process
forked from this one, two at a time (``--jobs``); the two K / gamma0 studies with
``foldopt sweep``, beside the solves; the figures as ``foldopt plot`` and ``foldopt
plot-sweep`` draw them, one per process, side by side (the small copies for the docs
are those figures scaled down). A fresh process per solve keeps every solve what one
``foldopt solve`` computes (the kernel choice counts a process's evaluations, see
foldopt/kernel.py).
The claims of Badger et al. (2019) are then measured from the HDF5 files and
printed as a markdown table (also written to ``runs/paper/comparison.md``),
followed by the experiments that explain the differences (basis degree,
nodes, optimizer tolerance, constraint margin, several starts).
Finished results are reused; ``--force`` solves everything again (the sweeps too).

Nothing under version control is touched unless ``--update-docs`` is given:
then the small figures in ``docs/paper-figures/`` and the generated tables of
``docs/paper-comparison.md`` (between its ``<!-- reproduce_paper: NAME -->``
and ``<!-- /reproduce_paper -->`` markers) are rewritten from this run.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import multiprocessing
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import Progress

from foldopt.store import ResultFileError, read_result, write_result

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "paper"
OUT = ROOT / "runs" / "paper"
CASES = (
    "sec41_fig05_width090_uniform",
    "sec41_fig07_width005_uniform",
    "sec42_fig09_natural",
    "sec43_fig10_cosine",
    "sec43_fig11_atan_variable_width",
    "sec44_turning_angle",
)
STUDY = "sec42_K_gamma0_study"
#: the converged column: every case again with the basis degree chosen by convergence
AUTO = "basis.degree=auto"
CONVERGED = OUT / "converged"
#: the figures' resolution, and that of their small copies for the docs
FULL_DPI, SMALL_DPI = 150, 60
console = Console(stderr=True)


def _readable(path: Path) -> bool:
    """A whole result file of this foldopt's format (else it is solved again)."""
    try:
        read_result(path)
    except ResultFileError:
        return False
    return True


def _output(case: str, overrides: tuple[str, ...], output: Path | None) -> Path:
    return output or (CONVERGED if AUTO in overrides else OUT) / f"{case}.h5"


def _solve_one(task: tuple[str, tuple[str, ...], Path]) -> tuple[Path, str | None]:
    """One solve, in a worker: ``foldopt solve CONFIG -o PATH --set ...`` without the
    command line around it; a spec or start that the command refuses gives its error
    line (``error: configs/...: ...``) instead of a file."""
    from foldopt.crease import SheetError
    from foldopt.optimize import InfeasibleStartError
    from foldopt.pipeline import run
    from foldopt.spec import SpecError, load_spec

    case, overrides, path = task
    config = CONFIGS / f"{case}.yaml"
    try:
        spec = load_spec(config, overrides)
        result = run(spec)
    except (SpecError, SheetError, InfeasibleStartError) as exc:
        text = str(exc)
        text = text if text.startswith(str(config)) else f"{config}: {text}"
        return path, f"error: {text}".replace(str(ROOT) + "/", "").splitlines()[-1]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_result(result, path)
    return path, None


def _pool(jobs: int, fresh: bool = True):
    """``jobs`` worker processes forked from this one (its imports done); ``fresh``: a
    new one for every task (``maxtasksperchild=1``), so that each solve starts from what
    a new ``foldopt solve`` process has."""
    return multiprocessing.get_context("fork").Pool(jobs, maxtasksperchild=1 if fresh else None)


def solve_all(tasks: list[tuple[str, tuple[str, ...], Path | None]], force: bool,
              jobs: int, what: str) -> dict[Path, str | None]:
    """Solve every ``(case, overrides, output)`` whose file is missing (all with
    ``force``), ``jobs`` at a time; the output paths, each with None or the error line
    of a solve that was refused. Finished results are reused."""
    todo, done = [], {}
    for case, overrides, output in tasks:
        path = _output(case, overrides, output)
        if force or not _readable(path):
            todo.append((case, tuple(overrides), path))
        else:
            done[path] = None
    # the slow ones first (converged degree, many nodes), so the two workers end together
    todo.sort(key=lambda t: -(AUTO in t[1]) * 1000 - sum(
        int(o.split("=")[1]) for o in t[1] if o.startswith(("basis.degree=", "basis.nodes="))
        and o.split("=")[1].isdigit()))
    with Progress(console=console, transient=True) as bar, _pool(jobs) as pool:
        job = bar.add_task(what, total=len(todo))
        for path, error in pool.imap_unordered(_solve_one, todo):
            done[path] = error
            bar.advance(job)
    return done


def solve(case: str, *overrides: str, output: Path | None = None, force: bool = False) -> Path:
    """One case solved here (or its finished result reused); refused: ``SystemExit``."""
    path = _output(case, overrides, output)
    if force or not _readable(path):
        path, error = _solve_one((case, tuple(overrides), path))
        if error is not None:
            raise SystemExit(error)
    return path


def _draw_one(task: tuple[str, Path, Path, int, str]) -> Path:
    """One figure: of a result, as ``foldopt plot RESULT --figure NAME`` draws it, or of
    a sweep (``NAME`` a file stem, ``sweep_K``), as ``foldopt plot-sweep`` draws it."""
    from foldopt.figure_files import draw_all
    from foldopt.plots import plot_files
    from foldopt.plots_sweep import sweep_jobs
    from foldopt.sweep import read_sweep

    kind, source, out, dpi, name = task
    if kind == "result":
        return plot_files([source], out_dir=out, dpi=dpi, figures=[name], processes=1)[0]
    out.mkdir(parents=True, exist_ok=True)
    return draw_all([job for job in sweep_jobs(read_sweep(source), out, "png")
                     if job[3].stem == name], "png", dpi, 1)[0]


def draw(tasks: list[tuple[Path, Path, int, tuple[str, ...]]],
         sweeps: list[tuple[Path, Path, int]], pool) -> list[Path]:
    """``foldopt plot RESULT --out OUT --dpi DPI --figure ...`` for every task and
    ``foldopt plot-sweep SWEEP --out OUT --dpi DPI`` for every sweep, one figure per
    task of ``pool`` (the slowest, the summaries, first); the files written."""
    from foldopt.plots import FIGURES
    from foldopt.plots_sweep import sweep_jobs
    from foldopt.sweep import read_sweep

    one = [("result", result, out, dpi, name) for result, out, dpi, figures in tasks
           for name in (figures or FIGURES)]
    for sweep, out, dpi in sweeps:
        one += [("sweep", sweep, out, dpi, job[3].stem)
                for job in sweep_jobs(read_sweep(sweep), out, "png")]
    one.sort(key=lambda t: t[4] != "summary")
    with Progress(console=console, transient=True) as bar:
        job = bar.add_task("figures", total=len(one))
        written = []
        for path in pool.imap_unordered(_draw_one, one):
            written.append(path)
            bar.advance(job)
    return sorted(written)


def small_copy(source: Path, target: Path, dpi: int = SMALL_DPI) -> None:
    """The PNG ``source`` (drawn at :data:`FULL_DPI`) scaled to ``dpi`` into ``target``:
    the docs' small copies are the figures resampled, not drawn again, and stored in
    256 colours (a third of the bytes of full colour, which resampling spreads over
    every shade of grey an edge passes through)."""
    from PIL import Image

    from foldopt.paths import atomic_path

    with Image.open(source) as full:
        scale = dpi / FULL_DPI
        small = full.convert("RGB").resize(
            (round(full.width * scale), round(full.height * scale)),
            Image.Resampling.LANCZOS).quantize(256)
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as tmp:
        small.save(tmp, format="png", dpi=(dpi, dpi))


def planar_deviation(xyz: np.ndarray) -> np.ndarray:
    centred = xyz - xyz.mean(axis=0)
    normal = np.linalg.svd(centred)[2][-1]
    return np.abs(centred @ normal)


def claims(out: Path, study_dir: Path | None) -> list[tuple[str, str, str]]:
    """(claim, paper, foldopt) rows, measured from the result files in ``out``."""
    r = {case: read_result(out / f"{case}.h5") for case in CASES}
    rows = []
    w09, w005 = r["sec41_fig05_width090_uniform"], r["sec41_fig07_width005_uniform"]
    rows.append(("Sec. 4.1, Fig. 5: width 0.9, gamma = pi/2 fixed, tau free: bending energy "
                 "below planar-uniform", "64 %",
                 f"{100 * w09.reduction:.2f} % ({w09.energy.total:.5f} vs "
                 f"{w09.baseline.energy.total:.5f})"))
    rows.append(("Sec. 4.1, Fig. 7: the same at width 0.05", "about 4 %",
                 f"{100 * w005.reduction:.2f} % ({w005.energy.total:.6f} vs "
                 f"{w005.baseline.energy.total:.6f})"))
    for label, res in (("0.9", w09), ("0.05", w005)):
        f = res.solution.fields
        dev = planar_deviation(f.crease_xyz)
        n = len(dev)
        ends = max(dev[: n // 10].max(), dev[-n // 10:].max())
        middle = dev[2 * n // 5: 3 * n // 5].max()
        tau_end = max(abs(f.tau[0]), abs(f.tau[-1]))
        rows.append((f"Fig. {6 if label == '0.9' else 8}: width {label}: torsion at the ends, "
                     "crease out of plane (planar deviation)",
                     "torsion added at the ends; small planar deviation",
                     f"|tau| {tau_end:.3f} at the ends, {abs(f.tau[n // 2]):.1e} mid; max "
                     f"deviation {dev.max():.2e} (ends {ends:.2e}, middle {middle:.2e})"))
    nat = r["sec42_fig09_natural"]
    rows.append(("Fig. 9: natural quarter circle, width 0.8, K = 50, gamma0 = pi/2",
                 "non-planar natural fold (figure)",
                 f"total {nat.energy.total:.5f}, {100 * nat.reduction:.2f} % below planar-uniform;"
                 f" gamma in [{nat.solution.fields.gamma.min():.3f}, "
                 f"{nat.solution.fields.gamma.max():.3f}], crease energy "
                 f"{nat.energy.crease:.4f}"))
    for side in ("left", "right"):
        v0 = nat.solution.side(side).v0
        neg = np.mean(v0 < 0)
        rows.append((f"Sec. 4.4: natural quarter circle, v0 < 0 on the {side} side",
                     "v0 < 0 on both sides",
                     f"v0 < 0 on {100 * neg:.0f} % of the crease"
                     + ("" if neg == 1 else f"; positive values {v0[v0 > 0].min():.3g} to "
                        f"{v0[v0 > 0].max():.3g} (far beyond the ruling length "
                        f"{nat.solution.side(side).v_exit.max():.2f}, i.e. 1/v0 near 0)")))
    base_left = nat.baseline.left.ruling_energy
    rows.append(("Fig. 12: ruling energy of the inner (left) surface, planar vs natural",
                 "reduced significantly",
                 f"peak {base_left.max():.3f} -> {nat.solution.left.ruling_energy.max():.3f}; "
                 f"E_B,L {nat.baseline.energy.bending_left:.4f} -> "
                 f"{nat.energy.bending_left:.4f}"))
    turn = r["sec44_turning_angle"]
    v0l = turn.solution.left.v0
    rows.append(("Sec. 4.4: turning angle > pi forces v0,L > 0 somewhere (arc of 1.25 pi, "
                 "width 0.5)", "v0,L > 0 somewhere",
                 f"v0,L > 0 on {100 * np.mean(v0l > 0):.0f} % of the crease "
                 f"(s in [{turn.solution.fields.s[v0l > 0].min():.2f}, "
                 f"{turn.solution.fields.s[v0l > 0].max():.2f}])" if np.any(v0l > 0)
                 else "v0,L < 0 everywhere: NOT reproduced"))
    cos_r = r["sec43_fig10_cosine"]
    f = cos_r.solution.fields
    rows.append(("Fig. 10: kappa_g = cos s on [0, 3 pi], width 0.7, K = 100",
                 "natural shape, tau and gamma plotted (figure)",
                 f"{100 * cos_r.reduction:.2f} % below planar-uniform; gamma in "
                 f"[{f.gamma.min():.3f}, {f.gamma.max():.3f}], |tau| <= {np.abs(f.tau).max():.3f}"
                 f"; tau = gamma' = 0 imposed at the 3 inflections"))
    at = r["sec43_fig11_atan_variable_width"]
    f = at.solution.fields
    n = len(f.s)
    rows.append(("Fig. 11: kappa_g = 4 atan s, width 0.1 to 0.7, K = 100",
                 "highly non-planar; fold angle decreasing near the ends",
                 f"gamma {f.gamma[0]:.3f} / {f.gamma[n // 2]:.3f} / {f.gamma[-1]:.3f} at start / "
                 f"middle / end; planar deviation up to "
                 f"{planar_deviation(f.crease_xyz).max():.3f}; "
                 f"{100 * at.reduction:.2f} % below planar-uniform"))
    if study_dir is not None:
        rows.extend(study_claims(study_dir))
    return rows


def study_claims(study_dir: Path) -> list[tuple[str, str, str]]:
    results = [read_result(p) for p in sorted(study_dir.glob("*.h5")) if p.name != "sweep.h5"]
    Ks = sorted({res.K for res in results})
    g0s = sorted({res.gamma0 for res in results})
    grid = {(res.K, res.gamma0): res for res in results}
    rows = []
    folded = [res for res in results if res.status == "folded"]
    for side in ("left", "right"):
        spreads = []
        for group in (results, folded):
            betas = np.array([res.solution.side(side).beta for res in group])
            spreads.append(float(np.max(betas.max(axis=0) - betas.min(axis=0))))
        rows.append((f"Sec. 4.2: spread of beta_{side[0].upper()} over K in [1, 100], gamma0 in "
                     f"[pi/4, 0.95 pi] ({len(results)} solves)", "at most 0.02 rad",
                     f"{spreads[0]:.3f} rad over all points; {spreads[1]:.3f} rad over the "
                     f"{len(folded)} that stay folded (max over s of max - min)"))
    mean_gamma = np.array([[np.mean(grid[(K, g)].solution.fields.gamma) for g in g0s] for K in Ks])
    # non-decreasing up to 1e-2 rad: the points that relax to flat sit near the
    # gamma bound, where the mean fold angle differs only by the optimizer's end point
    up_in_K = bool(np.all(np.diff(mean_gamma, axis=0) >= -1e-2))
    up_in_g0 = bool(np.all(np.diff(mean_gamma, axis=1) >= -1e-2))
    stuck = [res for res in results if not res.converged]
    rows.append(("Sec. 4.2: larger K and gamma0 fold more", "mean fold angle grows with both",
                 f"mean gamma from {mean_gamma.min():.3f} (K = {Ks[0]:g}, gamma0 = pi/4) to "
                 f"{mean_gamma.max():.3f}; increasing in K at every gamma0: {up_in_K}; in "
                 f"gamma0 at every K: {up_in_g0} (to 0.01 rad); not converged: "
                 + (", ".join(f"K = {r.K:g} / gamma0 = {r.gamma0 / np.pi:.3g} pi"
                              for r in stuck) or "none")))
    # where the printed energies prefer flat: planar-uniform closed form of the
    # quarter circle, E(gamma) = S tan(gamma/2)^2 + K/2 (pi/2) (cos(gamma/2) - cos(gamma0/2))^2,
    # S = (pi/2) [-ln(1 - w) + ln(1 + w)]; K* = smallest K whose minimum is not at gamma = 0
    w = 0.8
    S = np.pi / 2 * (-np.log(1 - w) + np.log(1 + w))
    gam = np.linspace(1e-4, np.pi - 1e-3, 20001)
    bending = S * np.tan(gam / 2) ** 2
    Ks = np.geomspace(0.01, 1000, 2001)
    thresholds = []
    for g0 in g0s:
        gap = (np.cos(gam / 2) - np.cos(g0 / 2)) ** 2
        for chunk in np.array_split(Ks, 20):  # E for 100 K at once, the smallest first
            E = bending + (chunk / 2 * np.pi / 2)[:, None] * gap
            folds = np.flatnonzero(np.argmin(E, axis=1) > 0)
            if folds.size:
                thresholds.append(f"{chunk[folds[0]]:.3g} (gamma0 = {g0 / np.pi:.3g} pi)")
                break
    rows.append(("Sec. 4.2: K below which the printed energies make the planar-uniform fold of "
                 "width 0.8 relax to flat (closed form)", "all K in [1, 100] fold",
                 "K* = " + ", ".join(thresholds)))
    flat = sorted((res for res in results if res.status == "flat"),
                  key=lambda res: (res.K, res.gamma0))
    where = ", ".join(f"K = {res.K:g} / gamma0 = {res.gamma0 / np.pi:.3g} pi" for res in flat)
    rows.append(("Sec. 4.2: a natural fold exists over the whole range", "(implicit)",
                 f"{len(flat)} of {len(results)} points relax to flat (status flat: the fold "
                 f"angle at its lower bound all along the crease): {where}"))
    return rows


def degree_table() -> list[str]:
    """Each case at degree 6 against ``basis.degree: auto``: the degree chosen, the
    energies and the estimated truncation error of the converged one."""
    lines = ["| case | total, degree 6 | degree chosen | total, converged | its error "
             "estimate | converged |", "|---|---|---|---|---|---|"]
    for case in CASES:
        six, auto = read_result(OUT / f"{case}.h5"), read_result(CONVERGED / f"{case}.h5")
        study = auto.degree
        lines.append(f"| {case} | {six.energy.total:.6g} | {study.degree} | "
                     f"{auto.energy.total:.6g} | {study.energy_error_relative:.1e} relative "
                     f"(against degree {study.compared_with}) | "
                     f"{'yes' if study.converged else 'NO'} |")
    return lines


def experiment_tasks() -> tuple[list[tuple[str, int, int, Path]],
                                 list[tuple[str, str, tuple[str, ...], Path]]]:
    """The solves of the two experiment tables: ``(case, degree, nodes, path)`` and
    ``(case, label, overrides, path)``."""
    exp = OUT / "experiments"
    convergence = [(case, d, n, exp / f"{case}_d{d}_n{n}.h5") for case in CASES[:2]
                   for d in (2, 4, 6, 8, 10, 12) for n in (32, 64, 128)]
    variants = [("ftol 1e-14", ("solver.ftol=1e-14",)),
                ("margin 0", ("solver.margin=0",)),
                ("margin 0.05", ("solver.margin=0.05",))]
    others = []
    for case, scale in zip(CASES[:2], (0.05, 0.5), strict=True):
        # random torsion starts; the wide sheet tolerates only small ones
        rng = np.random.default_rng(2019)
        starts = []
        for _ in range(4):
            tau = np.round(scale * rng.normal(size=7) / (1 + np.arange(7)), 3).tolist()
            starts.append((f"start tau = {tau}", (f"fold.tau={tau}",)))
        for label, sets in variants + starts:
            name = hashlib.sha1(repr(sets).encode()).hexdigest()[:10]
            others.append((case, label, sets, exp / f"{case}_{name}.h5"))
    return convergence, others


def experiment_solves() -> list[tuple[str, tuple[str, ...], Path]]:
    convergence, others = experiment_tasks()
    return ([(case, (f"basis.degree={d}", f"basis.nodes={n}"), path)
             for case, d, n, path in convergence]
            + [(case, sets, path) for case, _, sets, path in others])


def experiments(force: bool, refused: dict[Path, str | None] | None = None,
                jobs: int = 1) -> tuple[list[str], list[str]]:
    """The reduction of the two uniform cases against degree and nodes (first table) and
    against tolerance, margin and starts (second table). ``refused``: what
    :func:`solve_all` returned for :func:`experiment_solves` (else they are solved
    here)."""
    if refused is None:
        refused = solve_all(experiment_solves(), force, jobs, "experiments")
    convergence, others = experiment_tasks()
    lines = ["| case | degree | nodes | reduction |", "|---|---|---|---|"]
    for case, d, n, path in convergence:
        lines.append(f"| {case} | {d} | {n} | {100 * read_result(path).reduction:.3f} % |")
    table = lines
    lines = ["| case | variant | reduction | optimizer |", "|---|---|---|---|"]
    for case, label, _, path in others:
        if refused.get(path) is not None:
            lines.append(f"| {case} | {label} | refused | {refused[path]} |")
            continue
        res = read_result(path)
        lines.append(f"| {case} | {label} | {100 * res.reduction:.3f} % | "
                     f"{'converged' if res.converged else 'NOT converged'} |")
    return table, lines


def update_docs(tables: dict[str, str]) -> None:
    """Replace the generated tables of docs/paper-comparison.md (``--update-docs``)."""
    path = ROOT / "docs" / "paper-comparison.md"
    text = path.read_text()
    for name, table in tables.items():
        pattern = re.compile(
            rf"(<!-- reproduce_paper: {name} -->\n)(?:.*?\n)??(<!-- /reproduce_paper -->)",
            re.S)
        if not pattern.search(text):
            raise SystemExit(f"{path}: no <!-- reproduce_paper: {name} --> marker")
        text = pattern.sub(lambda m, t=table: m.group(1) + t + "\n" + m.group(2), text)
    path.write_text(text)
    console.print(f"updated {path.relative_to(ROOT)}: {', '.join(tables)}")


def _stop(studies: list[tuple[Path, subprocess.Popen]]) -> None:
    """Stop the studies still running as Ctrl-C stops a sweep (SIGTERM: it ends its
    points in flight and writes what is finished), then for good after 10 s."""
    running = [study for _, study in studies if study.poll() is None]
    for study in running:
        study.terminate()
    for study in running:
        try:
            study.wait(timeout=10)
        except subprocess.TimeoutExpired:
            study.kill()
            study.wait()


def _cpu() -> float:
    """CPU seconds of this process and its finished children (workers, commands)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _took(what: str, since: tuple[float, float]) -> tuple[float, float]:
    now = time.perf_counter(), _cpu()
    console.print(f"{what}: {now[0] - since[0]:.1f} s ({now[1] - since[1]:.1f} s CPU)")
    return now


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the sweep and experiments")
    parser.add_argument("--force", action="store_true",
                        help="solve again even if present (the sweeps too)")
    parser.add_argument("--update-docs", action="store_true",
                        help="also rewrite docs/paper-figures/ and the tables of "
                             "docs/paper-comparison.md (tracked files)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="solves and figures side by side (default 2)")
    args = parser.parse_args()
    if args.update_docs and args.quick:
        parser.error("--update-docs rewrites every table: run it without --quick")
    clock = time.perf_counter(), _cpu()
    # the two K / gamma0 studies run beside the solves (every core busy while one of
    # them starts its processes or waits for its last point), their output kept for
    # when the solves are done
    study_dir = converged_study = None
    studies = []
    before = {}  # each study's summary as it was: a new one must replace it
    if not args.quick:
        study_dir, converged_study = OUT / STUDY, CONVERGED / STUDY
        for out, sets in ((study_dir, []), (converged_study, ["--set", AUTO])):
            if args.force and out.is_dir():  # the sweep keeps finished points: start afresh
                shutil.rmtree(out)
            summary = out / "sweep.h5"
            before[out] = summary.stat().st_mtime_ns if summary.is_file() else None
            studies.append((out, subprocess.Popen(
                [sys.executable, "-m", "foldopt", "sweep", str(CONFIGS / f"{STUDY}.yaml"),
                 "--out", str(out), "--jobs", str(args.jobs), "--quiet", *sets], cwd=ROOT,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)))
    try:
        # the workers inherit these imports (while the studies start on the other core)
        import foldopt.pipeline
        import foldopt.plots
        import foldopt.plots_sweep  # noqa: F401

        OUT.mkdir(parents=True, exist_ok=True)
        # every solve, the slowest first, two at a time
        tasks = [(case, (), None) for case in CASES] + [(case, (AUTO,), None) for case in CASES]
        if not args.quick:
            tasks += experiment_solves()
        refused = solve_all(tasks, args.force, args.jobs, "solving the cases and experiments")
        for out, study in studies:
            said, _ = study.communicate()
            console.print(f"K / gamma0 study -> {out}\n{said.strip()}", soft_wrap=True)
            summary = out / "sweep.h5"
            # exit 1 with a new summary: a point did not converge (said above)
            if study.returncode not in (0, 1) or not summary.is_file() or \
                    summary.stat().st_mtime_ns == before[out]:
                raise SystemExit(f"the K / gamma0 study into {out} failed (exit "
                                 f"{study.returncode}, no new sweep.h5); its output is above")
    except BaseException:  # a solve or a study failed, or Ctrl-C: the studies stop too
        _stop(studies)
        raise
    clock = _took(f"{len(tasks)} solves" + (" and the two studies beside them" if studies
                                           else ""), clock)
    for path, error in refused.items():
        if error is not None and "experiments" not in path.parts:
            raise SystemExit(f"{path.name}: {error}")
    figures = OUT / "figures"
    sweeps = [] if study_dir is None else [(study_dir / "sweep.h5", figures, FULL_DPI)]
    # the figures, and the tables (which read every result file again) side by side in
    # one pool: the tables' few long tasks first, the figures around them
    with _pool(args.jobs, fresh=False) as pool:
        pending = ([] if args.quick else [pool.apply_async(experiments, (args.force, refused))])
        pending += [pool.apply_async(claims, (OUT, study_dir)),
                    pool.apply_async(claims, (CONVERGED, converged_study)),
                    pool.apply_async(degree_table)]
        drawn = draw([(OUT / f"{case}.h5", figures, FULL_DPI, ()) for case in CASES], sweeps,
                     pool)
        *more, rows, converged, degrees = [task.get() for task in pending]
    # small copies for docs/paper-comparison.md: into docs/ only when asked
    docs_figures = ROOT / "docs" / "paper-figures" if args.update_docs else OUT / "docs-figures"
    for path in drawn:
        if path.stem.endswith(("_summary", "_regression", "_deviation")) or \
                path.stem.startswith("sweep_"):
            small_copy(path, docs_figures / path.name)
    clock = _took("the figures (cases and study) and the tables", clock)
    table = ["| claim | paper | foldopt, degree 6 | foldopt, converged |", "|---|---|---|---|"]
    for (a, b, c), (a2, _, c2) in zip(rows, converged, strict=True):
        table.append(f"| {a} | {b} | {c} | {c2 if a2 == a else a2 + ': ' + c2} |")
    today = datetime.date.today().isoformat()
    tables = {"claims": f"Measured {today} by `python docs/reproduce_paper.py --update-docs` "
                        "(degree 6,\n64 nodes, margin 1e-3, SLSQP ftol 1e-12, as in "
                        "`configs/paper/`; the converged column with `basis.degree: auto`,\n"
                        "the degree raised until the energy agrees with the next degree to "
                        "1e-3 and the\nangles to 1e-2 rad, see `docs/guide.md`).\n\n"
                        + "\n".join(table)}
    tables["degrees"] = "\n".join(degrees)
    text = "\n".join(table) + "\n\n" + tables["degrees"]
    if not args.quick:
        convergence, variants = more[0]
        tables["convergence"] = "\n".join(convergence)
        tables["variants"] = "\n".join(variants)
        text += "\n\n" + tables["convergence"] + "\n\n" + tables["variants"]
    (OUT / "comparison.md").write_text(text + "\n")
    print(text)
    if args.update_docs:
        update_docs(tables)


if __name__ == "__main__":
    main()
