"""The `swarmot` command line: one module per subcommand, each with `register(subparsers)`.

A subcommand module defines `register(sub)` that adds its parser and sets `func=run`, where
`run(args) -> int` returns the exit code. User errors are raised as `CliError` (or `ValueError`
from validation) and printed as one clear line, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = ["solve", "mission", "companion", "run", "drill"]


class CliError(Exception):
    """A user-facing error: printed as `swarmot: error: <message>`, exit code 2."""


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
    except (CliError, ValueError, OSError) as exc:
        print(f"swarmot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarmot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
