"""One vehicle's MAVLink 2 endpoint: a thin adapter between UDP bytes and the pure model.

Inbound datagrams are parsed with pymavlink's generated v2.0 ``common`` dialect; commands and
parameter requests become calls on :class:`~sitl.vehicle.Vehicle`, :mod:`sitl.commands` and
:class:`~sitl.params.ParamTable`; replies go to whoever sent the request. Telemetry is sent to
the configured target (PX4's 127.0.0.1:14540+id), the optional GCS port, and any other peer
heard from in the last few seconds (so a second client can join by just talking to us).
Nothing a peer sends can raise out of here: garbage is counted and dropped.
"""

from __future__ import annotations

import asyncio
import math
import struct
import time
from typing import Iterable

from pymavlink.dialects.v20 import common as mavlink

from sitl import streams, telemetry
from sitl.commands import CommandRequest, handle_command
from sitl.params import PARAM_TYPE_INT32
from sitl.scenario import Scenario
from sitl.tlog import TlogWriter
from sitl.vehicle import Vehicle

Address = tuple[str, int]
PEER_TIMEOUT_S = 5.0
AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
INT32_MAX = 2**31 - 1


def _float_of_int32(value: int) -> float:
    """PX4's bytewise parameter encoding: an int32's bytes reinterpreted as a float."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def _int32_of_float(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def _text(value: bytes | str) -> str:
    if isinstance(value, bytes):
        value = value.decode("ascii", errors="replace")
    return value.split("\x00", 1)[0]


class VehicleEndpoint(asyncio.DatagramProtocol):
    """MAVLink I/O for one :class:`Vehicle`; call :meth:`tick` from the fleet loop."""

    def __init__(
        self,
        vehicle: Vehicle,
        target: Address | None,
        scenario: Scenario,
        extra_targets: Iterable[Address] = (),
        tlog: TlogWriter | None = None,
        clock=time.monotonic,
    ) -> None:
        self.vehicle = vehicle
        self.clock = clock
        self.boot_time = clock()
        self.mav = mavlink.MAVLink(None, srcSystem=vehicle.system_id, srcComponent=AUTOPILOT_COMPONENT)
        # A separate parser: inbound state must not disturb outbound sequence numbers.
        self.parser = mavlink.MAVLink(None, srcSystem=vehicle.system_id, srcComponent=AUTOPILOT_COMPONENT)
        self.parser.robust_parsing = True
        self.schedule = streams.StreamSchedule(start=self.boot_time)
        self.schedule.defaults[streams.NAMED_VALUE_FLOAT] = 1.0 / scenario.sensor.rate_hz
        self.schedule.intervals[streams.NAMED_VALUE_FLOAT] = 1.0 / scenario.sensor.rate_hz
        self.context = telemetry.TelemetryContext(self.mav, vehicle, self.boot_time, scenario)
        self.targets: list[Address] = [t for t in [target, *extra_targets] if t is not None]
        self.peers: dict[Address, float] = {}
        self.tlog = tlog
        self.transport: asyncio.DatagramTransport | None = None
        self.link_down_until = 0.0
        self.garbage_count = 0
        self.encode_errors = 0
        self.last_encode_error = ""
        self.received_count = 0
        self.sent_count = 0

    # ----- asyncio protocol ------------------------------------------------------------------

    def connection_made(self, transport) -> None:  # type: ignore[override]
        self.transport = transport

    def error_received(self, exc: Exception) -> None:
        pass  # ICMP port unreachable when nobody listens yet: normal for UDP

    @property
    def local_port(self) -> int | None:
        if self.transport is None:
            return None
        return self.transport.get_extra_info("sockname")[1]

    @property
    def link_up(self) -> bool:
        return not self.vehicle.killed and self.clock() >= self.link_down_until

    def cut_link(self, seconds: float) -> None:
        self.link_down_until = max(self.link_down_until, self.clock() + seconds)

    def datagram_received(self, data: bytes, addr: Address) -> None:  # type: ignore[override]
        if not self.link_up:
            return
        # UDP keeps frames whole, so a datagram never continues the last one: start clean, or a
        # truncated frame in one datagram would swallow the valid frames of the next.
        self._reset_parser()
        try:
            messages = self.parser.parse_buffer(data) or []
        except Exception:
            self.garbage_count += 1
            return
        for msg in messages:
            try:
                if msg.get_type() == "BAD_DATA":
                    self.garbage_count += 1
                    continue
                self.received_count += 1
                if self.tlog is not None:
                    self.tlog.write(bytes(msg.get_msgbuf()))
                if addr not in self.targets:
                    self.peers[addr] = self.clock()
                self._handle(msg, addr)
            except Exception:
                self.garbage_count += 1

    def _reset_parser(self) -> None:
        p = self.parser
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink.HEADER_LEN_V1 + 2
        p.have_prefix_error = False

    # ----- sending ---------------------------------------------------------------------------

    def _send_to(self, msg: mavlink.MAVLink_message, addrs: Iterable[Address]) -> None:
        if self.transport is None or not self.link_up:
            return
        packet = bytes(msg.pack(self.mav))
        # pymavlink's pack() stamps the sequence number but only send() advances it.
        self.mav.seq = (self.mav.seq + 1) % 256
        if self.tlog is not None:
            self.tlog.write(packet)
        for addr in addrs:
            try:
                self.transport.sendto(packet, addr)
                self.sent_count += 1
            except (OSError, ValueError):
                pass

    def _telemetry_addresses(self, now: float) -> list[Address]:
        stale = [a for a, seen in self.peers.items() if now - seen > PEER_TIMEOUT_S]
        for a in stale:
            del self.peers[a]
        return self.targets + list(self.peers)

    def _build(self, message_id: int) -> mavlink.MAVLink_message | None:
        self.context.now = self.clock()
        self.context.wall_time = time.time()
        return telemetry.build(message_id, self.context)

    def tick(self, now: float) -> None:
        """Send every telemetry message that is due."""
        if not self.link_up or self.transport is None:
            return
        due = self.schedule.due(now)
        if not due:
            return
        addrs = self._telemetry_addresses(now)
        for mid in due:
            try:
                msg = self._build(mid)
                if msg is not None:
                    self._send_to(msg, addrs)
            except Exception as exc:  # one bad field must not stop the other streams
                self.encode_errors += 1
                self.last_encode_error = repr(exc)

    # ----- inbound handling ------------------------------------------------------------------

    def _addressed_to_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.vehicle.system_id) and tc in (0, AUTOPILOT_COMPONENT)

    def _handle(self, msg, addr: Address) -> None:
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if self._addressed_to_us(msg):
                self._handle_command(msg, addr)
        elif kind == "PARAM_REQUEST_LIST":
            if self._addressed_to_us(msg):
                self._send_all_params(addr)
        elif kind == "PARAM_REQUEST_READ":
            if self._addressed_to_us(msg):
                self._handle_param_read(msg, addr)
        elif kind == "PARAM_SET":
            if self._addressed_to_us(msg):
                self._handle_param_set(msg, addr)
        elif kind == "PING":
            # MAVSDK pings every few seconds; PX4 answers a broadcast ping (target 0/0).
            if msg.target_system == 0 and msg.target_component == 0:
                reply = self.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent())
                self._send_to(reply, [addr])

    def _handle_command(self, msg, addr: Address) -> None:
        if msg.get_type() == "COMMAND_LONG":
            req = CommandRequest(
                msg.command, msg.param1, msg.param2, msg.param3, msg.param4,
                msg.param5, msg.param6, msg.param7, frame=mavlink.MAV_FRAME_GLOBAL,
            )
        else:
            lat = math.nan if msg.x == INT32_MAX else msg.x / 1e7
            lon = math.nan if msg.y == INT32_MAX else msg.y / 1e7
            req = CommandRequest(
                msg.command, msg.param1, msg.param2, msg.param3, msg.param4, lat, lon, msg.z, frame=msg.frame,
            )
        now = self.clock()
        outcome = handle_command(self.vehicle, self.schedule, req, now)
        ack = self.mav.command_ack_encode(
            msg.command, int(outcome.result), 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        self._send_to(ack, [addr])
        for mid in outcome.send_now:
            reply = self._build(mid)
            if reply is not None:
                self._send_to(reply, [addr])

    def _param_value(self, name: str):
        params = self.vehicle.params
        p = params.get(name)
        if p is None:
            return None
        value = _float_of_int32(int(p.value)) if p.param_type == PARAM_TYPE_INT32 else p.value
        return self.mav.param_value_encode(
            name.encode("ascii"), value, p.param_type, len(params), params.index_of(name)
        )

    def _send_all_params(self, addr: Address) -> None:
        for name in self.vehicle.params.names():
            self._send_to(self._param_value(name), [addr])

    def _handle_param_read(self, msg, addr: Address) -> None:
        if msg.param_index >= 0:
            p = self.vehicle.params.by_index(msg.param_index)
            name = p.name if p is not None else None
        else:
            name = _text(msg.param_id)
        reply = self._param_value(name) if name else None
        if reply is not None:
            self._send_to(reply, [addr])

    def _handle_param_set(self, msg, addr: Address) -> None:
        name = _text(msg.param_id)
        p = self.vehicle.params.get(name)
        if p is None:
            return  # PX4 stays silent on unknown names; the client times out
        value = _int32_of_float(msg.param_value) if p.param_type == PARAM_TYPE_INT32 else msg.param_value
        self.vehicle.params.set(name, value)  # out of range: unchanged, the echo shows the old value
        reply = self._param_value(name)
        # PX4 broadcasts the new value so every client's cache stays right.
        self._send_to(reply, set([addr, *self._telemetry_addresses(self.clock())]))
