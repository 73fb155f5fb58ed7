"""The checks every command makes on the paths it is given, before it opens any.

One place for what ``solve``, ``info``, ``plot``, ``export`` and ``report``
refuse (issue 18): a path too long for the system, an input that is not a
regular file (a FIFO would hang the reader, ``/dev/zero`` would never end),
an output that is a symbolic link, a folder, a FIFO or a device, an output
that is one of the command's own inputs, and (where the command says so) an
existing file that is not one of foldopt's own unless ``--force``.

The checks look with ``os.stat`` / ``os.lstat`` only: they never open a file,
so they cannot block. Each failure is a :class:`PathError` whose message is one
line naming the path.

And the one way every file foldopt writes is written (results, sweep summaries,
pages, exports): :func:`atomic_path`, a temporary file in the target's folder
renamed onto it (``os.replace``) only once it is whole; :func:`written_together`
makes the files of one command (``export --mesh --fold``) all appear, or none.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import re
import secrets
import stat
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

#: the longest file name (one path component) and path; POSIX values as fallback
try:
    NAME_MAX = os.pathconf("/", "PC_NAME_MAX")
    PATH_MAX = os.pathconf("/", "PC_PATH_MAX")
except (OSError, ValueError, AttributeError):  # pragma: no cover - not POSIX
    NAME_MAX, PATH_MAX = 255, 4096


class PathError(ValueError):
    """A path a command refuses; the message is one line naming it."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "a file of another kind"


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def check_length(path: str | os.PathLike, what: str = "") -> Path:
    """``path``, or a :class:`PathError` if a name in it or the whole is over the system's
    limit (``OSError: File name too long`` otherwise, at the first open)."""
    path = Path(path)
    label = f"{what} " if what else ""
    text = os.fsencode(path)
    if len(text) >= PATH_MAX:
        raise PathError(f"{label}path of {len(text)} bytes is longer than the system allows "
                        f"({PATH_MAX - 1}): {os.fsdecode(text[:60])}...")
    for part in path.parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            raise PathError(f"{label}file name of {size} bytes is longer than the system "
                            f"allows ({NAME_MAX}): {part[:60]}...")
    return path


def check_input(path: str | os.PathLike, what: str = "") -> Path:
    """``path`` if it names an existing regular file (a link to one is fine); else a
    :class:`PathError`: missing, too long, a folder, a FIFO, a device, ..."""
    path = check_length(path, what)
    label = f"{what} " if what else ""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise PathError(f"{label}{path}: no such file") from None
    except OSError as exc:
        raise PathError(f"{label}{path}: cannot read ({_reason(exc)})") from None
    if not stat.S_ISREG(mode):
        raise PathError(f"{label}{path}: not a regular file but {_kind(mode)}")
    return path


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def check_output(path: str | os.PathLike, *, inputs: Iterable[str | os.PathLike] = (),
                 replaceable: Callable[[Path], bool] | None = None, force: bool = False,
                 what: str = "output") -> Path:
    """``path`` if a command may write a file there; else a :class:`PathError`.

    Refused always: a name over the system's limit; an existing symbolic link, folder,
    FIFO, device or socket (replacing it with a regular file, or blocking on it, is
    never what was meant); one of ``inputs`` (the command would destroy what it
    reads). Refused unless ``force``: an existing regular file for which
    ``replaceable(path)`` is false (not one of foldopt's own files). Nothing is opened
    but ``replaceable``'s, on a regular file only.
    """
    path = check_length(path, what)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        if exc.errno == errno.ENOTDIR:
            raise PathError(f"{what} {path}: cannot write there: a part of the path is a "
                            "file, not a folder") from None
        raise PathError(f"{what} {path}: {_reason(exc)}") from None
    for source in inputs:
        if _same(path, Path(source)):
            raise PathError(f"{what} {path} is also an input of this command; writing it "
                            "would destroy what is read: give another name")
    if mode is None:
        return path
    if not stat.S_ISREG(mode):
        raise PathError(f"{what} {path} exists and is {_kind(mode)}; foldopt writes only "
                        "regular files: give another name")
    if replaceable is not None and not force and not replaceable(path):
        raise PathError(f"{what} {path} exists and is not a file foldopt wrote; it is left "
                        "alone (give another name, or --force to replace it)")
    return path


