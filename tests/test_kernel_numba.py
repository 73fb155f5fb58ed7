"""The compiled ruling kernel (:mod:`foldopt.kernel_numba`) against the numpy reference
(:mod:`foldopt.kernel`), and the kernel choice (``FOLDOPT_KERNEL``).

The comparisons skip where numba is not installed (``pip install -e '.[fast]'``); the
choice tests run everywhere. Tolerances: 1e-12 relative, element by element, with an
absolute floor of 1e-12 times the largest magnitude of the same quantity (a derivative
that is zero in one kernel can be 1e-17 in the other).
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from test_kernel import BRANCHES, SHEET, _case

import foldopt
from foldopt import kernel
from foldopt.energy import EnergyModel
from foldopt.fields import _SIDE_ARRAYS
from foldopt.kernel import COMPILED_AFTER, KernelChoiceError, compiled, kernel_setting, rulings
from foldopt.pipeline import build_basis, build_pattern, build_sheet, start_coefficients
from foldopt.spec import load_spec, spec_from_yaml

RTOL = 1e-12


def _close(got, want, what: str, terms=0.0) -> None:
    """``got == want`` to RTOL; ``terms``: the size of the terms that cancel in ``want``
    (its round-off is RTOL of them, not of the difference)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, what
    assert np.array_equal(np.isnan(got), np.isnan(want)), what
    ok = ~np.isnan(want)
    g, w = got[ok], want[ok]
    if not w.size:
        return
    floor = RTOL * np.max(np.abs(w[np.isfinite(w)]), initial=0.0)
    err = np.abs(g - w)
    terms = np.broadcast_to(terms, ok.shape)[ok]
    bad = ~((err <= RTOL * (np.abs(w) + terms) + floor) | (g == w))
    assert not bad.any(), (what, np.flatnonzero(bad)[:5], g[bad][:3], w[bad][:3])


def _numba():
    return pytest.importorskip("numba", reason="numba not installed (pip install '.[fast]')")


# --------------------------------------------------------------------------------------
# the kernel on random points, every branch
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("branch", BRANCHES)
@pytest.mark.parametrize("seed", [1, 2])
def test_compiled_kernel_matches_the_reference(branch, seed):
    _numba()
    from foldopt import kernel_numba

    points, values, hits = _case(branch, seed)
    assert hits.sum() >= 20
    # rulings whose edge Newton does not settle take the edge scan, compiled too
    for derivatives in (False, True):
        want = rulings(SHEET, points, values, derivatives=derivatives)
        got = kernel_numba.rulings(SHEET, points, values, derivatives=derivatives)
        assert isinstance(got, kernel_numba.CompiledRulings)  # not handed back to numpy
        assert want.exits.fallback.any()  # the scan is among the compared rulings
        assert np.array_equal(got.exits.through, want.exits.through)
        assert np.array_equal(got.exits.fallback, want.exits.fallback)
        for name in ("density", "upsilon", "length"):
            _close(getattr(got, name), getattr(want, name), name)
        for name in ("kappa_n", "kappa_n_prime", "tau", "gamma", "gamma_prime"):
            _close(getattr(got.crease, name), getattr(want.crease, name), f"crease.{name}")
        # 1 / v0 = (sigma kappa_g + beta') / sin beta cancels on a near-cylinder
        cancel = {"inv_v0": (np.abs(points.kappa_g) + np.abs(want.side.beta_prime))
                  / want.side.sin_beta}
        for name in _SIDE_ARRAYS:
            _close(getattr(got.side, name), getattr(want.side, name), f"side.{name}",
                   cancel.get(name, 0.0))
        for name in ("v_exit", "u_edge", "dv_dbeta", "du_dbeta"):
            _close(getattr(got.exits, name), getattr(want.exits, name), f"exits.{name}")
        if derivatives:
            _close(got.d_density, want.d_density, "d_density")
            _close(got.d_upsilon, want.d_upsilon, "d_upsilon")
            for name in ("beta", "inv_v0", "kappa_p_sq_sin_beta", "kappa_p"):
                _close(getattr(got.side.d, name), getattr(want.side.d, name), f"side.d.{name}")
        else:
            assert got.d_density is None and got.side.d is None


