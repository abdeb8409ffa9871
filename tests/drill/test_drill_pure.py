"""Pure drill parts: nft rule text and counters, hostile packets, scenario definitions, table."""

from __future__ import annotations

import json
import random
from collections import Counter

import pytest

from swarmot.drill.attack import (
    FORGED_READING_MIN,
    FORGED_VERSION_MIN,
    INSIDER_KINDS,
    NON_MEMBER,
    RateLimiter,
    forged_packet,
    garbage_packet,
    insider_packet,
    is_forged_content,
    sender_of,
)
from swarmot.drill.checker import check
from swarmot.drill.drill_report import COLUMNS, rejection_lines, results_document, table
from swarmot.drill.drill_scenarios import (
    SCENARIO_NAMES,
    Arrivals,
    Control,
    Expect,
    InPhase,
    KillCompanion,
    Scenario,
    Step,
    scenarios,
    select,
)
from swarmot.drill.nft import NsRules, attack_port, measured_loss, parse_counters, parse_udp_snmp, ruleset
from swarmot.swarm import PacketError, Reason, ReplayGuard, decode, encode
from swarmot.swarm.reports import Arrived

from .drill_fakes import good_run

KEY = bytes(range(32))

# --- nft --------------------------------------------------------------------------------------


def rules(**kw) -> NsRules:
    base = dict(interface="eth0", own="10.231.1.1", peers=("10.231.1.2", "10.231.1.3"), swarm_port=14900)
    return NsRules(**{**base, **kw})


def test_ruleset_only_touches_the_swarm_port_on_the_drill_interface():
    text = ruleset(rules(loss_percent=30, attacker="10.231.1.254", drone_ids=(1, 2, 3)))
    body = [line.strip() for line in text.splitlines() if "udp dport" in line]
    # forged, replay, garbage, earlier flight, insider (each sub-kind but "sender" x 3 drones, + 2
    # outsiders); peers in, loss
    assert len(body) == 3 + 3 + 1 + 3 + (len(INSIDER_KINDS) - 1) * 3 + 2 + 2
    assert all(line.startswith('iifname "eth0" udp dport 14900 ') for line in body)
    assert not any("lo" == w.strip('"') for line in body for w in line.split())
    loss = [line for line in body if "drop" in line]
    assert loss == ['iifname "eth0" udp dport 14900 ip saddr { 10.231.1.2, 10.231.1.3 } '
                    'numgen random mod 100 < 30 counter drop comment "swarm-loss"']
    assert "10.231.1.1" not in text.replace("10.231.1.254", "")  # own echoes are never counted or dropped
    assert 'udp sport 42003 counter comment "attack-replay-3"' in text
    assert 'udp sport 44002 counter comment "attack-crossflight-2"' in text
    assert text.startswith("table ip swarmot_drill\ndelete table ip swarmot_drill\n")  # idempotent reload


def test_ruleset_without_loss_or_attacker_only_counts():
    text = ruleset(rules())
    assert "drop" not in text and "attack" not in text and '"swarm-in"' in text


@pytest.mark.parametrize("bad", [dict(loss_percent=101), dict(swarm_port=0), dict(own="10.231.1"),
                                 dict(interface="eth0; drop"), dict(interface="x" * 16)])
def test_rules_validate_their_inputs(bad):
    with pytest.raises(ValueError):
        rules(**bad)


def test_attack_ports_are_distinct_per_kind_and_sender():
    ports = {attack_port(k, s) for k in ("forged", "replay", "crossflight") for s in (1, 2, 3)}
    assert len(ports | {attack_port("garbage", 0)}) == 10
    insider = {attack_port(k, s) for k in INSIDER_KINDS for s in (0, 1, 2, 3, NON_MEMBER)}
    assert len(insider) == 5 * len(INSIDER_KINDS) and not insider & ports and max(insider) < 65536
    with pytest.raises(ValueError):
        attack_port("other", 1)


NFT_JSON = json.dumps({"nftables": [
    {"metainfo": {"version": "1.0.6"}},
    {"table": {"family": "ip", "name": "swarmot_drill", "handle": 3}},
    {"chain": {"family": "ip", "table": "swarmot_drill", "name": "input"}},
    {"rule": {"comment": "swarm-in", "expr": [{"match": {}}, {"counter": {"packets": 376, "bytes": 14288}}]}},
    {"rule": {"comment": "swarm-loss", "expr": [{"counter": {"packets": 103, "bytes": 3914}}, {"drop": None}]}},
    {"rule": {"expr": [{"counter": {"packets": 5, "bytes": 1}}]}},
]})


