"""Stored fields at an inflection of the crease are their limits, not round-off.

Where an output grid point lands on ``kappa_g = 0`` (the middle of the paper's
Fig. 11 atan crease; ``cos s`` at ``3 pi / 2``), ``cot beta = tau_side /
kappa_n`` is 0/0. Two independent checks of what the result file stores there:
``beta`` against its L'Hopital limit ``arccot(tau_side' / kappa_n')`` from the
solution's own series, and every field against the cubic through its four
grid neighbours (all computed away from the inflection).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from foldopt.basis import basis_from_attrs
from foldopt.pipeline import run
from foldopt.spec import load_spec

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FIELDS = ("beta", "inv_v0", "v_exit", "kappa_p", "ruling_energy", "upsilon_exit")


@pytest.fixture(scope="module", params=["paper/sec43_fig11_atan_variable_width.yaml",
                                        "cosine_crease.yaml"])
def solved(request):
    return run(load_spec(CONFIGS / request.param, ["basis.degree=6"]))


def _grid_inflection(result) -> int:
    s = result.solution.fields.s
    k = result.solution.fields.kappa_g
    i = int(np.argmin(np.abs(k)))
    assert abs(k[i]) < 1e-12 and 2 <= i < s.size - 2, "the grid has no point on the inflection"
    return i


def test_beta_at_an_inflection_is_the_limit_of_the_ratio_of_derivatives(solved):
    i = _grid_inflection(solved)
    f = solved.solution.fields
    basis = basis_from_attrs(solved.basis)
    x = f.s[i:i + 1]
    gamma = basis.evaluate(solved.solution.gamma_coeffs, x)
    tau_p = basis.evaluate(solved.solution.tau_coeffs, x, derivative=1)
    gamma_pp = basis.evaluate(solved.solution.gamma_coeffs, x, derivative=2)
    # kappa_g' at the inflection by a central difference of the stored kappa_g
    ds = f.s[i + 1] - f.s[i - 1]
    kappa_g_p = (f.kappa_g[i + 1] - f.kappa_g[i - 1]) / ds
    kn_p = kappa_g_p * np.tan(gamma / 2)  # kappa_n' where kappa_g = gamma' = 0
    for name in ("left", "right"):
        side = solved.solution.side(name)
        ts_p = tau_p + 0.5 * side.sigma * gamma_pp
        expected = np.arctan2(np.abs(kn_p), np.sign(kn_p) * ts_p)[0]
        # the central difference of kappa_g is O(ds^2) off: ~1e-4 here
        assert side.beta[i] == pytest.approx(expected, abs=2e-3), name


@pytest.mark.parametrize("field", FIELDS)
def test_fields_at_an_inflection_continue_their_neighbours(solved, field):
    i = _grid_inflection(solved)
    for name in ("left", "right"):
        y = getattr(solved.solution.side(name), field)
        assert np.isfinite(y[i]), (name, field)
        # the cubic through i-2, i-1, i+1, i+2 at i: (-1, 4, 4, -1) / 6
        expected = (-y[i - 2] + 4 * y[i - 1] + 4 * y[i + 1] - y[i + 2]) / 6
        scale = np.abs(y[i - 2:i + 3]).max() + 1e-3
        assert abs(y[i] - expected) <= 1e-3 * scale, (name, field, y[i], expected)


def test_no_crossing_is_reported_at_an_inflection(solved):
    """The ruling of a grid point on an inflection is a 0/0 limit (its upsilon huge, its
    direction a guess): the check of rulings that cross (foldopt solve's warning) leaves
    it out instead of reporting it crossing its neighbours."""
    from foldopt.result import crossed_rulings

    _grid_inflection(solved)  # there is such a point
    assert crossed_rulings(solved) == []
