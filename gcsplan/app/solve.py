"""The planning core of one leg: the local frame, the problem, the search, the verifier and the metrics.

Used by :func:`gcsplan.app.pipeline.plan` (a one-leg mission) and :func:`gcsplan.app.route.plan_route` (each
leg of a route); neither imports the other's internals.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from gcsplan.geo import LocalFrame
from gcsplan.metrics import Clearances, PathMeasures, PlanMetrics, SearchStats
from gcsplan.mission import Mission
from gcsplan.planner.polygon_pack import ccw_vertices
from gcsplan.planner.problem import PlanningProblem, SearchProgress, SearchResult
from gcsplan.planner.search import plan_path
from gcsplan.planner.state_space import Pose2
from gcsplan.result import problem_polygons
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.units import heading_deg_to_yaw_rad
from gcsplan.verify import VerificationReport, verify_trajectory
from gcsplan.zones import CircleZone, PolygonZone


def local_frame(mission: Mission) -> LocalFrame:
    """The azimuthal equidistant frame centred on the mission start (shared by plans of the same origin)."""
    return _frame_at(mission.start.lat_deg, mission.start.lon_deg, mission.earth_radius_m)


@functools.lru_cache(maxsize=32)
def _frame_at(lat_deg: float, lon_deg: float, earth_radius_m: float) -> LocalFrame:
    """A frame is immutable and building its pyproj transformers costs ~1 ms: re-planning reuses it."""
    return LocalFrame(lat_deg, lon_deg, earth_radius_m)


def heading_to_yaw_rad(mission: Mission, frame: LocalFrame, *, lat_deg: float, lon_deg: float, heading_deg: float
                       ) -> float:
    """A mission heading (compass, in the file's reference) as local ENU yaw."""
    if mission.heading_reference == "grid":
        return heading_deg_to_yaw_rad(heading_deg)
    return frame.true_heading_to_grid_yaw_rad(lat_deg=lat_deg, lon_deg=lon_deg, heading_deg=heading_deg)


def build_problem(mission: Mission, frame: LocalFrame | None = None) -> tuple[LocalFrame, PlanningProblem]:
    """Project the mission into its local frame."""
    frame = frame or local_frame(mission)
    lats = np.array([mission.start.lat_deg, mission.goal.lat_deg] + [z.lat_deg for z in mission.zones])
    lons = np.array([mission.start.lon_deg, mission.goal.lon_deg] + [z.lon_deg for z in mission.zones])
    e, n = frame.to_local(lat_deg=lats, lon_deg=lons)
    s, g = mission.start, mission.goal
    start = Pose2(float(e[0]), float(n[0]),
                  heading_to_yaw_rad(mission, frame, lat_deg=s.lat_deg, lon_deg=s.lon_deg, heading_deg=s.heading_deg))
    goal = Pose2(float(e[1]), float(n[1]),
                 heading_to_yaw_rad(mission, frame, lat_deg=g.lat_deg, lon_deg=g.lon_deg, heading_deg=g.heading_deg))
    zones = tuple(
        CircleZone(name=z.name, x_m=float(e[i + 2]), y_m=float(n[i + 2]), radius_m=z.radius_m)
        for i, z in enumerate(mission.zones)
    )
    polygons = []
    for poly in mission.polygons:
        pe, pn = frame.to_local(lat_deg=np.array([v[0] for v in poly.vertices_deg]),
                                lon_deg=np.array([v[1] for v in poly.vertices_deg]))
        polygons.append(PolygonZone(
            name=poly.name, vertices_m=ccw_vertices([(float(a), float(b)) for a, b in zip(pe, pn, strict=True)])))
    problem = PlanningProblem(
        start=start, goal=goal, zones=zones, margin_m=mission.safety_margin_m,
        min_turn_radius_m=mission.planning_radius_m, polygons=tuple(polygons),  # in wind: R_g (gcsplan.wind)
    )
    return frame, problem


def verify(problem: PlanningProblem, config: PlannerConfig, trajectory: Trajectory) -> VerificationReport:
    """Run the independent verifier on a trajectory for ``problem``."""
    reg = problem.region(config.region_margin_m)
    return verify_trajectory(
        trajectory,
        start=problem.start,
        goal=problem.goal,
        zones=[CircleZone(name=z.name, x_m=z.x_m, y_m=z.y_m, radius_m=z.radius_m) for z in problem.zones],
        margin_m=problem.margin_m,
        min_turn_radius_m=problem.min_turn_radius_m,
        region=(reg.x_min_m, reg.x_max_m, reg.y_min_m, reg.y_max_m),
        polygons=[PolygonZone(name=p.name, vertices_m=p.vertices_m) for p in problem_polygons(problem)],
    )


def run_search(problem: PlanningProblem, config: PlannerConfig, progress: SearchProgress | None = None
               ) -> SearchResult:
    """Dispatch on ``config.mode``: the paper's search, or the improvement mode."""
    if config.mode == "optimize":
        from gcsplan.planner.optimize import plan_optimized

        return plan_optimized(problem, config, progress)
    return plan_path(problem, config, progress)


def compute_metrics(
    mission: Mission, problem: PlanningProblem, config: PlannerConfig, search: SearchResult,
    trajectory: Trajectory | None, report: VerificationReport | None,
) -> PlanMetrics:
    """The search's statistics and, for a verified trajectory, its measures and clearances (docs/export.md)."""
    straight = math.hypot(problem.goal.x_m - problem.start.x_m, problem.goal.y_m - problem.start.y_m)
    stats = SearchStats(straight_line_m=straight, expanded_nodes=search.expanded_nodes,
                        generated_nodes=search.generated_nodes, open_size_at_end=search.open_size_at_end,
                        planning_time_s=search.planning_time_s)
    if trajectory is None or report is None:
        return PlanMetrics(search=stats)
    samples = trajectory.sample(config.output_step_m)
    poly = float(np.hypot(np.diff(samples[:, 1]), np.diff(samples[:, 2])).sum())
    path = PathMeasures(
        length_m=trajectory.length_m, polyline_length_m=poly,
        flight_time_s=trajectory.length_m / mission.aircraft.cruise_speed_m_s,
        length_over_straight=trajectory.length_m / straight if straight > 0 else math.inf,
        search_length_m=sum(s.length_m for s in trajectory.segments if s.source == "search"),
        dubins_length_m=sum(s.length_m for s in trajectory.segments if s.source == "dubins"),
        dubins_word=search.dubins_word,
        n_primitives=sum(1 for s in trajectory.segments if s.source == "search"),
    )
    clearances = Clearances(
        min_clearance_m=report.min_clearance_m, min_clearance_at_m=report.min_clearance_at_m,
        min_clearance_zone=report.min_clearance_zone, zone_min_clearance_m=report.zone_min_clearance_m,
        zone_min_clearance_at_m=report.zone_min_clearance_at_m, zone_pass_side=report.zone_pass_side,
        max_abs_curvature_1pm=report.max_abs_curvature_1pm,
        max_curvature_ratio=report.max_abs_curvature_1pm * problem.min_turn_radius_m,
        goal_position_error_m=report.goal_position_error_m, goal_yaw_error_rad=report.goal_yaw_error_rad,
        verified=report.ok,
    )
    return PlanMetrics(search=stats, path=path, clearances=clearances)