def test_parse_counters_reads_commented_rules():
    assert parse_counters(NFT_JSON) == {"swarm-in": 376, "swarm-loss": 103}
    assert measured_loss([parse_counters(NFT_JSON)]) == pytest.approx(103 / 376)
    assert measured_loss([{}]) is None
    with pytest.raises(ValueError):
        parse_counters("not json")


def test_parse_udp_snmp():
    text = ("Ip: Forwarding DefaultTTL\nIp: 1 64\n"
            "Udp: InDatagrams NoPorts InErrors OutDatagrams RcvbufErrors\nUdp: 1015 55 2 985 2\n"
            "UdpLite: InDatagrams\nUdpLite: 0\n")
    assert parse_udp_snmp(text) == {"InDatagrams": 1015, "NoPorts": 55, "InErrors": 2, "OutDatagrams": 985,
                                    "RcvbufErrors": 2}
    assert parse_udp_snmp("") == {}


# --- hostile packets ------------------------------------------------------------------------------


def test_forged_packets_are_plausible_but_never_decode_with_the_mission_key():
    rng = random.Random(1)
    wrong = rng.randbytes(32)
    for _ in range(500):
        sender, data = forged_packet(rng, key=wrong, mission=1, drones=[1, 2, 3], waypoints=list(range(1, 13)),
                                     now_ms=1_800_000_000_000)
        assert len(data) == 38 and sender_of(data) == sender and sender in (1, 2, 3)
        with pytest.raises(PacketError) as exc:
            decode(data, KEY, mission=1)
        assert exc.value.reason is Reason.TAG
        content = decode(data, wrong, mission=1).report  # with the attacker's own key it is well formed
        if type(content).__name__ != "Heartbeat":
            rec = {"report": type(content).__name__, "reading": getattr(content, "reading", None),
                   "version": getattr(content, "version", None)}
            assert is_forged_content(rec), content


def test_insider_packets_are_refused_by_a_node_for_exactly_the_reason_they_aim_at():
    """A key holder's packets (this flight's key, fresh sequences): none is applied, none
    raises, and each is counted under its sub-kind's reason, the one the drill checks."""
    from swarmot.swarm import NodeConfig, SequenceSource, SwarmNode
    from swarmot.swarm.node import FIELD_CLOCK_SKEW_S

    now_ms = 1_800_000_000_000
    rng = random.Random(4)
    receiver = SwarmNode(3, mission=1, key=KEY, sequence=SequenceSource(now_ms), members=(1, 2, 3),
                         waypoints=range(1, 13), wall_offset_s=now_ms / 1000, flight_start_ms=now_ms - 13_000,
                         config=NodeConfig(silence_timeout=None, max_clock_skew_s=FIELD_CLOCK_SKEW_S))
    seen = {kind: 0 for kind in INSIDER_KINDS}
    for k in range(2000):
        kind, sender, data = insider_packet(rng, key=KEY, mission=1, drones=[1, 2], waypoints=list(range(1, 13)),
                                            now_ms=now_ms + k, skew_ms=int(FIELD_CLOCK_SKEW_S * 1000))
        assert sender_of(data) == sender and attack_port(kind, sender)
        events = receiver.receive_datagram(data, k / 1000)
        assert [e.reason.value for e in events] == [INSIDER_KINDS[kind]], (kind, events)
        seen[kind] += 1
    assert min(seen.values()) > 250
    assert receiver.state.fact_count() == 0 and receiver.rejections == Counter(
        {INSIDER_KINDS[k]: n for k, n in seen.items()})
    for kind in ("join", "head_to", "drop_out"):  # and the version-cap statuses about itself grounded nothing
        step = receiver.head_to(4, 2.1) if kind == "head_to" else getattr(receiver, kind)(2.1)
        assert not any(type(e).__name__ == "CannotReport" for e in step), step


