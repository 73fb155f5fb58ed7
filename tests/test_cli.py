"""The command line, driven as a user would through typer's CliRunner."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from foldopt.cli import app

runner = CliRunner()

SMALL = """\
name: small
crease:
  kappa_g: 1
  s: [0, pi/2]
sheet:
  width: 0.6
material:
  K: 20
  gamma0: pi/2
fold:
  mode: uniform
basis:
  degree: 2
  nodes: 16
solver:
  grid_points: 41
"""


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    return path


def _no_traceback(result):
    text = result.output + (result.stderr or "")
    assert "Traceback" not in text, text


def test_solve_writes_result_and_prints_summary(spec, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["solve", str(spec)])
    assert result.exit_code == 0, result.output
    out = tmp_path / "runs" / "small.h5"
    assert out.is_file()
    for word in ("uniform", "bending left", "bending right", "crease", "total",
                 "planar-uniform", "reduction", "converged", "iterations", "upsilon",
                 str(out.relative_to(tmp_path))):
        assert word in result.stdout, word
    info = runner.invoke(app, ["info", str(out)])
    assert info.exit_code == 0
    # the same energies come back from the file
    for line in result.stdout.splitlines():
        if line.startswith("total"):
            assert line in info.stdout


def test_json_summary_and_overrides(spec, tmp_path):
    out = tmp_path / "k.h5"
    result = runner.invoke(app, ["solve", str(spec), "--json", "-o", str(out),
                                 "--set", "material.K=7", "--set", "fold.mode=natural",
                                 "--set", "sheet.width=0.5"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert set(summary) >= {"name", "output", "mode", "energy", "baseline", "reduction",
                            "optimizer"}
    assert summary["mode"] == "natural" and summary["output"] == str(out)
    assert set(summary["energy"]) == {"bending_left", "bending_right", "crease", "total"}
    assert set(summary["optimizer"]) == {"success", "message", "iterations", "evaluations",
                                         "seconds"}
    base = summary["baseline"]["energy"]["total"]
    assert summary["reduction"] == pytest.approx(1 - summary["energy"]["total"] / base)
    with h5py.File(out, "r") as f:
        spec_yaml = f.attrs["spec_yaml"]
        assert "K: 7" in spec_yaml and "natural" in spec_yaml and "0.5" in spec_yaml
        assert f["energy"].attrs["total"] == pytest.approx(summary["energy"]["total"])
    info = runner.invoke(app, ["info", str(out), "--json"])
    assert json.loads(info.stdout)["energy"] == summary["energy"]


@pytest.mark.parametrize(("override", "words"), [
    ("material.gamma0=4", ["material.gamma0"]),
    ("material.KK=4", ["material.KK", "did you mean"]),
    ("crease.kappa_g=__import__('os')", ["crease.kappa_g"]),
    ("sheet.width=1.5", ["sheet.width_left", "self-intersects", "s ="]),
    ("solver.margin=0.5", ["infeasible", "left"]),
    ("nonsense", ["KEY=VALUE"]),
])
def test_bad_input_exit_2_nothing_written(spec, tmp_path, override, words):
    out = tmp_path / "out" / "bad.h5"
    result = runner.invoke(app, ["solve", str(spec), "-o", str(out), "--set", override])
    assert result.exit_code == 2, result.output
    _no_traceback(result)
    for word in words:
        assert word in result.stderr, (word, result.stderr)
    assert result.stdout == ""
    assert not out.exists()
    assert not any(p.suffix in {".h5", ".tmp"} for p in tmp_path.rglob("*") if p.is_file()
                   and p.name != "small.yaml")


@pytest.mark.parametrize(("override", "where"), [
    ("materal.K=10", "--set materal.K=10: materal: unknown key"),
    ("material.gamma0=4", "--set material.gamma0=4: material.gamma0: must be in (0, pi)"),
    ("nonsense", "--set nonsense: expected KEY=VALUE"),
])
def test_override_problems_are_blamed_on_the_override(spec, tmp_path, override, where):
    result = runner.invoke(app, ["solve", str(spec), "-o", str(tmp_path / "a.h5"),
                                 "--set", "basis.degree=3", "--set", override])
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith(f"error: {where}"), result.stderr
    assert str(spec) not in result.stderr  # the spec file is not at fault


def test_missing_spec_and_bad_result_file(tmp_path):
    result = runner.invoke(app, ["solve", str(tmp_path / "absent.yaml")])
    assert result.exit_code == 2
    _no_traceback(result)
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    result = runner.invoke(app, ["info", str(bad)])
    assert result.exit_code == 2 and "not an HDF5 file" in result.stderr
    _no_traceback(result)


def test_unwritable_output_is_exit_2(spec, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["solve", str(spec), "-o", str(blocker / "sub" / "a.h5")])
    assert result.exit_code == 2
    assert "cannot write" in result.stderr
    _no_traceback(result)


def test_not_converged_is_exit_1_with_result_written(spec, tmp_path):
    out = tmp_path / "short.h5"
    result = runner.invoke(app, ["solve", str(spec), "-o", str(out), "--json",
                                 "--set", "solver.maxiter=1", "--set", "fold.mode=natural"])
    assert result.exit_code == 1, result.output
    assert json.loads(result.stdout)["optimizer"]["success"] is False
    with h5py.File(out, "r") as f:
        assert not f["optimizer"].attrs["success"]


def test_python_dash_m(spec, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "m.h5"
    proc = subprocess.run([sys.executable, "-m", "foldopt", "solve", str(spec), "-o", str(out),
                           "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["output"] == str(out)
    assert "matplotlib" not in proc.stderr


# ---------------------------------------------------------------------------
# Issue 16: output and message glitches a new user hit (items 7 and 10)
# ---------------------------------------------------------------------------


def test_piped_output_is_never_wrapped(spec, tmp_path):
    """Item 7: a log keeps one line per message, its numbers and paths whole."""
    out = tmp_path / ("a-folder-with-a-long-name-" * 3) / "and-a-long-result-file-name.h5"
    result = runner.invoke(app, ["solve", str(spec), "-o", str(out)])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert f"output: {out}" in lines
    assert any("iterations" in line and "evaluations" in line and " s" in line
               for line in lines)


@pytest.mark.parametrize("command", [[], ["solve"], ["info"], ["plot"], ["export"], ["sweep"]])
def test_help_shows_flags_as_flags(command):
    """Item 10: no ``--json <bool>``; the sweep's Dask hint keeps its ``[dask]``."""
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "<bool>" not in result.stdout
    assert "--help" in result.stdout
    if command == ["sweep"]:
        assert "pip install 'foldopt[dask]'" in result.stdout


