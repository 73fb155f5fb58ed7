"""Running a sweep: resume, schedule with warm starts, collect, summarise, stop cleanly.

:func:`run_sweep` keeps the points whose result file reads back whole with
the point's spec, then solves the rest in snake order, each from its
nearest finished neighbour, on a :class:`~foldopt.sweep.executors.Backend`.
The parent writes every file (one writer per folder, under the lock;
workers need no shared file system; no orphaned worker can write into a
folder a resumed sweep uses). On Ctrl-C / SIGTERM, or when a Dask cluster
goes away, the finished points and the summaries are written and
:class:`SweepInterrupted` is raised; running points are abandoned.
"""

from __future__ import annotations

import fnmatch
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from foldopt.sweep.axes import SweepError
from foldopt.sweep.executors import Backend, ClusterLost, DaskBackend, default_jobs, open_backend
from foldopt.sweep.folder import check_folder, folder_lock, remove_stale_temporaries
from foldopt.sweep.plan import SweepPlan
from foldopt.sweep.records import DONE, PointRecord, PointRow, Records, SweepReport
from foldopt.sweep.stores import FileStore, JournalStore, StoreError
from foldopt.sweep.summaries import SUMMARY_FILE, SWEEP_FILE, write_summary_csv, write_sweep_h5
from foldopt.sweep.warm import Neighbours, snake_order, warm_start
from foldopt.sweep.worker import PointOutcome, PointTask

ProgressCallback = Callable[[str, PointRecord | None, SweepReport], None]

#: How long to wait for a point before asking the backend whether it is still alive (s).
POLL_SECONDS = 1.0


class SweepInterrupted(Exception):
    """The sweep was interrupted (or its cluster was lost); the finished points are written."""

    def __init__(self, report: SweepReport) -> None:
        super().__init__("interrupted")
        self.report = report


class _Run:
    """The state of one run of a sweep into a folder."""

    def __init__(self, plan: SweepPlan, out: Path, *, warm: bool, compact: bool,
                 keep: set[int], progress: ProgressCallback | None,
                 summary_interval: float) -> None:
        self.plan, self.out, self.warm, self.compact = plan, out, warm, compact
        self.progress, self.summary_interval = progress, summary_interval
        self.t_begin = time.perf_counter()
        self.store = JournalStore(plan, out, keep) if compact else FileStore(plan, out)
        self.keep = keep
        self.records = Records(plan, compact=compact)
        self.report = SweepReport(plan=plan, out=out, records=self.records, executor="",
                                  seconds=0.0)
        self.neighbours = Neighbours(plan.size, len(plan.coords(0)))  # zip: one per axis
        swept = {a.key for a in plan.axes}
        self.skip = tuple(k for k in ("tau", "gamma") if f"fold.{k}" in swept)
        self.inflight: dict = {}
        self.pending: list[int] = []
        self.last_write = self.write_cost = 0.0

    # ---------------------------------------------------------------- resume

    def resume(self, overwrite: bool) -> None:
        """Keep the finished points; refuse to replace points solved with another spec
        unless ``overwrite``."""
        refusal = self.store.resume(self._fill, overwrite)
        if refusal is not None:
            raise SweepError(refusal)
        order = snake_order(self.plan.shape) if not self.plan.zipped else range(self.plan.size)
        self.pending = [int(k) for k in order if not self.records.is_finished(int(k))]

    def _fill(self, k: int, row: PointRow, *, start: str, seconds: float,
              resumed: bool = False) -> None:
        self.records.fill(k, row, start=start, seconds=seconds, resumed=resumed,
                          file=not self.compact or k in self.keep)
        if row.converged:
            self.neighbours.add(k, self.plan.coords(k))

    # ---------------------------------------------------------------- running

    def _task(self, k: int) -> PointTask:
        warm = None
        if self.warm:
            near = self.neighbours.nearest(self.plan.coords(k))
            if near is not None:
                warm = warm_start(self.plan.stem(near), *self.records.coeffs.get(near))
        return PointTask(base=self.plan.base, pairs=self.plan.pairs(k), name=self.plan.name,
                         warm=warm, skip=self.skip, compact=self.compact and k not in self.keep,
                         base_dir=self.plan.base_dir, points=self.plan.size)

    def _collect(self, backend: Backend, future) -> None:
        k = self.inflight[future]
        outcome: PointOutcome = backend.outcome(future)
        if outcome.failed:
            self.records.fail(k, outcome.error or "unknown error", start=outcome.start,
                              seconds=outcome.seconds)
        else:
            try:
                row = self.store.save(k, outcome)
            except StoreError as exc:
                self.records.fail(k, str(exc), start=outcome.start, seconds=outcome.seconds)
            else:
                self._fill(k, row, start=outcome.start, seconds=outcome.seconds)
        del self.inflight[future]  # only now: an interrupt before this refreshes it
        self._emit("finished", self.records[k])
        self.write_summaries()

    def execute(self, backend: Backend) -> SweepReport:
        self.report.executor = backend.label
        abandon = True
        try:
            self.write_summaries(force=True)
            self._emit("start", None)
            while self.pending or self.inflight:
                while self.pending and len(self.inflight) < backend.window:
                    k = self.pending.pop(0)
                    self.inflight[backend.submit(self._task(k))] = k
                done = backend.wait(self.inflight, POLL_SECONDS)
                if not done:
                    backend.check()
                for future in done:
                    self._collect(backend, future)
            abandon = False
        except KeyboardInterrupt:
            self.report.interrupted = True
        except ClusterLost as exc:
            self.report.interrupted, self.report.stopped = True, str(exc)
        finally:
            backend.close(abandon=abandon)
            if self.report.interrupted:  # a point kept just before the signal counts
                unfinished = [k for k in self.inflight.values()
                              if not self.records.is_finished(k)]
                self.store.refresh(unfinished, self._fill)
            self.write_summaries(force=True)
            self.report.seconds = time.perf_counter() - self.t_begin
        if self.report.interrupted:
            raise SweepInterrupted(self.report)
        self._emit("end", None)
        return self.report

    # ---------------------------------------------------------------- output

    def _emit(self, event: str, record: PointRecord | None) -> None:
        self.report.seconds = time.perf_counter() - self.t_begin
        if self.progress is not None:
            self.progress(event, record, self.report)

    def write_summaries(self, force: bool = False) -> None:
        """``sweep.h5`` and ``summary.csv``: every ``summary_interval`` seconds, or at least
        twenty times as long as the last write took (a large sweep's summaries take a
        while: their cost stays a twentieth of the run), and whenever ``force``."""
        now = time.perf_counter()
        if not force and now - self.last_write < max(self.summary_interval,
                                                     20 * self.write_cost):
            return
        try:
            write_sweep_h5(self.out / SWEEP_FILE, self.plan, self.records)
            write_summary_csv(self.out / SUMMARY_FILE, self.plan, self.records)
        except OSError as exc:  # the points are safe; say so at the end
            self.report.summary_error = (f"could not write the summaries {SWEEP_FILE} / "
                                         f"{SUMMARY_FILE} in {self.out} "
                                         f"({exc.strerror or exc})")
        else:
            self.report.summary_error = ""
        self.last_write = time.perf_counter()
        self.write_cost = self.last_write - now


