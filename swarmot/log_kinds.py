"""The companion log's record kinds: the one definition of every "kind" a companion writes.

A log is one JSON object per line, `{"t": unix seconds, "kind": KIND, ...}`
(`companion/journal.py` writes it, `companion/log_schema.py` reads its ARRIVED reports back).
The kinds live on the ground floor so that every reader imports them from here: the companion,
the runner, the drill's checker, the benchmarks, and `swarmot.audit`, a floor below the
companion (`tests/test_log_kinds.py` finds no kind written as a literal anywhere else).
"""

from __future__ import annotations

from enum import StrEnum


class LogKind(StrEnum):
    """Every record kind a companion writes. A `StrEnum`: a kind is its own JSON text and
    compares equal to it, so records read back from a file match without conversion."""

    # written by the process shell (`process.py`, `journal.py`)
    BOOT = "boot"  # a (re)start: the flight identity and what recovery found
    VEHICLE_CONNECTED = "vehicle_connected"
    FATAL = "fatal"  # no autopilot answered (exit 3)
    TIMEOUT = "timeout"  # --max-mission-time passed (exit 4)
    SIGNAL = "signal"
    STOPPING = "stopping"
    PEER_SEQUENCES = "peer_sequences"  # the replay guard's floor, for a restart
    FINAL_STATE = "final_state"
    EXIT = "exit"
    # the swarm: reports this drone sent or applied, and what its node concluded
    REPORT_SENT = "report_sent"
    REPORT_RECEIVED = "report_received"
    RESERVATION_LOST = "reservation_lost"
    PEER_SILENT = "peer_silent"
    SILENCE_REFUTED = "silence_refuted"
    CANNOT_REPORT = "cannot_report"
    OPERATOR_ORDER = "operator_order"  # an operator command (RETURN_ALL, LAND) obeyed: what the drone was doing
    CATCHING_UP = "catching_up"
    CAUGHT_UP = "caught_up"
    VIEW_STALE = "view_stale"
    VIEW_FRESH = "view_fresh"
    # the flight: phases, decisions, readings
    START = "start"
    STATE = "state"  # a phase change
    DECISION = "decision"
    READING = "reading"
    DROPOUT = "dropout"
    FINISHED = "finished"
    REJOIN = "rejoin"
    RESUME = "resume"
    BATTERY_SWAP = "battery_swap"
    BATTERY_FLAPPING = "battery_flapping"
    GROUNDED = "grounded"
    # the vehicle: readiness, commands and their answers, the link
    AUTOPILOT = "autopilot"
    AUTOPILOT_TEXT = "autopilot_text"
    PREFLIGHT_WAITING = "preflight_waiting"
    PREFLIGHT_READY = "preflight_ready"
    PREFLIGHT_FAILED = "preflight_failed"
    COMMAND = "command"
    COMMAND_RESULT = "command_result"
    COMMAND_REFUSED = "command_refused"
    COMMAND_GIVEN_UP = "command_given_up"
    VEHICLE_LINK = "vehicle_link"
    VEHICLE_UNREACHABLE = "vehicle_unreachable"
    # the geofence (`fence_guard.py`)
    FENCE_OUTSIDE = "fence_outside"  # waypoints of the mission outside its fence: never flown
    FENCE_HELD = "fence_held"  # the autopilot holds the fence (uploaded and read back)
    FENCE_REFUSED = "fence_refused"  # a goto outside the fence, not sent
    FENCE_BREACH = "fence_breach"  # the vehicle is outside: it leaves the swarm and returns
    REHEARSAL = "rehearsal"  # a fault this companion was told to play (--stray-waypoint)
    # separation (`separation.py`)
    SEPARATION = "separation"
    COLUMN_WAIT = "column_wait"
    COLUMN_CLEAR = "column_clear"


REPORT_KINDS = (LogKind.REPORT_SENT, LogKind.REPORT_RECEIVED)
# Records about this drone's own doing: the process fsyncs them before the next datagram or
# command leaves (what it said or did is on disk before anyone can know of it).
OWN_RECORDS = frozenset({LogKind.REPORT_SENT, LogKind.READING, LogKind.COMMAND, LogKind.DROPOUT, LogKind.FINISHED,
                         LogKind.REJOIN, LogKind.CANNOT_REPORT, LogKind.PREFLIGHT_FAILED, LogKind.COMMAND_GIVEN_UP,
                         LogKind.GROUNDED, LogKind.FENCE_REFUSED, LogKind.FENCE_BREACH})

__all__ = ["OWN_RECORDS", "REPORT_KINDS", "LogKind"]
