"""The drill for real: network namespaces, veth, bridge, nft, and all seven scenarios.

These tests need root, iproute2 and nftables. CI (environment variable CI set, as `.ci/run`
runs) has them and must run them: there a missing privilege or tool FAILS the test, so a CI that
silently lost its privileges is noticed. On a developer's machine without root they are skipped
with that reason, so the README's test command still passes on a fresh machine.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from swarmot.drill import netns
from swarmot.drill.checker import loss_tolerance
from swarmot.drill.nft import TABLE, NsRules, parse_counters, ruleset

REPO = Path(__file__).resolve().parents[2]
DRILL_TIMEOUT_S = 420

pytestmark = pytest.mark.realtime  # drills fly in real time in network namespaces (minutes)


def _cannot_run(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason}; CI must run the drill", pytrace=False)
    pytest.skip(f"{reason} (as root, after scripts/install-drill-deps.sh, these run; CI runs them)")


@pytest.fixture(scope="module")
def privileged():
    if os.geteuid() != 0:
        _cannot_run("the drill tests need root (network namespaces)")
    try:
        netns.preflight()
    except netns.DrillEnvError as exc:
        _cannot_run(f"the drill cannot run here: {exc}")


def _root_view() -> tuple[str, str]:
    addrs = subprocess.run(["ip", "-o", "addr"], capture_output=True, text=True).stdout
    links = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout
    return addrs, links


def _link_names(text: str) -> set[str]:
    return {m.group(1) for m in re.finditer(r"^\d+: ([^:@]+)", text, re.M)}


def test_network_lives_only_in_its_own_namespaces_and_carries_broadcast_with_nft_loss(privileged):
    addrs_before, links_before = _root_view()
    net = netns.Network(201, (1, 2), attacker=True)
    try:
        net.create()
        addrs, links = _root_view()
        assert "10.231." not in addrs, "a drill address leaked into the root namespace"
        assert _link_names(links) == _link_names(links_before), "a drill interface leaked into the root namespace"
        assert set(net.created) <= set(netns.list_namespaces())

        d1, d2 = net.drone_ns(1), net.drone_ns(2)
        net.nft_apply(d2, ruleset(NsRules(interface="eth0", own=net.address(2), peers=(net.address(1),),
                                          swarm_port=14999, loss_percent=30)))

        def receiver():
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            s.bind(("0.0.0.0", 14999))
            s.settimeout(0.5)
            return s

        def sender():
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            return s

        rx = netns.call_in_namespace(d2, receiver)
        tx = netns.call_in_namespace(d1, sender)
        n = 2000
        got = []

        def drain():
            count = 0
            try:
                while True:
                    rx.recv(64)
                    count += 1
            except TimeoutError:
                got.append(count)

        reader = threading.Thread(target=drain)
        reader.start()
        for _ in range(n):
            tx.sendto(b"x" * 38, (net.broadcast, 14999))
            time.sleep(0.0002)
        reader.join(10)
        rx.close()
        tx.close()
        counters = parse_counters(net.nft_json(d2, TABLE))
        assert counters["swarm-in"] == n
        loss = counters["swarm-loss"] / n
        assert abs(loss - 0.30) <= loss_tolerance(0.30, n)
        assert got == [n - counters["swarm-loss"]]
    finally:
        net.destroy()
    assert not set(net.created) & set(netns.list_namespaces())
    assert not [name for name in netns.list_namespaces() if name.startswith(f"{netns.PREFIX}{os.getpid()}s201")]
    assert "10.231." not in _root_view()[0] and "10.231." not in addrs_before


def test_cleanup_removes_namespaces_of_dead_drills(privileged):
    dead = subprocess.Popen(["true"])
    dead.wait()
    name = f"{netns.PREFIX}{dead.pid}s9hub"
    netns.ip_cmd("netns", "add", name)
    try:
        proc = subprocess.run([sys.executable, "-m", "swarmot", "drill", "--cleanup"], capture_output=True,
                              text=True, cwd=REPO, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert "removed" in proc.stdout
        assert name not in netns.list_namespaces()
    finally:
        netns.ip_cmd("netns", "del", name, check=False)


# --- the whole drill, once, checked per scenario ---------------------------------------------------


@pytest.fixture(scope="module")
def drill(privileged, tmp_path_factory):
    out = tmp_path_factory.mktemp("drill")
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "swarmot", "drill", "--out", str(out)], capture_output=True,
                          text=True, cwd=REPO, timeout=DRILL_TIMEOUT_S)
    wall = time.monotonic() - started
    results = out / "results.json"
    if not results.exists():
        pytest.fail(f"the drill wrote no results (exit {proc.returncode}): {proc.stderr[-2000:]}", pytrace=False)
    doc = json.loads(results.read_text())
    return {"proc": proc, "doc": doc, "wall": wall, "out": out,
            "by": {s["scenario"]: s for s in doc["scenarios"]}}


def _check(scenario: dict, name: str) -> dict:
    return next(c for c in scenario["checks"] if c["name"] == name)


@pytest.mark.timeout(DRILL_TIMEOUT_S + 60)
@pytest.mark.parametrize("name,special", [
    ("loss", "measured loss"),
    ("battery", "battery dropout and rejoin"),
    ("crash", "restart after SIGKILL"),
    ("link", "vehicle link lost and restored"),
    ("attack", "hostile packets rejected"),
    ("fence-kill", "fence: the autopilot returned the vehicle"),
    ("wind", "fence: the autopilot returned the vehicle"),
])
def test_scenario_completes_the_mission_with_nothing_lost(drill, name, special):
    s = drill["by"].get(name)
    assert s is not None, f"scenario {name} missing from results: {drill['doc'].get('errors')}"
    failures = [f"{c['name']}: {c['detail']}" for c in s["checks"] if not c["ok"]]
    assert s["ok"], f"{name} failed (see {drill['out'] / name}): {failures}"
    m = s["metrics"]
    # The attack's insider forges ARRIVED (with the flight key) for waypoints nobody is going to: the
    # companions skip them, and the evidence lists exactly those as reported, not flown (#23).
    forged = sorted(w for _, w in m.get("forged_arrivals_sent", []))
    assert (name == "attack") == bool(forged), forged
    assert sorted(r["waypoint"] for r in m.get("reported_not_flown", [])) == forged
    assert all(r["why"] == "not flown" for r in m.get("reported_not_flown", []))
    assert m["waypoints"] == 12 and m["visited_once"] == 12 - len(forged) and m["unvisited"] == forged
    assert m["readings_lost"] == 0 and m["forged_applied"] == 0
    for common in ("mission complete", "visited exactly once", "no reading lost", "ground truth",
                   "no forged report applied", special):
        assert _check(s, common)["ok"]


def test_battery_drone_rejoined_and_flew_again(drill):
    detail = _check(drill["by"]["battery"], "battery dropout and rejoin")["detail"]
    assert "rejoined and visited" in detail, detail


def test_attack_was_real_and_bounded(drill):
    m = drill["by"]["attack"]["metrics"]
    assert m["forged_sent"] > 1000 and m["replayed_sent"] > 20 and m["garbage_sent"] > 1000
    assert m["crossflight_sent"] > 500  # an earlier flight's capture: the mission key, another flight
    mission = m["mission_time_s"]
    assert (m["forged_sent"] + m["replayed_sent"] + m["garbage_sent"] + m["crossflight_sent"]) / mission <= 2000
    assert sum(m["rejections"].values()) >= m["forged_sent"]
    for d, acct in m["attack_accounting"].items():
        assert acct["replay_in"] > 0 and acct["forged_in"] > 0 and acct["garbage_in"] > 0, (d, acct)
        assert acct["crossflight_in"] > 0 and acct["rejected_tag"] >= acct["forged_in"] + acct["crossflight_in"] \
            - acct["udp_errors"], (d, acct)


def test_loss_was_measured_near_thirty_percent(drill):
    m = drill["by"]["loss"]["metrics"]
    assert m["loss_configured"] == 0.3 and 0.2 <= m["loss_measured"] <= 0.4
    assert m["swarm_packets_in"] > 200


def test_drill_prints_the_table_and_leaves_nothing_behind(drill):
    proc = drill["proc"]
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "Traceback" not in proc.stdout + proc.stderr
    header = next(line for line in proc.stdout.splitlines() if line.startswith("scenario"))
    for col in ("loss cfg", "loss meas", "forged", "x-flight", "waypoints", "visited once", "readings lost",
                "mission s"):
        assert col in header
    for name in ("loss", "battery", "crash", "link", "attack"):
        assert re.search(rf"^{name}\s.*PASS$", proc.stdout, re.M), proc.stdout
    ours = [n for n in netns.list_namespaces() if n.startswith(netns.PREFIX)]
    assert not ours, f"namespaces left behind: {ours}"
    print(f"\ndrill wall time {drill['wall']:.0f} s")
