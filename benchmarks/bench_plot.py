"""Benchmark: ``foldopt plot`` of one result and overlays of two and three, as a table.

    python benchmarks/bench_plot.py              # 3 repeats, quarter circle at K = 10, 50, 100
    python benchmarks/bench_plot.py --repeats 5
    python benchmarks/bench_plot.py --against ../other-checkout   # before / after columns
    python benchmarks/bench_plot.py --only "1 result"             # the rows named so

Each row is the wall time of the whole command (a fresh process: imports,
reading, drawing, writing PNGs at the default 150 dpi), median of the
repeats, run one after the other in the same session so the rows compare;
``CPU s`` is the process's and its workers' CPU time (user + system), which
the other jobs on a shared machine disturb less than the wall time.
``--each`` rows draw every run's own figures too (what overlays drew before
they drew only the comparisons). ``--jobs 1`` draws every figure in one process;
the other rows draw them side by side on every core (the default).

``--against CHECKOUT`` times the same commands with that checkout's foldopt too
(``PYTHONPATH`` pointing at it), the two taking turns within each repeat, and
prints both with their ratio: a before / after measured side by side.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "configs" / "quarter_circle_natural.yaml"


def foldopt(*args: str, checkout: Path = ROOT) -> tuple[float, float]:
    """Wall and CPU seconds (this child and its workers) of ``python -m foldopt ARGS``."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    if checkout != ROOT:  # read the other checkout, write nothing into it
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    before = os.times()
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "foldopt", *args], check=True, capture_output=True,
                   env=env, cwd=checkout)
    wall = time.perf_counter() - start
    after = os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system
                                                           - before.children_system)
    return wall, cpu


def machine(repeats: int) -> str:
    """The table's first line: the machine, its load at the end, Python, the repeats."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
            f"{load:.1f} at the end; Python {platform.python_version()}; "
            f"{repeats} repeats, medians")


def arguments(description: str, repeats: int) -> tuple[argparse.Namespace, list[tuple[str, Path]]]:
    """``--repeats``, ``--against CHECKOUT`` and ``--only LABEL``, parsed; and the
    checkouts to time: this one, and the other one if asked (``("other", path)``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeats", type=int, default=repeats)
    parser.add_argument("--against", type=Path, help="another checkout: before / after")
    parser.add_argument("--only", action="append", help="only the rows with this label")
    args = parser.parse_args()
    return args, [("this", ROOT)] + ([("other", args.against.resolve())] if args.against
                                     else [])


def main() -> None:
    args, checkouts = arguments(__doc__.splitlines()[0], repeats=3)
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp)
        files = []
        for K in (10, 50, 100):
            path = runs / f"K{K}.h5"
            foldopt("solve", str(SPEC), "--set", f"material.K={K}", "-o", str(path), "-q")
            files.append(str(path))
        cases = [("1 result, --jobs 1", files[:1], ["--jobs", "1"]),
                 ("1 result", files[:1], []), ("2 results (overlays)", files[:2], []),
                 ("3 results (overlays)", files, []),
                 ("2 results --each", files[:2], ["--each"]),
                 ("3 results --each", files, ["--each"])]
        if args.only:
            cases = [c for c in cases if c[0] in args.only]
        rows = []
        for label, inputs, extra in cases:
            times: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in checkouts}
            for k in range(args.repeats):
                turn = checkouts if k % 2 == 0 else checkouts[::-1]
                for name, checkout in turn:
                    times[name].append(foldopt("plot", *inputs, "--out",
                                               str(runs / f"figures-{name}"), *extra,
                                               checkout=checkout))
            rows.append((label, {name: (statistics.median(w for w, _ in t),
                                        statistics.median(c for _, c in t),
                                        min(w for w, _ in t), max(w for w, _ in t))
                                 for name, t in times.items()}))
    print(machine(args.repeats))
    if args.against is None:
        print("| plot | median s | min s | max s | CPU s |")
        print("|---|---:|---:|---:|---:|")
        for label, t in rows:
            med, cpu, lo, hi = t["this"]
            print(f"| {label} | {med:.2f} | {lo:.2f} | {hi:.2f} | {cpu:.2f} |")
        return
    print(f"before: {args.against.resolve()}; after: {ROOT}")
    print("| plot | before s | after s | ratio | before CPU s | after CPU s | CPU ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, t in rows:
        b, a = t["other"], t["this"]
        print(f"| {label} | {b[0]:.2f} | {a[0]:.2f} | {b[0] / a[0]:.2f} | {b[1]:.2f} | "
              f"{a[1]:.2f} | {b[1] / a[1]:.2f} |")


if __name__ == "__main__":
    main()
