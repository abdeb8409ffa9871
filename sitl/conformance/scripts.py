"""The conformance scripts as data (pure): what to send in each phase and which answer to wait for.

The same scripts drive a real autopilot (``record``) and our simulator (``replay``), so the two
answer lists line up step by step. A script is a list of steps; a step sends one MAVLink
message (or none) and waits for an answer (the first matching message, every distinct matching
message for a while, or a condition on the telemetry). Setup steps drive the vehicle into the
script's phase (arm, take off, RTL, ...): they are retried until their answer is the one that
reaches the phase, and if it never comes the rest of the script is skipped (the fixture says so).
Their answers are recorded too: arming and taking off are exchanges like any other.

Scripts run in one session, in :func:`scripts_for`'s order, each starting where the previous
one left the vehicle: on the ground disarmed (ground_disarmed, params, bad_values,
mission_protocol), armed, climbing, in the air, returning, landed, and then the companion's
own flight from arming to landing (companion_flight).

Coordinates are built from the context's home (the fixture's header), never from what a vehicle
reports, so a replay sends exactly the requests that were recorded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

PX4 = "px4"
ARDUPILOT = "ardupilot"
AUTOPILOTS = (PX4, ARDUPILOT)

GROUND_DISARMED = "ground_disarmed"
ARMED = "armed"
CLIMBING = "climbing"
IN_AIR = "in_air"
RETURNING = "returning"
LANDED = "landed"
PHASES = (GROUND_DISARMED, ARMED, CLIMBING, IN_AIR, RETURNING, LANDED)

# MAVLink numbers (common.xml); the package stays free of the simulator's own tables on purpose.
NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_SET_MODE = 176
DO_CHANGE_SPEED = 178
DO_REPOSITION = 192
COMPONENT_ARM_DISARM = 400
GET_HOME_POSITION = 410
SET_MESSAGE_INTERVAL = 511
REQUEST_MESSAGE = 512
REQUEST_AUTOPILOT_CAPABILITIES = 520
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
NAV_FENCE_CIRCLE_INCLUSION = 5003
NAV_RALLY_POINT = 5100
UNKNOWN_COMMAND = 31999  # in no dialect's MAV_CMD

FRAME_GLOBAL = 0
FRAME_LOCAL_NED = 1
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

MISSION = 0
FENCE = 1
RALLY = 2
MISSION_TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}
MISSION_OPERATION_CANCELLED = 24

MSG_SYS_STATUS = 1
MSG_ATTITUDE = 30
MSG_GLOBAL_POSITION_INT = 33
MSG_BATTERY_STATUS = 147
MSG_AUTOPILOT_VERSION = 148
MSG_EXTENDED_SYS_STATE = 245
MSG_HOME_POSITION = 242
MSG_UNKNOWN = 9999  # no such message

PARAM_TYPE_INT32 = 6
PARAM_TYPE_REAL32 = 9

PX4_CUSTOM_MAIN_MODE_AUTO = 4
PX4_CUSTOM_SUB_MODE_AUTO_LOITER = 3
ARDUCOPTER_GUIDED = 4
CUSTOM_MODE_ENABLED = 1
FORCE_DISARM_MAGIC = 21196.0

INT32_MAX = 2**31 - 1  # COMMAND_INT's "x/y not set"
NAN = math.nan

MISSION_ANSWERS = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
READBACK_ANSWERS = ("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK")

Value = float | int | str
WaitKind = Literal["armed", "disarmed", "alt_above", "seconds", "state"]


@dataclass(frozen=True)
class Send:
    """One MAVLink message: its type (pymavlink's name) and every field."""

    type: str
    fields: Mapping[str, Value]


@dataclass(frozen=True)
class Expect:
    """The answer to wait for: one of `types` whose raw fields equal `match`.

    `collect_s` > 0 listens that long and keeps every distinct answer (how an autopilot retries
    or gives up, without the timing); otherwise the first match within `timeout_s` counts."""

    types: tuple[str, ...]
    match: Mapping[str, Value] = field(default_factory=dict)
    timeout_s: float = 3.0
    collect_s: float = 0.0


@dataclass(frozen=True)
class Wait:
    """A condition on the vehicle's telemetry: armed, disarmed, above `value` m over home, `value`
    seconds passed, or "state" (the next HEARTBEAT and EXTENDED_SYS_STATE, as they are)."""

    kind: WaitKind
    value: float = 0.0
    timeout_s: float = 10.0


@dataclass(frozen=True)
class Step:
    """One exchange. A setup step (`want` set) is retried up to `attempts` times, `retry_s`
    apart, until its normalized answer contains `want`; if it never does, the script stops."""

    name: str
    phase: str
    send: Send | None = None
    expect: Expect | None = None
    wait: Wait | None = None
    want: Mapping[str, Value | bool | None] | None = None
    attempts: int = 1
    retry_s: float = 2.0

    @property
    def setup(self) -> bool:
        return self.want is not None


@dataclass(frozen=True)
class Script:
    name: str
    steps: tuple[Step, ...]

    @property
    def phases(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s.phase for s in self.steps))


