"""A Python MAVLink multicopter simulator that MAVSDK flies like a PX4 vehicle, many at once.

Pure core (no sockets, time passed in): :mod:`sitl.vehicle` (modes, arming, point-mass
physics via :mod:`sitl.kinematics`), :mod:`sitl.battery`, :mod:`sitl.params`,
:mod:`sitl.px4_modes`, :mod:`sitl.scenario` (payload sensor), :mod:`sitl.commands`
(MAVLink command semantics), :mod:`sitl.streams` (telemetry schedule).

Thin shells: :mod:`sitl.telemetry` + :mod:`sitl.endpoint` (pymavlink MAVLink 2 over UDP),
:mod:`sitl.fleet` (N vehicles in one asyncio loop), :mod:`sitl.control` (fault-injection
socket and client), :mod:`sitl.truth` (ground-truth JSON lines), :mod:`sitl.tlog`,
:mod:`sitl.cli` (``swarmot-sitl``). :mod:`sitl.mavsdk_sensor` is the companion-side recipe
for reading the sensor through MAVSDK. See ``sitl/README.md``.
"""
