"""Real sockets, loopback only: several endpoints on 127.0.0.1 share a port and converge."""

from __future__ import annotations

import asyncio

import pytest

from swarmot.ports import free_port as free_udp_port
from swarmot.swarm import FaultConfig, NodeConfig, SequenceSource, SwarmNode
from swarmot.swarm.transport import SwarmTransport, TransportConfig

from .swarm_endpoint import SwarmEndpoint
from .swarm_strategies import KEY, MISSION

FAST = NodeConfig(heartbeat_interval=0.1, orphan_push_interval=0.2, silence_timeout=None)


def loopback_configs():
    return [
        pytest.param(TransportConfig.loopback_broadcast, id="broadcast-127.255.255.255"),
        pytest.param(TransportConfig.loopback_multicast, id="multicast-on-lo"),
    ]


@pytest.mark.timeout(20)
@pytest.mark.parametrize("make_config", loopback_configs())
def test_every_endpoint_receives_every_datagram(make_config):
    async def main():
        config = make_config(free_udp_port())
        inboxes: list[list[bytes]] = [[], [], []]
        transports = [await SwarmTransport.open(config, inbox.extend) for inbox in inboxes]
        try:
            for i in range(5):
                transports[0].send(b"hello %d" % i)
            for _ in range(100):
                if all(len(inbox) >= 5 for inbox in inboxes):
                    break
                await asyncio.sleep(0.02)
        finally:
            for t in transports:
                t.close()
        return inboxes

    inboxes = asyncio.run(main())
    for inbox in inboxes:  # the sender hears its own broadcast too
        assert sorted(inbox) == [b"hello %d" % i for i in range(5)]


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "make_config, faults",
    [
        (TransportConfig.loopback_broadcast, FaultConfig()),
        (TransportConfig.loopback_multicast, FaultConfig(drop=0.3, dup=0.1, delay=0.1, delay_max=0.05, seed=5)),
    ],
    ids=["broadcast-clean", "multicast-30pct-loss"],
)
def test_three_companions_on_loopback_converge(make_config, faults):
    async def main():
        config = make_config(free_udp_port(), faults=faults)
        nodes = [
            SwarmNode(d, mission=MISSION, key=KEY, sequence=SequenceSource(10_000 + d), config=FAST)
            for d in (1, 2, 3)
        ]
        endpoints = [SwarmEndpoint(n, config, tick_interval=0.02) for n in nodes]
        for e in endpoints:
            await e.start()
        try:
            loop = asyncio.get_running_loop()
            now = loop.time()
            for n in nodes:
                n.join(now)
            nodes[0].head_to(11, now)
            nodes[1].head_to(11, now)  # conflict: drone 1 wins
            nodes[2].arrived(5, 0.75, now)
            for e in endpoints:
                e.flush()
            deadline = loop.time() + 10
            while loop.time() < deadline:
                states = [n.state for n in nodes]
                if all(s == states[0] for s in states) and states[0].fact_count() == 4:
                    break
                await asyncio.sleep(0.05)
        finally:
            stats = [dict(e.transport.stats) for e in endpoints]
            for e in endpoints:
                await e.stop()
        return nodes, stats

    nodes, stats = asyncio.run(main())
    states = [n.state for n in nodes]
    assert all(s == states[0] for s in states)
    assert states[0].reservations() == {1: 11}
    assert states[0].readings() == {5: 0.75}
    assert states[0].active_drones() == (1, 2, 3)
    for n in nodes:
        # nothing forged or corrupted on the wire; injected duplicates are caught as replays
        assert set(n.rejections) <= ({"replay"} if faults.dup else set())
        assert n.stats["own_echo"] > 0
    if faults.active:
        assert sum(s.get("dropped", 0) for s in stats) > 0


def test_transport_config_knows_multicast_from_broadcast():
    assert TransportConfig.loopback_multicast(1).multicast
    assert not TransportConfig.loopback_broadcast(1).multicast
    assert not TransportConfig().multicast


