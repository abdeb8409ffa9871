"""`swarmot flight-id`: print a fresh flight id for `swarmot companion --flight`.

Every drone of one flight must be started with the same flight id, and every new flight (a
re-flight of the same mission included) with a new one: packets are signed with a key derived
from the mission key and the flight id, so captures of any other flight are rejected. The id
carries the time it was made: start every companion of the flight within an hour of it (one
restarted with its --log of the flight rejoins at any time).
"""

from __future__ import annotations

import argparse

from swarmot.cli import add_command
from swarmot.swarm.flight import format_flight_id, new_flight_id


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "flight-id", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:  # noqa: ARG001 - no options
    print(format_flight_id(new_flight_id()))
    return 0
