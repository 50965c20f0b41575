"""What ``gcsplan plan``/``run`` read and add around the pipeline: ``--zones``, and repairing a QGC mission.

- :func:`load_mission_input`: a mission YAML (:func:`~gcsplan.mission.load_mission`), or a QGroundControl
  ``.plan`` or QGC WPL 110 ``.waypoints`` (``.txt``) read as a route to repair
  (:func:`~gcsplan.mission.qgc_repair.mission_from_plan`; a ``.waypoints`` file is read by
  :func:`gcsplan.export.wpl.read_wpl` and made a plan by :func:`plan_of_waypoints`), plus the zones of
  ``--zones`` files.
- :func:`original_route_findings`: what was wrong with the plan's own route, leg by leg and turn by
  turn (legs that cross a zone or its margin, turns tighter than the aircraft can fly), for the report.
- :func:`carry_plan_extras`: the repaired ``mission.plan`` gets the input's ``geoFence`` back, followed by
  exclusion fences for the zones of ``--zones``, and the input's ``rallyPoints`` unless the export placed rally
  points of its own (``export.rally: auto``: those fit the repaired route, and are kept); not a section of an old
  version, which QGC ignores; and the top-level and ``mission`` keys of the input that gcsplan does not know.
  :func:`repaired_rows` says whose rally points the plan carries.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.app.solve import build_problem
from gcsplan.app.survey import expand_survey
from gcsplan.errors import MissionFileError
from gcsplan.metrics import RouteLeg
from gcsplan.mission import Mission, load_mission
from gcsplan.mission.plan_file import (
    GEOFENCE_VERSION,
    PlanFile,
    PlanHome,
    PlanMission,
    PlanSimpleItem,
    loads_plan_file,
)
from gcsplan.mission.qgc_repair import PlanRoute, RepairOptions, mission_from_plan, route_from_plan
from gcsplan.mission.route import add_zone_files
from gcsplan.planner.problem import PlanningProblem

_FLAGS = {"min_turn_radius_m": "--min-turn-radius-m", "safety_margin_m": "--safety-margin-m",
          "cruise_speed_m_s": "--cruise-speed-m-s", "start_heading_deg": "--start-heading-deg",
          "goal_heading_deg": "--goal-heading-deg"}


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionInput:
    """The mission to plan, and the QGC route it repairs (None for a mission YAML)."""

    mission: Mission
    route: PlanRoute | None = None

    @property
    def notes(self) -> tuple[str, ...]:
        """Lines for the report and summary: what a repaired plan could not carry over, and its findings."""
        if self.route is None:
            return ()
        return self.route.not_placed + self.route.notes + original_route_findings(self.route)


#: the rally points version QGroundControl reads (it ignores others)
_RALLY_VERSION = 2
#: top-level and ``mission`` keys gcsplan reads or writes itself; other keys of an input plan are carried
_KNOWN_KEYS = frozenset(("fileType", "geoFence", "groundStation", "mission", "rallyPoints", "version", "gcsplan"))
_KNOWN_MISSION_KEYS = frozenset(("cruiseSpeed", "firmwareType", "globalPlanAltitudeMode", "hoverSpeed", "items",
                                 "plannedHomePosition", "vehicleType", "version"))


def is_waypoints_file(path: str | os.PathLike[str]) -> bool:
    """True for a QGC WPL 110 mission: a ``.waypoints`` file, or a ``.txt`` file whose first line is ``QGC WPL``."""
    file = Path(path)
    suffix = file.suffix.lower()
    if suffix == ".waypoints":
        return True
    if suffix != ".txt":
        return False
    try:
        with file.open(encoding="utf-8-sig", errors="replace") as fp:
            return fp.readline(64).strip().startswith("QGC WPL")
    except OSError:
        return False


def is_qgc_plan(path: str | os.PathLike[str]) -> bool:
    """True for a mission to repair: a ``.plan`` file name (a QGroundControl plan) or a QGC WPL 110 file."""
    return Path(path).suffix.lower() == ".plan" or is_waypoints_file(path)


def plan_of_waypoints(path: str | os.PathLike[str]) -> PlanFile:
    """A QGC WPL 110 file (read by :func:`gcsplan.export.wpl.read_wpl`) as a plan to repair.

    Row 0 is the planned home (its altitude is AMSL); rows 1.. are the mission items, named ``row <n>`` in
    messages. The file has no cruise speed, fence or rally points.

    Raises
    ------
    MissionFileError
        When the file is not a valid QGC WPL 110 file (naming the line and field).
    """
    from gcsplan.export.wpl import read_wpl
    from gcsplan.mavlink.frames import GLOBAL_FRAMES
    from gcsplan.units import deg_e7_to_deg

    pkg = read_wpl(path)
    items = []
    for it in pkg.items[1:]:
        lat, lon = ((deg_e7_to_deg(it.x), deg_e7_to_deg(it.y)) if it.frame in GLOBAL_FRAMES
                    else (float(it.x), float(it.y)))
        items.append(PlanSimpleItem(index=it.seq - 1, label=f"row {it.seq}", command=it.command, frame=it.frame,
                                    auto_continue=bool(it.autocontinue),
                                    params=(it.param1, it.param2, it.param3, it.param4, lat, lon, it.z)))
    home = PlanHome(lat_deg=pkg.home_lat_deg, lon_deg=pkg.home_lon_deg, alt_amsl_m=pkg.home_alt_m)
    return PlanFile(source=str(path), version=None, mission=PlanMission(home=home, items=tuple(items)),
                    geofence=None, rally=None, document={})


def _waypoints_route(path: str | os.PathLike[str], opts: RepairOptions) -> PlanRoute:
    """The route of a ``.waypoints`` file to repair: as a ``.plan``, but the cruise speed is required."""
    plan_file = plan_of_waypoints(path)
    if opts.min_turn_radius_m is not None and opts.safety_margin_m is not None and opts.cruise_speed_m_s is None:
        name = Path(path).name
        raise MissionFileError(f"{path}: a QGC WPL (.waypoints) mission has no cruise speed; --cruise-speed-m-s is "
                               f"required (e.g. gcsplan plan {name} --min-turn-radius-m {opts.min_turn_radius_m:g} "
                               f"--safety-margin-m {opts.safety_margin_m:g} --cruise-speed-m-s 22)")
    return route_from_plan(plan_file, opts, kind="QGC WPL mission")


def load_mission_input(path: str | os.PathLike[str], *, zones: Sequence[str | os.PathLike[str]] = (),
                       options: RepairOptions | None = None) -> MissionInput:
    """The mission of ``gcsplan plan PATH [--zones FILE ...]`` (a ``.plan`` is read as a route to repair).

    Raises
    ------
    MissionFileError
        When a file is invalid, a ``.plan`` lacks a required option, or a ``.plan`` option is given
        with a mission YAML (which carries those values itself).
    """
    opts = options or RepairOptions()
    if is_qgc_plan(path):
        route = _waypoints_route(path, opts) if is_waypoints_file(path) else mission_from_plan(path, opts)
        return MissionInput(mission=expand_survey(add_zone_files(route.mission, zones)), route=route)
    given = [flag for name, flag in _FLAGS.items() if getattr(opts, name) is not None]
    if given:
        raise MissionFileError(f"{path}: {given[0]} applies to a QGroundControl .plan only; a mission file sets "
                               f"its aircraft, margin and headings itself")
    return MissionInput(mission=expand_survey(add_zone_files(load_mission(path), zones)))


def _segment_clearance_m(problem: PlanningProblem, a: tuple[float, float], b: tuple[float, float]
                         ) -> tuple[float, str]:
    """Smallest distance from the straight leg a-b to a zone boundary (negative inside) and the zone."""
    best, name = math.inf, ""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    ll = dx * dx + dy * dy
    for z in problem.zones:
        t = 0.0 if ll == 0 else min(1.0, max(0.0, ((z.x_m - ax) * dx + (z.y_m - ay) * dy) / ll))
        d = math.hypot(ax + t * dx - z.x_m, ay + t * dy - z.y_m) - z.radius_m
        if d < best:
            best, name = d, z.name
    if problem.polygons:
        n = max(2, math.ceil(math.sqrt(ll) / max(problem.margin_m / 4.0, problem.min_turn_radius_m / 50.0)) + 1)
        u = np.linspace(0.0, 1.0, n)
        for p in problem.polygons:
            d = float(_poly.point_signed_distance(_poly.counter_clockwise(p.array), ax + u * dx, ay + u * dy).min())
            if d < best:
                best, name = d, p.name
    return best, name


def original_route_findings(route: PlanRoute) -> tuple[str, ...]:
    """The input route's problems: straight legs crossing a zone or its margin, turns too tight to fly.

    A turn through the angle ``a`` at a waypoint flown on the minimum turn radius ``R`` starts
    ``R tan(a/2)`` before the waypoint; it is too tight when that is more than half of a neighbouring leg.
    """
    frame, problem = build_problem(route.mission)
    e, n = frame.to_local(lat_deg=np.array([it.lat_deg for it in route.items]),
                          lon_deg=np.array([it.lon_deg for it in route.items]))
    pts = [(float(x), float(y)) for x, y in zip(np.atleast_1d(e), np.atleast_1d(n), strict=True)]
    margin, r = problem.margin_m, problem.min_turn_radius_m
    out: list[str] = []
    for i in range(len(pts) - 1):
        clr, zone = _segment_clearance_m(problem, pts[i], pts[i + 1])
        if clr <= margin:
            what = "crosses" if clr < 0 else "comes within the margin of"
            out.append(f"original route: leg {i + 1} ({route.items[i].where} -> {route.items[i + 1].where}) "
                       f"{what} {zone} ({clr:.1f} m from it, margin {margin:g} m)")
    for i in range(1, len(pts) - 1):
        (x0, y0), (x1, y1), (x2, y2) = pts[i - 1], pts[i], pts[i + 1]
        l1, l2 = math.hypot(x1 - x0, y1 - y0), math.hypot(x2 - x1, y2 - y1)
        turn = abs(math.remainder(math.atan2(y2 - y1, x2 - x1) - math.atan2(y1 - y0, x1 - x0), 2 * math.pi))
        need = r * math.tan(turn / 2.0) if turn < math.pi - 1e-9 else math.inf
        if need > 0.5 * min(l1, l2):
            out.append(f"original route: the turn of {math.degrees(turn):.0f} deg at {route.items[i].where} is too "
                       f"tight: on R_min {r:g} m it needs {need:.0f} m of each leg, the legs are {l1:.0f} m "
                       f"and {l2:.0f} m")
    return tuple(out)


def carry_plan_extras(plan_path: Path, route: PlanRoute, mission: Mission) -> dict[str, Any]:
    """Put the input plan's ``geoFence`` and ``rallyPoints`` into the repaired ``plan_path`` (atomically).

    The written plan's own fence is the mission's zones in order: the input's exclusion fences first
    (already in the input's geoFence, which is copied as it is, inclusion fences and all), then those of
    ``--zones``, which are appended. Rally points the written plan has (placed by the export for the repaired
    route, ``export.rally: auto``) are kept; without them, the input's are copied. A geoFence or rallyPoints
    section of another version than 2 (which QGroundControl ignores) is not copied: the written plan keeps its
    own. Top-level and ``mission`` keys of the input that gcsplan does not know (a fork's additions) are copied
    as they are. Returns the new document.
    """
    from gcsplan.export.atomic import write_atomic

    written = loads_plan_file(plan_path.read_text(encoding="utf-8"), str(plan_path))
    doc = dict(written.document)
    src = route.plan
    if src.geofence is not None and src.geofence.version == GEOFENCE_VERSION and written.geofence is not None:
        own = [f for f in mission.zone_files if Path(f.source).resolve() == Path(route.mission.source).resolve()]
        n_circles = sum(len(f.circles) for f in own)
        n_polygons = sum(len(f.polygons) for f in own)
        fence = copy.deepcopy(src.document["geoFence"])
        fence.setdefault("circles", [])
        fence.setdefault("polygons", [])
        fence["circles"] += written.document["geoFence"]["circles"][n_circles:]
        fence["polygons"] += written.document["geoFence"]["polygons"][n_polygons:]
        doc["geoFence"] = fence
    placed = written.rally is not None and bool(written.rally.points)
    if src.rally is not None and src.rally.version == _RALLY_VERSION and not placed:
        doc["rallyPoints"] = src.document["rallyPoints"]
    doc.update({k: v for k, v in src.document.items() if k not in _KNOWN_KEYS and k not in doc})
    src_mission = src.document.get("mission")
    if isinstance(src_mission, dict) and isinstance(doc.get("mission"), dict):
        extra = {k: v for k, v in src_mission.items() if k not in _KNOWN_MISSION_KEYS and k not in doc["mission"]}
        if extra:
            doc["mission"] = {**doc["mission"], **extra}
    write_atomic(plan_path, json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n")
    return doc


def _or_nan(value: float | None) -> float:
    return math.nan if value is None else value


def input_rows(inp: MissionInput, legs: Sequence[RouteLeg] | None, fmt: Callable[[float], str]
               ) -> list[tuple[str, str]]:
    """Summary rows for the zone files, the route legs (``metrics.route_legs``) and a repaired plan's notes.

    ``fmt`` formats a length in metres for the aircraft's scale.
    """
    m = inp.mission
    rows: list[tuple[str, str]] = []
    for f in m.zone_files:
        rows.append(("zones from", f"{f.source} ({f.format.value}): {len(f.circles)} circle(s), "
                                   f"{len(f.polygons)} polygon(s), {len(f.left_out)} left out"))
        rows += [("left out", f"{o.name} ({Path(o.source).name}): {o.reason}") for o in f.left_out]
        rows += [("note", n) for n in f.notes]
    for leg in legs or ():
        text = f"{leg.leg}: {leg.from_label} -> {leg.to_label} {leg.status}"
        s = leg.solved
        if s is not None:
            text += f", {fmt(_or_nan(s.length_m))}"
            if s.min_clearance_zone:
                text += f", min clearance {fmt(_or_nan(s.min_clearance_m))} to {s.min_clearance_zone}"
        rows.append(("leg", text))
    if inp.route is not None:
        rows += [("not placed", n) for n in inp.route.not_placed]
        rows += [("note", n) for n in inp.route.notes]
        rows += [("original", n.removeprefix("original route: ")) for n in original_route_findings(inp.route)]
    return rows


def _rally_text(doc: dict[str, Any], route: PlanRoute | None) -> str:
    """``2 rally point(s) (the input's)``, or ``3 rally point(s) (placed by gcsplan; the input's 2 not carried)``."""
    rally = (doc.get("rallyPoints") or {}).get("points") or []
    text = f"{len(rally)} rally point(s)"
    if route is None or not rally:
        return text
    src = route.plan.document.get("rallyPoints")
    if isinstance(src, dict) and src == doc.get("rallyPoints"):
        return text + " (the input's)"
    n_input = len(route.plan.rally.points) if route.plan.rally is not None else 0
    return text + " (placed by gcsplan" + (f"; the input's {n_input} not carried)" if n_input else ")")


def repaired_rows(plan_path: Path, doc: dict[str, Any], route: PlanRoute | None = None) -> list[tuple[str, str]]:
    """The summary row of a repaired plan: where it is and what of the input it carries (a QGC WPL input has no
    fence of its own: ``route`` says which; and whose rally points: the input's, or those the export placed)."""
    fence = doc.get("geoFence") or {}
    rally = _rally_text(doc, route)
    counts = f"{len(fence.get('circles') or [])} circle(s), {len(fence.get('polygons') or [])} polygon(s)"
    if route is not None and route.plan.geofence is None and not route.plan.document:
        return [("repaired", f"{plan_path} with a geoFence of its zones ({counts}; the QGC WPL input has none) "
                             f"and {rally}")]
    return [("repaired", f"{plan_path} with the input's geoFence ({counts}) and {rally}")]
