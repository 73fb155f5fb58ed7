"""The documentation a user reads: licence, changelog, the guide, the paper comparison.

Issue 16 item 11. The numbers of docs/paper-comparison.md must come from the
current code: its rows for the paper cases are checked against
tests/data/paper_regression.csv, which test_paper_regression.py checks
against real solves.
"""

from __future__ import annotations

import csv
import importlib.util
import re
import sys
from pathlib import Path

import pytest

from foldopt import h5format

ROOT = Path(__file__).resolve().parents[1]


def test_license_is_the_mit_licence_pyproject_names():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text()


def test_changelog_lists_the_current_file_formats():
    text = (ROOT / "CHANGELOG.md").read_text()
    for kind, label in ((h5format.RESULT, "Result file"), (h5format.SWEEP, "sweep summary")):
        major, minor = kind.version
        assert re.search(rf"{label} {major}\.{minor}\b", text), (label, kind.version)


def test_user_docs_hold_no_developer_logs():
    """Benchmarks and robustness logs live in docs/dev/, the guide explains the words."""
    user = sorted((ROOT / "docs").glob("*.md"))
    assert not any(p.name in {"performance.md", "robustness.md"} for p in user)
    for p in user:
        assert "benchmarks/bench_" not in p.read_text() or p.name == "sweep.md", p
    guide = (ROOT / "docs" / "guide.md").read_text()
    for word in ("upsilon", "planar-uniform", "edge of regression", "outcome", "reduction",
                 "shape", "flat"):
        assert word in guide, word
    assert "docs/guide.md" in (ROOT / "README.md").read_text()


def _pinned() -> dict[str, dict[str, float]]:
    lines = [line for line in (ROOT / "tests" / "data" / "paper_regression.csv").read_text()
             .splitlines() if not line.startswith("#")]
    return {row["case"]: {k: float(v) for k, v in row.items() if k != "case"}
            for row in csv.DictReader(lines)}


def test_paper_comparison_numbers_are_the_current_codes():
    text = (ROOT / "docs" / "paper-comparison.md").read_text()
    rows = {line.split("|")[1].strip(): line.split("|")[3] for line in text.splitlines()
            if line.startswith("| Sec.") or line.startswith("| Fig.")}
    pinned = _pinned()

    def row(prefix: str) -> str:
        hits = [v for k, v in rows.items() if k.startswith(prefix)]
        assert len(hits) == 1, prefix
        return hits[0]

    for prefix, case in (("Sec. 4.1, Fig. 5", "sec41_fig05_width090_uniform"),
                         ("Sec. 4.1, Fig. 7", "sec41_fig07_width005_uniform")):
        p = pinned[case]
        assert f"{100 * p['reduction']:.2f} %" in row(prefix)
        numbers = [float(x) for x in re.findall(r"\d+\.\d+", row(prefix))]
        for key in ("total", "baseline_total"):
            assert any(abs(x - p[key]) <= 1e-5 * p[key] for x in numbers), (case, key)
    nat = pinned["sec42_fig09_natural"]
    assert f"total {nat['total']:.5f}" in row("Fig. 9")
    assert f"{100 * nat['reduction']:.2f} %" in row("Fig. 9")
    assert f"crease energy {nat['crease']:.4f}" in row("Fig. 9")
    assert f"{100 * pinned['sec43_fig10_cosine']['reduction']:.2f} %" in row("Fig. 10")
    assert (f"{100 * pinned['sec43_fig11_atan_variable_width']['reduction']:.2f} %"
            in row("Fig. 11"))
    # the K / gamma0 study (foldopt sweep configs/paper/sec42_K_gamma0_study.yaml): 12
    # or 13 of its 42 points relax flat. Which one depends on the run: a parallel sweep
    # warm-starts each point from the neighbour that finished first, and the point
    # K = 1, gamma0 = 0.375 pi ends either flat or at the iteration limit with the fold
    # angle at its bound (a cold solve of it stops at the limit, on this code and on
    # the code before several creases). Every other point converges.
    flat = int(re.search(r"(\d+) of 42 points relax to flat",
                         row("Sec. 4.2: a natural fold")).group(1))
    assert flat in (12, 13)
    stuck = row("Sec. 4.2: larger K").split("not converged:")[1].strip()
    assert stuck in ("none", "K = 1 / gamma0 = 0.375 pi", "K = 1 / gamma0 = 0.25 pi")


