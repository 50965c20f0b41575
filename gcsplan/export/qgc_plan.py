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
from typing import Any, TextIO

from gcsplan.mavlink.definitions import (
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_TYPE_FIXED_WING,
)
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.mavlink.profiles import get_profile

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
    return round(value_e7 / 1e7, 7)


def _alt(value_m: float) -> float:
    v = round(float(value_m), 3)
    return 0.0 if v == 0.0 else v


def _simple_item(item: RawItem, jump_id: int) -> dict[str, Any]:
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": item.command,
        "frame": item.frame,
        "autoContinue": bool(item.autocontinue),
        "doJumpId": jump_id,
        "params": [
            _param(item.param1), _param(item.param2), _param(item.param3), _param(item.param4),
            _deg(item.x), _deg(item.y), _alt(item.z),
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
