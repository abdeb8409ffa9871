"""The `swarmot` command line: one module per subcommand, each with `register(subparsers)`.

A subcommand module (`swarmot.cli.<command>`, `-` as `_`) defines `register(sub)` that adds its
parser with `add_command` and sets `func=run`, where `run(args) -> int` returns the exit code.
Only the module of the command being run is imported (`swarmot --help` imports none; their
one-line helps are `SUMMARIES`), and a module imports its heavy machinery (numpy, MAVSDK, the
runner) in `run`, so `--help` answers at once. User errors are raised as one of the project's own
errors (`swarmot.errors.SwarmotError`: `CliError` for options, `MissionError` for files, ...) or
as an `OSError`, and printed as one clear line with exit code 2. Anything else is a bug and keeps
its traceback: catching every `ValueError` here would hide real bugs behind a user message.
Output into a pipe whose reader went away (`swarmot mission check f | head -1`) stops quietly
with 141, as a tool killed by SIGPIPE does, not with an error line.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Any

from swarmot.errors import SwarmotError, UsageError
from swarmot.exit_codes import ExitCode

SUBCOMMANDS = ["solve", "mission", "companion", "flight-id", "run", "drill", "replay", "monitor"]  # in --help order
SUMMARIES = {
    "solve": "allocate drones to waypoints from utilities",
    "mission": "check, import and inspect mission files",
    "companion": "run one drone's companion (MAVSDK + allocator + swarm)",
    "flight-id": "print a fresh flight id (give the same one to every drone of a flight)",
    "run": "fly a mission in the simulator (OT and greedy) and print Table I",
    "drill": "fault drill: one network namespace per drone, faults, checked results",
    "replay": "play a finished run in the live page, with a time slider",
    "monitor": "the live page beside a real swarm: listens on its channel and MAVLink, sends nothing",
}

CliError = UsageError  # a wrong option or argument: `swarmot: error: <message>`, exit code 2


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser for `argv` (default: this process's arguments): the full parser of the
    command it names, and for every other command only its name and one-line help."""
    argv = sys.argv[1:] if argv is None else argv
    chosen = argv[0] if argv and not argv[0].startswith("-") else None
    parser = argparse.ArgumentParser(prog="swarmot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        if name == chosen:
            importlib.import_module(f"swarmot.cli.{name.replace('-', '_')}").register(sub)
        else:
            sub.add_parser(name, help=SUMMARIES[name])  # listed by `swarmot --help`; never parsed
    return parser


def add_command(sub: argparse._SubParsersAction, name: str, **kwargs: Any) -> argparse.ArgumentParser:
    """The parser of subcommand `name` (for its module's `register`), with its one-line help."""
    return sub.add_parser(name, help=SUMMARIES[name], **kwargs)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SwarmotError as exc:
        print(f"swarmot: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:
        return _reader_gone()
    except OSError as exc:
        print(f"swarmot: error: {_os_error(exc)}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    except KeyboardInterrupt:
        print("swarmot: interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED




def _reader_gone() -> int:
    """Point stdout at /dev/null, so the interpreter's last flush at exit cannot fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return ExitCode.READER_GONE


def _os_error(exc: OSError) -> str:
    """`[Errno 2] No such file or directory: 'x'` as `x: No such file or directory`."""
    if exc.strerror and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc.strerror or exc)


if __name__ == "__main__":
    sys.exit(main())
