"""`swarmot drill` argument and environment errors: one clear line, exit 2, never a traceback."""

from __future__ import annotations

import os

import pytest

from swarmot.cli import main
from swarmot.drill import netns


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["drill", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_list_names_the_seven_scenarios(capsys):
    code, out, _ = run(capsys, "--list")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == ["loss", "battery", "crash", "link", "attack", "fence-kill", "wind", "crash-late"]
    assert out.splitlines()[-1].endswith("[not in all]")


@pytest.mark.parametrize("argv,message", [
    (("--scenario", "nope"), "unknown scenario 'nope'"),
    (("--jobs", "0"), "--jobs must be between 1 and 16"),
    (("--jobs", "9" * 400), "--jobs must be between 1 and 16"),
    (("--speed", "500"), "--speed must be within"),
    (("--mission", "/nonexistent/mission.toml"), "not found"),
])
def test_bad_arguments(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert err.startswith("swarmot: error: ") and message in err and "Traceback" not in err


def test_not_root_is_a_clear_error(capsys, monkeypatch):
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    code, _, err = run(capsys, "--scenario", "loss")
    assert code == 2 and "needs root" in err and err.count("\n") == 1
    code, _, err = run(capsys, "--cleanup")
    assert code == 2 and "needs root" in err


def test_missing_tools_are_a_clear_error(capsys, monkeypatch):
    monkeypatch.setattr(os, "geteuid", lambda: 0)
    monkeypatch.setattr(netns, "tool", lambda name: None if name == "nft" else "/usr/bin/" + name)
    code, _, err = run(capsys, "--scenario", "loss")
    assert code == 2 and "nftables" in err and "install-drill-deps.sh" in err


def test_mission_with_too_few_drones(capsys, tmp_path):
    from swarmot.runner.bundled import resolve_mission

    text = resolve_mission(None).read_text()
    key = resolve_mission(None).parent / "default.key"
    text = text.replace("count = 3", "count = 2").replace('key_file = "default.key"', f'key_file = "{key}"')
    path = tmp_path / "two.toml"
    path.write_text(text)
    code, _, err = run(capsys, "--mission", str(path))
    assert code == 2 and "at least 3 drones" in err
