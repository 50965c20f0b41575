"""The closed loop around the construction: re-plan with more clearance around the zones the flight needs.

:func:`export_with_replans` exports a plan; when the construction (:mod:`gcsplan.asflown.construct`) finds
that the simulated flight cannot keep the margin, the zones it names are inflated by ``2^round × (deficit +
buffer)`` and the mission is planned again (at most :data:`REPLAN_ROUNDS` times). The re-planned
trajectory is judged against the *true* zones: only the planner sees the inflated ones. When no re-plan
succeeds, the :class:`~gcsplan.asflown.construct.AsFlownInfeasibleError` is raised with the zones named:
the pipeline turns it into the planning outcome ``infeasible_as_flown``.

:func:`climbout_problem` moves the planning start to the end of the take-off climb-out
(``export.takeoff``), so the climb is part of the path and the aircraft joins the first leg on heading.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from gcsplan.asflown.build import export_options_of
from gcsplan.asflown.construct import AsFlownInfeasibleError, default_buffer_m
from gcsplan.errors import MissionFileError
from gcsplan.mission import Mission, NoFlyPolygon
from gcsplan.mission.survey import unexpanded
from gcsplan.planner.problem import PlanningProblem, PlanStatus
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult
from gcsplan.units import format_length_m

T = TypeVar("T")

#: re-plans tried before a mission is reported as infeasible as flown
REPLAN_ROUNDS = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class Replanned:
    """How the exported mission came about: the plan it follows, re-plans and the extra clearance per zone."""

    result: PlanResult
    replans: int = 0
    inflation_m: dict[str, float] = field(default_factory=dict)
    #: a repaired survey's turns left out of its order (:attr:`gcsplan.mission.survey.Survey.avoid_turns`)
    avoided_turns: tuple[tuple[int, int], ...] = ()

    def note(self) -> str:
        """One sentence for the report ('' without re-plans)."""
        if not self.replans:
            return ""
        r = self.result.mission.aircraft.min_turn_radius_m
        parts = []
        if self.inflation_m:
            parts.append("with more clearance around " + ", ".join(
                f"{k} +{format_length_m(v, r)}" for k, v in sorted(self.inflation_m.items())))
        if self.avoided_turns:
            parts.append("without the survey turns " + ", ".join(
                f"{_turn_end(a, 'before')} -> {_turn_end(b, 'after')}" for a, b in self.avoided_turns))
        length_m = self.result.trajectory.length_m if self.result.trajectory is not None else math.nan
        return (f"as flown: re-planned {self.replans}x {' and '.join(parts)}; the exported mission "
                f"follows the re-planned path ({format_length_m(length_m, r)})")


def _turn_end(line: int, point: str) -> str:
    """A turn's end in words: ``line 3``, ``line 3r`` (reversed) or the route point before or after the survey."""
    return f"the point {point} the survey" if line == 0 else f"line {abs(line)}{'r' if line < 0 else ''}"


def with_true_zones(replanned: PlanResult, original: PlanResult) -> PlanResult:
    """The re-planned trajectory with the original mission and true zones (what the export must clear); a survey
    keeps the re-planned mission (its lines may be in another order), with the true zones."""
    mission = original.mission
    if mission.survey_route is not None:
        mission = replace(replanned.mission, zones=mission.zones, polygons=mission.polygons)
    return replace(replanned, mission=mission,
                   problem=replace(replanned.problem, zones=original.problem.zones,
                                   polygons=original.problem.polygons))


def inflated_mission(mission: Mission, inflation_m: dict[str, float]) -> Mission:
    """The mission with the named zones grown by the given amounts: a circle's radius, a polygon's edges moved
    out along their normals (:func:`inflated_polygon`)."""
    zones = tuple(replace(z, radius_m=z.radius_m + inflation_m.get(z.name, 0.0)) for z in mission.zones)
    polygons = tuple(inflated_polygon(mission, p, inflation_m[p.name]) if inflation_m.get(p.name, 0.0) > 0 else p
                     for p in mission.polygons)
    return replace(mission, zones=zones, polygons=polygons)


