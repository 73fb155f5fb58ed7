"""The journal of a compact sweep: one row per finished point, committed as it finishes.

A compact sweep (``foldopt sweep --compact``) writes no result file per
point; each finished point is one row of ``points.sqlite`` in the output
folder (SQLite, from Python's standard library), committed before the next
point is recorded. SQLite's transactions make every row whole or absent
whatever kills the process (write-ahead log, exclusive locking: no shared
memory file, so it also works on network file systems), which is what
resume needs; ``sweep.h5`` and ``summary.csv`` are then written from the
rows like those of a full sweep. The journal's layout is internal: read
``sweep.h5``.

Each row is keyed by the point's overrides (:meth:`~foldopt.sweep.plan.SweepPlan.key`,
with the point's index beside it), and the journal holds the base spec the
rows were solved with: a row is the point of a later run that has the same
overrides on the same base spec, whatever the grid around it (rows of points
that a changed grid no longer has stay, like the files of a full sweep).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from foldopt.sweep.records import DEGREE_NUMBERS, ENERGY_PARTS, SHAPE_NUMBERS, PointRow

JOURNAL_FILE = "points.sqlite"
#: SQLite's own files next to the journal while it is open or after a crash
JOURNAL_FILES = (JOURNAL_FILE, f"{JOURNAL_FILE}-wal", f"{JOURNAL_FILE}-journal")

#: the scalars after the energies, in the ``numbers`` blob (the shape numbers, then the
#: degree numbers, last: a row written without them reads them as NaN)
_SCALARS = ("reduction", "gamma_min", "gamma_max", "upsilon_min", "solve_seconds",
            *SHAPE_NUMBERS, *DEGREE_NUMBERS, "energy_scale")  # later ones: NaN in older rows
_ARRAYS = ("tau_coeffs", "gamma_coeffs", "beta_left", "beta_right")
_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS points (
    key TEXT PRIMARY KEY, idx INTEGER NOT NULL, start TEXT NOT NULL, seconds REAL NOT NULL,
    converged INTEGER NOT NULL, message TEXT NOT NULL, numbers BLOB NOT NULL,
    iterations INTEGER NOT NULL, evaluations INTEGER NOT NULL,
    {", ".join(f"{name} BLOB NOT NULL" for name in _ARRAYS)});
"""


class JournalError(Exception):
    """The journal cannot be opened or written (a full disk, a damaged file)."""


def _array(blob: bytes) -> np.ndarray:
    return np.frombuffer(blob, dtype="<f8").copy()


def _blob(values) -> bytes:
    return np.ascontiguousarray(values, dtype="<f8").tobytes()


class Journal:
    """``points.sqlite`` in ``folder``, opened for one run of a sweep."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / JOURNAL_FILE
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None)
            self.db.execute("PRAGMA locking_mode = EXCLUSIVE")
            self.db.execute("PRAGMA journal_mode = WAL")
            self.db.execute("PRAGMA synchronous = NORMAL")
            self.db.executescript(_SCHEMA)
        except sqlite3.Error as exc:
            raise JournalError(f"cannot open the sweep journal {self.path} ({exc})") from None

    def base(self) -> str | None:
        """The base spec the rows were solved with (``None``: no row yet)."""
        row = self.db.execute("SELECT value FROM meta WHERE key = 'base_yaml'").fetchone()
        return None if row is None else row[0]

    def count(self) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM points").fetchone()[0])

    def start(self, base_yaml: str, *, clear: bool) -> None:
        """Record the base spec of this run (``clear``: forget every row first)."""
        with self._transaction():
            if clear:
                self.db.execute("DELETE FROM points")
            self.db.execute("INSERT OR REPLACE INTO meta VALUES ('base_yaml', ?)", (base_yaml,))

    def rows(self, keys: list[str] | None = None
             ) -> Iterator[tuple[str, str, float, PointRow]]:
        """``(key, start, seconds, row)`` of every recorded point (or of those ``keys``)."""
        query = ("SELECT key, start, seconds, converged, message, numbers, iterations, "
                 f"evaluations, {', '.join(_ARRAYS)} FROM points")
        if keys is None:
            cursor = self.db.execute(query)
        else:
            cursor = self.db.execute(query + f" WHERE key IN ({', '.join('?' * len(keys))})",
                                     keys)
        for key, start, seconds, converged, message, numbers, its, evs, *arrays in cursor:
            values = _array(numbers)
            energy = dict(zip(ENERGY_PARTS, values[0:4].tolist(), strict=True))
            baseline = dict(zip(ENERGY_PARTS, values[4:8].tolist(), strict=True))
            scalars = values[8:].tolist()
            scalars += [float("nan")] * (len(_SCALARS) - len(scalars))
            scalars = dict(zip(_SCALARS, scalars, strict=True))
            row = PointRow(converged=bool(converged), message=message, energy=energy,
                           baseline=baseline, iterations=int(its), evaluations=int(evs),
                           **scalars, **dict(zip(_ARRAYS, map(_array, arrays), strict=True)))
            yield key, start, float(seconds), row

    def add(self, index: int, key: str, start: str, seconds: float, row: PointRow) -> None:
        """Record a finished point (committed when this returns)."""
        numbers = [*(row.energy[p] for p in ENERGY_PARTS),
                   *(row.baseline[p] for p in ENERGY_PARTS),
                   *(getattr(row, name) for name in _SCALARS)]
        values = (key, index, start, seconds, int(row.converged), row.message, _blob(numbers),
                  row.iterations, row.evaluations,
                  *(_blob(getattr(row, name)) for name in _ARRAYS))
        with self._transaction():
            self.db.execute(f"INSERT OR REPLACE INTO points VALUES ({', '.join('?' * 13)})",
                            values)

    def _transaction(self):
        return _Transaction(self)

    def close(self) -> None:
        try:
            self.db.close()
        except sqlite3.Error:
            pass


class _Transaction:
    """``BEGIN`` ... ``COMMIT`` (``ROLLBACK`` on any exception, interrupts included)."""

    def __init__(self, journal: Journal) -> None:
        self.db, self.path = journal.db, journal.path

    def __enter__(self) -> None:
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.Error as error:
            raise JournalError(f"cannot write the sweep journal {self.path} ({error})") from None

    def __exit__(self, kind, exc, tb) -> bool:
        try:
            self.db.execute("COMMIT" if kind is None else "ROLLBACK")
        except sqlite3.Error as error:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise JournalError(f"cannot write the sweep journal {self.path} ({error})") from None
        if isinstance(exc, sqlite3.Error):
            raise JournalError(f"cannot write the sweep journal {self.path} ({exc})") from None
        return False