@pytest.mark.parametrize(("override", "words"), [
    ("material.gamma0=90", ["material.gamma0", "radians", "90 degrees is pi/2"]),
    ("material.gamma0=135", ["3*pi/4"]),
    ("material.gamma0=90", ["or write 90 deg"]),
])
def test_degrees_get_a_hint(spec, tmp_path, override, words):
    result = runner.invoke(app, ["solve", str(spec), "-o", str(tmp_path / "a.h5"),
                                 "--set", override])
    assert result.exit_code == 2
    for word in words:
        assert word in result.stderr, (word, result.stderr)


def test_result_must_be_an_h5_file(spec, tmp_path):
    result = runner.invoke(app, ["solve", str(spec), "-o", str(tmp_path / "c.txt")])
    assert result.exit_code == 2
    assert "ending in .h5" in result.stderr
    assert list(tmp_path.iterdir()) == [spec]  # nothing written


def test_info_on_a_sweep_points_to_its_summary(spec, tmp_path):
    folder = tmp_path / "sw"
    result = runner.invoke(app, ["sweep", str(spec), "--grid", "material.gamma0=pi/3,pi/2",
                                 "--out", str(folder), "--jobs", "1", "-q"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["info", str(folder / "sweep.h5")])
    assert result.exit_code == 0, result.output
    assert "sweep summary" in result.stdout and "2 points" in result.stdout
    assert str(folder / "summary.csv") in result.stdout
    assert f"foldopt plot {folder / 'sweep.h5'}" in result.stdout
    info = json.loads(runner.invoke(app, ["info", str(folder / "sweep.h5"), "--json"]).stdout)
    assert info["summary_csv"] == str(folder / "summary.csv") and info["points"] == 2


def test_solve_progress_counts_every_solve_and_hides_non_folds():
    from foldopt.cli import SolveProgress

    progress = SolveProgress("solving a (natural)")
    for iteration, energy in [(1, 3.5), (2, 2.25), (1, 9.0), (2, math.nan)]:  # two solves
        progress(iteration, energy)
    assert progress.text == ("solving a (natural): 4 iterations, this iterate outside the "
                             "constraints")
    progress(3, 1.125)
    assert progress.text == "solving a (natural): 5 iterations, energy 1.125"


def test_summary_of_a_closed_crease_and_a_round_off_energy(real_small_result):
    """A closed crease's energy is compared with the planar-uniform fold's as a ratio
    (its "reduction" is a large negative number: that fold does not close); an energy
    part that is round-off of zero prints as 0."""
    import dataclasses
    import io

    from rich.console import Console

    from foldopt.cli import print_summary
    from foldopt.result import Energy

    base = real_small_result.baseline_energy
    tiny = dataclasses.replace(base, crease=2.6e-26 * base.total)
    assert tiny.shown()["crease"] == 0.0 and tiny.as_dict()["crease"] > 0
    assert tiny.shown()["total"] == tiny.total  # what is not round-off stays exact
    assert Energy(0.0, 0.0, 0.0).shown()["total"] == 0.0
    baseline = dataclasses.replace(real_small_result.baseline, energy=tiny)
    r = dataclasses.replace(real_small_result, closed=True, baseline=baseline)

    def summary(result) -> str:
        out = io.StringIO()
        print_summary(result, "x.h5", Console(file=out, width=400))
        return out.getvalue()

    text = summary(r)
    ratio = r.energy.total / tiny.total
    assert f"energy: {ratio:.3g} times the planar-uniform energy (a folded closed" in text
    assert "reduction" not in text and "e-26" not in text
    crease_row = next(line for line in text.splitlines() if line.startswith("crease "))
    assert crease_row.split()[-1] == "0"
    open_text = summary(real_small_result)
    assert f"reduction vs planar-uniform: {100 * real_small_result.reduction:.2f} %" in open_text


def test_summary_of_a_pattern_names_whose_basis_it_is(small_pleat_h5):
    pattern = runner.invoke(app, ["info", str(small_pleat_h5)])
    assert pattern.exit_code == 0, pattern.output
    line = next(x for x in pattern.stdout.splitlines() if x.startswith("basis:"))
    assert line.startswith("basis: crease 0's fields, degree 2 (fixed")
    assert line.endswith("the later creases' follow from them, crease by crease")
    assert "E share" in pattern.stdout  # the crease table (its columns: docs/multi-crease.md)


def test_messages_print_colons_as_they_are(spec):
    """Rich reads ``:100:`` as an emoji code; the consoles print text as it is."""
    result = runner.invoke(app, ["sweep", str(spec), "--grid", "sheet.width=1:30", "--dry-run"])
    assert result.exit_code == 2, result.output
    assert "e.g. 1:100:12" in result.stderr, result.stderr


@pytest.mark.parametrize("args", [["info", "{result}"], ["info", "{result}", "--json"],
                                  ["export", "{result}", "--mesh", "{tmp}/m.obj"]])
def test_a_closed_output_pipe_exits_141_not_1(real_small_result_h5, tmp_path, args):
    """``foldopt ... | head``: the reader closes the pipe; the exit code is 128 + SIGPIPE,
    as a shell reports it, not 1 (which says that a solve did not converge)."""
    import os
    import subprocess
    import sys

    from foldopt.cli_common import EXIT_CLOSED_PIPE

    read, write = os.pipe()
    os.close(read)  # closed before the command writes: its first line meets EPIPE
    try:
        done = subprocess.run(
            [sys.executable, "-m", "foldopt",
             *(a.format(result=real_small_result_h5, tmp=tmp_path) for a in args)],
            stdout=write, stderr=subprocess.PIPE, timeout=120, check=False)
    finally:
        os.close(write)
    assert done.returncode == EXIT_CLOSED_PIPE == 141, done.stderr
    assert b"Traceback" not in done.stderr


@pytest.mark.parametrize("converged", [True, False])
def test_a_fold_not_converged_in_degree_says_so_at_the_top(real_small_result, converged):
    """The outcome line (the first a user reads) and the page's header say when the
    degree study did not converge, not only the basis line further down."""
    import dataclasses
    import io
    from pathlib import Path

    from rich.console import Console

    from foldopt.cli import print_summary
    from foldopt.convergence import DegreeStudy
    from foldopt.report.result_page import header_html

    study = DegreeStudy(auto=True, degree=32, compared_with=16, degrees=(4, 8, 16, 32),
                        energies=(1.0, 0.99, 0.985, 0.984), energy_error=1e-4,
                        energy_error_relative=1e-4, gamma_error=3e-4, beta_error=0.013,
                        converged=converged, tolerance=1e-3, angle_tolerance=0.01)
    r = dataclasses.replace(real_small_result, degree=study)
    out = io.StringIO()
    print_summary(r, "x.h5", Console(file=out, width=400))
    outcome = next(x for x in out.getvalue().splitlines() if x.startswith("outcome:"))
    page = header_html(r, Path("x.h5"))
    if converged:
        assert outcome == "outcome: folded (converged)"
        assert "not converged in degree" not in page
    else:
        assert outcome.startswith("outcome: folded (converged), but not converged in degree")
        assert ">not converged in degree</span>" in page
    # a failed solve has no fold to converge in degree: neither says so (the page did)
    failed = dataclasses.replace(r, optimizer=dataclasses.replace(r.optimizer, success=False))
    out = io.StringIO()
    print_summary(failed, "x.h5", Console(file=out, width=400))
    assert "not converged in degree" not in out.getvalue()
    page = header_html(failed, Path("x.h5"))
    assert ">NOT converged</span>" in page and "not converged in degree" not in page


def test_the_largest_torsion_names_every_place_that_ties():
    """The quarter circle's torsion is as large at both ends, to 1e-5: the summary names
    both, where the largest grid value named the end the optimizer's last digits
    favoured (s = 0 on one machine, pi/2 on another)."""
    from foldopt.cli import _largest_at

    s = np.linspace(0.0, np.pi / 2, 201)
    tau = -1.00039 * np.cos(2 * s) * (1 + 7e-6 * s)  # ends -1.00039 and +1.00040
    assert _largest_at(s, tau) == [0.0, np.pi / 2]
    assert _largest_at(s, tau * (1 + 0.01 * s)) == [np.pi / 2]  # 1.6 % apart: one place
    peak = np.exp(-((s - 0.7) ** 2) / 0.01)  # a smooth peak: several grid points near
    assert _largest_at(s, peak) == [s[np.argmax(peak)]]
    loop = np.linspace(0.0, 2 * np.pi, 101)  # a closed crease: the last point is the first
    assert _largest_at(loop, 1 + np.cos(loop), closed=True) == [0.0]  # not 0 and 2 pi
    assert _largest_at(loop, 1 + np.cos(2 * loop), closed=True) == [0.0, loop[50]]
    # a stretch through s = 0 whose largest point is just before the seam: named there
    late = 1 + np.cos(loop + 0.07)
    assert _largest_at(loop, late, closed=True) == [float(loop[np.argmax(late[:-1])])]


def _solve_text(tmp_path, name: str, text: str, *args: str):
    """``foldopt solve`` of the spec ``text`` (written to ``name``.yaml) into ``tmp_path``."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return runner.invoke(app, ["solve", str(path), "-o", str(tmp_path / f"{name}.h5"),
                               "--force", *args])


def test_a_sheet_error_of_a_spec_with_units_says_its_numbers_are_model_units(tmp_path):
    result = _solve_text(tmp_path, "pp", "units: {length: mm, scale: 100 mm}\n"
                         "crease: {kappa_g: 1/100, s: [0, 50*pi]}\nsheet: {width: 200}\n"
                         "material: {name: polypropylene-0.25mm, gamma0: 90 deg}\n")
    assert result.exit_code == 2, result.output
    text = " ".join(result.stderr.split())
    assert "width 2 reaches past the local radius of curvature 1" in text
    assert text.endswith("(lengths and s in model units: 1 model unit = 100 mm)")


def test_a_solve_into_a_log_says_each_degree_as_it_ends(tmp_path):
    """No terminal, so no progress line: a solve over several degrees (auto) writes a
    line to stderr as each degree ends (a solve of minutes said nothing until the end);
    --quiet and a fixed degree do not."""
    text = ("crease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.5}\n"
            "material: {K: 20, gamma0: pi/2}\nbasis: {degree: auto, nodes: 16}\n"
            "solver: {grid_points: 41}\n")
    result = _solve_text(tmp_path, "auto", text)
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert lines and all(x.startswith("auto: degree ") and " solved, E = " in x
                         for x in lines), result.stderr
    degrees = [int(x.split()[2]) for x in lines]
    assert degrees == [4, 8, 16, 32, 64][:len(degrees)] and len(degrees) >= 2
    quiet = _solve_text(tmp_path, "auto", text, "--quiet")
    assert quiet.exit_code == 0 and quiet.stderr == ""
    fixed = _solve_text(tmp_path, "auto", text, "--set", "basis.degree=3")
    assert fixed.exit_code == 0 and fixed.stderr == ""


def test_the_optimizer_line_of_a_study_without_seconds(real_small_result):
    """A study read from a result 2.1 file has no seconds: no "every degree" clause."""
    import dataclasses
    import io

    from rich.console import Console

    from foldopt.cli import print_summary
    from foldopt.convergence import DegreeStudy

    study = DegreeStudy(auto=True, degree=8, compared_with=16, degrees=(4, 8, 16),
                        energies=(1.0, 0.99, 0.99), energy_error=0.0,
                        energy_error_relative=0.0, gamma_error=0.0, beta_error=0.0,
                        converged=True, tolerance=1e-3, angle_tolerance=0.01)
    for seconds, clause in (((), False), ((0.1, 0.2, 0.4), True)):
        out = io.StringIO()
        print_summary(dataclasses.replace(real_small_result,
                                          degree=dataclasses.replace(study, seconds=seconds)),
                      "x.h5", Console(file=out, width=400))
        line = next(x for x in out.getvalue().splitlines() if x.startswith("optimizer:"))
        assert ("every degree solved, 4, 8, 16: 0.70 s)" in line) == clause, line
