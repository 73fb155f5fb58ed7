"""The Bauhaus hat of 2 to 8 circles, each grown one circle at a time where its start is
infeasible: outcome, energy, wall time, how it was reached, and two checks of the fold
that do not use the optimizer (rulings crossing on the output grid, and how closely
each circle's 3-D curve closes). The experiments of ``docs/dev/propagation.md``; the
tables of ``docs/multi-crease.md`` come from ``docs/multi_crease_study.py``.

    python docs/hat_series.py                  # degree 6, 32 nodes: about 8 minutes
    python docs/hat_series.py --nodes 64       # the shipped nodes: about 7 minutes
    python docs/hat_series.py --nodes 64 --propagated-max 15 --circles 3 5 6 7 8
                                               # the outer circles' series cut at degree 15
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from foldopt import pattern_energy
from foldopt.pipeline import run
from foldopt.result import crease_rows, crossed_rulings
from foldopt.spec import load_spec

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "bauhaus_hat.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=32)
    ap.add_argument("--degree", type=int, default=6)
    ap.add_argument("--most", type=int, default=8, help="the most circles")
    ap.add_argument("--circles", type=int, nargs="+", default=None,
                    help="these circle counts instead of 2 to --most")
    ap.add_argument("--propagated-max", type=int, default=None,
                    help="the largest degree of the propagated circles' series "
                         "(foldopt.pattern_energy.PROPAGATED_DEGREE_MAX; default: no limit "
                         "but the fit points', 4 x the degree)")
    args = ap.parse_args()
    pattern_energy.PROPAGATED_DEGREE_MAX = args.propagated_max
    print("| circles | outcome | E total | wall s | reached | crossings | largest seam gap "
          "(circle) | mean fold angle, circle by circle |")
    print("|---|---|---|---|---|---|---|---|")
    for count in args.circles or range(2, args.most + 1):
        spec = load_spec(CONFIG, [f"creases.count={count}", f"basis.degree={args.degree}",
                                  f"basis.nodes={args.nodes}", "solver.time_limit=1800"])
        t0 = time.perf_counter()
        r = run(spec)
        wall = time.perf_counter() - t0
        how = ("grown" if "one at a time" in r.optimizer.message else
               "widened" if "widening" in r.optimizer.message else "at once")
        gaps = [d["seam_gap"] for d in crease_rows(r)]  # per circle, as foldopt info
        worst = int(np.argmax(gaps))
        means = ", ".join(f"{np.mean(np.abs(c.solution.fields.gamma)):.3f}" for c in r.creases)
        print(f"| {count} | {r.status} | {r.energy.total:.4f} | {wall:.0f} | {how} | "
              f"{len(crossed_rulings(r))} | {gaps[worst]:.1e} ({worst}) | {means} |", flush=True)


if __name__ == "__main__":
    main()
