"""The GCS link as a second MAVLink channel (no sockets: fake transports, a fake clock).

What a ground station beside the companion must get, as from PX4's GCS link: its own streams
(PX4's "normal" mode rates, its own sequence numbers), the answers to its own commands,
parameter and mission requests on its link only, and no say over the companion's streams or
upload; a GCS heartbeat (system id 255) changes nothing for the companion's link.
"""

from __future__ import annotations

import itertools

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from sitl import streams
from sitl.config import VehicleConfig
from sitl.endpoint import VehicleEndpoint
from sitl.geo import GeoPoint, LocalFrame
from sitl.links import UdpLink
from sitl.personality import personality
from sitl.px4.streams import GCS_INTERVALS
from sitl.scenario import Scenario
from sitl.tlog import TlogWriter

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
COMPANION = ("127.0.0.1", 14541)  # the companion's link target (base + id)
QGC = ("127.0.0.1", 14550)  # the GCS link target
COMPANION_ID = (245, 190)  # MAVSDK's default own ids
GCS_ID = (255, 190)  # QGroundControl's


class FakeTransport:
    def __init__(self, port: int) -> None:
        self.port = port
        self.sent: list[tuple[bytes, tuple]] = []

    def sendto(self, data: bytes, addr) -> None:
        self.sent.append((bytes(data), addr))

    def get_extra_info(self, name):
        return ("127.0.0.1", self.port)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Rig:
    """One PX4 vehicle with a companion link and a GCS link, as the fleet makes them."""

    def __init__(self, tlog: TlogWriter | None = None) -> None:
        self.clock = Clock()
        who = personality("px4")
        vehicle = who.new_vehicle(1, FRAME, VehicleConfig(), 0.0)
        self.endpoint = VehicleEndpoint(vehicle, who, Scenario(), tlog, clock=self.clock)
        self.companion_link = UdpLink(self.endpoint, [COMPANION], self.clock)
        self.companion = FakeTransport(40001)
        self.companion_link.connection_made(self.companion)
        self.endpoint.add_link(self.companion_link)
        self.gcs_link = UdpLink(self.endpoint, [QGC], self.clock)
        self.gcs = FakeTransport(18571)
        self.gcs_link.connection_made(self.gcs)
        self.endpoint.add_link(self.gcs_link, gcs=True)
        self.out = {id(self.companion): mavlink.MAVLink(None), id(self.gcs): mavlink.MAVLink(None)}

    def send(self, link: UdpLink, msg, src: tuple[int, int], addr: tuple) -> None:
        mav = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
        link.datagram_received(bytes(msg.pack(mav)), addr)

    def from_gcs(self, msg) -> None:
        self.send(self.gcs_link, msg, GCS_ID, QGC)

    def from_companion(self, msg) -> None:
        self.send(self.companion_link, msg, COMPANION_ID, COMPANION)

    def drain(self, transport: FakeTransport) -> list:
        """Messages sent on ``transport`` since the last drain."""
        parser = mavlink.MAVLink(None)
        out = []
        for data, _ in transport.sent:
            out.extend(parser.parse_buffer(data) or [])
        transport.sent.clear()
        return out

    def run(self, seconds: float, dt: float = 0.02) -> None:
        for _ in range(round(seconds / dt)):
            self.clock.t += dt
            self.endpoint.vehicle.step(dt)
            self.endpoint.tick(self.clock.t)


def kinds(msgs, kind: str) -> list:
    return [m for m in msgs if m.get_type() == kind]


def test_gcs_link_streams_at_px4_normal_mode_rates_with_its_own_sequence():
    rig = Rig()
    rig.run(0.01)
    rig.drain(rig.gcs)
    rig.drain(rig.companion)
    rig.run(10.0)
    gcs, companion = rig.drain(rig.gcs), rig.drain(rig.companion)
    # PX4 normal mode: GLOBAL_POSITION_INT 5 Hz, ATTITUDE 15 Hz, HEARTBEAT 1 Hz; the onboard link 10 Hz
    assert len(kinds(gcs, "GLOBAL_POSITION_INT")) == pytest.approx(10 / GCS_INTERVALS[streams.GLOBAL_POSITION_INT],
                                                                    abs=2)
    assert len(kinds(gcs, "HEARTBEAT")) == pytest.approx(10, abs=1)
    assert len(kinds(gcs, "ATTITUDE")) == pytest.approx(150, abs=8)
    assert len(kinds(companion, "GLOBAL_POSITION_INT")) == pytest.approx(100, abs=2)
    # each channel numbers its own packets: a GCS counting gaps must see none
    for msgs in (gcs, companion):
        seqs = [m.get_seq() for m in msgs]
        assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(seqs))
    assert {m.get_srcSystem() for m in gcs} == {1}


