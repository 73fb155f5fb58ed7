"""The smoothness penalty of the propagated closed creases' fits (pattern_energy.smoothing_penalty).

The fixed case is the converged 4-circle Bauhaus hat of ``docs/multi-crease.md``
(``configs/bauhaus_hat.yaml`` as shipped, degree 6, 64 nodes): crease 0's coefficients
below are that solve's (``foldopt solve configs/bauhaus_hat.yaml --set
solver.time_limit=2400``, solved by the plain least-squares fit; E = 29.9834). Its
outermost crease's propagated fields ripple with the plain fit (the dotted crease of
``docs/multi-crease/hat_4_fields.png``); the measured numbers are in the tests' docstrings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from foldopt import pattern_energy
from foldopt.pattern_energy import PatternModel
from foldopt.pipeline import build_pattern, build_sheet
from foldopt.spec import load_spec

HAT = Path(__file__).resolve().parents[1] / "configs" / "bauhaus_hat.yaml"
TAU = [-4.051252662260037e-08, 1.542657310907474e-08, 1.2291551660766259e-08,
       1.5132862364770148, -2.8458838201374635e-23, 2.2256141361180754e-08,
       2.730425225700745e-09, 3.6638234513089355e-07, -0.19037255476790554,
       1.5821518405682466e-07, 1.186465670688801e-07, 0.08111080145148704,
       1.3168389113455076e-07]
GAMMA = [1.265549849568457, 5.458045211378535e-08, -4.814533147406403e-08,
         4.001584532415081e-07, -0.2764752284201764, 2.187005967013371e-07,
         1.6779401601738205e-07, -0.02397954097468848, 1.8513697960203746e-07,
         1.2668647920542942e-08, -1.723639771411794e-08, 1.3894669567284064e-08,
         0.013614984479033166]


def _hat(count: int):
    spec = load_spec(HAT, [f"creases.count={count}"])
    return build_pattern(spec, build_sheet(spec)), spec


def _model(pattern, spec, monkeypatch, cutoff) -> PatternModel:
    monkeypatch.setattr(pattern_energy, "SMOOTHING_CUTOFF", cutoff)
    return PatternModel(pattern, degree=spec.basis.degree, nodes=spec.basis.nodes)


def _ripple(coeffs: np.ndarray, lowest: int = 16) -> float:
    """The rms over the loop of a Fourier series' harmonics ``lowest`` and above."""
    return float(np.sqrt(np.sum(np.asarray(coeffs)[2 * lowest - 1:] ** 2) / 2))


@pytest.fixture(scope="module")
def hat4():
    return _hat(4)


def test_the_outermost_circle_of_the_4_circle_hat_does_not_ripple(hat4, monkeypatch):
    """Crease 3's torsion: harmonics 16-24 with an rms of 0.081 by the plain fit (0.0027
    on crease 2: amplified ~30 times by one strip), 0.0116 with the penalty; its fold
    angle's 0.0097 and 0.0018. The fixed point's energy moves by 0.4 % (29.9834 ->
    29.8625), nearly all of it crease 3's (5.0309 -> 4.9150); crease 0's is the same
    and crease 1's moves by 2e-5 relative. The first assertion fails on the plain fit,
    as its own check (cutoff None) shows."""
    pattern, spec = hat4
    plain = _model(pattern, spec, monkeypatch, None).evaluate(TAU, GAMMA)
    smooth = _model(pattern, spec, monkeypatch, 2.0 / 3.0).evaluate(TAU, GAMMA)
    assert plain.total == pytest.approx(29.9834, abs=1e-4)  # the solve's own energy
    assert _ripple(plain.coefficients[3][0]) > 0.05  # the ripple this is about
    assert _ripple(smooth.coefficients[3][0]) < 0.02
    assert _ripple(smooth.coefficients[3][1]) < 0.003 < _ripple(plain.coefficients[3][1])
    # what the penalty leaves alone: crease 0, and crease 1's fit (which ripples little)
    assert smooth.evaluations[0].total == plain.evaluations[0].total
    assert smooth.evaluations[1].total == pytest.approx(plain.evaluations[1].total, rel=1e-4)
    assert smooth.total == pytest.approx(plain.total, rel=0.01)


def test_the_penalised_fit_keeps_the_low_harmonics(hat4, monkeypatch):
    """Harmonics 0-8 (what carries the saddle, torsion amplitude ~1.5): crease 1's are
    the plain fit's to 1e-4 (measured 9.8e-5 on tau, 1.3e-5 on gamma), crease 2's to
    2e-3 (1.7e-3, 3.2e-4: crease 1's damped high harmonics, amplified by one strip)."""
    pattern, spec = hat4
    plain = _model(pattern, spec, monkeypatch, None).evaluate(TAU, GAMMA)
    smooth = _model(pattern, spec, monkeypatch, 2.0 / 3.0).evaluate(TAU, GAMMA)
    for k, tol in ((1, 2e-4), (2, 3e-3)):
        for a, b in zip(plain.coefficients[k], smooth.coefficients[k], strict=True):
            np.testing.assert_allclose(b[:17], a[:17], atol=tol)


def test_the_gradient_through_the_penalised_fits_is_exact(monkeypatch):
    """The 3-circle hat at the same crease-0 fields (two penalised fits in the chain):
    the gradient against central differences along 4 random directions."""
    pattern, spec = _hat(3)
    model = _model(pattern, spec, monkeypatch, 2.0 / 3.0)
    assert all(p is not None and p.max() > 0 for p in model._penalties)
    x = np.concatenate([TAU, GAMMA])
    size = len(TAU)
    ev = model.evaluate(x[:size], x[size:], gradient=True)
    assert ev.min_upsilon > 0
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(4):
        d = rng.normal(size=x.size)
        d /= np.linalg.norm(d)
        ep = model.evaluate(*np.split(x + h * d, [size])).total
        em = model.evaluate(*np.split(x - h * d, [size])).total
        fd = (ep - em) / (2 * h)
        assert ev.gradient @ d == pytest.approx(fd, rel=1e-6, abs=1e-6 * np.abs(ev.gradient).max())
