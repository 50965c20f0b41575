"""MAVLink enum values of pymavlink's generated ``common`` dialect (common.xml), as plain ints.

Profiles and writers use these names, never bare numbers. The values are pymavlink's, written out
once so that ``gcsplan plan`` does not import pymavlink's 15 ms dialect module only to read 21
integers; ``tests/test_mavlink_definitions.py`` asserts that every constant (and every name
:func:`command_name` knows) equals pymavlink's. :func:`command_name` imports pymavlink for any other
command. (pymavlink's own WPL loader is used by :func:`gcsplan.export.wpl.load_wpl`.)
"""

from __future__ import annotations

from typing import Any

MAV_CMD_NAV_WAYPOINT: int = 16
MAV_CMD_NAV_LOITER_UNLIM: int = 17
MAV_CMD_NAV_LOITER_TURNS: int = 18
MAV_CMD_NAV_LOITER_TIME: int = 19
MAV_CMD_NAV_LOITER_TO_ALT: int = 31
MAV_CMD_NAV_TAKEOFF: int = 22
MAV_CMD_DO_JUMP: int = 177
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: int = 5004
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: int = 5002
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: int = 5001
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: int = 5003

MAV_FRAME_GLOBAL: int = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT: int = 3
MAV_FRAME_GLOBAL_TERRAIN_ALT: int = 10
MAV_FRAME_GLOBAL_INT: int = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: int = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: int = 11

MAV_AUTOPILOT_GENERIC: int = 0
MAV_AUTOPILOT_ARDUPILOTMEGA: int = 3
MAV_AUTOPILOT_PX4: int = 12

MAV_TYPE_FIXED_WING: int = 1

#: the MAV_CMD names of the commands above (the ones gcsplan writes)
COMMAND_NAMES: dict[int, str] = {
    value: name for name, value in dict(globals()).items()
    if name.startswith("MAV_CMD_") and isinstance(value, int)
}


def command_name(command: int) -> str:
    """The MAV_CMD name of a command id (``"MAV_CMD_NAV_WAYPOINT"``), or ``"MAV_CMD_<id>"``."""
    known = COMMAND_NAMES.get(command)
    if known is not None:
        return known
    from pymavlink.dialects.v20 import common as _mavlink

    entry: Any = _mavlink.enums["MAV_CMD"].get(command)
    return str(entry.name) if entry is not None else f"MAV_CMD_{command}"
