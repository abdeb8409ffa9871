"""PX4 main's unused-param check (PR #27541, mavlink_command_params.hpp) and SET_MESSAGE_INTERVAL's
(PR #23643), as the simulated PX4 answers them; and that what the companion sends passes."""

from __future__ import annotations

import json
import math

import pytest

from sitl.commands import CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import Result
from sitl.px4 import command_params as cp
from sitl.px4 import commands as px4_commands
from sitl.px4.personality import PX4
from sitl.px4.vehicle import Px4Vehicle

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
NAN = math.nan


def vehicle(**config) -> Px4Vehicle:
    return Px4Vehicle(1, FRAME, VehicleConfig(takeoff_alt=10.0, **config))


def answer(v: Px4Vehicle, req: CommandRequest) -> Result:
    return px4_commands.handle_command(v, PX4.new_schedule(v, 0.0, {}), req, 0.0).result


def long(command: int, *params: float) -> CommandRequest:
    p = [*params, *[NAN] * (7 - len(params))]
    return CommandRequest(command, *p)


# --- the table ------------------------------------------------------------------------------

def test_the_table_is_the_hpp_command_column_for_the_commands_we_fly():
    # mavlink_command_params.hpp (PX4/PX4-Autopilot 0b193bb4): bit 0 = param1 ... bit 6 = param7
    assert cp.COMMAND_PARAMS[400] == 0x03  # COMPONENT_ARM_DISARM: arm, force
    assert cp.COMMAND_PARAMS[22] == 0x78 and cp.used_params(22) == 0x79  # NAV_TAKEOFF; p1 on MC (PR #27853)
    assert cp.COMMAND_PARAMS[21] == 0x7B  # NAV_LAND: p3 unused
    assert cp.COMMAND_PARAMS[20] == 0x00  # NAV_RETURN_TO_LAUNCH: nothing
    assert cp.COMMAND_PARAMS[176] == 0x07  # DO_SET_MODE: base, custom, sub mode
    assert cp.COMMAND_PARAMS[178] == 0x07  # DO_CHANGE_SPEED: type, speed, throttle
    assert cp.COMMAND_PARAMS[179] == 0x7F  # DO_SET_HOME: all
    assert list(cp.COMMAND_PARAMS) == sorted(cp.COMMAND_PARAMS)  # kept in the header's order
    assert all(0 <= m <= 0x7F for m in cp.COMMAND_PARAMS.values()) and len(cp.COMMAND_PARAMS) == 51


@pytest.mark.parametrize("command", [192, 511, 512, 520, 410])  # DO_REPOSITION, intervals, requests
def test_commands_outside_the_table_are_not_checked(command):
    assert cp.used_params(command) is None
    assert cp.first_unused_param_set(long(command, 1, 2, 3, 4, 5, 6, 7)) == -1


# --- the check, pure ------------------------------------------------------------------------