def inflated_polygon(mission: Mission, polygon: NoFlyPolygon, distance_m: float) -> NoFlyPolygon:
    """``polygon`` grown by ``distance_m`` in the mission's local plane: shapely's mitred buffer (every edge moved
    out by the distance, corners kept sharp, so the grown zone holds every point within the distance of the
    old one), back in degrees."""
    import shapely

    from gcsplan.geo import LocalFrame

    frame = LocalFrame(mission.start.lat_deg, mission.start.lon_deg, mission.earth_radius_m)
    e, n = frame.to_local(lat_deg=np.array([v[0] for v in polygon.vertices_deg]),
                          lon_deg=np.array([v[1] for v in polygon.vertices_deg]))
    grown = shapely.Polygon(np.column_stack([e, n])).buffer(distance_m, join_style="mitre", mitre_limit=10.0)
    if isinstance(grown, shapely.MultiPolygon):  # not simple in the local plane: its largest part
        grown = max(grown.geoms, key=lambda g: g.area)
    ring = np.asarray(grown.exterior.coords, dtype=np.float64)[:-1, :2]
    lat, lon = frame.to_geodetic(ring[:, 0], ring[:, 1])
    return replace(polygon, vertices_deg=tuple((float(a), float(b)) for a, b in zip(lat, lon, strict=True)))


#: re-plans tried for a repaired survey (each may fly its lines in another order)
SURVEY_REPLAN_ROUNDS = 8


def survey_turn_at(result: PlanResult, xy_m: tuple[float, float] | None) -> tuple[int, int] | None:
    """The turn of a repaired survey's route that passes ``xy_m`` (the closest point of the path to it): (from,
    to) as :attr:`gcsplan.mission.survey.Survey.avoid_turns` names them, or None (on a camera line, or no survey).

    The lines are found along the path by their start and end points, in the flown order; a point before the
    first line start is on the leg into the survey, one after the last line end on the leg out of it.
    """
    route, traj = result.mission.survey_route, result.trajectory
    if route is None or traj is None or xy_m is None or not route.lines:
        return None
    from gcsplan.geo import LocalFrame

    m = result.mission
    frame = LocalFrame(m.start.lat_deg, m.start.lon_deg, m.earth_radius_m)
    samples = traj.sample(1.0)
    s, xy = samples[:, 0], samples[:, 1:3]

    def s_of(lat_deg: float, lon_deg: float, after: int) -> int:
        e, n = frame.to_local(lat_deg=lat_deg, lon_deg=lon_deg)
        return after + int(np.argmin(np.hypot(xy[after:, 0] - float(e), xy[after:, 1] - float(n))))

    ends: list[tuple[int, int]] = []
    k = 0
    for ln in route.lines:
        a = s_of(ln.start_lat_deg, ln.start_lon_deg, k)
        k = s_of(ln.end_lat_deg, ln.end_lon_deg, a)
        ends.append((a, k))
    at = int(np.argmin(np.hypot(xy[:, 0] - xy_m[0], xy[:, 1] - xy_m[1])))
    signed = [-ln.line.number if ln.reversed else ln.line.number for ln in route.lines]
    if s[at] < s[ends[0][0]]:
        return (0, signed[0])
    for p, (a, b) in enumerate(ends):
        if s[a] <= s[at] <= s[b]:
            return None
        if p + 1 < len(ends) and s[b] < s[at] < s[ends[p + 1][0]]:
            return (signed[p], signed[p + 1])
    return (signed[-1], 0)