def _reproduce_module():
    spec = importlib.util.spec_from_file_location("reproduce_paper",
                                                  ROOT / "docs" / "reproduce_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _Study:
    """A ``foldopt sweep`` process that has written its summary and ended (exit 0)."""

    def __init__(self, args, **kwargs):
        out = Path(args[args.index("--out") + 1])
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.h5").write_bytes(b"")
        self.returncode = 0

    def communicate(self):
        return "41 of 42 points done", None

    def poll(self):
        return self.returncode


class _Pool:
    """A pool that runs each task at once, in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def apply_async(self, function, args=()):
        value = function(*args)
        return type("Done", (), {"get": lambda self: value})()


@pytest.mark.parametrize("update", [False, True])
def test_reproduce_paper_leaves_tracked_files_alone_unless_asked(update, tmp_path,
                                                                  monkeypatch):
    """Without --update-docs nothing under docs/ (version control) is written: neither
    a figure nor a small copy of one nor a table."""
    module = _reproduce_module()
    out = tmp_path / "runs" / "paper"
    monkeypatch.setattr(module, "OUT", out)
    monkeypatch.setattr(module, "CONVERGED", out / "converged")
    drawn, copies, written = [], [], []

    def draw(tasks, sweeps, pool):
        drawn.extend(str(folder) for _, folder, _, _ in tasks)
        drawn.extend(str(folder) for _, folder, _ in sweeps)
        return [Path(folder) / f"{Path(result).stem}_summary.png"
                for result, folder, _, _ in tasks]

    monkeypatch.setattr(module, "draw", draw)
    monkeypatch.setattr(module, "small_copy", lambda source, target: copies.append(str(target)))
    monkeypatch.setattr(module, "_pool", lambda jobs, fresh=True: _Pool())
    monkeypatch.setattr(module, "solve_all", lambda tasks, *a: {})
    monkeypatch.setattr(module, "claims", lambda out, study: [("claim", "paper", "foldopt")])
    monkeypatch.setattr(module, "degree_table", lambda: ["| c |"])
    monkeypatch.setattr(module, "experiments", lambda force, *a: (["| a |"], ["| b |"]))
    monkeypatch.setattr(module.subprocess, "Popen", _Study)
    monkeypatch.setattr(module, "update_docs", lambda tables: written.append(set(tables)))
    monkeypatch.setattr(sys, "argv", ["reproduce_paper.py", *(["--update-docs"] if update
                                                              else [])])
    module.main()
    docs = str(ROOT / "docs")
    assert drawn and not any(folder.startswith(docs) for folder in drawn)
    assert len(copies) == len(module.CASES)  # the summaries' small copies
    if update:
        assert all(c.startswith(docs) for c in copies)
        assert written == [{"claims", "degrees", "convergence", "variants"}]
    else:
        assert not any(c.startswith(docs) for c in copies) and not written
    assert (out / "comparison.md").is_file()
    assert (out / "converged" / module.STUDY / "sweep.h5").is_file()  # both studies ran


def test_reproduce_paper_stops_on_a_failed_study(tmp_path, monkeypatch):
    """A study that ends with an error other than a point not converging (exit 2 here),
    or writes no summary, stops the script, naming it; nothing after it runs."""
    module = _reproduce_module()
    out = tmp_path / "runs" / "paper"
    monkeypatch.setattr(module, "OUT", out)
    monkeypatch.setattr(module, "CONVERGED", out / "converged")

    class Failed(_Study):
        def __init__(self, args, **kwargs):
            self.returncode = 2

    monkeypatch.setattr(module.subprocess, "Popen", Failed)
    monkeypatch.setattr(module, "solve_all", lambda tasks, *a: {})
    monkeypatch.setattr(module, "draw", lambda *a: pytest.fail("drew after a failed study"))
    monkeypatch.setattr(sys, "argv", ["reproduce_paper.py"])
    with pytest.raises(SystemExit, match=r"the K / gamma0 study into .* failed \(exit 2"):
        module.main()


def test_multi_crease_study_page_is_complete():
    """docs/multi-crease.md names the command that makes it, every figure it shows
    exists, and every table the script writes into it is filled in."""
    text = (ROOT / "docs" / "multi-crease.md").read_text()
    assert "python docs/multi_crease_study.py --quick" in text
    assert (ROOT / "docs" / "multi_crease_study.py").exists()
    figures = re.findall(r"\]\((multi-crease/[^)]+\.png)\)", text)
    assert figures
    for fig in figures:
        assert (ROOT / "docs" / fig).is_file(), fig
    tables = re.findall(r"<!-- table:([\w-]+) -->\n(.*?)\n<!-- /table -->", text, re.S)
    assert len(tables) >= 5
    for name, body in tables:
        assert body.startswith("| "), name


def test_whole_specs_shown_in_the_pattern_and_units_pages_are_valid():
    """The YAML blocks of docs/multi-crease.md and docs/units.md that are whole specs
    (they start with ``name:``) parse, so that a reader can copy them."""
    from foldopt.spec import spec_from_yaml

    blocks = []
    for page in ("multi-crease.md", "units.md"):
        text = (ROOT / "docs" / page).read_text()
        blocks += [b for b in re.findall(r"```yaml\n(.*?)```", text, re.S)
                   if b.startswith("name:")]
    assert any("creases:" in b and "units:" in b for b in blocks)
    for b in blocks:
        spec_from_yaml(b)
