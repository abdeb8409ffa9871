"""`swarmot run`: fly a mission in the simulator with real companion processes, compare OT with
greedy, and report the paper's Table I.

Pure cores: `report` (ground truth + swarm reports + companion logs -> Table I and
results.json), `progress` (rendering), `observer.SwarmObserver` (swarm reports -> mission
state), `maps` (Fig. 4-style PNGs). Shells: `processes` (children, process groups, ports),
`observer.SwarmListener` (receive-only socket), `run` (orchestration), `bundled` (where the
bundled missions are).
"""
