"""Benchmark: sweeps of the natural quarter circle.

Four measurements, each printed as a table::

    python benchmarks/bench_sweep.py                    # 100 points: 1 and 2 jobs, cold/warm
    python benchmarks/bench_sweep.py --scaling          # 100, 1,000, 10,000 points, 2 jobs
    python benchmarks/bench_sweep.py --scaling --sizes 100 1000 --modes compact files
    python benchmarks/bench_sweep.py --planning         # planning 10,000 and 50,000 points
    python benchmarks/bench_sweep.py --summaries        # the parent's records and summaries

The spec is the paper's quarter circle (kappa_g = 1, s in [0, pi/2], natural
mode, default basis). The default table sweeps K in [1, 100] x gamma0 in
[pi/4, 0.9 pi] at width 0.8 (the spec refuses gamma0 = pi itself) with 1
and 2 jobs, cold and warm. ``--scaling`` sweeps K x gamma0 x width (width in
[0.4, 0.8]) with 2 jobs and warm starts, each size in a fresh process (so its
peak memory is its own): wall time, peak memory of the sweep process and of
its largest worker, and where the time goes per point: the optimizer, the
rest of the point in its worker (spec, sheet, baseline, output grid, result
object), and the parent (files, journal, summaries, scheduling) as what is
left of ``jobs x wall``.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from foldopt import sweep as sw
from foldopt.sweep.records import NUMBERS

SPEC = """\
name: quarter-circle-natural
crease: {{kappa_g: 1, s: [0, pi/2]}}
sheet: {{width: 0.8}}
material: {{K: 50, gamma0: pi/2}}
fold: {{mode: natural}}
basis: {{degree: {degree}, nodes: {nodes}}}
solver: {{grid_points: {grid_points}}}
"""

#: --scaling: the K x gamma0 x width grid of each size
SHAPES = {100: (5, 5, 4), 1_000: (10, 10, 10), 10_000: (25, 20, 20)}


def write_spec(folder: Path, args) -> Path:
    spec = folder / "quarter.yaml"
    spec.write_text(SPEC.format(degree=args.degree, nodes=args.nodes,
                                grid_points=args.grid_points))
    return spec


def scaling_grids(points: int) -> list[str]:
    n_k, n_g, n_w = SHAPES.get(points) or (points, 1, 1)
    return [f"material.K=1:100:{n_k}", f"material.gamma0=pi/4:0.9*pi:{n_g}",
            f"sheet.width=0.4:0.8:{n_w}"]


def run_one(plan, folder: Path, jobs: int, warm: bool, compact: bool = False) -> dict:
    t0 = time.perf_counter()
    report = sw.run_sweep(plan, folder, jobs=jobs, warm=warm, compact=compact)
    wall = time.perf_counter() - t0
    records = report.records
    finished = records.finished_mask
    column = {name: i for i, name in enumerate(NUMBERS)}
    point_s = records.numbers[finished, column["seconds"]]
    solve_s = records.numbers[finished, column["solve_seconds"]]
    return {
        "points": len(records), "jobs": jobs, "warm": warm, "compact": compact, "wall": wall,
        "failed": report.failed + report.not_converged, "warm_starts": report.warm,
        "iterations": int(records.counts[finished, 0].sum()),
        "evaluations": int(records.counts[finished, 1].sum()),
        "solve_seconds": float(solve_s.sum()), "point_seconds": float(point_s.sum()),
        "solve_median": float(np.median(solve_s)) if solve_s.size else math.nan,
        "worker_overhead_median": float(np.median(point_s - solve_s)) if solve_s.size
        else math.nan,
        "report": report,
    }


# --------------------------------------------------------------------------- default table


def jobs_table(args) -> None:
    n_k = max(1, round(math.sqrt(args.points)))
    n_g = max(1, math.ceil(args.points / n_k))
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        root = Path(tmp)
        plan = sw.plan_sweep(write_spec(root, args), [f"material.K=1:100:{n_k}",
                                                      f"material.gamma0=pi/4:0.9*pi:{n_g}"])
        print(f"{plan.size} points: K 1..100 ({n_k}) x gamma0 pi/4..0.9 pi ({n_g}); "
              f"natural quarter circle, width 0.8, degree {args.degree}, nodes {args.nodes}",
              flush=True)
        rows = []
        for jobs in args.jobs:
            for warm in (False, True):
                row = run_one(plan, root / f"j{jobs}-{'warm' if warm else 'cold'}", jobs, warm)
                rows.append(row)
                print(f"  done: jobs {jobs}, {'warm' if warm else 'cold'}: {row['wall']:.1f} s",
                      file=sys.stderr, flush=True)
        base = rows[0]["wall"]
        head = (f"{'jobs':>4} {'start':>5} {'wall s':>8} {'speed-up':>8} {'warm':>5} "
                f"{'iterations':>10} {'evaluations':>11} {'solve s':>8} {'failed':>6}")
        print(head)
        print("-" * len(head))
        for r in rows:
            print(f"{r['jobs']:>4} {'warm' if r['warm'] else 'cold':>5} {r['wall']:>8.1f} "
                  f"{base / r['wall']:>7.2f}x {r['warm_starts']:>5} {r['iterations']:>10} "
                  f"{r['evaluations']:>11} {r['solve_seconds']:>8.1f} {r['failed']:>6}")
        compare_warm_cold(rows[0]["report"].records, rows[1]["report"].records)


def compare_warm_cold(cold, warm) -> None:
    """Agreement of warm and cold starts, and the paper's ruling-angle claim."""
    pairs = list(zip(cold, warm, strict=True))
    diffs = [abs(a.energy["total"] - b.energy["total"]) / abs(a.energy["total"])
             for a, b in pairs if a.status == sw.DONE and b.status == sw.DONE]
    if diffs:
        print(f"warm vs cold: largest relative difference of the total energy "
              f"{max(diffs):.2e} over the {len(diffs)} points converged in both")
    for a, b in pairs:
        if a.status != sw.DONE or b.status != sw.DONE:
            print(f"  {a.point.stem}: cold {a.status} ({a.energy.get('total', math.nan):.9g}), "
                  f"warm {b.status} ({b.energy.get('total', math.nan):.9g})")
    band = cold.band
    if band.count:
        spread = max(float(np.max(band.high[s] - band.low[s])) for s in ("left", "right"))
        print(f"ruling angles: largest spread across the sweep {spread:.4f} rad "
              f"(paper: at most 0.02 rad)")


