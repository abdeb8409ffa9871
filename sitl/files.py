"""Opening the files a user names, for the simulator: regular files only, of a stated size.

The simulator's own copy of `swarmot/files.py` (it imports nothing of swarmot, see
tests/test_layering.py). A FIFO given as a scenario, truth or tlog file blocked forever and a
link to /dev/zero was read without end (issue #23): files are opened with `O_NONBLOCK` (a FIFO
never blocks), the open descriptor is `fstat`ed (what is checked is what is read) and anything
but a regular file is refused, naming the path; at most limit + 1 bytes are read.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from pathlib import Path
from typing import IO, Any

MIB = 1024 * 1024

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


class FileRefused(ValueError):
    """A named file is not a regular file, is too large, or cannot be opened (the message names it)."""


def _special(fd: int, path: str | os.PathLike[str]) -> os.stat_result:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
        raise FileRefused(f"{os.fspath(path)}: is {kind}, not a regular file")
    return st


def _open(path: str | os.PathLike[str], flags: int, writing: bool) -> int:
    try:
        return os.open(path, flags | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOCTTY, 0o666)
    except FileNotFoundError:
        missing = "its folder does not exist" if writing else "file not found"
        raise FileRefused(f"{os.fspath(path)}: {missing}") from None
    except IsADirectoryError:
        raise FileRefused(f"{os.fspath(path)}: is a directory, not a regular file") from None
    except OSError as exc:
        if exc.errno == errno.ENXIO:  # O_WRONLY | O_NONBLOCK on a FIFO nobody reads
            raise FileRefused(f"{os.fspath(path)}: is a named pipe (FIFO) or device, not a regular file") from None
        raise FileRefused(f"{os.fspath(path)}: cannot {'write' if writing else 'read'}: "
                          f"{exc.strerror or exc}") from None


def read_bytes(path: str | os.PathLike[str], limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `limit` bytes, else FileRefused (one line)."""
    fd = _open(path, os.O_RDONLY, False)
    st = _special(fd, path)
    too_big = f"{os.fspath(path)}: more than {limit:,} bytes; a {what} may have at most {limit:,}"
    try:
        if st.st_size > limit:
            raise FileRefused(too_big)
        data = b""
        while len(data) <= limit:
            chunk = os.read(fd, limit + 1 - len(data))
            if not chunk:
                break
            data += chunk
    except OSError as exc:
        raise FileRefused(f"{os.fspath(path)}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise FileRefused(too_big)
    return data


def open_output(path: str | os.PathLike[str], mode: str = "wb", **text: Any) -> IO[Any]:
    """`path` opened for writing ("w"/"a", binary or text) if it is, or is created as, a
    regular file; a FIFO, a device or a folder is refused at once (FileRefused)."""
    fd = _open(path, os.O_WRONLY | os.O_CREAT | (os.O_APPEND if mode[0] == "a" else 0), True)
    _special(fd, path)
    try:
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        if mode[0] == "w":
            os.ftruncate(fd, 0)  # only now, once it is known to be a regular file
        os.lseek(fd, 0, os.SEEK_END)
    except OSError as exc:
        os.close(fd)
        raise FileRefused(f"{os.fspath(path)}: cannot write: {exc.strerror or exc}") from None
    return os.fdopen(fd, mode, **text)


def check_output_dir(path: str | os.PathLike[str], option: str) -> Path:
    """A folder outputs go into: created if absent; FileRefused naming `option` and the path if
    it is a file, cannot be created (under /proc) or cannot be written."""
    where = f"{option} {os.fspath(path)}"
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise FileRefused(f"{where}: is a file, not a folder") from None
    except OSError as exc:
        raise FileRefused(f"{where}: cannot create this folder: {exc.strerror or exc}") from None
    if not folder.is_dir():
        raise FileRefused(f"{where}: is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise FileRefused(f"{where}: this folder cannot be written")
    return folder
