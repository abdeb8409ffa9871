"""The simulator's own CLI under careless input (issue #13, item 6): one line naming the
option or the file and field, exit 2, never a traceback, never a wait without end."""

from __future__ import annotations

import pytest

from sitl.cli import main

HUGE = "9" * 400  # fits TOML, overflows every float


def _exit_code(argv: list[str]) -> int:
    """argparse's own errors leave by SystemExit(2), the rest by the return value."""
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code)


@pytest.mark.parametrize("timeout", ["-1", "nan", "inf", "0", HUGE, "x"])
def test_ctl_timeout_out_of_range_is_one_line(timeout, capsys):
    assert _exit_code(["ctl", "--port", "9", "--timeout", timeout, "status"]) == 2
    err = capsys.readouterr().err
    assert "--timeout" in err and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize("value", ["nan", "inf", "-1", HUGE])
def test_ctl_value_out_of_range_is_one_line(value, capsys):
    assert _exit_code(["ctl", "--port", "9", "--timeout", "0.1", "battery", value]) == 2
    assert "value" in capsys.readouterr().err


@pytest.mark.parametrize("field, text", [
    ("rate_hz", f"[sensor]\nrate_hz = {HUGE}\n"),
    ("east", f"[[sources]]\neast = {HUGE}\nnorth = 1\nradius_m = 5\n"),
    ("radius_m", f"[[sources]]\neast = 1\nnorth = 1\nradius_m = -{HUGE}\n"),
    ("strength", f"[[sources]]\neast = 1\nnorth = 1\nradius_m = 5\nstrength = {HUGE}\n"),
])
def test_scenario_with_a_400_digit_number_names_file_and_field(field, text, tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    assert _exit_code(["--vehicles", "1", "--quiet", "--scenario", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and field in err and err.count("\n") == 1 and len(err) < 300, err


# --- issue #23: exit 1 with raw errno text, a binary scenario unnamed, FIFOs waited on ---------

class Hang(Exception):
    pass


def _exit_code_within(argv: list[str], seconds: int = 5) -> int:
    """`_exit_code` under a watchdog: a FIFO waited on, or /dev/zero written for ever, fails the
    test instead of hanging it."""
    import signal

    def on_alarm(signum, frame):
        raise Hang(f"no exit within {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        return _exit_code(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _one_line(capsys, *must: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "Errno" not in err, err
    assert all(text in err for text in must), (must, err)
    return err


@pytest.mark.parametrize("option", ["--truth-dir", "--tlog-dir"])
def test_an_output_folder_that_is_a_file_or_under_proc_is_one_line(option, tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for folder, says in ((a_file, "is a file, not a folder"), ("/proc/swarmot-x", "cannot create this folder"),
                         ("/proc/self", "cannot be written")):
        assert _exit_code(["--vehicles", "1", "--quiet", option, str(folder)]) == 2
        _one_line(capsys, f"{option} {folder}", says)


@pytest.mark.parametrize("option", ["--bind-host", "--target-host"])
def test_a_host_that_does_not_resolve_is_one_line(option, capsys):
    assert _exit_code(["--vehicles", "1", "--quiet", option, "300.1.1.1"]) == 2
    _one_line(capsys, option, "300.1.1.1", "not an IPv4 address or a host name that resolves")


def test_a_binary_scenario_names_its_file(tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    path.write_bytes(bytes(range(256)) * 4)
    assert _exit_code(["--vehicles", "1", "--quiet", "--scenario", str(path)]) == 2
    _one_line(capsys, str(path), "not UTF-8 text")


@pytest.mark.parametrize("kind", ["fifo", "zero", "big"])
def test_a_special_or_oversized_scenario_is_refused_within_2_s(kind, tmp_path, capsys):
    import os
    import time

    from sitl.scenario import MAX_SCENARIO_BYTES

    path = tmp_path / f"{kind}.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "zero":
        path.symlink_to("/dev/zero")
    else:
        with open(path, "wb") as f:
            f.truncate(MAX_SCENARIO_BYTES + 1)
    start = time.monotonic()
    assert _exit_code_within(["--vehicles", "1", "--quiet", "--scenario", str(path)]) == 2
    assert time.monotonic() - start < 2.0
    _one_line(capsys, str(path))


@pytest.mark.parametrize("option, name", [("--truth-dir", "vehicle_1.jsonl"), ("--tlog-dir", "vehicle_1.tlog")])
@pytest.mark.parametrize("kind", ["fifo", "zero"])
def test_a_truth_or_tlog_file_that_is_a_fifo_or_device_is_refused(option, name, kind, tmp_path, capsys):
    """Opening a FIFO for writing waited for a reader for ever; /dev/zero took the writes."""
    import os
    import time

    path = tmp_path / name
    os.mkfifo(path) if kind == "fifo" else path.symlink_to("/dev/zero")
    start = time.monotonic()
    assert _exit_code_within(["--vehicles", "1", "--quiet", "--base-port", "47310", option, str(tmp_path)]) == 2
    assert time.monotonic() - start < 2.0
    _one_line(capsys, str(path), "not a regular file")
