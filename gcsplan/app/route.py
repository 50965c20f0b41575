"""Routes through via points: one kinematic search per leg, joined into one verified trajectory.

A mission with ``via:`` points (:class:`~gcsplan.mission.route.ViaPoint`) is flown start -> via[0] ->
... -> goal. :func:`plan_route` (called by :func:`gcsplan.app.pipeline.plan`) plans each leg with the same
search as a one-leg mission (:func:`gcsplan.app.solve.run_search`: the paper's weighted kinematic A*
or the optimize mode), verifies each leg, joins the legs into one :class:`~gcsplan.trajectory.Trajectory`
and verifies the whole again. Consecutive legs share their end pose exactly (position and heading), so
the heading is continuous; every segment's curvature is within ``1 / R_min`` (checked by the verifier).

The pose at a via point:

- **heading** as given, or else chosen by the planner from :data:`N_HEADINGS` evenly spaced
  candidates plus the bisector of the bearings in and out of the point;
- **position** the point itself; with ``pass_within_m``, when no pose at the point itself can be
  reached (inside a zone's margin, or every search fails), the :data:`N_RING` points on a circle
  just inside that radius around it (the leg may end anywhere within that distance).

Candidates at one position are ranked by a lower bound of the length they give: the Dubins distance from the
current pose to the candidate plus the Dubins distance on to the next point (with its heading, or the
bisector there). They are planned in that order and the one with the shortest *leg length plus that
look-ahead* wins; the search stops as soon as no remaining candidate's lower bound can beat the best
(a search is never shorter than the Dubins distance), and after :data:`MAX_SEARCHES_PER_LEG` searches.
Headings are chosen greedily, leg by leg, so the result is deterministic but not a joint optimum; when a
leg fails, the previous leg is ended at its next-best verified pose (one of those already searched) and
the leg is planned again.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.app.solve import build_problem, compute_metrics, heading_to_yaw_rad, run_search, verify
from gcsplan.geo import LocalFrame
from gcsplan.metrics import LegResult, RouteLeg, Timings
from gcsplan.mission import Mission
from gcsplan.planner.dubins import shortest_length_m, shortest_path
from gcsplan.planner.infeasible import trap_length
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchProgress, SearchResult, SearchTrace
from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.result import PlanResult
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.units import wrap_to_pi, yaw_rad_to_heading_deg
from gcsplan.verify import VerificationReport, verify_trajectory
from gcsplan.zones import CircleZone, PolygonZone

#: evenly spaced heading candidates at a via point without a heading (plus the in/out bisector)
N_HEADINGS = 16
#: candidate positions on the circle of ``pass_within_m`` (plus the point itself)
N_RING = 8
#: the ring candidates sit this fraction of ``pass_within_m`` from the point (strictly within it)
RING_FRACTION = 0.999
#: the most searches run for one leg and one group of positions (the point itself, or its ring)
MAX_SEARCHES_PER_LEG = 4


@dataclass(frozen=True, slots=True, kw_only=True)
class RoutePoint:
    """A point of the route in the local plane: start, a via point or the goal."""

    label: str
    lat_deg: float
    lon_deg: float
    x_m: float
    y_m: float
    yaw_rad: float | None
    pass_within_m: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Leg:
    """One planned leg: its end points, the search, the verified trajectory and its report."""

    index: int
    start: Pose2
    goal: Pose2
    problem: PlanningProblem
    search: SearchResult
    trajectory: Trajectory | None
    report: VerificationReport | None
    searches: int
    #: the other verified legs found to other candidate poses, best first (tried when the next leg fails)
    alternatives: tuple[Leg, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the leg was solved and verified."""
        return self.trajectory is not None and self.report is not None and self.report.ok