@dataclass(frozen=True)
class Context:
    """What the scripts are built from: the autopilot, its system id and the home (AMSL)."""

    autopilot: str
    home_lat: float
    home_lon: float
    home_alt: float
    sysid: int = 1
    compid: int = 1

    def offset(self, north_m: float, east_m: float) -> tuple[float, float]:
        """Lat, lon `north_m` / `east_m` from home (flat earth: metres near home)."""
        lat = self.home_lat + north_m / 111_320.0
        lon = self.home_lon + east_m / (111_320.0 * math.cos(math.radians(self.home_lat)))
        return lat, lon

    def offset_e7(self, north_m: float, east_m: float) -> tuple[int, int]:
        lat, lon = self.offset(north_m, east_m)
        return int(round(lat * 1e7)), int(round(lon * 1e7))


# --- step builders -----------------------------------------------------------------------------

ACCEPTED: Mapping[str, Value] = {"result": "ACCEPTED"}


def command_long(ctx: Context, phase: str, name: str, command: int, *params: float, timeout_s: float = 3.0,
                 want: Mapping[str, Value | bool | None] | None = None, attempts: int = 1,
                 retry_s: float = 2.0) -> Step:
    """COMMAND_LONG -> its COMMAND_ACK (params not given are 0, as MAVLink's default)."""
    p = [*params, *[0.0] * (7 - len(params))]
    fields: dict[str, Value] = {"target_system": ctx.sysid, "target_component": ctx.compid, "command": command,
                                "confirmation": 0, **{f"param{i + 1}": float(v) for i, v in enumerate(p)}}
    return Step(name, phase, Send("COMMAND_LONG", fields), Expect(("COMMAND_ACK",), {"command": command}, timeout_s),
                want=want, attempts=attempts, retry_s=retry_s)


def command_int(ctx: Context, phase: str, name: str, command: int, frame: int, p1: float = 0.0, p2: float = 0.0,
                p3: float = 0.0, p4: float = 0.0, x: int = 0, y: int = 0, z: float = 0.0, timeout_s: float = 3.0,
                want: Mapping[str, Value | bool | None] | None = None) -> Step:
    """COMMAND_INT -> its COMMAND_ACK."""
    fields: dict[str, Value] = {"target_system": ctx.sysid, "target_component": ctx.compid, "frame": frame,
                                "command": command, "current": 0, "autocontinue": 0, "param1": float(p1),
                                "param2": float(p2), "param3": float(p3), "param4": float(p4), "x": x, "y": y,
                                "z": float(z)}
    return Step(name, phase, Send("COMMAND_INT", fields), Expect(("COMMAND_ACK",), {"command": command}, timeout_s),
                want=want)


def message_interval(ctx: Context, phase: str, name: str, message_id: float, interval_us: float,
                     p3: float = 0.0, p7: float = 0.0) -> Step:
    return command_long(ctx, phase, name, SET_MESSAGE_INTERVAL, message_id, interval_us, p3, 0.0, 0.0, 0.0, p7)


def param_read(ctx: Context, phase: str, param_id: str, timeout_s: float = 3.0) -> Step:
    """PARAM_REQUEST_READ by name -> its PARAM_VALUE (none: no such parameter)."""
    fields: dict[str, Value] = {"target_system": ctx.sysid, "target_component": ctx.compid, "param_id": param_id,
                                "param_index": -1}
    return Step(f"param read {param_id}", phase, Send("PARAM_REQUEST_READ", fields),
                Expect(("PARAM_VALUE",), {"param_id": param_id}, timeout_s))


def param_set(ctx: Context, phase: str, param_id: str, value: float, param_type: int = PARAM_TYPE_REAL32,
              name: str | None = None, timeout_s: float = 3.0) -> Step:
    """PARAM_SET -> the PARAM_VALUE that echoes it (none: refused or unknown)."""
    fields: dict[str, Value] = {"target_system": ctx.sysid, "target_component": ctx.compid, "param_id": param_id,
                                "param_value": float(value), "param_type": param_type}
    return Step(name or f"param set {param_id}={value:g}", phase, Send("PARAM_SET", fields),
                Expect(("PARAM_VALUE",), {"param_id": param_id}, timeout_s))


def wait(phase: str, name: str, kind: WaitKind, value: float = 0.0, timeout_s: float = 10.0,
         setup: bool = True) -> Step:
    return Step(name, phase, wait=Wait(kind, value, timeout_s), want={"reached": True} if setup else None)


def state(phase: str) -> Step:
    """The vehicle's own account of the phase: armed bit, custom mode, system status, landed state."""
    return Step(f"state in {phase}", phase, wait=Wait("state", 0.0, 5.0))


def guided_mode(ctx: Context, phase: str, name: str = "set mode hold/guided",
                want: Mapping[str, Value | bool | None] | None = None, attempts: int = 1) -> Step:
    """DO_SET_MODE into the mode a companion flies in: PX4 Hold (AUTO.LOITER), ArduCopter GUIDED."""
    if ctx.autopilot == PX4:
        return command_long(ctx, phase, name, DO_SET_MODE, CUSTOM_MODE_ENABLED, PX4_CUSTOM_MAIN_MODE_AUTO,
                            PX4_CUSTOM_SUB_MODE_AUTO_LOITER, want=want, attempts=attempts)
    return command_long(ctx, phase, name, DO_SET_MODE, CUSTOM_MODE_ENABLED, ARDUCOPTER_GUIDED, want=want,
                        attempts=attempts)


def arm(ctx: Context, phase: str, name: str = "arm", setup: bool = True) -> Step:
    """Arm; as setup, retried for up to 3 minutes (ArduCopter's pre-arm checks wait for the EKF)."""
    return command_long(ctx, phase, name, COMPONENT_ARM_DISARM, 1.0, want=ACCEPTED if setup else None,
                        attempts=90 if setup else 1, retry_s=2.0)


