"""A QGroundControl ``.plan`` read as a mission to repair (``gcsplan plan their.plan --min-turn-radius-m R ...``).

The file is read and checked by :mod:`gcsplan.mission.plan_file`; this module makes the route of it.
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
with the start). The first survey or corridor scan with stored items
(``TransectStyleComplexItem.Items``) becomes the mission's :class:`~gcsplan.mission.survey.Survey`: its camera
lines (:func:`~gcsplan.mission.survey.lines_from_stored_items`), flown after the route point before it, which
:mod:`gcsplan.app.survey` orders and turns for the aircraft; with no positional item before (after) it, the
route starts (ends) at ``plannedHomePosition``. A later one is read as its stored items: its waypoints are
route points like any other and its camera commands are carried after the waypoint before them.
Not carried, and listed in :attr:`PlanRoute.not_placed`: complex items without stored items (a structure
scan, a landing pattern, a survey saved without its items), navigation commands without a position
(``NAV_RETURN_TO_LAUNCH``, ``NAV_DELAY``, ...: they change the flight, which the as-flown check would not see)
and items whose
param5/param6 are not whole numbers in a non-global frame (MISSION_ITEM_INT carries them as integers).

A geoFence that QGroundControl ignores (its version is not 2) is ignored here too, with a note, and refused
if it holds shapes (:func:`~gcsplan.mission.plan_file.ignored_fence_note`). :func:`route_from_plan` makes the
route of an already-read :class:`~gcsplan.mission.plan_file.PlanFile`, e.g. one made of a ``.waypoints``
file (:mod:`gcsplan.app.repair`).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_value as _show
from gcsplan.mission.load import Mission, parse_mission, read_text_file
from gcsplan.mission.plan_file import (
    TRANSECT_STYLE_TYPES,
    PlanComplexItem,
    PlanFile,
    PlanMissionItem,
    PlanSimpleItem,
    ignored_fence_note,
    loads_plan_file,
    missing,
)
from gcsplan.mission.route import CarriedItem
from gcsplan.mission.sphere import bearing_deg
from gcsplan.mission.survey import (
    CAM_TRIGG_DIST,
    CONDITION_GATE,
    StoredWaypoint,
    Survey,
    lines_from_stored_items,
    median_spacing_m,
)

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
#: the rallyPoints version QGroundControl reads (it ignores others)
_RALLY_VERSION = 2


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
    """The mission made from a ``.plan``, the input plan, its route items and what was not placed."""

    mission: Mission
    plan: PlanFile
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


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _carried(item: PlanSimpleItem, point: int) -> CarriedItem | str:
    """A non-positional item to carry after route point ``point``, or why it cannot be carried."""
    where, cmd, frame = item.where, item.command, item.frame
    if cmd < _FIRST_NON_NAV_COMMAND:
        return (f"{where}: MAV_CMD {cmd} is a navigation command without a position; not carried into the "
                f"repaired mission (it would change the flight)")
    p = [v if math.isfinite(v) else 0.0 for v in item.params]
    if frame in _GLOBAL_FRAMES:
        x, y = round(p[4] * 1e7), round(p[5] * 1e7)
    elif p[4] == int(p[4]) and p[5] == int(p[5]):
        x, y = int(p[4]), int(p[5])
    else:
        return (f"{where}: MAV_CMD {cmd} has param5/param6 {p[4]:g}, {p[5]:g}, not whole numbers in frame {frame}; "
                f"not carried into the repaired mission")
    return CarriedItem(point=point, where=where, command=cmd, frame=frame, params=(p[0], p[1], p[2], p[3]), x=x,
                       y=y, z=p[6], autocontinue=1 if item.auto_continue else 0)


def _expanded(items: tuple[PlanMissionItem, ...], notes: list[str], not_placed: list[str]
              ) -> Iterator[PlanSimpleItem]:
    """The simple items in order, a complex item's stored items in its place (with a note); the rest not placed.

    A generator: the notes and lines not placed are appended in file order as the items are taken.
    """
    for it in items:
        if isinstance(it, PlanSimpleItem):
            yield it
        elif it.items:
            n_pos = sum(1 for s in it.items if s.command in POSITIONAL_COMMANDS)
            notes.append(f"{it.where}: {it.kind} is read as its {len(it.items)} stored item(s) "
                         f"(TransectStyleComplexItem.Items): {n_pos} positional item(s) become route points and "
                         f"its other items are carried; its lines are not re-planned")
            yield from it.items
        else:
            why = ("has no stored items (TransectStyleComplexItem.Items is empty or missing)" if it.items is not None
                   or it.complex_item_type in TRANSECT_STYLE_TYPES else "stores no mission items")
            not_placed.append(f"{it.where}: {it.type} {it.complex_item_type or ''}".rstrip()
                              + f" {why}; not carried into the repaired mission")


def _position(source: str, it: PlanSimpleItem, home_alt_m: float, notes: list[str]) -> PlanItem | None:
    """The route point of a positional item (its altitude relative to home), None for another item."""
    where = it.where
    cmd, frame = it.command, it.frame
    lat, lon, alt = _finite(it.params[4]), _finite(it.params[5]), _finite(it.params[6])
    if cmd not in POSITIONAL_COMMANDS or lat is None or lon is None or (lat == 0.0 and lon == 0.0):
        return None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionFileError(f"{source}: {where}.params[4:6] must be a latitude and longitude in degrees, "
                               f"got {lat:g}, {lon:g}")
    if alt is None:
        raise MissionFileError(f"{source}: {where}.params[6] must be an altitude in metres, got "
                               f"{_show(None if math.isnan(it.params[6]) else it.params[6])}")
    if frame in _AMSL_FRAMES:
        alt -= home_alt_m
    elif frame in _TERRAIN_FRAMES:
        notes.append(f"{where}: altitude {alt:g} m above terrain is taken as {alt:g} m above home")
    elif frame not in _RELATIVE_FRAMES:
        raise MissionFileError(f"{source}: {where}.frame must be a global frame (0, 3, 10 or their _INT "
                               f"forms), got {_show(frame)}")
    return PlanItem(where=where, command=cmd, lat_deg=lat, lon_deg=lon, altitude_m=alt)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Found:
    """What :func:`_route_items` found: route points, items not placed, notes, carried items, the survey."""

    route: list[PlanItem]
    not_placed: list[str]
    notes: list[str]
    carried: list[CarriedItem]
    survey: Survey | None = None


def _survey_of(source: str, plan: PlanFile, it: PlanComplexItem, home_alt_m: float, notes: list[str],
               after_via: int) -> Survey:
    """The camera lines of a survey or corridor scan with stored items (:mod:`gcsplan.mission.survey`)."""
    assert it.items is not None
    raw = ((plan.document.get("mission") or {}).get("items") or [])[it.index]
    tsc = raw.get("TransectStyleComplexItem") if isinstance(raw, dict) else None
    turn = tsc.get("TurnAroundDistance") if isinstance(tsc, dict) else None
    turnaround = float(turn) if isinstance(turn, int | float) and not isinstance(turn, bool) and turn > 0 else 0.0
    wps: list[StoredWaypoint] = []
    alts: list[float] = []
    trigger_on: CarriedItem | None = None
    before: list[CarriedItem] = []
    for s in it.items:
        lat, lon = _finite(s.params[4]), _finite(s.params[5])
        if s.command == CONDITION_GATE and lat is not None and lon is not None:  # a line end QGC gates, not a waypoint
            wps.append(StoredWaypoint(where=s.where, lat_deg=lat, lon_deg=lon))
            continue
        p = _position(source, s, home_alt_m, notes)
        if p is not None:
            wps.append(StoredWaypoint(where=s.where, lat_deg=p.lat_deg, lon_deg=p.lon_deg))
            alts.append(p.altitude_m)
            continue
        got = _carried(s, 0)
        if isinstance(got, str):
            notes.append(got)
        elif got.command == CAM_TRIGG_DIST:
            if trigger_on is None and got.params[0] > 0:
                trigger_on = got
        elif not wps or len(wps) < 2:
            before.append(got)
    lines = lines_from_stored_items(source, it.where, wps, trigger_on, before, turnaround)
    notes.append(f"{it.where}: {it.kind} is flown as its {len(lines)} camera line(s) (from its {len(it.items)} "
                 f"stored item(s), TransectStyleComplexItem.Items), ordered and turned for the aircraft")
    if not alts:  # every stored point a CONDITION_GATE: QGC's camera distance to the surface (relative)
        calc = tsc.get("CameraCalc") if isinstance(tsc, dict) else None
        dist = calc.get("DistanceToSurface") if isinstance(calc, dict) else None
        if not isinstance(dist, int | float) or isinstance(dist, bool) or not dist > 0:
            raise MissionFileError(f"{source}: {it.where}.TransectStyleComplexItem.Items has no waypoint with an "
                                   f"altitude and CameraCalc.DistanceToSurface is {_show(dist)}; expected an altitude "
                                   f"in metres > 0")
        alts.append(float(dist))
    return Survey(where=it.where, kind=it.complex_item_type or it.type, lines=lines, altitude_m=max(alts),
                  after_via=after_via, turnaround_m=turnaround, line_spacing_m=median_spacing_m(lines))


def _route_items(source: str, plan: PlanFile, home_alt_m: float) -> _Found:
    """The positional items, the items not placed (one line each), notes about altitudes, the carried items.

    The first survey or corridor scan with stored items becomes the mission's :class:`Survey` (its lines
    are flown after the route point before it); later ones are read as their stored items.
    """
    assert plan.mission is not None and plan.mission.items is not None
    route: list[PlanItem] = []
    not_placed: list[str] = []
    notes: list[str] = []
    carried: list[CarriedItem] = []
    survey: Survey | None = None
    after: list[CarriedItem] = []
    survey_at = -1
    for top in plan.mission.items:
        if (survey is None and isinstance(top, PlanComplexItem) and top.items
                and top.complex_item_type in TRANSECT_STYLE_TYPES):
            survey = _survey_of(source, plan, top, home_alt_m, notes, max(0, len(route) - 1))
            if not route:  # nothing before the survey: the route starts at the plan's home
                route.append(_home_item(source, plan, survey))
            survey_at = len(route)
            continue
        for it in _expanded((top,), notes, not_placed):
            p = _position(source, it, home_alt_m, notes)
            if p is None:
                got = _carried(it, max(0, len(route) - 1))
                if isinstance(got, str):
                    not_placed.append(got)
                elif survey is not None and len(route) == survey_at:
                    after.append(got)
                else:
                    carried.append(got)
                continue
            route.append(p)
    if survey is not None:
        if len(route) == survey_at:  # nothing after the survey: the route ends over the plan's home
            route.append(_home_item(source, plan, survey))
        survey = replace(survey, after_items=tuple(after))
    return _Found(route=route, not_placed=not_placed, notes=notes, carried=carried, survey=survey)


def _home_item(source: str, plan: PlanFile, survey: Survey) -> PlanItem:
    """The plan's home as a route point at the survey's altitude (the start or goal around a survey)."""
    home = plan.mission.home if plan.mission is not None else None
    if home is None:
        raise MissionFileError(f"{source}: mission.plannedHomePosition is missing; the route to or from "
                               f"{survey.where} starts or ends there when no waypoint comes before or after it")
    return PlanItem(where="mission.plannedHomePosition", command=16, lat_deg=home.lat_deg, lon_deg=home.lon_deg,
                    altitude_m=survey.altitude_m)


def _require(value: float | None, flag: str, source: str) -> float:
    if value is None:
        raise MissionFileError(f"{source}: a QGroundControl mission has no aircraft limits; {flag} is required "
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
    return route_from_plan(loads_plan_file(read_text_file(source, "utf-8-sig"), source), options)


def route_from_plan(plan: PlanFile, options: RepairOptions, *, kind: str = "QGroundControl plan") -> PlanRoute:
    """The route of an already-read plan (see :func:`mission_from_plan`); ``kind`` names the input in words.

    Raises
    ------
    MissionFileError
        As :func:`mission_from_plan`.
    """
    source = plan.source
    m = plan.mission
    if m is None:
        raise missing(source, "mission")
    radius = _require(options.min_turn_radius_m, "--min-turn-radius-m", source)
    margin = _require(options.safety_margin_m, "--safety-margin-m", source)
    home = m.home
    if m.items is None:
        raise missing(source, "mission.items")
    fence_note = ignored_fence_note(plan)
    found = _route_items(source, plan, home.alt_amsl_m if home else 0.0)
    items, not_placed, notes, carried, survey = found.route, found.not_placed, found.notes, found.carried, found.survey
    if fence_note is not None:
        notes.insert(0, fence_note)
    if survey is not None and 0 < survey.line_spacing_m < 2.0 * radius:
        notes.append(f"{survey.where}: its lines are {survey.line_spacing_m:.4g} m apart, less than 2 R "
                     f"({2.0 * radius:g} m): QGroundControl's order turns from each line to its neighbour in a loop; "
                     f"the lines are re-ordered for R")
    if plan.rally is not None and plan.rally.version != _RALLY_VERSION and plan.rally.points:
        notes.insert(0, f"{Path(source).name}: the {len(plan.rally.points)} rally point(s) of rallyPoints version "
                        f"{plan.rally.version} (an old format) are ignored, as QGroundControl ignores them")
    if len(items) < 2:
        raise MissionFileError(f"{source}: mission.items has {len(items)} positional item(s); a route needs at "
                               f"least 2 (the first is the start, the last the goal)")
    speed = options.cruise_speed_m_s if options.cruise_speed_m_s is not None else m.cruise_speed_m_s
    if speed is None or not math.isfinite(speed) or speed <= 0:
        given = "nothing (null)" if m.cruise_speed_m_s is None else f"{m.cruise_speed_m_s:g}"
        raise MissionFileError(f"{source}: mission.cruiseSpeed must be a speed in m/s > 0, got {given}; "
                               f"or give --cruise-speed-m-s")
    a, b, z = items[0], items[1], items[-1]
    y = items[-2]
    start_h = options.start_heading_deg
    goal_h = options.goal_heading_deg
    altitude = max([it.altitude_m for it in items] + ([survey.altitude_m] if survey is not None else []))
    goal_alt_m = z.altitude_m
    if z.command in _LANDING_COMMANDS:
        # the repaired mission ends in a loiter over the goal, never at a landing's ground altitude
        goal_alt_m = max(y.altitude_m, z.altitude_m)
        notes.append(f"{z.where}: {POSITIONAL_COMMANDS.get(z.command, z.command)} is the goal; the repaired mission "
                     f"ends in a loiter over it at {goal_alt_m:g} m (the approach altitude) and does not land")
    data: dict[str, Any] = {
        "name": _name(source),
        "description": f"repaired from the {kind} {Path(source).name}",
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
        "zones_from": [str(Path(source).resolve())] if plan.geofence is not None and fence_note is None else [],
        "export": {"home_altitude_amsl_m": home.alt_amsl_m} if home is not None else {},
    }
    if survey is not None and start_h is None and survey.after_via == 0:
        data["start"]["heading_deg"] = _bearing_to_survey(a, survey, first=True)
    if survey is not None and goal_h is None and survey.after_via == len(items) - 2:
        data["goal"]["heading_deg"] = _bearing_to_survey(z, survey, first=False)
    mission = replace(parse_mission(data, source), carried_items=tuple(carried), survey=survey)
    return PlanRoute(mission=mission, plan=plan, items=tuple(items), not_placed=tuple(not_placed),
                     notes=tuple(notes), carried=tuple(carried))


def _bearing_to_survey(p: PlanItem, survey: Survey, *, first: bool) -> float:
    """The bearing from ``p`` to the survey's middle (``first``), or from the middle to ``p``."""
    lat = sum(ln.start_lat_deg + ln.end_lat_deg for ln in survey.lines) / (2 * len(survey.lines))
    lon = sum(ln.start_lon_deg + ln.end_lon_deg for ln in survey.lines) / (2 * len(survey.lines))
    if math.hypot(lat - p.lat_deg, lon - p.lon_deg) < 1e-9:
        return 0.0
    b = (bearing_deg(p.lat_deg, p.lon_deg, lat, lon) if first
         else bearing_deg(lat, lon, p.lat_deg, p.lon_deg, final=True))
    return round(b % 360.0, 9) % 360.0


def _name(source: str) -> str:
    """A folder-safe mission name from the plan's file name."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "-", Path(source).stem).strip("-.") or "plan"
    return f"{stem}-repaired"