def _kept(plan: SweepPlan, patterns: Sequence[str]) -> set[int]:
    """The points whose stem matches one of ``patterns``."""
    if not patterns:
        return set()
    return {k for k, stem in enumerate(plan.stems())
            if any(fnmatch.fnmatchcase(stem, p) for p in patterns)}


def _prepare(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".foldopt-probe-"):
            pass
    except OSError as exc:
        raise SweepError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


def run_sweep(
    plan: SweepPlan,
    out: str | os.PathLike,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    warm: bool = True,
    progress: ProgressCallback | None = None,
    summary_interval: float = 2.0,
    dask_timeout: float = 30.0,
    overwrite: bool = False,
    compact: bool = False,
    keep: Sequence[str] = (),
) -> SweepReport:
    """Run (or resume) a sweep into the folder ``out``.

    Points whose result file reads back whole with the point's spec are kept;
    the rest are solved, each from its nearest finished neighbour if ``warm``.
    ``jobs`` = 1 solves in this process, more in that many worker processes;
    with ``scheduler`` (a Dask scheduler address) the points go to that
    cluster and ``jobs`` caps the points in flight (default: its threads);
    ``dask_timeout`` bounds the waits for the scheduler and for a worker.
    A folder that is not empty must be a foldopt sweep, and whole point files
    of another spec are not replaced, unless ``overwrite``. ``compact`` keeps
    each point as one row of a journal (:mod:`foldopt.sweep.journal`) instead
    of a result file, except the points whose stem matches a pattern of
    ``keep`` (``fnmatch``), which get their result file too.
    ``progress(event, record, report)`` is called with ``"start"``, then
    ``"finished"`` per point, and ``"end"``.

    Raises
    ------
    SweepError
        The folder cannot be written, is not a sweep's, holds results of
        another spec, another sweep holds it, or Dask is missing, unreachable
        or without workers (nothing has been solved or written).
    SweepInterrupted
        On Ctrl-C / SIGTERM, or when the Dask cluster goes away: the finished
        points and the summaries are written; running points are abandoned.
    """
    out = Path(out)
    backend = DaskBackend(scheduler, jobs, dask_timeout) if scheduler else None  # first
    try:
        if not overwrite:
            check_folder(out, plan)
        _prepare(out)
        with folder_lock(out):
            remove_stale_temporaries(out, plan)
            run = _Run(plan, out, warm=warm, compact=compact, keep=_kept(plan, keep),
                       progress=progress, summary_interval=summary_interval)
            try:
                run.resume(overwrite)
            except BaseException:
                run.store.close()
                raise
            if backend is None:
                n = jobs if jobs is not None else default_jobs()
                backend = open_backend(max(1, min(n, len(run.pending))), None, None,
                                       dask_timeout)
            running, backend = backend, None  # execute() closes it
            try:
                return run.execute(running)
            finally:
                run.store.close()
    finally:
        if backend is not None:  # refused before anything ran
            backend.close(abandon=True)

__all__ = ["DONE", "ProgressCallback", "SweepInterrupted", "run_sweep"]