def disarm(ctx: Context, phase: str, name: str = "disarm", force: bool = False) -> Step:
    return command_long(ctx, phase, name, COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM_MAGIC if force else 0.0)


def takeoff(ctx: Context, phase: str, altitude_m: float, name: str = "take-off",
            want: Mapping[str, Value | bool | None] | None = None, attempts: int = 1) -> Step:
    """NAV_TAKEOFF as MAVSDK sends it: PX4 climbs to MIS_TAKEOFF_ALT (param7 NaN), ArduCopter to
    param7 metres above home."""
    if ctx.autopilot == PX4:
        return command_long(ctx, phase, name, NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN, want=want,
                            attempts=attempts)
    return command_long(ctx, phase, name, NAV_TAKEOFF, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, altitude_m, want=want,
                        attempts=attempts)


def reposition_int(ctx: Context, phase: str, name: str, frame: int, north_m: float, alt_m: float,
                   speed: float = -1.0) -> Step:
    """DO_REPOSITION as COMMAND_INT to `north_m` from home, `alt_m` in the frame's own datum
    (relative frames: above home; the others: AMSL)."""
    x, y = ctx.offset_e7(north_m, 0.0)
    relative = frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_GLOBAL_TERRAIN_ALT_INT)
    z = alt_m if relative else ctx.home_alt + alt_m
    return command_int(ctx, phase, name, DO_REPOSITION, frame, speed, 1.0, 0.0, NAN, x, y, z)


def mission_msg(ctx: Context, kind: str, **fields: Value) -> Send:
    return Send(kind, {"target_system": ctx.sysid, "target_component": ctx.compid, **fields})


def mission_item(ctx: Context, seq: int, mission_type: int, command: int, frame: int, x: int, y: int, z: float,
                 p1: float = 0.0, p2: float = 0.0, p3: float = 0.0, p4: float = 0.0) -> Send:
    return mission_msg(ctx, "MISSION_ITEM_INT", seq=seq, frame=frame, command=command, current=0, autocontinue=1,
                       param1=float(p1), param2=float(p2), param3=float(p3), param4=float(p4), x=x, y=y,
                       z=float(z), mission_type=mission_type)


def mission_step(phase: str, name: str, send: Send | None, types: tuple[str, ...], mission_type: int,
                 timeout_s: float = 3.0, collect_s: float = 0.0) -> Step:
    return Step(name, phase, send, Expect(types, {"mission_type": mission_type}, timeout_s, collect_s))


def upload(ctx: Context, phase: str, label: str, mission_type: int, items: list[Send]) -> list[Step]:
    """MISSION_COUNT, then each item as the autopilot asks for it (the last answered by MISSION_ACK)."""
    steps = [mission_step(phase, f"{label}: count {len(items)}",
                          mission_msg(ctx, "MISSION_COUNT", count=len(items), mission_type=mission_type),
                          MISSION_ANSWERS, mission_type)]
    for item in items:
        steps.append(mission_step(phase, f"{label}: item {item.fields['seq']}", item, MISSION_ANSWERS, mission_type))
    return steps


def read_back(ctx: Context, phase: str, label: str, mission_type: int, count: int) -> list[Step]:
    """MISSION_REQUEST_LIST, each MISSION_REQUEST_INT, the closing MISSION_ACK (no answer expected)."""
    steps = [mission_step(phase, f"{label}: request list", mission_msg(ctx, "MISSION_REQUEST_LIST",
                          mission_type=mission_type), ("MISSION_COUNT", "MISSION_ACK"), mission_type)]
    for seq in range(count):
        steps.append(mission_step(phase, f"{label}: request item {seq}",
                                  mission_msg(ctx, "MISSION_REQUEST_INT", seq=seq, mission_type=mission_type),
                                  READBACK_ANSWERS, mission_type))
    steps.append(mission_step(phase, f"{label}: ack the read-back",
                              mission_msg(ctx, "MISSION_ACK", type=0, mission_type=mission_type),
                              (*MISSION_ANSWERS, "MISSION_COUNT"), mission_type, timeout_s=1.5))
    return steps


def clear(ctx: Context, phase: str, label: str, mission_type: int, when: str = "") -> Step:
    return mission_step(phase, f"{label}: clear all{when}",
                        mission_msg(ctx, "MISSION_CLEAR_ALL", mission_type=mission_type), ("MISSION_ACK",),
                        mission_type)


# --- the scripts -------------------------------------------------------------------------------


def _non_finite(step: Step) -> bool:
    return step.send is not None and any(isinstance(v, float) and not math.isfinite(v)
                                         for k, v in step.send.fields.items()
                                         if k not in ("param4",) or step.send.type == "MISSION_ITEM_INT")


def keeps(ctx: Context, step: Step) -> bool:
    """Whether the autopilot's SITL survives the step. ArduCopter SITL traps floating-point
    exceptions (a NaN or infinity converted to an integer aborts the process: "ERROR: Floating
    point exception - aborting", seen with SET_MESSAGE_INTERVAL param1 NaN; a flight controller
    has no such trap), so NaN/inf in commands and mission items is probed on PX4 only. NaN yaw
    (param4, "unchanged") and PARAM_SET values (ArduPilot checks them) stay."""
    if ctx.autopilot != ARDUPILOT or step.send is None or step.send.type == "PARAM_SET":
        return True
    if step.send.type == "COMMAND_LONG" and step.send.fields.get("command") in (NAV_LAND, NAV_TAKEOFF):
        return True  # MAVSDK's own NaNs in unused params, which ArduCopter ignores
    return not _non_finite(step)


