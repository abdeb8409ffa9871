"""The one opener of named files (`swarmot/files.py`) and the simulator's copy (`sitl/files.py`):
regular files only, a stated size, never a wait (issue #23).

Real FIFOs, real /dev/zero, real /proc files: what the users hit. Every case is timed, because
the failure this guards against is a read that never ends, not a wrong answer.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

import sitl.files
import swarmot.files

MODULES = [pytest.param(swarmot.files, id="swarmot"), pytest.param(sitl.files, id="sitl")]
BOUND_S = 2.0


@pytest.fixture
def specials(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    zero = tmp_path / "zero"
    zero.symlink_to("/dev/zero")
    regular = tmp_path / "regular"
    regular.write_bytes(b"0123456789")
    return {"fifo": fifo, "zero": zero, "regular": regular, "dir": tmp_path}


def _timed(fn, *args, **kwargs):
    start = time.monotonic()
    try:
        return fn(*args, **kwargs), time.monotonic() - start
    except Exception as exc:  # noqa: BLE001 - the refusal is the result here
        return exc, time.monotonic() - start


@pytest.mark.parametrize("module", MODULES)
@pytest.mark.parametrize("name, says", [("fifo", "named pipe (FIFO)"), ("zero", "character device"),
                                        ("dir", "directory")])
def test_reading_a_special_file_is_refused_at_once(module, specials, name, says):
    result, took = _timed(module.read_bytes, specials[name], 1000)
    assert isinstance(result, module.FileRefused) and took < BOUND_S, (result, took)
    assert str(specials[name]) in str(result) and says in str(result)


@pytest.mark.parametrize("module", MODULES)
@pytest.mark.parametrize("mode", ["ab", "wb", "a", "w"])
def test_writing_to_a_fifo_or_device_is_refused_at_once(module, specials, mode):
    for name in ("fifo", "zero", "dir"):
        result, took = _timed(module.open_output, specials[name], mode)
        assert isinstance(result, module.FileRefused) and took < BOUND_S, (name, result, took)
        assert str(specials[name]) in str(result)


@pytest.mark.parametrize("module", MODULES)
def test_a_fifo_somebody_reads_is_still_refused(module, specials):
    """With a reader, opening a FIFO for writing succeeds: the fstat of the open descriptor
    is what refuses it (the writes would block once the reader stops reading)."""
    reader = os.open(specials["fifo"], os.O_RDONLY | os.O_NONBLOCK)
    try:
        result, took = _timed(module.open_output, specials["fifo"], "ab")
    finally:
        os.close(reader)
    assert isinstance(result, module.FileRefused) and "named pipe" in str(result) and took < BOUND_S


@pytest.mark.parametrize("module", MODULES)
def test_a_fifo_with_a_writer_is_not_read(module, specials):
    """A writer that keeps the FIFO open and sends without end: refused before one byte is read."""
    stop = threading.Event()

    def writer():
        fd = os.open(specials["fifo"], os.O_WRONLY)
        try:
            while not stop.is_set():
                try:
                    os.write(fd, b"x" * 4096)
                except BlockingIOError:
                    time.sleep(0.01)
        except BrokenPipeError:
            pass
        finally:
            os.close(fd)

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    try:
        result, took = _timed(module.read_bytes, specials["fifo"], 1000)
    finally:
        stop.set()
        os.close(os.open(specials["fifo"], os.O_RDONLY | os.O_NONBLOCK))  # unblock a writer still opening
    thread.join(timeout=5)
    assert isinstance(result, module.FileRefused) and took < BOUND_S


@pytest.mark.parametrize("module", MODULES)
def test_size_limits_are_exact_and_stated(module, specials):
    assert module.read_bytes(specials["regular"], 10) == b"0123456789"
    result = _timed(module.read_bytes, specials["regular"], 9)[0]
    assert isinstance(result, module.FileRefused) and "at most 9" in str(result)


@pytest.mark.parametrize("module", MODULES)
def test_a_file_that_understates_its_size_is_read_only_to_the_limit(module):
    """/proc files say size 0 and hold more: the read itself stops at limit + 1 bytes."""
    assert os.stat("/proc/self/status").st_size == 0
    result, took = _timed(module.read_bytes, "/proc/self/status", 16)
    assert isinstance(result, module.FileRefused) and "more than 16" in str(result) and took < BOUND_S
    assert module.read_bytes("/proc/self/status", 1 << 20).startswith(b"Name:")


@pytest.mark.parametrize("module", MODULES)
def test_a_link_to_a_regular_file_is_fine_and_missing_files_are_named(module, specials, tmp_path):
    link = tmp_path / "link"
    link.symlink_to(specials["regular"])
    assert module.read_bytes(link, 100) == b"0123456789"
    missing = _timed(module.read_bytes, tmp_path / "nope", 100)[0]
    assert isinstance(missing, module.FileRefused) and "nope: file not found" in str(missing)


@pytest.mark.parametrize("module", MODULES)
def test_outputs_append_or_truncate_regular_files_only(module, specials):
    with module.open_output(specials["regular"], "ab") as f:
        f.write(b"+")
    assert specials["regular"].read_bytes() == b"0123456789+"
    with module.open_output(specials["regular"], "w", encoding="utf-8") as f:
        f.write("new")
    assert specials["regular"].read_text() == "new"
    result = _timed(module.open_output, "/proc/self/status", "ab")[0]
    assert isinstance(result, module.FileRefused) and "/proc/self/status: cannot write" in str(result)


@pytest.mark.parametrize("module", MODULES)
def test_output_folders_are_checked_naming_the_option(module, specials):
    for path, says in ((specials["regular"], "is a file, not a folder"),
                       ("/proc/no/such", "cannot create this folder"),
                       ("/proc/self", "cannot be written")):
        result = _timed(module.check_output_dir, path, option="--truth-dir")[0]
        assert isinstance(result, module.FileRefused), path
        assert str(result).startswith(f"--truth-dir {path}: ") and says in str(result), result
    assert module.check_output_dir(specials["dir"] / "new" / "deep", option="--x").is_dir()


def test_the_caller_chooses_the_error_class(specials):
    from swarmot.errors import MissionError

    with pytest.raises(MissionError, match="fifo: is a named pipe"):
        swarmot.files.read_bytes(specials["fifo"], 10, MissionError)
