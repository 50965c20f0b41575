"""Turn a verified plan into a MAVLink mission that keeps the margin as flown.

:func:`build_mission` resamples the trajectory (:mod:`gcsplan.waypoints.resample`), sets up the vehicle
(:mod:`gcsplan.flight.model`, the ArduPlane model calibrated against SITL) and hands the waypoints to the
construction (:mod:`gcsplan.asflown.construct`): the waypoints are pre-compensated until the simulated
flight of what the vehicle will store keeps ``margin + buffer``, the closing loiter is placed where its
flown circle keeps it too. A mission that cannot keep it raises
:class:`~gcsplan.asflown.construct.AsFlownInfeasibleError` naming the zones (the pipeline re-plans around
them, :mod:`gcsplan.asflown.replan`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gcsplan.asflown.arcs import simulated_arc_deviation, simulated_corner
from gcsplan.asflown.check import FlightReport, circle_clearance_m
from gcsplan.asflown.construct import (
    AsFlownInfeasibleError,
    AsFlownReport,
    ConstructInputs,
    construct,
    default_buffer_m,
    loiter_candidates,
)
from gcsplan.asflown.via import via_misses, via_warnings
from gcsplan.errors import ExportError
from gcsplan.flight.model import TrackingModel, course_for_heading, default_tracking_model, takeoff_drift_m
from gcsplan.flight.noise import NoisyMinimum, noisy_minimum
from gcsplan.mavlink.encode import MissionEncoder, geodetic
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mavlink.landing import LandingPlan, landing_notes, landing_package, landing_plan
from gcsplan.mavlink.profiles import AutopilotProfile, FinalLoiter, get_profile
from gcsplan.mavlink.route_items import route_stations_m
from gcsplan.metrics import ViaMiss
from gcsplan.mission import Mission
from gcsplan.mission.export_options import ExportOptions, parse_export_options
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.settings import Autopilot
from gcsplan.units import format_length_m
from gcsplan.waypoints.legs import merge_segments
from gcsplan.waypoints.resample import MissionWaypoint, ResampleSettings, Resampling, resample
from gcsplan.wind_plan import grid_wind
from gcsplan.zones import CircleZone, PolygonZone

__all__ = [
    "ARDUPILOT_FENCE_CIRCLES",
    "AsFlownInfeasibleError",
    "AsFlownReport",
    "BuiltMission",
    "build_mission",
    "export_options_of",
    "polygons_of",
    "zones_of",
]

#: ArduPilot's default fence storage holds this many circles (observed on ArduPlane SITL 4.7.0-dev)
ARDUPILOT_FENCE_CIRCLES = 51


@dataclass(frozen=True, slots=True, kw_only=True)
class BuiltMission:
    """A mission encoded for one profile and verified as flown."""

    profile: AutopilotProfile
    package: MissionPackage
    resampling: Resampling
    waypoints: tuple[MissionWaypoint, ...]
    loiter: FinalLoiter
    takeoff_end_xy_m: tuple[float, float] | None
    model: TrackingModel
    report: AsFlownReport
    tolerance_m: float
    flat_map_tolerance_m: float
    repairs: int
    max_repair_shift_m: float
    warnings: tuple[str, ...]
    buffer_m: float = 0.0
    baseline_min_clearance_m: float = float("nan")
    loiter_entry_xy_m: tuple[float, float] | None = None
    #: how the simulated flight passes each via point (:func:`gcsplan.asflown.via.via_misses`)
    via_misses: tuple[ViaMiss, ...] = ()
    #: the flown minimum clearance to expect with the vehicle's track noise (PX4; None without noise)
    noisy_minimum: NoisyMinimum | None = None
    #: the landing the mission ends with (``landing:``; :mod:`gcsplan.mavlink.landing`), None: a final loiter
    landing: LandingPlan | None = None

    @property
    def exported_length_m(self) -> float:
        """Length of the exported waypoint polyline from the start (or take-off end) to the goal waypoint."""
        pts = [w for w in self.waypoints if w.role != "loiter_entry"]
        start = [self.takeoff_end_xy_m] if self.takeoff_end_xy_m is not None and pts and pts[0].role != "start" else []
        xy = [*start, *((w.x_m, w.y_m) for w in pts)]
        return sum(math.dist(a, b) for a, b in itertools.pairwise(xy))

    @property
    def asflown_length_m(self) -> float:
        """Length of the simulated flight up to the goal."""
        fl = self.report.flight
        end = fl.goal_index if fl.reached_goal else fl.track_xy_m.shape[0]
        seg = fl.track_xy_m[1:end] - fl.track_xy_m[: max(0, end - 1)]
        return float(math.fsum(map(math.hypot, seg[:, 0].tolist(), seg[:, 1].tolist())))

    @property
    def item_count(self) -> int:
        """Mission items as uploaded (ArduPilot: home placeholder included)."""
        return len(self.package.items)


def export_options_of(mission: Mission) -> ExportOptions:
    """The mission's export options, whether already parsed or still the raw ``export`` pairs."""
    raw: Any = mission.export
    if isinstance(raw, ExportOptions):
        return raw
    return parse_export_options(dict(raw or ()), mission.source)


