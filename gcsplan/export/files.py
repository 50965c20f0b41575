"""Write a plan's mission files: the MAVLink mission for one profile as ``.plan``, ``.waypoints`` and GeoJSON.

:func:`export_all` builds the mission for the requested profile (:func:`gcsplan.asflown.build.build_mission`),
counts the items the other profiles need, writes ``mission.plan``, ``mission.waypoints`` and
``trajectory.geojson`` atomically and returns the summary rows and the metrics for ``trajectory.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from gcsplan.asflown.build import BuiltMission, build_mission, export_options_of, polygons_of, zones_of
from gcsplan.asflown.vehicle_record import built_record
from gcsplan.errors import GcsplanError
from gcsplan.export.atomic import write_atomic
from gcsplan.export.geojson import dumps_geojson, geojson_document
from gcsplan.export.qgc_plan import dumps_plan
from gcsplan.export.rally import ReturnPlan, export_returns, summarise, with_rally
from gcsplan.export.wpl import dumps_wpl
from gcsplan.mavlink.items import MissionPackage
from gcsplan.metrics import ExportStats, Replans
from gcsplan.mission.export_options import ExportOptions
from gcsplan.result import PlanResult
from gcsplan.settings import Autopilot
from gcsplan.units import format_length_m

FILES = ("mission.plan", "mission.waypoints", "trajectory.geojson")


@dataclass(frozen=True, slots=True, kw_only=True)
class ExportOutcome:
    """What :func:`export_all` produced."""

    built: BuiltMission
    paths: tuple[Path, ...]
    warnings: tuple[str, ...]
    rows: tuple[tuple[str, str], ...]
    stats: ExportStats
    items_by_profile: dict[str, int | None] = field(default_factory=dict)
    replans: Replans | None = None
    #: the re-planned result the files follow when the as-flown re-plan flew a survey's lines in another order
    #: (:func:`gcsplan.asflown.replan.export_with_replans`); None otherwise
    reordered: PlanResult | None = None
    #: the failsafe returns and the rally points placed (gcsplan.export.rally; None: not an ArduPilot build)
    returns: ReturnPlan | None = None

    @property
    def package(self) -> MissionPackage:
        """The package for the requested profile (what ``gcsplan run`` uploads)."""
        return self.built.package


def export_stats(built: BuiltMission, items_by_profile: dict[str, int | None]) -> ExportStats:
    """What the export measured (``trajectory.json`` ``metrics``: :meth:`ExportStats.as_dict`)."""
    rep = built.report
    return ExportStats(
        export_autopilot=built.profile.name,
        mission_items=built.item_count,
        mission_items_by_profile=dict(items_by_profile),
        mission_waypoints=len(built.waypoints),
        resample_tolerance_m=built.tolerance_m,
        flat_map_tolerance_m=built.flat_map_tolerance_m,
        asflown_leg_min_clearance_m=rep.legs.min_clearance_m,
        asflown_leg_min_clearance_zone=rep.legs.min_clearance_zone,
        asflown_sim_min_clearance_m=rep.flight.min_clearance_m,
        asflown_sim_min_clearance_zone=rep.flight.min_clearance_zone,
        asflown_max_cross_track_m=rep.flight.max_cross_track_m,
        asflown_goal_miss_m=rep.flight.goal_miss_m,
        asflown_goal_heading_error_deg=rep.flight.goal_heading_error_deg,
        asflown_repairs=built.repairs,
        asflown_max_repair_shift_m=built.max_repair_shift_m,
        asflown_buffer_m=built.buffer_m,
        asflown_unmodified_min_clearance_m=built.baseline_min_clearance_m,
        exported_length_m=built.exported_length_m,
        asflown_length_m=built.asflown_length_m,
        final_loiter_radius_m=built.loiter.encoded.radius_m,
        final_loiter_direction="ccw" if built.loiter.ccw else "cw",
        via_passes=tuple(built.via_misses),
    )


def export_rows(built: BuiltMission, items_by_profile: dict[str, int | None], margin_m: float, scale_m: float
                ) -> list[tuple[str, str]]:
    """Summary rows for ``gcsplan plan``."""
    rep = built.report

    def fmt(value_m: float) -> str:
        return format_length_m(value_m, scale_m)

    others = ", ".join(f"{k} {v if v is not None else 'fails'}" for k, v in items_by_profile.items())
    if len(items_by_profile) < len(Autopilot):
        others += " (the other profiles: --count-profiles)"
    lo = built.loiter
    takeoff = ", take-off" if built.takeoff_end_xy_m is not None else ""
    rows = [
        ("mission", f"{built.item_count} items for {built.profile.name} ({len(built.waypoints)} waypoints{takeoff}, "
                    f"final loiter {fmt(lo.encoded.radius_m)} {'ccw' if lo.ccw else 'cw'}); "
                    f"items per profile: {others}"),
        ("resampling", f"cross-track tolerance {fmt(built.tolerance_m)}, flat-map tolerance "
                       f"{fmt(built.flat_map_tolerance_m)}, {built.resampling.n_merged_segments} merged "
                       f"segments"),
        ("as flown", (f"legs min clearance {fmt(rep.legs.min_clearance_m)} "
                      f"({rep.legs.min_clearance_zone}), simulated {fmt(rep.flight.min_clearance_m)} "
                      f"({rep.flight.min_clearance_zone})"
                      + (f", expected with the vehicle's track noise {fmt(built.noisy_minimum.expected_m)} (5 %: "
                         f"{fmt(built.noisy_minimum.p05_m)})" if built.noisy_minimum is not None else "")
                      + f"; margin {fmt(margin_m)}")
                     if rep.legs.min_clearance_zone else "no no-fly zones"),
        ("tracking", f"max cross-track {fmt(rep.flight.max_cross_track_m)}, goal passed at "
                     f"{fmt(rep.flight.goal_miss_m)} / {rep.flight.goal_heading_error_deg:.1f} deg"
                     + (f"; {built.repairs} pre-compensation round(s), waypoints moved up to "
                        f"{fmt(built.max_repair_shift_m)}" if built.repairs else "")),
    ]
    rows.append(("exported", f"length {fmt(built.exported_length_m)} (waypoints), as flown "
                           f"{fmt(built.asflown_length_m)} (simulated)"))
    rows += [("warning", w) for w in built.warnings]
    return rows


def export_all(result: PlanResult, outdir: Path, autopilot: Autopilot | str = Autopilot.ARDUPILOT,
               options: ExportOptions | None = None, *, count_profiles: bool = True) -> ExportOutcome:
    """Build, verify and write ``mission.plan``, ``mission.waypoints`` and ``trajectory.geojson``.

    Parameters
    ----------
    result : PlanResult
        A solved plan.
    outdir : Path
        Output folder (created if needed); files are written atomically.
    autopilot : Autopilot or str
        ``ardupilot`` (default), ``px4`` or ``generic``.
    options : ExportOptions, optional
        Default: the mission's ``export:`` block.
    count_profiles : bool
        Also build (and verify) the other profiles to report their item counts (each is a whole build:
        resampling and as-flown construction). Without, ``items_by_profile`` holds only ``autopilot``.

    Raises
    ------
    ExportError, VerificationError
        As :func:`build_mission`; nothing is written then.
    """
    opts = options if options is not None else export_options_of(result.mission)
    built = build_mission(result, autopilot, opts)
    counts: dict[str, int | None] = {}
    for profile in Autopilot:
        if profile == built.profile.name:
            counts[profile] = built.item_count
        elif count_profiles:
            try:
                counts[profile] = build_mission(result, profile, opts).item_count
            except GcsplanError:
                counts[profile] = None
    m = result.mission
    assert result.trajectory is not None
    returns = export_returns(result, built, opts)  # issue 19: rally points where a failsafe return misses the margin
    built = replace(built, package=with_rally(built.package, returns, result.frame, m.altitude_m))
    pkg = built.package
    doc = geojson_document(
        frame=result.frame, trajectory=result.trajectory, package=pkg, zones=zones_of(result),
        polygons=polygons_of(result),
        margin_m=m.safety_margin_m, min_turn_radius_m=m.aircraft.min_turn_radius_m,
        start_heading_deg=m.start.heading_deg, goal_heading_deg=m.goal.heading_deg,
        loiter_xy_radius_m=(built.loiter.x_m, built.loiter.y_m, built.loiter.encoded.radius_m),
        track_xy_m=built.report.flight.track_xy_m,
    )
    texts = {"mission.plan": dumps_plan(pkg, built_record(built, result).as_json()),
             "mission.waypoints": dumps_wpl(pkg), "trajectory.geojson": dumps_geojson(doc)}
    paths: list[Path] = []
    for name in FILES:
        path = Path(outdir) / name
        write_atomic(path, texts[name])
        paths.append(path)
    scale = m.aircraft.min_turn_radius_m
    return ExportOutcome(
        built=built, paths=tuple(paths), warnings=built.warnings,
        rows=(*export_rows(built, counts, m.safety_margin_m, scale), *(summarise(returns) if returns else ())),
        stats=export_stats(built, counts), items_by_profile=counts, returns=returns,
    )