def test_an_unused_param_that_is_set_is_found_nan_and_zero_are_unset():
    assert cp.first_unused_param_set(long(400, 1.0)) == 0  # arm, the rest NaN (what MAVSDK sends)
    assert cp.first_unused_param_set(long(400, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) == 0  # zeros pass too
    assert cp.first_unused_param_set(long(400, 1.0, 0.0, 1.0)) == 3
    assert cp.first_unused_param_set(long(400, 1.0, NAN, NAN, NAN, NAN, NAN, 5.0)) == 7
    assert cp.first_unused_param_set(long(400, 1.0, 0.0, -0.0)) == 0  # -0.0 is zero (bit test in PX4)
    assert cp.first_unused_param_set(long(20, math.inf)) == 1  # RTL uses nothing; inf is set
    assert cp.first_unused_param_set(long(22, -1.0)) == 0  # QGC's take-off p1 = -1 on a multicopter


def test_command_int_xy_are_unset_only_both_int32_max_or_zero():
    rtl = dict(command=20, is_int=True, frame=5)
    assert cp.first_unused_param_set(CommandRequest(**rtl)) == 0  # x = y = INT32_MAX: NaN in PX4
    assert cp.first_unused_param_set(CommandRequest(**rtl, lat=0.0, lon=0.0, alt=0.0)) == 0  # x = y = 0
    assert cp.first_unused_param_set(CommandRequest(**rtl, lat=NAN, lon=0.0, alt=0.0)) == 5  # x INT32_MAX alone
    assert cp.first_unused_param_set(CommandRequest(**rtl, lat=0.0, lon=NAN, alt=0.0)) == 6
    assert cp.first_unused_param_set(CommandRequest(**rtl, lat=47.0, lon=8.0)) == 5
    assert cp.params_as_px4_reads_them(CommandRequest(**rtl, lat=NAN, lon=1.0))[4] == float(2**31 - 1)


def test_set_message_interval_refuses_params_3_4_7_that_round_to_nonzero():
    check = cp.message_interval_unused_param_set
    assert check(long(511, 33, 100_000)) == 0  # MAVSDK: NaN
    assert check(long(511, 33, 100_000, 0, 0, 0, 0, 0)) == 0  # the companion: 0
    assert check(long(511, 33, 100_000, 1)) == 3
    assert check(long(511, 33, 100_000, NAN, 2)) == 4
    assert check(long(511, 33, 100_000, NAN, NAN, 9, 9, 1)) == 7  # params 5, 6 are not looked at
    assert check(long(511, 33, 100_000, 0.4, -1.0, math.inf)) == 0  # (int)(p + 0.5f) == 0; inf not finite


# --- the simulated PX4 ----------------------------------------------------------------------

def test_deny_is_the_default_and_answers_denied_before_the_command_runs():
    v = vehicle()
    assert v.config.px4_unused_params == "deny"
    assert answer(v, long(400, 1.0, 0.0, 1.0)) is Result.DENIED and not v.armed
    assert not v.console_lines and not v.statustexts  # PX4 says nothing (PX4_DEBUG at most)
    assert answer(v, long(400, 1.0, 0.0, 0.0)) is Result.ACCEPTED and v.armed


def test_accept_models_px4_before_27541():
    v = vehicle(px4_unused_params="accept")
    assert answer(v, long(400, 1.0, 0.0, 1.0)) is Result.ACCEPTED and v.armed


def test_set_message_interval_with_param3_fails_with_px4s_console_line():
    for unused in ("deny", "accept"):  # PR #23643 is in every PX4 since 2024
        v = vehicle(px4_unused_params=unused)
        assert answer(v, long(511, 33, 100_000, 1.0)) is Result.FAILED
        assert list(v.console_lines) == ["ERROR [mavlink] SET_MESSAGE_INTERVAL requested param3 not supported."]
        assert answer(vehicle(px4_unused_params=unused), long(511, 33, 100_000, NAN, NAN, NAN, NAN, 2)) is Result.FAILED
        assert answer(vehicle(px4_unused_params=unused), long(511, 33, 100_000)) is Result.ACCEPTED


def test_config_rejects_an_unknown_choice():
    with pytest.raises(ValueError, match="unused params"):
        VehicleConfig(px4_unused_params="nan").validate()


# --- what the companion sends passes PX4 main ------------------------------------------------

def _request(kind: str, fields: dict) -> CommandRequest:
    """A MavlinkDirect field dict as the endpoint turns it into a CommandRequest (JSON null = NaN)."""
    f = {k: (NAN if v is None else v) for k, v in json.loads(json.dumps(fields)).items()}
    if kind == "COMMAND_LONG":
        return CommandRequest(f["command"], *(float(f[f"param{i}"]) for i in range(1, 8)))
    lat = NAN if f["x"] == 2**31 - 1 else f["x"] / 1e7
    lon = NAN if f["y"] == 2**31 - 1 else f["y"] / 1e7
    return CommandRequest(f["command"], f["param1"], f["param2"], f["param3"], f["param4"], lat, lon, f["z"],
                          frame=f["frame"], is_int=True)


def test_every_command_the_companion_builds_itself_passes_px4_main():
    from swarmot.companion import autopilots as ap

    built = [("COMMAND_INT", ap.reposition_fields(ap.PX4, 1, 47.0003, 8.0, 430.0, 8.0)),
             ("COMMAND_INT", ap.reposition_fields(ap.PX4, 1, 47.0003, 8.0, 430.0, None)),
             *(("COMMAND_LONG", ap.stop_stream_fields(1, mid)) for mid in ap.unused_streams(ap.PX4))]
    for kind, fields in built:
        req = _request(kind, fields)
        assert cp.first_unused_param_set(req) <= 0, fields
        if req.command == 511:
            assert cp.message_interval_unused_param_set(req) == 0, fields
    v = vehicle(px4_command_int_frames="global-int")
    v.arm(), v.takeoff()
    for _ in range(200):
        v.step(0.05)
    for kind, fields in built:  # (streams the simulator does not have are UNSUPPORTED, not refused)
        assert answer(v, _request(kind, fields)) in (Result.ACCEPTED, Result.UNSUPPORTED), fields
    assert answer(v, _request(*built[0])) is Result.ACCEPTED
