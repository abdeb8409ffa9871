"""``swarmot-sitl conformance record URL --autopilot px4 --out FILE`` / ``... replay FIXTURE``
(also ``python3 -m sitl.conformance``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None, prog: str = "python3 -m sitl.conformance") -> int:
    try:
        return _main(argv, prog)
    except KeyError as exc:
        print(f"{prog}: error: not a conformance fixture (it has no {exc.args[0]!r})", file=sys.stderr)
        return 2
    except json.JSONDecodeError as exc:
        print(f"{prog}: error: the fixture is not JSON ({exc})", file=sys.stderr)
        return 2
    except (OSError, ValueError, TimeoutError) as exc:  # a missing file, a bad value, a vehicle that never answers
        where = f"{exc.filename}: " if isinstance(exc, OSError) and exc.filename else ""
        print(f"{prog}: error: {where}{exc.strerror if isinstance(exc, OSError) and exc.strerror else exc}",
              file=sys.stderr)
        return 2


def _main(argv: list[str] | None, prog: str) -> int:
    p = argparse.ArgumentParser(prog=prog,
                                description="Record a real autopilot's answers to the conformance scripts, or "
                                            "replay them against swarmot-sitl.")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="drive a (real) vehicle through every script, write the fixture")
    r.add_argument("url", help="pymavlink URL: udpin:127.0.0.1:14540 (PX4 SITL), tcp:127.0.0.1:5760 (ArduCopter)")
    r.add_argument("--autopilot", choices=["px4", "ardupilot"], required=True)
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--recorded-from", default="", help="which build answered (free text, kept in the fixture)")
    r.add_argument("--simulator-option", action="append", default=[], dest="simulator_options",
                   help="a swarmot-sitl option modelling this version (repeatable; e.g. "
                        "--simulator-option=--px4-command-int-frames=global-int)")
    r.add_argument("--home", help="LAT,LON,ALT the vehicle was started at (default: missions/default.toml's)")
    r.add_argument("--sysid", type=int, default=1)
    r.add_argument("--only", action="append", help="run only this script (repeatable; for trying the recorder)")
    rp = sub.add_parser("replay", help="run a fixture's scripts against swarmot-sitl and list the differences")
    rp.add_argument("fixture", type=Path)
    rp.add_argument("--url", help="replay against a running vehicle instead of starting swarmot-sitl")
    rp.add_argument("--all", action="store_true", help="also list the differences in the exceptions list")
    args = p.parse_args(argv)
    if args.cmd == "record":
        from sitl.conformance.record import home_from, record

        fixture = record(args.url, args.autopilot, args.out, args.recorded_from, args.simulator_options,
                         home_from(args.home), args.sysid, set(args.only) if args.only else None)
        print(f"conformance: {len(fixture['exchanges'])} exchanges -> {args.out}"
              + (f"; aborted: {fixture['aborted']}" if fixture["aborted"] else ""))
        return 0
    from sitl.conformance.replay import format_report, replay_file

    result = replay_file(args.fixture, url=args.url)
    print(format_report(result, show_excepted=args.all))
    return 1 if result.mismatches else 0


if __name__ == "__main__":
    sys.exit(main())
