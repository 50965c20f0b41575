"""Survey camera lines: read from a QGroundControl survey's stored items, or generated from a polygon.

A camera line (:class:`SurveyLine`) is the straight segment a survey flies with the camera on, from
``start`` to ``end`` (lat/lon; the direction QGroundControl stored it in), with the length of QGC's
turnaround extension beyond each end (``turnaround_m``), the trigger distance and the camera commands to
replay at its start (``on_items``) and end (``off_items``).

- :func:`lines_from_stored_items`: a ``survey`` / ``CorridorScan`` ComplexItem's stored
  ``TransectStyleComplexItem.Items``. Its waypoints are split into runs of consecutive collinear waypoints
  (bearing within :data:`COLLINEAR_DEG` of the run's), one run per transect. QGroundControl writes a
  transect as: turnaround entry point, first trigger point, last trigger point, turnaround exit point
  (the turnaround points only when ``TurnAroundDistance`` > 0); so a run of 4 or more points whose first
  and last legs are the turnaround distance is the camera line between its second and next-to-last
  points, else the run's end points. ``DO_SET_CAM_TRIGG_DIST`` (206) with param1 > 0 turns triggering on,
  with param1 = 0 off; the survey's first "on" item (its params, e.g. the trigger distance) is replayed at
  every line start and an "off" at every line end. Other non-navigation items of the survey
  (``DO_DIGICAM_CONTROL``, ``DO_MOUNT_CONTROL``, ...) before the first line are replayed at the first
  line start.
- :func:`lines_from_polygon`: ``survey: {polygon, line_spacing_m, angle_deg?, trigger_distance_m?}`` of a
  mission YAML: parallel lines in the direction ``angle_deg`` (compass, clockwise from north, as QGC's
  ``angle``), ``line_spacing_m`` apart, centred on the polygon (offsets ``(k + 1/2)·spacing`` either side of
  its middle, as QGC generates its transects from the centre of the polygon's bounding box), clipped to
  the polygon (shapely); a line crossing a concave polygon twice gives two lines. Every other line is
  reversed (QGC's own, boustrophedon order). Computed on a local equirectangular plane around the
  polygon (good to well below a metre over a few kilometres).

The ordering, lead-in and lead-out and the route are :mod:`gcsplan.app.survey`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from gcsplan.errors import MissionFileError
from gcsplan.mission.route import CarriedItem, ViaPoint

if TYPE_CHECKING:
    from gcsplan.mission.load import Mission
    from gcsplan.settings import PlannerConfig

#: DO_SET_CAM_TRIGG_DIST: param1 the trigger distance in metres (0: stop triggering)
CAM_TRIGG_DIST = 206
#: MAV_CMD_CONDITION_GATE: QGC marks the camera line ends with it (instead of a waypoint) where the firmware has it
CONDITION_GATE = 4501
#: consecutive waypoints whose bearing differs from the run's by at most this are on one transect
COLLINEAR_DEG = 2.0
#: the metres in a degree of latitude on the mission sphere (R = 6371 km)
_M_PER_DEG = 6_371_000.0 * math.pi / 180.0
#: the most lines generated from a polygon
MAX_LINES = 200


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveyLine:
    """One camera line: flown straight from ``start`` to ``end`` (or reversed) with the camera on."""

    #: its number in the survey's own (QGC stored) order, from 1
    number: int
    start_lat_deg: float
    start_lon_deg: float
    end_lat_deg: float
    end_lon_deg: float
    #: QGC's turnaround extension beyond each end (0 without)
    turnaround_m: float = 0.0
    #: DO_SET_CAM_TRIGG_DIST param1 at the line start; 0: the line has no trigger command
    trigger_distance_m: float = 0.0
    #: the camera commands replayed at the line start and at its end (``point`` is set by the route)
    on_items: tuple[CarriedItem, ...] = ()
    off_items: tuple[CarriedItem, ...] = ()

    @property
    def label(self) -> str:
        """``line <number>``."""
        return f"line {self.number}"


@dataclass(frozen=True, slots=True, kw_only=True)
class Survey:
    """The camera lines of a survey, where they come from, and where the route flies them."""

    #: names the survey in messages: ``mission.items[1]`` (a QGC plan) or ``survey`` (a mission YAML)
    where: str
    #: ``survey``, ``CorridorScan`` (QGC) or ``polygon`` (a mission YAML)
    kind: str
    lines: tuple[SurveyLine, ...]
    #: the altitude the lines are flown at (m relative to home)
    altitude_m: float
    #: the lines are flown after this many via points of the mission (0: right after the start)
    after_via: int = 0
    #: QGC's ``TurnAroundDistance`` (the length its own order adds beyond each line end)
    turnaround_m: float = 0.0
    #: the line spacing (metres; from the polygon, or the median distance between neighbouring QGC lines)
    line_spacing_m: float = 0.0
    #: items of the input between the survey and the next route point, flown after the last line
    after_items: tuple[CarriedItem, ...] = ()
    #: turns the order must not fly: (from, to), each a line number signed by direction (negative: reversed) or 0
    #: for the route point before (from) or after (to) the survey; set by the as-flown re-plan
    #: (:func:`gcsplan.asflown.replan.export_with_replans`) for a turn the vehicle could not fly clear
    avoid_turns: tuple[tuple[int, int], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class OrderedLine:
    """A line as the repaired route flies it: in which direction, its lead-in/out points and its via."""

    line: SurveyLine
    #: 1-based position in the flown order
    order: int
    reversed: bool
    heading_deg: float
    #: start and end of the camera segment as flown (the line's end and start when reversed)
    start_lat_deg: float
    start_lon_deg: float
    end_lat_deg: float
    end_lon_deg: float
    length_m: float
    #: the index (in ``Mission.via``) of the via point at the lead-in start; the line start, line end and lead-out
    #: end are the next three
    via_index: int


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveyRoute:
    """How the repaired mission flies the survey's lines (made by :mod:`gcsplan.app.survey`)."""

    lines: tuple[OrderedLine, ...]
    lead_in_m: float
    lead_out_m: float
    #: the cross-track the lead-in is meant to leave at the line start (the stated tolerance)
    settle_tolerance_m: float
    #: how the order was found: ``exact`` (DP over subsets) or ``heuristic``
    method: str
    #: per order (``gcsplan``, ``alternate``, ``skip-<n>``, ``qgc``): (line numbers, signed by direction;
    #: its length in metres: lines + lead-ins/outs or turnarounds + Dubins turns at R between them)
    orders: tuple[tuple[str, tuple[int, ...], float], ...]
    #: what the QGC figure measures, in words (report)
    qgc_measure: str
    #: lines whose lead-in and lead-out were shortened to clear a zone, in words (report; empty: none)
    shortened: tuple[str, ...] = ()
    #: the mission's via points, carried items and planner settings before the expansion (:func:`unexpanded`)
    source_via: tuple[ViaPoint, ...] = ()
    source_carried_items: tuple[CarriedItem, ...] = ()
    source_planner: PlannerConfig | None = None


