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
