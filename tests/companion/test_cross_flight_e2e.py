"""Issue #13, end to end: fly the default mission, capture every swarm datagram, then fly it
again in the same folder while replaying the whole capture into the second flight.

Before flights were bound to a flight id, the replayed reports of flight one were applied in
flight two (waypoints marked visited that no drone had been near), and the second flight's
companions adopted the first flight's logs (every waypoint visited before take-off). Now the
first flight's logs are moved aside, every replayed datagram fails the tag check, and the second
flight surveys all twelve waypoints itself, each exactly once.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from swarmot.log_kinds import LogKind
from swarmot.swarm.flight import format_flight_id
from swarmot.swarm.transport import TransportConfig, open_socket

from .companion_harness import SwarmRun, fast_mission

MAX_REPLAYED = 50_000  # bound on what the replayer sends, whatever happens


def _fly_and_capture(run: SwarmRun, timeout: float = 150.0) -> tuple[dict[int, int | None], list[bytes]]:
    listener = open_socket(TransportConfig.loopback_broadcast(run.swarm_port))  # shares the port, never sends
    captured: list[bytes] = []
    run.start()
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and any(p.poll() is None for p in run.companions.values()):
            while True:
                try:
                    captured.append(listener.recv(2048))
                except BlockingIOError:
                    break
            time.sleep(0.05)
    finally:
        listener.close()
    return run.wait(5.0), captured


def _replay(capture: list[bytes], port: int, stop: threading.Event, counter: list[int]) -> None:
    """Send the whole capture into the other flight, again and again, until told to stop."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    try:
        while not stop.is_set() and counter[0] < MAX_REPLAYED:
            for data in capture:
                sock.sendto(data, ("127.255.255.255", port))
                counter[0] += 1
            stop.wait(1.0)
    finally:
        sock.close()


@pytest.mark.realtime
def test_flight_one_replayed_into_flight_two_applies_nothing(tmp_path):
    mission = fast_mission(tmp_path)
    first = SwarmRun(tmp_path, mission)
    try:
        codes, capture = _fly_and_capture(first)
    finally:
        first.stop()
    first.assert_mission_complete(codes)
    assert len(capture) > 100 and all(len(d) == 38 for d in capture)

    second = SwarmRun(tmp_path, mission)  # same folder, same log names, a new flight id
    assert second.flight_id != first.flight_id
    stop, sent = threading.Event(), [0]
    replayer = threading.Thread(target=_replay, args=(capture, second.swarm_port, stop, sent), daemon=True)
    try:
        second.start()
        replayer.start()  # from the first instant: before any drone of flight two has said anything
        codes = second.wait()
    finally:
        stop.set()
        replayer.join(10)
        second.stop()
    second.assert_mission_complete(codes)  # all twelve visited again, in flight two, once each
    prefix = format_flight_id(first.flight_id)[:8]
    for d in second.ids:
        old = tmp_path / f"drone{d}.{prefix}.jsonl"
        assert old.exists() and '"kind":"final_state"' in old.read_text()  # flight one's log, kept
        records = second.records(d)
        boot = records[0]
        assert boot["kind"] == LogKind.BOOT and boot["flight"] == format_flight_id(second.flight_id)
        assert boot["previous_log"] == str(old) and boot["recovered_reports"] == 0
        final = [r for r in records if r["kind"] == LogKind.FINAL_STATE][-1]
        assert set(final["rejections"]) == {"tag"}, final["rejections"]
        assert final["rejections"]["tag"] >= len(capture), (final["rejections"], len(capture), sent[0])
    assert sent[0] >= 2 * len(capture)
