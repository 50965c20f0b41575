"""Mission files: the frozen input types and :func:`load_mission`, which validates every field.

The only module that imports yaml. Errors name the file, the field path, the value and what is
expected, e.g. ``missions/x.yaml: no_fly_zones[2].radius_m must be > 0, got -3``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_value as _show
from gcsplan.mission.export_options import ExportOptions, parse_export_options
from gcsplan.mission.landing import (
    DEFAULT_MAX_CLIMB_RATE_M_S,
    DEFAULT_MAX_SINK_RATE_M_S,
    Landing,
    check_landing_clear,
    faf_lat_lon,
    parse_landing,
)
from gcsplan.mission.outline import has_area, outline_problem, plane_view
from gcsplan.mission.route import (
    ALT_RANGE_M,
    CarriedItem,
    ViaPoint,
    parse_via,
    read_mission_zone_files,
    zone_altitude_band_m,
)
from gcsplan.mission.runway import RunwayStart, check_runway_clear, parse_runway
from gcsplan.mission.survey import Survey, SurveyRoute, lines_from_polygon
from gcsplan.mission.wind import parse_wind_block
from gcsplan.settings import PlannerConfig, PlannerMode
from gcsplan.wind import Wind, planning_radius_m

if TYPE_CHECKING:
    from gcsplan.mission.zone_files import ZoneFileResult

HEADING_REFERENCES = ("true", "grid")

PLANNER_KEYS: dict[str, type] = {
    "mode": str,
    "primitive_length_m": float,
    "cell_m": float,
    "n_headings": int,
    "collision_step_m": float,
    "output_step_m": float,
    "heuristic_weight": float,
    "connect_distance_m": float,
    "node_limit": int,
    "region_margin_m": float,
    "curvature_fractions": list,
    "time_budget_s": float,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class GeoPose:
    """A geodetic point with a compass heading (deg, 0 = north, clockwise)."""

    lat_deg: float
    lon_deg: float
    heading_deg: float
    #: the point's own altitude (m relative to home, ``alt_m``); None: the mission's ``altitude_m``
    alt_m: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class NoFlyZone:
    """A circular no-fly zone: centre and true radius (the safety margin is added by the planner)."""

    name: str
    lat_deg: float
    lon_deg: float
    radius_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class NoFlyPolygon:
    """A polygonal no-fly zone: its vertices as (lat_deg, lon_deg), in the file's order, without a
    closing vertex. Its edges are straight lines in the mission's local (azimuthal equidistant) plane."""

    name: str
    vertices_deg: tuple[tuple[float, float], ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class AircraftLimits:
    """Minimum turn radius and cruise speed; climb and sink limits (None: the SITL plane's TECS limits)."""

    min_turn_radius_m: float
    cruise_speed_m_s: float
    #: ``aircraft.max_climb_rate_m_s`` (None: TECS_CLMB_MAX of the SITL plane, 5 m/s; used by ``landing:``)
    max_climb_rate_m_s: float | None = None
    #: ``aircraft.max_sink_rate_m_s`` (None: TECS_SINK_MAX of the SITL plane, 5 m/s; used by ``landing:``)
    max_sink_rate_m_s: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Mission:
    """A validated mission file."""

    name: str
    source: str
    heading_reference: str
    start: GeoPose
    goal: GeoPose
    altitude_m: float
    aircraft: AircraftLimits
    safety_margin_m: float
    zones: tuple[NoFlyZone, ...]
    planner: PlannerConfig
    polygons: tuple[NoFlyPolygon, ...] = ()
    planner_overrides: tuple[tuple[str, Any], ...] = ()
    earth_radius_m: float = 6_371_000.0
    description: str = ""
    export: ExportOptions = field(default_factory=ExportOptions)
    #: route points between start and goal, in order (``via:``; :mod:`gcsplan.mission.route`)
    via: tuple[ViaPoint, ...] = ()
    #: the zone files read (``zones_from:``, ``--zones``); their zones are in ``zones`` and ``polygons``
    zone_files: tuple[ZoneFileResult, ...] = ()
    #: altitudes (m AMSL) flown from home to cruise, for zones with altitude bands
    zone_band_m: tuple[float, float] | None = None
    #: one steady wind over the whole mission (``wind:`` or ``--wind``; :mod:`gcsplan.mission.wind`), None: none
    wind: Wind | None = None
    #: non-navigation items carried into the exported mission after route points (a repaired QGC plan)
    carried_items: tuple[CarriedItem, ...] = ()
    #: camera lines to fly (a QGC survey or ``survey:``; :mod:`gcsplan.mission.survey`), None: none
    survey: Survey | None = None
    #: how the route flies them, once :func:`gcsplan.app.survey.expand_survey` made them via points
    survey_route: SurveyRoute | None = None
    #: the runway the mission ends on (``landing:``; :mod:`gcsplan.mission.landing`); ``goal`` is then its
    #: final-approach fix. None: the mission ends in a loiter at ``goal``
    landing: Landing | None = None
    #: the runway the mission takes off from (``start.runway``; :mod:`gcsplan.mission.runway`): ``start`` is where
    #: the take-off roll begins; ``export`` then has ``takeoff`` on and the climb-out of the roll and the climb.
    #: None: no runway (``export.takeoff`` alone climbs straight from ``start``)
    runway: RunwayStart | None = None

    @property
    def planning_radius_m(self) -> float:
        """The radius the planner uses: R_min, or in wind the conservative ground radius (:mod:`gcsplan.wind`)."""
        return planning_radius_m(self.aircraft.min_turn_radius_m, self.aircraft.cruise_speed_m_s, self.wind)


class _Reader:
    """Field-path aware checks that raise :class:`MissionFileError`."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> MissionFileError:
        return MissionFileError(f"{self.source}: {path or 'the top level'} {message}")

    def mapping(self, value: object, path: str, allowed: set[str], required: set[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path, f"must be a mapping, got {_show(value)}")
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                expected = ", ".join(sorted(allowed))
                raise self.fail(_join(path, str(key)), f"is not a known key (expected one of: {expected})")
        for key in sorted(required):
            if key not in value:
                raise self.fail(_join(path, key), "is required")
        return value

    def number(
        self, value: object, path: str, *, gt: float | None = None, ge: float | None = None,
        lt: float | None = None, le: float | None = None,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, f"must be a number, got {_show(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(path, f"must be finite, got {_show(value)}")
        if gt is not None and not v > gt:
            raise self.fail(path, f"must be > {gt:g}, got {_show(value)}")
        if ge is not None and not v >= ge:
            raise self.fail(path, f"must be >= {ge:g}, got {_show(value)}")
        if lt is not None and not v < lt:
            raise self.fail(path, f"must be < {lt:g}, got {_show(value)}")
        if le is not None and not v <= le:
            raise self.fail(path, f"must be <= {le:g}, got {_show(value)}")
        return v

    def integer(self, value: object, path: str, *, ge: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(path, f"must be a whole number, got {_show(value)}")
        if value < ge:
            raise self.fail(path, f"must be >= {ge}, got {_show(value)}")
        return int(value)

    def string(self, value: object, path: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(path, f"must be a non-empty string, got {_show(value)}")
        if choices is not None and value not in choices:
            raise self.fail(path, f"must be one of {', '.join(choices)}, got {_show(value)}")
        return value

    def geo_pose(self, value: object, path: str, extra_keys: frozenset[str] = frozenset()) -> GeoPose:
        """A pose mapping; ``extra_keys`` are allowed and left to the caller (``start.runway``)."""
        m = self.mapping(value, path, {"lat_deg", "lon_deg", "heading_deg", "alt_m", *extra_keys},
                         {"lat_deg", "lon_deg", "heading_deg"})
        return GeoPose(
            lat_deg=self.number(m["lat_deg"], f"{path}.lat_deg", ge=-90.0, le=90.0),
            lon_deg=self.number(m["lon_deg"], f"{path}.lon_deg", ge=-180.0, le=180.0),
            heading_deg=self.number(m["heading_deg"], f"{path}.heading_deg", ge=0.0, lt=360.0),
            alt_m=None if m.get("alt_m") is None else self.number(m["alt_m"], f"{path}.alt_m", ge=ALT_RANGE_M[0],
                                                                   le=ALT_RANGE_M[1]),
        )


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


TOP_KEYS = {
    "name", "description", "heading_reference", "start", "goal", "altitude_m", "aircraft",
    "safety_margin_m", "no_fly_zones", "planner", "earth_radius_m", "export", "via", "zones_from", "wind",
    "survey", "landing",
}
TOP_REQUIRED = {"start", "altitude_m", "aircraft", "safety_margin_m"}


def parse_mission(data: object, source: str) -> Mission:
    """Validate already-parsed YAML ``data``; ``source`` names the file in error messages."""
    rd = _Reader(source)
    top = rd.mapping(data, "", TOP_KEYS, TOP_REQUIRED)
    stem = Path(source).stem if source else "mission"
    name = rd.string(top.get("name", stem), "name")
    if any(c in name for c in "/\\\0") or name in (".", ".."):
        raise rd.fail("name", f"must be usable as a folder name (no '/' or '\\'), got {name!r}")
    description = str(top.get("description", "") or "")
    raw_ref = top.get("heading_reference", "true")
    if raw_ref is True:  # YAML reads a bare `true` as a boolean
        raw_ref = "true"
    ref = rd.string(raw_ref, "heading_reference", HEADING_REFERENCES)
    start = rd.geo_pose(top["start"], "start", frozenset({"runway"}))
    if "goal" in top and top.get("landing") is not None:
        raise rd.fail("landing", "and goal are both given; expected one of them (a landing's final-approach fix "
                                 "is the planner's goal)")
    if "goal" not in top and top.get("landing") is None:
        raise rd.fail("goal", "is required (or a landing: block)")
    altitude_m = rd.number(top["altitude_m"], "altitude_m", gt=0.0, le=100_000.0)
    ac = rd.mapping(top["aircraft"], "aircraft",
                    {"min_turn_radius_m", "cruise_speed_m_s", "max_climb_rate_m_s", "max_sink_rate_m_s"},
                    {"min_turn_radius_m", "cruise_speed_m_s"})
    aircraft = AircraftLimits(
        min_turn_radius_m=rd.number(ac["min_turn_radius_m"], "aircraft.min_turn_radius_m", gt=0.0),
        cruise_speed_m_s=rd.number(ac["cruise_speed_m_s"], "aircraft.cruise_speed_m_s", gt=0.0),
        max_climb_rate_m_s=None if ac.get("max_climb_rate_m_s") is None else rd.number(
            ac["max_climb_rate_m_s"], "aircraft.max_climb_rate_m_s", gt=0.0),
        max_sink_rate_m_s=None if ac.get("max_sink_rate_m_s") is None else rd.number(
            ac["max_sink_rate_m_s"], "aircraft.max_sink_rate_m_s", gt=0.0),
    )
    margin = rd.number(top["safety_margin_m"], "safety_margin_m", ge=0.0)
    earth = rd.number(top.get("earth_radius_m", 6_371_000.0), "earth_radius_m", ge=6.0e6, le=6.5e6)
    landing = parse_landing(
        rd, top.get("landing"), altitude_m=altitude_m, min_turn_radius_m=aircraft.min_turn_radius_m,
        cruise_speed_m_s=aircraft.cruise_speed_m_s,
        max_climb_rate_m_s=aircraft.max_climb_rate_m_s or DEFAULT_MAX_CLIMB_RATE_M_S,
        max_sink_rate_m_s=aircraft.max_sink_rate_m_s or DEFAULT_MAX_SINK_RATE_M_S)
    if landing is not None:
        if ref != "true":
            raise rd.fail("landing", f"needs heading_reference: true (the runway heading is a true heading), got "
                                     f"heading_reference {ref!r}")
        faf_lat, faf_lon = faf_lat_lon(landing, earth)
        goal = GeoPose(lat_deg=faf_lat, lon_deg=faf_lon, heading_deg=landing.heading_deg)
    else:
        goal = rd.geo_pose(top["goal"], "goal")

    zones, polygons = _zones(rd, top.get("no_fly_zones", []))
    wind = parse_wind_block(rd, top.get("wind"), aircraft.cruise_speed_m_s)
    config, overrides = _planner(rd, top.get("planner", {}),
                                 planning_radius_m(aircraft.min_turn_radius_m, aircraft.cruise_speed_m_s, wind))

    raw_export = top.get("export", {})
    if raw_export is None:
        raw_export = {}
    export = parse_export_options(raw_export, source)
    if top.get("landing") is not None and not (isinstance(raw_export, Mapping) and "rally" in raw_export):
        # the whole flight: a mission that lands has its failsafe returns made safe unless it says otherwise
        export = replace(export, rally="auto")
    runway = None
    if "runway" in top["start"]:
        if ref != "true":
            raise rd.fail("start.runway", f"needs heading_reference: true (the runway heading is a true heading), "
                                          f"got heading_reference {ref!r}")
        for key in ("takeoff_climb_angle_deg", "takeoff_pitch_deg"):
            if isinstance(raw_export, Mapping) and key in raw_export:
                other = "climb_angle_deg" if key == "takeoff_climb_angle_deg" else "pitch_deg"
                raise rd.fail(f"export.{key}", f"and start.runway are both given, got {_show(raw_export[key])}; "
                                               f"expected start.runway.{other} (a runway start's climb-out is the "
                                               f"roll and the climb)")
        if isinstance(raw_export, Mapping) and raw_export.get("takeoff") is False:
            raise rd.fail("export.takeoff", "is false with a start.runway, got false; expected true or no "
                                            "export.takeoff (a runway start takes off with NAV_TAKEOFF)")
        runway = parse_runway(rd, top["start"]["runway"], lat_deg=start.lat_deg, lon_deg=start.lon_deg,
                              heading_deg=start.heading_deg, altitude_m=altitude_m,
                              cruise_speed_m_s=aircraft.cruise_speed_m_s,
                              max_climb_rate_m_s=aircraft.max_climb_rate_m_s or DEFAULT_MAX_CLIMB_RATE_M_S,
                              default_pitch_deg=export.takeoff_pitch_deg)
        export = replace(export, takeoff=True, takeoff_pitch_deg=runway.pitch_deg,
                         takeoff_climb_angle_deg=runway.export_climb_angle_deg)
    via = parse_via(rd, top.get("via"))
    home_known = isinstance(raw_export, Mapping) and "home_altitude_amsl_m" in raw_export
    own = [start.alt_m, *(v.alt_m for v in via), goal.alt_m]
    flown = [altitude_m if a is None else a for a in own] if any(a is not None for a in own) else []
    band = zone_altitude_band_m(altitude_m, export.home_altitude_amsl_m if home_known else None, flown)
    zone_files = read_mission_zone_files(rd, top.get("zones_from"), base_dir=Path(source).parent, band_m=band,
                                         taken_names=[z.name for z in zones] + [p.name for p in polygons])
    zones += [z for r in zone_files for z in r.circles]
    polygons += [p for r in zone_files for p in r.polygons]
    if landing is not None:
        check_landing_clear(rd, landing, zones, polygons, margin_m=margin,
                            min_turn_radius_m=aircraft.min_turn_radius_m, earth_radius_m=earth)
    if runway is not None:
        check_runway_clear(rd, runway, zones, polygons, margin_m=margin, earth_radius_m=earth)

    return Mission(
        name=name,
        source=source,
        heading_reference=ref,
        start=start,
        goal=goal,
        altitude_m=altitude_m,
        aircraft=aircraft,
        safety_margin_m=margin,
        zones=tuple(zones),
        polygons=tuple(polygons),
        planner=config,
        planner_overrides=tuple(sorted(overrides.items())),
        earth_radius_m=earth,
        description=description,
        export=export,
        via=via,
        zone_files=zone_files,
        zone_band_m=band,
        wind=wind,
        survey=_survey(rd, top.get("survey"), altitude_m, len(via)),
        landing=landing,
        runway=runway,
    )


SURVEY_KEYS = {"polygon", "line_spacing_m", "angle_deg", "trigger_distance_m"}


def _survey(rd: _Reader, raw: object, altitude_m: float, n_via: int) -> Survey | None:
    """``survey: {polygon, line_spacing_m, angle_deg?, trigger_distance_m?}``: lines flown after the via points."""
    if raw is None:
        return None
    m = rd.mapping(raw, "survey", SURVEY_KEYS, {"polygon", "line_spacing_m"})
    polygon = _polygon_vertices(rd, m["polygon"], "survey.polygon")
    spacing = rd.number(m["line_spacing_m"], "survey.line_spacing_m", gt=0.0)
    angle = rd.number(m.get("angle_deg", 0.0), "survey.angle_deg", ge=0.0, lt=360.0)
    trigger = rd.number(m.get("trigger_distance_m", 0.0), "survey.trigger_distance_m", ge=0.0)
    try:
        lines = lines_from_polygon(polygon, spacing, angle, trigger)
    except ValueError as exc:
        raise rd.fail("survey.line_spacing_m", f"is too small for the polygon: {exc}") from None
    if not lines:
        raise rd.fail("survey", f"has no camera lines: no line {spacing:g} m apart at {angle:g} deg crosses the "
                                f"polygon; expected a line_spacing_m smaller than the polygon's width")
    return Survey(where="survey", kind="polygon", lines=lines, altitude_m=altitude_m, after_via=n_via,
                  line_spacing_m=spacing)


def _zones(rd: _Reader, raw_zones: object) -> tuple[list[NoFlyZone], list[NoFlyPolygon]]:
    """The ``no_fly_zones`` list: circles and polygons, names unique across both."""
    if raw_zones is None:
        raw_zones = []
    if not isinstance(raw_zones, list):
        raise rd.fail("no_fly_zones", f"must be a list, got {_show(raw_zones)}")
    zones: list[NoFlyZone] = []
    polygons: list[NoFlyPolygon] = []
    seen: dict[str, int] = {}
    for i, z in enumerate(raw_zones):
        p = f"no_fly_zones[{i}]"
        if isinstance(z, Mapping) and "vertices" in z:
            zm = rd.mapping(z, p, {"name", "vertices"}, {"name", "vertices"})
        else:
            zm = rd.mapping(z, p, {"name", "lat_deg", "lon_deg", "radius_m", "vertices"},
                            {"name", "lat_deg", "lon_deg", "radius_m"})
        zname = rd.string(zm["name"], f"{p}.name")
        if zname in seen:
            raise rd.fail(f"{p}.name", f"must be unique, got {zname!r} (also no_fly_zones[{seen[zname]}].name)")
        seen[zname] = i
        if "vertices" in zm:
            verts = _polygon_vertices(rd, zm["vertices"], f"{p}.vertices")
            polygons.append(NoFlyPolygon(name=zname, vertices_deg=verts))
            continue
        zones.append(
            NoFlyZone(
                name=zname,
                lat_deg=rd.number(zm["lat_deg"], f"{p}.lat_deg", ge=-90.0, le=90.0),
                lon_deg=rd.number(zm["lon_deg"], f"{p}.lon_deg", ge=-180.0, le=180.0),
                radius_m=rd.number(zm["radius_m"], f"{p}.radius_m", gt=0.0),
            )
        )
    return zones, polygons


def _planner(rd: _Reader, raw_planner: object, min_turn_radius_m: float) -> tuple[PlannerConfig, dict[str, Any]]:
    """The ``planner`` block: paper defaults for the aircraft, with the file's overrides checked."""
    if raw_planner is None:
        raw_planner = {}
    pm = rd.mapping(raw_planner, "planner", set(PLANNER_KEYS), set())
    overrides: dict[str, Any] = {}
    for key, kind in PLANNER_KEYS.items():
        if key not in pm:
            continue
        p = f"planner.{key}"
        v = pm[key]
        if kind is float:
            overrides[key] = rd.number(v, p)
        elif kind is int:
            overrides[key] = rd.integer(v, p, ge=1)
        elif kind is str:
            overrides[key] = rd.string(v, p, tuple(m.value for m in PlannerMode))
        else:
            if not isinstance(v, list) or not v:
                raise rd.fail(p, f"must be a non-empty list of numbers, got {_show(v)}")
            overrides[key] = tuple(rd.number(x, f"{p}[{j}]", ge=-1.0, le=1.0) for j, x in enumerate(v))
    config = PlannerConfig.for_radius(min_turn_radius_m, **overrides)
    for fld, value, reason in config.problems(min_turn_radius_m):
        raise rd.fail(f"planner.{fld}", f"{reason}, got {_show(value)}")
    return config, overrides


def _polygon_vertices(rd: _Reader, value: object, path: str) -> tuple[tuple[float, float], ...]:
    """Validate a polygon's vertex list: [[lat_deg, lon_deg], ...], >= 3 distinct vertices, simple.

    A last vertex equal to the first (a closed ring, as GeoJSON writes it) is dropped.
    """
    if not isinstance(value, list):
        raise rd.fail(path, f"must be a list of [lat_deg, lon_deg] pairs, got {_show(value)}")
    verts: list[tuple[float, float]] = []
    for j, v in enumerate(value):
        if not isinstance(v, list | tuple) or len(v) != 2:
            raise rd.fail(f"{path}[{j}]", f"must be a [lat_deg, lon_deg] pair, got {_show(v)}")
        lat = rd.number(v[0], f"{path}[{j}][0]", ge=-90.0, le=90.0)
        lon = rd.number(v[1], f"{path}[{j}][1]", ge=-180.0, le=180.0)
        verts.append((lat, lon))
    if len(verts) >= 2 and verts[-1] == verts[0]:
        verts.pop()
    if len(verts) < 3:
        raise rd.fail(path, f"needs at least 3 distinct vertices, got {len(verts)}")
    first: dict[tuple[float, float], int] = {}
    for j, v in enumerate(verts):
        k = first.setdefault(v, j)
        if k != j:
            raise rd.fail(f"{path}[{j}]", f"repeats vertex {k} ({v[0]:g}, {v[1]:g}); vertices must be distinct")
    # planar checks on an equirectangular view (the polygon is small against the Earth)
    xy, _ = plane_view(verts)
    if not has_area(xy):
        raise rd.fail(path, "has zero area (all vertices on one line); the polygon must enclose an area")
    problem = outline_problem(xy)
    if problem is not None:
        if problem.edges is None:
            kind = problem.reason.split("[", 1)[0].strip().lower() or "invalid outline"
            raise rd.fail(path + ":", f"{kind}; the polygon must be simple")
        i, j = problem.edges
        raise rd.fail(path + ":", f"edges {i} and {j} cross; the polygon must be simple "
                                  f"(edge i runs from vertex i to vertex i+1)")
    return tuple(verts)


def read_text_file(path: str | os.PathLike[str], encoding: str = "utf-8") -> str:
    """The text of an input file; :class:`MissionFileError` naming it when it is missing or unreadable."""
    try:
        return Path(path).read_text(encoding=encoding)
    except FileNotFoundError:
        raise MissionFileError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{path}: cannot read: {exc}") from None


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read and validate a mission YAML file.

    Raises
    ------
    MissionFileError
        When the file cannot be read or parsed, or any field is invalid.
    """
    source = str(path)
    text = read_text_file(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        position = getattr(exc, "position", None)  # a yaml.reader.ReaderError (a character YAML does not allow)
        if mark is None and isinstance(position, int):
            where = f" at character {position + 1}"
        problem = (getattr(exc, "problem", None) or str(exc)).split("\n")[0]
        raise MissionFileError(f"{source}: not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise MissionFileError(f"{source}: not readable YAML: it is nested too deeply") from None
    except ValueError as exc:  # a number of more than 4300 digits
        raise MissionFileError(f"{source}: not readable YAML: {str(exc).split(';')[0]}") from None
    if data is None:
        raise MissionFileError(f"{source}: the file is empty; expected a mission mapping")
    return parse_mission(data, source)
