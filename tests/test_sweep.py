"""Tests for ``foldopt sweep``: grids, executors, resume after a kill, failures, plots."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import dask_scheduler, stop_processes
from typer.testing import CliRunner

from foldopt import sweep as sw
from foldopt.cli import app
from foldopt.store import read_result

# Cheap: a few tenths of a second per point.
CHEAP = """\
name: cheap
crease: {kappa_g: 1, s: [0, pi/2]}
sheet: {width: 0.5}
material: {K: 10, gamma0: pi/2}
fold: {mode: uniform}
basis: {degree: 2, nodes: 16}
solver: {grid_points: 41}
"""
GRID = ["--grid", "material.gamma0=pi/3,pi/2", "--grid", "sheet.width=0.3:0.5:3"]  # 6 points
QUANTITIES = ("energy/total", "energy/bending_left", "energy/bending_right",
              "baseline/energy/total", "reduction", "gamma_min", "gamma_max", "left/beta",
              "right/beta")

runner = CliRunner()


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "cheap.yaml"
    path.write_text(CHEAP)
    return path


def sweep(*args: str):
    return runner.invoke(app, ["sweep", *map(str, args)])


def arrays(folder: Path) -> dict[str, np.ndarray]:
    with h5py.File(folder / "sweep.h5", "r") as f:
        return {q: f[q][()] for q in QUANTITIES} | {"status": f["status"][()]}


def assert_same_minimum(got: dict, ref: dict) -> None:
    """Equal to the solver's tolerance: ftol on the total; the fields (and the split of
    the energy between the sides) only to about sqrt(ftol), where the energy is flat."""
    for q in ("energy/total", "baseline/energy/total", "reduction"):
        np.testing.assert_allclose(got[q], ref[q], rtol=1e-8, err_msg=q)
    for q in QUANTITIES:
        np.testing.assert_allclose(got[q], ref[q], rtol=1e-4, atol=1e-4, err_msg=q)


def point_energies(folder: Path) -> dict[str, float]:
    return {p.name: read_result(p).energy.total for p in sorted(folder.glob("*=*.h5"))}


@pytest.fixture(scope="module")
def serial_cold(spec_file, tmp_path_factory) -> Path:
    """The reference: the 6-point grid solved serially from the spec's own start."""
    out = tmp_path_factory.mktemp("serial") / "out"
    res = sweep(spec_file, *GRID, "--jobs", "1", "--cold", "--out", out)
    assert res.exit_code == 0, res.output
    return out


# --------------------------------------------------------------------------- grids


def test_grid_syntax():
    a = sw.parse_grid("material.K=1, 10,50")
    assert a.values == (1, 10, 50) and a.numbers == (1.0, 10.0, 50.0)
    b = sw.parse_grid("material.gamma0=pi/4:3*pi/4:3")
    assert b.numbers == pytest.approx((math.pi / 4, math.pi / 2, 3 * math.pi / 4))
    assert b.labels == ("0.785398", "1.5708", "2.35619")
    c = sw.parse_grid("crease.kappa_g=1,1/(1 + s**2),atan2(s, 1)")
    assert c.values == (1, "1/(1 + s**2)", "atan2(s, 1)") and c.numbers is None
    d = sw.parse_grid("fold.mode=natural,uniform")
    assert d.labels == ("natural", "uniform")
    e = sw.parse_grid("crease.s=[0, 1],[0, pi/2]")
    assert e.values == ([0, 1], [0, "pi/2"])
    for bad in ("material.K", "material.K=", "material.K=1:2:x", "material.K=1:2:0",
                "material.K=1,,2", "material.K=1,1", "material.K=1:foo(2):3"):
        with pytest.raises(sw.SweepError):
            sw.parse_grid(bad)


