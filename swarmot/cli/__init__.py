"""The `swarmot` command line: one module per subcommand, each with `register(subparsers)`.

A subcommand module defines `register(sub)` that adds its parser and sets `func=run`, where
`run(args) -> int` returns the exit code. User errors are raised as one of the project's own
errors (`swarmot.errors.SwarmotError`: `CliError` for options, `MissionError` for files, ...) or
as an `OSError`, and printed as one clear line with exit code 2. Anything else is a bug and keeps
its traceback: catching every `ValueError` here would hide real bugs behind a user message.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from swarmot.errors import SwarmotError, UsageError

SUBCOMMANDS = ["solve", "mission", "companion", "flight_id", "run", "drill"]

CliError = UsageError  # a wrong option or argument: `swarmot: error: <message>`, exit code 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"swarmot.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SwarmotError as exc:
        print(f"swarmot: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        print(f"swarmot: error: {_os_error(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarmot: interrupted", file=sys.stderr)
        return 130


def _os_error(exc: OSError) -> str:
    """`[Errno 2] No such file or directory: 'x'` as `x: No such file or directory`."""
    if exc.strerror and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc.strerror or exc)


if __name__ == "__main__":
    sys.exit(main())