def route_points(mission: Mission, frame: LocalFrame, problem: PlanningProblem) -> list[RoutePoint]:
    """Start, the via points and the goal, projected; a via point without a heading has ``yaw_rad`` None."""
    pts = [RoutePoint(label="start", lat_deg=mission.start.lat_deg, lon_deg=mission.start.lon_deg,
                      x_m=problem.start.x_m, y_m=problem.start.y_m, yaw_rad=problem.start.yaw_rad)]
    if mission.via:
        e, n = frame.to_local(lat_deg=np.array([v.lat_deg for v in mission.via]),
                              lon_deg=np.array([v.lon_deg for v in mission.via]))
        for i, v in enumerate(mission.via):
            yaw = None if v.heading_deg is None else heading_to_yaw_rad(
                mission, frame, lat_deg=v.lat_deg, lon_deg=v.lon_deg, heading_deg=v.heading_deg)
            pts.append(RoutePoint(label=f"via[{i}]", lat_deg=v.lat_deg, lon_deg=v.lon_deg, x_m=float(e[i]),
                                  y_m=float(n[i]), yaw_rad=yaw, pass_within_m=v.pass_within_m))
    pts.append(RoutePoint(label="goal", lat_deg=mission.goal.lat_deg, lon_deg=mission.goal.lon_deg,
                          x_m=problem.goal.x_m, y_m=problem.goal.y_m, yaw_rad=problem.goal.yaw_rad))
    return pts


def bisector_yaw_rad(prev: RoutePoint, here: RoutePoint, nxt: RoutePoint) -> float:
    """The yaw halfway between the bearing from ``prev`` to ``here`` and from ``here`` to ``nxt``.

    >>> a = RoutePoint(label="a", lat_deg=0, lon_deg=0, x_m=0, y_m=0, yaw_rad=0.0)
    >>> b = RoutePoint(label="b", lat_deg=0, lon_deg=0, x_m=10, y_m=0, yaw_rad=None)
    >>> c = RoutePoint(label="c", lat_deg=0, lon_deg=0, x_m=10, y_m=10, yaw_rad=None)
    >>> round(math.degrees(bisector_yaw_rad(a, b, c)), 6)
    45.0
    """
    yin = math.atan2(here.y_m - prev.y_m, here.x_m - prev.x_m)
    yout = math.atan2(nxt.y_m - here.y_m, nxt.x_m - here.x_m)
    return wrap_to_pi(yin + 0.5 * wrap_to_pi(yout - yin))


def candidate_poses(points: list[RoutePoint], i: int, *, ring: bool = False) -> list[Pose2]:
    """The poses the leg into ``points[i]`` may end at, in a fixed order (see the module docstring).

    ``ring``: the poses on the circle of ``pass_within_m`` instead of those at the point itself
    (none without ``pass_within_m``).
    """
    p = points[i]
    if p.yaw_rad is not None:
        yaws = [p.yaw_rad]
    else:
        yaws = [bisector_yaw_rad(points[i - 1], p, points[i + 1])]
        yaws += [wrap_to_pi(2.0 * math.pi * k / N_HEADINGS) for k in range(N_HEADINGS)]
    spots = [(p.x_m, p.y_m)] if not ring else []
    if ring and p.pass_within_m > 0.0:
        r = RING_FRACTION * p.pass_within_m
        spots = [(p.x_m + r * math.cos(2 * math.pi * k / N_RING), p.y_m + r * math.sin(2 * math.pi * k / N_RING))
                  for k in range(N_RING)]
    return [Pose2(x, y, yaw) for x, y in spots for yaw in yaws]


def _point_clearance_m(x_m: float, y_m: float, zones: tuple[CircleZone, ...],
                       polygons: tuple[PolygonZone, ...]) -> float:
    """Distance from a point to the nearest zone boundary (negative inside a zone); inf without zones."""
    d = math.inf
    for z in zones:
        d = min(d, math.hypot(x_m - z.x_m, y_m - z.y_m) - z.radius_m)
    for poly in polygons:
        v = _poly.counter_clockwise(poly.array)
        d = min(d, float(_poly.point_signed_distance(v, np.array([x_m]), np.array([y_m]))[0]))
    return d


def _boxed_in(pose: Pose2, base: PlanningProblem) -> bool:
    """True when every path into or out of ``pose`` enters a circular zone's margin within pi R (a via pose
    the next leg could not leave, or this leg could not reach: :func:`gcsplan.planner.infeasible.trap_length`)."""
    if not base.zones:
        return False
    zx = np.array([z.x_m for z in base.zones])
    zy = np.array([z.y_m for z in base.zones])
    zr = np.array([z.radius_m + base.margin_m for z in base.zones])
    r = base.min_turn_radius_m
    back = Pose2(pose.x_m, pose.y_m, wrap_to_pi(pose.yaw_rad + math.pi))
    return any(trap_length(p, r, zx, zy, zr, math.pi * r)[0] > 0 for p in (pose, back))


