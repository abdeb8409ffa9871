"""Telemetry stream scheduling (pure): which message is due when.

A :class:`StreamSchedule` holds, per message id, the interval it is sent at (None: only on
request) and the "default" that SET_MESSAGE_INTERVAL 0 restores. Each personality fills it its
own way: PX4 streams a fixed set from boot (:mod:`sitl.px4.telemetry`), ArduCopter streams
nothing but HEARTBEAT until a client asks (:mod:`sitl.ardupilot.streams`).
"""

from __future__ import annotations

HEARTBEAT = 0
SYS_STATUS = 1
GPS_RAW_INT = 24
ATTITUDE = 30
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
VFR_HUD = 74
FENCE_STATUS = 162
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
EKF_STATUS_REPORT = 193  # ardupilotmega dialect
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245
NAMED_VALUE_FLOAT = 251
STATUSTEXT = 253

MIN_INTERVAL_S = 0.01  # no stream faster than 100 Hz


class StreamSchedule:
    """Per-message intervals and next-due times for one vehicle."""

    def __init__(self, intervals: dict[int, float | None], start: float = 0.0) -> None:
        self.defaults = dict(intervals)
        self.intervals = dict(self.defaults)
        self._next = {mid: start for mid in self.intervals}

    def streamable(self, message_id: int) -> bool:
        return message_id in self.defaults

    def set_interval(self, message_id: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 disables, 0 restores the default."""
        if message_id not in self.defaults:
            return False
        if interval_us == -1:
            self.put(message_id, None, now)
        elif interval_us == 0:
            self.restore(message_id, now)
        elif interval_us > 0:
            self.put(message_id, interval_us / 1e6, now)
        else:
            return False
        return True

    def put(self, message_id: int, interval_s: float | None, now: float) -> None:
        """Send ``message_id`` every ``interval_s`` seconds from now on (None: stop)."""
        self.intervals[message_id] = None if interval_s is None else max(interval_s, MIN_INTERVAL_S)
        self._next[message_id] = now

    def restore(self, message_id: int, now: float) -> None:
        self.put(message_id, self.defaults[message_id], now)

    def set_stream(self, message_id: int, interval_s: float | None, now: float) -> None:
        """Set both the interval and the default (a stream-rate change: REQUEST_DATA_STREAM)."""
        self.defaults[message_id] = interval_s
        self.put(message_id, interval_s, now)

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
