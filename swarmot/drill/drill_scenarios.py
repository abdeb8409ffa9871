"""The drill's scenarios as data (pure): which faults, triggered when, and what must be seen.

A scenario is a list of `Step`s. Each step waits for a `Trigger` (read from the companions'
logs, the simulator's ground truth or the clock) and then performs an `Act` (a simulator
control command, killing or starting a companion, starting the attacker). The shell
(`drill_run.py`) evaluates triggers by polling files and carries out the acts; it never decides
anything else. `Expect` names the scenario-specific evidence the checker looks for.

Drone ids in the definitions are *ranks* resolved against the mission (`resolve`): "last"
is the highest id, "first" the lowest, "second" the next one, so the scenarios work on any
mission with at least three drones (two for the ones that only use "first" and "last").
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import cast


def resolved(drone: int | str) -> int:
    """`drone` of a resolved scenario, whose role names `Scenario.resolve` has replaced by ids."""
    return cast(int, drone)


# --- triggers ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class AllJoined:
    """Every companion has broadcast its first report (its swarm socket is open)."""


@dataclass(frozen=True)
class AllVisited:
    """Every waypoint of the mission has been reported ARRIVED by some drone, as the swarm
    believes it: sent by a companion or received by one (an insider's forgery included)."""


@dataclass(frozen=True)
class Arrivals:
    """`drone` has reported at least `count` arrivals."""

    drone: int | str
    count: int


@dataclass(frozen=True)
class InPhase:
    """`drone`'s companion has entered flight phase `phase` (its latest `state` record)."""

    drone: int | str
    phase: str


@dataclass(frozen=True)
class LandedDisarmed:
    """Ground truth shows `drone`'s vehicle on the ground and disarmed (after the previous step)."""

    drone: int | str


@dataclass(frozen=True)
class After:
    """`seconds` after the previous step was carried out."""

    seconds: float


Trigger = AllJoined | AllVisited | Arrivals | InPhase | LandedDisarmed | After

# --- acts -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Control:
    """A simulator control command (`sitl.control`): battery, link_cut, battery_swap, ..."""

    drone: int | str
    action: str
    args: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class KillCompanion:
    """SIGKILL the companion process (and its MAVSDK server) of `drone`."""

    drone: int | str


@dataclass(frozen=True)
class StartCompanion:
    """Start `drone`'s companion again, same log file (a restart after a crash)."""

    drone: int | str


@dataclass(frozen=True)
class StartAttacker:
    """Start the attacker in its own namespace on the bridge."""


@dataclass(frozen=True)
class StopAttacker:
    """Stop the attacker (before the companions write their final states, so that every
    hostile packet counted by nft was also seen by a running companion)."""


Act = Control | KillCompanion | StartCompanion | StartAttacker | StopAttacker


@dataclass(frozen=True)
class Step:
    when: Trigger
    do: Act
    timeout_s: float = 90.0  # give up waiting for the trigger after this long (scenario fails)


# --- attacker and expectations ------------------------------------------------------------------


@dataclass(frozen=True)
class AttackPlan:
    """What the attacker sends, per second (total bounded by `max_rate`)."""

    forged_rate: float = 200.0  # signed with a wrong key, plausible content
    garbage_rate: float = 400.0  # random bytes, random lengths (some exactly 38)
    replay_after_s: tuple[float, ...] = (1.0, 8.0)  # re-send each captured packet this much later
    cross_flight_rate: float = 100.0  # packets of an earlier flight's capture (right key, other flight)
    insider_rate: float = 100.0  # a key holder's packets the mission cannot contain (this flight's key)
    forged_arrivals: int = 0  # a key holder's signed ARRIVED for waypoints nobody flew to (accepted!)
    forged_arrivals_after_s: float = 3.0  # ... sent this long after the attacker started
    max_rate: float = 1500.0  # hard bound for everything the attacker sends
    duration_s: float = 150.0  # stops by itself after this long


@dataclass(frozen=True)
class Expect:
    """Scenario-specific evidence (every scenario also gets the mission checks)."""

    dropout_rejoin: int | str | None = None  # this drone drops out on battery and rejoins
    restarted: int | str | None = None  # this drone's companion booted twice and resumed
    link_cut: int | str | None = None  # this drone's companion saw its vehicle link lost/restored
    attacker: bool = False  # attacker accounting: every hostile packet rejected
    fence_return: int | str | None = None  # this drone's vehicle is pushed out: its autopilot returns it
    companion_dead: int | str | None = None  # this companion is killed and stays dead (no exit, no final state)


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    steps: tuple[Step, ...] = ()
    loss_percent: int = 0  # nft random drop on the swarm port, inside each drone namespace
    companion_faults: str = ""  # the companion's own --faults (delay, duplication, reordering)
    attack: AttackPlan | None = None
    expect: Expect = field(default_factory=Expect)
    max_mission_s: float = 150.0

    def resolve(self, drone_ids: list[int]) -> Scenario:
        """The same scenario with rank names ("first", "second", "last") replaced by drone ids."""
        ids = sorted(drone_ids)

        def pick(d: int | str | None) -> int | None:
            if d is None or isinstance(d, int):
                if isinstance(d, int) and d not in ids:
                    raise ValueError(f"scenario {self.name}: drone {d} is not in the mission")
                return d
            try:
                return {"first": ids[0], "second": ids[1], "last": ids[-1]}[d]
            except (KeyError, IndexError):
                raise ValueError(f"scenario {self.name}: cannot resolve drone {d!r} "
                                 f"with {len(ids)} drones") from None

        def fix(obj):
            if hasattr(obj, "drone"):
                return replace(obj, drone=pick(obj.drone))
            return obj

        steps = tuple(replace(s, when=fix(s.when), do=fix(s.do)) for s in self.steps)
        e = self.expect
        expect = replace(e, dropout_rejoin=pick(e.dropout_rejoin), restarted=pick(e.restarted),
                         link_cut=pick(e.link_cut), fence_return=pick(e.fence_return),
                         companion_dead=pick(e.companion_dead))
        return replace(self, steps=steps, expect=expect)


# A gust the position controller cannot hold (`sitl.control` "wind"): the simulator's vehicle
# flies against it at up to its cruise speed (the drill's 20 m/s), so a 30 m/s gust drifts it
# north at 10 m/s: in 20 s from anywhere on the default field out through the north edge of
# its fence (160 m north). Once the gust ends, the autopilot's return flies it back.
GUST = (("east", 0.0), ("north", 30.0), ("seconds", 20.0))


def scenarios(dropout_percent: float = 25.0) -> dict[str, Scenario]:
    """The seven drills (`all`), by name, in order. `dropout_percent`: the mission's threshold."""
    failed = max(dropout_percent - 10.0, 1.0)
    return {s.name: s for s in (
        Scenario(
            "loss", "30 % swarm packet loss (nft, per receiver) with delay, duplication and reordering",
            loss_percent=30, companion_faults="dup=0.1,delay=0.3:0.4",
        ),
        Scenario(
            "battery", "a battery fails on the way to the first waypoint; swapped once landed, the drone rejoins",
            # Failing it after its first arrival instead (at 20 m/s) leaves the drone ~9.5 s
            # out (return, land, disarm, swap, arm, take off) while the other two clear the
            # field: it rejoins, but the allocator then hands the last free waypoints to the
            # drones already out there, so no arrival follows. En route to its first hop, it
            # also releases a reservation that the others must take over.
            steps=(
                Step(InPhase("second", "flying"), Control("second", "battery", (("percent", failed),))),
                Step(LandedDisarmed("second"), Control("second", "battery_swap")),
            ),
            expect=Expect(dropout_rejoin="second"),
        ),
        Scenario(
            "crash", "a companion is SIGKILLed in flight after its second arrival and restarted 0.5 s later",
            steps=(
                Step(Arrivals("second", 2), KillCompanion("second")),
                Step(After(0.5), StartCompanion("second")),
            ),
            expect=Expect(restarted="second"),
        ),
        Scenario(
            "link", "a drone's autopilot link is cut for 5 s after its first arrival",
            steps=(Step(Arrivals("first", 1), Control("first", "link_cut", (("seconds", 5.0),))),),
            expect=Expect(link_cut="first"),
        ),
        Scenario(
            "attack", "an attacker on the bridge forges (wrong key), replays captures of this and an earlier "
                      "flight, floods garbage and, holding the key, sends what the mission cannot contain "
                      "and ARRIVED for two waypoints nobody flew to (reported, not flown)",
            steps=(Step(AllJoined(), StartAttacker()), Step(AllVisited(), StopAttacker())),
            attack=AttackPlan(forged_arrivals=2),
            expect=Expect(attacker=True),
        ),
        Scenario(
            "fence-kill", "a companion is SIGKILLed while its drone flies out to its first waypoint and a gust "
                          "pushes the vehicle out through the fence: its autopilot alone turns it back and lands it",
            steps=(
                Step(InPhase("last", "flying"), KillCompanion("last")),
                Step(After(0.5), Control("last", "wind", GUST)),
                # the drill waits for the vehicle to be down ("status" changes nothing)
                Step(LandedDisarmed("last"), Control("last", "status"), timeout_s=150.0),
            ),
            expect=Expect(fence_return="last", companion_dead="last"),
        ),
        Scenario(
            "wind", "a gust pushes a drone out through the fence after its first arrival: the autopilot returns "
                    "it, its companion leaves the swarm (exit 10) and the others finish",
            steps=(Step(Arrivals("second", 1), Control("second", "wind", GUST)),),
            expect=Expect(fence_return="second"),
        ),
    )}


SCENARIO_NAMES = ("loss", "battery", "crash", "link", "attack", "fence-kill", "wind")


def extra_scenarios() -> dict[str, Scenario]:
    """Reproducers selectable by name but not part of "all".

    crash-late: the crash drill with the restart 7 s after the kill, longer than the mission's
    5 s silence timeout. Known to fail (a waypoint visited twice): the restarted companion acts
    on its recovered log before anti-entropy has told it what the others visited meanwhile.
    """
    crash = scenarios()["crash"]
    return {"crash-late": replace(
        crash, name="crash-late", title="reproducer: companion restarted 7 s after a SIGKILL (known to fail)",
        steps=(crash.steps[0], Step(After(7.0), StartCompanion("second"))))}


def select(names: str, dropout_percent: float = 25.0) -> list[Scenario]:
    """Scenarios for a `--scenario` value: one name, a comma list, or "all"."""
    table = scenarios(dropout_percent)
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    if not wanted or wanted == ["all"]:
        return list(table.values())
    table.update(extra_scenarios())
    unknown = [n for n in wanted if n not in table]
    if unknown:
        raise ValueError(f"unknown scenario {unknown[0]!r} (choose from {', '.join(table)} or all)")
    return [table[n] for n in dict.fromkeys(wanted)]
