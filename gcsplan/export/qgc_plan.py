"""QGroundControl ``.plan`` files (JSON), written from a :class:`~gcsplan.mavlink.items.MissionPackage`.

What QGC and MAVSDK require (formats.md §1, §3.5, §8.9): ``fileType`` "Plan", ``version`` 1, a
``groundStation`` string, ``mission`` version 2 with ``firmwareType`` (MAV_AUTOPILOT),
``vehicleType`` (MAV_TYPE), ``cruiseSpeed``, ``plannedHomePosition`` [lat, lon, AMSL alt] and
``items``; ``geoFence`` version 2 (a version-1 fence is silently dropped by QGC) and
``rallyPoints`` version 2 always present (MAVSDK rejects a plan without them). Each item is a
``SimpleItem`` with exactly 7 params (NaN written as ``null``), ``autoContinue`` as a JSON bool,
``doJumpId`` counting from 1 and the editor keys ``Altitude``/``AltitudeMode``/
``AMSLAltAboveTerrain`` all together. Home is not an item: an ArduPilot package's home placeholder
(item 0) goes to ``plannedHomePosition`` only. Every circular no-fly zone is an exclusion circle
with its true radius, every polygonal one an exclusion polygon (``geoFence.polygons``, version 1,
vertices [lat, lon]).

The writer is pure and deterministic: sorted keys, 4-space indent, floats rounded to 1e-7 deg,
1e-3 m and 1e-6 for other parameters.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

from gcsplan.errors import MissionFileError
from gcsplan.export._source import file_item, read_source_text
from gcsplan.mavlink.definitions import (
    MAV_CMD_DO_JUMP,
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_TYPE_FIXED_WING,
)
from gcsplan.mavlink.frames import GLOBAL_FRAMES
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.mavlink.profiles import get_profile
from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg, deg_to_deg_e7

PLAN_FILE_VERSION = 1
MISSION_VERSION = 2
GEOFENCE_VERSION = 2
RALLY_VERSION = 2
FENCE_CIRCLE_VERSION = 1
FENCE_POLYGON_VERSION = 1
GROUND_STATION = "gcsplan"

#: QGroundControlQmlGlobal::AltMode for the frames we write
_ALTITUDE_MODE = {MAV_FRAME_GLOBAL_RELATIVE_ALT: 1, MAV_FRAME_GLOBAL: 2}


def _param(value: float) -> float | None:
    if not math.isfinite(value):
        return None
    v = round(float(value), 6)
    return 0.0 if v == 0.0 else v


def _deg(value_e7: int) -> float:
    return round(deg_e7_to_deg(value_e7), 7)


def _alt(value_m: float) -> float:
    v = round(float(value_m), 3)
    return 0.0 if v == 0.0 else v


def _xy(item: RawItem) -> tuple[float, float]:
    """params[4:6]: degrees in a global frame, else x/y as they are (integers in MISSION_ITEM_INT)."""
    if item.frame in GLOBAL_FRAMES:
        return _deg(item.x), _deg(item.y)
    return float(item.x), float(item.y)


def _simple_item(item: RawItem, jump_id: int) -> dict[str, Any]:
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": item.command,
        "frame": item.frame,
        "autoContinue": bool(item.autocontinue),
        "doJumpId": jump_id,
        "params": [
            _param(item.param1), _param(item.param2), _param(item.param3), _param(item.param4),
            *_xy(item), _alt(item.z),
        ],
    }
    mode = _ALTITUDE_MODE.get(item.frame)
    if mode is not None:
        out["Altitude"] = _alt(item.z)
        out["AltitudeMode"] = mode
        out["AMSLAltAboveTerrain"] = None
    return out


def fence_polygons(fence: tuple[RawItem, ...]) -> list[tuple[bool, list[RawItem]]]:
    """Polygon fences as (inclusion, vertex items): runs of POLYGON_VERTEX items, ``param1`` long.

    >>> v = [RawItem(seq=i, frame=0, command=5002, param1=3.0, mission_type=1) for i in range(3)]
    >>> [(inc, len(vs)) for inc, vs in fence_polygons(tuple(v))]
    [(False, 3)]
    """
    out: list[tuple[bool, list[RawItem]]] = []
    kinds = (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    i = 0
    while i < len(fence):
        f = fence[i]
        if f.command not in kinds:
            i += 1
            continue
        n = max(1, round(f.param1))
        out.append((f.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, list(fence[i:i + n])))
        i += n
    return out


def plan_document(pkg: MissionPackage) -> dict[str, Any]:
    """The ``.plan`` JSON document as a dict."""
    profile = get_profile(pkg.profile)
    items = pkg.items[1:] if profile.has_home_item else pkg.items
    circles = [
        {
            "circle": {"center": [_deg(f.x), _deg(f.y)], "radius": round(float(f.param1), 3)},
            "inclusion": f.command == MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            "version": FENCE_CIRCLE_VERSION,
        }
        for f in pkg.fence
        if f.command in (MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
    ]
    polygons = [
        {"inclusion": inclusion, "polygon": [[_deg(v.x), _deg(v.y)] for v in verts], "version": FENCE_POLYGON_VERSION}
        for inclusion, verts in fence_polygons(pkg.fence)
    ]
    return {
        "fileType": "Plan",
        "groundStation": GROUND_STATION,
        "version": PLAN_FILE_VERSION,
        "mission": {
            "version": MISSION_VERSION,
            "firmwareType": profile.firmware_type,
            "vehicleType": MAV_TYPE_FIXED_WING,
            "cruiseSpeed": round(float(pkg.cruise_speed_m_s), 3),
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [round(pkg.home_lat_deg, 7), round(pkg.home_lon_deg, 7), _alt(pkg.home_alt_m)],
            "items": [_simple_item(it, k + 1) for k, it in enumerate(items)],
        },
        "geoFence": {"version": GEOFENCE_VERSION, "circles": circles, "polygons": polygons},
        "rallyPoints": {"version": RALLY_VERSION, "points": []},
    }


def dumps_plan(pkg: MissionPackage) -> str:
    """The ``.plan`` text (deterministic, newline at the end).

    >>> from gcsplan.mavlink.items import RawItem, MissionPackage
    >>> pkg = MissionPackage(profile="px4", items=(RawItem(seq=0, frame=3, command=16, current=1,
    ...     param4=float("nan"), x=473977000, y=85456000, z=50.0),), name="t")
    >>> '"params": [\\n' in dumps_plan(pkg) and "null" in dumps_plan(pkg)
    True
    """
    return json.dumps(plan_document(pkg), indent=4, sort_keys=True, allow_nan=False) + "\n"


def dump_plan(pkg: MissionPackage, fp: TextIO) -> None:
    """Write :func:`dumps_plan` to a text stream."""
    fp.write(dumps_plan(pkg))


# --------------------------------------------------------------------------------------
# Reader: a QGroundControl .plan back into a MissionPackage (an upload source)
# --------------------------------------------------------------------------------------

#: mission.firmwareType (MAV_AUTOPILOT) -> profile
_PLAN_FIRMWARE = {get_profile(a).firmware_type: a for a in Autopilot}


def read_plan(path: str | os.PathLike[str]) -> MissionPackage:
    """Read a QGroundControl ``.plan`` file (:func:`loads_plan`).

    Raises
    ------
    MissionFileError
        Naming the file, the field and the offending value.
    """
    file, text = read_source_text(path)
    return loads_plan(text, file)


def loads_plan(text: str, path: str | os.PathLike[str] = "mission.plan") -> MissionPackage:
    """Parse ``.plan`` text into a MissionPackage; ``path`` names it in messages and the package.

    The profile comes from ``mission.firmwareType`` (3 ArduPilot, 12 PX4, 0 generic); for
    ArduPilot a home item built from ``plannedHomePosition`` becomes seq 0; DO_JUMP targets
    (``doJumpId``) are renumbered to sequence numbers; fence circles and polygons become
    mission_type FENCE items; rally points are not uploaded (warning). Item 0 is made the single
    ``current`` item.

    Raises
    ------
    MissionFileError
        Naming the file, the field and the offending value.
    """
    file = Path(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{file}: line {exc.lineno} column {exc.colno}: not valid JSON: {exc.msg}") from exc
    except RecursionError:
        raise MissionFileError(f"{file}: not readable JSON: it is nested too deeply") from None
    except ValueError as exc:  # a number of more than 4300 digits
        raise MissionFileError(f"{file}: not readable JSON: {str(exc).split(';')[0]}") from None
    mission, profile, home = _plan_header(doc, file)
    raw_items = _need(mission, "items", list, "mission.", file)
    cruise = mission.get("cruiseSpeed", 0.0)
    cruise_m_s = float(cruise) if isinstance(cruise, int | float) and not isinstance(cruise, bool) else 0.0
    offset = 1 if get_profile(profile).has_home_item else 0
    parsed: list[RawItem] = [_home_item(*home)] if offset else []
    jump_ids: dict[int, int] = {}
    for index, entry in enumerate(raw_items):
        jump_id = entry.get("doJumpId") if isinstance(entry, dict) else None
        item = _plan_item(entry, f"mission.items[{index}].", len(parsed), file)
        if isinstance(jump_id, int) and not isinstance(jump_id, bool):
            jump_ids[jump_id] = len(parsed)
        parsed.append(item)
    if not parsed:
        raise MissionFileError(f"{file}: mission.items is empty; nothing to upload")
    for index, item in enumerate(parsed):
        if item.command == MAV_CMD_DO_JUMP:
            target = jump_ids.get(int(item.param1))
            if target is None:
                raise MissionFileError(
                    f"{file}: mission.items[{index - offset}]: DO_JUMP target doJumpId {item.param1:g} not found"
                )
            parsed[index] = replace(item, param1=float(target))
    parsed[0] = replace(parsed[0], current=1)

    fence_items, warnings = _plan_fence(doc, file)
    rally = doc.get("rallyPoints")
    points = rally.get("points") if isinstance(rally, dict) else None
    if points is not None and not isinstance(points, list):
        raise MissionFileError(f"{file}: rallyPoints.points must be a list, got {points!r}")
    if points:
        warnings.append(f"{len(points)} rally points in {file.name} are not uploaded")
    return MissionPackage(
        profile=profile,
        items=tuple(parsed),
        fence=tuple(fence_items),
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_m=home[2],
        cruise_speed_m_s=cruise_m_s,
        name=file.stem,
        warnings=tuple(warnings),
    )


def _need(obj: Any, key: str, kind: type | tuple[type, ...], where: str, file: Path) -> Any:
    """``obj[key]``, which must exist and be of ``kind`` (a bool is not a number)."""
    if not isinstance(obj, dict) or key not in obj:
        raise MissionFileError(f"{file}: {where}{key} is missing")
    value = obj[key]
    if isinstance(value, bool) and kind is not bool and (kind is int or kind is float or kind == (int, float)):
        raise MissionFileError(f"{file}: {where}{key} must be a number, got {value!r}")
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
        raise MissionFileError(f"{file}: {where}{key} must be {names}, got {value!r}")
    return value


def _number(value: Any, where: str, file: Path, *, allow_null: bool) -> float:
    """A JSON number as float (``null`` → NaN when ``allow_null``)."""
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFileError(f"{file}: {where} must be a number{' or null' if allow_null else ''}, got {value!r}")
    return float(value)


def _plan_header(doc: Any, file: Path) -> tuple[dict[str, Any], Autopilot, tuple[float, float, float]]:
    """(mission object, profile, planned home) after checking the file and mission versions."""
    if not isinstance(doc, dict):
        raise MissionFileError(f"{file}: top level must be a JSON object")
    if doc.get("fileType") != "Plan":
        raise MissionFileError(f"{file}: fileType must be 'Plan', got {doc.get('fileType')!r}")
    version = _need(doc, "version", int, "", file)
    if version != PLAN_FILE_VERSION:
        raise MissionFileError(f"{file}: version must be 1, got {version!r}")
    mission = _need(doc, "mission", dict, "", file)
    mversion = _need(mission, "version", int, "mission.", file)
    if mversion != MISSION_VERSION:
        raise MissionFileError(f"{file}: mission.version must be 2, got {mversion!r}")
    firmware = _need(mission, "firmwareType", (int, float), "mission.", file)
    profile = _PLAN_FIRMWARE.get(int(firmware)) if float(firmware).is_integer() else None
    if profile is None:
        raise MissionFileError(
            f"{file}: mission.firmwareType must be 0 (generic), 3 (ArduPilot) or 12 (PX4), got {firmware!r}"
        )
    home = _need(mission, "plannedHomePosition", list, "mission.", file)
    if len(home) != 3:
        raise MissionFileError(f"{file}: mission.plannedHomePosition must be [lat, lon, alt], got {home!r}")
    lat, lon, alt = (
        _number(v, f"mission.plannedHomePosition[{i}]", file, allow_null=False) for i, v in enumerate(home)
    )
    _lat_lon(lat, lon, "mission.plannedHomePosition", file)
    return mission, profile, (lat, lon, alt)


def _lat_lon(lat: float, lon: float, where: str, file: Path) -> None:
    """Check a latitude and longitude in degrees (finite, -90..90 and -180..180)."""
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionFileError(f"{file}: {where} must be a latitude in -90..90 and a longitude in -180..180, "
                               f"got {lat:g}, {lon:g}")


def _home_item(lat_deg: float, lon_deg: float, alt_m: float) -> RawItem:
    return RawItem(
        seq=0,
        frame=MAV_FRAME_GLOBAL,
        command=MAV_CMD_NAV_WAYPOINT,
        current=1,
        x=deg_to_deg_e7(lat_deg),
        y=deg_to_deg_e7(lon_deg),
        z=alt_m,
    )


def _plan_item(entry: Any, where: str, seq: int, file: Path) -> RawItem:
    """One ``SimpleItem`` as the RawItem at ``seq``."""
    kind = _need(entry, "type", str, where, file)
    if kind != "SimpleItem":
        detail = entry.get("complexItemType", kind) if isinstance(entry, dict) else kind
        raise MissionFileError(
            f"{file}: {where}type {detail!r} is not supported; only SimpleItem items can be uploaded "
            "(convert complex items to waypoints in QGroundControl first)"
        )
    command = _need(entry, "command", int, where, file)
    frame = _need(entry, "frame", int, where, file)
    auto = _need(entry, "autoContinue", bool, where, file)
    params = _need(entry, "params", list, where, file)
    if len(params) != 7:
        raise MissionFileError(f"{file}: {where}params must have 7 entries, got {len(params)}")
    p = [_number(v, f"{where}params[{i}]", file, allow_null=True) for i, v in enumerate(params)]
    if frame in GLOBAL_FRAMES:
        for i, name in ((4, "latitude"), (5, "longitude"), (6, "altitude")):
            if not math.isfinite(p[i]):
                raise MissionFileError(f"{file}: {where}params[{i}] ({name}) must be a number, got null")
        if not -90.0 <= p[4] <= 90.0:
            raise MissionFileError(f"{file}: {where}params[4] (latitude) must be in -90..90, got {p[4]}")
        if not -180.0 <= p[5] <= 180.0:
            raise MissionFileError(f"{file}: {where}params[5] (longitude) must be in -180..180, got {p[5]}")
    return file_item(
        seq=seq, frame=frame, command=command, autocontinue=int(auto), params=p[:4], lat=p[4], lon=p[5], alt=p[6]
    )


def _fence_item(seq: int, command: int, param1: float, lat: float, lon: float) -> RawItem:
    return RawItem(
        seq=seq,
        frame=MAV_FRAME_GLOBAL,
        command=command,
        param1=param1,
        x=deg_to_deg_e7(lat),
        y=deg_to_deg_e7(lon),
        mission_type=MISSION_TYPE_FENCE,
    )


def _plan_fence(doc: dict[str, Any], file: Path) -> tuple[list[RawItem], list[str]]:
    """The ``geoFence`` circles and polygons as FENCE items, and warnings for what is not uploaded."""
    geofence = _need(doc, "geoFence", dict, "", file)
    version = geofence.get("version")
    if version != GEOFENCE_VERSION:
        raise MissionFileError(
            f"{file}: geoFence.version must be 2, got {version!r} (QGroundControl silently ignores other "
            "versions, so these fences would not be flown)"
        )
    items: list[RawItem] = []
    warnings: list[str] = []
    circles = _need(geofence, "circles", list, "geoFence.", file)
    for index, entry in enumerate(circles):
        where = f"geoFence.circles[{index}]."
        inclusion = _need(entry, "inclusion", bool, where, file)
        circle = _need(entry, "circle", dict, where, file)
        center = _need(circle, "center", list, where + "circle.", file)
        if len(center) < 2:
            raise MissionFileError(f"{file}: {where}circle.center must be [lat, lon], got {center!r}")
        lat = _number(center[0], f"{where}circle.center[0]", file, allow_null=False)
        lon = _number(center[1], f"{where}circle.center[1]", file, allow_null=False)
        _lat_lon(lat, lon, f"{where}circle.center", file)
        radius = _number(
            _need(circle, "radius", (int, float), where + "circle.", file),
            where + "circle.radius",
            file,
            allow_null=False,
        )
        if not radius > 0:
            raise MissionFileError(f"{file}: {where}circle.radius must be > 0, got {radius}")
        command = MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        items.append(_fence_item(len(items), command, radius, lat, lon))
    polygons = _need(geofence, "polygons", list, "geoFence.", file)
    for index, entry in enumerate(polygons):
        where = f"geoFence.polygons[{index}]."
        inclusion = _need(entry, "inclusion", bool, where, file)
        vertices = _need(entry, "polygon", list, where, file)
        if len(vertices) < 3:
            raise MissionFileError(f"{file}: {where}polygon needs at least 3 vertices, got {len(vertices)}")
        command = (
            MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for v_index, vertex in enumerate(vertices):
            if not isinstance(vertex, list) or len(vertex) < 2:
                raise MissionFileError(f"{file}: {where}polygon[{v_index}] must be [lat, lon], got {vertex!r}")
            lat = _number(vertex[0], f"{where}polygon[{v_index}][0]", file, allow_null=False)
            lon = _number(vertex[1], f"{where}polygon[{v_index}][1]", file, allow_null=False)
            _lat_lon(lat, lon, f"{where}polygon[{v_index}]", file)
            items.append(_fence_item(len(items), command, float(len(vertices)), lat, lon))
    if "breachReturn" in geofence:
        warnings.append("geoFence.breachReturn is not uploaded")
    return items, warnings
