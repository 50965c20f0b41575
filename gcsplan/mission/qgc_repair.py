"""A QGroundControl ``.plan`` read as a mission to repair (``gcsplan plan their.plan --min-turn-radius-m R ...``).

The plan's positional mission items (waypoints, loiters, take-off and landing points with a position)
become the route: the first is the start, the last the goal, the ones between are via points passed
exactly, with the heading chosen by the planner. The start heading defaults to the bearing of the
first leg and the goal heading to the bearing of the last (true headings). The plan's exclusion fences
are the no-fly zones (read by :mod:`gcsplan.mission.zone_files`); ``plannedHomePosition`` gives the
home elevation.

Each route point keeps its item's own altitude (relative to home, ``alt_m``); the exported mission's
waypoints change altitude linearly with distance along the path between them
(:mod:`gcsplan.mavlink.route_items`). Non-navigation items (``DO_CHANGE_SPEED``, camera triggers,
``DO_SET_SERVO``, ``CONDITION_*``, ...) are carried with their params unchanged after the route point whose
item precedes them (:class:`~gcsplan.mission.route.CarriedItem`; items before the first positional item go
with the start). Not carried, and listed in :attr:`PlanRoute.not_placed`: complex items (surveys, corridor
scans), navigation commands without a position (``NAV_RETURN_TO_LAUNCH``, ``NAV_DELAY``, ...: they change the
flight, which the as-flown check would not see) and items whose param5/param6 are not whole numbers in a
non-global frame (MISSION_ITEM_INT carries them as integers).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_value as _show
from gcsplan.mission.load import Mission, parse_mission, read_text_file
from gcsplan.mission.route import CarriedItem

#: MAV_CMD of mission items that are points of the route when they carry a position
POSITIONAL_COMMANDS = {16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
                       21: "NAV_LAND", 22: "NAV_TAKEOFF", 31: "NAV_LOITER_TO_ALT", 82: "NAV_SPLINE_WAYPOINT",
                       84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND"}
#: MAV_FRAME: altitude above mean sea level, above home, above terrain
_AMSL_FRAMES = (0, 5)
_RELATIVE_FRAMES = (3, 6)
_TERRAIN_FRAMES = (10, 11)
#: frames whose param5/param6 are latitude/longitude (degE7 in MISSION_ITEM_INT), ``_INT`` forms included
_GLOBAL_FRAMES = frozenset((0, 3, 10, 5, 6, 11))
#: MAV_CMD values below this are navigation commands (MAV_CMD_NAV_*); CONDITION_* and DO_* lie above
_FIRST_NON_NAV_COMMAND = 100
#: landing points (NAV_LAND, NAV_VTOL_LAND): a goal there is loitered over at the approach altitude
_LANDING_COMMANDS = frozenset((21, 85))


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanItem:
    """A positional item of the input plan: where it is in the file, its command and position."""

    where: str
    command: int
    lat_deg: float
    lon_deg: float
    altitude_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRoute:
    """The mission made from a ``.plan``, the input document, its route items and what was not placed."""

    mission: Mission
    document: dict[str, Any]
    items: tuple[PlanItem, ...]
    not_placed: tuple[str, ...]
    notes: tuple[str, ...]
    carried: tuple[CarriedItem, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class RepairOptions:
    """The command-line values a ``.plan`` lacks: turn radius and margin (required), speed and headings."""

    min_turn_radius_m: float | None = None
    safety_margin_m: float | None = None
    cruise_speed_m_s: float | None = None
    start_heading_deg: float | None = None
    goal_heading_deg: float | None = None


def bearing_deg(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float, *, final: bool = False
                ) -> float:
    """The initial (or, with ``final``, the arrival) great-circle bearing from point 1 to point 2, compass deg.

    >>> round(bearing_deg(0.0, 0.0, 0.0, 1.0), 9), round(bearing_deg(0.0, 0.0, 1.0, 0.0), 9)
    (90.0, 0.0)
    """
    if final:
        return (bearing_deg(lat2_deg, lon2_deg, lat1_deg, lon1_deg) + 180.0) % 360.0
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dl = math.radians(lon2_deg - lon1_deg)
    y = math.sin(dl) * math.cos(p2)
    x = math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl)
    return round(math.degrees(math.atan2(y, x)) % 360.0, 9) % 360.0


def _read_document(source: str) -> dict[str, Any]:
    text = read_text_file(source, "utf-8-sig")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{source}: not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
                               ) from None
    except RecursionError:
        raise MissionFileError(f"{source}: not readable JSON: it is nested too deeply") from None
    except ValueError as exc:  # a number of more than 4300 digits
        raise MissionFileError(f"{source}: not readable JSON: {str(exc).split(';')[0]}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError(f"{source}: fileType must be 'Plan' (a QGroundControl plan), got "
                               f"{_show(doc.get('fileType') if isinstance(doc, dict) else doc)}")
    if not isinstance(doc.get("mission"), Mapping):
        raise MissionFileError(f"{source}: mission must be a mapping with items, got {_show(doc.get('mission'))}")
    return doc


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def _home(source: str, mission: Mapping[str, Any]) -> tuple[float, float, float] | None:
    home = mission.get("plannedHomePosition")
    if home is None:
        return None
    vals = [_number(v) for v in home] if isinstance(home, list) and len(home) == 3 else []
    if len(vals) != 3 or any(v is None for v in vals):
        raise MissionFileError(f"{source}: mission.plannedHomePosition must be [lat, lon, altitude AMSL], "
                               f"got {_show(home)}")
    lat, lon, alt = (float(v) for v in vals if v is not None)
    return lat, lon, alt


def _carried(where: str, cmd: object, frame: object, params: list[Any], point: int,
             autocontinue: object) -> CarriedItem | str:
    """A non-positional item to carry after route point ``point``, or why it cannot be carried."""
    if not isinstance(cmd, int) or isinstance(cmd, bool) or cmd < _FIRST_NON_NAV_COMMAND:
        return (f"{where}: MAV_CMD {cmd} is a navigation command without a position; not carried into the "
                f"repaired mission (it would change the flight)")
    if not isinstance(frame, int) or isinstance(frame, bool):
        raise MissionFileError(f"{where}.frame must be a MAV_FRAME number, got {_show(frame)}")
    vals = [_number(v) for v in params]
    p = [0.0 if v is None else v for v in vals]
    if frame in _GLOBAL_FRAMES:
        x, y = round(p[4] * 1e7), round(p[5] * 1e7)
    elif p[4] == int(p[4]) and p[5] == int(p[5]):
        x, y = int(p[4]), int(p[5])
    else:
        return (f"{where}: MAV_CMD {cmd} has param5/param6 {p[4]:g}, {p[5]:g}, not whole numbers in frame {frame}; "
                f"not carried into the repaired mission")
    return CarriedItem(point=point, where=where, command=cmd, frame=frame, params=(p[0], p[1], p[2], p[3]), x=x,
                       y=y, z=p[6], autocontinue=0 if autocontinue is False else 1)


def _route_items(source: str, items: object, home_alt_m: float
                 ) -> tuple[list[PlanItem], list[str], list[str], list[CarriedItem]]:
    """The positional items, the items not placed (one line each), notes about altitudes, the carried items."""
    if not isinstance(items, list):
        raise MissionFileError(f"{source}: mission.items must be a list, got {_show(items)}")
    route: list[PlanItem] = []
    not_placed: list[str] = []
    notes: list[str] = []
    carried: list[CarriedItem] = []
    for i, it in enumerate(items):
        where = f"mission.items[{i}]"
        if not isinstance(it, Mapping):
            raise MissionFileError(f"{source}: {where} must be a mapping, got {_show(it)}")
        if it.get("type") != "SimpleItem":
            not_placed.append(f"{where}: {it.get('type')} {it.get('complexItemType', '')}".rstrip()
                              + " (complex items are not carried into the repaired mission)")
            continue
        cmd, params, frame = it.get("command"), it.get("params"), it.get("frame")
        if not isinstance(cmd, int) or isinstance(cmd, bool):
            raise MissionFileError(f"{source}: {where}.command must be a MAV_CMD number, got {_show(cmd)}")
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{source}: {where}.params must be a list of 7 values, got {_show(params)}")
        lat, lon, alt = _number(params[4]), _number(params[5]), _number(params[6])
        if cmd not in POSITIONAL_COMMANDS or lat is None or lon is None or (lat == 0.0 and lon == 0.0):
            got = _carried(f"{source}: {where}", cmd, frame, params, max(0, len(route) - 1), it.get("autoContinue"))
            if isinstance(got, str):
                not_placed.append(got.removeprefix(f"{source}: "))
            else:
                carried.append(replace(got, where=where))
            continue
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise MissionFileError(f"{source}: {where}.params[4:6] must be a latitude and longitude in degrees, "
                                   f"got {lat:g}, {lon:g}")
        if alt is None:
            raise MissionFileError(f"{source}: {where}.params[6] must be an altitude in metres, got {_show(params[6])}")
        if frame in _AMSL_FRAMES:
            alt -= home_alt_m
        elif frame in _TERRAIN_FRAMES:
            notes.append(f"{where}: altitude {alt:g} m above terrain is taken as {alt:g} m above home")
        elif frame not in _RELATIVE_FRAMES:
            raise MissionFileError(f"{source}: {where}.frame must be a global frame (0, 3, 10 or their _INT "
                                   f"forms), got {_show(frame)}")
        route.append(PlanItem(where=where, command=int(cmd), lat_deg=lat, lon_deg=lon, altitude_m=alt))
    return route, not_placed, notes, carried


def _require(value: float | None, flag: str, source: str) -> float:
    if value is None:
        raise MissionFileError(f"{source}: a QGroundControl plan has no aircraft limits; {flag} is required "
                               f"(e.g. gcsplan plan {Path(source).name} --min-turn-radius-m 150 "
                               f"--safety-margin-m 50)")
    return value


def mission_from_plan(path: str | os.PathLike[str], options: RepairOptions) -> PlanRoute:
    """Read a QGroundControl ``.plan`` as a mission (see the module docstring).

    Raises
    ------
    MissionFileError
        When the file is not a readable plan, has fewer than 2 positional items, a required option is
        missing, or any value is invalid (the message names the file, the item and the value).
    """
    source = str(path)
    doc = _read_document(source)
    m = doc["mission"]
    radius = _require(options.min_turn_radius_m, "--min-turn-radius-m", source)
    margin = _require(options.safety_margin_m, "--safety-margin-m", source)
    home = _home(source, m)
    items, not_placed, notes, carried = _route_items(source, m.get("items"), home[2] if home else 0.0)
    if len(items) < 2:
        raise MissionFileError(f"{source}: mission.items has {len(items)} positional item(s); a route needs at "
                               f"least 2 (the first is the start, the last the goal)")
    speed = options.cruise_speed_m_s if options.cruise_speed_m_s is not None else _number(m.get("cruiseSpeed"))
    if speed is None or speed <= 0:
        raise MissionFileError(f"{source}: mission.cruiseSpeed must be a speed in m/s > 0, got "
                               f"{_show(m.get('cruiseSpeed'))}; or give --cruise-speed-m-s")
    a, b, z = items[0], items[1], items[-1]
    y = items[-2]
    start_h = options.start_heading_deg
    goal_h = options.goal_heading_deg
    altitude = max(it.altitude_m for it in items)
    goal_alt_m = z.altitude_m
    if z.command in _LANDING_COMMANDS:
        # the repaired mission ends in a loiter over the goal, never at a landing's ground altitude
        goal_alt_m = max(y.altitude_m, z.altitude_m)
        notes.append(f"{z.where}: {POSITIONAL_COMMANDS.get(z.command, z.command)} is the goal; the repaired mission "
                     f"ends in a loiter over it at {goal_alt_m:g} m (the approach altitude) and does not land")
    data: dict[str, Any] = {
        "name": _name(source),
        "description": f"repaired from the QGroundControl plan {Path(source).name}",
        "start": {"lat_deg": a.lat_deg, "lon_deg": a.lon_deg,
                  "heading_deg": bearing_deg(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) if start_h is None
                  else start_h, "alt_m": a.altitude_m},
        "goal": {"lat_deg": z.lat_deg, "lon_deg": z.lon_deg,
                 "heading_deg": bearing_deg(y.lat_deg, y.lon_deg, z.lat_deg, z.lon_deg, final=True)
                 if goal_h is None else goal_h, "alt_m": goal_alt_m},
        "via": [{"lat_deg": it.lat_deg, "lon_deg": it.lon_deg, "alt_m": it.altitude_m} for it in items[1:-1]],
        "altitude_m": altitude,
        "aircraft": {"min_turn_radius_m": radius, "cruise_speed_m_s": speed},
        "safety_margin_m": margin,
        "zones_from": [str(Path(source).resolve())] if doc.get("geoFence") is not None else [],
        "export": {"home_altitude_amsl_m": home[2]} if home is not None else {},
    }
    mission = replace(parse_mission(data, source), carried_items=tuple(carried))
    return PlanRoute(mission=mission, document=doc, items=tuple(items), not_placed=tuple(not_placed),
                     notes=tuple(notes), carried=tuple(carried))


def _name(source: str) -> str:
    """A folder-safe mission name from the plan's file name."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", Path(source).stem).strip("-.") or "plan"
    return f"{stem}-repaired"
