"""Opening the files a user names: regular files only, of a stated size, never a wait.

A key file linked to /dev/zero was read without end (2.6 GB in 8 s) and a FIFO given as key,
mission, log or tlog blocked forever (issue #23). Every file swarmot reads or writes on a
user's word goes through here:

- it is opened with `O_NONBLOCK`, so opening a FIFO returns at once (for reading) or fails
  with ENXIO (for writing, when nobody reads it) instead of waiting for the other end;
- the *open descriptor* is `fstat`ed, not the path, so what is checked is what is read (no
  window in which the path could be swapped for a link to a device);
- anything but a regular file (a directory, FIFO, socket, character or block device) is
  refused with the path in the message;
- a reader states its limit and at most limit + 1 bytes are ever read, so a file that lies
  about its size (/proc) or grows while read is still bounded.

Each caller passes the error class it raises (MissionError, KeyLoadError, ...), so the one
line a user sees keeps its caller's kind and exit code. `sitl/files.py` is the simulator's
copy (the simulator imports nothing of swarmot).
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from swarmot.errors import SwarmotError

MIB = 1024 * 1024


class FileRefused(SwarmotError, ValueError):
    """A named file is not a regular file, is too large, or cannot be opened (the message names it)."""


ErrorFactory = Callable[[str], Exception]

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def size_text(limit: int) -> str:
    """A byte limit as a message states it: `64 MiB`, `512 KiB`, `4,000 bytes`."""
    if limit >= MIB and limit % MIB == 0:
        return f"{limit // MIB} MiB"
    return f"{limit // 1024} KiB" if limit >= 1024 and limit % 1024 == 0 else f"{limit:,} bytes"


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _refuse_special(fd: int, path: str | os.PathLike[str], error: ErrorFactory) -> os.stat_result:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise error(f"{os.fspath(path)}: is {_kind(st.st_mode)}, not a regular file")
    return st


def _open_error(path: str | os.PathLike[str], exc: OSError, writing: bool, error: ErrorFactory) -> Exception:
    name = os.fspath(path)
    if isinstance(exc, FileNotFoundError):
        return error(f"{name}: {'its folder does not exist' if writing else 'file not found'}")
    if isinstance(exc, IsADirectoryError):
        return error(f"{name}: is a directory, not a regular file")
    if exc.errno == errno.ENXIO:  # O_WRONLY | O_NONBLOCK on a FIFO nobody reads (or a device without its driver)
        return error(f"{name}: is a named pipe (FIFO) or device, not a regular file")
    return error(f"{name}: cannot {'write' if writing else 'read'}: {exc.strerror or exc}")


def read_bytes(path: str | os.PathLike[str], limit: int, error: ErrorFactory = FileRefused,
               what: str = "file") -> bytes:
    """The file's bytes, if it is a regular file of at most `limit` bytes; else `error(one line)`."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOCTTY)
    except OSError as exc:
        raise _open_error(path, exc, False, error) from None
    st = _refuse_special(fd, path, error)
    try:
        if st.st_size > limit:
            raise error(f"{os.fspath(path)}: {st.st_size:,} bytes; a {what} may have at most {size_text(limit)}")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, limit + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise error(f"{os.fspath(path)}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if total > limit:
        raise error(f"{os.fspath(path)}: more than {size_text(limit)}; a {what} may have at most {size_text(limit)}")
    return b"".join(chunks)


def open_input(path: str | os.PathLike[str], limit: int, error: ErrorFactory = FileRefused,
               what: str = "file") -> IO[bytes]:
    """A regular file of at most `limit` bytes (by its size now), opened for reading in binary:
    for readers that stream a file (a log read line by line) rather than hold it whole."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOCTTY)
    except OSError as exc:
        raise _open_error(path, exc, False, error) from None
    st = _refuse_special(fd, path, error)
    if st.st_size > limit:
        os.close(fd)
        raise error(f"{os.fspath(path)}: {st.st_size:,} bytes; a {what} may have at most {size_text(limit)}")
    return os.fdopen(fd, "rb")


def open_output(path: str | os.PathLike[str], mode: str = "ab", error: ErrorFactory = FileRefused,
                **text: Any) -> IO[Any]:
    """`path` opened for writing (`mode` "a"/"w", binary or text, as `open`), only if it is
    (or is created as) a regular file: a FIFO, /dev/zero or a directory is refused at once.
    `text` goes to `os.fdopen` (encoding=...)."""
    if not mode or mode[0] not in "aw" or "+" in mode:
        raise ValueError(f"open_output: mode {mode!r} (use a, ab, w or wb)")
    flags = os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOCTTY
    flags |= os.O_APPEND if mode[0] == "a" else 0
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as exc:
        raise _open_error(path, exc, True, error) from None
    _refuse_special(fd, path, error)
    try:
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        if mode[0] == "w":
            os.ftruncate(fd, 0)  # only now: a FIFO or device is never truncated, a regular file is
        os.lseek(fd, 0, os.SEEK_END)  # what `open` does for "a"; here its failure is still ours to report
    except OSError as exc:  # e.g. a file under /proc, which takes no seek or truncation
        os.close(fd)
        raise error(f"{os.fspath(path)}: cannot write: {exc.strerror or exc}") from None
    return os.fdopen(fd, mode, **text)


def check_output(path: str | os.PathLike[str], error: ErrorFactory = FileRefused) -> None:
    """Refuse now an output that `open_output` would refuse later (creating it empty if absent)."""
    open_output(path, "ab", error).close()


def check_output_dir(path: str | os.PathLike[str], error: ErrorFactory = FileRefused,
                     option: str = "") -> Path:
    """A folder outputs go into: created if absent, refused (one line naming `option` and the
    path) if it is a file, cannot be created, or cannot be written (e.g. under /proc)."""
    where = f"{option} {os.fspath(path)}" if option else os.fspath(path)
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise error(f"{where}: is a file, not a folder") from None
    except OSError as exc:
        raise error(f"{where}: cannot create this folder: {exc.strerror or exc}") from None
    if not folder.is_dir():
        raise error(f"{where}: is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise error(f"{where}: this folder cannot be written")
    return folder


__all__ = ["MIB", "ErrorFactory", "FileRefused", "check_output", "check_output_dir", "open_input", "open_output",
           "read_bytes", "size_text"]
