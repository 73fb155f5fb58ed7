"""Convergence in the basis degree (``basis.degree: auto``, ``--check-degree``).

Independent checks: the planar-uniform closed form (``docs/geometry.md``: no
torsion, so the lowest degree is exact); a high-degree reference solve of the
narrow uniform sheet (the paper's width 0.05, whose torsion is a boundary layer
and converges slowly), which the reported estimate must bound.
"""

from __future__ import annotations

import math

import pytest

from foldopt.convergence import AUTO_DEGREES, degree_sequence
from foldopt.pipeline import run
from foldopt.spec import parse_spec


def quarter(width: float, **changes) -> dict:
    spec = {
        "crease": {"kappa_g": 1, "s": [0, "pi/2"]},
        "sheet": {"width": width},
        "material": {"K": 0, "gamma0": "pi/2"},
        "fold": {"mode": "uniform"},
        "basis": {"degree": "auto", "nodes": 64},
        "solver": {"grid_points": 101},
    }
    for key, value in changes.items():
        section, _, leaf = key.partition("__")
        spec[section][leaf] = value
    return spec


def test_the_degree_sequence():
    assert degree_sequence(AUTO_DEGREES[0], 32, auto=True, check=False) == [4, 8, 16, 32]
    assert degree_sequence(6, 32, auto=False, check=False) == [6]
    assert degree_sequence(6, 32, auto=False, check=True) == [6, 12]


def test_auto_stops_at_the_lowest_degree_on_the_planar_uniform_closed_form():
    """The planar-uniform fold (tau = 0, gamma = pi/2) of the wide quarter circle:
    E_B = (pi/2) tan(gamma/2)^2 [-ln(1 - w) + ln(1 + w)] = 4.62511 at w = 0.9, in
    every degree; auto reports the lowest with no error."""
    result = run(parse_spec(quarter(0.9, fold__mode="fixed")))
    exact = (math.pi / 2) * (-math.log(0.1) + math.log(1.9))
    assert result.energy.total == pytest.approx(exact, rel=1e-6)
    study = result.degree
    assert study is not None and study.auto and study.converged
    assert study.degree == AUTO_DEGREES[0]
    assert study.energy_error == 0.0 and study.gamma_error == 0.0 and study.beta_error == 0.0


@pytest.fixture(scope="module")
def narrow_reference():
    """The narrow sheet at degree 48: far past where the tests look."""
    return run(parse_spec(quarter(0.05, basis__degree=48))).energy.total


def test_auto_on_the_narrow_sheet_is_within_its_tolerance_and_its_estimate_bounds_the_error(
        narrow_reference):
    tolerance = 2e-3
    result = run(parse_spec(quarter(0.05, solver__tolerance=tolerance,
                                    solver__angle_tolerance=0.05)))
    study = result.degree
    assert study.converged and study.degree < 32, study
    true = abs(result.energy.total - narrow_reference) / narrow_reference
    assert true <= tolerance
    # the estimate (against twice the degree) is not smaller than the true error by more
    # than a small factor
    assert study.energy_error_relative >= true / 3, (study.energy_error_relative, true)


def test_a_degree_6_solve_of_the_narrow_sheet_reports_its_large_error(narrow_reference):
    """The paper's degree 6 on the narrow sheet is ~1 % off in energy: --check-degree says
    so (it is 0.96 % below planar-uniform where the converged answer is 2 %)."""
    result = run(parse_spec(quarter(0.05, basis__degree=6)), check_degree=True)
    study = result.degree
    assert not study.auto and study.degree == 6 and study.compared_with == 12
    assert not study.converged
    true = abs(result.energy.total - narrow_reference) / narrow_reference
    assert true > 5e-3
    assert study.energy_error_relative > true / 3


