"""An answer as a stable, comparable dict (pure): the fields that say what the autopilot decided.

Timestamps, sequence numbers, indexes, positions that drift and free text are dropped, so a
real autopilot's answer and the simulator's compare equal when they mean the same. Input is a
message as a plain dict (pymavlink's ``to_dict()``: field names plus ``mavpackettype``); no
answer within the timeout is ``{"type": None}``.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from typing import Any

NO_ANSWER: dict[str, Any] = {"type": None}

MAV_RESULT = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
              5: "IN_PROGRESS", 6: "CANCELLED", 7: "COMMAND_LONG_ONLY", 8: "COMMAND_INT_ONLY",
              9: "COMMAND_UNSUPPORTED_MAV_FRAME"}
MAV_MISSION_RESULT = {0: "ACCEPTED", 1: "ERROR", 2: "UNSUPPORTED_FRAME", 3: "UNSUPPORTED", 4: "NO_SPACE",
                      5: "INVALID", 6: "INVALID_PARAM1", 7: "INVALID_PARAM2", 8: "INVALID_PARAM3",
                      9: "INVALID_PARAM4", 10: "INVALID_PARAM5_X", 11: "INVALID_PARAM6_Y", 12: "INVALID_PARAM7",
                      13: "INVALID_SEQUENCE", 14: "DENIED", 15: "OPERATION_CANCELLED"}
MISSION_TYPE = {0: "mission", 1: "fence", 2: "rally", 255: "all"}
MAV_LANDED_STATE = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}
MAV_STATE = {0: "UNINIT", 1: "BOOT", 2: "CALIBRATING", 3: "STANDBY", 4: "ACTIVE", 5: "CRITICAL", 6: "EMERGENCY",
             7: "POWEROFF", 8: "FLIGHT_TERMINATION"}
SAFETY_ARMED = 128


def _name(table: Mapping[int, str], value: Any) -> str | int:
    return table.get(int(value), int(value)) if isinstance(value, int | float) and math.isfinite(value) else str(value)


def number(value: Any, digits: int = 6) -> float | int | str:
    """A float rounded to `digits` significant digits (float32 noise off); NaN/inf as strings."""
    if isinstance(value, bool) or isinstance(value, int):
        return int(value)
    if not isinstance(value, float):
        return str(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    if value == 0.0:
        return 0.0
    rounded = float(f"{value:.{digits}g}")
    return int(rounded) if rounded.is_integer() and abs(rounded) < 1e15 else rounded


def param_value(value: float, param_type: int) -> dict[str, Any]:
    """An integer parameter's value whichever way it travelled: PX4 copies the bytes into the
    float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE: 2 reads 2.8e-45), ArduPilot casts
    (2 reads 2.0). Which one, where it shows (a non-integral float), is kept as `encoding`."""
    if param_type not in (1, 2, 3, 4, 5, 6) or not math.isfinite(value) or value.is_integer():
        return {"value": number(value)}
    raw = struct.pack("<f", value)
    code = {1: "B", 2: "b", 3: "H", 4: "h", 5: "I", 6: "i"}[param_type]
    size = struct.calcsize(code)
    return {"value": int(struct.unpack("<" + code, raw[:size])[0]), "encoding": "bytewise"}


def _mission_type(msg: Mapping[str, Any]) -> str | int:
    return _name(MISSION_TYPE, msg.get("mission_type", 0))


def normalize(msg: Mapping[str, Any] | None) -> dict[str, Any]:
    """The comparable form of one answer message (see the module doc)."""
    if msg is None:
        return dict(NO_ANSWER)
    kind = str(msg.get("mavpackettype"))
    out: dict[str, Any] = {"type": kind}
    if kind == "COMMAND_ACK":
        out.update(command=int(msg["command"]), result=_name(MAV_RESULT, msg["result"]))
    elif kind == "MISSION_ACK":
        out.update(result=_name(MAV_MISSION_RESULT, msg["type"]), mission_type=_mission_type(msg))
    elif kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
        out.update(seq=int(msg["seq"]), mission_type=_mission_type(msg))
    elif kind == "MISSION_COUNT":
        out.update(count=int(msg["count"]), mission_type=_mission_type(msg))
    elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        out.update(seq=int(msg["seq"]), frame=int(msg["frame"]), command=int(msg["command"]),
                   x=number(msg["x"], 9), y=number(msg["y"], 9), z=number(msg["z"], 4),
                   params=[number(msg[f"param{i}"], 6) for i in range(1, 5)],
                   autocontinue=int(msg["autocontinue"]), mission_type=_mission_type(msg))
    elif kind == "PARAM_VALUE":
        out.update(param_id=str(msg["param_id"]), param_type=int(msg["param_type"]))
        out.update(param_value(float(msg["param_value"]), int(msg["param_type"])))
    elif kind == "HEARTBEAT":
        out.update(armed=bool(int(msg["base_mode"]) & SAFETY_ARMED), custom_mode=int(msg["custom_mode"]),
                   system_status=_name(MAV_STATE, msg["system_status"]))
    elif kind == "EXTENDED_SYS_STATE":
        out.update(landed_state=_name(MAV_LANDED_STATE, msg["landed_state"]))
    elif kind == "STATUSTEXT":
        out.update(severity=int(msg["severity"]), text=str(msg["text"]))
    return out


def unique(answers: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Distinct answers in first-seen order: how often an autopilot repeats itself is timing."""
    seen: list[dict[str, Any]] = []
    for a in answers:
        if a not in seen:
            seen.append(a)
    return seen


def contains(answer: Mapping[str, Any], want: Mapping[str, Any]) -> bool:
    """Whether every field of `want` has that value in `answer` (a setup step's success test)."""
    return all(answer.get(k) == v for k, v in want.items())


def jsonable(value: Any) -> Any:
    """A raw message (or list of them) as strict JSON: NaN and infinities as strings, bytes as hex."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, bytes | bytearray):
        return bytes(value).hex()
    return value


def unjson(value: Any) -> Any:
    """The inverse of :func:`jsonable` for numbers (a fixture's raw message back as a message dict)."""
    if isinstance(value, Mapping):
        return {str(k): unjson(v) for k, v in value.items()}
    if isinstance(value, list):
        return [unjson(v) for v in value]
    if value in ("NaN", "Infinity", "-Infinity"):
        return float(value.replace("Infinity", "inf"))
    return value
