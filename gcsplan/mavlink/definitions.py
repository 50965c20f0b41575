"""MAVLink enum values, taken from pymavlink's generated ``common`` dialect (common.xml).

The one module of the export side that imports pymavlink: profiles and writers use these names,
never bare numbers. :func:`read_wpl` reads a QGC WPL file back with pymavlink's own loader
(``mavwp.MAVWPLoader``), an independent parser used by the tests and by the uploader.
"""

from __future__ import annotations

import math
import os
from typing import Any

from pymavlink.dialects.v20 import common as _mavlink

from gcsplan.errors import ExportError
from gcsplan.mavlink.items import MISSION_TYPE_MISSION, RawItem

MAV_CMD_NAV_WAYPOINT: int = _mavlink.MAV_CMD_NAV_WAYPOINT
MAV_CMD_NAV_LOITER_UNLIM: int = _mavlink.MAV_CMD_NAV_LOITER_UNLIM
MAV_CMD_NAV_LOITER_TURNS: int = _mavlink.MAV_CMD_NAV_LOITER_TURNS
MAV_CMD_NAV_LOITER_TIME: int = _mavlink.MAV_CMD_NAV_LOITER_TIME
MAV_CMD_NAV_LOITER_TO_ALT: int = _mavlink.MAV_CMD_NAV_LOITER_TO_ALT
MAV_CMD_NAV_TAKEOFF: int = _mavlink.MAV_CMD_NAV_TAKEOFF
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


def _to_int_deg_e7(value_deg: float) -> int:
    return round(float(value_deg) * 1e7)


def read_wpl(path: str | os.PathLike[str]) -> tuple[RawItem, ...]:
    """Read a QGC WPL 110 file with pymavlink's ``MAVWPLoader`` into :class:`RawItem` objects.

    Row 0 (home) stays item 0, as pymavlink keeps it. Latitude/longitude become degE7 integers
    by rounding (the file's decimals are kept by pymavlink as float degrees).

    Raises
    ------
    ExportError
        When pymavlink cannot parse the file.
    """
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    try:
        loader.load(os.fspath(path))
    except (mavwp.MAVWPError, ValueError, OSError) as exc:
        raise ExportError(f"{os.fspath(path)}: pymavlink cannot read the waypoint file: {exc}") from None
    out: list[RawItem] = []
    for i in range(loader.count()):
        w = loader.wp(i)
        out.append(
            RawItem(
                seq=int(w.seq),
                frame=int(w.frame),
                command=int(w.command),
                current=int(w.current),
                autocontinue=int(w.autocontinue),
                param1=float(w.param1),
                param2=float(w.param2),
                param3=float(w.param3),
                param4=float(w.param4),
                x=_to_int_deg_e7(w.x) if math.isfinite(w.x) else 0,
                y=_to_int_deg_e7(w.y) if math.isfinite(w.y) else 0,
                z=float(w.z),
                mission_type=MISSION_TYPE_MISSION,
            )
        )
    return tuple(out)
