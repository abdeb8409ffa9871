"""nftables rule text for one drone namespace, and reading its counters back (pure).

Every drone namespace gets one table, `ip swarmot_drill`, with an input chain that only ever
matches UDP to the swarm port arriving on the drill interface (never loopback, so the MAVLink
link between a companion and its simulator is untouched):

* one counting rule per attacker source port (the attacker sends each kind of packet, and each
  claimed sender, from its own port), so the checker knows exactly how many hostile packets of
  each kind reached each drone;
* "swarm-in": every datagram from a peer drone (own broadcast echoes excluded);
* "swarm-loss": of those, `numgen random mod 100 < P` are counted and dropped (independent per
  receiver, like radio loss). Measured loss = swarm-loss / swarm-in.

The attacker's traffic is not subject to the loss rule: it comes from an address outside the
peer set.
"""

from __future__ import annotations

import ipaddress
import json
from dataclasses import dataclass

from swarmot.drill.attack import INSIDER_KINDS, INSIDER_OUTSIDERS

TABLE = "swarmot_drill"
SWARM_IN = "swarm-in"
SWARM_LOSS = "swarm-loss"

# Attacker source ports: base + sender field (0 when the packet carries no drone id).
FORGED_PORT_BASE = 41000
REPLAY_PORT_BASE = 42000
GARBAGE_PORT = 43000
CROSS_FLIGHT_PORT_BASE = 44000
INSIDER_PORT_BASE = 45000  # + 1000 x the insider sub-kind's index + sender (0..999)
FORGED_ARRIVAL_PORT_BASE = 55000  # + sender: the insider's ARRIVED forgeries (accepted, so not counted here)
_INSIDER_INDEX = {kind: k for k, kind in enumerate(INSIDER_KINDS)}


def attack_comment(kind: str, sender: int) -> str:
    return f"attack-{kind}-{sender}"


def attack_port(kind: str, sender: int) -> int:
    if kind == "forged":
        return FORGED_PORT_BASE + sender
    if kind == "replay":
        return REPLAY_PORT_BASE + sender
    if kind == "garbage":
        return GARBAGE_PORT
    if kind == "crossflight":
        return CROSS_FLIGHT_PORT_BASE + sender
    if kind == "forged-arrival" and 0 <= sender < 1000:
        return FORGED_ARRIVAL_PORT_BASE + sender
    if kind in _INSIDER_INDEX and 0 <= sender < 1000:
        return INSIDER_PORT_BASE + 1000 * _INSIDER_INDEX[kind] + sender
    raise ValueError(f"unknown attack kind {kind!r}")


@dataclass(frozen=True)
class NsRules:
    """Inputs for one drone namespace's ruleset."""

    interface: str  # the drill veth end inside the namespace
    own: str  # this drone's address
    peers: tuple[str, ...]  # the other drones' addresses
    swarm_port: int
    loss_percent: int = 0
    attacker: str | None = None  # attacker address, if the scenario has one
    drone_ids: tuple[int, ...] = ()  # for per-claimed-sender attack counters

    def __post_init__(self) -> None:
        for addr in (self.own, *self.peers, *([self.attacker] if self.attacker else [])):
            ipaddress.IPv4Address(addr)
        if not 0 <= self.loss_percent <= 100:
            raise ValueError(f"loss {self.loss_percent} % outside 0..100")
        if not 0 < self.swarm_port < 65536:
            raise ValueError(f"swarm port {self.swarm_port} outside 1..65535")
        if not self.interface.replace("-", "").replace("_", "").isalnum() or len(self.interface) > 15:
            raise ValueError(f"bad interface name {self.interface!r}")


def ruleset(r: NsRules) -> str:
    """The `nft -f` text for one drone namespace (replaces any previous drill table)."""
    match = f'iifname "{r.interface}" udp dport {r.swarm_port}'
    lines = []
    if r.attacker:
        insiders = tuple((kind, INSIDER_OUTSIDERS if kind == "insider-sender" else r.drone_ids)
                         for kind in INSIDER_KINDS)
        for kind, senders in (("forged", r.drone_ids), ("replay", r.drone_ids), ("garbage", (0,)),
                              ("crossflight", r.drone_ids), *insiders):
            for s in senders:
                lines.append(f'{match} ip saddr {r.attacker} udp sport {attack_port(kind, s)} '
                             f'counter comment "{attack_comment(kind, s)}"')
    if r.peers:
        peers = "{ " + ", ".join(r.peers) + " }"
        lines.append(f'{match} ip saddr {peers} counter comment "{SWARM_IN}"')
        if r.loss_percent:
            lines.append(f'{match} ip saddr {peers} numgen random mod 100 < {r.loss_percent} '
                         f'counter drop comment "{SWARM_LOSS}"')
    body = "\n".join(f"        {line}" for line in lines)
    return (f"table ip {TABLE}\n"
            f"delete table ip {TABLE}\n"
            f"table ip {TABLE} {{\n"
            f"    chain input {{\n"
            f"        type filter hook input priority filter; policy accept;\n"
            f"{body}\n"
            f"    }}\n"
            f"}}\n")


def parse_counters(text: str) -> dict[str, int]:
    """`nft -j list table ip swarmot_drill` output -> {rule comment: packets}."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"nft output is not JSON: {exc}") from None
    out: dict[str, int] = {}
    for item in doc.get("nftables", []) if isinstance(doc, dict) else []:
        rule = item.get("rule") if isinstance(item, dict) else None
        if not isinstance(rule, dict) or "comment" not in rule:
            continue
        for expr in rule.get("expr", []):
            if isinstance(expr, dict) and isinstance(expr.get("counter"), dict):
                out[rule["comment"]] = out.get(rule["comment"], 0) + int(expr["counter"].get("packets", 0))
    return out


def measured_loss(counters: list[dict[str, int]]) -> float | None:
    """Dropped / seen over several namespaces' counters (None if nothing was seen)."""
    seen = sum(c.get(SWARM_IN, 0) for c in counters)
    dropped = sum(c.get(SWARM_LOSS, 0) for c in counters)
    return dropped / seen if seen else None


def parse_udp_snmp(text: str) -> dict[str, int]:
    """The `Udp:` counters of a namespace's /proc/net/snmp ({} if absent)."""
    rows = [line.split() for line in text.splitlines() if line.startswith("Udp:")]
    if len(rows) < 2 or len(rows[0]) != len(rows[1]):
        return {}
    out = {}
    for name, value in zip(rows[0][1:], rows[1][1:], strict=True):
        try:
            out[name] = int(value)
        except ValueError:
            pass
    return out