def test_gcs_command_is_answered_on_the_gcs_link_only():
    rig = Rig()
    rig.run(0.1)
    rig.drain(rig.gcs)
    rig.drain(rig.companion)
    mav = mavlink.MAVLink(None)
    rig.from_gcs(mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    acks_gcs = kinds(rig.drain(rig.gcs), "COMMAND_ACK")
    assert [(a.result, a.target_system, a.target_component) for a in acks_gcs] == [
        (mavlink.MAV_RESULT_ACCEPTED, *GCS_ID)]
    assert kinds(rig.drain(rig.companion), "COMMAND_ACK") == []
    assert rig.endpoint.vehicle.armed  # the GCS commands the vehicle as PX4 lets it
    rig.run(1.1)
    hb = kinds(rig.drain(rig.companion), "HEARTBEAT")
    assert hb and hb[-1].base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # both see the new state


def test_gcs_set_message_interval_changes_its_own_link_only():
    rig = Rig()
    rig.run(0.1)
    mav = mavlink.MAVLink(None)
    rig.from_gcs(mav.command_long_encode(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                         streams.GLOBAL_POSITION_INT, -1, 0, 0, 0, 0, 0))
    assert kinds(rig.drain(rig.gcs), "COMMAND_ACK")[0].result == mavlink.MAV_RESULT_ACCEPTED
    rig.drain(rig.companion)
    rig.run(2.0)
    assert kinds(rig.drain(rig.gcs), "GLOBAL_POSITION_INT") == []
    assert len(kinds(rig.drain(rig.companion), "GLOBAL_POSITION_INT")) == pytest.approx(20, abs=2)


def test_gcs_parameter_read_and_list_go_to_the_gcs():
    rig = Rig()
    rig.run(0.1)
    rig.drain(rig.gcs)
    rig.drain(rig.companion)
    mav = mavlink.MAVLink(None)
    rig.from_gcs(mav.param_request_read_encode(1, 1, b"MPC_XY_CRUISE", -1))
    values = kinds(rig.drain(rig.gcs), "PARAM_VALUE")
    assert [v.param_id for v in values] == ["MPC_XY_CRUISE"]
    assert kinds(rig.drain(rig.companion), "PARAM_VALUE") == []
    rig.from_gcs(mav.param_request_list_encode(1, 1))
    listed = kinds(rig.drain(rig.gcs), "PARAM_VALUE")
    assert len(listed) == len(rig.endpoint.vehicle.params) > 10
    assert kinds(rig.drain(rig.companion), "PARAM_VALUE") == []


def test_a_gcs_param_set_is_echoed_on_every_link():
    """PX4 and ArduPilot broadcast the new value so that every client's cache stays right."""
    rig = Rig()
    rig.run(0.1)
    rig.drain(rig.gcs)
    rig.drain(rig.companion)
    mav = mavlink.MAVLink(None)
    rig.from_gcs(mav.param_set_encode(1, 1, b"MPC_XY_CRUISE", 7.5, mavlink.MAV_PARAM_TYPE_REAL32))
    for transport in (rig.gcs, rig.companion):
        echo = kinds(rig.drain(transport), "PARAM_VALUE")
        assert [(e.param_id, e.param_value) for e in echo] == [("MPC_XY_CRUISE", 7.5)]


def test_gcs_mission_download_during_the_companions_fence_upload():
    """The companion uploads a fence; QGC asks for the mission and tries an upload of its own:
    its download is answered on its link, its upload refused (PX4: ACK ERROR, "other GCS during
    an upload"), and the companion's upload goes on undisturbed."""
    rig = Rig()
    rig.run(0.1)
    mav = mavlink.MAVLink(None)
    fence = mavlink.MAV_MISSION_TYPE_FENCE
    rig.from_companion(mav.mission_count_encode(1, 1, 4, fence))
    req = kinds(rig.drain(rig.companion), "MISSION_REQUEST_INT")
    assert [(r.seq, r.target_system) for r in req] == [(0, COMPANION_ID[0])]
    rig.drain(rig.gcs)
    rig.from_gcs(mav.mission_count_encode(1, 1, 2, fence))
    gcs_out = rig.drain(rig.gcs)
    assert [(a.type, a.target_system) for a in kinds(gcs_out, "MISSION_ACK")] == [
        (mavlink.MAV_MISSION_ERROR, GCS_ID[0])]
    assert kinds(rig.drain(rig.companion), "MISSION_ACK") == []
    rig.from_gcs(mav.mission_request_list_encode(1, 1, mavlink.MAV_MISSION_TYPE_MISSION))
    counts = kinds(rig.drain(rig.gcs), "MISSION_COUNT")
    assert [(c.count, c.target_system) for c in counts] == [(0, GCS_ID[0])]
    assert kinds(rig.drain(rig.companion), "MISSION_COUNT") == []
    corners = [(47.0, 8.0), (47.0, 8.001), (47.001, 8.001), (47.001, 8.0)]
    for seq, (lat, lon) in enumerate(corners):
        rig.from_companion(mav.mission_item_int_encode(
            1, 1, seq, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 1,
            4, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), 0, fence))
    done = kinds(rig.drain(rig.companion), "MISSION_ACK")
    assert [(a.type, a.target_system) for a in done] == [(mavlink.MAV_MISSION_ACCEPTED, COMPANION_ID[0])]
    assert kinds(rig.drain(rig.gcs), "MISSION_REQUEST_INT") == []
    # now the GCS downloads the fence the companion stored, on its own link
    rig.from_gcs(mav.mission_request_list_encode(1, 1, fence))
    assert [c.count for c in kinds(rig.drain(rig.gcs), "MISSION_COUNT")] == [4]
    items = []
    for seq in range(4):
        rig.from_gcs(mav.mission_request_int_encode(1, 1, seq, fence))
        items += kinds(rig.drain(rig.gcs), "MISSION_ITEM_INT")
    assert [(i.seq, i.x, i.y) for i in items] == [(k, int(lat * 1e7), int(lon * 1e7))
                                                  for k, (lat, lon) in enumerate(corners)]
    assert kinds(rig.drain(rig.companion), "MISSION_ITEM_INT") == []


