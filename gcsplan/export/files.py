"""A plan's mission files: the MAVLink mission for one profile as ``.plan``, ``.waypoints`` and GeoJSON.

Building and writing are separate steps:

- :func:`build_exports` builds the mission for the requested profile (:func:`gcsplan.asflown.build.build_mission`),
  counts the items the other profiles need and returns an :class:`ExportBuild`: the typed items, the as-flown
  track, the summary rows and the metrics for ``trajectory.json``; the GeoJSON document and the file texts on
  demand. It writes
  nothing (what ``gcsplan serve`` calls on every edit).
- :func:`write_exports` writes ``mission.plan``, ``mission.waypoints`` and ``trajectory.geojson`` of a build
  atomically; :func:`export_all` is the two in a row.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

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
class ExportBuild:
    """What :func:`build_exports` built: the mission of one profile, verified as flown, nothing written.

    Attributes
    ----------
    built : BuiltMission
        The mission: ``built.package.items`` (and ``.fence``) are the typed MAVLink items
        (:class:`~gcsplan.mavlink.items.RawItem`) as uploaded, ``built.waypoints`` the waypoints (local plane and
        WGS84), ``built.report.flight.track_xy_m`` the simulated as-flown track (local plane, east/north m;
        ``result.frame.to_geodetic`` gives WGS84) and ``built.report`` both as-flown checks (minimum clearance,
        its zone and where).
    result : PlanResult
        The plan the mission follows (after a re-plan, the re-planned path with the true zones).
    vehicle : dict
        The vehicle record ``mission.plan`` and ``trajectory.json`` carry
        (:func:`gcsplan.asflown.vehicle_record.built_record`).
    rows : tuple of (str, str)
        The summary rows ``gcsplan plan`` prints.
    stats : ExportStats
        The export's metrics (``trajectory.json`` ``metrics``).
    warnings : tuple of str
        What the export warns about.
    items_by_profile : dict
        Mission items per profile (the requested one; all with ``count_profiles``; None: that profile fails).
    replans : Replans or None
        Set by :func:`gcsplan.app.pipeline.build_as_flown` (re-plans the construction asked for).
    """

    built: BuiltMission
    result: PlanResult
    vehicle: dict[str, Any]
    rows: tuple[tuple[str, str], ...]
    stats: ExportStats
    warnings: tuple[str, ...]
    items_by_profile: dict[str, int | None] = field(default_factory=dict)
    replans: Replans | None = None
    #: the re-planned result the mission follows when the as-flown re-plan flew a survey's lines in another order
    #: (:func:`gcsplan.asflown.replan.export_with_replans`; ``result`` then holds it too); None otherwise
    reordered: PlanResult | None = None
    #: the failsafe returns and the rally points placed (gcsplan.export.rally; None: not analysed)
    returns: ReturnPlan | None = None

    @property
    def package(self) -> MissionPackage:
        """The package for the requested profile (what ``gcsplan run`` uploads)."""
        return self.built.package

    def geojson(self) -> dict[str, Any]:
        """The ``trajectory.geojson`` document (planned path, waypoints, zones and margin rings, the loiter, the
        simulated as-flown track; WGS84), built on each call (rounding every coordinate is most of its cost)."""
        result, built = self.result, self.built
        m = result.mission
        assert result.trajectory is not None
        return geojson_document(
            frame=result.frame, trajectory=result.trajectory, package=built.package, zones=zones_of(result),
            polygons=polygons_of(result),
            margin_m=m.safety_margin_m, min_turn_radius_m=m.aircraft.min_turn_radius_m,
            start_heading_deg=m.start.heading_deg, goal_heading_deg=m.goal.heading_deg,
            loiter_xy_radius_m=(None if built.landing is not None else
                                (built.loiter.x_m, built.loiter.y_m, built.loiter.encoded.radius_m)),
            track_xy_m=built.report.flight.track_xy_m,
            landing_paths=(() if built.landing is None else (
                ("approach", built.landing.paths.approach),
                *((f"go_around_{side}", path) for side, path in built.landing.paths.go_around))),
        )

    def text(self, name: str) -> str:
        """The text of one of :data:`FILES` (``mission.plan``, ``mission.waypoints``, ``trajectory.geojson``),
        byte for byte what :func:`write_exports` writes."""
        if name == "mission.plan":
            return dumps_plan(self.package, self.vehicle)
        if name == "mission.waypoints":
            return dumps_wpl(self.package)
        if name == "trajectory.geojson":
            return dumps_geojson(self.geojson())
        raise ValueError(f"export file {name!r}: expected one of {', '.join(FILES)}")

    def texts(self) -> dict[str, str]:
        """Every file's text, by name (:meth:`text`)."""
        return {name: self.text(name) for name in FILES}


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