def _look_ahead_pose(points: list[RoutePoint], i: int) -> Pose2 | None:
    """The pose the look-ahead aims at after ``points[i]``: the next point with its heading or bisector."""
    if i + 1 >= len(points):
        return None
    nxt = points[i + 1]
    yaw = nxt.yaw_rad if nxt.yaw_rad is not None else bisector_yaw_rad(points[i], nxt, points[i + 2])
    return Pose2(nxt.x_m, nxt.y_m, yaw)


def _plan_leg(index: int, start: Pose2, points: list[RoutePoint], base: PlanningProblem, config: PlannerConfig,
              progress: SearchProgress | None, *, dubins_first: bool = False) -> Leg:
    """Plan the leg into ``points[index + 1]``: the best of its candidate end poses (module docstring).

    ``dubins_first`` (a repaired survey): a leg whose shortest Dubins path is clear is that path (no path is
    shorter; a camera line between two via points with its heading is then exactly straight)."""
    target = index + 1
    if dubins_first and points[target].pass_within_m == 0.0 and len(candidate_poses(points, target)) == 1:
        leg = _dubins_leg(index, start, candidate_poses(points, target)[0], base, config)
        if leg is not None:
            return leg
    legs, searches = _best_of(index, start, candidate_poses(points, target), points, base, config, progress,
                              keep_blocked=points[target].pass_within_m == 0.0)
    if (not legs or not legs[0].ok) and points[target].pass_within_m > 0.0 and (
            not legs or legs[0].search.status is not PlanStatus.CANCELLED):
        ring, more = _best_of(index, start, candidate_poses(points, target, ring=True), points, base, config,
                              progress, keep_blocked=not legs)
        searches += more
        if ring and (ring[0].ok or not legs):
            legs = ring
    assert legs
    return replace(legs[0], searches=searches, alternatives=tuple(legs[1:]))


def _dubins_leg(index: int, start: Pose2, goal: Pose2, base: PlanningProblem, config: PlannerConfig) -> Leg | None:
    """The leg that is the shortest Dubins path from ``start`` to ``goal``, when the verifier passes it; else None."""
    path = shortest_path(start, goal, base.min_turn_radius_m)
    problem = PlanningProblem(start=start, goal=goal, zones=base.zones, margin_m=base.margin_m,
                              min_turn_radius_m=base.min_turn_radius_m, polygons=base.polygons)
    search = SearchResult(status=PlanStatus.SOLVED, segments=path.segments(), dubins_word=path.word)
    leg = _checked_leg(index, problem, config, search, 0)
    return leg if leg.ok else None


def _best_of(index: int, start: Pose2, candidates: list[Pose2], points: list[RoutePoint], base: PlanningProblem,
             config: PlannerConfig, progress: SearchProgress | None, *, keep_blocked: bool) -> tuple[list[Leg], int]:
    """The verified legs to ``candidates`` (ranked, pruned by their lower bounds), shortest first, else the
    first failure alone (or nothing); and the number of searches run.

    Candidates inside a zone's margin or boxed in are skipped, unless all are and ``keep_blocked``: then
    the best-ranked is searched so its failure can be reported.
    """
    r = base.min_turn_radius_m
    ahead = _look_ahead_pose(points, index + 1)
    ranked = []
    for order, c in enumerate(candidates):
        rest = shortest_length_m(c, ahead, r) if ahead is not None else 0.0
        ranked.append((shortest_length_m(start, c, r) + rest, order, c, rest))
    ranked.sort(key=lambda t: (t[0], t[1]))
    todo = [t for t in ranked if _point_clearance_m(t[2].x_m, t[2].y_m, base.zones, base.polygons) > base.margin_m
            and not _boxed_in(t[2], base)]
    if not todo and keep_blocked:
        todo = ranked[:1]
    solved: list[tuple[float, int, Leg]] = []
    first_failure: Leg | None = None
    searches = 0
    for bound, _, pose, rest in todo:
        if searches >= MAX_SEARCHES_PER_LEG or (solved and min(solved)[0] <= bound):
            break
        problem = PlanningProblem(start=start, goal=pose, zones=base.zones, margin_m=base.margin_m,
                                  min_turn_radius_m=r, polygons=base.polygons)
        search = run_search(problem, config, progress)
        searches += 1
        leg = _checked_leg(index, problem, config, search, searches)
        if not leg.ok:
            first_failure = first_failure or leg
            if search.status is PlanStatus.CANCELLED:
                break
            continue
        assert leg.trajectory is not None
        solved.append((leg.trajectory.length_m + rest, searches, leg))
    if solved:
        return [leg for _, _, leg in sorted(solved, key=lambda t: (t[0], t[1]))], searches
    return ([first_failure] if first_failure is not None else []), searches


