"""Why the outer circles of the Bauhaus hat ripple: the propagated fits compared at one point.

Every variant is evaluated at the same crease-0 coefficients: those of the 4-circle hat
solved by the plain least-squares fit (``configs/bauhaus_hat.yaml``, degree 6, 64 nodes,
E = 29.9834; ``tests/test_multi_crease_smoothing.py`` holds them). No solve: one
evaluation of the pattern's energy per row (about a second each).

Columns: the total energy and each crease's (its crease energy and the strip after it),
the ripple of crease 3 (the rms over the loop of its torsion's and its fold angle's
harmonics 16 and above), the rms residual of crease 3's fold-angle fit at the points
where strip 2's rulings arrive, and the smallest upsilon at the exits (the edge of
regression: it must stay > 0). Also printed: how unevenly the rulings arrive (largest
over smallest spacing of the arrival points on each crease).

Run:  python benchmarks/propagation_ripple.py
"""

from __future__ import annotations

import sys
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np

from foldopt import pattern_energy, strips
from foldopt.pattern_energy import PatternModel
from foldopt.pipeline import build_pattern, build_sheet
from foldopt.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_multi_crease_smoothing import GAMMA, TAU  # noqa: E402


def _ripple(c: np.ndarray, lowest: int = 16) -> float:
    return float(np.sqrt(np.sum(np.asarray(c)[2 * lowest - 1:] ** 2) / 2))


def _spacing_weights(propagate):
    """The plain fit weighted by the arrival points' spacing along the next crease
    (values only: the weights' own derivatives are left out, so no gradient)."""
    def wrapped(arr, basis, blocks, penalty=None):
        length = basis.s1 - basis.s0
        order = np.argsort(arr.u)
        u = arr.u[order]
        gaps = np.diff(np.concatenate([u, [u[0] + length]]))
        w = np.empty_like(u)
        w[order] = 0.5 * (gaps + np.roll(gaps, 1))
        return propagate(type(arr)(**{**arr.__dict__, "weight": w}), basis, blocks, None)
    return wrapped


def _degree(d: int):
    return lambda degree, nodes, closed: d


VARIANTS = [
    ("plain fit, degree 24 (4x, as before)", {"SMOOTHING_CUTOFF": None}),
    ("plain fit, degree 12 (2x)", {"SMOOTHING_CUTOFF": None, "propagated_degree": _degree(12)}),
    ("plain fit, degree 18 (3x)", {"SMOOTHING_CUTOFF": None, "propagated_degree": _degree(18)}),
    ("plain fit, 8 rulings per node", {"SMOOTHING_CUTOFF": None, "FIT_DENSITY": 8}),
    ("plain fit, degree 31, 8 per node", {"SMOOTHING_CUTOFF": None, "FIT_DENSITY": 8,
                                          "propagated_degree": _degree(31)}),
    ("plain fit, weights by arrival spacing", {"SMOOTHING_CUTOFF": None,
                                               "propagate": "spacing"}),
    ("penalty, halving harmonic 12", {"SMOOTHING_CUTOFF": 0.5}),
    ("penalty, halving harmonic 16 (code)", {"SMOOTHING_CUTOFF": 2.0 / 3.0}),
    ("penalty, halving harmonic 20", {"SMOOTHING_CUTOFF": 5.0 / 6.0}),
]


def main() -> None:
    spec = load_spec(ROOT / "configs" / "bauhaus_hat.yaml")
    pattern = build_pattern(spec, build_sheet(spec))
    print("| variant | E total | E per crease | ripple tau_3 | ripple gamma_3 | fit residual "
          "gamma_3 | min upsilon |")
    print("|---|---|---|---|---|---|---|")
    spread = None
    for name, patches in VARIANTS:
        with ExitStack() as stack:
            for key, value in patches.items():
                if value == "spacing":
                    value = _spacing_weights(strips.propagate)
                stack.enter_context(mock.patch.object(pattern_energy, key, value))
            model = PatternModel(pattern, degree=spec.basis.degree, nodes=spec.basis.nodes)
            with np.errstate(all="ignore"):
                ev = model.evaluate(TAU, GAMMA)
        last = ev.propagated[-1]
        a = last.arrivals
        fit = model.models[-1].basis.vander(a.u) @ last.gamma
        per = " / ".join(f"{e.total:.4f}" for e in ev.evaluations)
        print(f"| {name} | {ev.total:.4f} | {per} | {_ripple(last.tau):.4f} | "
              f"{_ripple(last.gamma):.5f} | {np.sqrt(np.mean((a.gamma - fit) ** 2)):.1e} | "
              f"{ev.min_upsilon:.3f} |")
        if spread is None:
            spread = []
            for k, p in enumerate(ev.propagated, start=1):
                u = np.sort(p.arrivals.u)
                gaps = np.diff(np.concatenate([u, [u[0] + pattern.creases[k].length]]))
                spread.append(f"crease {k}: {gaps.max() / gaps.min():.1f}")
    print("\nlargest / smallest spacing of the arrival points: " + ", ".join(spread))


if __name__ == "__main__":
    main()
