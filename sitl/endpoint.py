"""One vehicle's MAVLink 2 endpoint: a thin adapter between link bytes and the pure model.

Inbound bytes (from a :mod:`sitl.links` transport) are parsed with pymavlink's generated
v2.0 dialect the personality speaks (PX4 ``common``, ArduPilot ``ardupilotmega``); commands,
parameter requests and other messages become calls on the vehicle through its
:class:`~sitl.personality.Personality`; replies go to whoever sent the request, telemetry
(streams, STATUSTEXT, parameter echoes) to every link's destinations.
Nothing a peer sends can raise out of here: garbage is counted and dropped.

Each link is its own MAVLink **channel** (:class:`Channel`), as each ``mavlink`` instance of
PX4 and each SERIALn of ArduPilot is: its own stream schedule (a SET_MESSAGE_INTERVAL or
REQUEST_DATA_STREAM changes the rates of the link it came in on only), its own sequence
numbers (a GCS counts its losses from them), and replies go back on the link the request came
from. The first link is the companion's (PX4's onboard/API link, ArduPilot's SERIAL0); a GCS
link (``--gcs-port``) streams at PX4's "normal" mode rates. Only the first link is written to
the tlog and cut by a ``link_cut`` fault: the companion's wire fails, the GCS radio goes on.
"""

from __future__ import annotations

import math
import struct
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from sitl import mission_protocol as mp
from sitl import streams, telemetry
from sitl.commands import CommandRequest
from sitl.fence import fence_from_items, rally_from_items
from sitl.multicopter import Multicopter
from sitl.params import PARAM_TYPE_INT32
from sitl.personality import Personality
from sitl.scenario import Scenario
from sitl.tlog import TlogWriter

AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
INT32_MAX = 2**31 - 1
NO_INDEX = 65535  # PARAM_VALUE.param_index -1 on the wire (uint16)
Peer = tuple  # (link, key): the link a message came in on and its per-link handle
MISSION_MESSAGES = frozenset({"MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_REQUEST", "MISSION_REQUEST_INT",
                              "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_ACK", "MISSION_CLEAR_ALL"})


