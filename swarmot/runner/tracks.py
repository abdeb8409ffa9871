"""Tracks from a vehicle's own telemetry (.tlog), for runs without simulator ground truth.

`swarmot run --vehicles` flies vehicles the user runs (PX4 or ArduPilot SITL, real drones):
there is no simulator to ask where they really were, so Table I and the maps come from what
each vehicle reported on its link, recorded by its companion (`swarmot companion --tlog`).
The records have the simulator truth's shape (`sitl.truth`), so `report` and `maps` take
either: {"t", "east", "north", "up", "lat", "lon", "alt", "mode", "armed", "in_air",
"battery_pct"}, t in seconds since `t0_unix`, east/north/up metres in the mission's frame;
"mode" is the HEARTBEAT's custom_mode number and "mode_name" its name (the fence audit reports
what the autopilot switched to after a breach).

"up" is above the vehicle's home as it was on the ground, from the AMSL altitude: PX4
re-estimates its home altitude for two minutes after take-off and reports relative altitude
against the moving home, so on a real SIH flight a hover jumped 1-2 m in one sample.

Read with pymavlink: GLOBAL_POSITION_INT (position; altitudes), HEARTBEAT (armed;
custom mode), EXTENDED_SYS_STATE (landed state; without it, armed and above 0.5 m counts as in
the air), BATTERY_STATUS or SYS_STATUS (remaining %). A position of exactly 0, 0 is
ArduPilot's "no fix yet" and is skipped. Unreadable or missing files give an empty track.

Mode names are pymavlink's (`mavutil.mode_string_v10`): PX4 from custom_mode's main and sub
mode (`interpret_px4_mode`: "MISSION", "LOITER", "RTL", "LAND", ...), ArduPilot from the
number by vehicle type (`mode_mapping_acm` for a copter: 4 "GUIDED", 6 "RTL", 9 "LAND", ...),
so PX4's RTL and ArduCopter's RTL both read "RTL".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from swarmot.geo import GeoPoint, LocalFrame

MAV_MODE_FLAG_SAFETY_ARMED = 128
IN_AIR_STATES = (2, 3, 4)  # MAV_LANDED_STATE IN_AIR, TAKEOFF, LANDING
TYPES = ["GLOBAL_POSITION_INT", "HEARTBEAT", "EXTENDED_SYS_STATE", "BATTERY_STATUS", "SYS_STATUS"]


def track_from_tlog(path: Path, frame: LocalFrame, t0_unix: float) -> list[dict[str, Any]]:
    """One record per GLOBAL_POSITION_INT, with the vehicle state known at that moment."""
    from pymavlink import mavutil

    if not path.exists() or path.stat().st_size == 0:
        return []
    try:
        log = mavutil.mavlink_connection(str(path))
    except (OSError, ValueError):
        return []
    state: dict[str, Any] = {"armed": False, "mode": None, "mode_name": None, "landed_state": None,
                             "battery_pct": None}
    out: list[dict[str, Any]] = []
    try:
        while True:
            msg = log.recv_match(type=TYPES)
            if msg is None:
                break
            _apply(state, msg, out, frame, t0_unix)
    except Exception:  # noqa: BLE001 - a torn last packet ends the track, it does not fail the run
        pass
    finally:
        log.close()
    return out


def mode_name(heartbeat) -> str | None:
    """The flight mode a HEARTBEAT names, as pymavlink spells it (None: it cannot tell)."""
    from pymavlink import mavutil

    try:
        return str(mavutil.mode_string_v10(heartbeat))
    except (AttributeError, KeyError, TypeError, ValueError):
        return None


def _apply(state: dict[str, Any], msg, out: list[dict[str, Any]], frame: LocalFrame, t0: float) -> None:
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        if msg.get_srcComponent() == 1:  # the autopilot, not a camera or a gimbal
            state["armed"] = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
            state["mode"] = int(msg.custom_mode)
            state["mode_name"] = mode_name(msg)
    elif kind == "EXTENDED_SYS_STATE":
        state["landed_state"] = int(msg.landed_state)
    elif kind == "BATTERY_STATUS":
        if 0 <= msg.battery_remaining <= 100:
            state["battery_pct"] = float(msg.battery_remaining)
    elif kind == "SYS_STATUS":
        if state["battery_pct"] is None and 0 <= msg.battery_remaining <= 100:
            state["battery_pct"] = float(msg.battery_remaining)
    elif kind == "GLOBAL_POSITION_INT":
        if msg.lat == 0 and msg.lon == 0:
            return
        lat, lon, alt = msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0
        relative = msg.relative_alt / 1000.0
        east, north, _ = frame.to_enu(GeoPoint(lat, lon, alt))
        landed_state = state["landed_state"]
        in_air = landed_state in IN_AIR_STATES if landed_state else (state["armed"] and relative > 0.5)
        if not in_air or state.get("ground_amsl") is None:
            state["ground_amsl"] = alt - relative  # the home as it was on the ground (see below)
        up = alt - state["ground_amsl"]
        out.append({"t": round(msg._timestamp - t0, 3), "east": round(east, 3), "north": round(north, 3),
                    "up": round(up, 3), "lat": lat, "lon": lon, "alt": alt, "mode": state["mode"],
                    "mode_name": state["mode_name"], "armed": state["armed"], "in_air": bool(in_air),
                    "battery_pct": state["battery_pct"]})
