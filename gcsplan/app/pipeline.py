"""The one place that joins the stages: mission, local frame, planner, verifier, export and report.

- :func:`plan` (like OMPL's SimpleSetup): project the mission, search, verify, measure; a
  :class:`~gcsplan.result.PlanResult` whose failures are statuses, not exceptions.
- :func:`plan_in_memory`: plan and build the mission as flown, re-planning where the flight needs it, and
  the ``trajectory.json`` document; nothing written (what a live editor calls on every change).
- :func:`plan_and_export`: everything ``gcsplan plan`` writes into one folder (``trajectory.json``,
  the mission files, figures and ``report.md``), callable from Python.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gcsplan.app.solve import build_problem, compute_metrics, run_search, verify
from gcsplan.errors import GcsplanError
from gcsplan.metrics import Replans, Timings
from gcsplan.mission import Mission
from gcsplan.planner.problem import PlanStatus, SearchProgress
from gcsplan.result import PlanResult
from gcsplan.settings import Autopilot
from gcsplan.trajectory import Trajectory
from gcsplan.verify import VerificationReport
from gcsplan.wind_plan import apply_wind

if TYPE_CHECKING:
    from gcsplan.export.files import ExportBuild, ExportOutcome
    from gcsplan.report.forked import BackgroundFigures


def plan(mission: Mission, progress: SearchProgress | None = None) -> PlanResult:
    """Plan, verify and measure a mission. Failures are statuses on the result, not exceptions.

    ``progress`` (optional) is shared with the running search so another thread can display it.
    A mission with ``via`` points is planned leg by leg (:func:`gcsplan.app.route.plan_route`); a survey's
    lines are made via points first (:func:`gcsplan.app.survey.expand_survey`, which raises
    :class:`~gcsplan.errors.MissionFileError` for a line that cannot be flown).
    """
    if mission.survey is not None and mission.survey_route is None:
        from gcsplan.app.survey import expand_survey

        mission = expand_survey(mission)
    if mission.via:
        from gcsplan.app.route import plan_route

        return _landing_verified(apply_wind(plan_route(mission, progress)))
    from gcsplan.asflown.replan import climbout_problem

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
    metrics = replace(compute_metrics(mission, problem, config, search, trajectory, report),
                      timings=Timings(verify_time_s=verify_time, total_time_s=time.perf_counter() - t0))
    return _landing_verified(apply_wind(PlanResult(
        mission=mission, frame=frame, problem=problem, config=config, status=status, failure_reason=reason,
        search=search, trajectory=trajectory if status is PlanStatus.SOLVED else None,
        verification=report, metrics=metrics,
    )))


def _landing_verified(result: PlanResult) -> PlanResult:
    """A solved plan of a mission with ``landing:``: its approach, go-around and altitudes verified too
    (:func:`gcsplan.mavlink.landing.landing_plan`); a failure is the status ``verification_failed``."""
    if result.mission.landing is None or not result.solved:
        return result
    from gcsplan.asflown.build import export_options_of
    from gcsplan.mavlink.landing import landing_plan

    lp = landing_plan(result, export_options_of(result.mission))
    if lp is None or lp.verification.ok:
        return result
    why = "the independent verifier rejected the landing: " + "; ".join(lp.verification.problems)
    return replace(result, status=PlanStatus.VERIFICATION_FAILED, trajectory=None, failure_reason=why)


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
    figures_in_background: bool = False,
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
    figures_in_background : bool
        Draw the figures in forked processes on the cores the planning leaves free
        (:mod:`gcsplan.report.forked`; ``gcsplan plan`` does). Off by default: this process draws them
        and forks nothing. The figures are the same bytes either way.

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
    # figures in background: a drawer forked now imports matplotlib on another core while this process plans
    with background_figures(figures and figures_in_background) as drawer:
        outcome = _plan_and_write(mission, outdir, autopilot, progress=progress, count_profiles=count_profiles)
        if figures:
            outcome.written.extend(_write_figures_and_report(outcome, outdir, notes, drawer,
                                                             processes=None if figures_in_background else 1))
    return outcome


@dataclass
class MemoryPlan:
    """What :func:`plan_in_memory` produced (nothing written).

    Attributes
    ----------
    result : PlanResult
        The plan, solved or failed; with the export's metrics and re-plans when a mission was built, or the
        status ``infeasible_as_flown`` when no re-plan keeps the margin as flown.
    export : ExportBuild or None
        The mission as flown (typed items, as-flown track, GeoJSON document, file texts on demand), or None.
    error : GcsplanError or None
        Why the mission export was refused, else ``None``.
    """

    result: PlanResult
    export: ExportBuild | None = None
    error: GcsplanError | None = None

    def document(self) -> dict[str, Any]:
        """The ``trajectory.json`` document (:func:`gcsplan.export.trajectory_json.trajectory_document`; built on
        each call: the planned samples every ``output_step_m`` make it the dearest part of a live update)."""
        from gcsplan.export.trajectory_json import trajectory_document

        doc = trajectory_document(self.result, self.export.vehicle if self.export is not None else None)
        flown = self.export.built.report.flight.landing if self.export is not None else None
        if flown is not None and isinstance(doc.get("landing"), dict):  # the approach as the simulated vehicle flies it
            doc["landing"]["as_flown"] = flown.as_json()
        return doc


def plan_in_memory(mission: Mission, autopilot: Autopilot | str = Autopilot.ARDUPILOT, *,
                   progress: SearchProgress | None = None, count_profiles: bool = False) -> MemoryPlan:
    """Plan, verify, resample and construct the mission as flown, in this process, writing nothing.

    The chain of ``gcsplan plan`` without files or figures (:func:`plan`, then :func:`build_in_memory`; the
    ``trajectory.json`` document on demand, :meth:`MemoryPlan.document`):
    what a live editor (``gcsplan serve``) runs for every edit. Failures are on the outcome, not raised.
    ``tools/bench_live.py`` times it. Call :func:`gcsplan.planner.search.warm_up` once before the first plan
    (it loads the compiled kernels).

    Parameters
    ----------
    mission : Mission
        A loaded mission (:func:`gcsplan.mission.load_mission`, or the schema's dict through the loader).
    autopilot : Autopilot or str
        The MAVLink encoding profile: ``ardupilot`` (default), ``px4`` or ``generic``.
    progress : SearchProgress, optional
        Shared with the running search: another thread may read it, or :meth:`SearchProgress.cancel` it (a
        stale plan: the result is then ``cancelled`` and nothing is built).
    count_profiles : bool
        Also build the other profiles to count their items (as :func:`plan_and_export`).
    """
    return build_in_memory(plan(mission, progress), autopilot, count_profiles=count_profiles)


def build_in_memory(result: PlanResult, autopilot: Autopilot | str = Autopilot.ARDUPILOT, *,
                    count_profiles: bool = False) -> MemoryPlan:
    """The mission of a plan as flown (:func:`build_as_flown`, re-planning with :func:`plan` where the flight
    needs it); nothing written, failures on the outcome."""
    from gcsplan.asflown.replan import AsFlownInfeasibleError, as_flown_infeasible

    outcome = MemoryPlan(result=result)
    if result.solved:
        try:
            outcome.export = build_as_flown(result, autopilot, plan, count_profiles=count_profiles)
        except AsFlownInfeasibleError as exc:  # no mission keeps the margin as flown: a planning outcome
            result = outcome.result = as_flown_infeasible(result, exc)
        except GcsplanError as exc:  # refused at export: the trajectory is still written, then we fail
            outcome.error = exc
    if outcome.export is not None:
        if outcome.export.reordered is not None:  # a survey flown in another order: what the files follow
            result = outcome.export.reordered
        metrics = replace(result.metrics, export=outcome.export.stats, replans=outcome.export.replans)
        outcome.result = replace(result, metrics=metrics)
    return outcome


def _plan_and_write(mission: Mission, outdir: Path, autopilot: Autopilot | str, *, progress: bool,
                    count_profiles: bool) -> PlanOutcome:
    """Plan, export as flown and write ``trajectory.json`` (what plan_and_export does before the figures)."""
    from gcsplan.export.atomic import write_atomic
    from gcsplan.export.files import write_exports
    from gcsplan.export.trajectory_json import dumps_trajectory_document
    from gcsplan.report.progress import progress_enabled, run_with_search_progress
    from gcsplan.units import length_scale

    result = run_with_search_progress(
        lambda p: plan(mission, p),
        enabled=progress_enabled(not progress),
        scale=length_scale(mission.aircraft.min_turn_radius_m),
        node_limit=mission.planner.node_limit,
    )
    mem = build_in_memory(result, autopilot, count_profiles=count_profiles)
    outcome = PlanOutcome(result=mem.result, error=mem.error, document=mem.document())
    if mem.export is not None:
        outcome.export = write_exports(mem.export, outdir)
    else:
        outcome.removed = _remove_stale_exports(outdir)
    path = outdir / "trajectory.json"
    write_atomic(path, dumps_trajectory_document(outcome.document))
    outcome.written.append(path)
    if outcome.export is not None:
        outcome.written.extend(outcome.export.paths)
    return outcome


def _write_figures_and_report(outcome: PlanOutcome, outdir: Path, notes: Sequence[str] = (),
                              drawer: BackgroundFigures | None = None, processes: int | None = None
                              ) -> list[Path]:
    """Figures and ``report.md`` of a plan; returns the report and (when drawn) the figures folder.

    ``drawer`` (forked before the planning) draws the figures when given, else this process does, on
    ``processes`` (:func:`gcsplan.report.figures.draw_figures`; 1 forks nothing).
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

        figs = draw_figures(outcome.result, outdir, waypoints_latlon=waypoints, flown_xy_m=flown, processes=processes)
    warnings = list(export.warnings) if export is not None else []
    if outcome.error is not None:
        warnings.append(f"mission export refused: {outcome.error}")
    warnings += notes
    written = [write_report(outcome.result, outdir, figures=figs, document=outcome.document, warnings=warnings)]
    from gcsplan.report.returns_section import plan_returns_section  # issue 19: the failsafe returns

    written += plan_returns_section(outdir, export, outcome.result, figure=bool(figs))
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


def build_as_flown(result: PlanResult, autopilot: Autopilot | str, plan_fn: Callable[[Mission], PlanResult], *,
                   count_profiles: bool = False) -> ExportBuild:
    """:func:`~gcsplan.export.files.build_exports`, re-planning with more clearance where the flight needs it.

    The re-planning is :mod:`gcsplan.asflown.replan`; nothing is written.

    The build gains :class:`~gcsplan.metrics.Replans` (with, after a re-plan, the length of the path
    the exported mission follows); the planned trajectory
    of ``result`` is what ``trajectory.json`` keeps. ``count_profiles`` as
    :func:`~gcsplan.export.files.build_exports` (off here: ``gcsplan plan --count-profiles`` turns it on).

    Raises
    ------
    AsFlownInfeasibleError
        When no re-plan keeps the margin as flown.
    ExportError
        As :func:`~gcsplan.export.files.build_exports`.
    """
    from gcsplan.asflown.replan import export_with_replans
    from gcsplan.export.files import build_exports

    out, how = export_with_replans(result, lambda r: build_exports(r, autopilot, count_profiles=count_profiles),
                                   plan_fn)
    rows = list(out.rows)
    warnings = list(out.warnings)
    exported_path_length_m = None
    if how.replans:
        assert how.result.trajectory is not None
        exported_path_length_m = how.result.trajectory.length_m
        warnings.append(how.note())
        rows.append(("warning", how.note()))
    replans = Replans(replans=how.replans, inflation_m=dict(sorted(how.inflation_m.items())),
                      exported_path_length_m=exported_path_length_m)
    return replace(out, replans=replans, rows=tuple(rows), warnings=tuple(warnings),
                   reordered=how.result if how.avoided_turns else None)


def export_as_flown(result: PlanResult, outdir: Path, autopilot: Autopilot | str,
                    plan_fn: Callable[[Mission], PlanResult], *, count_profiles: bool = False) -> ExportOutcome:
    """:func:`build_as_flown` and :func:`~gcsplan.export.files.write_exports` into ``outdir``.

    Raises
    ------
    AsFlownInfeasibleError
        When no re-plan keeps the margin as flown.
    ExportError
        As :func:`~gcsplan.export.files.export_all`.
    """
    from gcsplan.export.files import write_exports

    return write_exports(build_as_flown(result, autopilot, plan_fn, count_profiles=count_profiles), outdir)
