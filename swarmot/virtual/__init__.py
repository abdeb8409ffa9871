"""The in-memory twin of a whole swarm: real decision cores, simulator physics, a lossy bus,
virtual time (`fleet.VirtualFleet`). Tests and the scale benchmark fly it; nothing here opens a
socket or reads a clock."""

from swarmot.virtual.fleet import (
    DroneTrack,
    FleetOptions,
    FleetResult,
    Injection,
    VirtualFleet,
    Window,
    fly,
    scenario_of,
    simulated_vehicle,
)

__all__ = ["DroneTrack", "FleetOptions", "FleetResult", "Injection", "VirtualFleet", "Window", "fly", "scenario_of",
           "simulated_vehicle"]
