"""The header every foldopt HDF5 file carries: its type and ``(major, minor)`` version.

One writer and one checker, shared by result files (:mod:`foldopt.store`)
and sweep summaries (:mod:`foldopt.sweep`), in the manner of OpenMC's
``filetype`` / ``version`` attributes:

- ``format``: the file type, ``"foldopt-result"`` or ``"foldopt-sweep"``;
- ``format_version``: the major version, an integer (the contract's name;
  a reader refuses a major version it does not know);
- ``format_version_minor``: the minor version, an integer (files written
  before minor versions existed have none: minor 0). A minor version only
  adds names (or corrects values that were wrong: result 2.1), so a reader of
  the same major version reads any minor.

The history of every version is in ``docs/contract.md`` and ``CHANGELOG.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


class FormatError(ValueError):
    """A file whose header says it is not of the expected type or version."""


@dataclass(frozen=True)
class FileType:
    """A kind of foldopt HDF5 file and the versions this foldopt writes and reads."""

    name: str
    version: tuple[int, int]
    #: the major versions this foldopt reads (the current one included)
    reads: tuple[int, ...]
    #: what to call the file in messages
    noun: str


RESULT = FileType("foldopt-result", (2, 1), reads=(1, 2), noun="foldopt result")
#: sweep summaries: 2.0 keeps the axis labels in ``/labels/<key>`` datasets (1.x: an
#: attribute, which HDF5 cannot make larger than 64 kB: about 4,000 labels)
SWEEP = FileType("foldopt-sweep", (2, 1), reads=(1, 2), noun="foldopt sweep summary")


def text(value: Any) -> str:
    """An HDF5 string attribute as ``str`` (h5py gives ``bytes`` for fixed-length ones)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def open_file(path: str | os.PathLike, error: type[Exception]) -> Any:
    """``path`` opened with h5py for reading, or ``error`` naming it: missing, not a
    regular file (a FIFO or a device is never opened: it would block), not HDF5 or
    truncated."""
    import h5py

    path = Path(path)
    if not path.exists():
        raise error(f"{path}: no such file")
    if not path.is_file():
        raise error(f"{path}: not a regular file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise error(f"{path}: not an HDF5 file or truncated ({exc})") from None


def write_header(attrs: Any, kind: FileType) -> None:
    """Write ``kind``'s type and current version into ``attrs`` (a file's root attributes)."""
    attrs["format"] = kind.name
    attrs["format_version"] = kind.version[0]
    attrs["format_version_minor"] = kind.version[1]


def file_type(attrs: Any) -> str:
    """The ``format`` attribute of ``attrs``, or ``""`` where it is missing or unreadable."""
    try:
        return text(attrs.get("format", ""))
    except (KeyError, OSError, TypeError, ValueError, RuntimeError):
        return ""


def _integer(attrs: Any, key: str, default: int | None) -> int | str | None:
    try:
        value = attrs.get(key, default)
    except (KeyError, OSError, TypeError, ValueError, RuntimeError):
        return "<unreadable>"
    if value is None:
        return None
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        return value if isinstance(value, (float, str)) else "?"
    return int(value)


def check_header(attrs: Any, kind: FileType, path: str | os.PathLike) -> tuple[int, int]:
    """The ``(major, minor)`` version of a file of type ``kind``; raises :class:`FormatError`
    naming ``path`` if it is another type or a major version this foldopt does not read."""
    path = Path(path)
    fmt = file_type(attrs)
    if fmt != kind.name:
        raise FormatError(f"{path}: not a {kind.noun} (format attribute {fmt!r}, "
                          f"expected {kind.name!r})")
    major = _integer(attrs, "format_version", None)
    minor = _integer(attrs, "format_version_minor", 0)
    if not isinstance(major, int) or major not in kind.reads:
        from foldopt import __version__

        shown = "missing" if major is None else major
        readable = ", ".join(str(v) for v in kind.reads)
        raise FormatError(f"{path}: format_version {shown} is not supported; this foldopt "
                          f"({__version__}) reads format_version {readable}")
    if not isinstance(minor, int) or minor < 0:
        raise FormatError(f"{path}: format_version_minor {minor} is not a version number")
    return major, minor
