"""QGroundControl ``.plan`` files (JSON), written from a :class:`~gcsplan.mavlink.items.MissionPackage`.

What QGC and MAVSDK's plan importer require: ``fileType`` "Plan", ``version`` 1, a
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
from collections.abc import Mapping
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
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionPackage, RawItem
from gcsplan.mavlink.profiles import get_profile
from gcsplan.mission.plan_file import (
    GEOFENCE_VERSION,
    MISSION_VERSION,
    PLAN_FILE_VERSION,
    TRANSECT_STYLE_TYPES,
    PlanFile,
    PlanHome,
    PlanMission,
    PlanMissionItem,
    PlanSimpleItem,
    ignored_fence_note,
    loads_plan_file,
    missing,
)
from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg, deg_to_deg_e7

RALLY_VERSION = 2
#: MAV_CMD_NAV_RALLY_POINT: rallyPoints.points become mission_type RALLY items (uploaded and read back; issue 19)
_NAV_RALLY_POINT = 5100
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


def plan_document(pkg: MissionPackage, vehicle: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``.plan`` JSON document as a dict.

    ``vehicle`` (:meth:`gcsplan.asflown.vehicle_record.VehicleRecord.as_json`) goes under the top-level key
    ``gcsplan`` (``{"gcsplan": {"vehicle": ...}}``), which QGroundControl ignores (docs/export.md).
    """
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
        "rallyPoints": {"version": RALLY_VERSION, "points": [[_deg(r.x), _deg(r.y), _alt(r.z)] for r in pkg.rally]},
        **({"gcsplan": {"vehicle": dict(vehicle)}} if vehicle is not None else {}),
    }


