"""Checks shared by the subcommands: numeric options argparse cannot bound, and key warnings.

argparse's `type=float` accepts `nan`, `inf` and `-1` for a timeout; these argparse types
refuse them with a message naming the option, so a bad number never reaches a wait that
would then last forever.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

from swarmot.cli import CliError
from swarmot.mission import Mission
from swarmot.swarm.keys import key_warnings


def bounded_float(lo: float, hi: float, *, lo_open: bool = True) -> Callable[[str], float]:
    """An argparse type: a finite number in (lo, hi] (or [lo, hi] with `lo_open=False`)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        above = value > lo if lo_open else value >= lo
        if not (math.isfinite(value) and above and value <= hi):
            low = f"greater than {lo:g}" if lo_open else f"at least {lo:g}"
            raise argparse.ArgumentTypeError(f"expected a number {low} and at most {hi:g}, got {text!r}")
        return value

    return parse


def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an integer in lo..hi."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer between {lo} and {hi:,}, got {text[:40]}")
        return value

    return parse


def swarm_endpoint(text: str | None, default: tuple[str, int]) -> tuple[str, int]:
    """`--swarm ADDR:PORT` (companion, monitor), else the mission's `default`. The address's
    own checks (IPv4, broadcast or group) are the transport's; here the form and the port."""
    if not text:
        return default
    address, _, port_text = text.rpartition(":")
    try:
        port = int(port_text)
    except ValueError:
        raise CliError(f"--swarm must be ADDR:PORT, got {text!r}") from None
    if not address or not 1 <= port <= 65535:
        raise CliError(f"--swarm must be ADDR:PORT with a port 1-65535, got {text!r}")
    return address, port


def is_bundled(mission_path: str | Path) -> bool:
    """True if the file is one of swarmot's bundled missions (`missions/` of this swarmot)."""
    from swarmot.runner.bundled import missions_dir

    bundled = missions_dir()
    try:
        return bundled is not None and Path(mission_path).resolve().parent == bundled.resolve()
    except OSError:
        return False


def warn_about_key(mission: Mission, key: bytes, key_file: Path | None, prefix: str = "swarmot") -> None:
    """Print `key_warnings` for the key about to be flown with, one line each, on stderr."""
    for line in key_warnings(key, key_file, bundled_mission=is_bundled(mission.source)):
        print(f"{prefix}: warning: {line}", file=sys.stderr)
