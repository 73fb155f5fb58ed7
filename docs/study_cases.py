"""What the study scripts (``closed_creases_study.py``, ``multi_crease_study.py``) share:
one solve of a spec mapping, timed, with its result or why it failed; a figure saved."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from foldopt.optimize import InfeasibleStartError
from foldopt.pipeline import run
from foldopt.result import Result
from foldopt.spec import parse_spec
from foldopt.store import read_result, write_result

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


#: where :func:`solve` keeps each result, and whether it reads them back (``--reuse``)
STORE: dict = {"dir": None, "reuse": False}


def _stored(label: str, mapping: dict, base_dir: Path) -> Path | None:
    """The file of the result of ``mapping`` in ``STORE["dir"]``: named by the label and
    a hash of the spec mapping and of the bytes of the curve file it names, so that a
    changed spec or a redrawn curve is solved again."""
    if STORE["dir"] is None:
        return None
    h = hashlib.sha256(yaml.safe_dump(mapping, sort_keys=True).encode())
    curve = (mapping.get("crease") or {}).get("curve")
    if isinstance(curve, dict) and curve.get("file"):
        h.update((base_dir / curve["file"]).read_bytes())
    slug = re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")
    return Path(STORE["dir"]) / f"{slug}-{h.hexdigest()[:10]}.h5"


def _commit() -> str:
    """The commit of this checkout (with ``+`` if it has changes), or ``""``."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=False).stdout.strip()
    try:
        head = git("rev-parse", "--short", "HEAD")
        return head + ("+" if head and git("status", "--porcelain", "--", "foldopt") else "")
    except OSError:
        return ""


def _keep(path: Path, record: dict) -> None:
    """Write ``record`` (and the commit that solved it) beside ``path``, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({**record, "commit": _commit()}))
    os.replace(tmp, path.with_suffix(".json"))


def _kept(path: Path) -> dict | None:
    """The record beside ``path``, or None (none, or unreadable: solved again)."""
    try:
        kept = json.loads(path.with_suffix(".json").read_text())
    except (OSError, ValueError):
        return None
    if "error" not in kept and not path.exists():
        return None
    return kept


def solve(label: str, mapping: dict, base_dir: Path = ROOT / "configs") -> Case:
    """Solve the spec ``mapping`` (files named in it relative to ``base_dir``); print one
    line on how it ended.

    With ``STORE["dir"]`` set, the result is also written there, with its wall time
    beside it (``.json``; for a failed solve the ``.json`` alone, with the message);
    with ``STORE["reuse"]`` a result already there for the same mapping is read back
    instead of solved again (a study interrupted after an hour of solves resumes where
    it stopped). The results are those of the code that solved them: its commit is in
    the ``.json`` and printed when a result is read back."""
    spec = parse_spec(mapping, default_name=label, base_dir=base_dir)
    path = _stored(label, mapping, base_dir)
    kept = _kept(path) if path is not None and STORE["reuse"] else None
    if kept is not None:
        by = f" by {kept['commit']}" if kept.get("commit") else ""
        if "error" in kept:  # a failed solve is kept too: its message and time
            case = Case(label, None, kept["seconds"], kept["error"])
            print(f"  {label}: FAILED after {case.seconds:.0f} s (read back from "
                  f"{path.with_suffix('.json').name}, solved{by}): {case.error}", flush=True)
            return case
        result = read_result(path)
        case = Case(label, result, kept["seconds"])
        print(f"  {label}: {result.status}, E = {result.energy.total:.4f} (read back from "
              f"{path.name}; solved{by} in {case.seconds:.0f} s)", flush=True)
        return case
    t = time.perf_counter()
    try:
        result = run(spec)
    except InfeasibleStartError as exc:
        case = Case(label, None, time.perf_counter() - t, str(exc))
        if path is not None:
            _keep(path, {"seconds": case.seconds, "error": case.error})
        print(f"  {label}: FAILED after {case.seconds:.0f} s: {case.error}", flush=True)
        return case
    case = Case(label, result, time.perf_counter() - t)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_result(result, path)
        _keep(path, {"seconds": case.seconds})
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