def unexpanded(mission: Mission) -> Mission:
    """A repaired survey's mission as it was before :func:`gcsplan.app.survey.expand_survey` (the survey not yet
    made via points: expanding it again re-orders the lines for changed zones); any other mission as it is."""
    route = mission.survey_route
    if route is None or route.source_planner is None:
        return mission
    return replace(mission, via=route.source_via, carried_items=route.source_carried_items,
                   planner=route.source_planner, survey_route=None)


def _xy(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """A point on the local equirectangular plane (metres east, north) around (lat0, lon0)."""
    dlon = (lon_deg - lon0_deg + 180.0) % 360.0 - 180.0
    return dlon * _M_PER_DEG * math.cos(math.radians(lat0_deg)), (lat_deg - lat0_deg) * _M_PER_DEG


def _latlon(x_m: float, y_m: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    lon = lon0_deg + x_m / (_M_PER_DEG * math.cos(math.radians(lat0_deg)))
    return lat0_deg + y_m / _M_PER_DEG, (lon + 180.0) % 360.0 - 180.0


def trigger_item(where: str, distance_m: float, template: CarriedItem | None = None) -> CarriedItem:
    """A DO_SET_CAM_TRIGG_DIST item: ``template``'s params with param1 = ``distance_m`` (else 0, 0, 1, 0)."""
    if template is not None:
        return CarriedItem(point=0, where=where, command=CAM_TRIGG_DIST, frame=template.frame,
                           params=(distance_m, *template.params[1:]), x=template.x, y=template.y, z=template.z,
                           autocontinue=template.autocontinue)
    return CarriedItem(point=0, where=where, command=CAM_TRIGG_DIST, frame=2, params=(distance_m, 0.0, 1.0, 0.0),
                       x=0, y=0, z=0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class StoredWaypoint:
    """A waypoint of a survey's stored items: where it is in the file and its position."""

    where: str
    lat_deg: float
    lon_deg: float


def _bearing_rad(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.atan2(b[0] - a[0], b[1] - a[1])


def _runs(points: Sequence[tuple[float, float]]) -> list[list[int]]:
    """Runs of consecutive collinear points (indices), each of at least 2 points."""
    runs: list[list[int]] = []
    cur: list[int] = [0]
    for i in range(1, len(points)):
        if math.dist(points[i], points[cur[-1]]) < 1e-3:
            continue
        if len(cur) >= 2:
            ref = _bearing_rad(points[cur[0]], points[cur[-1]])
            here = _bearing_rad(points[cur[-1]], points[i])
            if abs(math.remainder(here - ref, 2 * math.pi)) > math.radians(COLLINEAR_DEG):
                runs.append(cur)
                cur = [i]
                continue
        cur.append(i)
    if len(cur) >= 2:
        runs.append(cur)
    return [r for r in runs if len(r) >= 2]


def lines_from_stored_items(source: str, where: str, waypoints: Sequence[StoredWaypoint],
                            trigger_on: CarriedItem | None, before: Sequence[CarriedItem],
                            turnaround_m: float) -> tuple[SurveyLine, ...]:
    """The camera lines of a QGC survey's stored waypoints (see the module docstring).

    ``trigger_on`` is the survey's first DO_SET_CAM_TRIGG_DIST with param1 > 0 (None: no trigger);
    ``before`` its other camera items before the first line (replayed at the first line start).

    Raises
    ------
    MissionFileError
        When the stored items hold no line (fewer than 2 distinct waypoints in a row).
    """
    if not waypoints:
        raise MissionFileError(f"{source}: {where}.TransectStyleComplexItem.Items has no waypoints; a survey needs at "
                               f"least one camera line (2 waypoints)")
    lat0, lon0 = waypoints[0].lat_deg, waypoints[0].lon_deg
    pts = [_xy(w.lat_deg, w.lon_deg, lat0, lon0) for w in waypoints]
    runs = _runs(pts)
    if not runs:
        raise MissionFileError(f"{source}: {where}.TransectStyleComplexItem.Items has no camera line: its "
                               f"{len(waypoints)} waypoint(s) do not make a straight segment")
    dist = trigger_on.params[0] if trigger_on is not None else 0.0
    lines: list[SurveyLine] = []
    tol = max(1.0, 0.05 * turnaround_m)
    for run in runs:
        a, b = run[0], run[-1]
        ext = 0.0
        if (turnaround_m > 0 and len(run) >= 4 and abs(math.dist(pts[run[0]], pts[run[1]]) - turnaround_m) <= tol
                and abs(math.dist(pts[run[-2]], pts[run[-1]]) - turnaround_m) <= tol):
            a, b, ext = run[1], run[-2], turnaround_m
        n = len(lines) + 1
        on: tuple[CarriedItem, ...] = (trigger_item(f"{where} line {n} start", dist, trigger_on),) if dist > 0 else ()
        off = (trigger_item(f"{where} line {n} end", 0.0, trigger_on),) if dist > 0 else ()
        if n == 1:
            on = tuple(before) + on
        lines.append(SurveyLine(number=n, start_lat_deg=waypoints[a].lat_deg, start_lon_deg=waypoints[a].lon_deg,
                                end_lat_deg=waypoints[b].lat_deg, end_lon_deg=waypoints[b].lon_deg, turnaround_m=ext,
                                trigger_distance_m=dist, on_items=on, off_items=off))
    return tuple(lines)


def lines_from_polygon(polygon_deg: Sequence[tuple[float, float]], line_spacing_m: float, angle_deg: float,
                       trigger_distance_m: float) -> tuple[SurveyLine, ...]:
    """Parallel lines clipped to a polygon (see the module docstring); ``()`` when none crosses it.

    Raises
    ------
    ValueError
        When more than :data:`MAX_LINES` lines would cross the polygon (the message says how many).
    """
    from shapely.geometry import LineString, MultiLineString, Polygon  # only with a survey polygon

    lat0 = sum(v[0] for v in polygon_deg) / len(polygon_deg)
    lon0 = polygon_deg[0][1]
    xy = [_xy(lat, lon, lat0, lon0) for lat, lon in polygon_deg]
    poly = Polygon(xy)
    a = math.radians(angle_deg)
    ux, uy = math.sin(a), math.cos(a)  # along the lines (compass angle)
    px, py = uy, -ux  # across them (to the right)
    across = [x * px + y * py for x, y in xy]
    along = [x * ux + y * uy for x, y in xy]
    mid = 0.5 * (min(across) + max(across))
    lo, hi = min(along) - 1.0, max(along) + 1.0
    half = 0.5 * (max(across) - min(across))
    k_max = int(half / line_spacing_m + 1.0)
    if 2 * k_max > MAX_LINES:
        raise ValueError(f"{line_spacing_m:g} m apart, about {2 * k_max} lines cross the polygon; at most {MAX_LINES}")
    offsets = [mid + (k + 0.5) * line_spacing_m for k in range(-k_max - 1, k_max + 1)]
    lines: list[SurveyLine] = []
    for off in offsets:
        if not min(across) < off < max(across):
            continue
        seg = LineString([(off * px + lo * ux, off * py + lo * uy), (off * px + hi * ux, off * py + hi * uy)])
        cut = seg.intersection(poly)
        pieces = list(cut.geoms) if isinstance(cut, MultiLineString) else [cut]
        pieces = [p for p in pieces if isinstance(p, LineString) and p.length > 1e-6]
        pieces.sort(key=lambda p: p.coords[0][0] * ux + p.coords[0][1] * uy)
        for piece in pieces:
            (x0, y0), (x1, y1) = piece.coords[0], piece.coords[-1]
            if (x1 - x0) * ux + (y1 - y0) * uy < 0:
                (x0, y0), (x1, y1) = (x1, y1), (x0, y0)
            if len(lines) % 2 == 1:
                (x0, y0), (x1, y1) = (x1, y1), (x0, y0)
            n = len(lines) + 1
            s, e = _latlon(x0, y0, lat0, lon0), _latlon(x1, y1, lat0, lon0)
            on = (trigger_item(f"survey line {n} start", trigger_distance_m),) if trigger_distance_m > 0 else ()
            off_items = (trigger_item(f"survey line {n} end", 0.0),) if trigger_distance_m > 0 else ()
            lines.append(SurveyLine(number=n, start_lat_deg=s[0], start_lon_deg=s[1], end_lat_deg=e[0],
                                    end_lon_deg=e[1], trigger_distance_m=trigger_distance_m, on_items=on,
                                    off_items=off_items))
    return tuple(lines)


def median_spacing_m(lines: Sequence[SurveyLine]) -> float:
    """The median distance between the midpoints of consecutive lines across their direction (0 for one line)."""
    if len(lines) < 2:
        return 0.0
    lat0, lon0 = lines[0].start_lat_deg, lines[0].start_lon_deg
    a = _xy(lines[0].start_lat_deg, lines[0].start_lon_deg, lat0, lon0)
    b = _xy(lines[0].end_lat_deg, lines[0].end_lon_deg, lat0, lon0)
    h = _bearing_rad(a, b)
    px, py = math.cos(h), -math.sin(h)
    acc = []
    for ln in lines:
        s = _xy(ln.start_lat_deg, ln.start_lon_deg, lat0, lon0)
        e = _xy(ln.end_lat_deg, ln.end_lon_deg, lat0, lon0)
        acc.append(0.5 * ((s[0] + e[0]) * px + (s[1] + e[1]) * py))
    acc.sort()
    gaps = sorted(b - a for a, b in itertools.pairwise(acc) if b - a > 1e-3)
    return gaps[len(gaps) // 2] if gaps else 0.0