# --------------------------------------------------------------------------------------
# EnergyModel with either kernel on the shipped configs
# --------------------------------------------------------------------------------------

def _models(monkeypatch, spec, degree: int):
    sheet = build_sheet(spec)
    basis = build_basis(spec, degree)
    made = {}
    for name in ("numpy", "numba"):
        monkeypatch.setenv(kernel.KERNEL_VARIABLE, name)
        made[name] = EnergyModel(sheet, basis=basis, nodes=spec.basis.nodes, K=spec.material.K,
                                 gamma0=spec.material.gamma0,
                                 crease_energy=spec.fold.mode != "uniform")
        assert made[name].kernel == name
    return made["numpy"], made["numba"], basis


def _compare(ref, fast, tau, gamma) -> None:
    a = ref.evaluate(tau, gamma, gradient=True)
    b = fast.evaluate(tau, gamma, gradient=True)
    assert abs(b.total - a.total) <= RTOL * abs(a.total), (a.total, b.total)
    scale = np.max(np.abs(a.gradient)) + abs(a.total)
    assert np.max(np.abs(b.gradient - a.gradient)) <= RTOL * scale
    for name in a.upsilon_exit:
        _close(b.upsilon_exit[name], a.upsilon_exit[name], f"upsilon_exit {name}")
        assert abs(b.bending[name] - a.bending[name]) <= RTOL * abs(a.total)
        jac_scale = np.max(np.abs(a.upsilon_jacobian[name]))
        assert np.max(np.abs(b.upsilon_jacobian[name] - a.upsilon_jacobian[name])) \
            <= RTOL * jac_scale
        assert np.array_equal(b.breakpoints[name].size, a.breakpoints[name].size)
        _close(b.breakpoints[name], a.breakpoints[name], f"breakpoints {name}")


OPEN_CONFIGS = ["quarter_circle_natural.yaml", "quarter_circle_uniform.yaml",
                "cosine_crease.yaml", "paper/sec41_fig07_width005_uniform.yaml",
                "paper/sec43_fig11_atan_variable_width.yaml", "paper/sec44_turning_angle.yaml"]


@pytest.mark.parametrize("config", OPEN_CONFIGS)
def test_energy_and_gradient_agree_on_open_configs(monkeypatch, config):
    _numba()
    spec = load_spec(f"configs/{config}")
    ref, fast, basis = _models(monkeypatch, spec, 8)
    assert fast._fused is not None  # the whole evaluation compiled
    tau, gamma = start_coefficients(spec, basis.size, None)
    rng = np.random.default_rng(3)
    points = [(tau, gamma)]
    for _ in range(3):  # near the start, feasible or not: every branch is compared
        points.append((tau + 0.02 * rng.normal(size=tau.size),
                       gamma + 0.02 * rng.normal(size=gamma.size)))
    for t, g in points:
        _compare(ref, fast, t, g)
    # the fused call did them (none handed back to numpy): its rulings are compiled ones
    from foldopt.kernel_numba import CompiledRulings
    assert isinstance(fast.evaluate(tau, gamma).rulings, CompiledRulings)


def test_energy_agrees_at_the_natural_solution(monkeypatch):
    _numba()
    from foldopt.optimize import solve

    spec = load_spec("configs/quarter_circle_natural.yaml")
    ref, fast, basis = _models(monkeypatch, spec, 8)
    tau, gamma = start_coefficients(spec, basis.size, None)
    sol = solve(fast, mode="natural", tau_coeffs=tau, gamma_coeffs=gamma,
                margin=spec.solver.margin, maxiter=spec.solver.maxiter, ftol=spec.solver.ftol)
    assert sol.success
    _compare(ref, fast, sol.tau_coeffs, sol.gamma_coeffs)
    assert sum(sol.evaluation.breakpoints[k].size for k in sol.evaluation.breakpoints) > 0


