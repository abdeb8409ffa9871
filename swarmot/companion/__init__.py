"""The companion: one process per drone coupling its autopilot, the allocator and the swarm.

Pure: `core` (decisions), `planner` (allocator input from replicated state). Shells:
`vehicle` (MAVSDK), `journal` (durable log), `process` (asyncio wiring).
"""
