"""Benchmark: the folded crease in 3-D, the Magnus method against scipy's DOP853.

    python benchmarks/bench_fold.py               # 7 repeats
    python benchmarks/bench_fold.py --repeats 3

Two tables (numbers quoted in docs/dev/performance.md, "The folded crease by the
Magnus method"):

1. Each case's folded crease on its output grid by :func:`foldopt.surface.fold_crease`
   (Magnus, ``MAX_TURN``) and by :func:`foldopt.surface.fold_crease_ode` at its former
   default ``rtol = 1e-11``: median wall time of each, measured in turn, and each
   one's largest error (position over the crease's length, and frame) against DOP853
   at ``rtol = 1e-13``. The cases: varying analytic fields on ``[0, 2 pi]`` (241
   points), the natural quarter circle's solution (degree 6; 401 points) and the
   4-circle Bauhaus hat's innermost crease (``configs/bauhaus_hat.yaml``; 401 points).
2. The order of convergence on the analytic case: the error against ``max_turn``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from foldopt.basis import basis_from_attrs
from foldopt.pipeline import build_sheet, run
from foldopt.spec import load_spec
from foldopt.surface import MAX_TURN, fold_crease, fold_crease_ode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_plot import ROOT, machine


def _analytic():
    s = np.linspace(0.0, 2 * np.pi, 241)
    return ("analytic fields, 241 points", s, lambda x: 1.0 + 0.5 * np.cos(x),
            lambda x: 0.7 * np.sin(2.0 * x), lambda x: 1.0 + 0.3 * np.asarray(x))


def _solved(label: str, spec_file: str, *overrides: str):
    """The solved fold's crease 0: its grid and its fields as callables."""
    spec = load_spec(ROOT / "configs" / spec_file, overrides=overrides)
    result = run(spec)
    basis = basis_from_attrs(result.basis)
    crease = build_sheet(spec).crease
    sol = result.solution
    return (label, sol.fields.s, crease.curvature,
            lambda x: basis.evaluate(sol.tau_coeffs, x),
            lambda x: basis.evaluate(sol.gamma_coeffs, x))


def _seconds(fold, s, fields) -> float:
    start = time.perf_counter()
    fold(s, *fields)
    return time.perf_counter() - start


def _errors(a, b, length: float) -> tuple[float, float]:
    return float(np.abs(a[0] - b[0]).max() / length), float(np.abs(a[1] - b[1]).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    cases = [_analytic(),
             _solved("natural quarter circle, degree 6", "quarter_circle_natural.yaml",
                     "basis.degree=6"),
             _solved("Bauhaus hat, crease 0", "bauhaus_hat.yaml")]
    print(machine(repeats))
    print(f"{'case':34} {'DOP853 ms':>10} {'Magnus ms':>10} {'ratio':>6} "
          f"{'DOP853 err x, frame':>22} {'Magnus err x, frame':>22}")
    for label, s, *fields in cases:
        length = float(abs(s[-1] - s[0]))
        reference = fold_crease_ode(s, *fields, rtol=1e-13)
        ode = fold_crease_ode(s, *fields)
        magnus = fold_crease(s, *fields)
        ode_times, magnus_times = [], []
        for _ in range(repeats):  # in turn, so that both see the same machine
            ode_times.append(_seconds(fold_crease_ode, s, fields))
            magnus_times.append(_seconds(fold_crease, s, fields))
        t_ode, t_magnus = statistics.median(ode_times), statistics.median(magnus_times)
        e_ode, e_magnus = _errors(ode, reference, length), _errors(magnus, reference, length)
        print(f"{label:34} {1e3 * t_ode:10.1f} {1e3 * t_magnus:10.2f} {t_ode / t_magnus:6.0f} "
              f"{e_ode[0]:10.1e}, {e_ode[1]:9.1e} {e_magnus[0]:10.1e}, {e_magnus[1]:9.1e}")
    print(f"(Magnus at MAX_TURN = {MAX_TURN}; errors against DOP853 at rtol = 1e-13)")
    print()
    label, s, *fields = cases[0]
    reference = fold_crease_ode(s, *fields, rtol=1e-13)
    print(f"order of convergence, {label}")
    print(f"{'max_turn':>9} {'error x':>10} {'error frame':>12} {'ratio':>6}")
    previous = None
    for max_turn in (0.08, 0.04, 0.02, 0.01, 0.005):
        x_err, f_err = _errors(fold_crease(s, *fields, max_turn=max_turn), reference, 2 * np.pi)
        err = max(x_err, f_err)
        ratio = "" if previous is None else f"{previous / err:6.1f}"
        print(f"{max_turn:9.3f} {x_err:10.1e} {f_err:12.1e} {ratio:>6}")
        previous = err


if __name__ == "__main__":
    main()
