"""Where one compiled energy + gradient evaluation spends its time, stage by stage.

Run from the repository root (numba installed: ``pip install -e '.[fast]'``)::

    python benchmarks/bench_stages.py                 # degrees 4 and 16, about 30 s
    python benchmarks/bench_stages.py --degrees 6 --calls 5000

On the natural quarter circle (``configs/quarter_circle_natural.yaml``) at its solution,
:class:`foldopt.kernel_numba.FusedEnergy`'s one call (``_fused``) and each of its stages
called alone with the same inputs: the local inputs at the base points, the corner
breakpoints, the panels (the points of the split quadrature), the local inputs there,
the fields [eqs. 3, 7, 13], the exits [eqs. 15-18], and the sums (ruling length and
density [eqs. 19, 23], the crease energy [eq. 20], the gradient and the Jacobian of
``Upsilon``), with and without derivatives. Medians over repeats of ``--calls`` calls
each, in microseconds a call; the stages' sum is about the whole (the whole call also
allocates its outputs once).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_kernel import SPEC, models, run_solve  # noqa: E402

from foldopt import kernel_numba as kn  # noqa: E402
from foldopt.spec import load_spec  # noqa: E402


def median_us(call, calls: int, repeats: int) -> float:
    call()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            call()
        times.append((time.perf_counter() - t) / calls)
    return 1e6 * float(np.median(times))


def stages(degree: int, calls: int, repeats: int) -> tuple[list[tuple[str, float, float]], int]:
    """(stage, us with derivatives, us without) rows, and the number of points."""
    spec = load_spec(SPEC)
    model = models(spec, degree)["numba"]
    sol = run_solve(spec, model, model.basis.size)
    tau, gamma = sol.tau_coeffs, sol.gamma_coeffs
    static = model._fused._static
    (D1, D2, base_side, base_data, base_vander, ends, nodes, ext_index, ext_s, cos_theta,
     sin_theta, corner_rel, h_floor, ext_kappa_g, smooth, corner_points, inflections, rule_x,
     rule_w, weights, K, gamma0, crease_energy, V_nodes, blocks, coef, t0, inv_h, cells,
     edge_cols, pcols, prows, geo, ends_xy, span, widths, scan, kind, p0, p1) = static
    size = tau.size
    local = np.empty((size, 5))
    for c in range(size):
        local[c] = [tau[c], D1[c] @ tau, gamma[c], D1[c] @ gamma, D2[c] @ gamma]
    values_base = kn._local_values(base_vander, local, 0)
    roots, counts, _, _ = kn._corners(
        values_base, base_data, local, ext_index, ext_s, cos_theta, sin_theta, corner_rel,
        h_floor, ext_kappa_g, smooth, corner_points, coef, t0, inv_h, cells, pcols, geo, kind,
        p0, p1, size)
    side, data, vander = kn._panels(roots, counts, inflections, base_side, base_data,
                                    base_vander, ends, nodes, rule_x, rule_w, coef, t0, inv_h,
                                    cells, pcols, prows, geo, kind, p0, p1, size)
    values = kn._local_values(vander, local, 0)
    n = side.size

    def time_of(fn) -> float:
        return median_us(fn, calls, repeats)

    def both(make) -> tuple[float, float]:
        return time_of(make(True)), time_of(make(False))

    def fields(d):
        out = np.empty((kn.N_OUT, n))
        return lambda: kn._fields(side, data, values, d, out)

    def exits(d):
        out = np.empty((kn.N_OUT, n))
        ex, ey = kn._fields(side, data, values, d, out)
        through, fallback = np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.bool_)
        return lambda: kn._exits(side, data, ex, ey, coef, t0, inv_h, cells, edge_cols, geo,
                                 ends_xy, span, widths, scan, out, through, fallback)

    def sums(d):
        out = np.empty((kn.N_OUT, n))
        ex, ey = kn._fields(side, data, values, d, out)
        kn._exits(side, data, ex, ey, coef, t0, inv_h, cells, edge_cols, geo, ends_xy, span,
                  widths, scan, out, np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.bool_))
        bending, grad, jac = np.zeros(2), np.zeros(2 * size), np.zeros((2 * nodes, 2 * size))
        return lambda: kn._sums(side, data, values, d, out, nodes, size, weights, K, gamma0,
                                crease_energy, D1, D2, vander, V_nodes, blocks, bending, grad,
                                jac)

    once = (time_of(lambda: kn._local_values(base_vander, local, 0)),) * 2
    corners = (time_of(lambda: kn._corners(
        values_base, base_data, local, ext_index, ext_s, cos_theta, sin_theta, corner_rel,
        h_floor, ext_kappa_g, smooth, corner_points, coef, t0, inv_h, cells, pcols, geo, kind,
        p0, p1, size)),) * 2
    panels = (time_of(lambda: kn._panels(
        roots, counts, inflections, base_side, base_data, base_vander, ends, nodes, rule_x,
        rule_w, coef, t0, inv_h, cells, pcols, prows, geo, kind, p0, p1, size)),) * 2
    at_points = (time_of(lambda: kn._local_values(vander, local, 0)),) * 2
    rows = [("local inputs at the base points", *once), ("corner breakpoints", *corners),
            ("panels (the quadrature's points)", *panels), ("local inputs there", *at_points),
            ("fields", *both(fields)), ("exits", *both(exits)), ("sums", *both(sums))]
    total = both(lambda d: lambda: kn._fused(tau, gamma, d, *static))
    rows.append(("stages summed", sum(r[1] for r in rows), sum(r[2] for r in rows)))
    rows.append(("the whole call (_fused)", *total))
    return rows, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--degrees", type=int, nargs="+", default=[4, 16])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    import numba

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{load:.1f}; Python {platform.python_version()}, numpy {np.__version__}, numba "
          f"{numba.__version__}")
    for degree in args.degrees:
        rows, n = stages(degree, args.calls, args.repeats)
        print(f"\ndegree {degree}, {n} points (both sides' nodes, ends and panels)")
        print("| stage | with derivatives (us) | without (us) |\n|---|---:|---:|")
        for name, with_d, without in rows:
            print(f"| {name} | {with_d:.1f} | {without:.1f} |")


if __name__ == "__main__":
    main()