def test_gcs_heartbeat_does_not_become_a_companion_peer():
    """QGC's heartbeat (sysid 255) on the GCS link: the companion's link keeps its one target and
    the GCS gets nothing through it; a GCS that talks from another port is served on the GCS link."""
    rig = Rig()
    mav = mavlink.MAVLink(None)
    other = ("127.0.0.1", 14551)
    rig.send(rig.gcs_link, mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0),
             GCS_ID, other)
    assert rig.companion_link.destinations() == [COMPANION]
    assert set(rig.gcs_link.destinations()) == {QGC, other}
    rig.run(1.1)
    assert {addr for _, addr in rig.companion.sent} == {COMPANION}
    assert {addr for _, addr in rig.gcs.sent} == {QGC, other}


def test_a_cut_companion_link_leaves_the_gcs_link_up_and_the_tlog_is_the_companions(tmp_path):
    tlog = TlogWriter(tmp_path / "v1.tlog")
    rig = Rig(tlog)
    rig.run(0.5)
    tlog.close()
    sent = sum(len(mavlink.MAVLink(None).parse_buffer(d) or []) for d, _ in rig.companion.sent)
    log = mavutil.mavlink_connection(str(tmp_path / "v1.tlog"), dialect="common")
    logged = []
    while (m := log.recv_match()) is not None:
        logged.append(m)
    assert sent > 0 and len(logged) == sent  # the GCS link's packets are not in the companion's tlog
    rig.drain(rig.gcs)
    rig.drain(rig.companion)
    rig.endpoint.cut_link(2.0)
    rig.run(1.5)
    assert rig.drain(rig.companion) == []
    assert kinds(rig.drain(rig.gcs), "GLOBAL_POSITION_INT")  # the GCS radio is not the companion's wire
    rig.run(1.0)
    assert kinds(rig.drain(rig.companion), "GLOBAL_POSITION_INT")
    rig.drain(rig.gcs)
    rig.endpoint.vehicle.kill()
    rig.run(0.5)
    assert rig.drain(rig.gcs) == [] and rig.drain(rig.companion) == []