def test_zip_and_yaml_section(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(CHEAP + "sweep:\n  grid:\n    material.gamma0: [pi/3, pi/2]\n"
                    "    sheet.width: 0.3:0.4:2\n  zip: true\n")
    plan = sw.plan_sweep(spec)
    assert plan.zipped and plan.shape == (2,)
    assert [p.stem for p in plan.points] == ["gamma0=1.0472_width=0.3", "gamma0=1.5708_width=0.4"]
    plan = sw.plan_sweep(spec, ["sheet.width=0.2,0.3,0.4"], zipped=False)  # replaces the key
    assert plan.shape == (2, 3)
    with pytest.raises(sw.SweepError, match="same number of values"):
        sw.plan_sweep(spec, ["sheet.width=0.2,0.3,0.4"])
    spec.write_text(CHEAP + "sweep:\n  gird: {material.K: [1, 2]}\n")
    with pytest.raises(sw.SweepError, match="did you mean 'grid'"):
        sw.plan_sweep(spec)


@pytest.mark.parametrize(("grid", "message"), [
    ("material.gama0=1,2", "did you mean 'gamma0'"),
    ("material.gamma0=pi/4:pi:4", "point material.gamma0=3.14159: material.gamma0: must be in"),
    ("sheet.width=0.5,-1", "sheet.width: must be > 0"),
    ("material.K=1:2", "a range is start:stop:count"),
])
def test_bad_input_exit_2_nothing_written(spec_file, tmp_path, grid, message):
    out = tmp_path / "out"
    res = sweep(spec_file, "--grid", grid, "--out", out)
    assert res.exit_code == 2
    assert message in " ".join(res.output.split())
    assert not out.exists()


def test_dask_missing_exit_2(spec_file, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    out = tmp_path / "out"
    res = sweep(spec_file, *GRID, "--scheduler", "tcp://127.0.0.1:8786", "--out", out)
    assert res.exit_code == 2
    assert "pip install 'foldopt[dask]'" in res.output
    assert not out.exists()


# --------------------------------------------------------------------------- executors


def test_serial_summary_and_files(serial_cold, spec_file):
    plan = sw.plan_sweep(spec_file, GRID[1::2])
    files = sorted(p.name for p in serial_cold.glob("*=*.h5"))
    assert files == sorted(p.file for p in plan.points)
    for p in plan.points:  # each file is a whole result of that point's spec
        assert sw.finished_result(p, serial_cold / p.file) is not None
    with h5py.File(serial_cold / "sweep.h5", "r") as f:
        assert f.attrs["format"] == "foldopt-sweep" and f.attrs["done"] == 6
        total = f["energy/total"]
        assert total.shape == (2, 3)
        assert total.dims[0][0].name == "/axes/material.gamma0"
        assert total.dims[1][0].name == "/axes/sheet.width"
        assert f["left/beta"].shape == (2, 3, 41)
        assert f["left/beta"].dims[2][0].name == "/t"
        np.testing.assert_allclose(f["axes/sheet.width"][()], [0.3, 0.4, 0.5])
    lines = (serial_cold / "summary.csv").read_text().splitlines()
    assert len(lines) == 7 and lines[0].startswith(
        "index,file,status,outcome,start,material.gamma0")
    assert all(",done,folded,spec," in line for line in lines[1:])


def test_jobs_2_and_warm_give_the_same_numbers(serial_cold, spec_file, tmp_path):
    res = sweep(spec_file, *GRID, "--jobs", "2", "--cold", "--out", tmp_path / "j2")
    assert res.exit_code == 0, res.output
    ref, j2 = arrays(serial_cold), arrays(tmp_path / "j2")
    for q in QUANTITIES:  # the same start: bit for bit
        np.testing.assert_array_equal(j2[q], ref[q], err_msg=q)
    res = sweep(spec_file, *GRID, "--jobs", "2", "--out", tmp_path / "warm")
    assert res.exit_code == 0, res.output
    assert "warm-started" in res.output
    assert_same_minimum(arrays(tmp_path / "warm"), ref)  # another start, the same minimum


def test_dask_local_cluster_gives_the_same_numbers(serial_cold, spec_file, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = sweep(spec_file, *GRID, "--cold", "--scheduler", cluster.scheduler_address,
                    "--out", tmp_path / "dask")
    assert res.exit_code == 0, res.output
    assert "Dask" in res.output
    ref, got = arrays(serial_cold), arrays(tmp_path / "dask")
    for q in QUANTITIES:
        np.testing.assert_array_equal(got[q], ref[q], err_msg=q)


# --------------------------------------------------------------------------- resume


def _start(spec_file: Path, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "foldopt", "sweep", str(spec_file), *GRID, "--out", str(out),
           *extra]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)


def _wait_for_points(out: Path, n: int, proc: subprocess.Popen, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while len(list(out.glob("*=*.h5"))) < n:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        assert time.monotonic() < end, "no progress"
        time.sleep(0.02)


def _group_gone(pgid: int, timeout: float = 10) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_killed_sweep_resumes_to_the_uninterrupted_numbers(serial_cold, spec_file, tmp_path):
    out = tmp_path / "killed"
    proc = _start(spec_file, out, "--jobs", "2", "--cold")
    _wait_for_points(out, 2, proc)
    os.kill(proc.pid, signal.SIGKILL)  # no chance to clean up
    proc.wait(timeout=10)
    assert _group_gone(proc.pid), "worker processes outlived their killed parent"
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*=*.h5")}
    assert 2 <= len(before) < 6
    for p in out.glob("*=*.h5"):
        assert read_result(p).converged  # whole, never half-written

    res = sweep(spec_file, *GRID, "--jobs", "2", "--cold", "--out", out)
    assert res.exit_code == 0, res.output
    assert f"{len(before)} kept from before" in res.output
    for name, mtime in before.items():  # finished points were not solved again
        assert (out / name).stat().st_mtime_ns == mtime
    assert point_energies(out) == point_energies(serial_cold)
    ref, got = arrays(serial_cold), arrays(out)
    for q in QUANTITIES:
        np.testing.assert_array_equal(got[q], ref[q], err_msg=q)
    assert not list(out.glob(".*.tmp"))


def test_ctrl_c_writes_summaries_then_resume(serial_cold, spec_file, tmp_path):
    out = tmp_path / "interrupted"
    proc = _start(spec_file, out, "--jobs", "1")
    _wait_for_points(out, 2, proc)
    os.kill(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr.decode()
    assert b"run the same command again" in stderr and b"Traceback" not in stderr
    with h5py.File(out / "sweep.h5", "r") as f:  # the summary knows what finished
        done = int(f.attrs["done"])
    assert 2 <= done == len(list(out.glob("*=*.h5")))
    res = sweep(spec_file, *GRID, "--jobs", "1", "--out", out)
    assert res.exit_code == 0, res.output
    assert_same_minimum(arrays(out), arrays(serial_cold))


def test_resume_checks_files_whole_and_of_the_same_spec(serial_cold, spec_file):
    plan = sw.plan_sweep(spec_file, GRID[1::2])
    p0, p1 = plan.points[0], plan.points[1]
    assert sw.finished_result(p0, serial_cold / p0.file) is not None
    assert sw.finished_result(p1, serial_cold / p0.file) is None  # another point's file
    other = sw.plan_sweep(spec_file, GRID[1::2], overrides=["solver.maxiter=7"]).points[0]
    assert sw.finished_result(other, serial_cold / p0.file) is None  # another spec
    truncated = serial_cold.parent / "truncated.h5"
    truncated.write_bytes((serial_cold / p0.file).read_bytes()[:5000])
    assert sw.finished_result(p0, truncated) is None


# --------------------------------------------------------------------------- failures


def test_failed_point_is_reported_and_the_rest_complete(spec_file, tmp_path):
    out = tmp_path / "fail"
    # width 1.2 on a unit circle: the inner edge self-intersects (SheetError at solve time)
    res = sweep(spec_file, "--grid", "sheet.width=0.3,1.2,0.5", "--jobs", "2", "--out", out)
    assert res.exit_code == 1, res.output
    assert "self-intersects" in res.output and "1 failed" in res.output
    assert sorted(p.name for p in out.glob("*=*.h5")) == ["width=0.3.h5", "width=0.5.h5"]
    rows = (out / "summary.csv").read_text().splitlines()[1:]
    assert [r.split(",")[2] for r in rows] == ["done", "failed", "done"]
    assert "self-intersects" in rows[1]
    with h5py.File(out / "sweep.h5", "r") as f:
        assert list(f["status"][()]) == [1, 3, 1]
        assert np.isnan(f["energy/total"][1]) and "self-intersects" in f["message"][1].decode()


def test_warm_start_keeps_the_baseline_and_falls_back_when_infeasible(spec_file):
    natural = sw.plan_sweep(spec_file, ["material.K=10"], overrides=["fold.mode=natural"])
    point = natural.points[0]
    cold = sw.solve_point(point.spec_yaml)
    assert cold.result is not None and cold.start == "spec"
    near = {"from": "x", "tau": list(cold.result.solution.tau_coeffs),
            "gamma": list(cold.result.solution.gamma_coeffs * 1.01)}
    warm = sw.solve_point(point.spec_yaml, near)
    assert warm.start == "warm from x"
    assert warm.result.spec_yaml == point.spec_yaml
    # the baseline is the planar fold at the spec's start angle, not the neighbour's
    assert warm.result.baseline.energy == cold.result.baseline.energy
    assert warm.result.energy.total == pytest.approx(cold.result.energy.total, rel=1e-8)
    bad = {"from": "y", "gamma": [4.0, 0.0, 0.0]}  # a fold angle past pi
    fallback = sw.solve_point(point.spec_yaml, bad)
    assert fallback.start == "spec (warm start from y infeasible)"
    assert fallback.result.energy.total == cold.result.energy.total


# --------------------------------------------------------------------------- plots


def test_plot_sweep(serial_cold, tmp_path):
    res = runner.invoke(app, ["plot-sweep", str(serial_cold / "sweep.h5"), "--out",
                              str(tmp_path / "fig")])
    assert res.exit_code == 0, res.output
    names = sorted(Path(line).name for line in res.output.split())
    assert names == ["sweep_gamma0.png", "sweep_heatmap.png", "sweep_rulings.png",
                     "sweep_width.png"]
    assert all((tmp_path / "fig" / n).stat().st_size > 10_000 for n in names)
    assert sw.is_sweep_file(serial_cold / "sweep.h5")
    assert not sw.is_sweep_file(next(serial_cold.glob("*=*.h5")))
    res = runner.invoke(app, ["plot-sweep", str(next(serial_cold.glob("*=*.h5")))])
    assert res.exit_code == 2 and "not a foldopt sweep" in res.output


def test_plot_sweep_in_two_processes_same_figures_or_none(serial_cold, tmp_path,
                                                          monkeypatch):
    """The sweep's figures drawn side by side (``--jobs 2``, as by default) are those drawn
    in one process, pixel for pixel; a figure that cannot be drawn is named, and none of
    the figures is written."""
    import matplotlib.image as mpimg

    from foldopt import figure_files, plots_sweep

    if figure_files.plot_jobs(4) < 2:
        pytest.skip("one core or no fork here: the figures are drawn in one process")
    for jobs in ("1", "2"):
        res = runner.invoke(app, ["plot-sweep", str(serial_cold / "sweep.h5"), "--out",
                                  str(tmp_path / jobs), "--jobs", jobs, "--dpi", "40"])
        assert res.exit_code == 0, res.output
    names = sorted(p.name for p in (tmp_path / "1").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "2").iterdir()) and len(names) == 4
    for name in names:
        assert np.array_equal(mpimg.imread(tmp_path / "1" / name),
                              mpimg.imread(tmp_path / "2" / name)), name

    def broken(data, *args):
        raise ValueError("this heat map cannot be drawn")

    monkeypatch.setattr(plots_sweep, "heatmap_figure", broken)
    res = runner.invoke(app, ["plot-sweep", str(serial_cold / "sweep.h5"), "--out",
                              str(tmp_path / "bad"), "--jobs", "2"])
    assert res.exit_code == 2
    assert "could not draw sweep_heatmap.png: ValueError: this heat map cannot be drawn" in \
        " ".join(res.output.split())
    assert list((tmp_path / "bad").iterdir()) == []


# --------------------------------------------------------------------------- hostile input
# (issue 16 item 5; issue 18 items 5, 6, 7, 9, 11, 12, 14: each test failed before its fix)

TWO = ["--grid", "sheet.width=0.3,0.4", "--jobs", "1"]


def cli_run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m foldopt ARGS`` in a subprocess (a hang is a failure, not a stuck run)."""
    return subprocess.run([sys.executable, "-m", "foldopt", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def one_line_refusal(done, *words: str) -> None:
    message = done.stderr.strip()
    assert done.returncode == 2, (done.returncode, message[-2000:])
    assert message.startswith("error:") and len(message.splitlines()) == 1, message[-2000:]
    assert "Traceback" not in message
    flat = " ".join(message.split())
    for word in words:
        assert word in flat, flat


@pytest.fixture(scope="module")
def two_point_sweep(spec_file, tmp_path_factory) -> Path:
    """A finished 2-point sweep (a folder to re-run into; copy it before changing it)."""
    out = tmp_path_factory.mktemp("two") / "out"
    res = sweep(spec_file, *TWO, "--out", out)
    assert res.exit_code == 0, res.output
    return out


def _copy(folder: Path, target: Path) -> Path:
    import shutil

    shutil.copytree(folder, target)
    return target


def test_rerun_with_a_changed_spec_refuses_and_says_what_changed(spec_file, two_point_sweep,
                                                                 tmp_path):
    out = _copy(two_point_sweep, tmp_path / "out")
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    res = sweep(spec_file, *TWO, "--set", "solver.maxiter=7", "--out", out)
    assert res.exit_code == 2, res.output
    text = " ".join(res.output.split())
    assert "solver.maxiter: 300 -> 7" in text and "--overwrite" in text and "new --out" in text
    changed = tmp_path / "changed.yaml"
    changed.write_text(CHEAP.replace("K: 10", "K: 20"))
    res = sweep(changed, *TWO, "--out", out)
    assert res.exit_code == 2 and "material.K: 10 -> 20" in " ".join(res.output.split())
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before  # untouched
    res = sweep(spec_file, *TWO, "--set", "solver.maxiter=7", "--overwrite", "--out", out)
    assert res.exit_code in (0, 1), res.output
    for p in sw.plan_sweep(spec_file, TWO[1:2], overrides=["solver.maxiter=7"]).points:
        assert read_result(out / p.file).spec_yaml == p.spec_yaml  # replaced, as asked


def test_out_folder_of_other_files_is_refused(spec_file, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.csv").write_text("my own table\n")
    (out / "width=0.3.h5").write_bytes(b"my own file")
    res = sweep(spec_file, *TWO, "--out", out)
    assert res.exit_code == 2 and "not a foldopt sweep" in res.output, res.output
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv", "width=0.3.h5"]
    assert (out / "summary.csv").read_text() == "my own table\n"
    assert (out / "width=0.3.h5").read_bytes() == b"my own file"


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "folder"])
def test_sweep_spec_must_be_a_regular_file(tmp_path, kind):
    path = {"fifo": tmp_path / "spec.yaml", "dev_zero": Path("/dev/zero"),
            "folder": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    done = cli_run("sweep", path, "--grid", "material.K=1,2", "--dry-run", timeout=60)
    one_line_refusal(done, "not a regular file")


def test_alias_bomb_in_the_grid_is_refused_quickly(tmp_path):
    levels = ["&a [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for prev, name in zip("abcdefg", "bcdefgh", strict=True):
        levels.append(f"&{name} [{', '.join([f'*{prev}'] * 9)}]")
    spec = tmp_path / "bomb.yaml"  # 9**8 = 43 million numbers once expanded
    spec.write_text(CHEAP + "sweep:\n  grid:\n    crease.s: [" + ", ".join(levels) + "]\n")
    assert spec.stat().st_size < 1000
    done = cli_run("sweep", spec, "--dry-run", timeout=60)
    one_line_refusal(done, "crease.s", "aliases are expanded")


def test_sweep_and_plot_inputs_that_are_fifos_are_refused(tmp_path):
    fifo = tmp_path / "sweep.h5"
    os.mkfifo(fifo)
    one_line_refusal(cli_run("plot-sweep", fifo, timeout=60), "not a regular file")
    one_line_refusal(cli_run("plot", fifo, timeout=60), "not a regular file")


@pytest.mark.parametrize(("grids", "words"), [
    (["material.K=1:100:1000000000"], ["1000000000 values", "at most 1000000"]),
    (["material.K=1:100:1000000", "material.gamma0=0.1:3:1000000"],
     ["1000000000000 points", "1000000 x 1000000"]),
    (["material.K=1:100:10000", "material.gamma0=0.1:3:10000", "sheet.width=0.1:0.5:10000"],
     ["1000000000000 points", "10000 x 10000 x 10000"]),
    (["material.K=1:100:1e22"], ["must be an integer"]),
])
def test_a_grid_too_large_is_refused_with_its_count(spec_file, grids, words):
    done = cli_run("sweep", spec_file, *(f"--grid={g}" for g in grids), "--dry-run",
                   timeout=60)
    one_line_refusal(done, *words)


def test_planning_checks_each_axis_value_not_each_point(spec_file, monkeypatch):
    """Planning scales: a 100 x 100 grid checks 200 specs (the base, the first point and
    99 more along each axis), not 10,000 (its time: benchmarks/bench_sweep.py)."""
    module = sys.modules[sw.plan_sweep.__module__]
    real, calls = module.parse_spec, []
    monkeypatch.setattr(module, "parse_spec", lambda *a, **k: (calls.append(1), real(*a, **k))[1])
    plan = sw.plan_sweep(spec_file, ["material.K=1:100:100", "sheet.width=0.2:0.5:100"])
    assert len(plan.points) == 10_000
    assert len(calls) <= 1 + 1 + 99 + 99
    assert plan.points[-1].stem == "K=100_width=0.5"


def test_lock_and_leftovers_in_a_sweep_folder(spec_file, two_point_sweep, tmp_path):
    out = _copy(two_point_sweep, tmp_path / "out")
    (out / ".width=0.3.h5.abcd1234.tmp").mkdir()  # a folder named like a temporary
    (out / ".notes.csv.backup.tmp").write_text("mine")  # a user file named like one
    res = sweep(spec_file, *TWO, "--out", out)
    assert res.exit_code == 0, res.output
    assert (out / ".width=0.3.h5.abcd1234.tmp").is_dir()
    assert (out / ".notes.csv.backup.tmp").read_text() == "mine"
    stale = out / ".width=0.4.h5.k2j4h6g8.tmp"  # a real leftover of a killed write
    stale.write_bytes(b"half a file")
    made = out / ".width=0.3.h5.3f9a0c1b2d4e.tmp"  # as the writer names them now (12 hex)
    made.write_bytes(b"half a file")
    assert sweep(spec_file, *TWO, "--out", out).exit_code == 0
    assert not stale.exists() and not made.exists()

    (out / ".sweep.lock").unlink()
    (out / ".sweep.lock").mkdir()  # a stale lock folder
    res = sweep(spec_file, *TWO, "--out", out)
    assert res.exit_code == 2 and "is a folder" in res.output
    (out / ".sweep.lock").rmdir()
    elsewhere = tmp_path / "elsewhere.txt"
    (out / ".sweep.lock").symlink_to(elsewhere)  # a link is never followed
    res = sweep(spec_file, *TWO, "--out", out)
    assert res.exit_code == 2 and "symbolic link" in res.output and not elsewhere.exists()


def test_dask_schemes_that_cannot_work_here_are_refused(spec_file, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    for address, words in (("tls://127.0.0.1:8786", ["tls://", "TLS certificates"]),
                           ("ucx://127.0.0.1:8786", ["ucx://", "distributed-ucxx"])):
        res = runner.invoke(app, ["sweep", str(spec_file), *TWO, "--scheduler", address,
                                  "--out", str(out)])
        assert res.exit_code == 2, res.output
        assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
        assert all(w in " ".join(res.output.split()) for w in words), res.output
    assert not out.exists()


def test_dask_scheduler_without_workers_is_refused_after_a_bounded_wait(spec_file, tmp_path):
    pytest.importorskip("distributed")
    address, procs = dask_scheduler(tmp_path, workers=0)
    try:
        done = cli_run("sweep", spec_file, *TWO, "--scheduler", address, "--dask-timeout", "3",
                       "--out", tmp_path / "out", "-q", timeout=120)
    finally:
        stop_processes(procs)
    one_line_refusal(done, "has no worker", "waited 3 s", "dask worker")
    assert not (tmp_path / "out").exists()


def test_dask_scheduler_lost_mid_sweep_leaves_the_finished_points(serial_cold, spec_file,
                                                                   tmp_path):
    pytest.importorskip("distributed")
    address, procs = dask_scheduler(tmp_path, workers=1)
    out = tmp_path / "out"
    try:
        proc = subprocess.Popen([sys.executable, "-m", "foldopt", "sweep", str(spec_file),
                                 *GRID, "--cold", "--scheduler", address, "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        _wait_for_points(out, 1, proc, timeout=120)
        procs[0].kill()  # the scheduler goes away
        _, stderr = proc.communicate(timeout=120)
    finally:
        stop_processes(procs)
    assert proc.returncode == 1, stderr
    assert "lost the Dask scheduler" in stderr and "run the same command again" in stderr
    assert "Traceback" not in stderr, stderr[-3000:]
    kept = list(out.glob("*=*.h5"))
    assert 1 <= len(kept) < 6
    res = sweep(spec_file, *GRID, "--cold", "--jobs", "1", "--out", out)  # resumes without it
    assert res.exit_code == 0 and f"{len(kept)} kept from before" in res.output, res.output
    ref, got = arrays(serial_cold), arrays(out)
    for q in QUANTITIES:
        np.testing.assert_array_equal(got[q], ref[q], err_msg=q)


def test_4100_points_along_one_axis_write_their_summaries(spec_file, tmp_path):
    plan = sw.plan_sweep(spec_file, ["material.K=1:100:4100"])

    def stop_at_start(event, record, report):
        raise KeyboardInterrupt  # the summaries are written first, then on the interrupt

    with pytest.raises(sw.SweepInterrupted):
        sw.run_sweep(plan, tmp_path / "out", jobs=1, progress=stop_at_start)
    data = sw.read_sweep(tmp_path / "out" / "sweep.h5")
    assert len(data.axes[0][2]) == 4100 and data.axes[0][2][-1] == "100"
    assert data.arrays["status"].shape == (4100,)
    assert (tmp_path / "out" / "summary.csv").read_text().count("\n") == 4101


def test_format_1_sweep_files_still_read_and_plot(tmp_path):
    v1 = Path(__file__).parent / "data" / "sweep_v1.h5"  # written by foldopt 0.1.0 (format 1.1)
    data = sw.read_sweep(v1)
    assert data.version == (1, 1) and data.name == "cheap"
    assert [a[0] for a in data.axes] == ["material.gamma0", "fold.mode"]
    assert data.axes[1][2] == ("natural", "uniform") and data.axes[1][1] is None
    assert data.arrays["status"].tolist() == [[1, 1], [1, 1]]
    assert data.beta_left.shape == (2, 2, 41)
    res = runner.invoke(app, ["plot-sweep", str(v1), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "sweep_rulings.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- compact sweeps
# (issue 17: one row of sweep.h5 per point, the full result file only when asked)


@pytest.mark.parametrize("overrides", [["fold.mode=natural"], ["fold.mode=uniform"],
                                       ["fold.mode=natural", "basis.degree=auto"]])
def test_compact_row_is_the_full_results_row(spec_file, overrides):
    """The compact path (no baseline configuration, no 3-D crease) gives the numbers of
    pipeline.run to the bit, from the spec's start and from a warm start."""
    from foldopt.pipeline import run
    from foldopt.sweep.compact import solve_row

    spec = sw.plan_sweep(spec_file, ["material.K=10"], overrides=overrides).points[0].spec
    for warm in (None, {"tau": [0.01, 0.0, 0.0], "gamma": [1.4, 0.01, 0.0]}):
        full, row = sw.PointRow.from_result(run(spec, warm=warm)), solve_row(spec, warm=warm)
        for name in sw.PointRow.__dataclass_fields__:
            if name != "solve_seconds":
                np.testing.assert_array_equal(getattr(row, name), getattr(full, name),
                                              err_msg=name)


@pytest.fixture(scope="module")
def compact_cold(spec_file, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("compact") / "out"
    res = sweep(spec_file, *GRID, "--jobs", "1", "--cold", "--compact", "--out", out)
    assert res.exit_code == 0, res.output
    return out


def test_compact_sweep_has_the_full_sweeps_numbers(serial_cold, compact_cold):
    assert not list(compact_cold.glob("*=*.h5"))  # no point files
    assert (compact_cold / "points.sqlite").is_file()
    ref, got = sw.read_sweep(serial_cold / "sweep.h5"), sw.read_sweep(compact_cold / "sweep.h5")
    assert got.compact and not ref.compact and got.beta_left is None
    assert set(got.arrays) == set(ref.arrays)
    assert list(got.arrays["file"].ravel()) == [""] * 6  # no point files
    for q in set(ref.arrays) - {"file"}:
        np.testing.assert_array_equal(got.arrays[q], ref.arrays[q], err_msg=q)
    for side, curves in (("left", ref.beta_left), ("right", ref.beta_right)):
        flat = curves.reshape(-1, curves.shape[-1])  # the band is the curves' range
        np.testing.assert_array_equal(got.band[side][0], flat.min(0))
        np.testing.assert_array_equal(got.band[side][1], flat.max(0))
        np.testing.assert_array_equal(ref.band[side][0], flat.min(0))
    with h5py.File(serial_cold / "sweep.h5") as f, h5py.File(compact_cold / "sweep.h5") as g:
        for name in ("tau_coeffs", "gamma_coeffs", "beta_left_min", "beta_right_max"):
            np.testing.assert_array_equal(g[name][()], f[name][()], err_msg=name)
        first = read_result(serial_cold / "gamma0=1.0472_width=0.3.h5")
        assert g["tau_coeffs"][0, 0].tolist() == first.solution.tau_coeffs.tolist()
    rows = [line.split(",") for line in (compact_cold / "summary.csv").read_text().splitlines()]
    refs = [line.split(",") for line in (serial_cold / "summary.csv").read_text().splitlines()]
    drop = refs[0].index("seconds")
    for a, b in zip(rows[1:], refs[1:], strict=True):
        assert a[1] == "" and b[1].endswith(".h5")  # no file
        assert a[2:drop] == b[2:drop]  # every number but the time


def test_compact_resume_keep_and_changed_spec(spec_file, compact_cold, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(compact_cold, out)
    res = sweep(spec_file, *GRID, "--jobs", "1", "--cold", "--compact", "--out", out)
    assert res.exit_code == 0 and "6 kept from before" in res.output, res.output
    res = sweep(spec_file, *GRID, "--jobs", "1", "--compact", "--set", "solver.ftol=1e-10",
                "--out", out)
    assert res.exit_code == 2 and "solver.ftol: 1e-12 -> 1e-10" in " ".join(res.output.split())
    # --keep: these points get their full result file too (solved again, as it is missing)
    res = sweep(spec_file, *GRID, "--jobs", "1", "--cold", "--compact", "--keep",
                "gamma0=1.0472_*", "--out", out)
    assert res.exit_code == 0 and "3 kept from before" in res.output, res.output
    kept = sorted(p.name for p in out.glob("*=*.h5"))
    assert kept == ["gamma0=1.0472_width=0.3.h5", "gamma0=1.0472_width=0.4.h5",
                    "gamma0=1.0472_width=0.5.h5"]
    ref = sw.read_sweep(compact_cold / "sweep.h5").arrays["energy/total"]
    for name in kept:
        energy = read_result(out / name).energy.total
        assert energy in ref.ravel().tolist()
    with h5py.File(out / "sweep.h5") as f:
        files = [x.decode() for x in f["file"][()].ravel()]
    assert sorted(x for x in files if x) == kept
    res = runner.invoke(app, ["sweep", str(spec_file), *GRID, "--keep", "x*", "--out", str(out)])
    assert res.exit_code == 2 and "--compact" in res.output


def test_summaries_hold_the_ruling_band_and_coefficients(serial_cold):
    data = sw.read_sweep(serial_cold / "sweep.h5")
    assert data.version == (2, 2)
    curves = data.beta_left.reshape(-1, data.t.size)
    np.testing.assert_array_equal(data.band["left"][0], curves.min(0))
    np.testing.assert_array_equal(data.band["left"][1], curves.max(0))
    with h5py.File(serial_cold / "sweep.h5") as f:
        assert f["tau_coeffs"].shape == (2, 3, 3) and f["labels/sheet.width"].shape == (3,)
        np.testing.assert_array_equal(f["beta_left_min"][()], data.beta_left.min(-1))


# --------------------------------------------------------------------------- units, outcome
# (issue 14: a sweep varies a physical key; the flat outcome and the shape per point)

PHYSICAL = """\
name: pp
units: {length: mm}
crease: {kappa_g: 1/100, s: [0, 50*pi]}
sheet: {width: 50}
material: {name: polypropylene-0.25mm, gamma0: 90 deg}
fold: {mode: natural}
basis: {degree: 2, nodes: 16}
solver: {grid_points: 41}
"""


def test_axes_with_units(tmp_path):
    """A range or a comma list with units: a numeric axis in the unit of its first value;
    each point's spec has the physical value (K goes as 1 / thickness^3: B = E t^3 / 12
    (1 - nu^2) with the crease stiffness held)."""
    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)
    (axis,) = sw.plan_sweep(path, ["material.thickness=0.1mm:0.5mm:5"]).axes
    assert axis.unit == "mm" and axis.numbers == (0.1, 0.2, 0.3, 0.4, 0.5)
    assert axis.labels == ("0.1 mm", "0.2 mm", "0.3 mm", "0.4 mm", "0.5 mm")
    plan = sw.plan_sweep(path, ["material.thickness=0.1mm:0.5mm:5"])
    K = np.array([p.spec.material.K for p in plan.points])
    np.testing.assert_allclose(K * np.array(axis.numbers) ** 3, K[0] * 0.1**3, rtol=1e-12)
    mixed = sw.plan_sweep(path, ["material.thickness=0.1 mm,200um,0.03 cm"])
    assert mixed.axes[0].numbers == (0.1, 0.2, 0.3) and mixed.axes[0].unit == "mm"
    np.testing.assert_allclose([p.spec.material.K for p in mixed.points], K[:3], rtol=1e-12)
    angles = sw.plan_sweep(path, ["material.gamma0=80 deg:120 deg:3"])
    assert angles.axes[0].labels == ("80 deg", "100 deg", "120 deg")
    np.testing.assert_allclose([p.spec.material.gamma0 for p in angles.points],
                               np.radians([80, 100, 120]), rtol=1e-14)
    plain = sw.parse_grid("material.K=1:100:3")  # no unit: as before
    assert plain.unit is None and plain.numbers == (1.0, 50.5, 100.0)


@pytest.mark.parametrize("compact", [False, True])
def test_a_sweep_over_the_thickness_gives_its_energies_in_joules(tmp_path, compact):
    """One model energy unit is ``B / 2``, and ``B = E t^3 / 12 (1 - nu^2)`` changes with
    the thickness: the energies of a sweep with units compare in joules only. Each point
    records ``energy_scale`` (sweep 2.2), checked here against ``B / 2`` from the
    material's numbers (polypropylene: E = 1.5 GPa, nu = 0.42), and the summary's joules
    are the energies times it; the figure's energy panel is in joules (mJ)."""
    import csv

    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)
    out = tmp_path / "out"
    res = sweep(path, "--grid", "material.thickness=0.2mm:0.4mm:2", "--jobs", "1",
                "--out", out, *(["--compact"] if compact else []))
    assert res.exit_code == 0, res.output
    assert " mJ), reduction" in res.output or " µJ), reduction" in res.output
    data = sw.read_sweep(out / "sweep.h5")
    assert data.version == (2, 2)
    t = np.array([0.2e-3, 0.4e-3])
    half_b = 0.5 * 1.5e9 * t**3 / (12 * (1 - 0.42**2))
    np.testing.assert_allclose(data.arrays["energy_scale"], half_b, rtol=1e-12)
    rows = list(csv.DictReader((out / "summary.csv").open()))
    for row, scale in zip(rows, half_b, strict=True):
        assert float(row["energy_total_J"]) == pytest.approx(
            float(row["energy_total"]) * scale, rel=1e-12)
        assert float(row["baseline_total_J"]) == pytest.approx(
            float(row["baseline_total"]) * scale, rel=1e-12)
    unit, name = data.energy_unit()
    np.testing.assert_allclose(data.energy("energy/total"),
                               data.arrays["energy/total"] * half_b / unit, rtol=1e-12)
    from foldopt.plots_sweep import axis_figure
    from foldopt.report.sweep_page import _map_values
    from foldopt.units import energy_unit

    joules = data.arrays["energy/total"] * half_b
    assert (unit, name) == energy_unit(float(joules.max()))
    fig = axis_figure(data, 0)
    assert fig.axes[0].get_title() == f"total energy ({name})"
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), joules / unit,
                               rtol=1e-12)
    np.testing.assert_allclose(_map_values(data, "energy/total"), joules / unit, rtol=1e-12)


def test_a_nondimensional_sweep_has_no_joules(tmp_path):
    import csv

    from foldopt.plots_sweep import axis_figure

    path = tmp_path / "nd.yaml"
    path.write_text("crease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.5}\n"
                    "material: {K: 20, gamma0: pi/2}\nbasis: {degree: 2, nodes: 16}\n"
                    "solver: {grid_points: 41}\n")
    res = sweep(path, "--grid", "material.K=10,20", "--jobs", "1", "--compact",
                "--out", tmp_path / "out")
    assert res.exit_code == 0, res.output
    data = sw.read_sweep(tmp_path / "out" / "sweep.h5")
    assert np.isnan(data.arrays["energy_scale"]).all() and data.energy_unit() is None
    np.testing.assert_array_equal(data.energy("energy/total"), data.arrays["energy/total"])
    rows = list(csv.DictReader((tmp_path / "out" / "summary.csv").open()))
    assert [r["energy_total_J"] for r in rows] == ["", ""]
    assert axis_figure(data, 0).axes[0].get_title() == "total energy"


@pytest.mark.parametrize(("grid", "words"), [
    ("material.thickness=0.1mm:0.5kg:3", "unknown unit 'kg'"),
    ("material.thickness=0.1mm:0.5GPa:3", "the ends are a length and a pressure"),
    ("material.thickness=0.1mm:0.5mm:x", "the count 'x' of start:stop:count must be an integer"),
    ("material.thickness=0.1mm:0.5mm:2000000", "a sweep has at most"),
    ("material.thickness=0.1 mm,100um", "repeated value '0.1 mm'"),
])
def test_axes_with_bad_units_exit_2(tmp_path, grid, words):
    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)
    res = sweep(path, "--grid", grid, "--out", tmp_path / "out")
    assert res.exit_code == 2, res.output
    assert words in " ".join(res.output.split()) and not (tmp_path / "out").exists()