def ground_disarmed(ctx: Context) -> Script:
    """Boot to armable: home, message intervals, capability requests, commands refused or not."""
    ph = GROUND_DISARMED
    px4 = ctx.autopilot == PX4
    home = command_long(ctx, ph, "wait for HOME_POSITION", REQUEST_MESSAGE, MSG_HOME_POSITION)
    assert home.send is not None
    steps = [Step("wait for HOME_POSITION", ph, home.send, Expect(("HOME_POSITION",), {}, 2.0),
                  want={"type": "HOME_POSITION"}, attempts=60, retry_s=2.0)]
    steps += [
        message_interval(ctx, ph, "interval GLOBAL_POSITION_INT 5 Hz", MSG_GLOBAL_POSITION_INT, 200_000),
        message_interval(ctx, ph, "interval EXTENDED_SYS_STATE 2 Hz", MSG_EXTENDED_SYS_STATE, 500_000),
        message_interval(ctx, ph, "interval SYS_STATUS 1 Hz", MSG_SYS_STATUS, 1_000_000),
        message_interval(ctx, ph, "interval BATTERY_STATUS 1 Hz", MSG_BATTERY_STATUS, 1_000_000),
        message_interval(ctx, ph, "interval ATTITUDE off", MSG_ATTITUDE, -1),
        message_interval(ctx, ph, "interval ATTITUDE default", MSG_ATTITUDE, 0),
        message_interval(ctx, ph, "interval ATTITUDE off again", MSG_ATTITUDE, -1),
        command_long(ctx, ph, "request AUTOPILOT_VERSION", REQUEST_MESSAGE, MSG_AUTOPILOT_VERSION),
        command_long(ctx, ph, "request autopilot capabilities", REQUEST_AUTOPILOT_CAPABILITIES, 1.0),
        command_long(ctx, ph, "get home position", GET_HOME_POSITION),
        state(ph),
        command_long(ctx, ph, "disarm while disarmed", COMPONENT_ARM_DISARM, 0.0),
        takeoff(ctx, ph, 20.0, "take-off while disarmed"),
        reposition_int(ctx, ph, "reposition GLOBAL_INT while disarmed", FRAME_GLOBAL_INT, 20.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL_RELATIVE_ALT_INT while disarmed", FRAME_GLOBAL_RELATIVE_ALT_INT,
                       20.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL while disarmed", FRAME_GLOBAL, 20.0, 20.0),
        command_long(ctx, ph, "change speed while disarmed", DO_CHANGE_SPEED, 1.0, 5.0, -1.0),
        command_long(ctx, ph, "return to launch while disarmed", NAV_RETURN_TO_LAUNCH),
        command_long(ctx, ph, "land while disarmed", NAV_LAND, 0.0, 0.0, 0.0, NAN, NAN, NAN, NAN),
        guided_mode(ctx, ph, "set mode hold/guided while disarmed"),
        wait(ph, "state after the commands", "state", timeout_s=5.0, setup=False),
    ]
    if px4:
        steps.append(message_interval(ctx, ph, "interval HIGHRES_IMU off (PX4 onboard stream)", 105, -1))
    return Script("ground_disarmed", tuple(steps))


def params(ctx: Context) -> Script:
    """Parameters the companion and a fence need, read by name, and PARAM_SET of real and bogus ones."""
    ph = GROUND_DISARMED
    if ctx.autopilot == PX4:
        names = ["GF_ACTION", "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT",
                 "MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "MPC_LAND_SPEED", "NAV_ACC_RAD", "COM_DISARM_LAND",
                 "COM_DISARM_PRFLT", "MAV_SYS_ID", "BAT_LOW_THR", "COM_LOW_BAT_ACT", "SIM_BAT_MIN_PCT",
                 "NO_SUCH_PARAM"]
        sets = [param_set(ctx, ph, "RTL_RETURN_ALT", 20.0), param_set(ctx, ph, "MIS_TAKEOFF_ALT", 20.0),
                param_set(ctx, ph, "COM_LOW_BAT_ACT", 0, PARAM_TYPE_INT32),
                param_set(ctx, ph, "NO_SUCH_PARAM", 1.0, name="param set of an unknown name")]
    else:
        names = ["FENCE_ENABLE", "FENCE_TYPE", "FENCE_ACTION", "FENCE_RADIUS", "FENCE_ALT_MAX", "RTL_ALT",
                 "RTL_ALT_M", "WPNAV_SPEED", "WP_SPD", "LAND_SPEED", "LAND_SPD_MS", "RTL_LOIT_TIME",
                 "DISARM_DELAY", "SYSID_THISMAV", "MAV_SYSID", "BATT_CAPACITY", "BATT_FS_LOW_ACT", "NO_SUCH_PARAM"]
        sets = [param_set(ctx, ph, "RTL_ALT", 2000.0), param_set(ctx, ph, "RTL_ALT_M", 20.0),
                param_set(ctx, ph, "RTL_LOIT_TIME", 1000.0),
                param_set(ctx, ph, "NO_SUCH_PARAM", 1.0, name="param set of an unknown name")]
    return Script("params", (*[param_read(ctx, ph, n) for n in names], *sets))


def bad_values(ctx: Context) -> Script:
    """NaN, infinity, out-of-range and unused params, on the ground (nothing here can fly)."""
    ph = GROUND_DISARMED
    x, y = ctx.offset_e7(20.0, 0.0)
    inf = math.inf
    speed_param = "MPC_XY_CRUISE" if ctx.autopilot == PX4 else "LAND_SPEED"
    steps = [
        message_interval(ctx, ph, "interval of message NaN", NAN, 200_000),
        message_interval(ctx, ph, "interval NaN", MSG_GLOBAL_POSITION_INT, NAN),
        message_interval(ctx, ph, "interval of an unknown message", MSG_UNKNOWN, 200_000),
        message_interval(ctx, ph, "interval with param3 set", MSG_GLOBAL_POSITION_INT, 200_000, p3=1.0),
        message_interval(ctx, ph, "interval with response target 1", MSG_GLOBAL_POSITION_INT, 200_000, p7=1.0),
        command_long(ctx, ph, "request message NaN", REQUEST_MESSAGE, NAN),
        command_long(ctx, ph, "request an unknown message", REQUEST_MESSAGE, MSG_UNKNOWN),
        command_long(ctx, ph, "request message with unused param6", REQUEST_MESSAGE, MSG_HOME_POSITION, 0, 0, 0, 0,
                     1.0),
        command_long(ctx, ph, "get home position with unused param1", GET_HOME_POSITION, 1.0),
        command_long(ctx, ph, "change speed NaN", DO_CHANGE_SPEED, 1.0, NAN, -1.0),
        command_long(ctx, ph, "change speed inf", DO_CHANGE_SPEED, 1.0, inf, -1.0),
        command_long(ctx, ph, "change speed negative", DO_CHANGE_SPEED, 1.0, -5.0, -1.0),
        command_long(ctx, ph, "change speed with unused param4", DO_CHANGE_SPEED, 1.0, 5.0, -1.0, 1.0),
        command_long(ctx, ph, "set mode NaN", DO_SET_MODE, NAN, NAN),
        command_long(ctx, ph, "set mode unknown custom mode", DO_SET_MODE, CUSTOM_MODE_ENABLED, 99.0),
        command_long(ctx, ph, "arm with param1 2", COMPONENT_ARM_DISARM, 2.0),
        command_long(ctx, ph, "arm with param1 NaN", COMPONENT_ARM_DISARM, NAN),
        command_long(ctx, ph, "unknown command", UNKNOWN_COMMAND),
        command_int(ctx, ph, "reposition latitude out of range", DO_REPOSITION, FRAME_GLOBAL_INT, -1.0, 1.0, 0.0,
                    NAN, 950_000_000, y, ctx.home_alt + 20.0),
        command_int(ctx, ph, "reposition altitude NaN", DO_REPOSITION, FRAME_GLOBAL_INT, -1.0, 1.0, 0.0, NAN, x, y,
                    NAN),
        command_int(ctx, ph, "reposition altitude inf", DO_REPOSITION, FRAME_GLOBAL_INT, -1.0, 1.0, 0.0, NAN, x, y,
                    inf),
        command_int(ctx, ph, "reposition in LOCAL_NED", DO_REPOSITION, FRAME_LOCAL_NED, -1.0, 1.0, 0.0, NAN, 0, 0,
                    -20.0),
        command_long(ctx, ph, "reposition as COMMAND_LONG with lat NaN", DO_REPOSITION, -1.0, 1.0, 0.0, NAN, NAN, NAN,
                     ctx.home_alt + 20.0),
        param_set(ctx, ph, speed_param, NAN, name=f"param set {speed_param}=NaN"),
        param_set(ctx, ph, speed_param, inf, name=f"param set {speed_param}=inf"),
        param_set(ctx, ph, speed_param, 1e6, name=f"param set {speed_param} out of range"),
        param_read(ctx, ph, speed_param),
        param_set(ctx, ph, speed_param, 5.0 if ctx.autopilot == PX4 else 50.0,
                  name=f"param set {speed_param} back to its default"),
    ]
    return Script("bad_values", tuple(s for s in steps if keeps(ctx, s)))


def mission_protocol(ctx: Context) -> Script:
    """Fence, mission and rally: upload, read back, clear; then malformed items, a wrong count and
    an upload left hanging (what the autopilot sends until it gives up)."""
    ph = GROUND_DISARMED
    a = 300.0
    corners = [ctx.offset_e7(n, e) for n, e in ((a, a), (a, -a), (-a, -a), (-a, a))]
    hx, hy = ctx.offset_e7(0.0, 0.0)
    fence = [mission_item(ctx, i, FENCE, NAV_FENCE_POLYGON_VERTEX_INCLUSION, FRAME_GLOBAL_INT, cx, cy, 0.0, p1=4)
             for i, (cx, cy) in enumerate(corners)]
    fence.append(mission_item(ctx, 4, FENCE, NAV_FENCE_CIRCLE_INCLUSION, FRAME_GLOBAL_INT, hx, hy, 0.0, p1=500.0))
    w1, w2 = ctx.offset_e7(100.0, 0.0), ctx.offset_e7(100.0, 100.0)
    mission = [mission_item(ctx, 0, MISSION, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, *w1, 20.0),
               mission_item(ctx, 1, MISSION, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, *w2, 20.0)]
    rx, ry = ctx.offset_e7(-50.0, 50.0)
    rally = [mission_item(ctx, 0, RALLY, NAV_RALLY_POINT, FRAME_GLOBAL_RELATIVE_ALT_INT, rx, ry, 15.0)]
    steps: list[Step] = [clear(ctx, ph, "fence", FENCE, " before the upload")]
    steps += upload(ctx, ph, "fence", FENCE, fence)
    steps += read_back(ctx, ph, "fence", FENCE, len(fence))
    steps.append(clear(ctx, ph, "fence", FENCE))
    steps.append(mission_step(ph, "fence: request list after clear",
                              mission_msg(ctx, "MISSION_REQUEST_LIST", mission_type=FENCE),
                              ("MISSION_COUNT", "MISSION_ACK"), FENCE))
    # MAVSDK acks an empty list (count 0); PX4 waits for that ack before it takes the next transfer
    steps.append(mission_step(ph, "fence: ack the empty list", mission_msg(ctx, "MISSION_ACK", type=0,
                              mission_type=FENCE), (*MISSION_ANSWERS, "MISSION_COUNT"), FENCE, timeout_s=1.5))
    steps += upload(ctx, ph, "mission", MISSION, mission)
    steps += read_back(ctx, ph, "mission", MISSION, len(mission))
    steps.append(mission_step(ph, "mission: request item beyond the count",
                              mission_msg(ctx, "MISSION_REQUEST_INT", seq=5, mission_type=MISSION),
                              READBACK_ANSWERS, MISSION))
    steps.append(clear(ctx, ph, "mission", MISSION))
    steps += upload(ctx, ph, "rally", RALLY, rally)
    steps += read_back(ctx, ph, "rally", RALLY, len(rally))
    steps.append(clear(ctx, ph, "rally", RALLY))
    # malformed items: each a one-item upload whose item is wrong, then a cancel
    bad = {
        "wrong seq": mission_item(ctx, 1, MISSION, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, *w1, 20.0),
        "bad frame": mission_item(ctx, 0, MISSION, NAV_WAYPOINT, 99, *w1, 20.0),
        "unknown command": mission_item(ctx, 0, MISSION, UNKNOWN_COMMAND, FRAME_GLOBAL_RELATIVE_ALT_INT, *w1, 20.0),
        "altitude NaN": mission_item(ctx, 0, MISSION, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT, *w1, NAN),
        "latitude out of range": mission_item(ctx, 0, MISSION, NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              950_000_000, w1[1], 20.0),
        "fence vertex count 2": mission_item(ctx, 0, FENCE, NAV_FENCE_POLYGON_VERTEX_INCLUSION, FRAME_GLOBAL_INT,
                                             *corners[0], 0.0, p1=2),
    }
    if ctx.autopilot == ARDUPILOT:
        del bad["altitude NaN"]  # see keeps(): ArduCopter SITL aborts on a NaN it converts
    for label, item in bad.items():
        mt = int(item.fields["mission_type"])
        steps.append(mission_step(ph, f"malformed {label}: count 1",
                                  mission_msg(ctx, "MISSION_COUNT", count=1, mission_type=mt),
                                  MISSION_ANSWERS, mt))
        steps.append(mission_step(ph, f"malformed {label}: the item", item, MISSION_ANSWERS, mt, collect_s=2.0))
        steps.append(mission_step(ph, f"malformed {label}: cancel",
                                  mission_msg(ctx, "MISSION_ACK", type=MISSION_OPERATION_CANCELLED, mission_type=mt,
                                              ), MISSION_ANSWERS, mt, timeout_s=1.5))
    steps.append(mission_step(ph, "wrong count: 65000 mission items",
                              mission_msg(ctx, "MISSION_COUNT", count=65000, mission_type=MISSION),
                              MISSION_ANSWERS, MISSION))
    steps.append(mission_step(ph, "wrong count: cancel",
                              mission_msg(ctx, "MISSION_ACK", type=MISSION_OPERATION_CANCELLED, mission_type=MISSION,
                                          ), MISSION_ANSWERS, MISSION, timeout_s=1.5))
    steps.append(mission_step(ph, "wrong count: 0 rally points (a clear)",
                              mission_msg(ctx, "MISSION_COUNT", count=0, mission_type=RALLY),
                              MISSION_ANSWERS, RALLY))
    steps.append(mission_step(ph, "timeout: count 3, never an item (every answer for 15 s)",
                              mission_msg(ctx, "MISSION_COUNT", count=3, mission_type=MISSION),
                              MISSION_ANSWERS, MISSION, collect_s=15.0))
    steps.append(mission_step(ph, "timeout: the item after giving up", mission[0], MISSION_ANSWERS, MISSION,
                              collect_s=2.0))
    steps.append(mission_step(ph, "mission: request list at the end",
                              mission_msg(ctx, "MISSION_REQUEST_LIST", mission_type=MISSION),
                              ("MISSION_COUNT", "MISSION_ACK"), MISSION))
    return Script("mission_protocol", tuple(steps))


def armed(ctx: Context) -> Script:
    """Armed on the ground, briefly (both autopilots disarm after ~10 s without a take-off)."""
    ph = ARMED
    return Script("armed", (
        guided_mode(ctx, ph, want=ACCEPTED, attempts=5),
        arm(ctx, ph),
        wait(ph, "wait armed", "armed", timeout_s=5.0),
        state(ph),
        command_long(ctx, ph, "arm while armed", COMPONENT_ARM_DISARM, 1.0),
        param_read(ctx, ph, "MIS_TAKEOFF_ALT" if ctx.autopilot == PX4 else "DISARM_DELAY"),
        message_interval(ctx, ph, "interval GLOBAL_POSITION_INT 5 Hz while armed", MSG_GLOBAL_POSITION_INT, 200_000),
        command_long(ctx, ph, "change speed while armed", DO_CHANGE_SPEED, 1.0, 5.0, -1.0),
        disarm(ctx, ph, "disarm on the ground"),
        wait(ph, "wait disarmed", "disarmed", timeout_s=5.0),
    ))


def climbing(ctx: Context) -> Script:
    """Arm, take off to 20 m and probe on the way up."""
    ph = CLIMBING
    return Script("climbing", (
        guided_mode(ctx, ph, want=ACCEPTED, attempts=5),
        arm(ctx, ph),
        takeoff(ctx, ph, 20.0, want=ACCEPTED, attempts=3),
        wait(ph, "wait above 3 m", "alt_above", 3.0, timeout_s=30.0),
        state(ph),
        param_read(ctx, ph, "MIS_TAKEOFF_ALT" if ctx.autopilot == PX4 else "WPNAV_SPEED_UP"),
        message_interval(ctx, ph, "interval EXTENDED_SYS_STATE 2 Hz while climbing", MSG_EXTENDED_SYS_STATE,
                         500_000),
        disarm(ctx, ph, "disarm while climbing"),
    ))


def in_air(ctx: Context) -> Script:
    """At 20 m: reposition in every frame (all to points near home), speed, refusals."""
    ph = IN_AIR
    x, y = ctx.offset_e7(30.0, 0.0)
    lat, lon = ctx.offset(30.0, 0.0)
    return Script("in_air", tuple(s for s in (
        wait(ph, "wait above 18 m", "alt_above", 18.0, timeout_s=60.0),
        wait(ph, "settle 3 s", "seconds", 3.0),
        state(ph),
        reposition_int(ctx, ph, "reposition GLOBAL_INT (AMSL)", FRAME_GLOBAL_INT, 20.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL_RELATIVE_ALT_INT", FRAME_GLOBAL_RELATIVE_ALT_INT, 25.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL (AMSL)", FRAME_GLOBAL, 20.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL_RELATIVE_ALT", FRAME_GLOBAL_RELATIVE_ALT, 25.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL_TERRAIN_ALT_INT", FRAME_GLOBAL_TERRAIN_ALT_INT, 20.0, 20.0),
        reposition_int(ctx, ph, "reposition GLOBAL_INT with speed 3", FRAME_GLOBAL_INT, 20.0, 20.0, speed=3.0),
        command_long(ctx, ph, "reposition as COMMAND_LONG", DO_REPOSITION, -1.0, 1.0, 0.0, NAN, lat, lon,
                     ctx.home_alt + 20.0),
        command_int(ctx, ph, "reposition x/y unset (INT32_MAX), altitude only", DO_REPOSITION, FRAME_GLOBAL_INT,
                    -1.0, 1.0, 0.0, NAN, INT32_MAX, INT32_MAX, ctx.home_alt + 20.0),
        command_int(ctx, ph, "reposition altitude NaN in the air", DO_REPOSITION, FRAME_GLOBAL_INT, -1.0, 1.0, 0.0,
                    NAN, x, y, NAN),
        command_int(ctx, ph, "reposition latitude out of range in the air", DO_REPOSITION, FRAME_GLOBAL_INT, -1.0,
                    1.0, 0.0, NAN, 950_000_000, y, ctx.home_alt + 20.0),
        command_long(ctx, ph, "change speed 5", DO_CHANGE_SPEED, 1.0, 5.0, -1.0),
        command_long(ctx, ph, "change speed NaN in the air", DO_CHANGE_SPEED, 1.0, NAN, -1.0),
        takeoff(ctx, ph, 20.0, "take-off in the air"),
        disarm(ctx, ph, "disarm in the air"),
        guided_mode(ctx, ph, "set mode hold/guided in the air"),
        reposition_int(ctx, ph, "reposition back over home", FRAME_GLOBAL_INT, 0.0, 20.0),
        wait(ph, "fly 5 s", "seconds", 5.0),
    ) if keeps(ctx, s)))


def returning(ctx: Context) -> Script:
    ph = RETURNING
    return Script("returning", (
        command_long(ctx, ph, "return to launch", NAV_RETURN_TO_LAUNCH, want=ACCEPTED, attempts=3),
        wait(ph, "return 2 s", "seconds", 2.0),
        state(ph),
        command_long(ctx, ph, "return to launch again", NAV_RETURN_TO_LAUNCH),
        param_read(ctx, ph, "RTL_RETURN_ALT" if ctx.autopilot == PX4 else "RTL_ALT"),
        message_interval(ctx, ph, "interval GLOBAL_POSITION_INT 5 Hz while returning", MSG_GLOBAL_POSITION_INT,
                         200_000),
        disarm(ctx, ph, "disarm while returning"),
        command_long(ctx, ph, "change speed while returning", DO_CHANGE_SPEED, 1.0, 5.0, -1.0),
    ))


def landed(ctx: Context) -> Script:
    ph = LANDED
    return Script("landed", (
        wait(ph, "wait landed and disarmed", "disarmed", timeout_s=180.0),
        wait(ph, "settle 2 s", "seconds", 2.0),
        state(ph),
        command_long(ctx, ph, "disarm after landing", COMPONENT_ARM_DISARM, 0.0),
        command_long(ctx, ph, "return to launch after landing", NAV_RETURN_TO_LAUNCH),
        command_long(ctx, ph, "land after landing", NAV_LAND, 0.0, 0.0, 0.0, NAN, NAN, NAN, NAN),
        reposition_int(ctx, ph, "reposition after landing", FRAME_GLOBAL_INT, 20.0, 20.0),
        param_read(ctx, ph, "COM_DISARM_LAND" if ctx.autopilot == PX4 else "DISARM_DELAY"),
        command_long(ctx, ph, "request HOME_POSITION after landing", REQUEST_MESSAGE, MSG_HOME_POSITION),
    ))


def companion_flight(ctx: Context) -> Script:
    """What ``swarmot companion`` sends through MAVSDK, in its order (swarmot/companion/autopilots.py
    and mavsdk_vehicle.py): stream rates, the return altitude, the mode MAVSDK's arm needs, arm,
    take-off, DO_REPOSITION in MAV_FRAME_GLOBAL_INT with AMSL altitude (PX4: speed in param1;
    ArduCopter: DO_CHANGE_SPEED after it), return, land."""
    px4 = ctx.autopilot == PX4
    steps: list[Step] = [
        message_interval(ctx, LANDED, "companion: interval GLOBAL_POSITION_INT 5 Hz", MSG_GLOBAL_POSITION_INT,
                         200_000),
        message_interval(ctx, LANDED, "companion: interval EXTENDED_SYS_STATE 2 Hz", MSG_EXTENDED_SYS_STATE, 500_000),
        message_interval(ctx, LANDED, "companion: interval SYS_STATUS 1 Hz", MSG_SYS_STATUS, 1_000_000),
        message_interval(ctx, LANDED, "companion: interval BATTERY_STATUS 1 Hz", MSG_BATTERY_STATUS, 1_000_000),
    ]
    if px4:
        steps += [message_interval(ctx, LANDED, f"companion: stop PX4 stream {m}", m, -1) for m in (30, 31, 32)]
        steps.append(param_read(ctx, LANDED, "SIM_BAT_MIN_PCT"))
        steps.append(param_set(ctx, LANDED, "RTL_RETURN_ALT", 20.0, name="companion: return altitude 20 m"))
        steps.append(param_set(ctx, LANDED, "MIS_TAKEOFF_ALT", 20.0, name="companion: take-off altitude 20 m"))
    else:
        steps.append(param_set(ctx, LANDED, "RTL_ALT_M", 20.0, name="companion: return altitude 20 m"))
        steps.append(param_set(ctx, LANDED, "RTL_ALT", 2000.0, name="companion: legacy return altitude 2000 cm"))
    steps += [
        guided_mode(ctx, LANDED, "companion: mode for arming", want=ACCEPTED, attempts=5),
        arm(ctx, LANDED, "companion: arm"),
        takeoff(ctx, CLIMBING, 20.0, "companion: take-off", want=ACCEPTED, attempts=3),
        wait(CLIMBING, "companion: wait above 18 m", "alt_above", 18.0, timeout_s=60.0),
    ]
    lat, lon = ctx.offset(40.0, 20.0)
    speed = 5.0
    goto = command_int(ctx, IN_AIR, "companion: goto (DO_REPOSITION GLOBAL_INT AMSL)", DO_REPOSITION,
                       FRAME_GLOBAL_INT, speed if px4 else -1.0, 1.0, 0.0, NAN, int(round(lat * 1e7)),
                       int(round(lon * 1e7)), ctx.home_alt + 20.0)
    steps.append(goto)
    if not px4:
        steps.append(command_long(ctx, IN_AIR, "companion: speed (DO_CHANGE_SPEED)", DO_CHANGE_SPEED, 1.0, speed,
                                  -1.0, 0.0))
    steps += [
        wait(IN_AIR, "companion: fly 8 s", "seconds", 8.0),
        state(IN_AIR),
        command_long(ctx, RETURNING, "companion: return to launch", NAV_RETURN_TO_LAUNCH, want=ACCEPTED, attempts=3),
        wait(RETURNING, "companion: return 4 s", "seconds", 4.0),
        command_long(ctx, RETURNING, "companion: land", NAV_LAND, 0.0, 0.0, 0.0, NAN, NAN, NAN, NAN),
        wait(LANDED, "companion: wait landed and disarmed", "disarmed", timeout_s=180.0),
        state(LANDED),
    ]
    return Script("companion_flight", tuple(steps))


def scripts_for(ctx: Context) -> tuple[Script, ...]:
    """Every script, in the order one session runs them."""
    if ctx.autopilot not in AUTOPILOTS:
        raise ValueError(f"unknown autopilot {ctx.autopilot!r}")
    return (ground_disarmed(ctx), params(ctx), bad_values(ctx), mission_protocol(ctx), armed(ctx), climbing(ctx),
            in_air(ctx), returning(ctx), landed(ctx), companion_flight(ctx))


def request_record(step: Step) -> dict[str, object]:
    """The request as the fixture keeps it (JSON: NaN and infinities as strings). The message type
    is "message": MISSION_ACK has a field of its own called "type"."""
    if step.send is not None:
        return {"message": step.send.type, **{k: json_value(v) for k, v in step.send.fields.items()}}
    if step.wait is not None:
        return {"wait": step.wait.kind, "value": step.wait.value}
    return {}


def json_value(v: Value) -> Value:
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    return v