def _checked_leg(index: int, problem: PlanningProblem, config: PlannerConfig, search: SearchResult,
                 searches: int) -> Leg:
    traj = report = None
    if search.status is PlanStatus.SOLVED:
        traj = Trajectory(search.segments)
        report = verify(problem, config, traj)
    return Leg(index=index, start=problem.start, goal=problem.goal, problem=problem, search=search,
               trajectory=traj, report=report, searches=searches)


def _leg_name(leg_index: int, n_legs: int, points: list[RoutePoint]) -> str:
    a, b = points[leg_index], points[leg_index + 1]
    return (f"leg {leg_index + 1} of {n_legs} ({a.label} {a.lat_deg:.6f}, {a.lon_deg:.6f} -> "
            f"{b.label} {b.lat_deg:.6f}, {b.lon_deg:.6f})")


def _leg_failure(leg: Leg, n_legs: int, points: list[RoutePoint]) -> tuple[PlanStatus, str]:
    status = leg.search.status
    reason = leg.search.failure_reason
    if status is PlanStatus.SOLVED:  # solved but rejected by the verifier
        status = PlanStatus.VERIFICATION_FAILED
        assert leg.report is not None
        reason = "the independent verifier rejected the leg: " + "; ".join(leg.report.problems)
    return status, f"{_leg_name(leg.index, n_legs, points)}: {reason}"


def _merged_search(legs: list[Leg], status: PlanStatus, reason: str) -> SearchResult:
    """One SearchResult for the route: the legs' segments, counters and traces in order."""
    traces = [leg.search.trace for leg in legs]
    fields = ("x_m", "y_m", "yaw_rad", "g_m", "h_m", "f_m", "open_size")
    trace = SearchTrace(**{f: np.concatenate([getattr(t, f) for t in traces]) for f in fields})
    involved: list[str] = []
    for leg in legs:
        involved += [z for z in leg.search.zones_involved if z not in involved]
    return SearchResult(
        status=status, failure_reason=reason,
        segments=tuple(s for leg in legs for s in leg.search.segments),
        dubins_word=" ".join(leg.search.dubins_word for leg in legs),
        expanded_nodes=sum(leg.search.expanded_nodes for leg in legs),
        generated_nodes=sum(leg.search.generated_nodes for leg in legs),
        open_size_at_end=legs[-1].search.open_size_at_end,
        planning_time_s=sum(leg.search.planning_time_s for leg in legs),
        trace=trace, zones_involved=tuple(involved),
    )


def _union_region(legs: list[Leg], config: PlannerConfig) -> tuple[float, float, float, float]:
    regs = [leg.problem.region(config.region_margin_m) for leg in legs]
    return (min(g.x_min_m for g in regs), max(g.x_max_m for g in regs),
            min(g.y_min_m for g in regs), max(g.y_max_m for g in regs))


def _verify_route(problem: PlanningProblem, legs: list[Leg], config: PlannerConfig, segments: list[Segment]
                  ) -> tuple[Trajectory | None, VerificationReport | None, str]:
    """Join the legs and verify the whole route; (trajectory, report, problem text or "")."""
    from gcsplan.errors import PlanningError

    try:
        traj = Trajectory(segments)
    except PlanningError as exc:
        return None, None, f"the legs do not join: {exc}"
    report = verify_trajectory(
        traj, start=problem.start, goal=problem.goal, zones=list(problem.zones), margin_m=problem.margin_m,
        min_turn_radius_m=problem.min_turn_radius_m, region=_union_region(legs, config),
        polygons=list(problem.polygons))
    if not report.ok:
        return traj, report, "the independent verifier rejected the joined route: " + "; ".join(report.problems)
    return traj, report, ""


def _heading_deg(mission: Mission, frame: LocalFrame, pose: Pose2) -> float:
    """A local yaw as a compass heading in the mission's heading reference, rounded for the outputs."""
    if mission.heading_reference == "grid":
        h = yaw_rad_to_heading_deg(pose.yaw_rad)
    else:
        h = frame.grid_yaw_to_true_heading_deg(east_m=pose.x_m, north_m=pose.y_m, yaw_rad=pose.yaw_rad)
    return round(h % 360.0, 9) % 360.0