def zones_of(result: PlanResult) -> tuple[CircleZone, ...]:
    """The problem's zones (local plane, true radii)."""
    return tuple(CircleZone(name=z.name, x_m=z.x_m, y_m=z.y_m, radius_m=z.radius_m) for z in result.problem.zones)


def polygons_of(result: PlanResult) -> tuple[PolygonZone, ...]:
    """The problem's polygonal zones (local plane, counter-clockwise)."""
    return problem_polygons(result.problem)


def _loiter_direction(result: PlanResult, options: ExportOptions) -> bool | None:
    """True = counter-clockwise; None = auto without a preference."""
    if options.final_loiter_direction == "cw":
        return False
    if options.final_loiter_direction == "ccw":
        return True
    assert result.trajectory is not None
    for seg in reversed(merge_segments(result.trajectory.segments)):
        if not seg.is_straight:
            return seg.curvature_1pm > 0
    return None


def _choose_loiter(result: PlanResult, profile: AutopilotProfile, options: ExportOptions,
                   zones: Sequence[CircleZone]) -> tuple[FinalLoiter, list[str]]:
    """The final loiter and its warnings: continuing the last turn unless only the other way keeps the margin."""
    m = result.mission
    r_min = m.aircraft.min_turn_radius_m
    radius = r_min if options.final_loiter_radius_m is None else options.final_loiter_radius_m
    if radius < r_min:
        raise ExportError(
            f"{m.source}: export.final_loiter_radius_m ({radius:g} m) is below aircraft.min_turn_radius_m "
            f"({r_min:g} m); the aircraft cannot fly that loiter"
        )
    goal = result.problem.goal
    pref = _loiter_direction(result, options)
    order = [pref] if options.final_loiter_direction != "auto" else (
        [pref, not pref] if pref is not None else [False, True])
    warnings: list[str] = []
    chosen: FinalLoiter | None = None
    for ccw in order:
        assert ccw is not None
        lo = profile.final_loiter(Pose2(goal.x_m, goal.y_m, goal.yaw_rad), radius_m=radius, ccw=ccw)
        polys = polygons_of(result)
        if not zones and not polys:
            chosen = lo
            break
        rr = (lo.encoded.radius_m, lo.planned_radius_m)
        clr = float(circle_clearance_m(lo.x_m, lo.y_m, min(rr), max(rr), zones, polys).min())
        if clr > m.safety_margin_m:
            chosen = lo
            if ccw != order[0]:
                warnings.append(
                    f"final loiter turns {'counter-clockwise' if ccw else 'clockwise'}: the circle continuing "
                    f"the last turn would not keep the margin"
                )
            break
        if chosen is None:
            chosen = lo
    assert chosen is not None
    if chosen.encoded.warning:
        warnings.append(chosen.encoded.warning)
    return chosen, warnings