def export_with_replans(result: PlanResult, export_fn: Callable[[PlanResult], T],
                        plan_fn: Callable[[Mission], PlanResult], rounds: int = REPLAN_ROUNDS) -> tuple[T, Replanned]:
    """Export ``result``; on :class:`AsFlownInfeasibleError` inflate the zones named and re-plan.

    Raises
    ------
    AsFlownInfeasibleError
        When no plan within ``rounds`` re-plans can be flown keeping the margin (zones and gaps named).
    """
    opts = export_options_of(result.mission)
    r_min = result.mission.aircraft.min_turn_radius_m
    buffer = opts.asflown_buffer_m if opts.asflown_buffer_m is not None else default_buffer_m(r_min)
    inflatable = {z.name for z in result.mission.zones} | {p.name for p in result.mission.polygons}
    inflation: dict[str, float] = {}
    avoid: list[tuple[int, int]] = []
    source = unexpanded(result.mission)
    if source is not result.mission:
        rounds = max(rounds, SURVEY_REPLAN_ROUNDS)
    res = result
    for rnd in range(rounds + 1):
        try:
            return export_fn(res), Replanned(result=res, replans=rnd, inflation_m=dict(inflation),
                                             avoided_turns=tuple(avoid))
        except AsFlownInfeasibleError as exc:
            named = {k: v for k, v in exc.zones.items() if k in inflatable}
            if rnd == rounds or not named:
                raise
            turn = survey_turn_at(res, exc.at_xy_m) if source is not result.mission else None
            if turn is not None and turn not in avoid:
                avoid.append(turn)  # a survey flies its lines in another order (module docstring)
            else:
                for name, deficit in named.items():
                    inflation[name] = inflation.get(name, 0.0) + (2**rnd) * (deficit + buffer)
            mission = source
            if avoid:
                assert source.survey is not None
                mission = replace(source, survey=replace(source.survey, avoid_turns=tuple(avoid)))
            try:  # a survey is ordered again (gcsplan.mission.survey.unexpanded)
                again = plan_fn(inflated_mission(mission, inflation))
            except MissionFileError as grown:
                raise AsFlownInfeasibleError(f"{exc}; with the extra clearance the vehicle needs: {grown}",
                                             zones=exc.zones, gaps=exc.gaps) from None
            if not again.solved:
                extra = ", ".join(f"{k} +{format_length_m(v, r_min)}" for k, v in sorted(inflation.items()))
                raise AsFlownInfeasibleError(
                    f"{exc}; no path keeps the extra clearance the vehicle needs ({extra}): "
                    f"{again.status.value}", zones=exc.zones, gaps=exc.gaps) from None
            res = with_true_zones(again, result)
    raise AssertionError("unreachable")  # pragma: no cover


def climbout_problem(mission: Mission, problem: PlanningProblem) -> PlanningProblem:
    """With ``export.takeoff``, the problem from the end of the climb-out (straight along the start heading).

    The climb-out is ``altitude / tan(takeoff_climb_angle_deg)`` long (a runway start, ``start.runway``: the
    take-off roll and the climb, :mod:`gcsplan.mission.runway`, whose loader sets that angle); the original
    problem is returned when take-off is off. The roll and the climb-out are checked by the verifier
    (:func:`gcsplan.verify.climbout.verify_climbout`: every circle and polygon, clearance > the margin); one that
    does not keep the margin is a :class:`~gcsplan.errors.MissionFileError` naming the piece and the zone.
    """
    from gcsplan.verify.climbout import verify_climbout

    opts = export_options_of(mission)
    if not opts.takeoff:
        return problem
    climb = mission.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
    runway = mission.runway
    roll = min(runway.takeoff_roll_m, climb) if runway is not None else 0.0
    s = problem.start
    check = verify_climbout(s, roll_m=roll, climb_m=climb - roll, zones=problem.zones, polygons=problem.polygons,
                            margin_m=problem.margin_m, min_turn_radius_m=mission.aircraft.min_turn_radius_m)
    if not check.ok:
        if runway is not None:
            field_name, fix = "start.runway:", ("move the runway or change start.heading_deg / "
                                                "start.runway.climb_angle_deg")
        else:
            field_name, fix = "export.takeoff:", ("move the start or change start.heading_deg / "
                                                  "export.takeoff_climb_angle_deg")
        raise MissionFileError(f"{mission.source}: {field_name} {'; '.join(check.problems)} (straight along the "
                               f"start heading), expected a clearance > safety_margin_m "
                               f"({format_length_m(problem.margin_m, mission.aircraft.min_turn_radius_m)}); {fix}")
    ex, ey = s.x_m + climb * math.cos(s.yaw_rad), s.y_m + climb * math.sin(s.yaw_rad)  # as build.py's climb-out end
    return replace(problem, start=Pose2(ex, ey, s.yaw_rad))


def as_flown_infeasible(result: PlanResult, exc: AsFlownInfeasibleError) -> PlanResult:
    """The planning outcome ``infeasible_as_flown``: the planned trajectory kept, the reason naming the zones."""
    metrics = replace(result.metrics, infeasible_zones_m=dict(sorted(exc.zones.items())))
    return replace(result, status=PlanStatus.INFEASIBLE_AS_FLOWN, failure_reason=str(exc), metrics=metrics)


__all__ = ["REPLAN_ROUNDS", "AsFlownInfeasibleError", "Replanned", "as_flown_infeasible", "climbout_problem",
           "export_with_replans", "inflated_mission", "with_true_zones"]
