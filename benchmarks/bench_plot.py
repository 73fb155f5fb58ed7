"""Benchmark: ``foldopt plot`` of one result and overlays of two and three, as a table.

    python benchmarks/bench_plot.py              # 3 repeats, quarter circle at K = 10, 50, 100
    python benchmarks/bench_plot.py --repeats 5

Each row is the wall time of the whole command (a fresh process: imports,
reading, drawing, writing PNGs at the default 150 dpi), median of the
repeats, run one after the other in the same session so the rows compare.
``--each`` rows draw every run's own figures too (what overlays drew before
they drew only the comparisons). ``--jobs 1`` draws every figure in one process;
the other rows draw them side by side on every core (the default).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "configs" / "quarter_circle_natural.yaml"


def foldopt(*args: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "foldopt", *args], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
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
        rows = []
        for label, inputs, extra in cases:
            times = [foldopt("plot", *inputs, "--out", str(runs / "figures"), *extra)
                     for _ in range(args.repeats)]
            rows.append((label, statistics.median(times), min(times), max(times)))
    print("| plot | median s | min s | max s |")
    print("|---|---:|---:|---:|")
    for label, med, lo, hi in rows:
        print(f"| {label} | {med:.2f} | {lo:.2f} | {hi:.2f} |")


if __name__ == "__main__":
    main()