def test_the_version_cap_insider_aims_at_every_status_kind_and_at_the_receiver_itself():
    from swarmot.drill.attack import version_cap_report
    from swarmot.swarm.reports import VERSION_MAX

    rng = random.Random(5)
    made = [version_cap_report(rng, drones=[1, 2, 3], waypoints=[1, 2], marked_version=15_000_001)
            for _ in range(300)]
    assert {type(r).__name__ for r in made} == {"Dropout", "Join", "Heading"}
    assert {r.drone for r in made} == {1, 2, 3} and {r.version for r in made} == {VERSION_MAX, 15_000_001}
    assert any(type(r).__name__ == "Dropout" and r.cause == 4 for r in made)  # SILENT, the packet


def test_garbage_never_decodes_and_never_claims_a_drone():
    rng = random.Random(2)
    reasons = set()
    for _ in range(2000):
        data = garbage_packet(rng)
        assert 0 <= len(data) <= 120
        assert sender_of(data) == 0
        with pytest.raises(PacketError) as exc:
            decode(data, KEY, mission=1)
        reasons.add(exc.value.reason)
    assert {Reason.SHORT, Reason.LONG, Reason.MAGIC, Reason.TAG} <= reasons


def test_an_earlier_flights_capture_is_genuine_but_fails_this_flights_tag():
    from swarmot.drill.attack import earlier_flight_capture
    from swarmot.swarm import NodeConfig, SequenceSource, SwarmNode
    from swarmot.swarm.flight import flight_key

    this_flight = flight_key(KEY, bytes(16), mission_id=1)
    capture = earlier_flight_capture(random.Random(3), mission_key=KEY, mission=1, drones=[1, 2, 3],
                                     waypoints=list(range(1, 13)), now_ms=1_800_000_000_000, count=300)
    assert len(capture) == 300 and all(len(p) == 38 and sender_of(p) in (1, 2, 3) for p in capture)
    node = SwarmNode(9, mission=1, key=this_flight, sequence=SequenceSource(boot_ms=1),
                     config=NodeConfig(silence_timeout=None))
    for data in capture:
        node.receive_datagram(data, 0.0)
    assert node.rejections == {"tag": 300} and not node.state.visited()


def test_a_replayed_genuine_packet_is_refused_by_the_guard():
    genuine = encode(Arrived(2, 5, 1000), key=KEY, mission=1, sender=2, seq=(1 << 20) + 1)
    guard = ReplayGuard()
    decode(genuine, KEY, mission=1, replay=guard)
    with pytest.raises(PacketError) as exc:
        decode(genuine, KEY, mission=1, replay=guard)
    assert exc.value.reason in (Reason.REPLAY, Reason.STALE)


def test_forged_content_markers():
    assert is_forged_content({"report": "Arrived", "reading": FORGED_READING_MIN})
    assert not is_forged_content({"report": "Arrived", "reading": 1000})
    assert not is_forged_content({"report": "Arrived", "reading": -2147483648})
    assert is_forged_content({"report": "Join", "version": FORGED_VERSION_MIN})
    assert not is_forged_content({"report": "Heading", "version": 12})


def test_rate_limiter_bounds_the_rate():
    lim = RateLimiter(2000)
    t, sent = 0.0, 0
    for _ in range(100_000):  # 10 s of 10 kHz attempts
        t += 1e-4
        sent += lim.allow(t)
    assert 19_000 <= sent <= 20_200


# --- scenarios -------------------------------------------------------------------------------------


def test_seven_scenarios_in_order():
    table_ = scenarios()
    assert tuple(table_) == SCENARIO_NAMES == ("loss", "battery", "crash", "link", "attack", "fence-kill", "wind")
    assert table_["loss"].loss_percent == 30 and "delay" in table_["loss"].companion_faults
    assert table_["attack"].attack is not None and table_["attack"].attack.max_rate <= 2000


def test_battery_scenario_fails_below_the_dropout_threshold():
    sc = scenarios(dropout_percent=25.0)["battery"]
    control = sc.steps[0].do
    assert isinstance(control, Control) and control.action == "battery"
    assert dict(control.args)["percent"] < 25.0
    assert sc.steps[1].do.action == "battery_swap"


def test_resolve_turns_ranks_into_ids():
    sc = scenarios()["crash"].resolve([7, 3, 5])
    assert sc.steps[0].when == Arrivals(5, 2) and sc.steps[0].do == KillCompanion(5)
    assert sc.expect.restarted == 5
    b = scenarios()["battery"].resolve([1, 2, 3])
    assert b.steps[0].when == InPhase(2, "flying") and b.expect.dropout_rejoin == 2


