"""`swarmot mission ...` through `swarmot.cli.main`: exit codes and one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

import swarmot.cli
from swarmot.mission import load_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.fixture(autouse=True)
def only_mission_subcommand(monkeypatch):
    """Test this subcommand alone, independent of the other subcommands' modules."""
    monkeypatch.setattr(swarmot.cli, "SUBCOMMANDS", ["mission"])


def test_mission_is_registered() -> None:
    source = (Path(swarmot.cli.__file__)).read_text()
    assert '"mission"' in source.split("SUBCOMMANDS =")[1].splitlines()[0]


def test_check_prints_summary(capsys) -> None:
    assert swarmot.cli.main(["mission", "check", str(MISSIONS / "default.toml")]) == 0
    out = capsys.readouterr().out
    assert "default.toml: OK" in out
    assert "drones     3 (ids 1, 2, 3)" in out
    assert "waypoints  12, extent 115 m E-W x 107 m N-S" in out
    assert "3 chemical source(s); waypoints inside a source: 5, 7, 8" in out


def test_check_error_is_one_line_exit_2(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "x"\n[home]\nlat = 123.0\nlon = 0.0\n')
    assert swarmot.cli.main(["mission", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err == f"swarmot: error: {bad}: home.lat: expected a number between -90 and 90, got 123.0\n"


def test_check_missing_file_exit_2(capsys) -> None:
    assert swarmot.cli.main(["mission", "check", "no/such.toml"]) == 2
    assert capsys.readouterr().err == "swarmot: error: no/such.toml: file not found\n"


def test_import_writes_loadable_mission_and_key(tmp_path, capsys) -> None:
    out = tmp_path / "survey.toml"
    rc = swarmot.cli.main(["mission", "import", str(MISSIONS / "samples" / "survey.plan"),
                           "-o", str(out), "--drones", "4"])
    assert rc == 0
    assert "imported 8 waypoints" in capsys.readouterr().err
    mission = load_mission(out)
    assert len(mission.drones) == 4 and len(mission.waypoints) == 8
    assert mission.swarm.key_file == (tmp_path / "survey.key").resolve()
    assert (tmp_path / "survey.key").stat().st_mode & 0o077 == 0
    # refuses to overwrite without --force
    assert swarmot.cli.main(["mission", "import", str(MISSIONS / "samples" / "survey.plan"), "-o", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert swarmot.cli.main(["mission", "import", str(MISSIONS / "samples" / "survey.waypoints"),
                             "-o", str(out), "--force", "--name", "wpl"]) == 0
    assert load_mission(out).name == "wpl"


def test_import_to_stdout(capsys) -> None:
    assert swarmot.cli.main(["mission", "import", str(MISSIONS / "samples" / "survey.waypoints")]) == 0
    out = capsys.readouterr().out
    assert "[[waypoints]]" in out and "key_file" not in out


def test_import_too_many_drones_exit_2(capsys) -> None:
    rc = swarmot.cli.main(["mission", "import", str(MISSIONS / "samples" / "survey.waypoints"), "--drones", "9"])
    assert rc == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "drones: 9 drones but only 7 waypoints" in err[0]


def test_import_with_home_override(tmp_path, capsys) -> None:
    wpl = tmp_path / "nohome.waypoints"
    wpl.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\t41.391\t-73.957\t20\t1\n")
    assert swarmot.cli.main(["mission", "import", str(wpl)]) == 2
    assert "position is 0, 0" in capsys.readouterr().err
    assert swarmot.cli.main(["mission", "import", str(wpl), "--home", "41.3905,-73.957,55", "--drones", "1"]) == 0


def test_import_unknown_suffix(tmp_path, capsys) -> None:
    f = tmp_path / "m.kml"
    f.write_text("<kml/>")
    assert swarmot.cli.main(["mission", "import", str(f)]) == 2
    assert "unknown file type '.kml'" in capsys.readouterr().err


def test_scenario_writes_simulator_file(tmp_path) -> None:
    out = tmp_path / "world.toml"
    assert swarmot.cli.main(["mission", "scenario", str(MISSIONS / "default.toml"), "-o", str(out)]) == 0
    assert out.read_text().startswith("[sensor]\n")


def test_import_creates_the_key_private_from_the_start(tmp_path, monkeypatch, capsys) -> None:
    """The key file is created 0600 (O_CREAT | O_EXCL), not written first and chmodded after."""
    import os

    opened = []
    real_open = os.open

    def spy(path, flags, mode=0o777, *args, **kwargs):
        opened.append((os.fspath(path), flags, mode))
        return real_open(path, flags, mode, *args, **kwargs)

    monkeypatch.setattr(os, "open", spy)
    old_umask = os.umask(0)
    try:
        args = ["mission", "import", str(MISSIONS / "samples" / "survey.plan"), "-o", str(tmp_path / "s.toml")]
        assert swarmot.cli.main(args) == 0
    finally:
        os.umask(old_umask)
    key = str(tmp_path / "s.key")
    assert [(flags & (os.O_CREAT | os.O_EXCL), mode) for path, flags, mode in opened if path == key] == \
        [(os.O_CREAT | os.O_EXCL, 0o600)]
    assert (tmp_path / "s.key").stat().st_mode & 0o777 == 0o600


def test_check_warns_about_a_key_others_can_read_and_the_demo_key(write_mission, tmp_path, capsys) -> None:
    from .mission_texts import VALID

    path = write_mission(VALID)
    (tmp_path / "k.key").chmod(0o644)
    assert swarmot.cli.main(["mission", "check", str(path)]) == 0
    assert "warning: mission key file" in capsys.readouterr().out
    demo = MISSIONS / "default.key"
    path.write_text(VALID.replace('key_file = "k.key"', f'key_file = "{demo}"'))
    assert swarmot.cli.main(["mission", "check", str(path)]) == 0
    assert "bundled demo key" in capsys.readouterr().out
    assert swarmot.cli.main(["mission", "check", str(MISSIONS / "default.toml")]) == 0
    assert "warning" not in capsys.readouterr().out
