"""Regression guard: the paper cases' energies must not move.

The pinned numbers in ``tests/data/paper_regression.csv`` are foldopt's own
output (its header gives the command that made them); they guard against
unnoticed change, they do not check correctness. The independent checks are
in test_geometry.py, test_energy.py and test_gradients.py.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from foldopt.cli import app

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "paper_regression.csv"


def _rows() -> list[dict]:
    lines = [line for line in DATA.read_text().splitlines() if not line.startswith("#")]
    return list(csv.DictReader(lines))


#: the optimizer's end point, not the energy evaluation, sets this tolerance
RTOL = 1e-6


@pytest.mark.parametrize("row", _rows(), ids=lambda row: row["case"])
def test_paper_case_energies(row, tmp_path):
    case, _, overrides = row["case"].partition("|")
    spec = ROOT / "configs" / "paper" / f"{case}.yaml"
    sets = [x for item in overrides.split(";") if item for x in ("--set", item)]
    result = CliRunner().invoke(app, ["solve", str(spec), "--json", "-o", str(tmp_path / "r.h5"),
                                      *sets])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["optimizer"]["success"]
    for key in ("bending_left", "bending_right", "crease", "total"):
        assert summary["energy"][key] == pytest.approx(float(row[key]), rel=RTOL, abs=1e-12), key
    assert summary["baseline"]["energy"]["total"] == pytest.approx(float(row["baseline_total"]),
                                                                   rel=1e-9)
    assert summary["reduction"] == pytest.approx(float(row["reduction"]), rel=RTOL, abs=1e-8)
