"""Child processes (the runner's and the drill's): starting children in their own process
groups, and stopping them so that nothing outlives the parent (free ports: `swarmot.ports`).

Every child is started with ``start_new_session=True``: it leads its own process group, so a
Ctrl-C on the terminal reaches only the runner, which then stops the children in the right
order (companions first, so they can tell their drones to land; the simulator last, so it
flushes its truth and tlog files). On Linux each child also gets ``PR_SET_PDEATHSIG`` =
SIGTERM, so even a runner killed with SIGKILL leaves no orphans behind.

Signals go to the whole group (``os.killpg``), so grandchildren (e.g. a console-script
wrapper around the real interpreter, or the program `ip netns exec` runs) are reached too.
"""

from __future__ import annotations

import ctypes
import functools
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from swarmot import files

_PR_SET_PDEATHSIG = 1


class ProcessError(RuntimeError):
    """A child could not be started or failed; the message is one line for the user."""


# --------------------------------------------------------------------------- children


def _child_setup(niceness: int = 0) -> None:  # pragma: no cover - runs in the child between fork and exec
    if niceness:
        try:
            os.nice(niceness)
        except OSError:
            pass
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except Exception:
            pass


@dataclass
class Child:
    """One child process (its own process group) with stdout/stderr appended to files.

    A path of None sends that stream to /dev/null.
    """

    name: str
    argv: list[str]
    stdout_path: Path | None
    stderr_path: Path | None
    env: dict[str, str] | None = None
    cwd: Path | None = None
    niceness: int = 0  # added to the child's nice value (lower priority than ours when > 0)
    proc: subprocess.Popen | None = field(default=None, repr=False)
    started_at: float = 0.0
    returncode: int | None = None

    def start(self) -> Child:
        out = _open_output(self.stdout_path)
        try:
            err = _open_output(self.stderr_path)
        except BaseException:
            _close(out)
            raise
        try:
            self.proc = subprocess.Popen(
                self.argv, stdin=subprocess.DEVNULL, stdout=out, stderr=err, env=self.env,
                cwd=self.cwd, start_new_session=True, preexec_fn=functools.partial(_child_setup, self.niceness),
            )
        except OSError as exc:
            raise ProcessError(f"cannot start {self.name} ({self.argv[0]}): {exc.strerror or exc}") from None
        finally:
            _close(out)
            _close(err)
        self.started_at = time.time()
        return self

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def poll(self) -> int | None:
        """The exit code if the child has exited (reaped), else None."""
        if self.proc is None:
            return self.returncode
        if self.returncode is None:
            self.returncode = self.proc.poll()
        return self.returncode

    @property
    def running(self) -> bool:
        return self.proc is not None and self.poll() is None

    def signal_group(self, sig: int) -> None:
        """Send `sig` to the child's whole process group (no-op once it is gone)."""
        if self.proc is None:
            return
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def wait(self, timeout: float) -> int | None:
        if self.proc is None:
            return self.returncode
        try:
            self.returncode = self.proc.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            return None
        return self.returncode

    def stop(self, first: int = signal.SIGINT, grace_s: float = 10.0, term_s: float = 3.0) -> int | None:
        """`first` to the group, then SIGTERM after `grace_s`, then SIGKILL after `term_s`.

        Always reaps the leader and finally SIGKILLs the group, so stragglers the leader left
        behind (children that ignored the signal) are gone too.
        """
        if self.proc is None:
            return self.returncode
        if self.poll() is None:
            self.signal_group(first)
            if self.wait(grace_s) is None:
                self.signal_group(signal.SIGTERM)
                if self.wait(term_s) is None:
                    self.signal_group(signal.SIGKILL)
                    self.wait(5.0)
        self.signal_group(signal.SIGKILL)  # whatever is left of the group
        return self.returncode

    def kill(self) -> None:
        self.signal_group(signal.SIGKILL)
        self.wait(5.0)

    def stderr_tail(self, lines: int = 8) -> str:
        return "" if self.stderr_path is None else tail_text(self.stderr_path, lines)

    def stdout_text(self) -> str:
        if self.stdout_path is None:
            return ""
        try:
            return self.stdout_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""


def _open_output(path: Path | None) -> IO[bytes] | int:
    if path is None:
        return subprocess.DEVNULL
    path.parent.mkdir(parents=True, exist_ok=True)
    return files.open_output(path, "ab")  # a FIFO or device in its place is refused, never waited on


def _close(stream: IO[bytes] | int) -> None:
    if not isinstance(stream, int):
        stream.close()


def tail_text(path: Path, lines: int = 8, max_bytes: int = 64_000) -> str:
    """The last `lines` non-empty lines of a text file ('' if missing)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - max_bytes))
            data = f.read().decode("utf-8", errors="replace")
    except OSError:
        return ""
    kept: deque[str] = deque(maxlen=lines)
    for line in data.splitlines():
        if line.strip():
            kept.append(line.rstrip())
    return "\n".join(kept)


def stop_all(children: Sequence[Child], first: int = signal.SIGINT, grace_s: float = 10.0,
             term_s: float = 3.0, hurry: Callable[[], bool] | None = None) -> None:
    """Stop several children in parallel: `first` to every group, up to `grace_s` for all of
    them (cut short when `hurry()` turns true), SIGTERM, up to `term_s`, then SIGKILL."""
    hurry = hurry or (lambda: False)

    def wait_all(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and any(c.running for c in children) and not hurry():
            time.sleep(0.05)

    for c in children:
        if c.running:
            c.signal_group(first)
    wait_all(grace_s)
    for c in children:
        if c.running:
            c.signal_group(signal.SIGTERM)
    wait_all(term_s)
    for c in children:
        if c.running:
            c.signal_group(signal.SIGKILL)
            c.wait(5.0)
        c.signal_group(signal.SIGKILL)