@pytest.mark.realtime
@pytest.mark.timeout(40)
def test_sigkilled_companion_restarts_from_its_log_and_is_not_taken_for_a_replay(tmp_path):
    """A real process on loopback: kill -9 it mid-mission, restart it, peers accept it at once."""
    import subprocess
    import sys
    from pathlib import Path

    from swarmot.swarm.state import StatusKind

    child = Path(__file__).with_name("swarm_companion_child.py")
    log = tmp_path / "drone2.log"

    async def main():
        port = free_udp_port()
        observer = SwarmNode(1, mission=MISSION, key=KEY, sequence=SequenceSource(10_000), config=FAST)
        endpoint = SwarmEndpoint(observer, TransportConfig.loopback_broadcast(port), tick_interval=0.02)
        await endpoint.start()
        loop = asyncio.get_running_loop()
        observer.join(loop.time())

        async def wait_for_heading(waypoint: int) -> None:
            deadline = loop.time() + 10
            while loop.time() < deadline:
                status = observer.state.status(2)
                if status is not None and status.kind is StatusKind.HEADING and status.waypoint == waypoint:
                    return
                await asyncio.sleep(0.05)
            raise AssertionError(f"drone 2 never seen heading to {waypoint}: {observer.state!r}")

        def spawn(waypoint: int) -> subprocess.Popen:
            return subprocess.Popen(
                [sys.executable, str(child), str(port), str(log), str(waypoint)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            )

        first = spawn(5)
        try:
            await wait_for_heading(5)
            version_before = observer.state.version_of(2)
            seq_before = observer.peer_sequence(2)
            await asyncio.sleep(0.2)  # let it write its log
            first.kill()  # SIGKILL: no cleanup, no goodbye
            first.wait(timeout=5)
            second = spawn(6)
            try:
                await wait_for_heading(6)
                await asyncio.sleep(0.3)  # heartbeats from the new incarnation keep arriving
            finally:
                second.kill()
                second.wait(timeout=5)
        finally:
            if first.poll() is None:
                first.kill()
            await endpoint.stop()
        return observer, version_before, seq_before

    observer, version_before, seq_before = asyncio.run(main())
    assert observer.state.version_of(2) == version_before + 1  # continued from its log
    assert observer.peer_sequence(2) > seq_before
    assert not observer.rejections, observer.rejections  # no "replay" / "stale" for the new boot
    assert observer.state.active_drones() == (1, 2)


def test_transport_config_from_cli_strings():
    config = TransportConfig.from_cli("239.255.42.99:15000", interface="127.0.0.1", faults="drop=0.3,seed=1")
    got = (config.address, config.port, config.interface, config.multicast)
    assert got == ("239.255.42.99", 15000, "127.0.0.1", True)
    assert config.faults == FaultConfig(drop=0.3, seed=1)
    assert TransportConfig.from_cli("10.42.255.255").port == 14650
    for bad in ("nonsense:1", "10.0.0.1:x", "10.0.0.1:70000"):
        with pytest.raises(ValueError):
            TransportConfig.from_cli(bad)
    with pytest.raises(ValueError, match="interface"):
        TransportConfig.from_cli("239.1.1.1", interface="eth0")


@pytest.mark.parametrize("radio", ["udp", "virtual"])
def test_the_udp_radio_and_its_in_memory_twin_behave_alike(radio):
    """Same calls, same deliveries: every radio on the channel gets each datagram (own echo too),
    in batches; lossy faults drop some; a closed radio hears nothing more."""
    from swarmot.swarm.virtual_radio import VirtualAirspace

    async def main():
        config = TransportConfig.loopback_broadcast(free_udp_port())
        opener = SwarmTransport.open if radio == "udp" else VirtualAirspace().open
        inboxes: list[list[bytes]] = [[], [], []]
        radios = [await opener(config, inbox.extend) for inbox in inboxes]
        for k, r in enumerate(radios):
            r.send(bytes([k]) * 38)
        await asyncio.sleep(0.2)
        radios[2].close()
        radios[0].send(b"late" * 9 + b"!!")
        await asyncio.sleep(0.2)
        for r in radios[:2]:
            r.close()
        return inboxes, [dict(r.stats) for r in radios]

    inboxes, stats = asyncio.run(main())
    for inbox in inboxes[:2]:
        assert sorted(inbox[:3]) == sorted(bytes([k]) * 38 for k in range(3)) and inbox[3:] == [b"late" * 9 + b"!!"]
    assert len(inboxes[2]) == 3  # closed before the late one
    assert all(s["sent"] >= 1 and s["batches"] >= 1 for s in stats)