def test_resolve_rejects_unknown_drones():
    with pytest.raises(ValueError):
        Scenario("x", "x", steps=(Step(Arrivals(9, 1), KillCompanion(9)),)).resolve([1, 2, 3])
    with pytest.raises(ValueError):
        scenarios()["crash"].resolve([1])


def test_select():
    assert [s.name for s in select("all")] == list(SCENARIO_NAMES)
    late = select("crash-late")[0]
    assert late.steps[1].when.seconds == 7.0 and late.expect.restarted == "second"
    assert [s.name for s in select("attack, loss,attack")] == ["attack", "loss"]
    with pytest.raises(ValueError, match="unknown scenario 'nope'"):
        select("loss,nope")


# --- table -------------------------------------------------------------------------------------------


def test_table_and_results_document():
    v = check(good_run(Scenario("loss", "t", loss_percent=30, expect=Expect())))
    text = table([v])
    lines = text.splitlines()
    assert all(c in lines[0] for c in COLUMNS)
    assert lines[2].split()[0] == "loss" and lines[2].split()[-1] == "FAIL"  # 100 in, 0 dropped
    doc = results_document([v], mission="m", wall_s=12.34, jobs=5)
    assert doc["ok"] is False and doc["wall_time_s"] == 12.3 and doc["scenarios"][0]["scenario"] == "loss"
    json.dumps(doc)


def test_rejection_lines():
    v = check(good_run())
    assert rejection_lines([v]) == []
    v.metrics["rejections"] = {"tag": 5, "replay": 2}
    assert rejection_lines([v]) == ["plain: rejected by reason (final states): replay 2, tag 5"]


def test_forged_arrivals_are_accepted_by_a_node_and_aim_at_untaken_waypoints():
    """The insider's ARRIVED forgery is genuine on the wire: a node applies it (nothing but the
    evidence refutes it), its content is not marked, and it aims where no drone is going."""
    from swarmot.drill.attack import FORGED_ARRIVAL_READING, forged_arrival, forged_arrival_targets, waypoint_taken
    from swarmot.swarm import Heading, NodeConfig, SequenceSource, SwarmNode
    from swarmot.swarm.node import FIELD_CLOCK_SKEW_S

    heard = [Heading(1, 12, 2), Arrived(2, 3, 0), Heading(2, 9, 3)]
    taken = {w for r in heard if (w := waypoint_taken(r)) is not None}
    assert forged_arrival_targets(taken, list(range(1, 13)), 2) == [11, 10]
    assert forged_arrival_targets(set(range(1, 13)), list(range(1, 13)), 2) == []
    now_ms = 1_800_000_000_000
    node = SwarmNode(1, mission=1, key=KEY, sequence=SequenceSource(now_ms), members=(1, 2, 3),
                     waypoints=range(1, 13), wall_offset_s=now_ms / 1000,
                     config=NodeConfig(silence_timeout=None, max_clock_skew_s=FIELD_CLOCK_SKEW_S))
    copies = [forged_arrival(key=KEY, mission=1, drone=3, waypoint=11, now_ms=now_ms, copy=k) for k in (0, 1)]
    assert copies[0] != copies[1] and sender_of(copies[0]) == 3 and attack_port("forged-arrival", 3)
    node.receive_datagrams(copies, 0.0)
    assert node.state.arrivals() == {11: {3: FORGED_ARRIVAL_READING}} and not node.rejections
    assert not is_forged_content({"report": "Arrived", "reading": FORGED_ARRIVAL_READING})


def test_attack_scenario_forges_arrivals_and_the_attacker_needs_the_key_for_it():
    from swarmot.drill.attacker import parse_args

    assert scenarios()["attack"].attack.forged_arrivals == 2
    base = ["--address", "10.0.0.255", "--port", "14900", "--bind-ip", "10.0.0.254", "--mission-id", "1",
            "--drones", "1,2,3", "--waypoints", "1,2,3", "--manifest", "m.json"]
    with pytest.raises(SystemExit):
        parse_args([*base, "--forge-arrivals", "2"])  # no --insider-key
    assert parse_args([*base, "--forge-arrivals", "2", "--insider-key", "k.hex"]).forge_arrivals == 2
