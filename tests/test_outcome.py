"""What a solve found: folded, flat or not converged, and the shape in numbers.

Issue 16 items 2 and 8: a sheet that relaxes flat (its fold angle pinned at the
optimizer's lower bound all along the crease) is named as such in the summary,
``--json`` and the result file; the summary gives the fold angle (min / mean /
max), the largest torsion and the crease's planar deviation.
"""

from __future__ import annotations

import dataclasses
import json
import math

import h5py
import numpy as np
import pytest
import yaml
from conftest import cheap_spec, make_quarter_circle_result
from typer.testing import CliRunner

from foldopt import conventions, optimize
from foldopt.cli import app
from foldopt.pipeline import run
from foldopt.result import FLAT, FOLDED, NOT_CONVERGED
from foldopt.spec import parse_spec
from foldopt.store import read_result, write_result

runner = CliRunner()


def _spec(K: float, **solver) -> dict:
    data = cheap_spec("natural")
    data["material"]["K"] = K
    data["solver"].update(solver)
    return data


@pytest.fixture(scope="module")
def flat_result():
    """A real solve that relaxes flat: a soft crease (K = 1) lets the sheet unfold."""
    return run(parse_spec(_spec(1)))


def test_bound_is_the_optimizers():
    assert conventions.GAMMA_BOUND == optimize.GAMMA_MARGIN
    assert conventions.FLAT_GAMMA > conventions.GAMMA_BOUND


def test_soft_crease_relaxes_flat(flat_result):
    r = flat_result
    assert r.converged  # the optimizer is happy ...
    assert r.status == FLAT  # ... but there is no fold
    gamma = r.solution.fields.gamma
    assert gamma.max() <= conventions.FLAT_GAMMA and gamma.min() >= 0.99 * optimize.GAMMA_MARGIN
    assert not r.solution.folded.any()
    assert r.baseline.folded.all() and r.baseline.flat is False


def test_stiff_crease_folds():
    r = run(parse_spec(_spec(20)))
    assert r.status == FOLDED and r.solution.folded.all()


def test_not_converged_wins():
    r = run(parse_spec(_spec(20, maxiter=1)))
    assert not r.converged and r.status == NOT_CONVERGED


def test_shape_closed_form():
    """The synthetic quarter circle: gamma = 1.3, tau = 0, a planar crease."""
    r = make_quarter_circle_result(gamma=1.3)
    shape = r.solution.shape()
    assert shape["gamma_min"] == pytest.approx(1.3)
    assert shape["gamma_mean"] == pytest.approx(1.3)
    assert shape["gamma_max"] == pytest.approx(1.3)
    assert shape["tau_max_abs"] == 0.0
    assert shape["planar_deviation_max"] < 1e-12
    # a fold angle varying as 1 + 0.2 s: the arc-length mean is 1 + 0.1 (s0 + s1)
    f = r.solution.fields
    tau = 0.05 * np.sin(4 * f.s)
    xyz = f.crease_xyz.copy()
    xyz[:, 2] = 0.1 * f.s  # a helix: it leaves its best-fit plane
    fields = dataclasses.replace(f, gamma=1 + 0.2 * f.s, tau=tau, crease_xyz=xyz)
    shape = dataclasses.replace(r.solution, fields=fields).shape()
    assert shape["gamma_mean"] == pytest.approx(1 + 0.1 * math.pi / 2, rel=1e-6)
    assert shape["gamma_max"] == pytest.approx(1 + 0.2 * math.pi / 2)
    assert shape["tau_max_abs"] == pytest.approx(0.05, rel=1e-4)
    assert shape["tau_max_abs_s"] == pytest.approx(math.pi / 8, abs=0.01)
    assert shape["planar_deviation_max"] > 1e-3


def test_status_and_shape_in_file_and_json(flat_result, tmp_path):
    path = write_result(flat_result, tmp_path / "flat.h5")
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == FLAT
        assert f["shape"].attrs["gamma_max"] == pytest.approx(flat_result.solution.shape()[
            "gamma_max"])
        assert set(f["shape"].attrs) == set(flat_result.solution.shape()) | {
            "tau_max_abs_crease"}  # format 2.1: which crease (0: the only one)
        assert f["shape"].attrs["tau_max_abs_crease"] == 0
    back = read_result(path)
    assert back.status == FLAT and "status" not in back.metadata
    summary = back.summary(str(path))
    assert summary["status"] == FLAT
    assert set(summary["shape"]) == {"gamma_min", "gamma_mean", "gamma_max", "tau_max_abs",
                                     "tau_max_abs_s", "tau_max_abs_crease",
                                     "planar_deviation_max"}
    assert back.shape_summary() == {"status": FLAT, **summary["shape"]}
    json.dumps(summary)


def test_cli_names_a_flat_outcome(tmp_path):
    spec = tmp_path / "soft.yaml"
    spec.write_text(yaml.safe_dump(_spec(1)))
    out = tmp_path / "soft.h5"
    result = runner.invoke(app, ["solve", str(spec), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "outcome: flat" in result.stdout and "no ruling field" in result.stdout
    assert "fold angle gamma min" in result.stdout and "largest torsion" in result.stdout
    assert "best-fit plane" in result.stdout
    result = runner.invoke(app, ["info", str(out), "--json"])
    summary = json.loads(result.stdout)
    assert summary["status"] == "flat"
    assert summary["shape"]["gamma_max"] <= conventions.FLAT_GAMMA
