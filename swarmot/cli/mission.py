"""`swarmot mission check|import|export|scenario|keys`: validate, convert and inspect mission files.

A thin shell: parsing and validation live in `swarmot.mission`; this module only reads
arguments, writes files and prints. Errors are `MissionError` (a `SwarmotError`), which
`swarmot.cli.main` prints as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarmot import files
from swarmot.cli import CliError, add_command
from swarmot.cli.checks import bounded_int, is_bundled
from swarmot.errors import KeyLoadError
from swarmot.geo import GeoPoint
from swarmot.mission import (
    ImportedPlan,
    MissionError,
    import_plan_file,
    load_mission,
    parse_mission,
    plan_document,
    world_scenario_toml,
)
from swarmot.mission.containment import refuse_outside_fence
from swarmot.mission.summary import slot_lines, summarize
from swarmot.mission.writer import plan_json, toml_document
from swarmot.swarm.keys import generate_key_file, key_warnings


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(sub, "mission", description=__doc__.splitlines()[0])
    actions = parser.add_subparsers(dest="mission_command", required=True, metavar="ACTION")

    check = actions.add_parser("check", help="validate a mission file and print a summary")
    check.add_argument("file", type=Path, help="mission .toml (or a .plan / .waypoints file)")
    check.add_argument("--drones", type=bounded_int(1, 255), help="drones for a .plan/.waypoints file (default 3)")
    check.add_argument("--slots", action="store_true",
                       help="also list every drone's launch slot, in metres from home and as lat, lon")
    check.set_defaults(func=run, action=_check)

    imp = actions.add_parser("import", help="convert a QGroundControl .plan or QGC WPL 110 "
                                            ".waypoints file to a swarmot mission TOML")
    imp.add_argument("file", type=Path, help="FILE.plan or FILE.waypoints")
    imp.add_argument("-o", "--output", type=Path, help="write OUT.toml (and a fresh OUT.key) "
                                                       "instead of printing the TOML")
    imp.add_argument("--drones", type=bounded_int(1, 255), default=3, help="number of drones, ids 1..N (3)")
    imp.add_argument("--name", help="mission name (default: the file's stem)")
    imp.add_argument("--home", type=_parse_home, help="LAT,LON[,ALT]: use this home instead of the file's")
    imp.add_argument("--force", action="store_true", help="overwrite an existing output file")
    imp.set_defaults(func=run, action=_import)

    export = actions.add_parser("export", help="write a mission as a QGroundControl .plan (waypoints and geoFence)")
    export.add_argument("file", type=Path, help="mission file")
    export.add_argument("-o", "--output", type=Path, help="write OUT.plan instead of printing the JSON")
    export.add_argument("--force", action="store_true", help="overwrite an existing output file")
    export.set_defaults(func=run, action=_export)

    scenario = actions.add_parser("scenario", help="write the simulator's world scenario TOML")
    scenario.add_argument("file", type=Path, help="mission file")
    scenario.add_argument("-o", "--output", type=Path, help="write here instead of printing")
    scenario.set_defaults(func=run, action=_scenario)

    keys = actions.add_parser("keys", help="make one Ed25519 private key per drone (per-drone signatures) and "
                                           "the mission's [signatures.public_keys] table")
    keys.add_argument("file", type=Path, help="mission file")
    keys.add_argument("-o", "--output", type=Path, required=True,
                      help="directory for drone-ID.key (mode 0600, one per drone: copy each to its companion "
                           "only) and public_keys.toml (paste into the mission)")
    keys.add_argument("--force", action="store_true", help="overwrite existing key files")
    keys.set_defaults(func=run, action=_keys)


def run(args: argparse.Namespace) -> int:
    return args.action(args)


def _parse_home(text: str) -> GeoPoint:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected LAT,LON or LAT,LON,ALT, got {text!r}")
    return GeoPoint(*values)


def _check(args: argparse.Namespace) -> int:
    mission = load_mission(args.file, drone_count=args.drones)
    refuse_outside_fence(mission)
    print(f"{args.file}: OK")
    for line in summarize(mission) + (slot_lines(mission) if args.slots else []):
        print(f"  {line}")
    if mission.swarm.key is not None:
        for line in key_warnings(mission.swarm.key, mission.swarm.key_file, bundled_mission=is_bundled(args.file)):
            print(f"  warning: {line}")
    return 0


def _import(args: argparse.Namespace) -> int:
    plan = import_plan_file(args.file, home=args.home)
    output: Path | None = args.output
    name = args.name or args.file.stem
    if output is not None and output.exists() and not args.force:
        raise MissionError(f"{output}: already exists (use --force to overwrite)")
    doc = plan_document(plan, name=name, drone_count=args.drones)
    # Validate before writing anything, with the same code that will load the file later
    # (the key file is added afterwards: it does not exist yet).
    parse_mission(doc, str(args.file), args.file.parent)
    key_path = output.with_suffix(".key") if output is not None else None
    if key_path is not None:
        doc["swarm"]["key_file"] = key_path.name
    text = _import_header(plan, args.file) + toml_document(doc)
    if output is None:
        sys.stdout.write(text)
    else:
        files.check_output(output, _output_error)  # a FIFO or device: refused before a key is made for it
        if key_path is not None:
            try:
                generate_key_file(key_path)  # created 0600: never readable by others, not even briefly
            except KeyLoadError:
                pass  # an existing key is kept: other drones may already have it
        _write(output, text)
    print(f"imported {len(plan.waypoints)} waypoints from {args.file} ({plan.format}); "
          f"skipped: {plan.describe_skipped()}" + (f"; wrote {output}" if output else ""),
          file=sys.stderr)
    return 0


def _import_header(plan: ImportedPlan, source: Path) -> str:
    return (f"# Imported from {source.name} ({plan.format}) by `swarmot mission import`.\n"
            f"# Skipped items: {plan.describe_skipped()}. Schema: missions/README.md\n\n")


def _export(args: argparse.Namespace) -> int:
    mission = load_mission(args.file)
    output: Path | None = args.output
    if output is not None and output.exists() and not args.force:
        raise MissionError(f"{output}: already exists (use --force to overwrite)")
    text = json.dumps(plan_json(mission), indent=4) + "\n"
    if output is None:
        sys.stdout.write(text)
    else:
        _write(output, text)
        print(f"wrote {output}: {len(mission.waypoints)} waypoints, fence {mission.geofence.describe()[0]}",
              file=sys.stderr)
    return 0


def _scenario(args: argparse.Namespace) -> int:
    text = world_scenario_toml(load_mission(args.file))
    if args.output is None:
        sys.stdout.write(text)
    else:
        _write(args.output, text)
    return 0


def _keys(args: argparse.Namespace) -> int:
    from swarmot.swarm.keys import (
        OPERATOR_KEY_NAME,
        drone_key_name,
        generate_drone_keys,
        generate_operator_key,
        public_keys_toml,
    )

    mission = load_mission(args.file)
    if args.output.exists() and not args.output.is_dir():
        raise KeyLoadError(f"--output {str(args.output)!r} is not a directory")
    ids = [d.id for d in mission.drones]
    try:
        public = generate_drone_keys(args.output, ids, overwrite=args.force)
        operator = generate_operator_key(args.output, overwrite=args.force)
    except OSError as exc:
        raise KeyLoadError(f"cannot write keys to {str(args.output)!r}: {exc.strerror or exc}") from None
    table = public_keys_toml(public, operator)
    (args.output / "public_keys.toml").write_text(table, encoding="ascii")
    print(f"# {len(ids)} private keys in {args.output}/ ({drone_key_name(ids[0])} ...): give drone N only "
          f"its own (`swarmot companion --drone-key`); {OPERATOR_KEY_NAME} signs operator commands "
          f"(return all, land): keep it on the ground station. Add this to {args.file}:", file=sys.stderr)
    print(table, end="")
    return 0


def _write(output: Path, text: str) -> None:
    """Write an output file: a FIFO (which would block), /dev/zero or a folder is refused, naming it."""
    with files.open_output(output, "w", _output_error, encoding="utf-8") as f:
        f.write(text)


def _output_error(problem: str) -> CliError:
    return CliError(f"-o/--output: {problem}")
