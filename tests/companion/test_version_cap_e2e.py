"""Issue #23, item 3, end to end: one packet no longer grounds a drone.

A key holder signs `Dropout(2, VERSION_MAX, SILENT)` with the flight key as sender 3 and
broadcasts it mid-flight, once drone 2 made its first claim (the issue sent it 13 s in), then a
JOIN and a HEADING about drone 2 at the cap. Before
status versions were bounded by time, companion 2 exited 6 ("status version of drone 2 is at
its limit 16777215") having flown nothing. Now every companion refuses them as "jump" (drone 2
about itself, drone 1 about a peer; drone 3 drops them as its own echo) and the swarm surveys
all twelve waypoints, drone 2 included.
"""

from __future__ import annotations

import socket
import time

import pytest

from swarmot.log_kinds import LogKind
from swarmot.swarm import DropCause, Dropout, Heading, Join, encode
from swarmot.swarm.flight import flight_key
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import VERSION_MAX

from .companion_harness import SwarmRun, fast_mission


def _claimed(run: SwarmRun, drone: int) -> bool:
    return any(r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Heading" for r in run.records(drone))


@pytest.mark.realtime
def test_a_forged_cap_dropout_13_s_into_the_flight_grounds_nobody(tmp_path):
    run = SwarmRun(tmp_path, fast_mission(tmp_path))
    key = flight_key(run.mission.swarm.key, run.flight_id, mission_id=run.mission.id)
    forged = [Dropout(2, VERSION_MAX, DropCause.SILENT), Join(2, VERSION_MAX), Heading(2, 7, VERSION_MAX)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    try:
        run.start()
        started = time.monotonic()
        # Mid-flight, as the reproducer (13 s in): as soon as drone 2 made its first claim, so
        # a loaded CPU that slows the start cannot move the attack past drone 2's survey.
        while time.monotonic() - started < 90 and not _claimed(run, 2):
            time.sleep(0.1)
        assert all(p.poll() is None for p in run.companions.values()), "a companion ended before the attack"
        surveyed_before = len(run.arrivals_sent(2))
        for k, report in enumerate(forged):
            seq = int(time.time() * 1000) << COUNTER_BITS | 777 + k
            sock.sendto(encode(report, key=key, mission=run.mission.id, sender=3, seq=seq),
                        ("127.255.255.255", run.swarm_port))
            time.sleep(0.5)
        codes = run.wait()
    finally:
        sock.close()
        run.stop()
    run.assert_mission_complete(codes)  # every companion exit 0, all twelve visited once
    assert len(run.arrivals_sent(2)) > surveyed_before, "drone 2 surveyed nothing after the attack"
    for d in (1, 2):
        records = run.records(d)
        assert not [r for r in records if r["kind"] == LogKind.CANNOT_REPORT]
        final = [r for r in records if r["kind"] == LogKind.FINAL_STATE][-1]
        assert final["rejections"].get("jump") == len(forged), (d, final["rejections"])
        versions = [r.get("version") for r in records if r["kind"] == LogKind.REPORT_SENT
                    and r.get("report") in ("Join", "Heading", "Dropout")]
        assert all(v < 1_000 for v in versions if isinstance(v, int)), versions  # real versions, not the forged
