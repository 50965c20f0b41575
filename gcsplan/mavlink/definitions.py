"""MAVLink enum values, taken from pymavlink's generated ``common`` dialect (common.xml).

The one module of the export side that imports pymavlink: profiles and writers use these names,
never bare numbers. (pymavlink's own WPL loader is used by :func:`gcsplan.export.wpl.load_wpl`.)
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as _mavlink

MAV_CMD_NAV_WAYPOINT: int = _mavlink.MAV_CMD_NAV_WAYPOINT
MAV_CMD_NAV_LOITER_UNLIM: int = _mavlink.MAV_CMD_NAV_LOITER_UNLIM
MAV_CMD_NAV_LOITER_TURNS: int = _mavlink.MAV_CMD_NAV_LOITER_TURNS
MAV_CMD_NAV_LOITER_TIME: int = _mavlink.MAV_CMD_NAV_LOITER_TIME
MAV_CMD_NAV_LOITER_TO_ALT: int = _mavlink.MAV_CMD_NAV_LOITER_TO_ALT
MAV_CMD_NAV_TAKEOFF: int = _mavlink.MAV_CMD_NAV_TAKEOFF
MAV_CMD_DO_JUMP: int = _mavlink.MAV_CMD_DO_JUMP
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: int = _mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: int = _mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: int = _mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: int = _mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION

MAV_FRAME_GLOBAL: int = _mavlink.MAV_FRAME_GLOBAL
MAV_FRAME_GLOBAL_RELATIVE_ALT: int = _mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT

MAV_AUTOPILOT_GENERIC: int = _mavlink.MAV_AUTOPILOT_GENERIC
MAV_AUTOPILOT_ARDUPILOTMEGA: int = _mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
MAV_AUTOPILOT_PX4: int = _mavlink.MAV_AUTOPILOT_PX4

MAV_TYPE_FIXED_WING: int = _mavlink.MAV_TYPE_FIXED_WING


def command_name(command: int) -> str:
    """The MAV_CMD name of a command id (``"MAV_CMD_NAV_WAYPOINT"``), or ``"MAV_CMD_<id>"``."""
    entry: Any = _mavlink.enums["MAV_CMD"].get(command)
    return str(entry.name) if entry is not None else f"MAV_CMD_{command}"

