"""ArduCopter's telemetry streams (pure): silent until a client asks.

ArduPilot groups messages into streams whose per-link rates are the MAVn_* parameters
(libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp ``all_stream_entries``); Copter's defaults
are all 0, so a link carries nothing but HEARTBEAT (and what a client requests) until
REQUEST_DATA_STREAM sets a group rate (GCS_Param.cpp ``handle_request_data_stream``: rate in
Hz, start_stop 0 stops, MAV_DATA_STREAM_ALL sets every group but PARAMS) or
SET_MESSAGE_INTERVAL sets one message (GCS_Common.cpp ``set_message_interval``: 0 restores the
group's current rate, -1 stops, under 1 ms is 1 ms, over 60 s is 60 s, a message without an
ArduPilot id is DENIED with "No ap_message for mavlink id (N)" in SITL, param3 other than 0 is
DENIED). Groups, with the messages this simulator builds:

- EXTENDED_STATUS (2): SYS_STATUS, GPS_RAW_INT, FENCE_STATUS (sent only while a fence is enabled,
  GCS_Fence.cpp ``send_fence_status``)
- POSITION (6): GLOBAL_POSITION_INT, LOCAL_POSITION_NED
- EXTRA1 (10): ATTITUDE
- EXTRA2 (11): VFR_HUD
- EXTRA3 (12): BATTERY_STATUS, EKF_STATUS_REPORT (ardupilotmega dialect; MAVSDK 4.1's
  ``set_rate_health`` sets its interval too, and fails if that is refused)
- RAW_SENSORS (1), RC_CHANNELS (3), RAW_CONTROLLER (4): nothing we build

EXTENDED_SYS_STATE, HOME_POSITION and AUTOPILOT_VERSION are in no group: only an interval or a
REQUEST_MESSAGE brings them (MAVSDK asks for EXTENDED_SYS_STATE at 1 Hz and HOME_POSITION
every 2 s until it arrives, so those work out of the box; SYS_STATUS and GLOBAL_POSITION_INT,
which its health and position need, do not).
"""

from __future__ import annotations

from sitl import streams
from sitl.ardupilot.params import LINK_PREFIX
from sitl.multicopter import Result
from sitl.params import ParamTable

MAV_DATA_STREAM_ALL = 0
GROUPS: dict[int, tuple[str, tuple[int, ...]]] = {
    1: ("RAW_SENS", ()),
    2: ("EXT_STAT", (streams.SYS_STATUS, streams.GPS_RAW_INT, streams.FENCE_STATUS)),
    3: ("RC_CHAN", ()),
    4: ("RAW_CTRL", ()),
    6: ("POSITION", (streams.GLOBAL_POSITION_INT, streams.LOCAL_POSITION_NED)),
    10: ("EXTRA1", (streams.ATTITUDE,)),
    11: ("EXTRA2", (streams.VFR_HUD,)),
    12: ("EXTRA3", (streams.BATTERY_STATUS, streams.EKF_STATUS_REPORT)),
}
UNGROUPED = (streams.EXTENDED_SYS_STATE, streams.HOME_POSITION, streams.AUTOPILOT_VERSION)
HEARTBEAT_INTERVAL_S = 1.0


def _interval(rate_hz: float) -> float | None:
    return 1.0 / rate_hz if rate_hz > 0 else None


def new_schedule(params: ParamTable, start: float, extra: dict[int, float | None]) -> streams.StreamSchedule:
    """The boot schedule: HEARTBEAT, ``extra`` (the payload sensor), and the MAVn_* group rates."""
    intervals: dict[int, float | None] = {streams.HEARTBEAT: HEARTBEAT_INTERVAL_S, **extra}
    for name, members in GROUPS.values():
        for mid in members:
            intervals[mid] = _interval(params[LINK_PREFIX + name])
    for mid in UNGROUPED:
        intervals[mid] = None
    return streams.StreamSchedule(intervals, start)


def request_data_stream(schedule: streams.StreamSchedule, params: ParamTable, stream_id: int,
                        rate_hz: int, start_stop: int, now: float) -> None:
    """REQUEST_DATA_STREAM: set a group's rate (and its MAVn_* parameter, unsaved)."""
    if start_stop not in (0, 1):
        return
    rate = rate_hz if start_stop == 1 else 0
    ids = list(GROUPS) if stream_id == MAV_DATA_STREAM_ALL else [stream_id] if stream_id in GROUPS else []
    for sid in ids:
        name, members = GROUPS[sid]
        params.set(LINK_PREFIX + name, rate)
        for mid in members:
            schedule.set_stream(mid, _interval(rate), now)


def message_interval_result(schedule: streams.StreamSchedule, message_id: float, interval_us: float,
                            param3: float, now: float) -> tuple[Result, str | None]:
    """SET_MESSAGE_INTERVAL: (MAV_RESULT, SITL's STATUSTEXT or None)."""
    if param3 != 0:
        return Result.DENIED, None
    mid = int(message_id)
    if mid not in schedule.defaults:
        return Result.DENIED, f"No ap_message for mavlink id ({mid})"
    interval_us = int(interval_us)
    if interval_us == 0:
        schedule.restore(mid, now)
    elif interval_us == -1:
        schedule.put(mid, None, now)
    elif interval_us < 0:
        return Result.DENIED, None
    else:
        schedule.put(mid, min(max(interval_us, 1000), 60_000_000) / 1e6, now)
    return Result.ACCEPTED, None
