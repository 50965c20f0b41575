"""QGC WPL 110 files (``mission.waypoints``, the ArduPilot / Mission Planner text format).

Format (formats.md §2): the header ``QGC WPL 110``, then one line per item with 12 tab-separated
fields ``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``, ``\\n`` line ends, no
blank or comment lines (QGC rejects them). Row 0 is home (QGC and ArduPilot read it as the planned
home): an ArduPilot package's home placeholder is that row; for PX4 and generic packages a home
row is written from the package's home (frame GLOBAL, AMSL) and the items follow from seq 1.
Only row 0 has ``current`` = 1.

Latitude and longitude are written from the degE7 integers with exactly 7 decimals (pymavlink's
``mavwp.save`` prints 6, about 0.1 m); parameters and altitude with 6 decimals, NaN as ``nan``.
Command and frame numbers come from pymavlink's definitions (:mod:`gcsplan.mavlink.definitions`);
:func:`load_wpl` reads a file back with pymavlink's own ``MAVWPLoader``.
"""

from __future__ import annotations

import math
import os
from typing import TextIO

from gcsplan.mavlink.definitions import MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, read_wpl
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.mavlink.profiles import get_profile

HEADER = "QGC WPL 110"


def format_deg_e7(value_e7: int) -> str:
    """Exact decimal degrees with 7 decimals from a degE7 integer.

    >>> format_deg_e7(473977419), format_deg_e7(-5), format_deg_e7(-1234567890)
    ('47.3977419', '-0.0000005', '-123.4567890')
    """
    v = int(value_e7)
    sign = "-" if v < 0 else ""
    q, r = divmod(abs(v), 10_000_000)
    return f"{sign}{q}.{r:07d}"


def _num(value: float) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = f"{value:.6f}"
    return "0.000000" if text == "-0.000000" else text


def _row(seq: int, current: int, item: RawItem) -> str:
    fields = [
        str(seq), str(current), str(item.frame), str(item.command),
        _num(item.param1), _num(item.param2), _num(item.param3), _num(item.param4),
        format_deg_e7(item.x), format_deg_e7(item.y), _num(item.z), str(item.autocontinue),
    ]
    return "\t".join(fields)


def wpl_items(pkg: MissionPackage) -> tuple[RawItem, ...]:
    """The items in file order: home first (the package's own, or one made from its home)."""
    profile = get_profile(pkg.profile)
    if profile.has_home_item:
        return pkg.items
    home = RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, current=1,
                   x=round(pkg.home_lat_deg * 1e7), y=round(pkg.home_lon_deg * 1e7), z=pkg.home_alt_m)
    return (home, *pkg.items)


def dumps_wpl(pkg: MissionPackage) -> str:
    """The QGC WPL 110 text (deterministic, ``\\n`` line ends)."""
    rows = [HEADER]
    for seq, item in enumerate(wpl_items(pkg)):
        rows.append(_row(seq, 1 if seq == 0 else 0, item))
    return "\n".join(rows) + "\n"


def dump_wpl(pkg: MissionPackage, fp: TextIO) -> None:
    """Write :func:`dumps_wpl` to a text stream."""
    fp.write(dumps_wpl(pkg))


def load_wpl(path: str | os.PathLike[str]) -> tuple[RawItem, ...]:
    """Read a QGC WPL file with pymavlink (row 0, home, stays item 0)."""
    return read_wpl(path)