def test_closed_crease_falls_back_to_numpy(monkeypatch):
    """A closed crease is not compiled: the numba model hands every call to numpy."""
    _numba()
    spec = load_spec("configs/annulus_circle.yaml")
    ref, fast, basis = _models(monkeypatch, spec, 4)
    assert fast._fused is None
    tau, gamma = start_coefficients(spec, basis.size, None)
    a = ref.evaluate(tau, gamma, gradient=True)
    b = fast.evaluate(tau, gamma, gradient=True)
    assert b.total == a.total and np.array_equal(b.gradient, a.gradient)


PATTERN = """
name: pleats
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.3}
material: {K: 50, gamma0: pi/2}
fold: {mode: natural}
basis: {degree: 6}
creases: {count: 2, spacing: 0.2}
"""


def test_pattern_energy_and_gradient_agree(monkeypatch):
    """Two parallel creases: crease 0 fused, crease 1 (its covered side counts only the
    rulings leaving by an end) through the compiled rulings kernel."""
    _numba()
    from foldopt.kernel_numba import sheet_data
    from foldopt.pattern_energy import PatternModel

    spec = spec_from_yaml(PATTERN)
    sheet = build_sheet(spec)
    made = {}
    for name in ("numpy", "numba"):
        monkeypatch.setenv(kernel.KERNEL_VARIABLE, name)
        made[name] = PatternModel(build_pattern(spec, sheet), degree=6, nodes=spec.basis.nodes)
    fast = made["numba"]
    assert [m.kernel for m in fast.models] == ["numba", "numba"]
    assert fast.models[0]._fused is not None
    assert sheet_data(fast.models[1].sheet) is not None  # compiled, not handed back
    tau, gamma = start_coefficients(spec, fast.basis.size, None)
    a = made["numpy"].evaluate(tau, gamma, gradient=True)
    b = fast.evaluate(tau, gamma, gradient=True)
    assert abs(b.total - a.total) <= RTOL * abs(a.total)
    assert np.max(np.abs(b.gradient - a.gradient)) <= RTOL * (np.max(np.abs(a.gradient))
                                                              + abs(a.total))


# --------------------------------------------------------------------------------------
# the choice (no numba needed)
# --------------------------------------------------------------------------------------

