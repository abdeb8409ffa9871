"""The MAVLink mission protocol as PX4 and ArduCopter answer it (pure: messages in, messages out).

One state machine per autopilot, fed decoded messages and the time, answering with the
messages the vehicle sends; the stored items of each MAV_MISSION_TYPE (0 mission, 1 fence,
2 rally) are kept here and read by the endpoint into ``vehicle.fence`` (:mod:`sitl.fence`).
Upload: MISSION_COUNT -> the vehicle requests each item -> MISSION_ITEM(_INT) -> ... ->
MISSION_ACK. Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST(_INT) -> item
-> the GCS's MISSION_ACK. MISSION_CLEAR_ALL -> MISSION_ACK.

**PX4** (main of 2026-03-02, src/modules/mavlink/mavlink_mission.cpp, ``MavlinkMissionManager``):

- one transfer at a time (IDLE / SENDLIST / GETLIST); a message is ours only if target_system
  is our system id (not 0) and target_component is 1, 190 (MISSIONPLANNER) or 0
  (``CHECK_SYSID_COMPID_MISSION``);
- it requests with MISSION_REQUEST_INT, or with legacy MISSION_REQUEST once the GCS sent
  MISSION_ITEM / MISSION_REQUEST (``_int_mode``, switched by every item and request handler; a
  MISSION_ACK MAV_MISSION_UNSUPPORTED during an upload also toggles it) and answers reads in
  the same kind;
- re-requests the awaited item every 250 ms (MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT) and gives up
  5 s after the last message of the transfer (MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT) with the
  STATUSTEXT "Operation timeout" (CRITICAL) and no MISSION_ACK (``MavlinkMissionManager::send``);
  a download the GCS never acks ends the same way;
- capacity (``current_max_item_count``, dataman.h): mission CONFIG_NUM_MISSION_ITMES_SUPPORTED =
  10000 in boards/px4/sitl/default.px4board, fence DM_KEY_FENCE_POINTS_MAX = 64, rally
  DM_KEY_SAFE_POINTS_MAX = 32; more in MISSION_COUNT -> MAV_MISSION_NO_SPACE; count 0 clears
  and acks ACCEPTED at once (``handle_mission_count``);
- an item whose seq is not the awaited one is ignored (the re-requests go on); a repeat of the
  last item after the transfer ended is acked ACCEPTED again (``handle_mission_item_both``);
- items (``parse_mavlink_mission_item``): frames GLOBAL (0) / GLOBAL_RELATIVE_ALT (3), and
  GLOBAL_INT (5) / GLOBAL_RELATIVE_ALT_INT (6) in int mode, for position commands; MISSION (2)
  for the others; any other frame -> MAV_MISSION_UNSUPPORTED_FRAME; an unknown command ->
  MAV_MISSION_UNSUPPORTED; ROI with a bad mode -> MAV_MISSION_INVALID_PARAM1. PX4 does not check
  latitude or longitude (a NaN in a legacy MISSION_ITEM is stored). A refused item ends the
  upload with that result and "IGN MISSION_ITEM: Invalid item";
- per type: a fence or rally command in a mission -> MAV_MISSION_ERROR; in a fence a polygon
  vertex with param1 < 3 -> MAV_MISSION_ERROR ("Fence: too few vertices", console); any other
  parsed command is stored as a fence or rally point unchecked;
- read-back (``format_mavlink_mission_item``): fence items come back in GLOBAL_INT (or GLOBAL)
  whatever frame they went up in (the fence point keeps no relative-altitude flag), param1 the
  vertex count or radius, params 2-4 zero, autocontinue 0; mission and rally items keep their
  frame and the params their command maps;
- MISSION_COUNT and the final MISSION_ACK carry the CRC32 of the items as opaque_id (here zlib's
  CRC-32 over the same fields, ``crc32_for_mission_item``; not bit-identical to PX4's);
- MISSION_CLEAR_ALL: ACCEPTED when idle (type 255 clears all three); busy: "WPM: IGN CLEAR CMD:
  Busy", no ack.

**ArduCopter** (4.7-dev, commit 90700977c5: libraries/GCS_MAVLink/MissionItemProtocol.cpp,
``_Waypoints.cpp``, ``_Fence.cpp``, ``_Rally.cpp``, GCS_Common.cpp ``handle_common_mission_message``):

- one protocol object per type, each can upload independently; downloads are stateless;
- it always requests with legacy MISSION_REQUEST (``queued_request_send`` calls
  ``mavlink_msg_mission_request_send``), whatever the GCS sends; it answers MISSION_REQUEST_INT
  with MISSION_ITEM_INT and MISSION_REQUEST with MISSION_ITEM (plus, once, "got MISSION_REQUEST;
  use MISSION_REQUEST_INT!"); a legacy MISSION_ITEM is converted (lat/lon checked for position
  commands -> MAV_MISSION_INVALID_PARAM5_X / 6_Y) with, once, "got MISSION_ITEM; GCS should send
  MISSION_ITEM_INT" (WARNING);
- re-requests every 1 s (``wp_recv_timeout_ms`` = 1000 + stream slowdown) and gives up 8 s after
  the last item (``upload_timeout_ms``) with MISSION_ACK MAV_MISSION_OPERATION_CANCELLED and
  "Mission upload timeout" / "Fence upload timeout" / "Rally upload timeout" (WARNING);
- an item out of sequence -> MISSION_ACK MAV_MISSION_INVALID_SEQUENCE, the upload goes on; an
  item from another system during an upload -> MAV_MISSION_DENIED; MISSION_COUNT or
  MISSION_CLEAR_ALL from another system during an upload -> MAV_MISSION_DENIED (clear: then also
  MAV_MISSION_ERROR); the same system's new MISSION_COUNT restarts the upload; a download
  during an upload of that type -> MAV_MISSION_DENIED; an item with no upload -> MAV_MISSION_ERROR;
- capacity (``max_items``; SITL's 16 KiB storage, libraries/StorageManager/StorageManager.cpp,
  Copter layout with 15 areas): mission (2422 + 2132 + 5204 - 4) / 15 = 650, fence (48 + 256 +
  256) / 8 = 70, rally (90 + 300 + 300) / 15 = 46 -> MAV_MISSION_NO_SPACE and "Only N items are
  supported" (WARNING);
- mission items: seq 0 is home (writes to it are ignored; it reads back as the current home,
  ``AP_Mission::read_cmd_from_storage``); ``mavlink_int_to_mission_cmd``: NaN or inf params ->
  MAV_MISSION_INVALID_PARAMn (param4 may be NaN for waypoints, take-off, land), unknown command
  -> MAV_MISSION_UNSUPPORTED, position commands: lat/lon out of range -> INVALID_PARAM5_X /
  6_Y, z NaN or beyond 83 km -> INVALID_PARAM7, a frame other than 0/2/3/5/6/10/11 ->
  MAV_MISSION_UNSUPPORTED_FRAME; "Flight plan received" (INFO) when complete. Items are written
  as they arrive, so an upload that fails half-way leaves a mixed mission (as ArduPilot does);
- fence items (``convert_MISSION_ITEM_INT_to_AC_PolyFenceItem``): frames 0/3/5/6/10/11 else
  UNSUPPORTED_FRAME; only 5000-5004 else UNSUPPORTED; polygon param1 > 255 -> INVALID_PARAM1; the
  whole fence is validated when the last item arrives (``AC_PolyFence_loader::validate_fence``,
  ``write_fence``): fewer than 3 vertices, a vertex of another type or count, a circle radius <= 0,
  a second return point, a bad lat/lon, a polygon cut short -> MAV_MISSION_ERROR with the
  loader's STATUSTEXT and "Fence validation failed"; read-back: frame GLOBAL (0), z 0, param1
  the vertex count or radius;
- rally items (``convert_MISSION_ITEM_INT_to_RallyLocation``): only 5100 else UNSUPPORTED,
  lat/lon checked (INVALID_PARAM5_X / 6_Y), z outside int16 -> INVALID_PARAM7, frames 0/5
  (AMSL), 3/6 (above home), 10/11 (terrain) else UNSUPPORTED_FRAME; stored in whole metres and
  read back in frame 0, 3 or 10;
- MISSION_CLEAR_ALL, MISSION_COUNT and MISSION_REQUEST_LIST for a type it has no protocol for
  (255 too) -> MAV_MISSION_UNSUPPORTED.

Not modelled: PX4's MISSION_SET_CURRENT and mission feasibility checks (navigator), ArduPilot's
MISSION_WRITE_PARTIAL_LIST and "guided" items (current = 2 or 3, answered MAV_MISSION_ERROR as
ArduCopter does outside GUIDED), MAVLink 1 links.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

from sitl.fence import FENCE_COMMANDS, MAV_CMD_NAV_RALLY_POINT, POLYGON_COMMANDS, FenceItem

MISSION, FENCE, RALLY, ALL = 0, 1, 2, 255

# MAV_MISSION_RESULT
ACCEPTED = 0
ERROR = 1
UNSUPPORTED_FRAME = 2
UNSUPPORTED = 3
NO_SPACE = 4
INVALID = 5
INVALID_PARAM1 = 6
INVALID_PARAM5_X = 10
INVALID_PARAM6_Y = 11
INVALID_PARAM7 = 12
INVALID_SEQUENCE = 13
DENIED = 14
OPERATION_CANCELLED = 15

# MAV_SEVERITY
CRITICAL, WARNING, INFO = 2, 4, 6

FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT = 5, 6
FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT = 10, 11
INT_FRAME = {FRAME_GLOBAL: FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT,
             FRAME_GLOBAL_TERRAIN_ALT: FRAME_GLOBAL_TERRAIN_ALT_INT}
FLOAT_FRAME = {v: k for k, v in INT_FRAME.items()}

Address = tuple[int, int]  # (system id, component id)


# ----- messages ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Item:
    """MISSION_ITEM_INT (``is_int``: x/y are lat/lon x 1e7) or MISSION_ITEM (x/y in degrees)."""

    seq: int
    frame: int
    command: int
    mission_type: int = MISSION
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    is_int: bool = True

    def lat_lon(self) -> tuple[float, float]:
        return (self.x * 1e-7, self.y * 1e-7) if self.is_int else (self.x, self.y)


@dataclass(frozen=True)
class Count:
    count: int
    mission_type: int = MISSION
    opaque_id: int = 0


@dataclass(frozen=True)
class RequestList:
    mission_type: int = MISSION


@dataclass(frozen=True)
class Request:
    seq: int
    mission_type: int = MISSION
    is_int: bool = True


@dataclass(frozen=True)
class Ack:
    result: int
    mission_type: int = MISSION
    opaque_id: int = 0


@dataclass(frozen=True)
class ClearAll:
    mission_type: int = MISSION


Message = Item | Count | RequestList | Request | Ack | ClearAll


@dataclass(frozen=True)
class Send:
    """A message to one system/component (the endpoint routes it to the link it came from)."""

    to: Address
    message: Message


@dataclass(frozen=True)
class Say:
    """A STATUSTEXT to every link."""

    severity: int
    text: str


Output = Send | Say


class MissionManager(Protocol):
    @property
    def revision(self) -> int:
        """Bumped whenever stored items change."""

    def handle(self, message: Message, sender: Address, target: Address, now: float) -> list[Output]: ...

    def tick(self, now: float) -> list[Output]: ...

    def items(self, mission_type: int) -> tuple[Item, ...]: ...

    def for_link(self) -> MissionManager:
        """The manager a second link (a GCS beside the companion) talks to."""


def fence_items(items: tuple[Item, ...]) -> list[FenceItem]:
    out = []
    for i in items:
        lat, lon = i.lat_lon()
        out.append(FenceItem(i.command, i.param1, lat, lon, i.z, i.frame))
    return out


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


# ----- PX4 -----------------------------------------------------------------------------------

PX4_MAX_COUNT = {MISSION: 10000, FENCE: 64, RALLY: 32}
PX4_RETRY_S = 0.25
PX4_TIMEOUT_S = 5.0
MAV_COMP_ID_MISSIONPLANNER = 190
MAV_ROI_NONE, MAV_ROI_WPNEXT, MAV_ROI_WPINDEX, MAV_ROI_LOCATION = 0, 1, 2, 3
MAV_CMD_NAV_ROI, MAV_CMD_DO_SET_ROI = 80, 201
# parse_mavlink_mission_item: commands PX4 takes with a position (global frames) ...
PX4_GLOBAL_COMMANDS = frozenset({16, 17, 19, 21, 22, 31, 80, 201, 195, 84, 85, 4501, *FENCE_COMMANDS,
                                 MAV_CMD_NAV_RALLY_POINT, 400, 212})
# ... and in MAV_FRAME_MISSION
PX4_MISSION_FRAME_COMMANDS = frozenset({177, 80, 201, 42600, 211, 178, 179, 189, 2003, 203, 204, 205, 1000, 532, 1001,
                                        2000, 2001, 2500, 2501, 200, 206, 260, 214, 530, 534, 3000, 93, 20, 196, 197,
                                        112, 114, 187, 212, 400})


def _px4_params(item: Item) -> tuple[float, float, float, float]:
    """The params ``format_mavlink_mission_item`` sends back for a position command."""
    p1, p2, p3, p4 = item.param1, item.param2, item.param3, item.param4
    yaw = math.degrees(math.radians(p4) % (2 * math.pi)) if math.isfinite(p4) else p4
    c = item.command
    if c == 16:
        return p1, p2, 0.0, yaw
    if c == 17:
        return 0.0, 0.0, p3, yaw
    if c == 19:
        return p1, float(p2 > 0), p3, float(p4 > 0)
    if c == 21:
        return 0.0, p2, 0.0, yaw
    if c in (22, 84, 85):
        return 0.0, 0.0, 0.0, yaw
    if c == 31:
        return float(p1 > 0), p2, 0.0, float(p4 > 0)
    if c in POLYGON_COMMANDS:
        return float(int(p1 + 0.5)) if math.isfinite(p1) else 0.0, 0.0, 0.0, 0.0
    if c in (5003, 5004):
        return p1, 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0


@dataclass
class _Px4Shared:
    """What PX4's ``mavlink`` instances share: dataman's items (and their count, CRC, current
    item), and the global ``_transfer_in_progress`` that refuses an upload on one link while
    another link uploads. Each instance has its own transfer state machine."""

    revision: int = 0
    current_seq: int = 0
    uploading: object = None  # the manager whose upload is in progress


@dataclass
class Px4MissionManager:
    """``MavlinkMissionManager`` for one vehicle's link (see the module docstring for the rules).
    PX4 runs one per ``mavlink`` instance: :meth:`for_link` gives a GCS link its own, over the
    same stored items."""

    system_id: int
    component_id: int = 1
    stores: dict[int, list[Item]] = field(default_factory=lambda: {MISSION: [], FENCE: [], RALLY: []})
    crc: dict[int, int] = field(default_factory=lambda: {MISSION: 0, FENCE: 0, RALLY: 0})
    shared: _Px4Shared = field(default_factory=_Px4Shared)
    state: str = "idle"  # idle, sendlist (download), getlist (upload)
    mission_type: int = MISSION
    int_mode: bool = True
    partner: Address = (0, 0)
    transfer_seq: int = 0
    transfer_count: int = 0
    transfer_crc: int = 0
    transfer_current: int = -1
    pending: list[Item] = field(default_factory=list)
    time_last_recv: float = 0.0
    time_last_sent: float = 0.0
    console: list[str] = field(default_factory=list)  # PX4_ERR / PX4_WARN lines

    @property
    def revision(self) -> int:
        return self.shared.revision

    @property
    def current_seq(self) -> int:
        return self.shared.current_seq

    @current_seq.setter
    def current_seq(self, value: int) -> None:
        self.shared.current_seq = value

    def for_link(self) -> Px4MissionManager:
        return Px4MissionManager(self.system_id, self.component_id, self.stores, self.crc, self.shared,
                                 console=self.console)

    def items(self, mission_type: int) -> tuple[Item, ...]:
        return tuple(self.stores.get(mission_type, ()))

    # -- helpers --
    def _count(self) -> int:
        return len(self.stores[self.mission_type]) if self.mission_type in self.stores else 0

    def _max(self) -> int:
        return PX4_MAX_COUNT.get(self.mission_type, 0)

    def _ack(self, to: Address, result: int, opaque: int = 0) -> Send:
        return Send(to, Ack(result, self.mission_type, opaque))

    def _request(self, now: float) -> list[Output]:
        if self.transfer_seq >= self._max():
            return [Say(CRITICAL, "ERROR: Waypoint index exceeds list capacity")]
        self.time_last_sent = now
        return [Send(self.partner, Request(self.transfer_seq, self.mission_type, self.int_mode))]

    def _idle(self) -> None:
        self.state = "idle"
        if self.shared.uploading is self:
            self.shared.uploading = None

    def _store(self, mission_type: int, items: list[Item], crc: int) -> None:
        self.stores[mission_type] = items
        self.crc[mission_type] = crc
        self.shared.revision += 1
        if mission_type == MISSION:
            self.current_seq = self.transfer_current if items else 0

    def _clear(self, mission_type: int) -> None:
        if mission_type in self.stores:
            self._store(mission_type, [], 0)
        else:
            self.console.append(f"mission type {mission_type} not handled")

    # -- inbound --
    def handle(self, message: Message, sender: Address, target: Address, now: float) -> list[Output]:
        if target[0] != self.system_id or target[1] not in (self.component_id, MAV_COMP_ID_MISSIONPLANNER, 0):
            return []
        if isinstance(message, Ack):
            return self._on_ack(message, sender, now)
        if isinstance(message, RequestList):
            return self._on_request_list(message, sender, now)
        if isinstance(message, Request):
            self.int_mode = message.is_int
            return self._on_request(message, sender, now)
        if isinstance(message, Count):
            return self._on_count(message, sender, now)
        if isinstance(message, Item):
            self.int_mode = message.is_int
            return self._on_item(message, sender, now)
        return self._on_clear(message, sender, now)

    def _on_ack(self, m: Ack, sender: Address, now: float) -> list[Output]:
        if sender != self.partner:
            return [Say(CRITICAL, "REJ. WP CMD: partner id mismatch")]
        if self.state == "sendlist" and m.mission_type == self.mission_type:
            self.time_last_recv = now
            self._idle()
        elif self.state == "getlist":
            if m.result == UNSUPPORTED:  # "INT or float mode is not supported"
                self.int_mode = not self.int_mode
                return self._request(now)
            if m.result == OPERATION_CANCELLED:
                self._idle()
            elif m.result != ACCEPTED:
                self.console.append(f"Mission ack result was {m.result}")
        return []

    def _on_request_list(self, m: RequestList, sender: Address, now: float) -> list[Output]:
        if self.transfer_seq == self._count():
            self._idle()  # all items were sent: a new list request may go on without the GCS's ack
        if self.state == "idle" or (self.state == "sendlist" and m.mission_type == self.mission_type
                                    and sender == self.partner):
            self.time_last_recv = now
            self.state = "sendlist"
            self.mission_type = m.mission_type
            self.transfer_seq = 0
            self.transfer_count = self._count()
            self.partner = sender
            self.time_last_sent = now
            return [Send(sender, Count(self.transfer_count, m.mission_type, self.crc.get(m.mission_type, 0)))]
        return [Say(INFO, "Mission download request ignored, already active")]

    def _on_request(self, m: Request, sender: Address, now: float) -> list[Output]:
        if sender != self.partner:
            return [Say(CRITICAL, "WPM: REJ. CMD: partner id mismatch")]
        if self.state == "idle":
            return []  # "Silently ignore this as some OSDs have buggy mission protocol implementations"
        if self.state != "sendlist":
            return [Say(CRITICAL, "WPM: REJ. CMD: Busy")]
        if m.mission_type != self.mission_type:
            self.console.append(f"WPM: Unexpected mission type ({m.mission_type} {self.mission_type})")
            return []
        self.time_last_recv = now
        if m.seq == self.transfer_seq and self.transfer_seq < self.transfer_count:
            self.transfer_seq += 1
        elif m.seq != self.transfer_seq - 1:
            self._idle()
            return [self._ack(self.partner, ERROR), Say(CRITICAL, "WPM: REJ. CMD: Req. WP was unexpected")]
        if m.seq >= self._count():
            self._idle()
            return [self._ack(self.partner, ERROR), Say(CRITICAL, "WPM: REJ. CMD: Req. WP was unexpected")]
        self.time_last_sent = now
        return [Send(self.partner, self._readback(self.stores[self.mission_type][m.seq]))]

    def _readback(self, stored: Item) -> Item:
        """The item as ``send_mission_item`` formats it in the current int mode."""
        current = int(stored.seq == self.current_seq)
        if stored.frame == FRAME_MISSION:
            return replace(stored, current=current, is_int=self.int_mode, mission_type=self.mission_type)
        frame = stored.frame if self.int_mode else FLOAT_FRAME.get(stored.frame, stored.frame)
        x, y = (stored.x, stored.y) if self.int_mode else (stored.x * 1e-7, stored.y * 1e-7)
        return replace(stored, frame=frame, x=x, y=y, current=current, is_int=self.int_mode,
                       mission_type=self.mission_type)

    def _on_count(self, m: Count, sender: Address, now: float) -> list[Output]:
        if self.state == "idle" and self.shared.uploading not in (None, self):
            # another link is uploading: ``_transfer_in_progress`` is global (PX4 acks the
            # instance's last partner; here the sender, who is the one to learn of it)
            self.time_last_recv = now
            return [Send(sender, Ack(ERROR, m.mission_type))]
        if self.state == "idle":
            self.time_last_recv = now
            self.partner = sender
            self.mission_type = m.mission_type
            self.transfer_crc = 0
            if m.count > self._max():
                return [self._ack(sender, NO_SPACE)]
            if m.count == 0:
                self._clear(m.mission_type)
                return [self._ack(sender, ACCEPTED)]
            self.state = "getlist"
            self.shared.uploading = self
            self.transfer_seq = 0
            self.transfer_count = m.count
            self.transfer_current = -1
            self.pending = []
        elif self.state == "getlist":
            self.time_last_recv = now
            if sender != self.partner:
                return [self._ack(sender, ERROR)]
            if self.transfer_seq != 0:
                return [Say(CRITICAL, "WPM: REJ. CMD: Busy"), self._ack(self.partner, ERROR)]
            # transfer_seq 0: "looks like our MISSION_REQUEST was lost, try again"
        else:
            return [Say(CRITICAL, "WPM: IGN MISSION_COUNT: Busy"), self._ack(sender, ERROR)]
        return self._request(now)

    def _on_item(self, m: Item, sender: Address, now: float) -> list[Output]:
        if sender != self.partner:
            return [Say(CRITICAL, "REJ. MIS ITEM: partner id mismatch")]
        if m.mission_type != self.mission_type:
            self.console.append(f"WPM: Unexpected mission type ({m.mission_type} {self.mission_type})")
            return [self._ack(self.partner, ERROR)]
        if self.state == "idle":
            if self.transfer_seq == m.seq + 1:  # the GCS missed our last ack and sent the item again
                return [self._ack(self.partner, ACCEPTED, self.transfer_crc)]
            return [Say(CRITICAL, "IGN MISSION_ITEM: No transfer"), self._ack(self.partner, ERROR)]
        if self.state != "getlist":
            return [Say(CRITICAL, "IGN MISSION_ITEM: Busy"), self._ack(self.partner, ERROR)]
        self.time_last_recv = now
        if m.seq != self.transfer_seq:
            return []  # "Item sequence not expected, ignore item"
        result, stored = self._parse(m)
        if result != ACCEPTED or stored is None:
            self._idle()
            return [Say(CRITICAL, "IGN MISSION_ITEM: Invalid item"), self._ack(self.partner, result)]
        self.transfer_crc = _crc32_item(m, self.transfer_crc)
        failed = False
        if self.mission_type == MISSION:
            failed = m.command in (*FENCE_COMMANDS[1:], MAV_CMD_NAV_RALLY_POINT)
        elif self.mission_type == FENCE and m.command in POLYGON_COMMANDS and stored.param1 < 3:
            self.console.append("Fence: too few vertices")
            failed = True
        if failed:
            self._idle()
            return [self._ack(self.partner, ERROR)]
        if m.current:
            self.transfer_current = m.seq
        self.pending.append(stored)
        self.transfer_seq = m.seq + 1
        if self.transfer_seq < self.transfer_count:
            return self._request(now)
        self._store(self.mission_type, self.pending, self.transfer_crc)
        self.pending = []
        self._idle()
        return [self._ack(self.partner, ACCEPTED, self.transfer_crc)]

    def _parse(self, m: Item) -> tuple[int, Item | None]:
        """``parse_mavlink_mission_item``: the result and the item as PX4 will read it back."""
        global_frames = (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT)
        if m.frame in global_frames or (self.int_mode and m.frame in (FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT)):
            if m.command not in PX4_GLOBAL_COMMANDS:
                return UNSUPPORTED, None
            if m.command in (MAV_CMD_NAV_ROI, MAV_CMD_DO_SET_ROI) and int(m.param1) not in (MAV_ROI_LOCATION,
                                                                                          MAV_ROI_NONE):
                return INVALID_PARAM1, None
            lat, lon = m.lat_lon()
            relative = m.frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT)
            if self.mission_type == FENCE:
                relative = False  # mission_fence_point_s has no altitude_is_relative
            frame = FRAME_GLOBAL_RELATIVE_ALT_INT if relative else FRAME_GLOBAL_INT
            p1, p2, p3, p4 = _px4_params(m)
            return ACCEPTED, replace(m, frame=frame, x=_e7(lat), y=_e7(lon), param1=p1, param2=p2, param3=p3,
                                     param4=p4, autocontinue=0 if self.mission_type == FENCE else m.autocontinue,
                                     is_int=True)
        if m.frame == FRAME_MISSION:
            if m.command not in PX4_MISSION_FRAME_COMMANDS:
                return UNSUPPORTED, None
            if m.command in (MAV_CMD_NAV_ROI, MAV_CMD_DO_SET_ROI) and int(m.param1) not in (MAV_ROI_NONE,
                                                                                          MAV_ROI_WPNEXT,
                                                                                          MAV_ROI_WPINDEX):
                return INVALID_PARAM1, None
            return ACCEPTED, replace(m, is_int=True, x=float(round(m.x)), y=float(round(m.y)))
        return UNSUPPORTED_FRAME, None

    def _on_clear(self, m: ClearAll, sender: Address, now: float) -> list[Output]:
        if self.state != "idle":
            return [Say(CRITICAL, "WPM: IGN CLEAR CMD: Busy")]
        self.time_last_recv = now
        self.mission_type = m.mission_type  # "this is needed for the returned ack"
        if m.mission_type == ALL:
            for t in (MISSION, FENCE, RALLY):
                self._clear(t)
        else:
            self._clear(m.mission_type)
        return [self._ack(sender, ACCEPTED)]

    # -- time --
    def tick(self, now: float) -> list[Output]:
        if self.state == "getlist" and self.time_last_sent > 0 and now - self.time_last_sent > PX4_RETRY_S:
            return self._request(now)
        if self.state != "idle" and self.time_last_recv > 0 and now - self.time_last_recv > PX4_TIMEOUT_S:
            self._idle()
            self.pending = []
            return [Say(CRITICAL, "Operation timeout")]
        if self.state == "idle":
            self.time_last_sent = self.time_last_recv = 0.0
        return []


def _e7(degrees: float) -> float:
    return float(round(degrees * 1e7)) if math.isfinite(degrees) else degrees


def _crc32_item(m: Item, previous: int) -> int:
    xy = struct.pack("<ii", int(m.x), int(m.y)) if m.is_int and _finite(m.x, m.y) else struct.pack("<ff", m.x, m.y)
    raw = struct.pack("<BHB4f", m.frame & 0xFF, m.command & 0xFFFF, m.autocontinue & 0xFF, m.param1, m.param2,
                      m.param3, m.param4) + xy + struct.pack("<f", m.z)
    return zlib.crc32(raw, previous) & 0xFFFFFFFF


# ----- ArduPilot -----------------------------------------------------------------------------

AP_MAX_COUNT = {MISSION: 650, FENCE: 70, RALLY: 46}
AP_FENCE_STORAGE_BYTES = 560
AP_RESEND_S = 1.0
AP_UPLOAD_TIMEOUT_S = 8.0
AP_TIMEOUT_TEXT = {MISSION: "Mission upload timeout", FENCE: "Fence upload timeout", RALLY: "Rally upload timeout"}
LOCATION_ALT_MAX_M = 83000.0
AP_LOCATION_FRAMES = (0, 2, 3, 5, 6, 10, 11)
AP_FENCE_FRAMES = (0, 3, 5, 6, 10, 11)
# AP_Mission::mavlink_int_to_mission_cmd's cases (libraries/AP_Mission/AP_Mission.cpp)
AP_MISSION_COMMANDS = frozenset({16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 92, 93, 112, 114, 115, 177, 601, 600, 178,
                                 179, 181, 182, 183, 184, 188, 189, 191, 195, 197, 201, 202, 203, 205, 206, 207, 218,
                                 208, 210, 211, 222, 212, 83, 84, 85, 3000, 194, 223, 94, 213, 42600, 215, 216, 217,
                                 42702, 42703, 193, 1000, 2000, 2001, 531, 532, 534, 2500, 2501})
# AP_Mission::stored_in_location
AP_LOCATION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 179, 188, 189, 191, 195, 201, 84, 85, 94,
                                  *FENCE_COMMANDS, MAV_CMD_NAV_RALLY_POINT})
AP_PARAM4_MAY_BE_NAN = frozenset({16, 17, 21, 22, 84})
MAV_CMD_NAV_VTOL_LAND = 85


@dataclass
class _Upload:
    receiving: bool = False
    request_i: int = 0
    request_last: int = 0
    dest: Address = (0, 0)
    timelast_receive: float = 0.0
    timelast_request: float = 0.0
    new_items: list[Item | None] = field(default_factory=list)  # the fence's upload buffer


HomeProvider = Callable[[], "tuple[float, float, float] | None"]  # lat, lon, alt AMSL


def _no_home() -> tuple[float, float, float] | None:
    return None


@dataclass
class ArduPilotMissionManager:
    """The three ``MissionItemProtocol`` objects of one ArduCopter (see the module docstring)."""

    system_id: int
    home: HomeProvider = _no_home
    stores: dict[int, list[Item]] = field(default_factory=lambda: {MISSION: [], FENCE: [], RALLY: []})
    uploads: dict[int, _Upload] = field(default_factory=lambda: {MISSION: _Upload(), FENCE: _Upload(),
                                                                 RALLY: _Upload()})
    revision: int = 0
    request_warning_sent: bool = False
    item_warning_sent: bool = False
    home_written: bool = False

    def items(self, mission_type: int) -> tuple[Item, ...]:
        return tuple(self.stores.get(mission_type, ()))

    def for_link(self) -> ArduPilotMissionManager:
        """One ``MissionItemProtocol`` per type for the whole vehicle: every link talks to it,
        and an upload from another link is DENIED while one runs."""
        return self

    def write_home(self) -> None:
        """``AP_Mission::write_home_to_storage`` (Copter::set_home): the mission has item 0."""
        if not self.stores[MISSION]:
            self.stores[MISSION] = [Item(0, FRAME_GLOBAL_INT, 16)]
            self.revision += 1

    def _item_count(self, t: int) -> int:
        if t == FENCE and self.uploads[t].receiving:
            return len(self.uploads[t].new_items)
        return len(self.stores[t])

    def _set_store(self, t: int, items: list[Item]) -> None:
        self.stores[t] = items
        self.revision += 1

    # -- inbound --
    def handle(self, message: Message, sender: Address, target: Address, now: float) -> list[Output]:
        if target[0] not in (0, self.system_id) or target[1] not in (0, 1):
            return []
        t = message.mission_type if not isinstance(message, Ack) else MISSION
        known = t in self.stores
        if isinstance(message, Ack):
            return []  # "not used"
        if isinstance(message, RequestList):
            if not known:
                return [Send(sender, Ack(UNSUPPORTED, t))]
            if self.uploads[t].receiving:
                return [Send(sender, Ack(DENIED, t))]
            return [Send(sender, Count(self._item_count(t), t))]
        if isinstance(message, Request):
            return self._on_request(message, sender) if known else []
        if isinstance(message, Count):
            return self._on_count(message, sender, now) if known else [Send(sender, Ack(UNSUPPORTED, t))]
        if isinstance(message, ClearAll):
            return self._on_clear(t, sender) if known else [Send(sender, Ack(UNSUPPORTED, t))]
        return self._on_item(message, sender, now)

    def _on_request(self, m: Request, sender: Address) -> list[Output]:
        t = m.mission_type
        out: list[Output] = []
        if m.is_int and self.uploads[t].receiving:
            return [Send(sender, Ack(DENIED, t))]
        result, item = self._get_item(t, m.seq)
        if result != ACCEPTED or item is None:
            if m.is_int and result == INVALID_SEQUENCE:
                out.append(Send(sender, Count(self._item_count(t), t)))  # "educate the GCS"
            return [*out, Send(sender, Ack(result, t))]
        if m.is_int:
            return [Send(sender, item)]
        lat, lon = item.lat_lon()
        if item.command in AP_LOCATION_COMMANDS:
            if abs(lat) > 90:
                return [Send(sender, Ack(INVALID_PARAM5_X, t))]
            if abs(lon) > 180:
                return [Send(sender, Ack(INVALID_PARAM6_Y, t))]
            legacy = replace(item, x=lat, y=lon, is_int=False)
        else:
            legacy = replace(item, is_int=False)
        if not self.request_warning_sent:
            self.request_warning_sent = True
            out.append(Say(WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!"))
        return [*out, Send(sender, legacy)]

    def _get_item(self, t: int, seq: int) -> tuple[int, Item | None]:
        store = self.stores[t]
        if t == MISSION:
            if seq != 0 and seq >= len(store):
                return INVALID_SEQUENCE, None
            if seq == 0:
                home = self.home() or (0.0, 0.0, 0.0)
                return ACCEPTED, Item(0, FRAME_GLOBAL, 16, MISSION, autocontinue=1, x=_e7(home[0]),
                                      y=_e7(home[1]), z=home[2])
            return ACCEPTED, replace(store[seq], seq=seq, current=0)
        if seq >= len(store):
            return INVALID_SEQUENCE, None
        return ACCEPTED, replace(store[seq], seq=seq)

    def _on_count(self, m: Count, sender: Address, now: float) -> list[Output]:
        t = m.mission_type
        up = self.uploads[t]
        if up.receiving:
            if sender != up.dest:
                return [Send(sender, Ack(DENIED, t))]
            up.receiving = False  # the same GCS starts again: free and allocate anew
            up.new_items = []
        if m.count > AP_MAX_COUNT[t]:
            return [Send(sender, Ack(NO_SPACE, t)), Say(WARNING, f"Only {AP_MAX_COUNT[t]} items are supported")]
        if t == FENCE:
            up.new_items = [None] * m.count
        elif len(self.stores[t]) > m.count:  # truncate(packet)
            self._set_store(t, self.stores[t][:m.count])
        if m.count == 0:
            return self._complete(t, sender)
        up.receiving, up.request_i, up.request_last, up.dest = True, 0, m.count - 1, sender
        up.timelast_receive = up.timelast_request = now
        self.request_warning_sent = self.item_warning_sent = False  # init_send_requests
        return [Send(sender, Request(0, t, is_int=False))]

    def _complete(self, t: int, sender: Address) -> list[Output]:
        up = self.uploads[t]
        out: list[Output] = []
        result = ACCEPTED
        if t == MISSION:
            out.append(Say(INFO, "Flight plan received"))
        elif t == FENCE:
            items = [i for i in up.new_items if i is not None]
            texts = _ap_validate_fence(items) if len(items) == len(up.new_items) else ["Error replacing item"]
            if texts:
                out.extend(Say(WARNING, text) for text in texts)
                result = ERROR
            else:
                self._set_store(FENCE, items)
        up.receiving = False
        up.new_items = []
        return [*out, Send(sender, Ack(result, t))]

    def _on_item(self, m: Item, sender: Address, now: float) -> list[Output]:
        t = m.mission_type
        out: list[Output] = []
        item = m
        if not m.is_int:
            converted = _ap_from_legacy(m)
            if isinstance(converted, int):
                return [Send(sender, Ack(converted, t))]
            item = converted
        if t == MISSION and m.current in (2, 3):
            return [Send(sender, Ack(ERROR if m.current == 2 else ACCEPTED, MISSION))]  # guided / change-alt
        if t not in self.stores:
            return [Send(sender, Ack(UNSUPPORTED, t))]
        if not m.is_int and not self.item_warning_sent:
            self.item_warning_sent = True
            out.append(Say(WARNING, "got MISSION_ITEM; GCS should send MISSION_ITEM_INT"))
        up = self.uploads[t]
        if not up.receiving:
            return [*out, Send(sender, Ack(ERROR, t))]
        if item.seq != up.request_i:
            return [*out, Send(sender, Ack(INVALID_SEQUENCE, t))]
        if sender != up.dest:
            return [*out, Send(sender, Ack(DENIED, t))]
        result = self._accept(t, item)
        if result != ACCEPTED:
            up.receiving = False
            up.new_items = []
            return [*out, Send(sender, Ack(result, t))]
        up.timelast_receive = now
        up.request_i += 1
        if up.request_i > up.request_last:
            return [*out, *self._complete(t, sender)]
        up.timelast_request = now
        return [*out, Send(up.dest, Request(up.request_i, t, is_int=False))]

    def _accept(self, t: int, item: Item) -> int:
        """replace_item / append_item for the type: the result, the item stored on success."""
        count = self._item_count(t)
        if item.seq > count:
            return ERROR
        if t == FENCE:
            result = _ap_check_fence_item(item)
            if result == ACCEPTED:
                p1 = float(math.trunc(item.param1)) if item.command in POLYGON_COMMANDS else item.param1
                self.uploads[FENCE].new_items[item.seq] = replace(item, frame=FRAME_GLOBAL, z=0.0, param1=p1,
                                                                  param2=0.0, param3=0.0, param4=0.0, current=0,
                                                                  autocontinue=0)
            return result
        result = _ap_check_mission_item(item) if t == MISSION else _ap_check_rally_item(item)
        if result != ACCEPTED:
            return result
        # AP_Mission keeps a Location, whose altitude frame comes back in the float frames:
        # mission_cmd_to_mavlink_int writes GLOBAL (0), GLOBAL_RELATIVE_ALT (3) or
        # GLOBAL_TERRAIN_ALT (10) whatever INT frame the item went up in (recorded from real
        # ArduCopter 4.7.0-dev: an item sent in frame 6 reads back in frame 3).
        frame = {5: 0, 6: 3, 11: 10}.get(item.frame, item.frame)
        if t == RALLY:
            stored = Item(item.seq, frame, MAV_CMD_NAV_RALLY_POINT, RALLY, autocontinue=0, x=item.x, y=item.y,
                          z=float(math.trunc(item.z)))
        else:
            stored = replace(item, current=0, frame=frame)
        store = list(self.stores[t])
        if item.seq < count:
            if not (t == MISSION and item.seq == 0):  # "Writing index zero is not allowed, it must be home"
                store[item.seq] = stored
        elif t == MISSION and not store:
            store = [Item(0, FRAME_GLOBAL_INT, 16), stored]  # add_cmd writes home first, then the item at 1
        elif t == RALLY and count >= AP_MAX_COUNT[RALLY]:
            return ERROR
        else:
            store.append(stored)
        self._set_store(t, store)
        return ACCEPTED

    def _on_clear(self, t: int, sender: Address) -> list[Output]:
        up = self.uploads[t]
        if up.receiving and sender != up.dest:
            return [Send(sender, Ack(DENIED, t)), Send(sender, Ack(ERROR, t))]
        up.receiving = False
        up.new_items = []
        self._set_store(t, [])
        return [Send(sender, Ack(ACCEPTED, t))]

    # -- time --
    def tick(self, now: float) -> list[Output]:
        if not self.home_written and self.home() is not None:
            self.home_written = True  # Copter::set_home writes it when the EKF first sets home
            self.write_home()
        out: list[Output] = []
        for t, up in self.uploads.items():
            if not up.receiving:
                continue
            if now - up.timelast_receive > AP_UPLOAD_TIMEOUT_S:
                up.receiving = False
                up.new_items = []
                out += [Say(WARNING, AP_TIMEOUT_TEXT[t]), Send(up.dest, Ack(OPERATION_CANCELLED, t))]
            elif now - up.timelast_request > AP_RESEND_S:
                up.timelast_request = now
                out.append(Send(up.dest, Request(up.request_i, t, is_int=False)))
        return out


def _ap_from_legacy(m: Item) -> Item | int:
    """``AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT``: x/y x 1e7 for position commands."""
    if m.command not in AP_LOCATION_COMMANDS:
        return replace(m, is_int=True, x=float(_trunc_i32(m.x)), y=float(_trunc_i32(m.y)))
    if not abs(m.x) <= 90:
        return INVALID_PARAM5_X
    if not abs(m.y) <= 180:
        return INVALID_PARAM6_Y
    return replace(m, is_int=True, x=float(_trunc_i32(m.x * 1e7)), y=float(_trunc_i32(m.y * 1e7)))


def _trunc_i32(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return max(-(2**31), min(2**31 - 1, math.trunc(value)))


def _lat_ok(x: float) -> bool:
    return abs(x) <= 90e7


def _lon_ok(y: float) -> bool:
    return abs(y) <= 180e7


def _ap_check_mission_item(m: Item) -> int:
    params = (m.param1, m.param2, m.param3, m.param4)
    nan_ok = {3} if m.command in AP_PARAM4_MAY_BE_NAN else ({2, 3} if m.command == MAV_CMD_NAV_VTOL_LAND else set())
    for i, p in enumerate(params):
        if math.isinf(p) or (math.isnan(p) and i not in nan_ok):
            return INVALID_PARAM1 + i  # sanity_check_params
    if m.command in (0, 1):
        return INVALID
    if m.command not in AP_MISSION_COMMANDS:
        return UNSUPPORTED
    if m.command in AP_LOCATION_COMMANDS:
        if not _lat_ok(m.x):
            return INVALID_PARAM5_X
        if not _lon_ok(m.y):
            return INVALID_PARAM6_Y
        if math.isnan(m.z) or abs(m.z) >= LOCATION_ALT_MAX_M:
            return INVALID_PARAM7
        if m.frame not in AP_LOCATION_FRAMES:
            return UNSUPPORTED_FRAME
    return ACCEPTED


def _ap_check_fence_item(m: Item) -> int:
    if m.frame not in AP_FENCE_FRAMES:
        return UNSUPPORTED_FRAME
    if m.command not in FENCE_COMMANDS:
        return UNSUPPORTED
    if m.command in POLYGON_COMMANDS and m.param1 > 255:
        return INVALID_PARAM1
    return ACCEPTED


def _ap_check_rally_item(m: Item) -> int:
    if m.command != MAV_CMD_NAV_RALLY_POINT:
        return UNSUPPORTED
    if not _lat_ok(m.x):
        return INVALID_PARAM5_X
    if not _lon_ok(m.y):
        return INVALID_PARAM6_Y
    if not -(2**15) <= m.z <= 2**15 - 1:
        return INVALID_PARAM7
    if m.frame not in AP_FENCE_FRAMES:
        return UNSUPPORTED_FRAME
    return ACCEPTED


def _ap_validate_fence(items: list[Item]) -> list[str]:
    """``AC_PolyFence_loader::write_fence``: the STATUSTEXTs of a refused fence, [] if valid."""
    expecting, left, count, seen_return = 0, 0, 0, False
    for item in items:
        c = item.command
        if c in POLYGON_COMMANDS:
            n = int(item.param1) if math.isfinite(item.param1) else 0
            if n < 3:
                return [f"Invalid vertex count ({n})", "Fence validation failed"]
            if left == 0:
                left, count, expecting = n, n, c
            elif c != expecting:
                return [f"Received incorrect vertex type (want={_ap_type(expecting)} got={_ap_type(c)})",
                        "Fence validation failed"]
            elif n != count:
                return [f"Unexpected vertex count want={count} got={n}", "Fence validation failed"]
            left -= 1
        else:
            if left:
                return [f"Received incorrect type (want={_ap_type(expecting)} got={_ap_type(c)})",
                        "Fence validation failed"]
            if c != 5000 and not item.param1 > 0:
                return ["Non-positive circle radius", "Fence validation failed"]
            if c == 5000:
                if seen_return:
                    return ["Multiple return points", "Fence validation failed"]
                seen_return = True
        if not (_lat_ok(item.x) and _lon_ok(item.y)):
            return ["Bad lat or lon", "Fence validation failed"]
    if left:
        return ["Incorrect item count", "Fence validation failed"]
    if _ap_fence_bytes(items) > AP_FENCE_STORAGE_BYTES:
        return ["Fence exceeds storage size"]
    return []


def _ap_type(command: int) -> int:
    """AC_PolyFenceType's number for a fence command (AC_PolyFence_loader.h)."""
    return {5001: 98, 5002: 97, 5003: 92, 5004: 93, 5000: 95}.get(command, 99)


def _ap_fence_bytes(items: list[Item]) -> int:
    """``fence_storage_space_required``."""
    total, i = 4, 0
    while i < len(items):
        c = items[i].command
        total += 1
        if c in POLYGON_COMMANDS:
            n = int(items[i].param1)
            total += 1 + 8 * n
            i += n - 1
        elif c == 5000:
            total += 8
        else:
            total += 12
        i += 1
    return total
