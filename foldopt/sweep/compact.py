"""One point's summary row without its full result (``foldopt sweep --compact``).

:func:`foldopt.pipeline.run` is :func:`~foldopt.pipeline.solve_spec` (every
degree of ``basis.degree: auto``, the continuation of closed creases and
patterns, the time limit) followed by :func:`~foldopt.pipeline.result_of`,
which evaluates the solution *and* the planar-uniform baseline on the output
grid, each with its exits, its folded 3-D crease (a Magnus integration,
:func:`foldopt.surface.fold_crease`) and its rulings. A compact sweep keeps one row per point:
the energies, the baseline's energy, the outcome, the fold angle and torsion
numbers of the shape, the ruling angles on the output grid and the
coefficients. For one crease (open or closed) this module computes just that
after the same ``solve_spec``: the baseline's energy by one evaluation, the
output-grid fields through ``EnergyModel.rulings_at`` as ``configuration``
gets them, so its numbers are the full result's to the bit
(``tests/test_sweep.py::test_compact_row_is_the_full_results_row``). Several
creases (a :class:`~foldopt.pattern_energy.PatternModel`) go through
``result_of``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from foldopt.pattern_energy import PatternModel
from foldopt.pipeline import planar_uniform, result_of, solve_spec
from foldopt.result import Energy, fold_shape
from foldopt.spec import Spec
from foldopt.sweep.records import SHAPE_NUMBERS, PointRow, degree_numbers, reduction


def solve_row(spec: Spec, warm: Mapping[str, Sequence[float]] | None = None) -> PointRow:
    """Solve ``spec`` (from ``warm`` if given) and return its summary row.

    Raises
    ------
    SheetError, InfeasibleStartError
        As :func:`foldopt.pipeline.run`.
    """
    solved = solve_spec(spec, warm=warm)
    model, sol = solved.model, solved.solution
    if isinstance(model, PatternModel):
        return PointRow.from_result(result_of(spec, solved))
    base = model.evaluate(*planar_uniform(spec, model.basis.size))
    crease = model.sheet.crease
    s = np.linspace(crease.s0, crease.s1, spec.solver.grid_points)
    per_side = model.rulings_at(s, sol.tau_coeffs, sol.gamma_coeffs)
    ev = sol.evaluation
    energy = Energy(ev.bending["left"], ev.bending["right"], ev.crease_energy).as_dict()
    baseline = Energy(base.bending["left"], base.bending["right"], base.crease_energy).as_dict()
    cf = per_side[0].crease
    shape = fold_shape(s, cf.gamma, cf.tau)
    return PointRow(
        converged=bool(sol.success), message="" if sol.success else sol.message,
        energy=energy, baseline=baseline, reduction=reduction(energy, baseline),
        gamma_min=shape["gamma_min"], gamma_max=shape["gamma_max"],
        upsilon_min=float(ev.min_upsilon), iterations=int(sol.iterations),
        evaluations=int(sol.evaluations), solve_seconds=float(sol.seconds),
        tau_coeffs=np.asarray(sol.tau_coeffs, dtype=float),
        gamma_coeffs=np.asarray(sol.gamma_coeffs, dtype=float),
        beta_left=np.asarray(per_side[0].side.beta, dtype=float),
        beta_right=np.asarray(per_side[1].side.beta, dtype=float),
        **{name: shape[name] for name in SHAPE_NUMBERS},
        **degree_numbers(model.basis.degree, solved.study),
        energy_scale=(math.nan if spec.units is None
                      else float(spec.units.system.energy_scale)),
    )