def test_auto_stops_at_a_closed_flat_sheet_and_says_why(tmp_path):
    """A closed crease that relaxes flat is the flat sheet, ``gamma = tau = 0``, at any
    degree; that is no start for the next degree (``gamma`` must be inside its bounds),
    which was refused as bad input ("the starting fold is infeasible: gamma = 0").
    The summary says why ``auto`` solved one degree only."""
    from typer.testing import CliRunner

    from foldopt.cli import app
    from foldopt.conventions import FLAT

    spec = {"crease": {"kappa_g": 1, "s": [0, "2*pi"], "closed": True},
            "sheet": {"width": 0.2}, "material": {"K": 1, "gamma0": "pi/2"},
            "fold": {"mode": "natural", "lobes": 2},
            "basis": {"degree": "auto", "nodes": 32}, "solver": {"grid_points": 41}}
    result = run(parse_spec(spec))
    assert result.status == FLAT and result.converged
    assert result.degree is None and result.basis_degree == AUTO_DEGREES[0]
    path = tmp_path / "flat.yaml"
    path.write_text(__import__("yaml").safe_dump(spec))
    out = CliRunner().invoke(app, ["solve", str(path), "-o", str(tmp_path / "flat.h5")])
    assert out.exit_code == 0, out.output
    assert (f"basis: degree {AUTO_DEGREES[0]} (auto, not raised: the sheet relaxes flat, "
            "at any degree)") in out.stdout


def test_auto_that_did_not_converge_at_its_first_degree_says_so(tmp_path):
    from typer.testing import CliRunner

    from foldopt.cli import app

    path = tmp_path / "short.yaml"
    path.write_text("crease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.5}\n"
                    "material: {K: 20, gamma0: pi/2}\nbasis: {degree: auto, nodes: 16}\n"
                    "solver: {maxiter: 3, grid_points: 41}\n")
    out = CliRunner().invoke(app, ["solve", str(path), "-o", str(tmp_path / "short.h5")])
    assert out.exit_code == 1, out.output
    assert (f"basis: degree {AUTO_DEGREES[0]} (auto, not raised: the solve did not "
            "converge at it)") in out.stdout


def test_the_study_keeps_every_degree_s_time_and_the_summary_sums_them(tmp_path):
    """The optimizer's seconds at each degree solved (result 2.2, ``/degree`` attribute
    ``seconds``): the reported degree's is the result's ``/optimizer`` time, and the
    summary adds their sum (a long auto solve said only the last degree's time)."""
    import io

    from rich.console import Console

    from foldopt.cli import print_summary
    from foldopt.store import read_result, write_result

    ended = []
    result = run(parse_spec(quarter(0.5, solver__grid_points=41)),
                 on_degree=lambda degree, sol: ended.append((degree, sol.seconds)))
    study = result.degree
    assert study is not None and len(study.seconds) == len(study.degrees) >= 2
    assert list(zip(study.degrees, study.seconds, strict=True)) == ended  # in order
    assert all(s > 0 for s in study.seconds)
    assert study.seconds[study.degrees.index(study.degree)] == result.optimizer.seconds
    back = read_result(write_result(result, tmp_path / "r.h5")).degree
    assert back.seconds == study.seconds
    out = io.StringIO()
    print_summary(result, "r.h5", Console(file=out, width=400))
    line = next(x for x in out.getvalue().splitlines() if x.startswith("optimizer:"))
    degrees = ", ".join(map(str, study.degrees))
    assert line.endswith(f"(at degree {study.degree}; every degree solved, {degrees}: "
                         f"{sum(study.seconds):.2f} s)")


def test_a_study_from_before_result_2_2_reads_without_seconds(tmp_path):
    import h5py

    from foldopt.store import read_result, write_result

    path = write_result(run(parse_spec(quarter(0.5, solver__grid_points=41))),
                        tmp_path / "r.h5")
    with h5py.File(path, "a") as f:
        del f["degree"].attrs["seconds"]
        f.attrs["format_version_minor"] = 1
    assert read_result(path).degree.seconds == ()


def test_auto_at_its_largest_degree_from_the_start_says_so(tmp_path):
    """Fixed fields of degree 8 with basis.max_degree 8: auto starts at its top and can
    raise nothing; the summary says that, not "the time limit came first"."""
    from typer.testing import CliRunner

    from foldopt.cli import app

    path = tmp_path / "top.yaml"
    path.write_text("crease: {kappa_g: 1, s: [0, pi/2]}\nsheet: {width: 0.3}\n"
                    "material: {K: 20, gamma0: pi/2}\n"
                    "fold: {mode: fixed, gamma: [1.5, 0, 0, 0, 0, 0, 0, 0, 0.001]}\n"
                    "basis: {degree: auto, max_degree: 8, nodes: 16}\n"
                    "solver: {grid_points: 41}\n")
    out = CliRunner().invoke(app, ["solve", str(path), "-o", str(tmp_path / "top.h5")])
    assert out.exit_code == 0, out.output
    assert "basis: degree 8 (auto, not raised: it is basis.max_degree)" in out.stdout