def _r6(value: float) -> float | None:
    return round(float(value), 6) if math.isfinite(value) else None


def route_legs(mission: Mission, frame: LocalFrame, points: list[RoutePoint], legs: list[Leg]
               ) -> tuple[RouteLeg, ...]:
    """One :class:`~gcsplan.metrics.RouteLeg` per leg planned (solved or not)."""
    rows = []
    for leg in legs:
        a, b = points[leg.index], points[leg.index + 1]
        solved = None
        if leg.ok:
            assert leg.trajectory is not None and leg.report is not None
            solved = LegResult(
                length_m=_r6(leg.trajectory.length_m), min_clearance_m=_r6(leg.report.min_clearance_m),
                min_clearance_zone=leg.report.min_clearance_zone,
                end_heading_deg=_heading_deg(mission, frame, leg.goal),
                end_offset_m=_r6(math.hypot(leg.goal.x_m - b.x_m, leg.goal.y_m - b.y_m)),
                expanded_nodes=leg.search.expanded_nodes,
            )
        rows.append(RouteLeg(leg=leg.index + 1, from_label=a.label, to_label=b.label,
                             straight_line_m=_r6(math.hypot(b.x_m - a.x_m, b.y_m - a.y_m)),
                             searches=leg.searches, status=leg.search.status.value, solved=solved))
    return tuple(rows)


def route_straight_line_m(points: list[RoutePoint]) -> float:
    """The straight line through the route points (start, via points, goal)."""
    return sum(math.hypot(q.x_m - p.x_m, q.y_m - p.y_m) for p, q in itertools.pairwise(points))


def plan_route(mission: Mission, progress: SearchProgress | None = None) -> PlanResult:
    """Plan a mission with via points (see the module docstring). Failures are statuses, not exceptions.

    An infeasible leg makes the whole plan fail with that leg's status; the reason names the leg by
    its number and its end points, e.g. ``leg 2 of 3 (via[0] 47.480000, 8.450000 -> via[1] ...): ...``.
    """
    t0 = time.perf_counter()
    frame, problem = build_problem(mission)
    config = mission.planner
    points = route_points(mission, frame, problem)
    n_legs = len(points) - 1
    legs: list[Leg] = []
    status, reason = PlanStatus.SOLVED, ""
    pose = problem.start
    while len(legs) < n_legs:
        i = len(legs)
        leg = _plan_leg(i, pose, points, problem, config, progress, dubins_first=mission.survey_route is not None)
        if not leg.ok and legs and legs[-1].alternatives and leg.search.status is not PlanStatus.CANCELLED:
            prev = legs.pop()  # back up one leg: end it at its next-best pose and plan this leg again
            alt = prev.alternatives[0]
            legs.append(replace(alt, searches=prev.searches, alternatives=prev.alternatives[1:]))
            pose = alt.goal
            continue
        legs.append(leg)
        if not leg.ok:
            status, reason = _leg_failure(leg, n_legs, points)
            break
        pose = leg.goal
    trajectory: Trajectory | None = None
    report: VerificationReport | None = None
    t1 = time.perf_counter()
    if status is PlanStatus.SOLVED:
        trajectory, report, problem_text = _verify_route(
            problem, legs, config, [s for leg in legs for s in leg.search.segments])
        if problem_text:
            status, reason = PlanStatus.VERIFICATION_FAILED, problem_text
    verify_time = time.perf_counter() - t1
    search = _merged_search(legs, status, reason)
    metrics = compute_metrics(mission, problem, config, search, trajectory, report)
    straight = route_straight_line_m(points)
    path = metrics.path
    if path is not None and straight > 0:
        path = replace(path, length_over_straight=path.length_m / straight)
    metrics = replace(metrics, search=replace(metrics.search, straight_line_m=straight), path=path,
                      route_legs=route_legs(mission, frame, points, legs),
                      timings=Timings(verify_time_s=verify_time, total_time_s=time.perf_counter() - t0))
    return PlanResult(
        mission=mission, frame=frame, problem=problem, config=config, status=status, failure_reason=reason,
        search=search, trajectory=trajectory if status is PlanStatus.SOLVED else None,
        verification=report, metrics=metrics,
    )
