"""QGC WPL 110 files (``mission.waypoints``, the ArduPilot / Mission Planner text format).

Format (as QGC and pymavlink read it): the header ``QGC WPL 110``, then one line per item with 12 tab-separated
fields ``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``, ``\\n`` line ends, no
blank or comment lines (QGC rejects them). Row 0 is home (QGC and ArduPilot read it as the planned
home): an ArduPilot package's home placeholder is that row; for PX4 and generic packages a home
row is written from the package's home (frame GLOBAL, AMSL) and the items follow from seq 1.
Only row 0 has ``current`` = 1.

Latitude and longitude are written from the degE7 integers with exactly 7 decimals (pymavlink's
``mavwp.save`` prints 6, about 0.1 m); parameters and altitude with 6 decimals, NaN as ``nan``.
Command and frame numbers come from pymavlink's definitions (:mod:`gcsplan.mavlink.definitions`);
:func:`read_wpl` / :func:`loads_wpl` read a file back as an upload source (gcsplan's own parser,
with line-and-field messages); :func:`load_wpl` reads it with pymavlink's own ``MAVWPLoader``, an
independent check of the writer.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import TextIO

from gcsplan.errors import ExportError, MissionFileError
from gcsplan.export._source import file_item, read_source_text
from gcsplan.mavlink.definitions import MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL
from gcsplan.mavlink.frames import GLOBAL_FRAMES
from gcsplan.mavlink.items import MISSION_TYPE_MISSION, MissionPackage, RawItem
from gcsplan.mavlink.profiles import get_profile
from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg, deg_to_deg_e7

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
        *(format_deg_e7(v if item.frame in GLOBAL_FRAMES else v * 10_000_000) for v in (item.x, item.y)),
        _num(item.z), str(item.autocontinue),
    ]
    return "\t".join(fields)


def wpl_items(pkg: MissionPackage) -> tuple[RawItem, ...]:
    """The items in file order: home first (the package's own, or one made from its home)."""
    profile = get_profile(pkg.profile)
    if profile.has_home_item:
        return pkg.items
    home = RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, current=1,
                   x=deg_to_deg_e7(pkg.home_lat_deg), y=deg_to_deg_e7(pkg.home_lon_deg), z=pkg.home_alt_m)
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


# --------------------------------------------------------------------------------------
# Readers: gcsplan's own (an upload source) and pymavlink's (an independent check)
# --------------------------------------------------------------------------------------

_WPL_FIELDS = (
    "index",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "latitude",
    "longitude",
    "altitude",
    "autocontinue",
)
_INTEGER_FIELDS = frozenset({"index", "current", "frame", "command", "autocontinue"})


def read_wpl(path: str | os.PathLike[str]) -> MissionPackage:
    """Read a QGC WPL 110 ``.waypoints`` file (:func:`loads_wpl`).

    Raises
    ------
    MissionFileError
        Naming the file, the line and field and the offending value.
    """
    file, text = read_source_text(path)
    return loads_wpl(text, file)


def loads_wpl(text: str, path: str | os.PathLike[str] = "mission.waypoints") -> MissionPackage:
    """Parse QGC WPL 110 text into an ArduPilot MissionPackage; ``path`` names it in messages.

    ArduPilot style: row 0 is home and stays item 0 (a Mission Planner home with command 0 becomes
    a NAV_WAYPOINT), and it is made the single ``current`` item (a warning says so when the file
    said otherwise). Fields are tab-separated; a line that does not split into 12 on tabs is split
    on any whitespace.

    Raises
    ------
    MissionFileError
        Naming the file, the line and field and the offending value.
    """
    file = Path(path)
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        got = lines[0].strip() if lines else ""
        raise MissionFileError(f"{file}: line 1: expected the header 'QGC WPL 110', got {got!r}")
    items: list[RawItem] = []
    warnings: list[str] = []
    currents = 0
    first_is_current = False
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        values = _wpl_values(line, number, file)
        index, current = int(values[0]), int(values[1])
        if index != len(items):
            raise MissionFileError(f"{file}: line {number}, field 1 (index): got {index}, expected {len(items)}")
        currents += int(current != 0)
        first_is_current = first_is_current or (index == 0 and current != 0)
        items.append(_wpl_item(values, number, file))
    if not items:
        raise MissionFileError(f"{file}: no items after the header (row 0 must be home)")
    if currents != 1 or not first_is_current:
        warnings.append(f"{file.name}: the 'current' column was normalised to item 0")
    items[0] = replace(items[0], current=1)
    home = items[0]
    return MissionPackage(
        profile=Autopilot.ARDUPILOT,
        items=tuple(items),
        fence=(),
        home_lat_deg=deg_e7_to_deg(home.x),
        home_lon_deg=deg_e7_to_deg(home.y),
        home_alt_m=home.z,
        name=file.stem,
        warnings=tuple(warnings),
    )


def _wpl_values(line: str, number: int, file: Path) -> list[float]:
    """The 12 fields of one row as numbers (the integer columns checked to be whole)."""
    fields = line.rstrip("\r\n").split("\t")
    if len(fields) != 12:
        fields = line.split()
    if len(fields) != 12:
        raise MissionFileError(f"{file}: line {number}: expected 12 tab-separated fields, got {len(fields)}")
    values: list[float] = []
    for column, (name, token) in enumerate(zip(_WPL_FIELDS, fields, strict=True), start=1):
        try:
            value = float(token)
        except ValueError:
            raise MissionFileError(
                f"{file}: line {number}, field {column} ({name}): {token!r} is not a number"
            ) from None
        if name in _INTEGER_FIELDS and not value.is_integer():
            raise MissionFileError(f"{file}: line {number}, field {column} ({name}): {token!r} is not an integer")
        values.append(value)
    return values


def _wpl_item(values: list[float], number: int, file: Path) -> RawItem:
    """One row as a RawItem (``current`` 0; the caller sets item 0 current)."""
    index, _current, frame, command = (int(v) for v in values[:4])
    lat, lon, alt = values[8:11]
    if frame in GLOBAL_FRAMES:
        if not -90.0 <= lat <= 90.0:
            raise MissionFileError(f"{file}: line {number}, field 9 (latitude): {lat} is outside -90..90")
        if not -180.0 <= lon <= 180.0:
            raise MissionFileError(f"{file}: line {number}, field 10 (longitude): {lon} is outside -180..180")
        if not math.isfinite(alt):
            raise MissionFileError(f"{file}: line {number}, field 11 (altitude): {alt} is not finite")
    if index == 0 and command == 0:
        command = MAV_CMD_NAV_WAYPOINT  # Mission Planner writes home as command 0
    return file_item(
        seq=index, frame=frame, command=command, autocontinue=int(values[11]), params=values[4:8], lat=lat, lon=lon,
        alt=alt,
    )


def load_wpl(path: str | os.PathLike[str]) -> tuple[RawItem, ...]:
    """Read a QGC WPL file with pymavlink's ``MAVWPLoader`` into :class:`RawItem` objects.

    An independent parser, used by the tests to check the writer. Row 0 (home) stays item 0, as
    pymavlink keeps it. Latitude/longitude become degE7 integers by rounding (pymavlink keeps the
    file's decimals as float degrees).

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
                x=deg_to_deg_e7(w.x) if math.isfinite(w.x) else 0,
                y=deg_to_deg_e7(w.y) if math.isfinite(w.y) else 0,
                z=float(w.z),
                mission_type=MISSION_TYPE_MISSION,
            )
        )
    return tuple(out)
