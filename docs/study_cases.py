"""What the study scripts (``closed_creases_study.py``, ``multi_crease_study.py``) share:
one solve of a spec mapping, timed, with its result or why it failed; a figure saved."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from foldopt.optimize import InfeasibleStartError
from foldopt.pipeline import run
from foldopt.result import Result
from foldopt.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Case:
    """One solve: its label, its result (None: it failed) and why, and its wall time."""

    label: str
    result: Result | None
    seconds: float
    error: str = ""

    @property
    def converged(self) -> bool:
        return self.result is not None and self.result.converged


def solve(label: str, mapping: dict, base_dir: Path = ROOT / "configs") -> Case:
    """Solve the spec ``mapping`` (files named in it relative to ``base_dir``); print one
    line on how it ended."""
    spec = parse_spec(mapping, default_name=label, base_dir=base_dir)
    t = time.perf_counter()
    try:
        result = run(spec)
    except InfeasibleStartError as exc:
        case = Case(label, None, time.perf_counter() - t, str(exc))
        print(f"  {label}: FAILED after {case.seconds:.0f} s: {case.error}", flush=True)
        return case
    case = Case(label, result, time.perf_counter() - t)
    print(f"  {label}: {result.status}, E = {result.energy.total:.4f} ({case.seconds:.0f} s;"
          f" {result.optimizer.message})", flush=True)
    return case


def save(fig, path: Path) -> Path:
    """Write the matplotlib figure ``fig`` to ``path`` (100 dpi), close it, say so."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"wrote {path.relative_to(ROOT)}", flush=True)
    return path