def test_kernel_choice(monkeypatch):
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "numpy")
    assert kernel_setting() == "numpy" and compiled(10**9) is None
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "fortran")
    with pytest.raises(KernelChoiceError, match="FOLDOPT_KERNEL='fortran'"):
        kernel_setting()
    # as where numba is not installed
    monkeypatch.setattr(kernel, "_numba_installed", False)
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "auto")
    assert kernel_setting() == "numpy" and compiled(10**9) is None
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "numba")
    with pytest.raises(KernelChoiceError, match="not installed"):
        compiled()
    # installed but broken: auto falls back to numpy, numba says why
    with monkeypatch.context() as broken:
        broken.setattr(kernel, "_numba_installed", True)
        broken.setitem(sys.modules, "foldopt.kernel_numba", None)  # its import fails
        broken.delattr(foldopt, "kernel_numba", raising=False)
        broken.setenv(kernel.KERNEL_VARIABLE, "numba")
        with pytest.raises(KernelChoiceError, match="cannot be imported"):
            compiled()
        broken.setenv(kernel.KERNEL_VARIABLE, "auto")
        assert compiled(10**9) is None and kernel._numba_installed is False
    # as where it is: auto takes it only once the process has done some work
    monkeypatch.setattr(kernel, "_numba_installed", True)
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "auto")
    assert compiled(0) is None
    if kernel.importlib.util.find_spec("numba") is not None:
        assert compiled(COMPILED_AFTER) is not None
        monkeypatch.setenv(kernel.KERNEL_VARIABLE, "numba")
        assert compiled(0) is not None
    # or once it says it is about to (a large sweep's process), not before
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "auto")
    monkeypatch.setattr(kernel, "_expected", 0)
    with kernel.expect_evaluations(COMPILED_AFTER // 2):
        assert compiled(COMPILED_AFTER // 2 - 1) is None
        if kernel.importlib.util.find_spec("numba") is not None:
            assert compiled(COMPILED_AFTER // 2) is not None
            with kernel.expect_evaluations(COMPILED_AFTER):
                assert compiled(0) is not None
            assert compiled(0) is None  # the inner block's expectation is over
    # and after the block the process is back to its own count (a later solve in it,
    # a serial sweep's next point or another test, is not moved by it)
    assert kernel._expected == 0 and compiled(COMPILED_AFTER // 2) is None
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "numpy")
    assert compiled(0) is None  # a choice of numpy stands


def test_a_large_sweep_asks_for_the_compiled_kernel_and_a_small_one_does_not(monkeypatch):
    from foldopt.sweep import worker

    asked = []

    def solve_point(spec, warm, compact):  # what the solve would see
        asked.append(kernel._expected)
        return worker.PointOutcome(None, "", "spec", 0.0)

    monkeypatch.setattr(kernel, "_expected", 0)
    monkeypatch.setattr(worker, "parse_spec", lambda *a, **k: None)
    monkeypatch.setattr(worker, "_warm_for", lambda *a: None)
    monkeypatch.setattr(worker, "solve_point", solve_point)
    for points in (6, 10_000):
        worker.run_task(worker.PointTask(base={}, pairs=(), name="x", points=points))
    assert asked == [6 * worker.EVALUATIONS_PER_POINT, 10_000 * worker.EVALUATIONS_PER_POINT]
    assert kernel._expected == 0  # not left behind for the process's next work
    assert 6 * worker.EVALUATIONS_PER_POINT < COMPILED_AFTER
    assert 24 * worker.EVALUATIONS_PER_POINT < COMPILED_AFTER  # the docs' "25 points or more"
    assert 25 * worker.EVALUATIONS_PER_POINT >= COMPILED_AFTER


def test_cli_refuses_an_unknown_kernel_before_any_work(tmp_path):
    import subprocess

    out = tmp_path / "a.h5"
    run = subprocess.run(
        [sys.executable, "-c", "import sys; from foldopt.cli import main; "
         "sys.argv = ['foldopt'] + sys.argv[1:]; main()", "solve",
         "configs/quarter_circle_natural.yaml", "-o", str(out)],
        env={**os.environ, "FOLDOPT_KERNEL": "fortran"},
        capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        "error: FOLDOPT_KERNEL='fortran': expected one of auto, numba, numpy"]
    assert not out.exists()


def test_first_compile_is_announced_once_and_a_cached_kernel_is_not(monkeypatch, caplog):
    """A fresh install (numba's cache without this module) says once per process why
    the run pauses; with the kernel in the cache it says nothing."""
    kernel_numba = pytest.importorskip("foldopt.kernel_numba")
    monkeypatch.setenv(kernel.KERNEL_VARIABLE, "numba")
    monkeypatch.setattr(kernel_numba, "is_cached", lambda: False)
    monkeypatch.setattr(kernel, "_announced", False)
    with caplog.at_level("INFO", logger="foldopt"):
        compiled(), compiled()
    assert [r.getMessage() for r in caplog.records] == [kernel.COMPILING]
    caplog.clear()
    for cached in (True, None):  # in the cache, or numba's cache cannot be asked
        monkeypatch.setattr(kernel_numba, "is_cached", lambda cached=cached: cached)
        monkeypatch.setattr(kernel, "_announced", False)
        with caplog.at_level("INFO", logger="foldopt"):
            compiled()
        assert not caplog.records


def test_is_cached_asks_numbas_own_index(tmp_path):
    """An empty NUMBA_CACHE_DIR holds no copy (numba reads its index there, as it would
    to load one); after a compiled evaluation in that folder it holds one. Both in fresh
    processes, as a user's runs are."""
    import subprocess

    pytest.importorskip("numba")
    ask = "from foldopt import kernel_numba as k; print(k.is_cached())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run(code: str) -> str:
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600, check=True).stdout.split()[-1]

    assert run(ask) == "False"
    # compile (and cache) one small kernel function, then ask in a new process
    run("from foldopt import kernel_numba as k; "
        "k._angle(1.0, 0.0, 0.1, 0.0, 1.5, 0.0, 0.0, 1.0); print('ok')")
    assert run(ask) == "True"
