"""Telemetry stream scheduling (pure): which message is due when, and SET_MESSAGE_INTERVAL.

Rates are close to what PX4 sends on its onboard link, trimmed so that a hundred vehicles fit
in one process; MAVSDK raises or lowers them with SET_MESSAGE_INTERVAL as any client can.
"""

from __future__ import annotations

HEARTBEAT = 0
SYS_STATUS = 1
GPS_RAW_INT = 24
ATTITUDE = 30
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
VFR_HUD = 74
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245
NAMED_VALUE_FLOAT = 251

# message id -> default interval in seconds (None: only on request)
DEFAULT_INTERVALS: dict[int, float | None] = {
    HEARTBEAT: 1.0,
    SYS_STATUS: 0.5,
    GPS_RAW_INT: 1.0,
    ATTITUDE: 0.2,
    LOCAL_POSITION_NED: None,
    GLOBAL_POSITION_INT: 0.1,
    VFR_HUD: None,
    BATTERY_STATUS: 0.5,
    HOME_POSITION: 1.0,
    EXTENDED_SYS_STATE: 0.5,
    AUTOPILOT_VERSION: None,
}

MIN_INTERVAL_S = 0.01  # no stream faster than 100 Hz


class StreamSchedule:
    """Per-message intervals and next-due times for one vehicle."""

    def __init__(self, intervals: dict[int, float | None] | None = None, start: float = 0.0) -> None:
        self.defaults = dict(DEFAULT_INTERVALS if intervals is None else intervals)
        self.intervals = dict(self.defaults)
        # Stagger first sends so a fleet does not emit everything on the same tick.
        self._next = {mid: start for mid in self.intervals}

    def streamable(self, message_id: int) -> bool:
        return message_id in self.defaults

    def set_interval(self, message_id: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 disables, 0 restores the default."""
        if message_id not in self.defaults:
            return False
        if interval_us == -1:
            self.intervals[message_id] = None
        elif interval_us == 0:
            self.intervals[message_id] = self.defaults[message_id]
        elif interval_us > 0:
            self.intervals[message_id] = max(interval_us / 1e6, MIN_INTERVAL_S)
        else:
            return False
        self._next[message_id] = now
        return True

    def due(self, now: float) -> list[int]:
        """Message ids to send now; advances their next-due times."""
        out = []
        for mid, interval in self.intervals.items():
            if interval is None:
                continue
            nxt = self._next.get(mid, now)
            if now >= nxt:
                out.append(mid)
                # Keep cadence, but do not burst to catch up after a stall.
                nxt += interval
                self._next[mid] = nxt if nxt > now else now + interval
        return out