# ----- ports: the fleet's checks and the CLI's one line ---------------------------------------


@pytest.mark.parametrize("config, words", [
    (dict(base_port=14540, gcs_port=14542, vehicles=3), "vehicle 2's companion port"),
    (dict(gcs_port=14600, control_port=14600), "also the --control-port"),
    (dict(base_port=14540, gcs_port=14550, gcs_local_base=14540, vehicles=2), "vehicle 1's companion port"),
    (dict(gcs_port=14550, gcs_local_base=14549, vehicles=2), "is --gcs-port"),
    (dict(gcs_port=14550, gcs_local_base=65535), "must be a valid UDP port"),
    (dict(gcs_port=14550, vehicle=VehicleConfig(autopilot="ardupilot")), "--tcp-serials 3"),
])
def test_colliding_gcs_ports_are_refused(config, words):
    from sitl.fleet import FleetConfig

    with pytest.raises(ValueError, match=words):
        FleetConfig(**config).validate()
    assert "gcs_port" in config


def test_cli_refuses_a_collision_and_a_taken_gcs_port_in_one_line(capsys):
    import socket

    from sitl.cli import main

    assert main(["--vehicles", "2", "--base-port", "30540", "--gcs-port", "30541"]) == 2
    err = capsys.readouterr().err
    assert "vehicle 1's companion port" in err and err.count("\n") == 1
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", 0))
    try:
        taken = held.getsockname()[1]
        assert main(["--vehicles", "2", "--gcs-port", "30550", "--gcs-local-base", str(taken - 2), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"vehicle 2's GCS link cannot bind udp 127.0.0.1:{taken}" in err and err.count("\n") == 1
        assert "Traceback" not in err
    finally:
        held.close()


def test_ardupilot_serial1_and_2_are_links_of_their_own():
    """ArduPilot SITL's SERIAL1 (+2) and SERIAL2 (+3) beside SERIAL0, over real loopback TCP: the
    vehicle boots on its first SERIAL0 client only, a REQUEST_DATA_STREAM on SERIAL1 streams on
    SERIAL1 only, and the companion on SERIAL0 keeps its (silent) default."""
    import asyncio
    import socket

    from sitl.fleet import Fleet, FleetConfig
    from swarmot.ports import pick_ports

    from .mav_client import mavlink as ap

    base = pick_ports([0, 2, 3], kind=socket.SOCK_STREAM)

    async def scenario() -> tuple[bool, float | None, float | None, bool]:
        cfg = FleetConfig(vehicles=1, tcp_base_port=base, tcp_serials=3,
                          vehicle=VehicleConfig(autopilot="ardupilot", gps_fix_s=0, ekf_ready_s=0))
        async with Fleet(cfg) as fleet:
            endpoint = fleet.endpoint(1)
            assert [link.local_port for link in endpoint.links] == [base, base + 2, base + 3]
            _, gw = await asyncio.open_connection("127.0.0.1", base + 2)
            await asyncio.sleep(0.3)
            booted_by_serial1 = endpoint.booted
            _, cw = await asyncio.open_connection("127.0.0.1", base)
            await asyncio.sleep(0.2)
            mav = ap.MAVLink(None, srcSystem=255, srcComponent=190)
            gw.write(bytes(mav.request_data_stream_encode(1, 1, 6, 10, 1).pack(mav)))
            await gw.drain()
            await asyncio.sleep(0.1)
            serial1 = endpoint.channels[1].schedule.intervals[streams.GLOBAL_POSITION_INT]
            serial0 = endpoint.channels[0].schedule.intervals[streams.GLOBAL_POSITION_INT]
            gw.close()
            cw.close()
            return booted_by_serial1, serial1, serial0, endpoint.booted

    booted_by_serial1, serial1, serial0, booted = asyncio.run(scenario())
    assert not booted_by_serial1 and booted  # SITL's tcp:0:wait is SERIAL0's
    assert serial1 == pytest.approx(0.1) and serial0 is None
