"""Mission files: schema and loader, importers for other planners, and writers.

`load_mission(path)` is the entry point; everything it returns is a frozen dataclass from
`swarmot.mission.model`, already validated.
"""

from swarmot.mission.importers import ImportedPlan, ImportedWaypoint, import_plan_file, parse_qgc_plan, parse_wpl
from swarmot.mission.loader import load_mission, parse_mission, parse_mission_toml
from swarmot.mission.model import ChemicalSource, Drone, Mission, MissionError, Sensor, SwarmSettings, Waypoint, World
from swarmot.mission.writer import mission_toml, plan_document, world_scenario_toml

__all__ = [
    "ChemicalSource", "Drone", "ImportedPlan", "ImportedWaypoint", "Mission", "MissionError",
    "Sensor", "SwarmSettings", "Waypoint", "World", "import_plan_file", "load_mission",
    "mission_toml", "parse_mission", "parse_mission_toml", "parse_qgc_plan", "parse_wpl",
    "plan_document", "world_scenario_toml",
]
