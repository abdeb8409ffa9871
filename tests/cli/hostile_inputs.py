"""Hostile and careless input for every `swarmot` subcommand: files and invocations (issue #13).

`write_files(dir)` writes the malformed files (and a few good ones to combine with bad options);
`invocations(files)` returns (argv, must_mention) pairs, every one of them wrong somewhere, where
`must_mention` is a text the one-line error has to contain (the file or option at fault).
Kept apart from the test so the corpus can be read, and grown, on its own.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from swarmot.swarm.flight import format_flight_id, new_flight_id

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "missions" / "default.toml"
DEMO_KEY = REPO / "missions" / "default.key"
HUGE = "9" * 400  # an integer of 400 digits: fits TOML and JSON, overflows every float
FLIGHT = format_flight_id(new_flight_id())  # fresh: a companion starts no flight whose id is old


def _mission_text(**replace: str) -> str:
    text = DEFAULT.read_text().replace('key_file = "default.key"', f'key_file = "{DEMO_KEY}"')
    for key, value in replace.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
        assert n == 1, key
    return text


def _plan(items=None, home=None, **top) -> str:
    items = items if items is not None else [
        {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 41.3908, -73.9574, 20]},
        {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 41.3910, -73.9570, 20]},
    ]
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "mission": {"items": items, "plannedHomePosition": home or [41.3905, -73.957, 55.0], "version": 2}}
    doc.update(top)
    return json.dumps(doc)


def _nested_complex_plan(depth: int) -> str:
    """A plan whose one item is `depth` ComplexItems inside each other (as text: json.dumps
    itself cannot nest that deep)."""
    item = json.dumps({"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 41.3908, -73.9574, 20]})
    head = '{"type": "ComplexItem", "complexItemType": "survey", "TransectStyleComplexItem": {"Items": ['
    nested = head * depth + item + "]}}" * depth
    return _plan([]).replace('"items": []', f'"items": [{nested}]')


WPL_HOME = "0\t1\t0\t16\t0\t0\t0\t0\t41.3905\t-73.957\t55\t1\n"
WPL_ITEM = "1\t0\t3\t16\t0\t0\t0\t0\t41.3908\t-73.9574\t20\t1\n"


def write_files(d: Path) -> dict[str, Path]:
    """The corpus' files in `d`, by name."""
    d.mkdir(parents=True, exist_ok=True)
    texts: dict[str, str | bytes] = {
        # mission TOML
        "good.toml": _mission_text(),
        "huge_altitude.toml": _mission_text(altitude_m=HUGE),
        "huge_home_lat.toml": _mission_text(lat=HUGE),
        "huge_east.toml": _mission_text(east="-" + HUGE),
        "huge_id.toml": _mission_text(id=HUGE),
        "importance_1e308.toml": _mission_text().replace('name = "WP2"', 'name = "WP2"\nimportance = 1e308'),
        "ipv6.toml": _mission_text(address='"::1"'),
        "nan_speed.toml": _mission_text(cruise_speed_m_s="nan"),
        "inf_dwell.toml": _mission_text(dwell_s="inf"),
        "deep.toml": "x = " + "[" * 100_000 + "]" * 100_000 + "\n" + _mission_text(),
        "deep_inline.toml": "x = " + "{a = " * 5_000 + "1" + "}" * 5_000 + "\n",
        "digits_5000.toml": _mission_text(altitude_m="1" * 5000),
        "unknown_key.toml": _mission_text().replace("[mission]", "[mission]\nspeed = 3"),
        "bad_key_name.toml": _mission_text().replace("[mission]", '[mission]\n"a\\nb" = 3'),
        "pole.toml": _mission_text(lat="90.0"),
        "no_key.toml": _mission_text().replace(f'key_file = "{DEMO_KEY}"', 'key_file = "absent.key"'),
        "empty.toml": "",
        "not_toml.toml": "[mission\nname=",
        "binary.toml": bytes(range(256)) * 4,
        "nul.toml": _mission_text().encode() + b"\x00",
        "latin1.toml": "name = \"caf\xe9\"".encode("latin-1"),
        "two_drones.toml": _mission_text(count="2"),
        # QGroundControl plans
        "good.plan": _plan(),
        "huge_lat.plan": _plan([{"type": "SimpleItem", "command": 16, "frame": 3,
                                 "params": [0, 0, 0, 0, int(HUGE), -73.9574, 20]}]),
        "huge_home.plan": _plan(home=[int(HUGE), -73.957, 55]),
        "deep.plan": "[" * 100_000 + "]" * 100_000,
        "deep_items.plan": _nested_complex_plan(400),  # deeper than the JSON parser goes
        "nested_items.plan": _nested_complex_plan(150),  # parses; nesting is what is wrong
        "frame_list.plan": _plan([{"type": "SimpleItem", "command": 16, "frame": [3],
                                   "params": [0, 0, 0, 0, 41.3908, -73.9574, 20]}]),
        "no_version.plan": json.dumps({k: v for k, v in json.loads(_plan()).items() if k != "version"}),
        "version_2.plan": _plan(version=2),
        "below_home.plan": _plan([{"type": "SimpleItem", "command": 16, "frame": 0,
                                   "params": [0, 0, 0, 0, 41.3908, -73.9574, 20]}]),
        "command_huge.plan": _plan([{"type": "SimpleItem", "command": int(HUGE), "frame": 3,
                                     "params": [0, 0, 0, 0, 41.3908, -73.9574, 20]}]),
        "params_nested.plan": _plan([{"type": "SimpleItem", "command": 16, "frame": 3,
                                      "params": [[[[[[1]]]]]] * 7}]),
        "binary.plan": bytes(range(256)) * 4,
        "null.plan": "null",
        # QGC WPL
        "bom_good.waypoints": "\ufeffQGC WPL 110\n" + WPL_HOME + WPL_ITEM,
        "bad_header.waypoints": "QGC WPL 999\n" + WPL_HOME + WPL_ITEM,
        "huge.waypoints": "QGC WPL 110\n" + WPL_HOME + WPL_ITEM.replace("41.3908", HUGE),
        "frame_9.waypoints": "QGC WPL 110\n" + WPL_HOME + WPL_ITEM.replace("\t3\t16", "\t9\t16"),
        "below_home.waypoints": "QGC WPL 110\n" + WPL_HOME + WPL_ITEM.replace("\t20\t1", "\t-5\t1"),
        "binary.waypoints": bytes(range(256)) * 4,
        # swarmot solve
        "huge.json": '{"gamma": [[' + HUGE + ", 1], [1, 2]]}",
        "near_max.json": json.dumps({"gamma": [[1.7e308, 1.0, 2.0], [3.0, 1.7e308, 1.0]]}),
        "nan.json": '{"gamma": [[NaN, 1], [1, 2]]}',
        "deep.json": "[" * 100_000 + "]" * 100_000,
        "deep_gamma.json": '{"gamma": ' + "[" * 500 + "1" + "]" * 500 + "}",
        "ragged.json": '{"gamma": [[1, 2], [3]]}',
        "strings.json": '{"gamma": [["a", "b"]]}',
        "bool_gamma.json": '{"gamma": [[true, false]]}',
        "bad_edges.json": '{"gamma": [[1, 2]], "edges": [[2, "x"]]}',
        "huge_bounds.json": '{"gamma": [[1, 2]], "row_bounds": [0, ' + HUGE + "]}",
        "bounds_nan.json": '{"gamma": [[1, 2]], "col_bounds": [[0, NaN], [0, 1]]}',
        "empty_gamma.json": '{"gamma": []}',
        "digits_5000.json": '{"gamma": [[' + "1" * 5000 + "]]}",
        "binary.json": bytes(range(256)) * 4,
        "list.json": "[1, 2]",
        "good.csv": "1,2\n3,4\n",
        "huge.csv": f"1,{HUGE}\n2,3\n",
        "inf.csv": "1,inf\n2,3\n",
        "binary.csv": bytes(range(256)) * 4,
        "words.csv": "a,b\n",
        "huge_field.csv": '"' + "x" * 200_000 + '"\n',
        # issue #23: plan format versions QGroundControl does not write, numbers numpy cannot scale
        "version_99.plan": _plan(version=99),
        "mission_version_99.plan": _plan().replace('"version": 2}', '"version": 99}'),
        "rally_version_99.plan": _plan(rallyPoints={"points": [], "version": 99}),
        "subnormal.json": json.dumps({"gamma": [[5e-324, 5e-324], [5e-324, 5e-324]]}),
        "subnormal.csv": "5e-324,0\n0,5e-324\n",
        # more waypoints than a mission may have, in fewer bytes than it may have
        "many_waypoints.toml": _mission_text() + "".join(
            f"[[waypoints]]\neast = {i % 50 * 4.0}\nnorth = {200 + i // 50 * 4.0}\n" for i in range(2600)),
        # keys
        "short.key": "abcd\n",
        "notes.key": "not a key\n",
        "binary.key": bytes(range(256)),
        "empty.key": "",
    }
    paths = {}
    for name, content in texts.items():
        path = d / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        paths[name] = path
    paths["dir.toml"] = d / "dir.toml"
    paths["dir.toml"].mkdir(exist_ok=True)
    paths.update(write_special_files(d))
    paths["missing.toml"] = d / "missing.toml"
    paths["missing.plan"] = d / "missing.plan"
    paths["missing.json"] = d / "missing.json"
    return paths


