"""Free local ports for children, simulators and tests: the one picker everything uses.

Ports are drawn at random in [low, high) rather than asked of the kernel (`bind(0)`), because a
caller often needs a whole block (vehicle N on base + N, ArduPilot's base + 10 k) and hands
the numbers to another process before anything is bound: random blocks make concurrent runs
and tests rarely collide, where the kernel's next ephemeral port would be the same for all of
them. MAVLink's 14540-14560, ArduPilot's 5760 and swarmot's 14900 are below the default range.

A port counts as free if it can be bound on all interfaces (0.0.0.0), without SO_REUSEADDR:
stricter than loopback alone, so nothing bound on any address is handed out.
"""

from __future__ import annotations

import os
import random
import socket
import time
from collections.abc import Iterable, Sequence

from swarmot.errors import SwarmotError

LOW, HIGH = 20000, 60000


class NoFreePorts(SwarmotError, RuntimeError):
    """No block of free ports was found in the range (one line for the user)."""


def port_free(port: int, kind: int = socket.SOCK_DGRAM, host: str = "0.0.0.0") -> bool:
    """True if nobody holds `port` (UDP by default, `kind=socket.SOCK_STREAM` for TCP)."""
    if not 1 <= port <= 65535:
        return False
    sock = socket.socket(socket.AF_INET, kind)
    try:
        sock.bind((host, port))
        return True
    except OSError:
        return False
    finally:
        sock.close()


def pick_ports(offsets: Sequence[int], *, kind: int = socket.SOCK_DGRAM, avoid: Iterable[int] = (),
               low: int = LOW, high: int = HIGH, rng: random.Random | None = None, attempts: int = 2000) -> int:
    """A base port B such that every B + offset is a free port (of `kind`) not in `avoid`."""
    rng = rng or random.Random(os.getpid() ^ time.monotonic_ns())
    avoid = set(avoid)
    span = max(offsets, default=0)
    for _ in range(attempts):
        base = rng.randrange(low, high - span)
        ports = [base + k for k in offsets]
        if not avoid.intersection(ports) and all(port_free(p, kind) for p in ports):
            return base
    raise NoFreePorts(f"no block of free {'TCP' if kind == socket.SOCK_STREAM else 'UDP'} ports found in {low}..{high}")


def free_port(*, kind: int = socket.SOCK_DGRAM, avoid: Iterable[int] = ()) -> int:
    """One free port."""
    return pick_ports([0], kind=kind, avoid=avoid)


def free_block(count: int, stride: int = 1, *, kind: int = socket.SOCK_DGRAM) -> int:
    """A base port B with B + stride * k free for k < count."""
    return pick_ports([stride * k for k in range(count)], kind=kind)
