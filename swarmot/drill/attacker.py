"""The drill's attacker process (thin shell over `attack.py`): run inside its own namespace.

    python3 -m swarmot.drill.attacker --address 10.231.4.255 --port 14900 --bind-ip 10.231.4.254 \
        --mission-id 1 --drones 1,2,3 --waypoints 1,2,3 --manifest attacker.json

Listens to the swarm broadcast and records genuine packets, re-sends each of them later
(`--replay-after`), sends forged and garbage datagrams at the given rates, and replays a
capture of an earlier flight (`--cross-flight FILE`, one hex datagram per line) at
`--cross-flight-rate`, cycling through it, and, given this flight's key (`--insider-key FILE`,
hex: what a key holder has), the insider's packets at `--insider-rate` and `--forge-arrivals N`
signed ARRIVED forgeries (as the highest drone id) for waypoints nobody has been heard arriving
at or heading for, `--forge-arrivals-after` seconds after it started (two copies each); all
bounded by `--max-rate` (at most 2,000 packets/s). Stops by itself after
`--duration` seconds, or on SIGTERM / SIGINT. `--manifest` (JSON) says how many packets of
each kind, per claimed sender, it sent; it is rewritten every second and at exit.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import random
import select
import signal
import socket
import sys
import time
from pathlib import Path

from swarmot.drill.attack import (
    INSIDER_KINDS,
    RateLimiter,
    forged_arrival,
    forged_arrival_targets,
    forged_packet,
    garbage_packet,
    insider_packet,
    sender_of,
    waypoint_taken,
)
from swarmot.drill.nft import attack_port
from swarmot.hexkey import key_from_hex
from swarmot.swarm.packet import PACKET_SIZE, PacketError, decode

HARD_MAX_RATE = 2000.0
TICK_S = 0.005


def _ints(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one integer")
    return values


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="swarmot-drill-attacker", description=__doc__.splitlines()[0])
    p.add_argument("--address", required=True, help="swarm broadcast address")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--bind-ip", required=True, help="the attacker's own address")
    p.add_argument("--mission-id", type=int, required=True)
    p.add_argument("--drones", type=_ints, required=True)
    p.add_argument("--waypoints", type=_ints, required=True)
    p.add_argument("--forged-rate", type=float, default=300.0)
    p.add_argument("--garbage-rate", type=float, default=600.0)
    p.add_argument("--replay-after", type=_floats, default=[1.0, 8.0])
    p.add_argument("--cross-flight", type=Path, help="capture of an earlier flight: one hex datagram per line")
    p.add_argument("--cross-flight-rate", type=float, default=100.0)
    p.add_argument("--insider-key", type=Path, help="this flight's key in hex (a key holder's packets)")
    p.add_argument("--insider-rate", type=float, default=100.0)
    p.add_argument("--forge-arrivals", type=int, default=0, help="signed ARRIVED forgeries (needs --insider-key)")
    p.add_argument("--forge-arrivals-after", type=float, default=3.0, help="seconds after the start")
    p.add_argument("--skew-s", type=float, default=120.0, help="the receivers' clock-skew bound")
    p.add_argument("--max-rate", type=float, default=1500.0)
    p.add_argument("--duration", type=float, default=150.0)
    p.add_argument("--manifest", type=Path, required=True)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if not 0 < args.max_rate <= HARD_MAX_RATE:
        p.error(f"--max-rate must be in (0, {HARD_MAX_RATE:g}]")
    rates = (args.forged_rate, args.garbage_rate, args.cross_flight_rate, args.insider_rate)
    if not all(0 <= r <= HARD_MAX_RATE for r in rates) or not 0 < args.duration <= 86_400:
        p.error(f"rates must be within 0..{HARD_MAX_RATE:g} and --duration within (0, 86400]")
    if not 0 <= args.forge_arrivals <= 1000 or not 0 <= args.forge_arrivals_after <= 86_400:
        p.error("--forge-arrivals must be within 0..1000 and --forge-arrivals-after within 0..86400")
    if args.forge_arrivals and args.insider_key is None:
        p.error("--forge-arrivals needs --insider-key (the forgery is signed with the flight's key)")
    if not 0 < args.skew_s <= 86_400:
        p.error("--skew-s must be within (0, 86400]")
    return args


def read_key(path: Path | None) -> bytes | None:
    """The flight key an insider holds (hex in a file), or None."""
    if path is None:
        return None
    try:
        return key_from_hex(path.read_text())
    except ValueError:
        raise ValueError(f"{path}: not a hex key") from None


def read_capture(path: Path | None) -> list[bytes]:
    """The datagrams of a capture file (hex, one per line); each must be a 38-byte packet."""
    if path is None:
        return []
    packets = [bytes.fromhex(line) for line in path.read_text().split()]
    if any(len(p) != PACKET_SIZE for p in packets):
        raise ValueError(f"{path}: every line must be one {PACKET_SIZE}-byte datagram in hex")
    return packets


class Attacker:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.rng = random.Random(args.seed)
        self.key = self.rng.randbytes(32)  # not the mission's key: the attacker does not have it
        self.listen = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        self.listen.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        self.listen.bind(("0.0.0.0", args.port))
        self.listen.setblocking(False)
        self.senders: dict[int, socket.socket] = {}
        self.replays: list[tuple[float, int, bytes]] = []  # (due, tie, packet)
        self.limiter = RateLimiter(args.max_rate)
        self.counts: dict[str, dict[str, int]] = {
            "forged": {}, "replay": {}, "garbage": {}, "crossflight": {}, "forged-arrival": {},
            **{k: {} for k in INSIDER_KINDS}}
        self.earlier_flight = read_capture(args.cross_flight)
        self.insider_key = read_key(args.insider_key)
        self.captured = 0
        self.taken: set[int] = set()  # waypoints genuine reports had a drone arrive at or head for
        self.forged_arrivals: list[dict[str, float | int]] = []  # what was forged, for the checker
        self._pending_arrivals: list[tuple[int, int, int]] = []  # (drone, waypoint, copy) to send
        self.refused_by_cap = 0
        self.send_errors = 0
        self.started = time.time()
        self.stop = False
        self._tie = 0

    def _socket(self, port: int) -> socket.socket:
        sock = self.senders.get(port)
        if sock is None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            sock.bind((self.args.bind_ip, port))
            self.senders[port] = sock
        return sock

    def _send(self, kind: str, sender: int, data: bytes, now: float) -> bool:
        if not self.limiter.allow(now):
            self.refused_by_cap += 1
            return False
        try:
            self._socket(attack_port(kind, sender)).sendto(data, (self.args.address, self.args.port))
        except OSError:
            self.send_errors += 1
            return True  # not sent; not counted
        by = self.counts[kind]
        by[str(sender)] = by.get(str(sender), 0) + 1
        return True

    def _capture(self, now: float) -> None:
        while True:
            try:
                data, (host, _) = self.listen.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            if host == self.args.bind_ip or sender_of(data) not in self.args.drones:
                continue  # our own broadcasts, or not a swarm packet
            self.captured += 1
            self._note_genuine(data)
            for after in self.args.replay_after:
                self._tie += 1
                heapq.heappush(self.replays, (now + after, self._tie, data))

    def _note_genuine(self, data: bytes) -> None:
        """Read a genuine packet with the insider's key: which waypoints are taken."""
        if self.insider_key is None:
            return
        try:
            packet = decode(data, self.insider_key, mission=self.args.mission_id)
        except PacketError:
            return
        waypoint = waypoint_taken(packet.report)
        if waypoint is not None:
            self.taken.add(waypoint)

    def _forge_arrivals(self, wall: float) -> None:
        """Pick the targets once and queue two copies of each forgery."""
        drone = max(self.args.drones)
        for w in forged_arrival_targets(self.taken, self.args.waypoints, self.args.forge_arrivals):
            n = len(self.forged_arrivals)  # each copy of each forgery its own sequence: not a replay
            self.forged_arrivals.append({"drone": drone, "waypoint": w, "t": round(wall, 3)})
            self._pending_arrivals += [(drone, w, 2 * n), (drone, w, 2 * n + 1)]

    def _send_forged_arrivals(self, now: float) -> None:
        assert self.insider_key is not None  # parse_args: --forge-arrivals needs it
        while self._pending_arrivals:
            drone, w, copy = self._pending_arrivals[0]
            data = forged_arrival(key=self.insider_key, mission=self.args.mission_id, drone=drone, waypoint=w,
                                  now_ms=int(time.time() * 1000), copy=copy)
            if not self._send("forged-arrival", drone, data, now):
                return  # over the cap: the next tick
            self._pending_arrivals.pop(0)

    def write_manifest(self, final: bool = False) -> None:
        insider = {k: self.counts[k] for k in INSIDER_KINDS}
        doc = {
            "forged": self.counts["forged"], "replay": self.counts["replay"],
            "garbage": self.counts["garbage"], "crossflight": self.counts["crossflight"],
            "insider": insider,
            "insider_total": sum(sum(by.values()) for by in insider.values()),
            "forged_arrivals": list(self.forged_arrivals),
            "forged_arrival_total": sum(self.counts["forged-arrival"].values()),
            "captured": self.captured, "earlier_flight_capture": len(self.earlier_flight),
            "forged_total": sum(self.counts["forged"].values()),
            "replay_total": sum(self.counts["replay"].values()),
            "garbage_total": sum(self.counts["garbage"].values()),
            "crossflight_total": sum(self.counts["crossflight"].values()),
            "refused_by_rate_cap": self.refused_by_cap, "send_errors": self.send_errors,
            "max_rate": self.args.max_rate, "started": self.started, "stopped": time.time() if final else None,
            "final": final,
        }
        tmp = self.args.manifest.with_suffix(".tmp")
        tmp.write_text(json.dumps(doc, indent=1))
        os.replace(tmp, self.args.manifest)

    def run(self) -> int:
        args = self.args
        start = time.monotonic()
        forged_due = garbage_due = cross_due = insider_due = 0.0
        next_manifest = start + 1.0
        arrivals_due = args.forge_arrivals > 0
        waypoints, drones = args.waypoints, args.drones
        while not self.stop:
            now = time.monotonic()
            if now - start >= args.duration:
                break
            select.select([self.listen], [], [], TICK_S)
            now = time.monotonic()
            self._capture(now)
            while self.replays and self.replays[0][0] <= now:
                packet = self.replays[0][2]
                if not self._send("replay", sender_of(packet), packet, now):
                    break  # over the cap: keep it for the next tick
                heapq.heappop(self.replays)
            elapsed = now - start
            while forged_due < elapsed * args.forged_rate:
                sender, data = forged_packet(self.rng, key=self.key, mission=args.mission_id, drones=drones,
                                             waypoints=waypoints, now_ms=int(time.time() * 1000))
                forged_due += 1
                self._send("forged", sender, data, now)
            while garbage_due < elapsed * args.garbage_rate:
                garbage_due += 1
                self._send("garbage", 0, garbage_packet(self.rng), now)
            while self.earlier_flight and cross_due < elapsed * args.cross_flight_rate:
                packet = self.earlier_flight[int(cross_due) % len(self.earlier_flight)]
                cross_due += 1
                self._send("crossflight", sender_of(packet), packet, now)
            while self.insider_key and insider_due < elapsed * args.insider_rate:
                insider_due += 1
                kind, sender, data = insider_packet(
                    self.rng, key=self.insider_key, mission=args.mission_id, drones=drones, waypoints=waypoints,
                    now_ms=int(time.time() * 1000), skew_ms=int(args.skew_s * 1000))
                self._send(kind, sender, data, now)
            if arrivals_due and now - start >= args.forge_arrivals_after:
                arrivals_due = False
                self._forge_arrivals(time.time())
            self._send_forged_arrivals(now)
            if now >= next_manifest:
                self.write_manifest()
                next_manifest = now + 1.0
        self.write_manifest(final=True)
        return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse_args(argv)
        attacker = Attacker(args)
    except (OSError, ValueError) as exc:
        print(f"swarmot-drill-attacker: error: {exc}", file=sys.stderr)
        return 2

    def on_signal(signum, frame) -> None:  # noqa: ARG001
        attacker.stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        return attacker.run()
    except OSError as exc:
        attacker.write_manifest(final=True)
        print(f"swarmot-drill-attacker: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
