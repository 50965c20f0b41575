"""Mission files: loading, validation and the frozen mission types (imports no planner, no export and no numba)."""

from gcsplan.mission.load import (
    AircraftLimits,
    GeoPose,
    Mission,
    NoFlyPolygon,
    NoFlyZone,
    load_mission,
    parse_mission,
)

__all__ = ["AircraftLimits", "GeoPose", "Mission", "NoFlyPolygon", "NoFlyZone", "load_mission", "parse_mission"]
