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

And the checked accessors both readers use on a file's content (issue 18: a damaged
file must give one clear error, never a traceback, a hang or gigabytes allocated):
:func:`member` follows hard links only (a soft or external link could lead to
another file or a FIFO), :func:`dataset` checks a dataset's storage, type, size
and shape before it reads it, :func:`number`, :func:`string` and :func:`flag`
check an attribute's type. Each raises ``KeyError``, ``TypeError`` or
``ValueError`` naming what it found; the readers turn those into their one-line
error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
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


RESULT = FileType("foldopt-result", (2, 2), reads=(1, 2), noun="foldopt result")
#: sweep summaries: 2.0 keeps the axis labels in ``/labels/<key>`` datasets (1.x: an
#: attribute, which HDF5 cannot make larger than 64 kB: about 4,000 labels)
SWEEP = FileType("foldopt-sweep", (2, 2), reads=(1, 2), noun="foldopt sweep summary")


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


def is_kind(path: str | os.PathLike, kind: FileType) -> bool:
    """Whether ``path`` is a regular file of HDF5 of ``kind`` (by its type attribute;
    False for anything else, without an error; a FIFO or a device is never opened)."""
    try:
        with open_file(path, FormatError) as f:
            return file_type(f.attrs) == kind.name
    except (FormatError, OSError, RuntimeError, ValueError):
        return False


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


#: the most elements one dataset of a foldopt file may declare (a result allows 100,001
#: grid points, 9 numbers each for a frame; a sweep 1,000,000 points): a damaged file
#: cannot make a reader allocate gigabytes
MAX_ELEMENTS = 10_000_000


def _link(group: Any, name: str, path: str) -> bool:
    """Whether ``group`` has a link ``name``; a link other than a hard one (soft, to
    another file, user-defined) is refused before anything follows it. Read through
    h5py's low-level link table: a quarter of the time of ``group.get(name,
    getlink=True)``, which builds a link object to look at."""
    from h5py import h5l

    if not name:  # "a//b", a leading or trailing "/": no such link (HDF5 would refuse it)
        return False
    try:
        info = group.id.links.get_info(name.encode())
    except (KeyError, RuntimeError):  # no such name (h5py: RuntimeError, by version)
        return False
    if info.type != h5l.TYPE_HARD:
        kind = "to another file" if info.type == h5l.TYPE_EXTERNAL else "(soft)"
        raise ValueError(f"{path} is a link {kind}; a foldopt file holds its data itself")
    return True


def has(group: Any, path: str) -> bool:
    """Whether ``path`` under ``group`` exists, looked up without following any link (a
    soft or external link on the way is refused: ``ValueError``)."""
    import h5py

    obj = group
    for part in path.split("/"):
        if not isinstance(obj, h5py.Group) or not _link(obj, part, path):
            return False
        obj = obj[part]
    return True


def member(group: Any, path: str) -> Any:
    """The object at ``path`` under ``group``, each step a hard link inside the file.

    A foldopt file holds its data itself: a soft or external link (which h5py would
    follow into another file, a FIFO, ...) is refused before it is followed.
    """
    return _walk(group, path, path.split("/"))


def _walk(group: Any, path: str, parts: Sequence[str]) -> Any:
    """The object reached from ``group`` by the names ``parts`` (of ``path``, which the
    messages name), each step a hard link from a group."""
    import h5py

    obj = group
    for part in parts:
        if not isinstance(obj, h5py.Group):
            raise TypeError(f"{path}: {part!r} is inside a {type(obj).__name__}, not a group")
        if not _link(obj, part, path):
            raise KeyError(f"{path} is missing")
        obj = obj[part]
    return obj


def dataset(group: Any, path: str, *, kinds: str = "fiu", shape: tuple | None = None,
            ndim: int | None = None, max_elements: int = MAX_ELEMENTS) -> np.ndarray:
    """The dataset at ``path``, checked before it is read: stored in the file (not
    virtual, no external storage), of a dtype kind in ``kinds`` (``"text"``: strings,
    read as ``str``), of at most ``max_elements`` elements, of ``shape`` (or with
    ``ndim`` dimensions).

    Numbers are read through h5py's low-level dataset (``h5py.h5d``): the same checks
    and bytes as through an ``h5py.Dataset``, a quarter of the time (a result file reads
    some 75 arrays)."""
    import h5py
    from h5py import h5d, h5o, h5s

    *folders, name = path.split("/")
    parent = _walk(group, path, folders)  # the groups on the way, as member() checks them
    if not isinstance(parent, h5py.Group):
        raise TypeError(f"{path}: {name!r} is inside a {type(parent).__name__}, not a group")
    if not _link(parent, name, path):
        raise KeyError(f"{path} is missing")
    kind = h5o.get_info(parent.id, name.encode()).type
    if kind != h5o.TYPE_DATASET:
        what = {h5o.TYPE_GROUP: "Group", h5o.TYPE_NAMED_DATATYPE: "Datatype"}.get(kind, "object")
        raise TypeError(f"{path} is a {what}, not a dataset")
    dsid = h5d.open(parent.id, name.encode())
    plist = dsid.get_create_plist()
    if plist.get_layout() == h5d.VIRTUAL or plist.get_external_count() > 0:
        raise ValueError(f"{path} is stored outside the file (a virtual dataset or external "
                         "storage); a foldopt file holds its data itself")
    text = kinds == "text"
    dtype = dsid.dtype
    if text:
        if h5py.check_string_dtype(dtype) is None:
            raise TypeError(f"{path} holds {dtype} data, not text")
    elif dtype.kind not in kinds:
        raise TypeError(f"{path} holds {dtype} data, not numbers")
    space = dsid.get_space()
    found = None if space.get_simple_extent_type() == h5s.NULL else space.shape
    size = None if found is None else math.prod(found)
    if size is None or size > max_elements:
        raise ValueError(f"{path} declares {size} elements, more than a foldopt file "
                         f"holds ({max_elements})")
    if shape is not None and found != tuple(shape):
        raise ValueError(f"{path} has shape {found}, expected {tuple(shape)}")
    if ndim is not None and len(found) != ndim:
        raise ValueError(f"{path} has shape {found}, expected a {ndim}-D array")
    if text:
        return parent[name].asstr()[()]
    out = np.empty(found, dtype=dtype)
    if size:
        dsid.read(h5s.ALL, h5s.ALL, out)
    return out if out.ndim else out[()]


def string(value: Any) -> str:
    """A text attribute's value as ``str`` (a number, reference or array is refused)."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if not isinstance(value, (str, bytes)):
        raise TypeError(f"a text attribute holds {type(value).__name__}, not text")
    return value.decode() if isinstance(value, bytes) else str(value)


def number(attrs: Any, key: str, where: str = "") -> float:
    """A finite real number attribute (a reference, text or array is refused)."""
    value = attrs[key]
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                     np.floating)):
        raise TypeError(f"{where}{key} is {type(value).__name__}, not a number")
    if not np.isfinite(value):
        raise ValueError(f"{where}{key} is {value}, not finite")
    return float(value)


def flag(attrs: Any, key: str, default: bool) -> bool:
    """A boolean attribute (``closed``, ``zip``); a number, text or reference is refused."""
    value = attrs.get(key, default)
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{key} is {type(value).__name__}, not a bool")
    return bool(value)
