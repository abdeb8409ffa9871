"""The companion: one process per drone coupling its autopilot, the allocator and the swarm.

Pure: `core` (decisions), `events` (its inputs and actions), `phases` (the phase table),
`settings` (from the mission), `battery` (drain estimate), `planner` (allocator input from
replicated state), `build` (mission to core), `vehicle` (the `Vehicle` protocol), `autopilots`,
`log_schema` (the log's record kinds and its ARRIVED reader). Shells: `mavsdk_vehicle` (MAVSDK)
and its twin `virtual_vehicle` (the simulator's PX4 in process), `journal` (durable log),
`tlog`, `process` (asyncio wiring; vehicle and radio injectable).
"""
