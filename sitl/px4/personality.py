"""The PX4 personality: PX4 v1.15 semantics over UDP, as PX4 SITL serves MAVSDK."""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common

from sitl import streams
from sitl.commands import CommandOutcome, CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import LocalFrame
from sitl.mission_protocol import Px4MissionManager
from sitl.params import ParamTable
from sitl.px4 import commands, params, telemetry
from sitl.px4.streams import GCS_INTERVALS, INTERVALS
from sitl.px4.vehicle import Px4Vehicle


class _Px4:
    name = "px4"
    dialect = common
    transport = "udp"
    boots_on_connect = False
    answers_ping = True  # MAVSDK pings every 5 s; PX4 answers a broadcast PING
    param_cast = False  # MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    set_echo_index_is_none = False
    builders = telemetry.BUILDERS

    def new_vehicle(self, system_id: int, frame: LocalFrame, config: VehicleConfig, start_east: float,
                    start_north: float = 0.0) -> Px4Vehicle:
        return Px4Vehicle(system_id, frame, config, start_east=start_east, start_north=start_north)

    def new_params(self, config: VehicleConfig) -> ParamTable:
        return params.new_table(config)

    def new_schedule(self, vehicle: Px4Vehicle, start: float, extra: dict[int, float | None]) -> streams.StreamSchedule:
        return streams.StreamSchedule({**INTERVALS, **extra}, start)

    def new_gcs_schedule(self, vehicle: Px4Vehicle, start: float,
                         extra: dict[int, float | None]) -> streams.StreamSchedule:
        return streams.StreamSchedule(dict(GCS_INTERVALS), start)  # the payload sensor at normal's 1 Hz

    def handle_command(self, vehicle: Px4Vehicle, schedule: streams.StreamSchedule, request: CommandRequest,
                       now: float) -> CommandOutcome:
        return commands.handle_command(vehicle, schedule, request, now)

    def handle_message(self, vehicle: Px4Vehicle, schedule: streams.StreamSchedule, msg: Any, now: float) -> None:
        return None  # SET_MODE and friends: not modelled for PX4 (MAVSDK uses DO_SET_MODE)

    def new_mission_manager(self, vehicle: Px4Vehicle) -> Px4MissionManager:
        return Px4MissionManager(vehicle.system_id)


PX4 = _Px4()
