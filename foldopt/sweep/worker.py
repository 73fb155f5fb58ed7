"""Solving one point: what runs in this process, in worker processes or on Dask workers.

Everything here is module level and takes plain data, so it pickles: a
:class:`PointTask` goes out, a :class:`PointOutcome` comes back. A point
that cannot be solved never raises: the message comes back instead.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from foldopt.result import Result
from foldopt.spec import Spec, SpecError, apply_overrides, parse_spec
from foldopt.sweep.records import WARM_KEYS, PointRow


@dataclass(frozen=True)
class PointOutcome:
    """What a worker sends back: a result (or a compact row), or why there is none."""

    result: Result | None
    error: str | None
    start: str
    seconds: float
    row: PointRow | None = None

    @property
    def failed(self) -> bool:
        return self.result is None and self.row is None


@dataclass(frozen=True)
class PointTask:
    """One point to solve: the base spec and the overrides that make the point.

    ``warm`` is a finished neighbour's ``{"from": stem, "tau": [...], "gamma":
    [...]}``; ``skip`` names the fields a warm start must not set (those the
    sweep varies); ``compact`` asks for a :class:`PointRow` instead of a result.
    """

    base: Mapping[str, Any]
    pairs: Sequence[tuple[str, Any]]
    name: str
    warm: Mapping[str, Any] | None = None
    skip: tuple[str, ...] = ()
    compact: bool = False
    #: the spec file's folder (relative file names in the spec are read from there)
    base_dir: str | None = None
    #: the points of the whole sweep: the processes of a large one take the compiled
    #: kernel from their first point (:func:`foldopt.kernel.expect_evaluations`)
    points: int = 1


#: A low estimate of a point's evaluations (warm-started points of the quarter circle take
#: 40-100): a sweep of COMPILED_AFTER / EVALUATIONS_PER_POINT = 25 points or more
#: switches every process to the compiled kernel at once. (At 20, the 50 points it took,
#: the paper's 42-point K / gamma0 study spent 10.4-11.5 s of CPU where it now spends
#: 6.9-7.6 s, three runs each: ``docs/dev/performance.md``.)
EVALUATIONS_PER_POINT = 40


def _warm_for(spec: Spec, warm: Mapping[str, Any] | None,
              skip: Sequence[str]) -> dict[str, Any] | None:
    """The part of a neighbour's solution this point's mode may start from."""
    keys = [k for k in WARM_KEYS[spec.fold.mode] if k not in skip and k in (warm or {})]
    if not keys:
        return None
    return {"from": warm["from"], **{k: warm[k] for k in keys}}  # type: ignore[index]


def run_task(task: PointTask) -> PointOutcome:
    """Solve one :class:`PointTask` (never raises for a point that cannot be solved)."""
    from foldopt.kernel import expect_evaluations

    t0 = time.perf_counter()
    try:
        spec = parse_spec(apply_overrides(task.base, task.pairs), default_name=task.name,
                          base_dir=None if task.base_dir is None else Path(task.base_dir))
    except SpecError as exc:  # a combination of values the plan did not check
        return PointOutcome(None, f"invalid spec: {exc}", "spec", time.perf_counter() - t0)
    with expect_evaluations(task.points * EVALUATIONS_PER_POINT):
        out = solve_point(spec, _warm_for(spec, task.warm, task.skip), compact=task.compact)
    return dataclasses.replace(out, seconds=time.perf_counter() - t0)


def solve_point(spec: str | Spec, warm: Mapping[str, Any] | None = None, *,
                compact: bool = False) -> PointOutcome:
    """Solve one point given as a :class:`~foldopt.spec.Spec` or its resolved YAML.

    ``warm`` = ``{"from": stem, "tau": [...], "gamma": [...]}`` starts from a
    neighbour's solution; if that start is infeasible the spec's own start is
    used instead, and ``start`` says which one was. The result's ``spec_yaml``
    is always the point's own spec, and its baseline (the planar-uniform fold
    at the spec's start fold angle) does not depend on the warm start.
    ``compact`` returns a :class:`PointRow` instead of the full result.
    Never raises for a point that cannot be solved: the message comes back.
    """
    from foldopt.crease import SheetError
    from foldopt.optimize import InfeasibleStartError

    t0 = time.perf_counter()
    try:
        spec_yaml = spec if isinstance(spec, str) else None
        if isinstance(spec, str):
            from foldopt.spec import spec_from_yaml

            spec = spec_from_yaml(spec, source="<sweep point>")
        solve = _solver(compact)
        start, out = "spec", None
        coeffs = {k: v for k, v in (warm or {}).items() if k in ("tau", "gamma")}
        if coeffs:
            try:
                out = solve(spec, warm=coeffs)
                start = f"warm from {warm['from']}"  # type: ignore[index]
            except InfeasibleStartError:
                start = f"spec (warm start from {warm['from']} infeasible)"  # type: ignore[index]
        if out is None:
            out = solve(spec)
        seconds = time.perf_counter() - t0
        if compact:
            return PointOutcome(None, None, start, seconds, row=out)
        if spec_yaml is not None:  # the point's own text, as given
            out = dataclasses.replace(out, spec_yaml=spec_yaml)
        return PointOutcome(out, None, start, seconds)
    except (SheetError, InfeasibleStartError, SpecError) as exc:
        return PointOutcome(None, str(exc), "spec", time.perf_counter() - t0)
    except Exception as exc:  # one point must not stop the sweep
        return PointOutcome(None, f"{type(exc).__name__}: {exc}", "spec",
                            time.perf_counter() - t0)


def _solver(compact: bool):
    if compact:
        from foldopt.sweep.compact import solve_row

        return solve_row
    from foldopt.pipeline import run

    return run


def worker_init(parent: int) -> None:
    """Worker processes: leave Ctrl-C to the parent, and exit if it dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