SPECIAL_SUFFIXES = (".toml", ".plan", ".key", ".json", ".csv", ".jsonl", ".tlog")


def write_special_files(d: Path) -> dict[str, Path]:
    """Files that are not files, and files too large to be what they claim (issue #23): a FIFO
    (`fifo.*`, opening it for reading waits for a writer), a link to /dev/zero (`zero.*`, endless),
    and sparse files one byte over the size limit (`big.*`, no disk used)."""
    from swarmot.mission.files import MAX_FILE_BYTES, MAX_IMPORT_BYTES, MAX_MISSION_BYTES
    from swarmot.swarm.keys import MAX_KEY_FILE_BYTES

    paths = {}
    for suffix in SPECIAL_SUFFIXES:
        for kind in ("fifo", "zero"):
            path = d / f"{kind}{suffix}"
            if not path.exists() and not path.is_symlink():
                os.mkfifo(path) if kind == "fifo" else os.symlink("/dev/zero", path)
            paths[path.name] = path
    limits = {".toml": MAX_MISSION_BYTES, ".plan": MAX_IMPORT_BYTES, ".key": MAX_KEY_FILE_BYTES,
              ".json": MAX_FILE_BYTES}
    for suffix, limit in limits.items():
        path = d / f"big{suffix}"
        with open(path, "wb") as f:
            f.truncate(limit + 1)
        paths[path.name] = path
    paths["fifo_key.toml"] = d / "fifo_key.toml"
    paths["fifo_key.toml"].write_text(_mission_text().replace(f'key_file = "{DEMO_KEY}"',
                                                              f'key_file = "{d / "fifo.key"}"'))
    return paths


