"""The one place that joins the stages: mission, local frame, planner, verifier, export and report.

- :func:`plan` (like OMPL's SimpleSetup): project the mission, search, verify, measure; a
  :class:`~gcsplan.result.PlanResult` whose failures are statuses, not exceptions.
- :func:`plan_and_export`: everything ``gcsplan plan`` writes into one folder (``trajectory.json``,
  the mission files, figures and ``report.md``), callable from Python.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gcsplan.errors import GcsplanError
from gcsplan.geo import LocalFrame
from gcsplan.mission import Mission
from gcsplan.planner.polygon_pack import ccw_vertices
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchProgress, SearchResult
from gcsplan.planner.search import plan_path
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.settings import Autopilot, PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.units import heading_deg_to_yaw_rad
from gcsplan.verify import VerificationReport, verify_trajectory
from gcsplan.wind_plan import apply_wind
from gcsplan.zones import CircleZone, PolygonZone

if TYPE_CHECKING:
    from gcsplan.export.files import ExportOutcome
    from gcsplan.report.forked import BackgroundFigures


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


def plan(mission: Mission, progress: SearchProgress | None = None) -> PlanResult:
    """Plan, verify and measure a mission. Failures are statuses on the result, not exceptions.

    ``progress`` (optional) is shared with the running search so another thread can display it.
    A mission with ``via`` points is planned leg by leg (:func:`gcsplan.route.plan_route`).
    """
    if mission.via:
        from gcsplan.route import plan_route

        return apply_wind(plan_route(mission, progress))
    from gcsplan.mavlink.replan import climbout_problem

    t0 = time.perf_counter()
    frame, problem = build_problem(mission)
    problem = climbout_problem(mission, problem)  # export.takeoff: plan from the end of the climb-out
    config = mission.planner
    search = run_search(problem, config, progress)
    trajectory: Trajectory | None = None
    report: VerificationReport | None = None
    status = search.status
    reason = search.failure_reason
    if search.status is PlanStatus.SOLVED:
        trajectory = Trajectory(search.segments)
        t1 = time.perf_counter()
        report = verify(problem, config, trajectory)
        verify_time = time.perf_counter() - t1
        if not report.ok:
            status = PlanStatus.VERIFICATION_FAILED
            reason = "the independent verifier rejected the trajectory: " + "; ".join(report.problems)
    else:
        verify_time = 0.0
    metrics = compute_metrics(mission, problem, config, search, trajectory, report)
    metrics["verify_time_s"] = verify_time
    metrics["total_time_s"] = time.perf_counter() - t0
    return apply_wind(PlanResult(
        mission=mission, frame=frame, problem=problem, config=config, status=status, failure_reason=reason,
        search=search, trajectory=trajectory if status is PlanStatus.SOLVED else None,
        verification=report, metrics=metrics,
    ))


def compute_metrics(
    mission: Mission, problem: PlanningProblem, config: PlannerConfig, search: SearchResult,
    trajectory: Trajectory | None, report: VerificationReport | None,
) -> dict[str, Any]:
    """The metrics block of trajectory.json (design.md §4)."""
    straight = math.hypot(problem.goal.x_m - problem.start.x_m, problem.goal.y_m - problem.start.y_m)
    m: dict[str, Any] = {
        "straight_line_m": straight,
        "expanded_nodes": search.expanded_nodes,
        "generated_nodes": search.generated_nodes,
        "open_size_at_end": search.open_size_at_end,
        "planning_time_s": search.planning_time_s,
    }
    if trajectory is not None and report is not None:
        samples = trajectory.sample(config.output_step_m)
        poly = float(np.hypot(np.diff(samples[:, 1]), np.diff(samples[:, 2])).sum())
        n_search = sum(1 for s in trajectory.segments if s.source == "search")
        m.update({
            "length_m": trajectory.length_m,
            "polyline_length_m": poly,
            "flight_time_s": trajectory.length_m / mission.aircraft.cruise_speed_m_s,
            "length_over_straight": trajectory.length_m / straight if straight > 0 else math.inf,
            "search_length_m": sum(s.length_m for s in trajectory.segments if s.source == "search"),
            "dubins_length_m": sum(s.length_m for s in trajectory.segments if s.source == "dubins"),
            "dubins_word": search.dubins_word,
            "n_primitives": n_search,
            "min_clearance_m": report.min_clearance_m,
            "min_clearance_at_m": report.min_clearance_at_m,
            "min_clearance_zone": report.min_clearance_zone,
            "zone_min_clearance_m": report.zone_min_clearance_m,
            "zone_min_clearance_at_m": report.zone_min_clearance_at_m,
            "zone_pass_side": report.zone_pass_side,
            "max_abs_curvature_1pm": report.max_abs_curvature_1pm,
            "max_curvature_ratio": report.max_abs_curvature_1pm * problem.min_turn_radius_m,
            "goal_position_error_m": report.goal_position_error_m,
            "goal_yaw_error_rad": report.goal_yaw_error_rad,
            "verified": report.ok,
        })
    return m


@dataclass
class PlanOutcome:
    """What :func:`plan_and_export` produced.

    Attributes
    ----------
    result : PlanResult
        The plan, solved or failed (its metrics include the export's when a mission was exported).
    written : list of Path
        Every file (and the ``figures`` folder) written, in order: ``trajectory.json`` first.
    export : ExportOutcome or None
        The exported mission (``None`` when the plan failed or the export was refused).
    removed : list of Path
        Mission files of an earlier run deleted from the folder because this plan produced none.
    error : GcsplanError or None
        Why the mission export was refused (the trajectory is still written), else ``None``.
    document : dict
        The ``trajectory.json`` document as written (empty until it is).
    """

    result: PlanResult
    written: list[Path] = field(default_factory=list)
    export: ExportOutcome | None = None
    removed: list[Path] = field(default_factory=list)
    error: GcsplanError | None = None
    document: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the plan is solved and its mission was exported (``gcsplan plan`` exits 0)."""
        return self.result.solved and self.error is None


def plan_and_export(
    mission: Mission,
    outdir: Path | str,
    *,
    autopilot: Autopilot | str = Autopilot.ARDUPILOT,
    figures: bool = True,
    progress: bool = False,
    notes: Sequence[str] = (),
    count_profiles: bool = False,
) -> PlanOutcome:
    """Plan, verify and write every output of ``gcsplan plan`` into ``outdir``.

    ``trajectory.json`` is always written (with the failure status when the plan failed; its geometry
    only when verified). A solved plan also gets ``mission.plan``, ``mission.waypoints`` and
    ``trajectory.geojson`` (:func:`gcsplan.export.files.export_all`); a plan without a mission removes
    those files of an earlier run instead. With ``figures``, ``figures/*.png`` and ``report.md`` follow.
    Failures are reported on the outcome, not raised.

    Parameters
    ----------
    mission : Mission
        A loaded mission (:func:`gcsplan.mission.load_mission`).
    outdir : Path or str
        The output folder, created when missing.
    autopilot : Autopilot or str
        The MAVLink encoding profile: ``ardupilot`` (default), ``px4`` or ``generic``.
    figures : bool
        Draw the figures and write the report (``gcsplan plan --no-figures`` turns this off).
    progress : bool
        Show the search's progress on stderr when it runs long and stderr is a terminal.
    notes : sequence of str
        Extra lines for the report's warnings (e.g. what a repaired QGC plan could not carry over).
    count_profiles : bool
        Also build the other profiles to count their items (``gcsplan plan --count-profiles``; each is
        a whole build, so it is off by default and ``mission_items_by_profile`` holds ``autopilot`` only).

    Returns
    -------
    PlanOutcome
        The plan, the files written and removed, the exported mission, and why an export was refused.

    Raises
    ------
    ExportError
        When a file cannot be written.
    """
    from gcsplan.planner.search import warm_up
    from gcsplan.report.forked import background_figures

    outdir = Path(outdir)
    warm_up()  # load the compiled kernels in this thread, outside the measured planning time
    # figures: a drawer forked now imports matplotlib on another core while this process plans
    with background_figures(figures) as drawer:
        outcome = _plan_and_write(mission, outdir, autopilot, progress=progress, count_profiles=count_profiles)
        if figures:
            outcome.written.extend(_write_figures_and_report(outcome, outdir, notes, drawer))
    return outcome


def _plan_and_write(mission: Mission, outdir: Path, autopilot: Autopilot | str, *, progress: bool,
                    count_profiles: bool) -> PlanOutcome:
    """Plan, export as flown and write ``trajectory.json`` (what plan_and_export does before the figures)."""
    from gcsplan.export.atomic import write_atomic
    from gcsplan.export.files import export_as_flown
    from gcsplan.export.trajectory_json import dumps_trajectory_document, trajectory_document
    from gcsplan.mavlink.replan import AsFlownInfeasibleError, as_flown_infeasible
    from gcsplan.report.progress import progress_enabled, run_with_search_progress
    from gcsplan.units import length_scale

    result = run_with_search_progress(
        lambda p: plan(mission, p),
        enabled=progress_enabled(not progress),
        scale=length_scale(mission.aircraft.min_turn_radius_m),
        node_limit=mission.planner.node_limit,
    )
    outcome = PlanOutcome(result=result)
    if result.solved:
        try:
            outcome.export = export_as_flown(result, outdir, autopilot, plan, count_profiles=count_profiles)
        except AsFlownInfeasibleError as exc:  # no mission keeps the margin as flown: a planning outcome
            result = outcome.result = as_flown_infeasible(result, exc)
        except GcsplanError as exc:  # refused at export: the trajectory is still written, then we fail
            outcome.error = exc
    if outcome.export is not None:
        result.metrics.update(outcome.export.metrics)
    else:
        outcome.removed = _remove_stale_exports(outdir)
    outcome.document = trajectory_document(result)
    path = outdir / "trajectory.json"
    write_atomic(path, dumps_trajectory_document(outcome.document))
    outcome.written.append(path)
    if outcome.export is not None:
        outcome.written.extend(outcome.export.paths)
    return outcome


def _write_figures_and_report(outcome: PlanOutcome, outdir: Path, notes: Sequence[str] = (),
                              drawer: BackgroundFigures | None = None) -> list[Path]:
    """Figures and ``report.md`` of a plan; returns the report and (when drawn) the figures folder.

    ``drawer`` (forked before the planning) draws the figures when given, else this process does.
    """
    from gcsplan.report.markdown import write_report

    export = outcome.export
    waypoints = flown = None
    if export is not None:
        waypoints = np.array([[w.lat_deg, w.lon_deg] for w in export.built.waypoints])
        flown = export.built.report.flight.track_xy_m
    if drawer is not None:
        figs = drawer.draw(outcome.result, outdir, waypoints_latlon=waypoints, flown_xy_m=flown)
    else:
        from gcsplan.report.figures import draw_figures

        figs = draw_figures(outcome.result, outdir, waypoints_latlon=waypoints, flown_xy_m=flown)
    warnings = list(export.warnings) if export is not None else []
    if outcome.error is not None:
        warnings.append(f"mission export refused: {outcome.error}")
    warnings += notes
    written = [write_report(outcome.result, outdir, figures=figs, document=outcome.document, warnings=warnings)]
    if figs:
        written.append(outdir / "figures")
    return written


def _remove_stale_exports(outdir: Path) -> list[Path]:
    """Delete mission files of an earlier run so they cannot be mistaken for this plan's."""
    from gcsplan.export.files import FILES

    removed = []
    for name in FILES:
        p = outdir / name
        if p.exists():
            p.unlink()
            removed.append(p)
    return removed
