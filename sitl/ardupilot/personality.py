"""The ArduCopter 4.7 personality: ArduPilot semantics over TCP, as ArduPilot SITL serves MAVSDK.

Transport (libraries/AP_HAL_SITL/SITL_cmdline.cpp, UARTDriver.cpp): SITL instance i serves its
SERIAL0 MAVLink on TCP 5760 + 10 i, one client at a time ("we only want 1 connection at a
time"; later clients wait in the listen backlog), and with the default ``tcp:0:wait`` the
firmware does not boot until the first client connects. sim_vehicle.py ``--auto-sysid`` gives
instance i the MAV_SYSID i + 1, so system id s listens on 5760 + 10 (s - 1); MAVSDK connects with
``tcpout://127.0.0.1:5760`` (``tcp://`` is deprecated in MAVSDK 4's cli_arg.cpp). ArduPilot does
not answer PING (MAVSDK does not ping it either).
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.ardupilot import commands, params, streams, telemetry
from sitl.ardupilot.vehicle import ArduCopter
from sitl.commands import CommandOutcome, CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import LocalFrame
from sitl.mission_protocol import ArduPilotMissionManager
from sitl.params import ParamTable
from sitl.streams import StreamSchedule


class _ArduPilot:
    name = "ardupilot"
    dialect = mavlink  # ArduPilot speaks ardupilotmega (a superset of common): EKF_STATUS_REPORT
    transport = "tcp"
    boots_on_connect = True
    answers_ping = False
    param_cast = True
    set_echo_index_is_none = True  # GCS::send_parameter_value: param_index -1
    builders = telemetry.BUILDERS

    def new_vehicle(self, system_id: int, frame: LocalFrame, config: VehicleConfig, start_east: float,
                    start_north: float = 0.0) -> ArduCopter:
        return ArduCopter(system_id, frame, config, start_east=start_east, start_north=start_north)

    def new_params(self, config: VehicleConfig) -> ParamTable:
        return params.new_table(config)

    def new_schedule(self, vehicle: ArduCopter, start: float, extra: dict[int, float | None]) -> StreamSchedule:
        return streams.new_schedule(vehicle.params, start, extra)

    def new_gcs_schedule(self, vehicle: ArduCopter, start: float, extra: dict[int, float | None]) -> StreamSchedule:
        """SERIAL1 / SERIAL2 start as SERIAL0 does: HEARTBEAT only until the GCS asks (MAVProxy
        and QGC send REQUEST_DATA_STREAM at once)."""
        return streams.new_schedule(vehicle.params, start, extra)

    def handle_command(self, vehicle: ArduCopter, schedule: StreamSchedule, request: CommandRequest,
                       now: float) -> CommandOutcome:
        return commands.handle_command(vehicle, schedule, request, now)

    def handle_message(self, vehicle: ArduCopter, schedule: StreamSchedule, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "SET_MODE":  # GCS_MAVLINK::handle_set_mode: same rule as DO_SET_MODE, no ACK
            if msg.target_system == vehicle.system_id and msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                vehicle.set_mode(msg.custom_mode)
        elif kind == "REQUEST_DATA_STREAM":
            if msg.target_system in (0, vehicle.system_id):
                streams.request_data_stream(schedule, vehicle.params, msg.req_stream_id, msg.req_message_rate,
                                            msg.start_stop, now)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if msg.target_system in (0, vehicle.system_id):
                commands.set_position_target_global_int(vehicle, msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt,
                                                        msg.coordinate_frame, msg.type_mask)


    def new_mission_manager(self, vehicle: ArduCopter) -> ArduPilotMissionManager:
        def home() -> tuple[float, float, float] | None:
            if not vehicle.home_set:
                return None
            h = vehicle.home
            return h.lat, h.lon, h.alt

        return ArduPilotMissionManager(vehicle.system_id, home)


ARDUPILOT = _ArduPilot()
