"""The output folder of a sweep: its lock, its leftovers, and the point files in it.

- :func:`folder_lock`: one sweep at a time writes into a folder (``flock`` on
  ``.sweep.lock``, never following a link and never taking a folder or a
  device for the lock file).
- :func:`remove_stale_temporaries`: the temporary files of writes that were
  killed half-way, and nothing else (only regular files named like the
  temporaries of the files this sweep writes).
- :func:`check_folder`: an ``--out`` folder that is not empty must be a
  foldopt sweep (nothing of the user's is ever overwritten or deleted).
- :func:`finished_result`, :func:`existing_result`, :func:`write_point`: a
  point's result file, read back whole for resume (or found to be of another
  spec: :func:`spec_changes` says what changed), and written atomically.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from foldopt import paths
from foldopt.result import Result
from foldopt.sweep.axes import SweepError
from foldopt.sweep.plan import Point, SweepPlan
from foldopt.sweep.summaries import SUMMARY_FILE, SWEEP_FILE

LOCK_FILE = ".sweep.lock"

#: A temporary file of :func:`foldopt.paths.atomic_path` (``.NAME.<random>.tmp``).
_TEMPORARY = paths.TEMPORARY


@contextlib.contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Refuse a second sweep writing into the same folder at the same time."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    path = out / LOCK_FILE
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags | os.O_NONBLOCK, 0o644)
    except OSError as exc:
        raise SweepError(_not_a_lock(path, exc)) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise SweepError(f"{path} is not a regular file, so it is not foldopt's lock "
                             f"file: remove it and run again")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SweepError(f"another sweep is writing into {out} (lock {path}); "
                             f"wait for it or choose another --out") from None
        yield
    finally:
        os.close(fd)


def _not_a_lock(path: Path, exc: OSError) -> str:
    if path.is_symlink():
        return (f"{path} is a symbolic link, not foldopt's lock file (a sweep never "
                f"follows it): remove the link and run again")
    if path.is_dir():
        return f"{path} is a folder, not foldopt's lock file: remove it and run again"
    return f"cannot open the lock file {path} ({exc.strerror or exc})"


def _is_regular_file(path: Path) -> bool:
    """A regular file itself (a link to one is not)."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def temporaries(out: Path, plan: SweepPlan) -> list[Path]:
    """The temporary files of this sweep's writes in ``out`` (left by a killed run)."""
    found = []
    stems: set[str] | None = None
    for path in out.glob(".*.tmp"):
        match = _TEMPORARY.fullmatch(path.name)
        if match is None or not _is_regular_file(path):
            continue
        name = match["name"]
        if name not in (SWEEP_FILE, SUMMARY_FILE):
            if not name.endswith(".h5"):
                continue
            if stems is None:  # only when there is a candidate: O(points) once
                stems = set(plan.stems())
            if name[:-3] not in stems:
                continue
        found.append(path)
    return found


def remove_stale_temporaries(out: Path, plan: SweepPlan) -> int:
    """Remove the temporary files of writes that were killed half-way; their number."""
    removed = 0
    for path in temporaries(out, plan):
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed += 1
    return removed


def finished_result(point: Point, path: Path) -> Result | None:
    """The point's result if ``path`` reads back whole and solves this point's spec."""
    return existing_result(point, path)[0]


def write_point(result: Result, point: Point, start: str, path: Path) -> None:
    """Write a point's result file (atomically), saying which point and start it is."""
    from foldopt.store import write_result

    meta = dict(result.metadata)
    meta["sweep_point"] = point.stem
    meta["sweep_start"] = start
    write_result(dataclasses.replace(result, metadata=meta), path)


def _is_foldopt_file(path: Path) -> bool:
    """A regular file whose HDF5 header says it is foldopt's (result or sweep)."""
    import h5py

    from foldopt import h5format

    if not _is_regular_file(path):
        return False
    try:
        with h5py.File(path, "r") as f:
            return h5format.file_type(f.attrs).startswith("foldopt-")
    except (OSError, RuntimeError, ValueError):
        return False


def check_folder(out: Path, plan: SweepPlan) -> None:
    """Refuse an ``--out`` folder that is not empty and not a foldopt sweep.

    A sweep's folder holds ``sweep.h5``; a sweep killed before writing it (or
    on a disk too full for it) holds only its lock, its temporaries and point
    files of this plan, each a foldopt file. Anything else is the user's.
    """
    from foldopt.sweep.summaries import is_sweep_file

    if not out.is_dir():
        return
    names = sorted(os.listdir(out))
    if not names or is_sweep_file(out / SWEEP_FILE):
        return
    from foldopt.sweep.journal import JOURNAL_FILES

    ours = {p.name for p in temporaries(out, plan)} | {LOCK_FILE, *JOURNAL_FILES}
    points: set[str] | None = None
    foreign = []
    for name in names:
        if name in ours:
            continue
        if name.endswith(".h5") and _is_foldopt_file(out / name):
            if points is None:
                points = {f"{stem}.h5" for stem in plan.stems()}
            if name in points:
                continue
        foreign.append(name)
    if foreign:
        shown = ", ".join(repr(n) for n in foreign[:3]) + (" ..." if len(foreign) > 3 else "")
        raise SweepError(f"--out {out}: the folder is not empty and is not a foldopt sweep "
                         f"(no {SWEEP_FILE}; it holds {shown}); choose a new or empty folder")


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(data, dict):
        return {prefix: data}
    out: dict[str, Any] = {}
    for key, value in data.items():
        out.update(_flat(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


def _show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return "(none)" if value is None else str(value)


def spec_changes(old_yaml: str, new_yaml: str, *, limit: int = 4) -> str:
    """What differs between two resolved specs, e.g. ``solver.maxiter: 300 -> 7``."""
    import yaml

    try:
        old, new = _flat(yaml.safe_load(old_yaml)), _flat(yaml.safe_load(new_yaml))
    except yaml.YAMLError:
        return "the spec"
    changed = [f"{k}: {_show(old.get(k))} -> {_show(new.get(k))}"
               for k in sorted(set(old) | set(new), key=list({**old, **new}).index)
               if old.get(k) != new.get(k) and k != "name"]
    if not changed:
        return "the spec"
    more = f" and {len(changed) - limit} more" if len(changed) > limit else ""
    return "; ".join(changed[:limit]) + more


def existing_result(point: Point, path: Path) -> tuple[Result | None, str | None]:
    """``(result, None)`` if ``path`` is the point's whole result file; ``(None, spec)``
    if it is a whole result of another spec (which running the point would replace);
    ``(None, None)`` if there is no whole result there."""
    from foldopt.store import ResultFileError, read_result

    if not path.is_file():
        return None, None
    try:
        result = read_result(path)
    except ResultFileError:
        return None, None
    if result.spec_yaml == point.spec_yaml:
        return result, None
    return None, result.spec_yaml


def replaced_message(out: Path, plan: SweepPlan, conflicts: list[tuple[int, str]]) -> str:
    """Why a sweep refuses to run over point files of another spec, and what to do."""
    from foldopt.sweep.summaries import read_header

    header = read_header(out / SWEEP_FILE)
    k, old = conflicts[0]
    if header is not None and header[0] != plan.base_yaml:
        what = spec_changes(header[0], plan.base_yaml)
    else:
        what = spec_changes(old, plan.points[k].spec_yaml)
    n = len(conflicts)
    files = f"{n} finished point files" if n != 1 else "a finished point file"
    return (f"--out {out} holds {files} of another spec ({what}) that this sweep would "
            f"replace: choose a new --out folder, or add --overwrite to replace them")