def vehicle_model(result: PlanResult, profile: AutopilotProfile, opts: ExportOptions) -> TrackingModel:
    """The simulated vehicle for ``profile``; refused when it could not fly the plan's turns."""
    m = result.mission
    r_min = m.aircraft.min_turn_radius_m
    veh = opts.vehicle
    over = veh.overrides()
    v_air = m.aircraft.cruise_speed_m_s
    sim = None if veh.similarity == "auto" else veh.similarity == "on"
    try:
        model = default_tracking_model(profile.name, min_turn_radius_m=r_min, cruise_speed_m_s=v_air,
                                       ground_speed_m_s=veh.ground_speed_m_s, similarity=sim, **over)
        if veh.l1_distance_m is not None:
            model = replace(model, l1_period_s=math.pi * veh.l1_distance_m / (model.l1_damping * model.speed_m_s))
        gw = grid_wind(m, result.frame)
        if gw is not None and gw.speed_m_s > 0.0:
            model = model.in_wind(gw.east_m_s, gw.north_m_s)
    except ValueError as exc:
        raise ExportError(f"{m.source}: export.vehicle: {exc}") from None
    if model.turn_radius_m > r_min * (1 + 1e-9):
        raise ExportError(
            f"{m.source}: export.vehicle.roll_limit_deg ({model.roll_limit_deg:g} deg) gives a turn radius of "
            f"{model.turn_radius_m:.1f} m at {model.speed_m_s:g} m/s, more than "
            f"aircraft.min_turn_radius_m ({r_min:g} m): the aircraft could not fly the plan"
        )
    return model


def _fixed_acceptance(profile: AutopilotProfile, opts: ExportOptions) -> float | None:
    """The acceptance radius every waypoint carries when the mission file sets one (as the profile stores it)."""
    if opts.acceptance_radius_m is None:
        return None
    if profile.name == Autopilot.ARDUPILOT:
        return float(profile.ardupilot_acceptance(opts.acceptance_radius_m))
    return opts.acceptance_radius_m


def _resample_settings(profile: AutopilotProfile, opts: ExportOptions, model: TrackingModel, fixed_acc: float | None,
                       tol: float, flat: float) -> ResampleSettings:
    """What the resampler designs against: the tolerances and this vehicle's switching."""

    def vehicle_switch(turn_rad: float) -> float:
        return model.switch_distance_m(turn_rad, fixed_acc or 0.0)

    px4 = profile.name == Autopilot.PX4
    return ResampleSettings(
        tolerance_m=tol, flat_map_tolerance_m=flat, slack_fraction=opts.slack_fraction,
        vehicle_turn_radius_m=model.turn_radius_m, switch_model=vehicle_switch,
        hint_limit_m=profile.hint_limit_m if fixed_acc is None else 0.0,
        min_leg_m=model.vehicle_acceptance_m if px4 else 0.0, flat_map=profile.flat_map,
        arc_deviation=simulated_arc_deviation(model) if px4 else None, alpha_candidates=7 if px4 else 49,
        corner=simulated_corner(model) if px4 else None,
    )


def _takeoff(result: PlanResult, opts: ExportOptions, wps: list[MissionWaypoint], warnings: list[str],
             model: TrackingModel
             ) -> tuple[list[MissionWaypoint], tuple[float, float] | None, tuple[float, float, float]]:
    """(waypoints, climb-out end, where the simulated flight starts).

    When the plan starts at the end of the climb-out (:func:`gcsplan.asflown.replan.climbout_start`: the
    pipeline plans from there with ``export.takeoff``), NAV_TAKEOFF ends at the plan's start and every
    waypoint is kept. A plan that starts on the runway drops the waypoints under the climb-out instead.

    In wind NAV_TAKEOFF holds the runway heading, not the track: the climb drifts with the wind
    (:func:`~gcsplan.flight.model.takeoff_drift_m`, measured in SITL), so the simulated flight starts at
    the drifted climb end on the course of that heading in the wind (``model``'s wind; still air: the
    planned climb end, as before).
    """
    m = result.mission
    start = result.problem.start
    if not opts.takeoff:
        return wps, None, (start.x_m, start.y_m, start.yaw_rad)
    climb = m.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
    if math.hypot(start.x_m, start.y_m) > 1e-6 * m.aircraft.min_turn_radius_m:
        return wps, (start.x_m, start.y_m), drifted_climb_end(model, (start.x_m, start.y_m), start.yaw_rad, climb)
    takeoff_end = (start.x_m + climb * math.cos(start.yaw_rad), start.y_m + climb * math.sin(start.yaw_rad))
    kept = [w for w in wps if w.role != "start" and w.s_m > climb]
    if len(kept) < len(wps) - 1:
        warnings.append(
            f"take-off: the climb-out ({format_length_m(climb, m.aircraft.min_turn_radius_m)} straight along the "
            f"start heading) covers {len(wps) - 1 - len(kept)} waypoint(s) of the planned path; they are dropped"
        )
    return kept, takeoff_end, drifted_climb_end(model, takeoff_end, start.yaw_rad, climb)


