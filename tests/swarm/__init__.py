"""Swarm protocol tests; helpers: swarm_strategies (hypothesis), swarm_endpoint (node on a UDP radio),
swarm_companion_child (a script)."""
