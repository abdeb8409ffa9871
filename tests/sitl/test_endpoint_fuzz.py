"""The MAVLink endpoint without sockets, for both personalities: random bytes and random command
fields never raise, and every command addressed to the vehicle gets exactly one COMMAND_ACK
with a result that autopilot uses."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sitl.config import VehicleConfig
from sitl.endpoint import VehicleEndpoint
from sitl.geo import GeoPoint, LocalFrame
from sitl.links import UdpLink
from sitl.personality import personality
from sitl.px4.c_casts import int8_lroundf
from sitl.scenario import Scenario

from ..hypothesis_profiles import examples

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
PEER = ("127.0.0.1", 40000)


class FakeTransport:
    def __init__(self) -> None:
        self.sent: list[tuple[bytes, tuple]] = []

    def sendto(self, data: bytes, addr) -> None:
        self.sent.append((bytes(data), addr))

    def get_extra_info(self, name):
        return ("127.0.0.1", 50000)


AUTOPILOTS = ("px4", "ardupilot")
# What each autopilot answers: PX4 says DENIED where ArduCopter mostly says FAILED, and only
# PX4 main of Feb 2026 (#26408, --px4-command-int-frames global-int) knows COMMAND_UNSUPPORTED_MAV_FRAME.
RESULTS = {
    # FAILED: SET_MESSAGE_INTERVAL with param3/4/7 set (PX4 PR #23643)
    "px4": (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_UNSUPPORTED,
            mavlink.MAV_RESULT_FAILED, 9),
    "ardupilot": (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_UNSUPPORTED,
                  mavlink.MAV_RESULT_FAILED),
}


def make_endpoint(clock=lambda: 100.0, autopilot: str = "px4") -> tuple[VehicleEndpoint, FakeTransport]:
    config = VehicleConfig(autopilot=autopilot)
    who = personality(autopilot)
    vehicle = who.new_vehicle(1, FRAME, config, 0.0)
    endpoint = VehicleEndpoint(vehicle, who, Scenario(), clock=clock)
    link = UdpLink(endpoint, [("127.0.0.1", 14541)], clock)
    transport = FakeTransport()
    link.connection_made(transport)
    endpoint.add_link(link)
    endpoint.link = link
    return endpoint, transport


def receive(endpoint: VehicleEndpoint, data: bytes) -> None:
    endpoint.link.datagram_received(data, PEER)


def decode(transport: FakeTransport) -> list:
    parser = mavlink.MAVLink(None)
    out = []
    for data, _ in transport.sent:
        out.extend(parser.parse_buffer(data) or [])
    return out


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(blobs=st.lists(st.binary(min_size=0, max_size=300), max_size=5))
def test_random_bytes_never_raise(autopilot, blobs):
    endpoint, transport = make_endpoint(autopilot=autopilot)
    for blob in blobs:
        receive(endpoint, blob)
        receive(endpoint, b"\xfd" + blob)
    endpoint.tick(1000.0)
    assert any(m.get_type() == "HEARTBEAT" for m in decode(transport))


floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.sampled_from([0.0, 1.0, -1.0, 21196.0]))
commands = st.one_of(st.sampled_from([20, 21, 22, 176, 178, 179, 192, 400, 410, 511, 512, 520]), st.integers(0, 65535))


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
@settings(max_examples=examples(300), deadline=None)
@given(command=commands, params=st.lists(floats, min_size=7, max_size=7), as_int=st.booleans(),
       x=st.integers(-(2**31), 2**31 - 1), y=st.integers(-(2**31), 2**31 - 1), frame=st.integers(0, 20))
def test_every_command_gets_one_valid_ack(autopilot, command, params, as_int, x, y, frame):
    endpoint, transport = make_endpoint(autopilot=autopilot)
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    if as_int:
        msg = client.command_int_encode(1, 1, frame, command, 0, 0, *params[:4], x, y, params[6])
    else:
        msg = client.command_long_encode(1, 1, command, 0, *params)
    receive(endpoint, bytes(msg.pack(client)))
    acks = [m for m in decode(transport) if m.get_type() == "COMMAND_ACK"]
    if autopilot == "px4" and command == 400 and not acks:
        assert int8_lroundf(params[0]) not in (0, 1)  # Commander leaves an unknown arming action unanswered
        return
    assert len(acks) == 1
    ack = acks[0]
    assert ack.command == command and ack.target_system == 245 and ack.target_component == 190
    assert ack.result in RESULTS[autopilot]
    assert all(addr == PEER for _, addr in transport.sent)
    v = endpoint.vehicle
    for _ in range(10):
        v.step(0.1)
    assert all(math.isfinite(val) for val in (v.east, v.north, v.up))


def test_link_cut_and_kill_silence_the_endpoint():
    now = [100.0]
    endpoint, transport = make_endpoint(clock=lambda: now[0])
    endpoint.cut_link(2.0)
    endpoint.tick(now[0])
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    receive(endpoint, bytes(client.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(client)))
    assert transport.sent == [] and not endpoint.vehicle.armed
    now[0] = 102.5
    endpoint.tick(now[0])
    assert transport.sent
    endpoint.vehicle.kill()
    transport.sent.clear()
    now[0] = 200.0
    endpoint.tick(now[0])
    assert transport.sent == []


def test_outgoing_sequence_numbers_advance():
    endpoint, transport = make_endpoint()
    endpoint.tick(1000.0)
    endpoint.tick(1001.0)
    seqs = [m.get_seq() for m in decode(transport)]
    assert len(seqs) > 5 and seqs == [k % 256 for k in range(len(seqs))]


names = st.one_of(st.sampled_from(["MIS_TAKEOFF_ALT", "MPC_XY_CRUISE", "MAV_SYS_ID", "COM_DISARM_LAND", ""]),
                  st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ_", max_size=16))


@settings(max_examples=examples(300), deadline=None)
@given(names, floats, st.integers(0, 20), st.integers(-5, 40))
def test_px4_param_requests_never_raise_and_echo_known_names(name, value, ptype, index):
    endpoint, transport = make_endpoint()
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    raw = name.encode()[:16]
    receive(endpoint, bytes(client.param_set_encode(1, 1, raw, value, ptype).pack(client)))
    receive(endpoint, bytes(client.param_request_read_encode(1, 1, raw, index).pack(client)))
    replies = [m for m in decode(transport) if m.get_type() == "PARAM_VALUE"]
    params = endpoint.vehicle.params
    if name in params:
        assert replies and replies[0].param_id == name
        p = params.get(name)
        if p.param_type == mavlink.MAV_PARAM_TYPE_REAL32:  # PX4 stores what it is sent, NaN too
            assert p.value == value or (math.isnan(p.value) and math.isnan(value)) or name == "MPC_XY_CRUISE"
    for r in replies:
        assert r.param_count == len(params)
    v = endpoint.vehicle  # whatever is stored, the vehicle flies finite setpoints
    v.arm()
    v.takeoff(None)
    for _ in range(30):
        v.step(0.2)
    v.return_to_launch()
    for _ in range(30):
        v.step(0.2)
    assert all(math.isfinite(val) for val in (v.east, v.north, v.up, v.v_east, v.v_north, v.v_up))


ap_names = st.one_of(st.sampled_from(["RTL_ALT_M", "WP_SPD", "MAV_SYSID", "DISARM_DELAY", "MAV1_POSITION", ""]),
                     st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ_1", max_size=16))


@settings(max_examples=examples(300), deadline=None)
@given(ap_names, floats)
def test_ardupilot_param_set_stores_any_finite_value_and_the_vehicle_still_flies(name, value):
    endpoint, transport = make_endpoint(autopilot="ardupilot")
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    before = endpoint.vehicle.params.get(name).value if name in endpoint.vehicle.params else None
    receive(endpoint, bytes(client.param_set_encode(1, 1, name.encode()[:16], value, 9).pack(client)))
    replies = [m for m in decode(transport) if m.get_type() == "PARAM_VALUE"]
    if before is None or not math.isfinite(value):
        assert replies == []  # unknown names and NaN/inf: silence (GCS_MAVLINK::handle_param_set)
        return
    p = endpoint.vehicle.params.get(name)
    assert replies and replies[0].param_id == name and replies[0].param_index == 65535
    assert replies[0].param_value == pytest.approx(p.value, rel=1e-6, abs=1e-6)
    if not p.is_integer:
        assert p.value == pytest.approx(value, rel=1e-6)
    v = endpoint.vehicle
    for _ in range(41):
        v.step(1.0)  # past the EKF: armable
    v.set_mode(4)
    v.arm()
    v.takeoff(5.0)
    for _ in range(50):
        v.step(0.2)
    assert all(math.isfinite(val) for val in (v.east, v.north, v.up, v.v_east, v.v_north, v.v_up))