def drifted_climb_end(model: TrackingModel, end_xy_m: tuple[float, float], yaw_rad: float, climb_m: float
                      ) -> tuple[float, float, float]:
    """Where the flight after NAV_TAKEOFF starts: the climb-out end moved by the wind, on the ground course
    of the start heading in that wind (in still air exactly ``(end, yaw)``)."""
    if model.wind_speed_m_s == 0.0:
        return end_xy_m[0], end_xy_m[1], yaw_rad
    dx, dy = takeoff_drift_m(model, yaw_rad, climb_m)
    return end_xy_m[0] + dx, end_xy_m[1] + dy, course_for_heading(model, yaw_rad)



#: measured in PX4 SITL (10 flights to 120 m): NAV_TAKEOFF ends 198-271 m from the launch point along its line
PX4_TAKEOFF_RUN_PER_ALTITUDE = 2.5


def _profile_warnings(result: PlanResult, profile: AutopilotProfile, opts: ExportOptions,
                      wps: Sequence[MissionWaypoint], fixed_acc: float | None) -> list[str]:
    """What this profile cannot send or store as planned."""
    m = result.mission
    out: list[str] = []
    if profile.name == Autopilot.PX4 and opts.takeoff:
        climb = m.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
        if climb < PX4_TAKEOFF_RUN_PER_ALTITUDE * m.altitude_m:
            out.append(f"PX4: the climb-out ({format_length_m(climb, m.aircraft.min_turn_radius_m)} at "
                       f"{opts.takeoff_climb_angle_deg:g} deg) is shorter than PX4 SITL's runway take-off needs to "
                       f"reach {m.altitude_m:g} m (up to {PX4_TAKEOFF_RUN_PER_ALTITUDE:g} m per metre, measured): PX4 "
                       "may end the take-off past the plan's start and turn back to it; use a shallower "
                       "export.takeoff_climb_angle_deg")
    if profile.name == Autopilot.PX4 and opts.acceptance_radius_m is not None:
        out.append("PX4: export.acceptance_radius_m is not sent (fixed-wing PX4 ignores NAV_WAYPOINT param2 "
                   "and switches at NAV_ACC_RAD / its NPFG distance, which export.vehicle models)")
    if profile.name == Autopilot.ARDUPILOT and fixed_acc is None:
        over = sum(1 for w in wps if w.role == "arc" and w.anticipation_m > profile.hint_limit_m)
        if over:
            out.append(
                f"ArduPilot: {over} waypoint(s) need more turn anticipation than NAV_WAYPOINT param2 can hold "
                f"(255 m); they carry param2 = 0 and the vehicle's WP_RADIUS rule applies (simulated)"
            )
    if profile.name == Autopilot.ARDUPILOT and len(m.zones) > ARDUPILOT_FENCE_CIRCLES:
        out.append(
            f"ArduPilot: {len(m.zones)} fence circles; the default fence storage holds {ARDUPILOT_FENCE_CIRCLES}"
        )
    return out


#: a route point that carries items and lies farther than this from every resampled waypoint gets its own
PIN_DISTANCE_M = 1.0
#: ... when the path turns by at most PIN_TURN_RAD within PIN_STRAIGHT_M either side (a via point's heading,
#: converted between true and grid north at two places, leaves sub-millimetre arcs at the point itself)
PIN_STRAIGHT_M = 2.0
PIN_TURN_RAD = 1e-3
#: the turn's last vertex is kept in place when it is at most this far before the lead-in start (m of path)
PIN_LEAD_BACK_M = 30.0