def check_output_folder(path: str | os.PathLike, what: str = "output folder") -> Path:
    """``path`` if it is a folder or can become one; else a :class:`PathError`."""
    path = check_length(path, what)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise PathError(f"{what} {path}: {_reason(exc)}") from None
    if not stat.S_ISDIR(mode):
        raise PathError(f"{what} {path} exists and is {_kind(mode)}, not a folder")
    return path


# --- atomic writes ------------------------------------------------------------------------

#: the name of a temporary file of :func:`atomic_path` for the file ``NAME``:
#: ``.NAME.`` + 12 hexadecimal digits + ``.tmp`` (group ``name``: the target's name);
#: earlier versions, with ``tempfile.mkstemp``, put eight letters, digits or ``_`` there
TEMPORARY = re.compile(r"\.(?P<name>.+)\.(?:[0-9a-f]{12}|[a-z0-9_]{8})\.tmp")

#: the writes of the innermost :func:`written_together` block, waiting for its end
_PENDING: contextvars.ContextVar[list | None] = contextvars.ContextVar(
    "foldopt_pending_writes", default=None)


def _temporary_name(path: Path) -> Path:
    return path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"


def new_file(path: str | os.PathLike) -> Path:
    """A new empty temporary file next to ``path`` (named as :data:`TEMPORARY` says), with
    the permissions of any new file.

    ``tempfile.mkstemp`` makes its files private (mode 0600) whatever the umask, and
    renamed into place they would stay so: results in a shared folder could not be
    read by colleagues. Opened with mode 0666, the umask applies as for any file the
    user creates (0644 under the usual umask 022).
    """
    path = Path(path)
    for _ in range(100):
        name = _temporary_name(path)
        try:
            fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return name
    raise FileExistsError(f"no free temporary file name in {path.parent}")


def _sync(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary file next to ``path``, renamed onto it if the block succeeds.

    The file at ``path`` is either the old one or the whole new one: on any
    failure (or interrupt) the temporary file is removed and the exception
    propagates. Inside :func:`written_together` the rename waits for the end of
    that block.
    """
    path = Path(path)
    tmp = new_file(path)
    try:
        yield tmp
        place(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def place(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Rename the finished temporary ``tmp`` (:func:`new_file`, written whole, by this
    process or a worker) onto ``path``: now, or at the end of the enclosing
    :func:`written_together` block (whose list of renames lives in this process only)."""
    tmp, path = Path(tmp), Path(path)
    _sync(tmp)
    pending = _PENDING.get()
    if pending is None:
        os.replace(tmp, path)
    else:
        pending.append((tmp, path))


def _backup(path: Path) -> Path | None:
    """A hard link to the existing file ``path`` (None: there is none, or the file system
    cannot link), so that a replaced file can be put back."""
    for _ in range(100):
        name = _temporary_name(path)
        try:
            os.link(path, name, follow_symlinks=False)
        except FileExistsError:
            continue
        except OSError:
            return None
        return name
    return None


def _commit(pending: list[tuple[Path, Path]]) -> None:
    """Rename every temporary onto its target; if one rename fails (or is interrupted),
    put back the targets already replaced: the old file where there was one (when its
    backup link could be made), no file where there was none."""
    if len(pending) == 1:
        os.replace(*pending[0])
        return
    done: list[tuple[Path, Path | None, bool]] = []
    backups: list[Path] = []
    try:
        for tmp, path in pending:
            existed = os.path.lexists(path)
            backup = _backup(path) if existed else None
            if backup is not None:
                backups.append(backup)
            os.replace(tmp, path)
            done.append((path, backup, existed))
    except BaseException:
        for path, backup, existed in reversed(done):
            with contextlib.suppress(OSError):
                if backup is not None:
                    os.replace(backup, path)
                elif not existed:
                    path.unlink(missing_ok=True)
        raise
    finally:
        for backup in backups:
            with contextlib.suppress(OSError):
                backup.unlink(missing_ok=True)


@contextlib.contextmanager
def written_together() -> Iterator[None]:
    """The files written through :func:`atomic_path` in this block appear together at its
    end, or (on any failure or interrupt in it) none of them do, and every file they
    would have replaced is left as it was."""
    if _PENDING.get() is not None:  # inside another such block: its end is this one's
        yield
        return
    pending: list[tuple[Path, Path]] = []
    token = _PENDING.set(pending)
    try:
        yield
        _PENDING.reset(token)
        token = None
        _commit(pending)
    except BaseException:
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        if token is not None:
            _PENDING.reset(token)
