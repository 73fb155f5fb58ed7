"""Parameter sweeps: grids, resume, warm starts, executors (processes, Dask).

A sweep is a base spec and one or more axes, each a spec key (dotted path)
and a list of values. The axes form a cartesian grid (or, zipped, are paired
point by point). Every point is a full solve written as its own result file
(the contract's layout) in the output folder; ``sweep.h5`` and
``summary.csv`` summarise all points and are rewritten as points finish.

Flow, one module per step::

    axes       parse_grid / make_axis -> Axis        (syntax, sizes)
    plan       plan_sweep(spec, grids) -> SweepPlan  (points named and checked)
    run        run_sweep(plan, out)    -> SweepReport
      folder     lock, leftovers, resume check of each point's file
      warm       snake order, nearest finished neighbour
      executors  this process, ProcessPoolExecutor, Dask's Client.get_executor()
      worker     run_task() / solve_point(): one point, never raises
      records    PointRow per finished point, Records of all points
      summaries  sweep.h5 and summary.csv, written atomically by the parent

Nothing here prints: :mod:`foldopt.cli_sweep` shows progress from the
``progress`` callback of :func:`run_sweep`.
"""

from foldopt.sweep.axes import MAX_POINTS, Axis, SweepError, make_axis, parse_grid
from foldopt.sweep.executors import default_jobs
from foldopt.sweep.folder import LOCK_FILE, check_folder, finished_result
from foldopt.sweep.plan import SWEEP_KEYS, Point, SweepPlan, plan_sweep, read_sweep_spec
from foldopt.sweep.records import (
    DONE,
    FAILED,
    NOT_CONVERGED,
    PENDING,
    STATUS_CODES,
    WARM_KEYS,
    PointRecord,
    PointRow,
    Records,
    SweepReport,
)
from foldopt.sweep.run import ProgressCallback, SweepInterrupted, run_sweep
from foldopt.sweep.summaries import (
    CSV_COLUMNS,
    SUMMARY_FILE,
    SWEEP_FILE,
    SWEEP_FORMAT,
    SweepData,
    is_sweep_file,
    read_sweep,
    write_summary_csv,
    write_sweep_h5,
)
from foldopt.sweep.worker import PointOutcome, PointTask, solve_point

__all__ = [
    "CSV_COLUMNS",
    "DONE",
    "FAILED",
    "LOCK_FILE",
    "MAX_POINTS",
    "NOT_CONVERGED",
    "PENDING",
    "STATUS_CODES",
    "SUMMARY_FILE",
    "SWEEP_FILE",
    "SWEEP_FORMAT",
    "SWEEP_KEYS",
    "WARM_KEYS",
    "Axis",
    "Point",
    "PointOutcome",
    "PointRecord",
    "PointRow",
    "PointTask",
    "ProgressCallback",
    "Records",
    "SweepData",
    "SweepError",
    "SweepInterrupted",
    "SweepPlan",
    "SweepReport",
    "check_folder",
    "default_jobs",
    "finished_result",
    "is_sweep_file",
    "make_axis",
    "parse_grid",
    "plan_sweep",
    "read_sweep",
    "read_sweep_spec",
    "run_sweep",
    "solve_point",
    "write_summary_csv",
    "write_sweep_h5",
]
