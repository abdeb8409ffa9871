"""What every personality's command handler takes and returns (pure: no pymavlink).

The endpoint turns COMMAND_LONG and COMMAND_INT into one :class:`CommandRequest` (positions
already in degrees, NaN where absent) and sends back whatever the personality's handler
returns: a MAV_RESULT for the COMMAND_ACK plus message ids to send to the requester at once
(REQUEST_MESSAGE and friends). The semantics live in :mod:`sitl.px4.commands` and
:mod:`sitl.ardupilot.commands`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sitl.multicopter import Result

MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_HOME = 179
MAV_CMD_DO_REPOSITION = 192
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
RELATIVE_FRAMES = (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


@dataclass(frozen=True)
class CommandRequest:
    """A command with positions normalised: lat/lon in degrees (NaN if absent), alt in m.

    ``is_int`` tells COMMAND_INT (which carries ``frame``) from COMMAND_LONG (which does not;
    each autopilot assumes its own frame for it)."""

    command: int
    p1: float = math.nan
    p2: float = math.nan
    p3: float = math.nan
    p4: float = math.nan
    lat: float = math.nan
    lon: float = math.nan
    alt: float = math.nan
    frame: int = MAV_FRAME_GLOBAL
    is_int: bool = False


@dataclass
class CommandOutcome:
    """``ack`` False: no COMMAND_ACK at all (PX4's Commander leaves a command it cannot parse
    unanswered, e.g. COMPONENT_ARM_DISARM with param1 2)."""

    result: Result
    send_now: list[int] = field(default_factory=list)
    ack: bool = True


def finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)