def pin_carried_points(result: PlanResult, waypoints: Sequence[MissionWaypoint]) -> list[MissionWaypoint]:
    """The resampled waypoints with one more (role ``camera``) at every route point that carries items (a camera
    trigger of a survey line) on a straight part of the planned path, where the resampler left no vertex. The
    as-flown construction does not move them (:mod:`gcsplan.asflown.construct`): the camera line stays the line.

    The carried items follow the waypoint nearest their route point (:mod:`gcsplan.mavlink.route_items`); a
    straight leg merged through the point would otherwise move them to its ends. A waypoint on a straight leg
    changes nothing the aircraft flies. Only a repaired survey is pinned (its camera lines); any other mission
    gets its waypoints unchanged.
    """
    wps = list(waypoints)
    if result.mission.survey_route is None or result.trajectory is None or len(wps) < 2:
        return wps  # a route's other carried items keep following the nearest waypoint, as before
    stations = route_stations_m(result)
    traj = result.trajectory
    for line in result.mission.survey_route.lines:  # the lead-in too: the aircraft settles on the line from there
        s_in = stations[min(line.via_index + 1, len(stations) - 1)]
        s_on = stations[min(line.via_index + 2, len(stations) - 1)]
        last = max((i for i, w in enumerate(wps) if w.s_m < s_on - PIN_DISTANCE_M), default=None)
        if last is not None and wps[last].role in ("arc", "split") and wps[last].s_m > s_in - PIN_LEAD_BACK_M:
            wps[last] = replace(wps[last], role="camera")  # the vertex the lead-in leaves from (the turn's last)
    for point in sorted({c.point for c in result.mission.carried_items}):
        s = stations[min(point, len(stations) - 1)]
        if any(abs(w.s_m - s) <= PIN_DISTANCE_M for w in wps):
            continue
        k = next((i for i, w in enumerate(wps) if w.s_m > s), None)
        if k is None or k == 0:
            continue
        before, after = traj.pose_at(max(0.0, s - PIN_STRAIGHT_M)), traj.pose_at(min(traj.length_m, s + PIN_STRAIGHT_M))
        if abs(math.remainder(after.yaw_rad - before.yaw_rad, 2.0 * math.pi)) > PIN_TURN_RAD:
            continue  # on a turn the resampler's vertices are the turn; the items stay at the nearest
        pose = traj.pose_at(s)
        lat, lon = geodetic(result, pose.x_m, pose.y_m)
        wps.insert(k, MissionWaypoint(x_m=pose.x_m, y_m=pose.y_m, lat_deg=lat, lon_deg=lon, role="camera", s_m=s))
    return wps


