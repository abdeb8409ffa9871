"""swarmot: a drone swarm that allocates itself to survey waypoints (dynamic, distributed OT)."""

__version__ = "0.1.0"