# --------------------------------------------------------------------------- scaling


def one_scaling_run(args) -> None:
    """One size in this (fresh) process; prints a JSON line."""
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        plan = sw.plan_sweep(write_spec(root, args), scaling_grids(args.one))
        planned = time.perf_counter() - t0
        row = run_one(plan, root / "out", args.jobs[0], warm=True,
                      compact=args.modes[0] == "compact")
        files = sum(p.stat().st_size for p in (root / "out").iterdir())
    row.pop("report")
    row.update(plan_seconds=planned, folder_bytes=files,
               parent_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
               worker_rss_mb=resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
    print(json.dumps(row), flush=True)


def scaling(args) -> None:
    rows = []
    for mode in args.modes:
        for points in args.sizes:
            cmd = [sys.executable, __file__, "--one", str(points), "--modes", mode,
                   "--jobs", str(args.jobs[0]), "--degree", str(args.degree),
                   "--nodes", str(args.nodes), "--grid-points", str(args.grid_points)]
            done = subprocess.run(cmd, capture_output=True, text=True, check=True)
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(f"  done: {mode} {points}: {r['wall']:.1f} s", file=sys.stderr, flush=True)
    head = (f"{'mode':>7} {'points':>7} {'wall s':>8} {'s/point':>8} {'vs first':>8} "
            f"{'solve med':>9} {'worker oh':>9} {'outside':>8} {'parent MB':>9} "
            f"{'worker MB':>9} {'folder MB':>9} {'failed':>6}")
    print(f"natural quarter circle, K x gamma0 x width, {args.jobs[0]} jobs, warm starts; "
          f"degree {args.degree}, nodes {args.nodes}, {args.grid_points} grid points")
    print(head)
    print("-" * len(head))
    first = {}
    for r in rows:
        per_point = r["wall"] / r["points"]
        key = "compact" if r["compact"] else "files"
        first.setdefault(key, per_point)
        outside = 1 - r["solve_seconds"] / (r["jobs"] * r["wall"])  # parent, workers, idle
        print(f"{key:>7} {r['points']:>7} {r['wall']:>8.1f} {per_point:>8.3f} "
              f"{per_point / first[key]:>7.2f}x {r['solve_median']:>9.3f} "
              f"{r['worker_overhead_median']:>9.4f} {100 * outside:>7.1f}% "
              f"{r['parent_rss_mb']:>9.0f} {r['worker_rss_mb']:>9.0f} "
              f"{r['folder_bytes'] / 2**20:>9.1f} {r['failed']:>6}")
    print("solve med: median optimizer seconds per point; worker oh: median seconds per point "
          "in its worker outside the optimizer; outside: share of jobs x wall not in the "
          "optimizer (worker overhead, the parent, start-up, idle workers); MB: peak resident.")


# --------------------------------------------------------------------------- planning

#: --planning: the grids planned (and listed, as --dry-run does), by their point count
PLANNING = {
    10_000: ["material.K=1:100:100", "material.gamma0=pi/4:0.9*pi:100"],
    50_000: ["material.K=1:100:100", "material.gamma0=pi/4:0.9*pi:100",
             "sheet.width=0.4,0.5,0.6,0.7,0.8"],
}


def planning(args, repeats: int = 3) -> None:
    """Seconds to plan a sweep and name every point (what ``--dry-run`` does), medians."""
    with tempfile.TemporaryDirectory(prefix="bench-plan-") as tmp:
        spec = write_spec(Path(tmp), args)
        print(f"{'points':>7} {'plan s':>8} {'names s':>8}   (median of {repeats})")
        for points, grids in PLANNING.items():
            plan_s, names_s = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                plan = sw.plan_sweep(spec, grids)
                t1 = time.perf_counter()
                names = [f"{stem}.h5" for stem in plan.stems()]  # the --dry-run listing
                rows = list(plan.label_rows())
                plan_s.append(t1 - t0)
                names_s.append(time.perf_counter() - t1)
            assert len(names) == len(rows) == points
            print(f"{points:>7} {np.median(plan_s):>8.3f} {np.median(names_s):>8.3f}",
                  flush=True)


# --------------------------------------------------------------------------- summaries


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def one_summaries_run(args) -> None:
    """The parent's part of a compact sweep of ``args.one`` points without solving any:
    every point's record filled with a made-up row (the sizes of a degree-6 solve), then
    ``summary.csv`` and ``sweep.h5`` written once each. Prints a JSON line."""
    import foldopt.store  # noqa: F401  (h5py and the writers: imported before measuring)
    from foldopt.sweep.records import PointRow, Records
    from foldopt.sweep.summaries import write_summary_csv, write_sweep_h5

    with tempfile.TemporaryDirectory(prefix="bench-summaries-") as tmp:
        root = Path(tmp)
        plan = sw.plan_sweep(write_spec(root, args), scaling_grids(args.one))
        rng = np.random.default_rng(0)
        size = args.degree + 1
        start = _peak_mb()
        records = Records(plan, compact=True)
        for k in range(plan.size):
            parts = {"bending_left": 1.0, "bending_right": 1.0, "crease": 1.0, "total": 3.0}
            records.fill(k, PointRow(
                converged=True, message="", energy=parts, baseline={**parts, "total": 4.0},
                reduction=0.25, gamma_min=1.0, gamma_max=2.0, upsilon_min=0.1, iterations=30,
                evaluations=40, solve_seconds=0.03, tau_coeffs=rng.random(size),
                gamma_coeffs=rng.random(size), beta_left=rng.random(plan.grid_points),
                beta_right=rng.random(plan.grid_points)), start="warm", seconds=0.04,
                file=False)
        filled = _peak_mb()
        t0 = time.perf_counter()
        write_summary_csv(root / "summary.csv", plan, records)
        t1 = time.perf_counter()
        csv_peak = _peak_mb()
        write_sweep_h5(root / "sweep.h5", plan, records)
        t2 = time.perf_counter()
        print(json.dumps({"points": plan.size, "start_mb": start, "records_mb": filled - start,
                          "csv_mb": csv_peak - filled, "csv_s": t1 - t0,
                          "h5_mb": _peak_mb() - csv_peak, "h5_s": t2 - t1,
                          "peak_mb": _peak_mb()}), flush=True)


def summaries(args) -> None:
    """:func:`one_summaries_run` for each of ``--sizes``, each in a fresh process."""
    print(f"{'points':>7} {'start MB':>8} {'records +MB':>11} {'csv +MB':>8} {'csv s':>6} "
          f"{'h5 +MB':>7} {'h5 s':>6} {'peak MB':>8}")
    for points in args.sizes:
        cmd = [sys.executable, __file__, "--summaries", "--one", str(points),
               "--degree", str(args.degree), "--nodes", str(args.nodes),
               "--grid-points", str(args.grid_points)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=True)
        r = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"{r['points']:>7} {r['start_mb']:>8.0f} {r['records_mb']:>11.1f} "
              f"{r['csv_mb']:>8.1f} {r['csv_s']:>6.2f} {r['h5_mb']:>7.1f} {r['h5_s']:>6.2f} "
              f"{r['peak_mb']:>8.0f}", flush=True)
    print("+MB: growth of the peak resident size in that step (it never shrinks: a step "
          "that fits under an earlier peak shows 0)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=100, help="about this many points")
    ap.add_argument("--degree", type=int, default=6, help="basis.degree (spec default 6)")
    ap.add_argument("--nodes", type=int, default=64, help="basis.nodes (spec default 64)")
    ap.add_argument("--grid-points", type=int, default=401, help="solver.grid_points")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2], help="job counts to time")
    ap.add_argument("--planning", action="store_true", help="time planning instead")
    ap.add_argument("--scaling", action="store_true",
                    help="time sweeps of --sizes points (2 jobs) instead")
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1_000, 10_000])
    ap.add_argument("--modes", nargs="+", default=["compact"], choices=["compact", "files"],
                    help="--scaling: compact sweeps (rows), full ones (a file per point)")
    ap.add_argument("--summaries", action="store_true",
                    help="the parent's records and summary writes for --sizes points, "
                         "without solving")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one and args.summaries:
        one_summaries_run(args)
    elif args.summaries:
        summaries(args)
    elif args.one:
        one_scaling_run(args)
    elif args.planning:
        planning(args)
    elif args.scaling:
        args.jobs = [2] if args.jobs == [1, 2] else args.jobs
        scaling(args)
    else:
        jobs_table(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