def build_mission(result: PlanResult, autopilot: Autopilot | str = Autopilot.ARDUPILOT,
                  options: ExportOptions | None = None) -> BuiltMission:
    """Resample, encode for ``autopilot`` and construct the mission so that it keeps the margin as flown.

    Raises
    ------
    ExportError
        When the plan is not solved, an option does not fit the aircraft, or the mission does not fit
        the vehicle's storage.
    AsFlownInfeasibleError
        (a :class:`~gcsplan.errors.VerificationError`) when the simulated flight cannot keep the margin plus
        buffer; it names the zones and their deficits.
    """
    if result.trajectory is None or not result.solved:
        raise ExportError(f"{result.mission.name}: nothing to export: the plan is {result.status.value}")
    opts = options if options is not None else export_options_of(result.mission)
    profile = get_profile(autopilot)
    m = result.mission
    r_min = m.aircraft.min_turn_radius_m
    zones = zones_of(result)
    polys = polygons_of(result)
    model = vehicle_model(result, profile, opts)
    tol = opts.tolerance_m(r_min, m.safety_margin_m)
    flat = opts.flat_tolerance_m(tol)
    fixed_acc = _fixed_acceptance(profile, opts)
    settings = _resample_settings(profile, opts, model, fixed_acc, tol, flat)
    rs = resample(result.trajectory, result.frame, zones=zones, margin_m=m.safety_margin_m, settings=settings,
                  polygons=polys)
    warnings = list(rs.warnings)
    loiter, lw = _choose_loiter(result, profile, opts, zones)
    wps, takeoff_end, sim_start = _takeoff(result, opts, pin_carried_points(result, rs.waypoints), warnings, model)
    if not wps:
        raise ExportError(f"{m.name}: no waypoint is left after the take-off climb-out")
    warnings += _profile_warnings(result, profile, opts, wps, fixed_acc)
    if model.scaled_from_reference:
        plane = "PX4 SITL's SIH airplane" if profile.name == Autopilot.PX4 else "the ArduPlane SITL plane"
        warnings.append(f"vehicle model: {plane} scaled by dynamic similarity to R_min "
                        f"{format_length_m(r_min, r_min)} at {model.speed_m_s:g} m/s ({model.describe()})")
    encoder = MissionEncoder(result=result, profile=profile, options=opts, loiter=loiter, takeoff_end_xy_m=takeoff_end)
    buffer = (opts.asflown_buffer_m if opts.asflown_buffer_m is not None
              else default_buffer_m(r_min, model.noise_sd_m))
    radius = r_min if opts.final_loiter_radius_m is None else opts.final_loiter_radius_m
    clearance = m.safety_margin_m + buffer
    cands = loiter_candidates(loiter, encoder, goal=result.problem.goal, radius_m=radius, zones=zones, polygons=polys,
                              clearance_m=clearance, model=model, r_min=r_min)
    ci = ConstructInputs(
        encoder=encoder, waypoints=tuple(wps), model=model, zones=zones, polygons=polys, sim_start=sim_start,
        clearance_m=clearance, max_rounds=opts.max_repairs,
        goal_tol_m=opts.goal_tolerance_m if opts.goal_tolerance_m is not None else 0.1 * r_min,
        goal_required=opts.goal_tolerance_m is not None, landing=landing_plan(result, opts),
    )
    out = construct(ci, cands)
    if out.loiter != loiter or out.loiter_entry_xy_m is not None:
        warnings += _moved_loiter_warnings(out.loiter, out.loiter_entry_xy_m, r_min)
    else:
        warnings += lw
    if out.rounds:
        warnings.append(
            f"as flown: {out.rounds} pre-compensation round(s) moved waypoints up to "
            f"{format_length_m(out.max_shift_m, r_min)} so that the simulated flight keeps the margin + "
            f"{format_length_m(buffer, r_min)}"
        )
    warnings += list(out.report.notes)
    via = via_misses(result, out.report.flight, ci.goal_tol_m)
    warnings += via_warnings(via, r_min)
    noisy = _noisy_minimum(out.report.flight, model, zones, polys)
    package, landing = out.package, ci.landing
    if landing is not None:  # the closing loiter becomes the landing sequence (gcsplan.mavlink.landing)
        package = landing_package(landing, result, profile, package, out.waypoints, out.loiter)
        warnings += landing_notes(landing, profile)
    return BuiltMission(
        profile=profile, package=replace(package, warnings=tuple(warnings)), resampling=rs,
        waypoints=out.waypoints, loiter=out.loiter, takeoff_end_xy_m=takeoff_end, model=model, report=out.report,
        tolerance_m=tol, flat_map_tolerance_m=flat, repairs=out.rounds, max_repair_shift_m=out.max_shift_m,
        warnings=tuple(warnings), buffer_m=buffer, baseline_min_clearance_m=out.baseline_min_clearance_m,
        loiter_entry_xy_m=out.loiter_entry_xy_m, via_misses=via, noisy_minimum=noisy, landing=landing,
    )


def _noisy_minimum(flight: FlightReport, model: TrackingModel, zones: Sequence[CircleZone],
                   polygons: Sequence[PolygonZone]) -> NoisyMinimum | None:
    """The expected flown minimum of the simulated mission part with the model's track noise (None without)."""
    noise = model.track_noise
    if noise is None:
        return None
    end = flight.goal_index + 1 if flight.reached_goal else flight.track_xy_m.shape[0]
    xy = flight.track_xy_m[:end]
    if xy.shape[0] < 2:
        return None
    step = np.diff(xy, axis=0)
    zarr = np.array([[z.x_m, z.y_m, z.radius_m] for z in zones], dtype=np.float64).reshape(-1, 3)
    return noisy_minimum(xy[1:], np.arctan2(step[:, 1], step[:, 0]), flight.time_step_s, zarr,
                         [np.asarray(p.vertices_m, dtype=np.float64) for p in polygons], noise=noise)


def _moved_loiter_warnings(loiter: FinalLoiter, entry: tuple[float, float] | None, r_min: float) -> list[str]:
    out = []
    if entry is not None:
        out.append("final loiter: the circle tangent at the goal does not keep the margin as flown; it follows a "
                   "straight run along the goal heading (an extra waypoint)")
    out.append(f"final loiter turns {'counter-clockwise' if loiter.ccw else 'clockwise'} "
               f"({format_length_m(loiter.encoded.radius_m, r_min)})")
    if loiter.encoded.warning:
        out.append(loiter.encoded.warning)
    return out