def _float_of_int32(value: int) -> float:
    """PX4's bytewise parameter encoding: an int32's bytes reinterpreted as a float."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def _int32_of_float(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


class Channel:
    """One link as a MAVLink channel: its stream schedule and its own sequence numbers."""

    def __init__(self, link, schedule: streams.StreamSchedule, mav: mavlink.MAVLink, primary: bool,
                 missions: mp.MissionManager) -> None:
        self.link = link
        self.schedule = schedule
        self.mav = mav
        self.primary = primary
        self.missions = missions  # PX4: one mission manager per link over shared items; ArduPilot: one


def _text(value: bytes | str) -> str:
    if isinstance(value, bytes):
        value = value.decode("ascii", errors="replace")
    return value.split("\x00", 1)[0]


class VehicleEndpoint:
    """MAVLink I/O for one vehicle; the fleet calls :meth:`tick` (once booted) every physics step."""

    def __init__(self, vehicle: Multicopter, personality: Personality, scenario: Scenario,
                 tlog: TlogWriter | None = None, clock=time.monotonic) -> None:
        self.vehicle = vehicle
        self.personality = personality
        self.clock = clock
        self.boot_time = clock()
        self.booted = not personality.boots_on_connect
        dialect = personality.dialect
        self.mav = dialect.MAVLink(None, srcSystem=vehicle.system_id, srcComponent=AUTOPILOT_COMPONENT)
        # A separate parser: inbound state must not disturb outbound sequence numbers.
        self.parser = dialect.MAVLink(None, srcSystem=vehicle.system_id, srcComponent=AUTOPILOT_COMPONENT)
        self.parser.robust_parsing = True
        sensor = 1.0 / scenario.sensor.rate_hz
        self._extra: dict[int, float | None] = {streams.NAMED_VALUE_FLOAT: sensor}
        self.schedule = personality.new_schedule(vehicle, self.boot_time, dict(self._extra))
        self.context = telemetry.TelemetryContext(self.mav, vehicle, self.boot_time, scenario, personality.builders)
        self.channels: list[Channel] = []
        self.tlog = tlog
        self.link_down_until = 0.0
        self.garbage_count = 0
        self.encode_errors = 0
        self.last_encode_error = ""
        self.received_count = 0
        self.sent_count = 0
        self.missions = personality.new_mission_manager(vehicle)
        self._mission_revision = self.missions.revision
        self._mission_peers: dict[tuple[int, int], Peer] = {}

    def add_link(self, link, gcs: bool = False) -> Channel:
        """Serve ``link`` as a channel of its own. The first is the companion's (it uses the
        endpoint's schedule); ``gcs`` gives the personality's ground-station stream rates."""
        primary = not self.channels
        if primary:
            schedule, mav = self.schedule, self.mav
        else:
            new = self.personality.new_gcs_schedule if gcs else self.personality.new_schedule
            schedule = new(self.vehicle, self.clock(), dict(self._extra))
            mav = self.personality.dialect.MAVLink(None, srcSystem=self.vehicle.system_id,
                                                   srcComponent=AUTOPILOT_COMPONENT)
        missions = self.missions if primary else self.missions.for_link()
        channel = Channel(link, schedule, mav, primary, missions)
        self.channels.append(channel)
        return channel

    @property
    def links(self) -> list:
        return [c.link for c in self.channels]

    def channel_of(self, link) -> Channel:
        for c in self.channels:
            if c.link is link:
                return c
        raise KeyError(link)

    def _up(self, channel: Channel) -> bool:
        if self.vehicle.killed:
            return False
        return not channel.primary or self.clock() >= self.link_down_until

    @property
    def local_port(self) -> int | None:
        for link in self.links:
            if link.local_port is not None:
                return link.local_port
        return None

    @property
    def link_up(self) -> bool:
        return not self.vehicle.killed and self.clock() >= self.link_down_until

    def cut_link(self, seconds: float) -> None:
        self.link_down_until = max(self.link_down_until, self.clock() + seconds)

    def on_connect(self, link=None) -> None:
        """A client arrived; a personality that waits for one (ArduPilot SITL, on SERIAL0 only)
        boots now."""
        if link is not None and self.channels and link is not self.channels[0].link:
            return
        if not self.booted:
            self.booted = True
            self.boot_time = self.context.boot_time = self.clock()

    # ----- receiving -------------------------------------------------------------------------

    def receive_datagram(self, data: bytes, peer: Peer) -> None:
        # UDP keeps frames whole, so a datagram never continues the last one: start clean, or a
        # truncated frame in one datagram would swallow the valid frames of the next.
        p = self.parser
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink.HEADER_LEN_V1 + 2
        p.have_prefix_error = False
        self.receive_stream(data, p, peer)

    def receive_stream(self, data: bytes, parser: mavlink.MAVLink, peer: Peer) -> None:
        try:
            channel = self.channel_of(peer[0])
        except KeyError:
            return
        if not self._up(channel):
            return
        try:
            messages = parser.parse_buffer(data) or []
        except Exception:
            self.garbage_count += 1
            return
        for msg in messages:
            try:
                if msg.get_type() == "BAD_DATA":
                    self.garbage_count += 1
                    continue
                self.received_count += 1
                if self.tlog is not None and channel.primary:
                    self.tlog.write(bytes(msg.get_msgbuf()))
                self._handle(msg, peer, channel)
            except Exception:
                self.garbage_count += 1

    # ----- sending ---------------------------------------------------------------------------

    def _pack(self, msg: mavlink.MAVLink_message, channel: Channel | None = None) -> bytes:
        """Pack on ``channel`` (default: the companion's): its sequence number, and the tlog
        for the companion's only."""
        channel = channel or (self.channels[0] if self.channels else None)
        mav = channel.mav if channel is not None else self.mav
        packet = bytes(msg.pack(mav))
        # pymavlink's pack() stamps the sequence number but only send() advances it.
        mav.seq = (mav.seq + 1) % 256
        if self.tlog is not None and (channel is None or channel.primary):
            self.tlog.write(packet)
        return packet

    def _reply(self, msg, peer: Peer) -> None:
        if msg is None:
            return
        link, key = peer
        try:
            channel = self.channel_of(link)
        except KeyError:
            return
        if self._up(channel):
            self.sent_count += link.send(self._pack(msg, channel), key)

    def _broadcast(self, msg, also: Peer | None = None) -> None:
        """To every link's destinations (and ``also``, the requester, if it is not among them)."""
        if msg is None:
            return
        for channel in self.channels:
            if self._up(channel):
                link = channel.link
                packet = self._pack(msg, channel)
                self.sent_count += link.broadcast(packet, also[1] if also is not None and also[0] is link else None)

    def _build(self, message_id: int):
        self.context.now = self.clock()
        self.context.wall_time = time.time()
        return telemetry.build(message_id, self.context)

    def tick(self, now: float) -> None:
        """Send every telemetry message that is due on each channel, and queued STATUSTEXTs and
        broadcasts on all of them, as one batch per link (one write on a TCP stream). A message
        due on two channels is built once and packed on each (each has its own sequence)."""
        if not any(self._up(c) for c in self.channels):
            return  # killed, or the only link cut: everything waits, as before a GCS link existed
        v = self.vehicle
        pending = list(v.pending_broadcasts)
        v.pending_broadcasts.clear()
        texts = list(v.statustexts)
        v.statustexts.clear()
        while v.console_lines:
            print(f"swarmot-sitl: vehicle {v.system_id}: {v.console_lines.popleft()}", file=sys.stderr, flush=True)
        built: dict[int, object] = {}
        for channel in self.channels:
            due = channel.schedule.due(now)
            if not self._up(channel):
                continue
            if pending:
                due = [*due, *(m for m in pending if m not in due)]
            packets = []
            for mid in due:
                if mid not in built:
                    try:
                        built[mid] = self._build(mid)
                    except Exception as exc:  # one bad field must not stop the other streams
                        built[mid] = None
                        self.encode_errors += 1
                        self.last_encode_error = repr(exc)
                msg = built[mid]
                if msg is not None:
                    packets.append(self._pack(msg, channel))
            for severity, text in texts:
                packets.append(self._pack(telemetry.statustext(self.context, severity, text), channel))
            if packets:
                self.sent_count += channel.link.broadcast_batch(packets)
        ticked: set[int] = set()
        for channel in self.channels:
            if id(channel.missions) not in ticked:
                ticked.add(id(channel.missions))
                self._mission_output(channel.missions.tick(now))

    # ----- inbound handling ------------------------------------------------------------------

    def _addressed_to_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.vehicle.system_id) and tc in (0, AUTOPILOT_COMPONENT)

    def _handle(self, msg, peer: Peer, channel: Channel) -> None:
        peer[0].heard(peer[1])
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if self._addressed_to_us(msg):
                self._handle_command(msg, peer, channel)
        elif kind == "PARAM_REQUEST_LIST":
            if self._addressed_to_us(msg):
                for name in self.vehicle.params.names():
                    self._reply(self._param_value(name), peer)
        elif kind == "PARAM_REQUEST_READ":
            if self._addressed_to_us(msg):
                self._handle_param_read(msg, peer)
        elif kind == "PARAM_SET":
            if self._addressed_to_us(msg):
                self._handle_param_set(msg, peer)
        elif kind in MISSION_MESSAGES:
            self._handle_mission(msg, peer, channel)
        elif kind == "PING":
            # MAVSDK pings every few seconds; PX4 answers a broadcast ping (target 0/0).
            if self.personality.answers_ping and msg.target_system == 0 and msg.target_component == 0:
                pong = self.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent())
                self._reply(pong, peer)
        else:
            self.personality.handle_message(self.vehicle, channel.schedule, msg, self.clock())

    def _handle_command(self, msg, peer: Peer, channel: Channel) -> None:
        if msg.get_type() == "COMMAND_LONG":
            req = CommandRequest(msg.command, msg.param1, msg.param2, msg.param3, msg.param4,
                                 msg.param5, msg.param6, msg.param7)
        else:
            lat = math.nan if msg.x == INT32_MAX else msg.x / 1e7
            lon = math.nan if msg.y == INT32_MAX else msg.y / 1e7
            req = CommandRequest(msg.command, msg.param1, msg.param2, msg.param3, msg.param4, lat, lon, msg.z,
                                 frame=msg.frame, is_int=True)
        outcome = self.personality.handle_command(self.vehicle, channel.schedule, req, self.clock())
        if outcome.ack:
            ack = self.mav.command_ack_encode(msg.command, int(outcome.result), 0, 0, msg.get_srcSystem(),
                                              msg.get_srcComponent())
            self._reply(ack, peer)
        for mid in outcome.send_now:
            self._reply(self._build(mid), peer)

    # ----- mission protocol (sitl.mission_protocol) ------------------------------------------

    def _handle_mission(self, msg, peer: Peer, channel: Channel) -> None:
        kind = msg.get_type()
        t = getattr(msg, "mission_type", 0)
        message: mp.Message
        if kind == "MISSION_COUNT":
            message = mp.Count(msg.count, t)
        elif kind == "MISSION_REQUEST_LIST":
            message = mp.RequestList(t)
        elif kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            message = mp.Request(msg.seq, t, is_int=kind == "MISSION_REQUEST_INT")
        elif kind in ("MISSION_ITEM", "MISSION_ITEM_INT"):
            message = mp.Item(msg.seq, msg.frame, msg.command, t, msg.current, msg.autocontinue, msg.param1,
                              msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z,
                              is_int=kind == "MISSION_ITEM_INT")
        elif kind == "MISSION_ACK":
            message = mp.Ack(msg.type, t)
        else:
            message = mp.ClearAll(t)
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        self._mission_peers[sender] = peer
        target = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        self._mission_output(channel.missions.handle(message, sender, target, self.clock()))

    def _mission_output(self, outputs: list[mp.Output]) -> None:
        for out in outputs:
            if isinstance(out, mp.Say):
                self.vehicle.say(out.severity, out.text)
                continue
            peer = self._mission_peers.get(out.to)
            packet = self._encode_mission(out)
            if peer is not None:
                self._reply(packet, peer)
            else:
                self._broadcast(packet)
        if self.missions.revision != self._mission_revision:
            self._mission_revision = self.missions.revision
            self.vehicle.store_fence(fence_from_items(mp.fence_items(self.missions.items(mp.FENCE))))
            rally = self.missions.items(mp.RALLY)
            self.vehicle.rally_points = rally_from_items(mp.fence_items(rally))
            if "RALLY_TOTAL" in self.vehicle.params:
                self.vehicle.params.set("RALLY_TOTAL", len(rally))  # AP_Rally::append / truncate keep it

    def _encode_mission(self, out: mp.Send):
        m, (sysid, compid) = out.message, out.to
        if isinstance(m, mp.Count):
            return self.mav.mission_count_encode(sysid, compid, m.count, m.mission_type)
        if isinstance(m, mp.Request):
            encode = self.mav.mission_request_int_encode if m.is_int else self.mav.mission_request_encode
            return encode(sysid, compid, m.seq, m.mission_type)
        if isinstance(m, mp.Ack):
            return self.mav.mission_ack_encode(sysid, compid, m.result, m.mission_type)
        if isinstance(m, mp.Item):
            if m.is_int:
                x, y = (int(v) if math.isfinite(v) else 0 for v in (m.x, m.y))
                return self.mav.mission_item_int_encode(sysid, compid, m.seq, m.frame, m.command, m.current,
                                                        m.autocontinue, m.param1, m.param2, m.param3, m.param4,
                                                        x, y, m.z, m.mission_type)
            return self.mav.mission_item_encode(sysid, compid, m.seq, m.frame, m.command, m.current, m.autocontinue,
                                                m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z, m.mission_type)
        return None

    # ----- parameters ------------------------------------------------------------------------

    def _wire(self, p) -> float:
        """A value as it travels: PX4 reinterprets an INT32's bytes, ArduPilot casts to float."""
        if p.param_type == PARAM_TYPE_INT32 and not self.personality.param_cast:
            return _float_of_int32(int(p.value))
        return p.value

    def _param_value(self, name: str, index: int | None = None):
        params = self.vehicle.params
        p = params.get(name)
        if p is None:
            return None
        index = params.index_of(name) if index is None else index
        return self.mav.param_value_encode(name.encode("ascii"), self._wire(p), p.param_type, len(params), index)

    def _handle_param_read(self, msg, peer: Peer) -> None:
        params = self.vehicle.params
        if msg.param_index >= 0:
            p = params.by_index(msg.param_index)
            name = p.name if p is not None else None
        else:
            name = _text(msg.param_id)
        if not name or name not in params:
            return  # both autopilots stay silent; the client times out
        # ArduPilot echoes the index it was asked by (-1 when read by name); PX4 sends the real one.
        index = (msg.param_index if msg.param_index >= 0 else NO_INDEX) if self.personality.param_cast else None
        self._reply(self._param_value(name, index), peer)

    def _handle_param_set(self, msg, peer: Peer) -> None:
        name = _text(msg.param_id)
        p = self.vehicle.params.get(name)
        if p is None:
            return  # PX4 and ArduPilot stay silent on unknown names; the client times out
        if self.personality.param_cast:
            if not math.isfinite(msg.param_value):
                return  # GCS_MAVLINK::handle_param_set ignores NaN and inf silently
            value = msg.param_value
        else:
            value = _int32_of_float(msg.param_value) if p.param_type == PARAM_TYPE_INT32 else msg.param_value
        self.vehicle.params.set(name, value)  # PX4 out of range: unchanged, the echo shows the old value
        index = NO_INDEX if self.personality.set_echo_index_is_none else None
        # Both broadcast the new value so every client's cache stays right.
        self._broadcast(self._param_value(name, index), also=peer)