def test_compact_sweep_with_units_end_to_end(tmp_path):
    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)
    out = tmp_path / "out"
    res = sweep(path, "--grid", "material.thickness=0.2mm:0.4mm:2", "--compact", "--jobs", "1",
                "--out", out)
    assert res.exit_code == 0, res.output
    data = sw.read_sweep(out / "sweep.h5")
    assert data.units == {"material.thickness": "mm"}
    assert data.axes[0][2] == ("0.2 mm", "0.4 mm") and data.axes[0][1].tolist() == [0.2, 0.4]
    assert data.axis_label(0) == "material.thickness (mm)"
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[5] == "material.thickness"
    assert not data_points(out)  # compact: no point files
    res = runner.invoke(app, ["plot-sweep", str(out / "sweep.h5"), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["info", str(out / "sweep.h5")])
    assert "a compact sweep: no result file per point" in " ".join(res.output.split())
    info = json.loads(runner.invoke(app, ["info", str(out / "sweep.h5"), "--json"]).stdout)
    assert info["compact"] is True and info["result_files"] == 0
    plan = sw.plan_sweep(path, ["material.thickness=0.2mm:0.4mm:2"])
    assert list(plan.stems()) == ["thickness=0.2mm", "thickness=0.4mm"]  # no space


def data_points(folder: Path) -> list[Path]:
    return sorted(folder.glob("*=*.h5"))


def test_outcome_and_shape_per_point(spec_file, tmp_path):
    """Each row says what the point folds into (a soft crease, K = 1, relaxes flat) and
    its shape numbers: a full sweep's rows are its result files' Result.status and
    shape_summary() (read back from the files), a compact sweep's rows the same."""
    import csv

    rows = {}
    for mode in ("full", "compact"):
        out = tmp_path / mode
        res = sweep(spec_file, "--set", "fold.mode=natural", "--grid", "material.K=1,100",
                    "--jobs", "1", "--cold", "--out", out, *(["--compact"] * (mode == "compact")))
        assert res.exit_code == 0, res.output
        text = " ".join(res.output.split())  # the progress lines and the end say "flat"
        assert "K=1: done (relaxes flat), E = " in text and "K=100: done, E = " in text
        assert "2 of 2 points done (1 of them relax flat)" in text
        with open(out / "summary.csv", newline="") as f:
            rows[mode] = list(csv.DictReader(f))
    info = runner.invoke(app, ["info", str(tmp_path / "full" / "sweep.h5")])
    assert "2 done (1 of them relax flat), 0 not converged" in " ".join(info.output.split())
    summary = json.loads(runner.invoke(app, ["info", str(tmp_path / "full" / "sweep.h5"),
                                             "--json"]).stdout)
    assert (summary["done"], summary["flat"]) == (2, 1)
    page = tmp_path / "page.html"  # and the page's table of points
    assert runner.invoke(app, ["report", str(tmp_path / "full" / "sweep.h5"), "-o",
                               str(page)]).exit_code == 0
    assert page.read_text(encoding="utf-8").count("done (relaxes flat)") == 1
    names = ("gamma_min", "gamma_mean", "gamma_max", "tau_max_abs", "tau_max_abs_s")
    assert [r["outcome"] for r in rows["full"]] == ["flat", "folded"]
    for r in rows["full"]:
        result = read_result(tmp_path / "full" / r["file"])
        shape = result.shape_summary()
        assert r["outcome"] == shape["status"] and r["status"] == "done"
        assert [float(r[n]) for n in names] == [shape[n] for n in names]  # repr: exact
    for a, b in zip(rows["compact"], rows["full"], strict=True):
        assert [a[n] for n in ("outcome", *names)] == [b[n] for n in ("outcome", *names)]
    data = sw.read_sweep(tmp_path / "compact" / "sweep.h5")
    assert data.arrays["outcome"].tolist() == ["flat", "folded"]
    flat = data.arrays["outcome"] == "flat"  # filtering out the flat points
    assert (data.arrays["gamma_max"][flat] <= 0.002).all()
    assert (data.arrays["gamma_mean"][~flat] > 0.5).all()
    # the figures: the flat point marked on the maps, and left out of the rulings (a
    # flat sheet has no rulings; its beta is whatever the optimizer stopped at)
    from foldopt.plots_sweep import axis_figure, rulings_spread_figure

    full = sw.read_sweep(tmp_path / "full" / "sweep.h5")
    labels = axis_figure(full, 0).axes[0].get_legend_handles_labels()[1]
    assert "relaxes flat" in labels
    rulings = rulings_spread_figure(full)
    beta_axes = rulings.axes[0]
    assert beta_axes.get_legend_handles_labels()[1] == ["left (1 points)", "right (1 points)"]
    assert "1 points that relax flat left out" in rulings._suptitle.get_text()
    folded = full.beta_left.reshape(-1, full.beta_left.shape[-1])[~flat.reshape(-1)]
    spread = rulings.axes[1].lines[0].get_ydata()
    np.testing.assert_allclose(spread, folded.max(0) - folded.min(0), atol=0)  # one curve: 0


def test_drawn_crease_is_read_relative_to_the_spec(tmp_path, monkeypatch):
    """crease.curve.file is relative to the spec file, as for foldopt solve, whatever the
    working folder (the plan checks each point's spec; the tasks carry the folder)."""
    import shutil

    from foldopt.spec import SpecError, apply_overrides, parse_spec

    root = Path(__file__).resolve().parents[1] / "configs"
    (tmp_path / "spec" / "shapes").mkdir(parents=True)
    shutil.copy(root / "drawn_points.yaml", tmp_path / "spec")
    shutil.copy(root / "shapes" / "wave_points.csv", tmp_path / "spec" / "shapes")
    monkeypatch.chdir(tmp_path)  # no shapes/ here
    plan = sw.plan_sweep(Path("spec") / "drawn_points.yaml", ["material.K=5,10"])
    assert plan.base_dir == str(tmp_path / "spec")
    spec = parse_spec(apply_overrides(plan.base, plan.pairs(1)), base_dir=Path(plan.base_dir))
    assert spec.material.K == 10 and spec.crease.curve is not None
    with pytest.raises(SpecError, match=r"wave_points\.csv"):  # from the working folder
        parse_spec(plan.base)


def test_zipped_sweep_runs_with_warm_starts(spec_file, tmp_path):
    """A zipped sweep's point has one coordinate per axis (all equal): the warm-start
    search takes them (it was sized by the one dimension of the zip)."""
    out = tmp_path / "z"
    res = sweep(spec_file, "--zip", "--grid", "material.gamma0=pi/3,pi/2", "--grid",
                "sheet.width=0.3,0.4", "--jobs", "1", "--out", out)
    assert res.exit_code == 0, res.output
    assert "warm from gamma0=1.0472_width=0.3" in res.output
    assert sw.read_sweep(out / "sweep.h5").arrays["status"].tolist() == [1, 1]


# --------------------------------------------------------------------------- degree
# (issue 19: every sweep record carries the basis degree and its truncation error)

DEGREE_COLUMNS = ("degree", "degree_energy_error", "degree_energy_error_relative",
                  "degree_gamma_error", "degree_beta_error", "degree_converged")


def _csv_rows(folder: Path) -> list[dict[str, str]]:
    import csv

    with open(folder / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_degree_and_its_error_per_point(spec_file, tmp_path):
    """With ``basis.degree: auto`` each row holds the degree and the estimate its result
    file holds (read back through the result reader, not the sweep's records); a compact
    sweep's rows are the same, and keep them when resumed from its journal; a fixed
    degree has the degree and no estimate."""
    grid = ["--set", "fold.mode=natural", "--set", "basis.degree=auto",
            "--set", "basis.max_degree=8", "--grid", "sheet.width=0.3,0.5"]
    rows = {}
    for mode in ("full", "compact"):
        out = tmp_path / mode
        res = sweep(spec_file, *grid, "--jobs", "1", "--cold", "--out", out,
                    *(["--compact"] * (mode == "compact")))
        assert res.exit_code == 0, res.output
        rows[mode] = _csv_rows(out)
    for r in rows["full"]:
        study = read_result(tmp_path / "full" / r["file"]).degree
        assert study is not None and int(r["degree"]) == study.degree
        assert float(r["degree_energy_error"]) == study.energy_error  # repr: exact
        assert float(r["degree_energy_error_relative"]) == study.energy_error_relative
        assert float(r["degree_gamma_error"]) == study.gamma_error
        assert float(r["degree_beta_error"]) == study.beta_error
        assert r["degree_converged"] == ("true" if study.converged else "false")
    for a, b in zip(rows["compact"], rows["full"], strict=True):
        assert [a[c] for c in DEGREE_COLUMNS] == [b[c] for c in DEGREE_COLUMNS]
    data = sw.read_sweep(tmp_path / "compact" / "sweep.h5")
    assert data.version == (2, 2)
    assert data.arrays["degree"].tolist() == [float(r["degree"]) for r in rows["full"]]
    # resumed from the journal: the same rows
    res = sweep(spec_file, *grid, "--jobs", "1", "--cold", "--compact",
                "--out", tmp_path / "compact")
    assert res.exit_code == 0 and "2 kept from before" in res.output, res.output
    assert _csv_rows(tmp_path / "compact") == rows["compact"]
    # a fixed degree: the degree, and no estimate (empty cells, NaN in sweep.h5)
    out = tmp_path / "fixed"
    res = sweep(spec_file, "--grid", "sheet.width=0.3,0.5", "--jobs", "1", "--compact",
                "--out", out)
    assert res.exit_code == 0, res.output
    for r in _csv_rows(out):
        assert r["degree"] == "2" and all(r[c] == "" for c in DEGREE_COLUMNS[1:])
    assert np.isnan(sw.read_sweep(out / "sweep.h5").arrays["degree_converged"]).all()
    # foldopt info of the summaries says it too
    res = runner.invoke(app, ["info", str(out / "sweep.h5")])
    assert res.exit_code == 0 and "basis degree 2 (fixed: no estimate" in res.output
    res = runner.invoke(app, ["info", str(tmp_path / "compact" / "sweep.h5"), "--json"])
    degrees = [int(r["degree"]) for r in rows["full"]]
    unconverged = sum(r["degree_converged"] == "false" for r in rows["full"])
    assert json.loads(res.output)["degree"] == {"min": min(degrees), "max": max(degrees),
                                                "estimated": 2, "not_converged": unconverged}


def test_a_point_not_converged_in_degree_is_said(spec_file, tmp_path):
    """A degree cap too low for the tolerance: the row says ``false``, the progress line
    and the end of the sweep say it in words."""
    out = tmp_path / "out"
    res = sweep(spec_file, "--set", "fold.mode=natural", "--set", "basis.degree=auto",
                "--set", "basis.max_degree=8", "--set", "solver.tolerance=1e-9",
                "--grid", "sheet.width=0.5", "--jobs", "1", "--out", out)
    assert res.exit_code == 0, res.output
    (row,) = _csv_rows(out)
    assert row["degree"] == "8" and row["degree_converged"] == "false"
    text = " ".join(res.output.split())
    assert "degree 8 (not converged in degree)" in text
    assert "1 of the finished points did not converge in degree (width=0.5;" in text
    # a cap of one degree would give no estimate at all: refused
    res = sweep(spec_file, "--set", "basis.degree=auto", "--set", "basis.max_degree=4",
                "--grid", "sheet.width=0.5", "--out", tmp_path / "cap")
    assert res.exit_code == 2 and "basis.max_degree: must be an integer >= 8" in res.output
    assert not (tmp_path / "cap").exists()


def test_journal_rows_without_degree_numbers_read_them_as_nan(tmp_path):
    """A journal row written before the degree numbers (a shorter ``numbers`` blob)
    resumes with NaN there, and a new row round-trips them."""
    import sqlite3

    from foldopt.sweep.journal import Journal
    from foldopt.sweep.records import DEGREE_NUMBERS, ENERGY_PARTS, PointRow

    row = PointRow(converged=True, message="", energy=dict.fromkeys(ENERGY_PARTS, 1.0),
                   baseline=dict.fromkeys(ENERGY_PARTS, 2.0), reduction=0.5,
                   gamma_min=1.0, gamma_max=1.5, upsilon_min=0.1, iterations=3,
                   evaluations=4, solve_seconds=0.5, tau_coeffs=np.zeros(3),
                   gamma_coeffs=np.ones(3), beta_left=np.ones(5), beta_right=np.ones(5),
                   gamma_mean=1.2, tau_max_abs=0.3, tau_max_abs_s=0.4, degree=7.0,
                   degree_energy_error=1e-5, degree_energy_error_relative=1e-6,
                   degree_gamma_error=1e-4, degree_beta_error=2e-4, degree_converged=1.0,
                   energy_scale=1e-3)
    journal = Journal(tmp_path)
    journal.start("base", clear=True)
    journal.add(0, "a", "spec", 1.0, row)
    ((_, _, _, back),) = journal.rows()
    assert [getattr(back, n) for n in DEGREE_NUMBERS] == [7.0, 1e-5, 1e-6, 1e-4, 2e-4, 1.0]
    assert back.energy_scale == 1e-3
    journal.close()
    db = sqlite3.connect(tmp_path / "points.sqlite")
    blob = db.execute("SELECT numbers FROM points").fetchone()[0]
    db.close()
    # before the energy scale (sweep 2.2), and before the degree numbers too
    for cut, gone in ((1, ["energy_scale"]), (1 + len(DEGREE_NUMBERS),
                                              [*DEGREE_NUMBERS, "energy_scale"])):
        db = sqlite3.connect(tmp_path / "points.sqlite")
        db.execute("UPDATE points SET numbers = ?", (blob[: -8 * cut],))
        db.commit()
        db.close()
        journal = Journal(tmp_path)
        ((_, _, _, old),) = journal.rows()
        journal.close()
        assert all(math.isnan(getattr(old, n)) for n in gone)
        assert all(getattr(old, n) == getattr(row, n) for n in DEGREE_NUMBERS
                   if n not in gone)
    assert old.tau_max_abs_s == 0.4


def test_format_2_0_sweep_files_still_read(serial_cold, tmp_path):
    """A 2.0 summary (no degree datasets) reads, without degree arrays, and plots."""
    import shutil

    old = tmp_path / "sweep.h5"
    shutil.copy(serial_cold / "sweep.h5", old)
    with h5py.File(old, "r+") as f:
        for name in DEGREE_COLUMNS:
            del f[name]
        f.attrs["format_version_minor"] = 0
    data = sw.read_sweep(old)
    assert data.version == (2, 0) and not set(DEGREE_COLUMNS) & set(data.arrays)
    res = runner.invoke(app, ["plot-sweep", str(old), "--out", str(tmp_path / "fig")])
    assert res.exit_code == 0, res.output


def test_summary_csv_writes_whole_number_axes_as_given(tmp_path):
    """``creases.count=2,3`` is a count: the table says 2 and 3, not 2.0 and 3.0; a
    number axis given with decimals keeps them."""
    import csv

    from foldopt.sweep.records import Records
    from foldopt.sweep.summaries import write_summary_csv

    spec = Path(__file__).resolve().parents[1] / "configs" / "curved_pleat.yaml"
    plan = sw.plan_sweep(spec, ["creases.count=2,3", "material.gamma0=1.5,2.0"])
    write_summary_csv(tmp_path / "s.csv", plan, Records(plan))
    with open(tmp_path / "s.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["creases.count"] for r in rows] == ["2", "2", "3", "3"]
    assert [r["material.gamma0"] for r in rows] == ["1.5", "2.0", "1.5", "2.0"]


def test_dry_run_checks_the_folder_and_the_sheets_as_the_run_does(tmp_path):
    """``--dry-run`` refuses the folder the run would refuse (not empty, not a sweep),
    and names the points whose sheet cannot exist (the run records them as failed);
    a sweep of one point says "1 point"."""
    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)  # a 100 mm radius: a 120 mm side folds back on itself
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("x")
    res = sweep(path, "--grid", "sheet.width=40mm,60mm", "--dry-run", "--out", mine)
    assert res.exit_code == 2 and "the folder is not empty and is not a foldopt sweep" in \
        " ".join(res.output.split())
    res = sweep(path, "--grid", "sheet.width=80mm,120mm", "--dry-run", "--out",
                tmp_path / "new")
    assert res.exit_code == 0, res.output
    text = " ".join(res.stderr.split())
    assert "warning: width=120mm: sheet.width_left: the left edge self-intersects" in text
    assert "(lengths and s in model units: 1 model unit = " in text
    assert "1 of the points checked have a sheet that cannot exist" in text
    assert "width=80mm:" not in text and not (tmp_path / "new").exists()
    res = sweep(path, "--grid", "sheet.width=80mm", "--dry-run", "--out", tmp_path / "new")
    assert "1 point (sheet.width (1)), all specs valid" in res.stdout


def test_a_resumed_compact_sweep_has_the_joules_of_its_kept_points(tmp_path):
    """A compact sweep's journal rows written before sweep 2.2 hold no energy scale; the
    scale is the point's spec's (B / 2), so a resumed sweep has it for every point (the
    kept ones were NaN, and left out of every figure in joules)."""
    import sqlite3

    path = tmp_path / "pp.yaml"
    path.write_text(PHYSICAL)
    out = tmp_path / "out"
    args = ("--jobs", "1", "--compact", "--out", out)
    assert sweep(path, "--grid", "material.thickness=0.2mm,0.4mm", *args).exit_code == 0
    db = sqlite3.connect(out / "points.sqlite")
    for key, blob in db.execute("SELECT key, numbers FROM points").fetchall():
        db.execute("UPDATE points SET numbers = ? WHERE key = ?", (blob[:-8], key))
    db.commit()
    db.close()
    res = sweep(path, "--grid", "material.thickness=0.2mm,0.3mm,0.4mm", *args)
    assert res.exit_code == 0 and "2 kept from before" in res.output, res.output
    data = sw.read_sweep(out / "sweep.h5")
    t = np.array([0.2e-3, 0.3e-3, 0.4e-3])
    np.testing.assert_allclose(data.arrays["energy_scale"],
                               0.5 * 1.5e9 * t**3 / (12 * (1 - 0.42**2)), rtol=1e-12)