def dumps_plan(pkg: MissionPackage, vehicle: Mapping[str, Any] | None = None) -> str:
    """The ``.plan`` text (deterministic, newline at the end); ``vehicle`` as :func:`plan_document`.

    >>> from gcsplan.mavlink.items import RawItem, MissionPackage
    >>> pkg = MissionPackage(profile="px4", items=(RawItem(seq=0, frame=3, command=16, current=1,
    ...     param4=float("nan"), x=473977000, y=85456000, z=50.0),), name="t")
    >>> '"params": [\\n' in dumps_plan(pkg) and "null" in dumps_plan(pkg)
    True
    """
    return json.dumps(plan_document(pkg, vehicle), indent=4, sort_keys=True, allow_nan=False) + "\n"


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

    The text is read by :func:`gcsplan.mission.plan_file.loads_plan_file`; an upload further needs
    ``version``, ``mission`` with ``version``, ``firmwareType``, ``plannedHomePosition`` and ``items``,
    and a ``geoFence`` (of version 2 with ``circles`` and ``polygons``; a geoFence of another version is
    ignored with a warning, as QGroundControl ignores it, and refused if it holds shapes:
    :func:`~gcsplan.mission.plan_file.ignored_fence_note`). ``SimpleItem`` items are uploaded as they are,
    a survey or corridor scan as its stored items (``TransectStyleComplexItem.Items``, as QGroundControl and
    MAVSDK's importer do); other complex items are refused. The profile comes from ``mission.firmwareType``
    (3 ArduPilot, 12 PX4, 0 generic); for ArduPilot a home item built from ``plannedHomePosition`` becomes
    seq 0; DO_JUMP targets (``doJumpId``) are renumbered to sequence numbers; fence circles and polygons
    become mission_type FENCE items; rally points mission_type RALLY items (MAV_CMD_NAV_RALLY_POINT). Item 0 is
    made the single ``current`` item. Keys the reader does not know are ignored.

    Raises
    ------
    MissionFileError
        Naming the file, the field and the offending value.
    """
    file = Path(path)
    plan = loads_plan_file(text, str(file))
    mission, profile, home = _plan_header(plan, file)
    if mission.items is None:
        raise missing(str(file), "mission.items")
    cruise_m_s = mission.cruise_speed_m_s if mission.cruise_speed_m_s is not None else 0.0
    offset = 1 if get_profile(profile).has_home_item else 0
    parsed: list[RawItem] = [_home_item(home)] if offset else []
    jump_ids: dict[int, int] = {}
    wheres = ["plannedHomePosition"] if offset else []
    for entry in _simple_items(mission.items, file):
        if entry.do_jump_id is not None:
            jump_ids[entry.do_jump_id] = len(parsed)
        wheres.append(entry.where)
        parsed.append(_plan_item(entry, len(parsed), file))
    if not parsed:
        raise MissionFileError(f"{file}: mission.items is empty; nothing to upload")
    for index, item in enumerate(parsed):
        if item.command == MAV_CMD_DO_JUMP:
            target = jump_ids.get(int(item.param1))
            if target is None:
                raise MissionFileError(
                    f"{file}: {wheres[index]}: DO_JUMP target doJumpId {item.param1:g} not found"
                )
            parsed[index] = replace(item, param1=float(target))
    parsed[0] = replace(parsed[0], current=1)

    fence_items, warnings = _plan_fence(plan, file)
    rally = tuple(RawItem(seq=k, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, command=_NAV_RALLY_POINT, autocontinue=0,
                          x=deg_to_deg_e7(p.lat_deg), y=deg_to_deg_e7(p.lon_deg), z=float(p.alt_m),
                          mission_type=MISSION_TYPE_RALLY)
                  for k, p in enumerate(plan.rally.points if plan.rally is not None else ()))
    return MissionPackage(
        profile=profile,
        items=tuple(parsed),
        fence=tuple(fence_items),
        rally=rally,
        home_lat_deg=home.lat_deg,
        home_lon_deg=home.lon_deg,
        home_alt_m=home.alt_amsl_m,
        cruise_speed_m_s=cruise_m_s,
        name=file.stem,
        warnings=tuple(warnings),
    )


def _simple_items(items: tuple[PlanMissionItem, ...], file: Path) -> list[PlanSimpleItem]:
    """The items to upload in order: each ``SimpleItem``, and a complex item's stored items in its place.

    A survey or corridor scan is flown from the mission items QGroundControl stored for it
    (``TransectStyleComplexItem.Items``), as QGroundControl and MAVSDK's importer upload it.

    Raises
    ------
    MissionFileError
        For a complex item without stored items (a ``StructureScan``, a landing pattern, a survey saved
        without them), naming the item and what to do.
    """
    out: list[PlanSimpleItem] = []
    for entry in items:
        if isinstance(entry, PlanSimpleItem):
            out.append(entry)
            continue
        if entry.items:
            out.extend(entry.items)
            continue
        if entry.complex_item_type in TRANSECT_STYLE_TYPES:
            state = "is empty" if entry.items is not None else "is missing"
            raise MissionFileError(
                f"{file}: {entry.where} ({entry.kind}): TransectStyleComplexItem.Items {state}, so there are no "
                "mission items to fly; open the plan in QGroundControl and save it again (QGroundControl stores "
                "a survey's items when it saves it)"
            )
        raise MissionFileError(
            f"{file}: {entry.where}.complexItemType {entry.complex_item_type or entry.type!r} is not supported: "
            f"QGroundControl stores no mission items for it (it builds them when it opens the plan); only "
            f"SimpleItem items and surveys or corridor scans with their stored items "
            f"({', '.join(TRANSECT_STYLE_TYPES)}) can be uploaded: replace it by waypoints in QGroundControl"
        )
    return out


def _plan_header(plan: PlanFile, file: Path) -> tuple[PlanMission, Autopilot, PlanHome]:
    """(mission, profile, planned home): what an upload needs of the file and mission headers."""
    source = str(file)
    if plan.version is None:
        raise missing(source, "version")
    if plan.mission is None:
        raise missing(source, "mission")
    mission = plan.mission
    if mission.version is None:
        raise missing(source, "mission.version")
    if mission.firmware_type is None:
        raise missing(source, "mission.firmwareType")
    profile = _PLAN_FIRMWARE.get(mission.firmware_type)
    if profile is None:
        raise MissionFileError(
            f"{file}: mission.firmwareType must be 0 (generic), 3 (ArduPilot) or 12 (PX4), "
            f"got {mission.firmware_type!r}"
        )
    if mission.home is None:
        raise missing(source, "mission.plannedHomePosition")
    _lat_lon(mission.home.lat_deg, mission.home.lon_deg, "mission.plannedHomePosition", file)
    return mission, profile, mission.home


def _home_item(home: PlanHome) -> RawItem:
    return RawItem(
        seq=0,
        frame=MAV_FRAME_GLOBAL,
        command=MAV_CMD_NAV_WAYPOINT,
        current=1,
        x=deg_to_deg_e7(home.lat_deg),
        y=deg_to_deg_e7(home.lon_deg),
        z=home.alt_amsl_m,
    )


def _plan_item(entry: PlanSimpleItem, seq: int, file: Path) -> RawItem:
    """One ``SimpleItem`` as the RawItem at ``seq``."""
    where, p = entry.where, entry.params
    if entry.frame in GLOBAL_FRAMES:
        for i, name in ((4, "latitude"), (5, "longitude"), (6, "altitude")):
            if not math.isfinite(p[i]):
                raise MissionFileError(f"{file}: {where}.params[{i}] ({name}) must be a number, got null")
        if not -90.0 <= p[4] <= 90.0:
            raise MissionFileError(f"{file}: {where}.params[4] (latitude) must be in -90..90, got {p[4]}")
        if not -180.0 <= p[5] <= 180.0:
            raise MissionFileError(f"{file}: {where}.params[5] (longitude) must be in -180..180, got {p[5]}")
    return file_item(seq=seq, frame=entry.frame, command=entry.command, autocontinue=int(entry.auto_continue),
                     params=p[:4], lat=p[4], lon=p[5], alt=p[6])


def _lat_lon(lat: float, lon: float, where: str, file: Path) -> None:
    """Check a latitude and longitude in degrees (finite, -90..90 and -180..180) before they become degE7."""
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionFileError(f"{file}: {where} must be a latitude in -90..90 and a longitude in -180..180, "
                               f"got {lat:g}, {lon:g}")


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


def _plan_fence(plan: PlanFile, file: Path) -> tuple[list[RawItem], list[str]]:
    """The ``geoFence`` circles and polygons as FENCE items, and warnings for what is not uploaded."""
    source = str(file)
    geofence = plan.geofence
    if geofence is None:
        raise missing(source, "geoFence")
    ignored = ignored_fence_note(plan)
    if ignored is not None:
        return [], [ignored]
    if geofence.circles is None:
        raise missing(source, "geoFence.circles")
    if geofence.polygons is None:
        raise missing(source, "geoFence.polygons")
    items: list[RawItem] = []
    for c in geofence.circles:
        if not c.radius_m > 0:
            raise MissionFileError(f"{file}: geoFence.circles[{c.index}].circle.radius must be > 0, got {c.radius_m}")
        _lat_lon(c.lat_deg, c.lon_deg, f"geoFence.circles[{c.index}].circle.center", file)
        command = MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if c.inclusion else MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        items.append(_fence_item(len(items), command, c.radius_m, c.lat_deg, c.lon_deg))
    for p in geofence.polygons:
        if len(p.vertices_deg) < 3:
            raise MissionFileError(
                f"{file}: geoFence.polygons[{p.index}].polygon needs at least 3 vertices, got {len(p.vertices_deg)}"
            )
        command = (
            MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if p.inclusion else MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for v_index, (lat, lon) in enumerate(p.vertices_deg):
            _lat_lon(lat, lon, f"geoFence.polygons[{p.index}].polygon[{v_index}]", file)
            items.append(_fence_item(len(items), command, float(len(p.vertices_deg)), lat, lon))
    warnings = ["geoFence.breachReturn is not uploaded"] if geofence.has_breach_return else []
    return items, warnings
