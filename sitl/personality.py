"""An autopilot personality: everything the MAVLink endpoint must ask "which autopilot?" about.

The endpoint (:mod:`sitl.endpoint`) is the same for every autopilot; a :class:`Personality`
supplies the flight stack (vehicle class), the command and message semantics, the stream
policy, the message builders, and the parameter protocol's details (how integers travel, what
index an echo carries). ``--autopilot px4`` (default) is :mod:`sitl.px4.personality`,
``--autopilot ardupilot`` is :mod:`sitl.ardupilot.personality`.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, Protocol, TypeVar

from sitl import streams
from sitl.commands import CommandOutcome, CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import LocalFrame
from sitl.mission_protocol import MissionManager
from sitl.multicopter import Multicopter
from sitl.params import ParamTable
from sitl.telemetry import Builder

# The vehicle class a personality flies (Px4Vehicle, ArduCopter): what its handlers and builders take.
VehicleT = TypeVar("VehicleT", bound=Multicopter)


class Personality(Protocol[VehicleT]):
    name: str
    dialect: ModuleType  # the pymavlink v2.0 dialect module it speaks
    transport: str  # "udp" (PX4 SITL: offboard link on UDP 14540 + id) or "tcp" (ArduPilot SITL: 5760 + 10 i)
    boots_on_connect: bool  # ArduPilot SITL waits for the first client on SERIAL0 before it runs
    answers_ping: bool
    param_cast: bool  # integers as a C cast to float (ArduPilot) rather than bytewise (PX4)
    set_echo_index_is_none: bool  # PARAM_VALUE after PARAM_SET carries index -1 (ArduPilot)
    builders: dict[int, Builder[VehicleT]]

    def new_vehicle(self, system_id: int, frame: LocalFrame, config: VehicleConfig,
                    start_east: float, start_north: float = 0.0) -> VehicleT:
        """A vehicle at boot, standing (and homed) ``start_east``, ``start_north`` metres from the
        fleet home."""

    def new_params(self, config: VehicleConfig) -> ParamTable: ...

    def new_schedule(self, vehicle: VehicleT, start: float,
                     extra: dict[int, float | None]) -> streams.StreamSchedule: ...

    def new_gcs_schedule(self, vehicle: VehicleT, start: float,
                         extra: dict[int, float | None]) -> streams.StreamSchedule:
        """The streams of a ground-station link (PX4: its GCS link's "normal" mode)."""

    def handle_command(self, vehicle: VehicleT, schedule: streams.StreamSchedule, request: CommandRequest,
                       now: float) -> CommandOutcome: ...

    def handle_message(self, vehicle: VehicleT, schedule: streams.StreamSchedule, msg: Any, now: float) -> None:
        """Messages other than commands, parameters and the mission protocol (SET_MODE, ...)."""

    def new_mission_manager(self, vehicle: VehicleT) -> MissionManager:
        """The mission protocol's state machine (:mod:`sitl.mission_protocol`) for one vehicle."""


def personality(name: str) -> Personality[Any]:
    """The personality for ``--autopilot NAME`` (``Any``: each flies its own vehicle class, which
    only the personality that made a vehicle knows it has)."""
    if name == "px4":
        from sitl.px4.personality import PX4

        return PX4
    if name == "ardupilot":
        from sitl.ardupilot.personality import ARDUPILOT

        return ARDUPILOT
    raise ValueError(f"unknown autopilot {name!r}; expected px4 or ardupilot")