def special_invocations(f: dict[str, Path]) -> list[tuple[list[str], str]]:
    """Every file input given a FIFO, /dev/zero or an oversized file, every output a FIFO or
    /dev/zero (issue #23): each must be refused, naming the path, within 2 s."""
    out: list[tuple[list[str], str]] = []
    missions = ["fifo.toml", "zero.toml", "big.toml", "fifo.plan", "zero.plan", "big.plan", "fifo_key.toml"]
    for name in missions:
        out.append((["mission", "check", str(f[name])], name if name != "fifo_key.toml" else "fifo.key"))
    for name in ("fifo.plan", "zero.plan", "big.plan"):
        out.append((["mission", "import", str(f[name])], name))
    for name in ("fifo.json", "zero.json", "big.json", "fifo.csv", "zero.csv"):
        out.append((["solve", str(f[name])], name))
    out.append((["solve", str(f["good.csv"]), "--delta", str(f["fifo.csv"])], "fifo.csv"))
    base = ["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--flight", FLIGHT]
    log = ["--log", str(f["dir.toml"].parent / "c.jsonl")]
    for name in missions:
        out.append(([*base, "--mission", str(f[name]), *log], name if name != "fifo_key.toml" else "fifo.key"))
    good = [*base, "--mission", str(f["good.toml"])]
    for name in ("fifo.key", "zero.key", "big.key"):
        out.append(([*good, *log, "--key", str(f[name])], name))
    for name in ("fifo.jsonl", "zero.jsonl"):
        out.append(([*good, "--log", str(f[name])], name))
    for name in ("fifo.tlog", "zero.tlog"):
        out.append(([*good, *log, "--tlog", str(f[name])], name))
    run_out = ["--out", str(f["dir.toml"].parent / "runs" / "special")]
    for name in ("fifo.toml", "zero.toml", "big.toml", "fifo_key.toml"):
        out.append((["run", str(f[name]), *run_out], name if name != "fifo_key.toml" else "fifo.key"))
    for name in ("fifo.key", "zero.key", "big.key"):
        out.append((["run", str(f["good.toml"]), *run_out, "--key", str(f[name])], name))
    for name in ("fifo.toml", "zero.toml"):
        out.append((["drill", "--mission", str(f[name])], name))
        out.append((["mission", "import", str(f["good.plan"]), "--drones", "2", "-o", str(f[name]), "--force"], name))
        out.append((["mission", "scenario", str(f["good.toml"]), "-o", str(f[name])], name))
    for name in ("fifo.plan", "zero.plan"):
        out.append((["mission", "export", str(f["good.toml"]), "-o", str(f[name]), "--force"], name))
    return out


