"""An in-memory lossy broadcast bus and a small mission script, to test convergence without sockets.

`LossyBus` plays the radio: every datagram broadcast by one node is delivered to each other
node independently according to a `FaultConfig` (loss, duplication, delay) plus a small random
jitter, so deliveries are also reordered. `run_mission` drives N `SwarmNode`s through a
scripted mission (join, head, arrive, one drop-out and re-join) in simulated rounds and reports
whether, and after how many rounds, every replica equals the join of everything published.

``python -m swarmot.swarm.simulation`` sweeps the loss rate and prints the convergence table
quoted in `swarmot/swarm/README.md`.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import random
from collections import Counter
from dataclasses import dataclass, field

from .faults import FaultConfig, plan_delivery
from .node import NodeConfig, SwarmNode
from .replay import SequenceSource
from .reports import Report
from .state import MissionState

SIM_KEY = bytes(range(32))
SIM_MISSION = 7


@dataclass
class LossyBus:
    """Broadcast to every other member with independent per-receiver faults and jitter."""

    faults: FaultConfig
    rng: random.Random
    jitter: float = 0.5
    _queue: list[tuple[float, float, int, int, bytes]] = field(default_factory=list)
    _order: itertools.count[int] = field(default_factory=itertools.count)

    def broadcast(self, sender: int, receivers: list[int], data: bytes, now: float) -> None:
        for receiver in receivers:
            if receiver == sender:
                continue
            for delay in plan_delivery(self.faults, self.rng):
                at = now + delay + self.rng.uniform(0.0, self.jitter)
                heapq.heappush(self._queue, (at, self.rng.random(), next(self._order), receiver, data))

    def due(self, now: float) -> list[tuple[int, bytes]]:
        """Deliveries whose time has come, in delivery order."""
        out = []
        while self._queue and self._queue[0][0] <= now:
            _, _, _, receiver, data = heapq.heappop(self._queue)
            out.append((receiver, data))
        return out

    def __len__(self) -> int:
        return len(self._queue)


@dataclass
class MissionRun:
    converged: bool
    rounds: int  # simulated rounds until every replica equalled the truth (script included)
    settle_rounds: int  # of which after the last scripted report
    datagrams: int
    states: list[MissionState]
    truth: MissionState
    stats: Counter[str]  # summed `SwarmNode.stats` of the final nodes


def _stats(nodes: dict[int, SwarmNode]) -> Counter[str]:
    total: Counter[str] = Counter()
    for node in nodes.values():
        total.update(node.stats)
    return total


def script(n_drones: int, n_waypoints: int, rng: random.Random) -> dict[int, list[tuple[int, str, int]]]:
    """Per round, the local actions (drone, action, waypoint) of a small survey mission."""
    plan: dict[int, list[tuple[int, str, int]]] = {0: [(d, "join", -1) for d in range(1, n_drones + 1)]}
    waypoints = list(range(n_waypoints))
    rng.shuffle(waypoints)
    t = 1
    for index, waypoint in enumerate(waypoints):
        drone = index % n_drones + 1
        plan.setdefault(t, []).append((drone, "head", waypoint))
        plan.setdefault(t + 1, []).append((drone, "arrive", waypoint))
        if index % n_drones == n_drones - 1:
            t += 2
    dropper = rng.randint(1, n_drones)
    plan.setdefault(t, []).append((dropper, "drop", -1))
    plan.setdefault(t + 2, []).append((dropper, "join", -1))
    contested = rng.randrange(n_waypoints + 1, n_waypoints + 3)
    plan.setdefault(t + 3, []).extend((d, "head", contested) for d in range(1, n_drones + 1))
    return plan


def run_mission(
    n_drones: int = 4,
    n_waypoints: int = 12,
    faults: FaultConfig = FaultConfig(),
    *,
    seed: int = 0,
    max_rounds: int = 200,
    pace: int = 1,
    restart: tuple[int, int] | None = None,
    config: NodeConfig = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=None),
) -> MissionRun:
    """Play `script` over a `LossyBus`; one round is one simulated second, ticked at 4 Hz.

    `pace` spreads the script out: one scripted step every `pace` rounds (1 is a stress test
    with every drone reporting every round). `restart=(drone, round)` SIGKILLs that drone's
    companion at the start of that round (its queued datagrams are lost) and restarts it from
    its durable log, i.e. `export_reports()`, with a later boot epoch.
    """
    rng = random.Random(seed)
    bus = LossyBus(faults, random.Random(rng.random()))
    ids = list(range(1, n_drones + 1))
    nodes = {
        d: SwarmNode(d, mission=SIM_MISSION, key=SIM_KEY, sequence=SequenceSource(1_000 + d), config=config)
        for d in ids
    }
    actions = {pace * t: steps for t, steps in script(n_drones, n_waypoints, rng).items()}
    last_action = max(actions)
    published: list[Report] = []
    datagrams = 0
    steps_per_round = 4
    for round_ in range(max_rounds):
        if restart is not None and restart[1] == round_:
            dead = nodes[restart[0]]
            nodes[restart[0]] = SwarmNode(
                dead.drone, mission=SIM_MISSION, key=SIM_KEY, config=config,
                sequence=SequenceSource(1_000 + dead.drone + round_ + 1), reports=dead.export_reports(),
            )
        for d, action, waypoint in actions.get(round_, []):
            node, now = nodes[d], float(round_)
            if action == "join":
                node.join(now)
            elif action == "head":
                node.head_to(waypoint, now)
            elif action == "arrive":
                node.arrived(waypoint, rng.choice([None, 0.0, 1.5, 42.125]), now)
            elif action == "drop":
                node.drop_out(now)
        for step in range(steps_per_round):
            now = round_ + step / steps_per_round
            for d in ids:
                nodes[d].tick(now)
                for data in nodes[d].datagrams_to_send(now):
                    datagrams += 1
                    bus.broadcast(d, ids, data, now)
            for receiver, data in bus.due(now):
                nodes[receiver].receive_datagram(data, now)
        if round_ >= last_action:
            published = [f for node in nodes.values() for f in node.export_reports()]
            truth = MissionState.from_reports(published)
            states = [nodes[d].state for d in ids]
            if all(s == truth for s in states):
                return MissionRun(True, round_ + 1, round_ + 1 - last_action, datagrams, states, truth, _stats(nodes))
    truth = MissionState.from_reports(f for node in nodes.values() for f in node.export_reports())
    return MissionRun(False, max_rounds, max_rounds - last_action, datagrams, [nodes[d].state for d in ids], truth,
                      _stats(nodes))


@dataclass
class SweepRow:
    loss: float
    runs: int
    converged: int
    mean_settle: float  # rounds after the last scripted report, converged runs only
    worst_settle: int
    mean_datagrams: float


def sweep(
    losses: list[float], seeds: int, n_drones: int, n_waypoints: int, max_rounds: int, pace: int = 1
) -> list[SweepRow]:
    """Run the mission `seeds` times per loss rate (10 % duplicates, 10 % delayed up to 2 s)."""
    rows = []
    for loss in losses:
        settles, datagrams = [], []
        for seed in range(seeds):
            faults = FaultConfig(drop=loss, dup=0.1, delay=0.1, delay_max=2.0, seed=seed)
            run = run_mission(n_drones, n_waypoints, faults, seed=seed, max_rounds=max_rounds, pace=pace)
            datagrams.append(run.datagrams)
            if run.converged:
                settles.append(run.settle_rounds)
        mean = sum(settles) / len(settles) if settles else float("nan")
        rows.append(SweepRow(loss, seeds, len(settles), mean, max(settles, default=-1), sum(datagrams) / seeds))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Sweep the loss rate of the in-memory swarm bus.")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--drones", type=int, default=5)
    parser.add_argument("--waypoints", type=int, default=20)
    parser.add_argument("--max-rounds", type=int, default=200)
    parser.add_argument("--pace", type=int, default=1, help="rounds per scripted step (1 = stress)")
    parser.add_argument("--losses", default="0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9")
    args = parser.parse_args(argv)
    losses = [float(x) for x in args.losses.split(",")]
    print(f"{args.drones} drones, {args.waypoints} waypoints, dup 10%, 10% delayed up to 2 s, "
          f"{args.seeds} seeds, pace {args.pace}, budget {args.max_rounds} rounds (1 round = 1 heartbeat)")
    print("| loss | converged | rounds to settle (mean / worst) | datagrams per run |")
    print("|---:|---:|---:|---:|")
    for row in sweep(losses, args.seeds, args.drones, args.waypoints, args.max_rounds, args.pace):
        print(f"| {row.loss:.0%} | {row.converged}/{row.runs} | {row.mean_settle:.1f} / {row.worst_settle} "
              f"| {row.mean_datagrams:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