def export_rows(built: BuiltMission, items_by_profile: dict[str, int | None], margin_m: float, scale_m: float,
                stats: ExportStats | None = None) -> list[tuple[str, str]]:
    """Summary rows for ``gcsplan plan`` (``stats``: :func:`export_stats` of ``built``, when measured already)."""
    rep = built.report

    def fmt(value_m: float) -> str:
        return format_length_m(value_m, scale_m)

    others = ", ".join(f"{k} {v if v is not None else 'fails'}" for k, v in items_by_profile.items())
    if len(items_by_profile) < len(Autopilot):
        others += " (the other profiles: --count-profiles)"
    lo = built.loiter
    takeoff = ", take-off" if built.takeoff_end_xy_m is not None else ""
    ld = built.landing
    ending = (f"final loiter {fmt(lo.encoded.radius_m)} {'ccw' if lo.ccw else 'cw'}" if ld is None else
              f"landing: DO_LAND_START, final-approach fix at {fmt(ld.approach_alt_m)}, NAV_LAND on "
              f"{ld.landing.heading_deg:g} deg at {ld.landing.glide_slope_deg:g} deg glide slope")
    rows = [
        ("mission", f"{built.item_count} items for {built.profile.name} ({len(built.waypoints)} waypoints{takeoff}, "
                    f"{ending}); items per profile: {others}"),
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
    exported_m = stats.exported_length_m if stats is not None else built.exported_length_m
    asflown_m = stats.asflown_length_m if stats is not None else built.asflown_length_m
    rows.append(("exported", f"length {fmt(exported_m)} (waypoints), as flown {fmt(asflown_m)} (simulated)"))
    rows += [("warning", w) for w in built.warnings]
    return rows


def build_exports(result: PlanResult, autopilot: Autopilot | str = Autopilot.ARDUPILOT,
                  options: ExportOptions | None = None, *, count_profiles: bool = True) -> ExportBuild:
    """Build and verify the mission of ``result`` for ``autopilot``, in memory (nothing is written).

    The in-process export a live editor calls on every change (``gcsplan serve``): resampling, encoding and
    the as-flown construction; the file texts (:meth:`ExportBuild.text`) and the GeoJSON document
    (:meth:`ExportBuild.geojson`) only when asked. :func:`export_all` is this and :func:`write_exports`. It
    does not re-plan: :func:`gcsplan.app.pipeline.build_as_flown` wraps it with the re-planning the
    construction may ask for.

    Parameters
    ----------
    result : PlanResult
        A solved plan (:func:`gcsplan.app.pipeline.plan`).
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
        As :func:`build_mission` (:class:`~gcsplan.asflown.construct.AsFlownInfeasibleError` names the zones
        the flight cannot clear).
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
    scale = m.aircraft.min_turn_radius_m
    returns = export_returns(result, built, opts)  # issue 19: rally points where a failsafe return misses the margin
    if returns is not None:
        built = replace(built, package=with_rally(built.package, returns, result.frame, m.altitude_m))
    stats = export_stats(built, counts)
    return ExportBuild(
        built=built, result=result, vehicle=built_record(built, result).as_json(), warnings=built.warnings,
        rows=(*export_rows(built, counts, m.safety_margin_m, scale, stats), *(summarise(returns) if returns else ())),
        stats=stats, items_by_profile=counts, returns=returns,
    )


def write_exports(build: ExportBuild, outdir: Path) -> ExportOutcome:
    """Write :data:`FILES` of ``build`` into ``outdir`` (created if needed), each atomically.

    Raises
    ------
    ExportError
        When a file cannot be written.
    """
    paths: list[Path] = []
    for name in FILES:
        path = Path(outdir) / name
        write_atomic(path, build.text(name))
        paths.append(path)
    return ExportOutcome(
        built=build.built, paths=tuple(paths), warnings=build.warnings, rows=build.rows, stats=build.stats,
        items_by_profile=build.items_by_profile, replans=build.replans, reordered=build.reordered,
        returns=build.returns,
    )


def export_all(result: PlanResult, outdir: Path, autopilot: Autopilot | str = Autopilot.ARDUPILOT,
               options: ExportOptions | None = None, *, count_profiles: bool = True) -> ExportOutcome:
    """Build, verify and write ``mission.plan``, ``mission.waypoints`` and ``trajectory.geojson``.

    :func:`build_exports` then :func:`write_exports`; nothing is written when the build fails.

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
        As :func:`build_exports`.

    Raises
    ------
    ExportError, VerificationError
        As :func:`build_mission`; nothing is written then.
    """
    return write_exports(build_exports(result, autopilot, options, count_profiles=count_profiles), outdir)
