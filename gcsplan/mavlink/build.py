"""Turn a verified plan into a MAVLink mission that is safe as flown.

:func:`build_mission` resamples the trajectory (:mod:`gcsplan.mavlink.resample`), encodes the waypoints,
the optional take-off and the final loiter for one autopilot profile (:mod:`gcsplan.mavlink.profiles`),
decodes what was encoded back into the local plane and verifies *that* as flown
(:mod:`gcsplan.mavlink.asflown`): straight legs and a closed-loop simulated flight must keep the margin, and
the flight must pass the goal pose. When the simulated flight dips towards a zone (the planner
leaves next to no slack where it passes a zone closest), the waypoints flown at that moment are
moved away from the zone by the deficit and everything is checked again, a bounded number of
times; a mission that still fails raises :class:`~gcsplan.errors.VerificationError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.errors import ExportError, VerificationError
from gcsplan.mavlink.asflown import (
    FlightReport,
    FlownLoiter,
    FlownWaypoint,
    LegReport,
    TrackingModel,
    check_legs,
    circle_clearance_m,
    point_clearances_m,
    simulate,
)
from gcsplan.mavlink.definitions import (
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
)
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.mavlink.profiles import AutopilotProfile, FinalLoiter, get_profile
from gcsplan.mavlink.resample import (
    MissionWaypoint,
    ResampleSettings,
    Resampling,
    leg_polygon_clearance,
    merge_segments,
    resample,
)
from gcsplan.mission import Mission
from gcsplan.mission.export_options import ExportOptions, parse_export_options
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.zones import CircleZone, PolygonZone

#: the acceptance radius (m) of the goal waypoint where a profile honours one: reach the goal itself
GOAL_ACCEPTANCE_M = 1.0
#: a repair aims this far (times R_min) beyond the margin; passing requires only "> margin"
REPAIR_TARGET_PER_RADIUS = 2e-4
#: a repair overshoots the measured deficit by this factor
REPAIR_GAIN = 1.25
#: the largest total move of one waypoint by repairs, in cross-track tolerances
REPAIR_MAX_TOLERANCES = 3.0
#: ArduPilot's default fence storage holds this many circles (formats.md §0)
ARDUPILOT_FENCE_CIRCLES = 51


@dataclass(frozen=True, slots=True, kw_only=True)
class AsFlownReport:
    """Both as-flown checks and the verdict (``ok`` only when ``problems`` is empty)."""

    legs: LegReport
    flight: FlightReport
    margin_m: float
    ok: bool
    problems: tuple[str, ...]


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

    @property
    def item_count(self) -> int:
        """Mission items as uploaded (ArduPilot: home placeholder included)."""
        return len(self.package.items)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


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


def _fmt(value_m: float, scale_m: float) -> str:
    if not math.isfinite(value_m):
        return "none"
    if scale_m >= 10_000.0:
        return f"{value_m / 1000.0:.3f} km"
    return f"{value_m:.2f} m"


def _deg_e7(value_deg: float) -> int:
    return round(float(value_deg) * 1e7)


def _geo(result: PlanResult, x_m: float, y_m: float) -> tuple[float, float]:
    lat, lon = result.frame.to_geodetic(x_m, y_m)
    return float(lat), float(lon)


def _local(result: PlanResult, item: RawItem) -> tuple[float, float]:
    e, n = result.frame.to_local(lat_deg=item.x / 1e7, lon_deg=item.y / 1e7)
    return float(e), float(n)


# --------------------------------------------------------------------------------------------
# encode / decode
# --------------------------------------------------------------------------------------------


def encode_package(
    result: PlanResult,
    profile: AutopilotProfile,
    options: ExportOptions,
    waypoints: Sequence[MissionWaypoint],
    loiter: FinalLoiter,
    takeoff_end_xy_m: tuple[float, float] | None,
) -> MissionPackage:
    """MISSION_ITEM_INTs (and fence items) for ``profile``; positions as degE7 integers."""
    m = result.mission
    alt = round(m.altitude_m, 3)
    frame = profile.waypoint_frame
    items: list[RawItem] = []

    def add(**kw: Any) -> None:
        items.append(RawItem(seq=len(items), current=1 if not items else 0, **kw))

    if profile.has_home_item:
        add(frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, x=_deg_e7(m.start.lat_deg),
            y=_deg_e7(m.start.lon_deg), z=round(options.home_altitude_amsl_m, 3))
    if takeoff_end_xy_m is not None:
        lat, lon = _geo(result, *takeoff_end_xy_m)
        add(frame=frame, command=MAV_CMD_NAV_TAKEOFF, param1=float(options.takeoff_pitch_deg),
            param4=0.0 if profile.name == "ardupilot" else math.nan, x=_deg_e7(lat), y=_deg_e7(lon), z=alt)
    for w in waypoints:
        antic = GOAL_ACCEPTANCE_M if w.role == "goal" else w.anticipation_m
        p1, p2, p3, p4 = profile.waypoint_params(anticipation_m=antic, pass_radius_m=w.pass_radius_m,
                                                 acceptance_m=options.acceptance_radius_m)
        add(frame=frame, command=MAV_CMD_NAV_WAYPOINT, param1=p1, param2=p2, param3=p3, param4=p4,
            x=_deg_e7(w.lat_deg), y=_deg_e7(w.lon_deg), z=alt)
    lat, lon = _geo(result, loiter.x_m, loiter.y_m)
    add(frame=frame, command=MAV_CMD_NAV_LOITER_UNLIM, param3=loiter.encoded.param, x=_deg_e7(lat),
        y=_deg_e7(lon), z=alt)
    fence = tuple(
        RawItem(seq=j, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, autocontinue=0,
                param1=float(z.radius_m), x=_deg_e7(z.lat_deg), y=_deg_e7(z.lon_deg), z=0.0,
                mission_type=MISSION_TYPE_FENCE)
        for j, z in enumerate(m.zones)
    )
    # one MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION per vertex, param1 = the polygon's vertex count
    poly_items: list[RawItem] = []
    for poly in m.polygons:
        for lat, lon in poly.vertices_deg:
            poly_items.append(RawItem(
                seq=len(fence) + len(poly_items), frame=MAV_FRAME_GLOBAL,
                command=MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, autocontinue=0,
                param1=float(len(poly.vertices_deg)), x=_deg_e7(lat), y=_deg_e7(lon), z=0.0,
                mission_type=MISSION_TYPE_FENCE))
    fence = fence + tuple(poly_items)
    return MissionPackage(
        profile=profile.name, items=tuple(items), fence=fence, home_lat_deg=m.start.lat_deg,
        home_lon_deg=m.start.lon_deg, home_alt_m=options.home_altitude_amsl_m,
        cruise_speed_m_s=m.aircraft.cruise_speed_m_s, name=m.name,
    )


def decode_package(
    result: PlanResult, profile: AutopilotProfile, package: MissionPackage, planned_loiter_radius_m: float
) -> tuple[list[tuple[float, float]], list[FlownWaypoint], FlownLoiter | None]:
    """What the vehicle holds, back in the local plane: (climb-out prefix, waypoints, loiter)."""
    prefix: list[tuple[float, float]] = []
    wps: list[FlownWaypoint] = []
    loiter: FlownLoiter | None = None
    items = package.items[1:] if profile.has_home_item else package.items
    for it in items:
        x, y = _local(result, it)
        if it.command == MAV_CMD_NAV_TAKEOFF:
            s = result.problem.start
            prefix = [(s.x_m, s.y_m), (x, y)]
        elif it.command == MAV_CMD_NAV_WAYPOINT:
            acc = 0.0 if profile.name == "px4" else float(it.param2)
            wps.append(FlownWaypoint(x_m=x, y_m=y, acceptance_m=acc))
        elif it.command == MAV_CMD_NAV_LOITER_UNLIM:
            loiter = FlownLoiter(x_m=x, y_m=y, radius_m=abs(it.param3), planned_radius_m=planned_loiter_radius_m,
                                 ccw=it.param3 < 0)
    return prefix, wps, loiter


# --------------------------------------------------------------------------------------------
# verification and repair
# --------------------------------------------------------------------------------------------


def _judge(legs: LegReport, flight: FlightReport, *, margin_m: float, scale_m: float, goal_tol_m: float,
           heading_tol_deg: float, goal_ok_required: bool = True) -> AsFlownReport:
    problems: list[str] = []
    if not legs.min_clearance_m > margin_m:
        where = "the final loiter circle" if legs.loiter_min_clearance_m <= legs.min_clearance_m else (
            f"leg {legs.min_clearance_leg}")
        problems.append(
            f"straight legs: {where} comes {_fmt(legs.min_clearance_m, scale_m)} from zone "
            f"'{legs.min_clearance_zone}', not more than the margin {_fmt(margin_m, scale_m)}"
        )
    if not flight.min_clearance_m > margin_m:
        x, y = flight.min_clearance_xy_m
        problems.append(
            f"simulated flight: passes {_fmt(flight.min_clearance_m, scale_m)} from zone "
            f"'{flight.min_clearance_zone}' at local ({x:.1f}, {y:.1f}) m, not more than the margin "
            f"{_fmt(margin_m, scale_m)}"
        )
    if not flight.reached_goal:
        problems.append(f"simulated flight: did not reach the last waypoint within {flight.duration_s:.0f} s")
    elif goal_ok_required:
        if not flight.goal_miss_m <= goal_tol_m:
            problems.append(
                f"simulated flight: passes the goal {_fmt(flight.goal_miss_m, scale_m)} away "
                f"(allowed {_fmt(goal_tol_m, scale_m)})"
            )
        if not flight.goal_heading_error_deg <= heading_tol_deg:
            problems.append(
                f"simulated flight: heading at the goal is {flight.goal_heading_error_deg:.1f} deg off "
                f"(allowed {heading_tol_deg:g} deg)"
            )
    return AsFlownReport(legs=legs, flight=flight, margin_m=margin_m, ok=not problems, problems=tuple(problems))


def _repair(
    wps: list[MissionWaypoint],
    flown: Sequence[FlownWaypoint],
    flight: FlightReport,
    legs_clearance: Sequence[tuple[int, int, float]],
    zones: Sequence[CircleZone],
    target_m: float,
    polygons: Sequence[PolygonZone] = (),
) -> np.ndarray | None:
    """Moves (n, 2) of the waypoints away from zones the flight or a leg came too close to.

    ``legs_clearance`` lists (leg end index, zone index, deficit) of straight-leg violations.
    Waypoints with role ``start``/``goal`` stay; ``flown[i]`` corresponds to ``wps[i]``.
    """
    n = len(wps)
    n_obs = len(zones) + len(polygons)
    if not n_obs or n != len(flown):
        return None
    zx = np.array([z.x_m for z in zones])
    zy = np.array([z.y_m for z in zones])
    pverts = [_poly.counter_clockwise(p.array) for p in polygons]
    tr = flight.track_xy_m
    act = flight.active_index
    g_end = flight.goal_index if flight.reached_goal else tr.shape[0]
    clr = point_clearances_m(tr[:g_end, 0], tr[:g_end, 1], zones, polygons)
    deficit = target_m - clr  # > 0 where too close
    need = np.zeros((n + 1, n_obs))
    ks, js = np.nonzero(deficit > 0)
    if ks.size:
        np.maximum.at(need, (np.minimum(act[:g_end][ks], n), js), deficit[ks, js])
    for i, j, d in legs_clearance:
        need[i, j] = max(need[i, j], d)
    push = np.zeros((n, 2))
    movable = [w.role not in ("start", "goal") for w in wps]
    for i, j in zip(*np.nonzero(need[:n]), strict=True):
        d = float(need[i, j]) * REPAIR_GAIN
        for w in (i - 1, i, i + 1) if i + 1 < n and not movable[i] else (i - 1, i):
            if 0 <= w < n and movable[w]:
                if j < len(zones):
                    dx, dy = flown[w].x_m - zx[j], flown[w].y_m - zy[j]
                else:  # away from the polygon's nearest boundary point
                    px, py = np.array([flown[w].x_m]), np.array([flown[w].y_m])
                    _, q = _poly.point_boundary_distance(pverts[j - len(zones)], px, py)
                    sgn = -1.0 if bool(_poly.points_inside(pverts[j - len(zones)], px, py)[0]) else 1.0
                    dx, dy = sgn * (flown[w].x_m - q[0, 0]), sgn * (flown[w].y_m - q[0, 1])
                dist = math.hypot(dx, dy)
                if dist == 0:
                    continue
                u = np.array([dx / dist, dy / dist])
                have = float(push[w] @ u)
                if have < d:
                    push[w] += u * (d - have)
    if not push.any():
        return None
    return push


def _leg_deficits(flown: Sequence[FlownWaypoint], prefix_len: int, legs: LegReport, zones: Sequence[CircleZone],
                  target_m: float, polygons: Sequence[PolygonZone] = ()) -> list[tuple[int, int, float]]:
    """(waypoint index, zone index, deficit) for legs closer than the target (flat-map bound included).

    Polygons are numbered after the circles."""
    out: list[tuple[int, int, float]] = []
    dev = legs.max_flat_map_deviation_m
    pverts = [_poly.counter_clockwise(p.array) for p in polygons]
    for i in range(1, len(flown)):
        a, b = flown[i - 1], flown[i]
        for jp, v in enumerate(pverts):
            d = leg_polygon_clearance(a.x_m, a.y_m, b.x_m, b.y_m, v) - dev
            if d < target_m:
                out.append((i, len(zones) + jp, float(target_m - d)))
    if not zones:
        return out
    zx = np.array([z.x_m for z in zones])
    zy = np.array([z.y_m for z in zones])
    zr = np.array([z.radius_m for z in zones])
    dev = legs.max_flat_map_deviation_m
    for i in range(1, len(flown)):
        a, b = flown[i - 1], flown[i]
        ux, uy = b.x_m - a.x_m, b.y_m - a.y_m
        ll = ux * ux + uy * uy
        t = np.clip(((zx - a.x_m) * ux + (zy - a.y_m) * uy) / ll, 0.0, 1.0) if ll > 0 else np.zeros_like(zx)
        d = np.hypot(zx - (a.x_m + t * ux), zy - (a.y_m + t * uy)) - zr - dev
        for j in np.nonzero(d < target_m)[0]:
            out.append((i, int(j), float(target_m - d[j])))
    return out


# --------------------------------------------------------------------------------------------
# building
# --------------------------------------------------------------------------------------------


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


def build_mission(result: PlanResult, autopilot: str = "ardupilot", options: ExportOptions | None = None
                  ) -> BuiltMission:
    """Resample, encode for ``autopilot`` and verify as flown (see the module docstring).

    Raises
    ------
    ExportError
        When the plan is not solved, an option does not fit the aircraft, or the mission does not fit
        the vehicle's storage.
    VerificationError
        When the mission is not safe as flown after the allowed repairs.
    """
    if result.trajectory is None or not result.solved:
        raise ExportError(f"{result.mission.name}: nothing to export: the plan is {result.status.value}")
    opts = options if options is not None else export_options_of(result.mission)
    profile = get_profile(autopilot)
    m = result.mission
    traj = result.trajectory
    r_min = m.aircraft.min_turn_radius_m
    margin = m.safety_margin_m
    zones = zones_of(result)
    polys = polygons_of(result)
    veh = opts.vehicle
    model = profile.tracking_model(
        min_turn_radius_m=r_min, cruise_speed_m_s=m.aircraft.cruise_speed_m_s, l1_distance_m=veh.l1_distance_m,
        wp_radius_m=veh.wp_radius_m, acceptance_radius_m=veh.acceptance_radius_m,
        bank_limit_deg=veh.bank_limit_deg, roll_time_constant_s=veh.roll_time_constant_s,
    )
    if model.turn_radius_m > r_min * (1 + 1e-9):
        raise ExportError(
            f"{m.source}: export.vehicle.bank_limit_deg ({model.bank_limit_deg:g} deg) gives a turn radius of "
            f"{model.turn_radius_m:.1f} m at {m.aircraft.cruise_speed_m_s:g} m/s, more than "
            f"aircraft.min_turn_radius_m ({r_min:g} m): the aircraft could not fly the plan"
        )
    tol = opts.tolerance_m(r_min, margin)
    flat = opts.flat_tolerance_m(tol)
    fixed_acc: float | None = None
    if opts.acceptance_radius_m is not None:
        fixed_acc = (float(profile.ardupilot_acceptance(opts.acceptance_radius_m)) if profile.name == "ardupilot"
                     else opts.acceptance_radius_m)

    def vehicle_switch(turn_rad: float) -> float:
        return model.switch_distance_m(turn_rad, fixed_acc or 0.0)

    settings = ResampleSettings(
        tolerance_m=tol, flat_map_tolerance_m=flat, slack_fraction=opts.slack_fraction,
        vehicle_turn_radius_m=model.turn_radius_m, switch_model=vehicle_switch,
        hint_limit_m=profile.hint_limit_m if fixed_acc is None else 0.0,
        min_leg_m=model.acceptance_radius_m if profile.name == "px4" else 0.0, flat_map=profile.flat_map,
    )
    rs = resample(traj, result.frame, zones=zones, margin_m=margin, settings=settings, polygons=polys)
    warnings = list(rs.warnings)
    loiter, lw = _choose_loiter(result, profile, opts, zones)
    warnings += lw

    wps = list(rs.waypoints)
    takeoff_end: tuple[float, float] | None = None
    start = result.problem.start
    sim_start = (start.x_m, start.y_m, start.yaw_rad)
    if opts.takeoff:
        climb = m.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
        takeoff_end = (start.x_m + climb * math.cos(start.yaw_rad), start.y_m + climb * math.sin(start.yaw_rad))
        kept = [w for w in wps if w.role != "start" and w.s_m > climb]
        if len(kept) < len(wps) - 1:
            warnings.append(
                f"take-off: the climb-out ({_fmt(climb, r_min)} straight along the start heading) covers "
                f"{len(wps) - 1 - len(kept)} waypoint(s) of the planned path; they are dropped"
            )
        wps = kept
        sim_start = (takeoff_end[0], takeoff_end[1], start.yaw_rad)
    if not wps:
        raise ExportError(f"{m.name}: no waypoint is left after the take-off climb-out")

    if profile.name == "px4" and opts.acceptance_radius_m is not None:
        warnings.append("PX4: export.acceptance_radius_m is not sent (fixed-wing PX4 ignores NAV_WAYPOINT param2 "
                        "and switches at NAV_ACC_RAD / its NPFG distance, which export.vehicle models)")
    if profile.name == "ardupilot" and fixed_acc is None:
        over = sum(1 for w in wps if w.role == "arc" and w.anticipation_m > profile.hint_limit_m)
        if over:
            warnings.append(
                f"ArduPilot: {over} waypoint(s) need more turn anticipation than NAV_WAYPOINT param2 can hold "
                f"(255 m); they carry param2 = 0 and the vehicle's WP_RADIUS rule applies (simulated)"
            )
    if profile.name == "ardupilot" and len(m.zones) > ARDUPILOT_FENCE_CIRCLES:
        warnings.append(
            f"ArduPilot: {len(m.zones)} fence circles; the default fence storage holds {ARDUPILOT_FENCE_CIRCLES}"
        )

    goal = result.problem.goal
    goal_tol = opts.goal_tolerance_m if opts.goal_tolerance_m is not None else 0.1 * r_min
    target = margin + REPAIR_TARGET_PER_RADIUS * r_min
    max_shift = REPAIR_MAX_TOLERANCES * tol
    total_push = np.zeros((len(wps), 2))
    repairs = 0
    while True:
        pkg = encode_package(result, profile, opts, wps, loiter, takeoff_end)
        if profile.max_items and len(pkg.items) > profile.max_items:
            raise ExportError(
                f"{m.name}: {len(pkg.items)} mission items do not fit {profile.name} ({profile.max_items} "
                f"items{' incl. home' if profile.has_home_item else ''}); raise export.cross_track_tolerance_m "
                f"(now {tol:g} m)"
            )
        prefix, flown, flown_loiter = decode_package(result, profile, pkg, loiter.planned_radius_m)
        legs = check_legs(flown, frame=result.frame, zones=zones, flat_map=profile.flat_map, loiter=flown_loiter,
                          prefix_xy_m=prefix, polygons=polys)
        flight = simulate(flown, start_xy_yaw=sim_start, model=model, loiter=flown_loiter, zones=zones,
                          trajectory=traj, goal_xy_yaw=(goal.x_m, goal.y_m, goal.yaw_rad), polygons=polys)
        report = _judge(legs, flight, margin_m=margin, scale_m=r_min, goal_tol_m=goal_tol,
                        heading_tol_deg=opts.goal_heading_tolerance_deg)
        if report.ok or repairs >= opts.max_repairs:
            break
        push = _repair(wps, flown, flight, _leg_deficits(flown, len(prefix), legs, zones, target, polys), zones,
                       target, polys)
        if push is None:
            break
        new_total = total_push + push
        if float(np.hypot(new_total[:, 0], new_total[:, 1]).max()) > max_shift:
            break
        total_push = new_total
        repairs += 1
        moved: list[MissionWaypoint] = []
        for w, d in zip(wps, push, strict=True):
            if d[0] == 0.0 and d[1] == 0.0:
                moved.append(w)
                continue
            nx, ny = w.x_m + float(d[0]), w.y_m + float(d[1])
            lat, lon = _geo(result, nx, ny)
            moved.append(replace(w, x_m=nx, y_m=ny, lat_deg=lat, lon_deg=lon))
        wps = moved
    shift = float(np.hypot(total_push[:, 0], total_push[:, 1]).max()) if len(wps) else 0.0
    if repairs:
        warnings.append(
            f"as flown: {repairs} repair round(s) moved waypoints up to {_fmt(shift, r_min)} away from zones the "
            f"simulated flight came too close to"
        )
    if not report.ok:
        raise VerificationError(
            f"{m.name}: the {profile.name} mission is not safe as flown: " + "; ".join(report.problems)
            + f" (after {repairs} repair round(s)); plan with more clearance or change export options"
        )
    return BuiltMission(
        profile=profile, package=replace(pkg, warnings=tuple(warnings)), resampling=rs, waypoints=tuple(wps),
        loiter=loiter, takeoff_end_xy_m=takeoff_end, model=model, report=report, tolerance_m=tol,
        flat_map_tolerance_m=flat, repairs=repairs, max_repair_shift_m=shift, warnings=tuple(warnings),
    )
