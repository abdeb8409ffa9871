"""The MAVLink endpoint without sockets: random bytes and random command fields never raise,
and every command addressed to the vehicle gets exactly one COMMAND_ACK with a valid result."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sitl.endpoint import VehicleEndpoint
from sitl.scenario import Scenario
from sitl.vehicle import Vehicle, VehicleConfig
from swarmot.geo import GeoPoint, LocalFrame

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
PEER = ("127.0.0.1", 40000)


class FakeTransport:
    def __init__(self) -> None:
        self.sent: list[tuple[bytes, tuple]] = []

    def sendto(self, data: bytes, addr) -> None:
        self.sent.append((bytes(data), addr))

    def get_extra_info(self, name):
        return ("127.0.0.1", 50000)


def make_endpoint(clock=lambda: 100.0) -> tuple[VehicleEndpoint, FakeTransport]:
    vehicle = Vehicle(1, FRAME, VehicleConfig())
    endpoint = VehicleEndpoint(vehicle, ("127.0.0.1", 14541), Scenario(), clock=clock)
    transport = FakeTransport()
    endpoint.connection_made(transport)
    return endpoint, transport


def decode(transport: FakeTransport) -> list:
    parser = mavlink.MAVLink(None)
    out = []
    for data, _ in transport.sent:
        out.extend(parser.parse_buffer(data) or [])
    return out


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.binary(min_size=0, max_size=300), max_size=5))
def test_random_bytes_never_raise(blobs):
    endpoint, transport = make_endpoint()
    for blob in blobs:
        endpoint.datagram_received(blob, PEER)
        endpoint.datagram_received(b"\xfd" + blob, PEER)
    endpoint.tick(1000.0)
    assert any(m.get_type() == "HEARTBEAT" for m in decode(transport))


floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.sampled_from([0.0, 1.0, -1.0, 21196.0]))
commands = st.one_of(st.sampled_from([20, 21, 22, 176, 178, 179, 192, 400, 410, 511, 512, 520]), st.integers(0, 65535))


@settings(max_examples=400, deadline=None)
@given(commands, st.lists(floats, min_size=7, max_size=7), st.booleans(),
       st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1), st.integers(0, 20))
def test_every_command_gets_one_valid_ack(command, params, as_int, x, y, frame):
    endpoint, transport = make_endpoint()
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    if as_int:
        msg = client.command_int_encode(1, 1, frame, command, 0, 0, *params[:4], x, y, params[6])
    else:
        msg = client.command_long_encode(1, 1, command, 0, *params)
    endpoint.datagram_received(bytes(msg.pack(client)), PEER)
    acks = [m for m in decode(transport) if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1
    ack = acks[0]
    assert ack.command == command and ack.target_system == 245 and ack.target_component == 190
    assert ack.result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_UNSUPPORTED)
    assert all(addr == PEER for _, addr in transport.sent)
    v = endpoint.vehicle
    assert all(math.isfinite(val) for val in (v.east, v.north, v.up))


def test_link_cut_and_kill_silence_the_endpoint():
    now = [100.0]
    endpoint, transport = make_endpoint(clock=lambda: now[0])
    endpoint.cut_link(2.0)
    endpoint.tick(now[0])
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    endpoint.datagram_received(bytes(client.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(client)), PEER)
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


@settings(max_examples=300, deadline=None)
@given(names, floats, st.integers(0, 20), st.integers(-5, 40))
def test_param_requests_never_raise_and_echo_known_names(name, value, ptype, index):
    endpoint, transport = make_endpoint()
    client = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    raw = name.encode()[:16]
    endpoint.datagram_received(bytes(client.param_set_encode(1, 1, raw, value, ptype).pack(client)), PEER)
    endpoint.datagram_received(bytes(client.param_request_read_encode(1, 1, raw, index).pack(client)), PEER)
    replies = [m for m in decode(transport) if m.get_type() == "PARAM_VALUE"]
    params = endpoint.vehicle.params
    if name in params:
        assert replies and replies[0].param_id == name
        p = params.get(name)
        assert p.minimum <= p.value <= p.maximum and math.isfinite(p.value)
    for r in replies:
        assert r.param_count == len(params)