def invocations(f: dict[str, Path]) -> list[tuple[list[str], str]]:
    """(argv, text the error must contain) for every malformed invocation."""
    out: list[tuple[list[str], str]] = []
    bad_missions = [n for n in f if n.endswith((".toml", ".plan", ".waypoints"))
                    and n not in ("good.toml", "good.plan", "bom_good.waypoints", "two_drones.toml")]
    bad_numbers = ["-1", "0", "nan", "inf", "-inf", "1e999", HUGE, "abc", ""]

    # swarmot mission check / scenario / import: every bad file, named in the message.
    for name in bad_missions:
        path = str(f[name])
        out.append((["mission", "check", path], name))
        out.append((["mission", "scenario", path], name))
        if name.endswith((".plan", ".waypoints")):
            out.append((["mission", "import", path], name))
    for value in [*bad_numbers, "1000", "256"]:
        out.append((["mission", "check", str(f["good.plan"]), "--drones", value], "--drones"))
        out.append((["mission", "import", str(f["good.plan"]), "--drones", value], "--drones"))
    for home in ["nan,nan", "1,2,3,4", "91,0", "0,181", f"{HUGE},1", "inf,0", "x"]:
        out.append((["mission", "import", str(f["good.plan"]), "--home", home], "home" if "," in home else "--home"))
    out.append((["mission", "import", str(f["good.plan"]), "-o", str(f["dir.toml"] / "x" / "y.toml")], "y"))
    out.append((["mission", "scenario", str(f["good.toml"]), "-o", str(f["dir.toml"])], "dir.toml"))
    out.append((["mission"], "mission"))
    out.append((["mission", "nope"], "nope"))

    # swarmot solve: bad files and bad options, for every method.
    solve_files = [n for n in f if n.endswith((".json", ".csv")) and n != "good.csv"]
    for name in solve_files:
        for method in ("fast", "auction", "admm", "assignment"):
            out.append((["solve", str(f[name]), "--method", method], name))
    out.append((["solve", str(f["good.csv"]), "--delta", str(f["binary.csv"])], "binary.csv"))
    out.append((["solve", str(f["good.csv"]), "--delta", str(f["huge.csv"])], "huge.csv"))
    out.append((["solve", str(f["good.toml"])], "good.toml"))
    for value in ["-1", "0", "nan", "inf", "1e999", "abc"]:
        out.append((["solve", "--case-study", "--eta", value], "--eta"))
    for value in ["-1", "0", HUGE, "1.5", "abc"]:
        out.append((["solve", "--case-study", "--max-iterations", value], "--max-iterations"))
    out.append((["solve"], "--case-study"))

    # swarmot companion: each wrong option alone, everything else right (so a wrong check order
    # would connect to a vehicle, and show up as a hang), plus every bad mission file.
    good = ["--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(f["good.toml"]),
            "--swarm", "127.255.255.255:39001", "--flight", FLIGHT, "--log", str(f["dir.toml"].parent / "c.jsonl")]

    def companion(option: str, value: str | None, mention: str) -> None:
        argv = list(good)
        if option in argv:
            i = argv.index(option)
            del argv[i:i + 2]
        if value is not None:
            argv += [option, value]
        out.append((["companion", *argv], mention))

    for value in bad_numbers:
        companion("--connect-timeout", value, "--connect-timeout")
        companion("--max-mission-time", value, "--max-mission-time")
        companion("--speed", value, "--speed")
    for value in ["0", "256", "-1", "99", "abc", HUGE]:
        companion("--id", value, "--id" if value != "99" else "drone 99")
    companion("--flight", None, "--flight")
    for value in ["", "xyz", "00112233", FLIGHT + "00", "g" * 32, FLIGHT[:-1] + " ", "0x" + FLIGHT[2:]]:
        companion("--flight", value, "--flight")
    for value in ["127.0.0.1", "127.0.0.1:", "127.0.0.1:0", "127.0.0.1:70000", "[::1]:5", "::1:5",
                  "host:12", ":12", f"127.0.0.1:{HUGE}"]:
        companion("--swarm", value, "--swarm")
    for value in ["::1", "bad", "192.0.2.55", "256.1.1.1"]:
        companion("--bind", value, value)
    for value in ["::1", "eth0", "300.1.1.1"]:
        out.append((["companion", *good, "--swarm", "239.255.42.99:39002", "--interface", value], value))
    for value in ["drop=7", "x=1", "drop", "delay=a:b", "drop=nan", "delay=nan:nan", "delay=0:1e308",
                  "delay=0.5:-1", "delay=1:inf"]:
        companion("--faults", value, "--faults")
    # connection URLs MAVSDK refuses (it said so only on the companion's stderr, after start-up)
    for value in ["udpin://0.0.0.0:99999", "udpin://0.0.0.0:0", "udpout://0.0.0.0:14540", "tcpout://:5760",
                  "serial:///dev/ttyUSB0", "udp://127.0.0.1", "http://x:1", "udpin://bad host:5"]:
        companion("--connect", value, "--connect")
    for name in ("short.key", "notes.key", "binary.key", "empty.key", "missing.toml", "dir.toml"):
        companion("--key", str(f[name]), name)
    for name in bad_missions:
        companion("--mission", str(f[name]), name)
    companion("--log", str(f["dir.toml"]), "dir.toml")
    companion("--strategy", "best", "--strategy")

    # swarmot run: every bad option or file (nothing valid enough to fly).
    run_out = str(f["dir.toml"].parent / "runs" / "r")
    for option, too_big in (("--speed", "31"), ("--speed-up", "21"), ("--dwell", "601"), ("--timeout", HUGE)):
        for value in ["-1", "nan", "inf", "1e999", "abc", too_big]:
            out.append((["run", str(f["good.toml"]), "--out", run_out, option, value], option))
    for name in [*bad_missions, "missing.plan"]:
        out.append((["run", str(f[name]), "--out", run_out], name))
    for name in ("short.key", "notes.key", "binary.key", "missing.toml"):
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--key", str(f[name])], name))
    for value in ["::1", "nowhere", "1.2.3"]:
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--swarm-address", value], "--swarm-address"))
    for value in ["battery:9:20@5", "battery:1", "kill:1@x", "nope", "link:1:500@3", "battery:1:nan@1"]:
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--fault", value], "--fault"))
    for value in ["drop=2", "x", "dup=nan"]:
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--swarm-faults", value], "--swarm-faults"))
    for value in ["", '"unbalanced']:
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--companion-command", value],
                    "--companion-command"))
    for value in ["delay=0:1e308", "delay=nan:nan"]:
        out.append((["run", str(f["good.toml"]), "--out", run_out, "--swarm-faults", value], "--swarm-faults"))
    # issue #23: exited 1 after 8 s, the reason only on the companions' stderr
    out.append((["run", str(f["good.toml"]), "--out", run_out, "--vehicles",
                 "udpin://0.0.0.0:99999,udpin://0.0.0.0:14541,udpin://0.0.0.0:14542"], "99999"))
    out.append((["run", "no-such-bundled-mission", "--out", run_out], "no-such-bundled-mission"))
    out.append((["run", str(f["good.toml"]), "--out", str(f["good.toml"])], "good.toml"))
    out.append((["run", str(f["good.toml"]), "--strategy", "best"], "--strategy"))

    # swarmot drill
    for value in ["0", "-1", "abc", HUGE]:
        out.append((["drill", "--jobs", value], "--jobs"))
    for value in ["0", "nan", "inf", "-5", "500", "abc"]:
        out.append((["drill", "--speed", value], "--speed"))
    out.append((["drill", "--scenario", "nope"], "nope"))
    out.append((["drill", "--scenario", "nope,loss"], "nope"))
    for name in [*bad_missions, "two_drones.toml"]:
        out.append((["drill", "--mission", str(f[name])], name))

    out += special_invocations(f)

    # top level and flight-id
    out += [([], "COMMAND"), (["nope"], "nope"), (["flight-id", "extra"], "extra"), (["--bogus"], "COMMAND")]
    return out
