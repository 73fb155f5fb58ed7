"""Shared test fixtures.

Sections are owned by the tests that use them; keep new fixtures in their own
clearly named section.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from foldopt.result import (
    EXIT_EDGE,
    Configuration,
    Energy,
    Fields,
    OptimizerReport,
    Result,
    SideResult,
)

# ---------------------------------------------------------------------------
# The kernel: the numpy reference for every test, whatever the process did before
# (FOLDOPT_KERNEL=auto would switch to the compiled kernel after some work, so a
# test's kernel would depend on the tests before it). tests/test_kernel_numba.py
# compares the two; FOLDOPT_KERNEL=numba python -m pytest runs the suite compiled.
# ---------------------------------------------------------------------------

os.environ.setdefault("FOLDOPT_KERNEL", "numpy")

# ---------------------------------------------------------------------------
# Ctrl-C: a test run started with SIGINT ignored (a background job of a shell without
# job control, nohup) passes that on to every command the tests start, and the tests
# of Ctrl-C fail for it. The tests get Python's own handler, as an interactive run has.
# ---------------------------------------------------------------------------

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# ---------------------------------------------------------------------------
# Synthetic results for the plot and export tests (closed form, no solver).
#
# Quarter of the unit circle, kappa_g = 1, s in [0, pi/2], folded planar and
# uniform at fold angle gamma. Flat crease f(s) = (cos s, sin s): the left side
# (the side N points to) is the inside. Rulings are perpendicular to the crease
# (beta = pi/2); the left flap is a cone with apex at the circle's centre
# (v0 = +1), the right flap a cone opening the other way (v0 = -1). Folded, the
# crease is a circle of radius cos(gamma/2) in the plane z = 0.
# ---------------------------------------------------------------------------


def _quarter_circle_configuration(
    gamma: float, width_left: float, width_right: float, n: int, K: float, gamma0: float
) -> Configuration:
    s = np.linspace(0.0, math.pi / 2, n)
    c, h = math.cos(gamma / 2), math.sin(gamma / 2)
    radial = np.stack([np.cos(s), np.sin(s)], axis=1)  # outward unit vector, flat
    N = -radial  # flat normal: to the centre (left)
    crease_xy = radial.copy()

    phi = s / c  # folded angle around the z axis (arc length s on a radius-c circle)
    out3 = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)
    T3 = np.stack([-np.sin(phi), np.cos(phi), np.zeros(n)], axis=1)
    n3 = -out3
    b3 = np.cross(T3, n3)
    crease_xyz = c * out3
    frame = np.stack([T3, n3, b3], axis=1)

    sides = {}
    widths = {"left": width_left, "right": width_right}
    for name, sigma in (("left", 1), ("right", -1)):
        w = widths[name]
        v0 = np.full(n, float(sigma))  # sin(beta) / (sigma kappa_g + beta')
        v_exit = np.full(n, w)
        kappa_p = np.full(n, math.tan(gamma / 2))
        length = -v0 * np.log1p(-v_exit / v0)
        ruling_xy = sigma * N
        ruling_xyz = sigma * c * n3 + h * b3
        sides[name] = SideResult(
            sigma=sigma,
            beta=np.full(n, math.pi / 2),
            v0=v0,
            inv_v0=1.0 / v0,
            v_exit=v_exit,
            kappa_p=kappa_p,
            ruling_energy=kappa_p**2 * length,
            upsilon_exit=1.0 - v_exit / v0,
            exit_through=np.full(n, EXIT_EDGE, dtype=np.int64),
            exit_xy=crease_xy + w * ruling_xy,
            exit_xyz=crease_xyz + w * ruling_xyz,
            ruling_xy=ruling_xy,
            ruling_xyz=ruling_xyz,
            edge_xy=crease_xy + sigma * w * N,
        )
    bend = {k: float(np.trapezoid(sides[k].ruling_energy, s)) for k in ("left", "right")}
    crease = 0.5 * K * (math.pi / 2) * (math.cos(gamma / 2) - math.cos(gamma0 / 2)) ** 2
    fields = Fields(
        s=s,
        tau=np.zeros(n),
        gamma=np.full(n, gamma),
        kappa_g=np.ones(n),
        kappa_n=np.full(n, math.tan(gamma / 2)),
        crease_xy=crease_xy,
        crease_xyz=crease_xyz,
        frame_xyz=frame,
    )
    coeffs = np.zeros(7)
    gamma_coeffs = coeffs.copy()
    gamma_coeffs[0] = gamma
    return Configuration(
        tau_coeffs=coeffs,
        gamma_coeffs=gamma_coeffs,
        energy=Energy(bend["left"], bend["right"], crease),
        fields=fields,
        left=sides["left"],
        right=sides["right"],
    )


def make_quarter_circle_result(
    *,
    gamma: float = 1.3,
    gamma_baseline: float = math.pi / 2,
    width_left: float = 0.8,
    width_right: float = 0.8,
    n: int = 401,
    K: float = 50.0,
    gamma0: float = math.pi / 2,
    name: str = "synthetic-quarter-circle",
) -> Result:
    """A planar-uniform quarter-circle fold at ``gamma`` (baseline at ``gamma_baseline``)."""
    return Result(
        name=name,
        mode="natural",
        s0=0.0,
        s1=math.pi / 2,
        K=K,
        gamma0=gamma0,
        solution=_quarter_circle_configuration(gamma, width_left, width_right, n, K, gamma0),
        baseline=_quarter_circle_configuration(
            gamma_baseline, width_left, width_right, n, K, gamma0
        ),
        optimizer=OptimizerReport(
            success=True,
            message="synthetic closed form",
            iterations=0,
            evaluations=0,
            seconds=0.0,
            constraint_margin=1.0 - width_left,
        ),
        spec_yaml="name: synthetic-quarter-circle\n",
    )


@pytest.fixture(scope="session")
def synthetic_quarter_circle() -> Result:
    """Closed-form quarter-circle result, width 0.8, 401 grid points."""
    return make_quarter_circle_result()


@pytest.fixture(scope="session")
def synthetic_quarter_circle_h5(tmp_path_factory, synthetic_quarter_circle):
    """The synthetic quarter circle written to an HDF5 result file."""
    from foldopt.store import write_result

    path = tmp_path_factory.mktemp("synthetic") / "quarter.h5"
    return write_result(synthetic_quarter_circle, path)


@pytest.fixture(scope="session")
def synthetic_quarter_circle_narrow_h5(tmp_path_factory):
    """A second synthetic result (other widths and fold angle) for overlays."""
    from foldopt.store import write_result

    result = make_quarter_circle_result(
        gamma=1.0, width_left=0.5, width_right=0.3, name="synthetic-narrow"
    )
    path = tmp_path_factory.mktemp("synthetic") / "narrow.h5"
    return write_result(result, path)


# ---------------------------------------------------------------------------
# A small real solve for the plot and export tests (skipped without the solver).
# ---------------------------------------------------------------------------

SMALL_NATURAL_SPEC = """\
name: small-natural
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.8}
material: {K: 50, gamma0: pi/2}
fold: {mode: natural}
basis: {degree: 3, nodes: 32}
solver: {maxiter: 60}
"""


#: Three parallel arcs, alternating (the shape of configs/curved_pleat.yaml, cheap).
PLEAT = {
    "name": "small_pleat",
    "crease": {"kappa_g": 0.5, "s": [0, 2]},
    "sheet": {"width": 0.3},
    "creases": {"count": 3, "family": "parallel", "spacing": 0.3,
                "assignment": ["M", "V", "M"]},
    "material": {"K": 20, "gamma0": "pi/2"},
    "fold": {"mode": "natural"},
    "basis": {"degree": 2, "nodes": 16},
    "solver": {"grid_points": 41},
}


@pytest.fixture(scope="session")
def small_pleat_h5(tmp_path_factory):
    """:data:`PLEAT` solved by foldopt.pipeline, written to HDF5."""
    from foldopt.pipeline import run
    from foldopt.spec import parse_spec
    from foldopt.store import write_result

    return write_result(run(parse_spec(PLEAT)), tmp_path_factory.mktemp("pleat") / "pleat.h5")


@pytest.fixture(scope="session")
def real_small_result_h5(tmp_path_factory):
    """A quarter circle solved by foldopt.pipeline (degree 3), written to HDF5."""
    pipeline = pytest.importorskip("foldopt.pipeline")
    from foldopt.spec import spec_from_yaml
    from foldopt.store import write_result

    result = pipeline.run(spec_from_yaml(SMALL_NATURAL_SPEC))
    path = tmp_path_factory.mktemp("real") / "small-natural.h5"
    return write_result(result, path)


@pytest.fixture(scope="session")
def real_small_result(real_small_result_h5):
    from foldopt.store import read_result

    return read_result(real_small_result_h5)


def cheap_spec(mode: str) -> dict:
    """A quarter-circle spec that solves in a few tenths of a second (a fresh dict)."""
    return {
        "crease": {"kappa_g": 1, "s": [0, "pi/2"]},
        "sheet": {"width": 0.5},
        "material": {"K": 20, "gamma0": "pi/2"},
        "fold": {"mode": mode},
        "basis": {"degree": 2, "nodes": 16},
        "solver": {"grid_points": 41},
    }


def random_fold(seed: int, tilt: float) -> tuple[np.ndarray, np.ndarray]:
    """Degree-6 Legendre coefficients of a random smooth fold (``gamma ~ 1.3``,
    mean torsion ``tilt``), decaying like ``1 / (k + 1)^2``: the test points of
    the gradient and fast-path tests."""
    rng = np.random.default_rng(seed)
    decay = (1 + np.arange(7)) ** 2
    tau = 0.3 * rng.normal(size=7) / decay
    gamma = 0.3 * rng.normal(size=7) / decay
    tau[0] += tilt
    gamma[0] = 1.3
    return tau, gamma


# ---------------------------------------------------------------------------
# A Dask cluster in subprocesses (sweep tests)
# ---------------------------------------------------------------------------


def dask_scheduler(tmp_path: Path, workers: int) -> tuple[str, list[subprocess.Popen]]:
    """A Dask scheduler (and ``workers`` one-thread workers) in their own processes:
    its address and the processes (for :func:`stop_processes`)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--scheduler-file", str(file), "--port", "0",
                               "--dashboard-address", ":0"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    end = time.monotonic() + 60
    while True:
        try:
            address = json.loads(file.read_text())["address"]
            break
        except (OSError, ValueError, KeyError):  # not there, or half-written
            assert time.monotonic() < end, "the scheduler did not start"
            time.sleep(0.1)
    for _ in range(workers):
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                       address, "--nthreads", "1", "--dashboard-address", ":0"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    return address, procs


def stop_processes(procs: list[subprocess.Popen]) -> None:
    for proc in procs:
        proc.kill()
        proc.wait(timeout=30)
