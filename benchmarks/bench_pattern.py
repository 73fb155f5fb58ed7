"""Benchmark: ``foldopt solve`` of patterns of several creases, as a table.

    python benchmarks/bench_pattern.py                  # hat of 2, 3, 4 circles; pleat
    python benchmarks/bench_pattern.py --repeats 3
    python benchmarks/bench_pattern.py --against ../other-checkout   # before / after
    python benchmarks/bench_pattern.py --only "hat, 2 circles"      # the rows named so

Each row is one ``foldopt solve`` process of a shipped config (start to written file):
its wall and CPU time, and the optimizer's own seconds as the result file records them
(``/optimizer`` ``seconds``: every solve of the continuation, without the start-up,
the result on the output grid and the writing). ``--against CHECKOUT`` runs the same
commands with that checkout's foldopt (``PYTHONPATH``), the two taking turns within
each repeat, and prints both with their ratios and the largest relative difference of
their total energies: a before / after measured side by side, which shows whether the
results moved too. About 4 minutes with one repeat and ``--against`` on this 2-core
machine (the 4-circle hat is 60 s of it before the speed-up).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_plot import arguments, foldopt, machine  # the options, one process, the header

ROOT = Path(__file__).resolve().parents[1]
CASES = [("hat, 2 circles", "bauhaus_hat.yaml", ["--set", "creases.count=2"]),
         ("hat, 3 circles", "bauhaus_hat.yaml", ["--set", "creases.count=3"]),
         ("hat, 4 circles", "bauhaus_hat.yaml", []),
         ("curved pleat", "curved_pleat.yaml", [])]


def solve(config: str, extra: list[str], out: Path, checkout: Path) -> dict[str, float]:
    wall, cpu = foldopt("solve", str(ROOT / "configs" / config), *extra, "-o", str(out),
                        "-q", checkout=checkout)
    with h5py.File(out, "r") as f:
        return {"wall": wall, "cpu": cpu, "optimizer": float(f["optimizer"].attrs["seconds"]),
                "energy": float(f["energy"].attrs["total"])}


def main() -> None:
    args, checkouts = arguments(__doc__.splitlines()[0], repeats=1)
    cases = [c for c in CASES if not args.only or c[0] in args.only]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, config, extra in cases:
            runs: dict[str, list[dict[str, float]]] = {name: [] for name, _ in checkouts}
            for k in range(args.repeats):
                for name, checkout in (checkouts if k % 2 == 0 else checkouts[::-1]):
                    runs[name].append(solve(config, extra, Path(tmp) / f"{name}.h5", checkout))
            rows.append((label, {name: {key: statistics.median(r[key] for r in rs)
                                        for key in rs[0]} | {"energies": [r["energy"]
                                                                          for r in rs]}
                                 for name, rs in runs.items()}))
    print(machine(args.repeats))
    if args.against is None:
        print("| solve | wall s | CPU s | optimizer s | energy |")
        print("|---|---:|---:|---:|---:|")
        for label, t in rows:
            a = t["this"]
            print(f"| {label} | {a['wall']:.2f} | {a['cpu']:.2f} | {a['optimizer']:.2f} | "
                  f"{a['energy']:.10g} |")
        return
    print(f"before: {args.against.resolve()}; after: {ROOT}")
    print("| solve | before s | after s | ratio | before CPU s | after CPU s | before "
          "optimizer s | after optimizer s | ratio | energy | energies differ by |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, t in rows:
        b, a = t["other"], t["this"]
        energies = b["energies"] + a["energies"]
        spread = (max(energies) - min(energies)) / abs(b["energy"])
        print(f"| {label} | {b['wall']:.1f} | {a['wall']:.1f} | {b['wall'] / a['wall']:.2f} | "
              f"{b['cpu']:.1f} | {a['cpu']:.1f} | {b['optimizer']:.1f} | "
              f"{a['optimizer']:.1f} | {b['optimizer'] / a['optimizer']:.2f} | "
              f"{b['energy']:.6f} | {spread:.1e} |")


if __name__ == "__main__":
    main()
