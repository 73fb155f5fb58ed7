"""Two checkouts of foldopt side by side: energy + gradient and the optimizer, both kernels.

Run from anywhere; ``--before`` and ``--after`` are source trees (a ``git archive`` of a
commit unpacked somewhere, or a checkout)::

    git archive 58f6984 | tar -x -C /tmp/before
    python benchmarks/bench_versions.py --before /tmp/before --after .

On the natural quarter circle (``configs/quarter_circle_natural.yaml`` at degree 6, the
degree of the speed targets, 64 nodes): the energy + gradient at the solution, per call,
and the optimizer's wall time from the spec's start, with ``FOLDOPT_KERNEL=numba`` and
``numpy``. Each measurement is a fresh process importing the checkout's own code (its
folder first on ``sys.path``, started outside any checkout so that no editable install
wins); the four (checkout, kernel) pairs run in turn within each round, so that all see
the same machine (it is shared, and its speed drifts); the table gives medians over the
rounds of each process's median, and the ratios of those.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()


def child(root: Path, degree: int, repeats: int) -> None:
    """Measure in this process the code of ``root`` (prints one JSON line)."""
    sys.path.insert(0, str(root))
    import foldopt
    from foldopt.energy import EnergyModel
    from foldopt.optimize import single_threaded_blas, solve
    from foldopt.pipeline import build_sheet
    from foldopt.spec import load_spec

    assert Path(foldopt.__file__).resolve().is_relative_to(root.resolve()), foldopt.__file__
    spec = load_spec(root / "configs" / "quarter_circle_natural.yaml",
                     [f"basis.degree={degree}"])
    sheet = build_sheet(spec)

    def model():
        return EnergyModel(sheet, degree=degree, nodes=spec.basis.nodes, K=spec.material.K,
                           gamma0=spec.material.gamma0)

    size = degree + 1
    tau, gamma = np.zeros(size), np.zeros(size)
    n = min(size, len(spec.fold.tau))
    tau[:n], gamma[:n] = spec.fold.tau[:n], spec.fold.gamma[:n]

    def run(m):
        return solve(m, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma,
                     margin=spec.solver.margin, maxiter=spec.solver.maxiter,
                     ftol=spec.solver.ftol)

    m = model()
    kernel = getattr(m, "kernel", "numpy")
    sol = run(m)  # also loads (or compiles) the compiled code
    x = (sol.tau_coeffs, sol.gamma_coeffs)
    calls = 200 if kernel == "numba" else 20
    ev, opt = [], []
    with single_threaded_blas():
        for _ in range(repeats):
            t = time.perf_counter()
            for _ in range(calls):
                m.evaluate(*x, gradient=True)
            ev.append((time.perf_counter() - t) / calls)
    for _ in range(repeats):
        fresh = model()
        t = time.perf_counter()
        s = run(fresh)
        opt.append(time.perf_counter() - t)
    print(json.dumps({"kernel": kernel, "eval": float(np.median(ev)),
                      "opt": float(np.median(opt)), "evaluations": s.evaluations,
                      "iterations": s.iterations, "total": s.evaluation.total,
                      "success": bool(s.success)}))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, required=True)
    ap.add_argument("--after", type=Path, required=True)
    ap.add_argument("--degree", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=7, help="per process")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.degree, args.repeats)
        return 0
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    rows: dict[tuple[str, str], list[dict]] = {}
    for r in range(args.rounds):
        for label, root in trees.items():
            for kernel in ("numba", "numpy"):
                env = dict(os.environ, FOLDOPT_KERNEL=kernel)
                done = subprocess.run(
                    [sys.executable, str(HERE), "--before", "-", "--after", "-", "--child",
                     str(root), "--degree", str(args.degree), "--repeats", str(args.repeats)],
                    env=env, cwd="/", capture_output=True, text=True, check=True)
                row = json.loads(done.stdout.strip().splitlines()[-1])
                assert row["kernel"] == kernel, row
                rows.setdefault((label, kernel), []).append(row)
        print(f"  round {r + 1} done", file=sys.stderr, flush=True)
    load = os.getloadavg()[0]
    print(f"natural quarter circle, degree {args.degree}, 64 nodes; medians of {args.rounds} "
          f"rounds x {args.repeats} repeats; load average {load:.1f} at the end")
    head = (f"{'kernel':<7} {'quantity':<34} {'before':>10} {'after':>10} {'after/before':>12}")
    print(head)
    print("-" * len(head))
    for kernel in ("numba", "numpy"):
        b, a = rows[("before", kernel)], rows[("after", kernel)]
        for key, label, scale, unit in (("eval", "energy + gradient at the solution", 1e3,
                                         "ms"), ("opt", "optimizer", 1.0, "s")):
            vb = scale * float(np.median([x[key] for x in b]))
            va = scale * float(np.median([x[key] for x in a]))
            print(f"{kernel:<7} {label + f' ({unit})':<34} {vb:>10.4g} {va:>10.4g} "
                  f"{va / vb:>12.2f}")
        print(f"{kernel:<7} {'evaluations / iterations':<34} "
              f"{b[-1]['evaluations']:>5}/{b[-1]['iterations']:<4} "
              f"{a[-1]['evaluations']:>5}/{a[-1]['iterations']:<4}")
        rel = abs(a[-1]["total"] - b[-1]["total"]) / abs(b[-1]["total"])
        print(f"{kernel:<7} {'total energy, relative difference':<34} {rel:>21.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
