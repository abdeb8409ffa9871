"""Child processes: own process groups, escalation, nothing left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from swarmot.processes import Child, ProcessError, stop_all, tail_text

from .runner_support import processes_mentioning

# A parent that starts a grandchild (same group) and reacts to SIGINT per its first argument.
FAMILY = textwrap.dedent("""
    import signal, subprocess, sys, time
    mode, marker = sys.argv[1], sys.argv[2]
    # the grandchild's own stderr is not the point here: under load SIGINT can catch it still
    # starting up, and its long KeyboardInterrupt traceback would push ours out of the tail
    subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)", marker], stderr=subprocess.DEVNULL)
    if mode == "ignore":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print("started", flush=True)
    print("some error", file=sys.stderr, flush=True)
    time.sleep(600)
""")


def _child(tmp_path, mode, name="c"):
    marker = str(tmp_path / f"marker-{name}")
    argv = [sys.executable, "-c", FAMILY, mode, marker]
    child = Child(name, argv, tmp_path / f"{name}.out", tmp_path / f"{name}.err").start()
    deadline = time.monotonic() + 10
    while "started" not in child.stdout_text() and time.monotonic() < deadline:
        time.sleep(0.02)
    while len(processes_mentioning(marker)) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(processes_mentioning(marker)) == 2  # child and grandchild
    return child, marker


def test_stop_ends_the_whole_group(tmp_path):
    child, marker = _child(tmp_path, "normal")
    assert child.running and os.getpgid(child.pid) == child.pid  # leads its own group
    assert child.stop(signal.SIGINT, grace_s=5) is not None
    assert not child.running
    time.sleep(0.1)
    assert processes_mentioning(marker) == []
    assert "some error" in child.stderr_tail(50)


@pytest.mark.realtime
def test_stop_escalates_to_sigkill(tmp_path):
    child, marker = _child(tmp_path, "ignore")
    t0 = time.monotonic()
    child.stop(signal.SIGINT, grace_s=0.5, term_s=0.5)
    assert time.monotonic() - t0 < 5
    assert child.returncode == -signal.SIGKILL
    time.sleep(0.1)
    assert processes_mentioning(marker) == []


@pytest.mark.realtime
def test_stop_all_in_parallel_with_hurry(tmp_path):
    a, ma = _child(tmp_path, "ignore", "a")
    b, mb = _child(tmp_path, "normal", "b")
    t0 = time.monotonic()
    stop_all([a, b], signal.SIGINT, grace_s=30, term_s=30, hurry=lambda: time.monotonic() - t0 > 0.5)
    assert time.monotonic() - t0 < 5
    time.sleep(0.1)
    assert processes_mentioning(ma) == [] and processes_mentioning(mb) == []
    assert b.returncode is not None and a.returncode == -signal.SIGKILL


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux-only")
def test_children_die_with_a_killed_parent(tmp_path):
    """Even SIGKILL of the runner leaves no orphan: children get SIGTERM from the kernel."""
    marker = str(tmp_path / "orphan-marker")
    script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from swarmot.processes import Child
        Child("x", [sys.executable, "-c", "import time; time.sleep(600)", {marker!r}],
              Path({str(tmp_path / 'x.out')!r}), Path({str(tmp_path / 'x.err')!r})).start()
        print("ok", flush=True)
        time.sleep(600)
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert parent.stdout.readline().strip() == "ok"
    deadline = time.monotonic() + 5
    while not processes_mentioning(marker) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert processes_mentioning(marker)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 5
    while processes_mentioning(marker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert processes_mentioning(marker) == []


def test_start_failure_is_one_line(tmp_path):
    with pytest.raises(ProcessError, match="cannot start simulator"):
        Child("simulator", [str(tmp_path / "no-such-program")], tmp_path / "o", tmp_path / "e").start()


def test_tail_text(tmp_path):
    p = tmp_path / "err"
    p.write_text("a\n\nb\nc\n  \nd\n")
    assert tail_text(p, 2) == "c\nd"
    assert tail_text(tmp_path / "missing") == ""
