"""Missions that keep the margin as flown, by construction: pre-compensate, encode, decode, fly, judge.

:func:`construct` takes the resampled waypoints of one profile, chooses the closing loiter
(:func:`loiter_candidates`), moves the waypoints until the calibrated simulated flight keeps
``margin + buffer`` (:func:`gcsplan.asflown.precompensate.precompensate`), encodes them as the vehicle will
store them, decodes that and flies it again: the verdict (:func:`judge`). A mission whose flight cannot keep
the clearance raises :class:`AsFlownInfeasibleError` naming the zones and the deficits; the pipeline then
re-plans with more clearance around exactly those zones (:mod:`gcsplan.asflown.replan`).

The buffer beyond the margin is 2 m at R_min 150 m (about 3x the largest error of the model against SITL,
0.69 m) and scales with R_min (:func:`default_buffer_m`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.asflown.check import FlightReport, LegReport, check_flight, check_legs, circle_clearance_m
from gcsplan.asflown.landing_flight import (
    ALIGNED_CROSS_TRACK_PER_RADIUS,
    ALIGNED_HEADING_DEG,
    LandingItems,
    check_landing_flight,
)
from gcsplan.asflown.precompensate import PathSamples, PrecompResult, PrecompSettings, Squeeze, precompensate
from gcsplan.errors import ExportError, VerificationError
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, TrackingModel
from gcsplan.flight.stored import read_stored
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.encode import MissionEncoder, geodetic, local
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mavlink.landing import MAV_CMD_DO_LAND_START, MAV_CMD_NAV_LAND, LandingPlan, landing_package
from gcsplan.mavlink.profiles import FinalLoiter
from gcsplan.mission.landing import RATE_FRACTION
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import Autopilot
from gcsplan.units import FloatArray, format_length_m
from gcsplan.waypoints.legs import segment_distance
from gcsplan.waypoints.resample import MissionWaypoint
from gcsplan.zones import CircleZone, PolygonZone

#: the buffer at the SITL plane's R_min (150 m); scaled with R_min
BUFFER_AT_REFERENCE_M = 2.0
REFERENCE_RADIUS_M = 150.0
#: straight runs (times R_min) before a closing loiter that is not clear tangent at the goal
LOITER_RUNS_PER_RADIUS = (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0)
#: the flown loiter annulus reaches this far (times R_min) beyond R·EAS2TAS² (PD offset measured in SITL)
LOITER_OUTSIDE_PER_RADIUS = 0.06
#: path sampling of the pre-compensation band, times R_min
PATH_STEP_PER_RADIUS = 0.01


#: track-noise standard deviations added to the buffer: the flown minimum of a small-UAV scene lies about 2.5 σ
#: below the simulated one in 5 % of flights (measured with the noise model on PX4 scenes)
NOISE_BUFFER_SD = 2.5


def default_buffer_m(min_turn_radius_m: float, noise_sd_m: float = 0.0) -> float:
    """2 m for the 150 m SITL plane, scaled with R_min for similar aircraft; plus :data:`NOISE_BUFFER_SD` × the
    vehicle's track-noise standard deviation (PX4's SIH airplane: 0.85 m, so 1.33 + 2.13 m at R_min 100 m), which
    keeps the 5th percentile of the flown minimum (:func:`gcsplan.flight.noise.noisy_minimum`) at the margin."""
    return BUFFER_AT_REFERENCE_M * min_turn_radius_m / REFERENCE_RADIUS_M + NOISE_BUFFER_SD * noise_sd_m


class AsFlownInfeasibleError(VerificationError):
    """The simulated flight cannot keep the clearance: ``zones`` maps zone names to deficits (m).

    ``gaps`` are sentences about gaps between two zones narrower than the aircraft needs.
    """

    def __init__(self, message: str, *, zones: dict[str, float], gaps: tuple[str, ...] = (),
                 at_xy_m: tuple[float, float] | None = None) -> None:
        super().__init__(message)
        self.zones = zones
        self.gaps = gaps
        #: where the simulated flight came closest to a zone below the clearance (local metres), if it did
        self.at_xy_m = at_xy_m


@dataclass(frozen=True, slots=True, kw_only=True)
class AsFlownReport:
    """Both as-flown checks and the verdict (``ok`` when ``problems`` is empty; ``notes`` do not refuse)."""

    legs: LegReport
    flight: FlightReport
    margin_m: float
    clearance_m: float
    ok: bool
    problems: tuple[str, ...]
    notes: tuple[str, ...] = ()


def judge(legs: LegReport, flight: FlightReport, *, margin_m: float, clearance_m: float, scale_m: float,
          goal_tol_m: float, heading_tol_deg: float, goal_required: bool) -> AsFlownReport:
    """The verdict: the simulated flight (mission and loiter) keeps ``clearance_m`` and reaches the goal.

    Missing the goal pose refuses only when ``goal_required`` (the mission file sets a goal tolerance), else
    it is a note. The straight legs are reported, not judged: the aircraft does not fly the chords.
    """
    def fmt(v: float) -> str:
        return format_length_m(v, scale_m)

    problems: list[str] = []
    notes: list[str] = []
    ld = flight.landing
    if not flight.min_clearance_m >= clearance_m:
        x, y = flight.min_clearance_xy_m
        where = ""
        if ld is not None and ld.min_clearance_m <= flight.min_clearance_m:
            where = " on the landing approach" if ld.spiral_turns == 0 else " on the landing spiral or approach"
        problems.append(
            f"simulated flight: passes {fmt(flight.min_clearance_m)} from zone '{flight.min_clearance_zone}'{where} "
            f"at local ({x:.1f}, {y:.1f}) m, less than the margin {fmt(margin_m)} + buffer "
            f"{fmt(clearance_m - margin_m)}"
        )
    if ld is not None:
        notes.append(ld.summary(scale_m))
        glide = ld.at("glide start")
        if ld.touched_down and not ld.aligned and glide is not None:
            notes.append(
                f"simulated landing: not aligned on the runway by the glide start ({fmt(abs(glide.cross_track_m))} "
                f"across the centre line, {abs(glide.heading_error_deg):.1f} deg off its heading; expected within "
                f"{fmt(ALIGNED_CROSS_TRACK_PER_RADIUS * scale_m)} and {ALIGNED_HEADING_DEG:g} deg): lengthen "
                f"landing.approach_length_m or let the route arrive at the final-approach fix on the runway heading")
    if not flight.reached_goal:
        problems.append(f"simulated flight: did not reach the last waypoint within {flight.duration_s:.0f} s")
    else:
        goal: list[str] = []
        if not flight.goal_miss_m <= goal_tol_m:
            goal.append(f"simulated flight: passes the goal {fmt(flight.goal_miss_m)} away (allowed {fmt(goal_tol_m)})")
        if not flight.goal_heading_error_deg <= heading_tol_deg:
            goal.append(f"simulated flight: heading at the goal is {flight.goal_heading_error_deg:.1f} deg off "
                        f"(allowed {heading_tol_deg:g} deg)")
        (problems if goal_required else notes).extend(goal)
    return AsFlownReport(legs=legs, flight=flight, margin_m=margin_m, clearance_m=clearance_m, ok=not problems,
                         problems=tuple(problems), notes=tuple(notes))


def loiter_candidates(first: FinalLoiter, encoder: MissionEncoder, *, goal: Pose2, radius_m: float,
                      zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], clearance_m: float,
                      model: TrackingModel, r_min: float) -> list[tuple[FinalLoiter, tuple[float, float] | None]]:
    """Closing loiters whose flown annulus keeps the clearance, preferred first.

    Tangent at the goal in either direction (``first``'s direction first); else after a straight run of
    :data:`LOITER_RUNS_PER_RADIUS` R_min along the goal heading (an entry waypoint there; the run itself must
    keep the clearance). The annulus checked is [R_stored, R_stored·EAS2TAS² + 0.06 R]; the flight decides.
    """
    prof = encoder.profile
    out: list[tuple[FinalLoiter, tuple[float, float] | None]] = []
    zx = np.array([z.x_m for z in zones])
    zy = np.array([z.y_m for z in zones])
    zr = np.array([z.radius_m for z in zones])
    for run in LOITER_RUNS_PER_RADIUS:
        ex, ey = goal.x_m + run * r_min * math.cos(goal.yaw_rad), goal.y_m + run * r_min * math.sin(goal.yaw_rad)
        run_clr = float((segment_distance(goal.x_m, goal.y_m, ex, ey, zx, zy) - zr).min()) if zx.size else math.inf
        if run > 0 and run_clr < clearance_m:
            break
        for ccw in (first.ccw, not first.ccw):
            lo = prof.final_loiter(Pose2(ex, ey, goal.yaw_rad), radius_m=radius_m, ccw=ccw)
            r_lo = min(lo.encoded.radius_m, lo.planned_radius_m)
            r_hi = (max(lo.encoded.radius_m, lo.planned_radius_m) * model.eas2tas_sq
                    + LOITER_OUTSIDE_PER_RADIUS * r_min)
            if zones or polygons:
                clr = circle_clearance_m(lo.x_m, lo.y_m, r_lo, r_hi, zones, polygons)
                if float(clr.min()) < clearance_m:
                    continue
            out.append((lo, None if run == 0 else (ex, ey)))
    if not out:
        out.append((first, None))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Constructed:
    """A constructed mission: what is sent, the waypoints, the loiter, the verdict and how it was reached."""

    package: MissionPackage
    waypoints: tuple[MissionWaypoint, ...]
    loiter: FinalLoiter
    report: AsFlownReport
    rounds: int
    max_shift_m: float
    baseline_min_clearance_m: float
    loiter_entry_xy_m: tuple[float, float] | None
    precomp: PrecompResult = field(repr=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstructInputs:
    """What :func:`construct` works on (everything fixed while waypoints move)."""

    encoder: MissionEncoder
    waypoints: tuple[MissionWaypoint, ...]
    model: TrackingModel
    zones: tuple[CircleZone, ...]
    polygons: tuple[PolygonZone, ...]
    sim_start: tuple[float, float, float]
    clearance_m: float
    max_rounds: int
    goal_tol_m: float
    goal_required: bool
    #: the mission's landing (``landing:``): the verdict flies its landing sequence to the touchdown
    landing: LandingPlan | None = None


def _arrays(zones: Sequence[CircleZone]) -> FloatArray:
    return np.array([(z.x_m, z.y_m, z.radius_m) for z in zones], dtype=np.float64).reshape(-1, 3)


def _encoded(enc: MissionEncoder, wps: Sequence[MissionWaypoint]) -> MissionPackage:
    pkg = enc.encode(wps)
    prof = enc.profile
    if prof.max_items and len(pkg.items) > prof.max_items:
        raise ExportError(
            f"{enc.result.mission.name}: {len(pkg.items)} mission items do not fit {prof.name} ({prof.max_items} "
            f"items{' incl. home' if prof.has_home_item else ''}); raise export.cross_track_tolerance_m"
        )
    return pkg


def _attempt(ci: ConstructInputs, enc: MissionEncoder, wps: list[MissionWaypoint], path: PathSamples,
             goal_wp: int) -> tuple[PrecompResult, list[MissionWaypoint]]:
    result = enc.result
    stored = read_stored(enc, _encoded(enc, wps))
    flown, fl_loiter = stored.waypoints, stored.loiter
    p2 = np.array([w.acceptance_m for w in flown])
    xy = np.array([(w.x_m, w.y_m) for w in flown]).reshape(-1, 2)
    movable = np.array([w.role not in ("start", "goal", "loiter_entry", "camera") for w in wps])
    station = np.array([w.s_m for w in wps])
    g = result.problem.goal
    r_min = result.mission.aircraft.min_turn_radius_m
    pr = precompensate(xy, p2, movable, station, path, _arrays(ci.zones), clearance_m=ci.clearance_m, model=ci.model,
                       loiter=fl_loiter, start_xy_yaw=ci.sim_start, goal_xy_yaw=(g.x_m, g.y_m, g.yaw_rad),
                       min_turn_radius_m=r_min, goal_waypoint=goal_wp,
                       polygons=[_poly.counter_clockwise(p.array) for p in ci.polygons],
                       settings=PrecompSettings(max_rounds=ci.max_rounds,
                                                goal_tolerance_per_radius=ci.goal_tol_m / r_min))
    moved: list[MissionWaypoint] = []
    for w, f, (x, y) in zip(wps, flown, pr.wp_xy, strict=True):
        if x == f.x_m and y == f.y_m:
            moved.append(w)
        else:
            lat, lon = geodetic(result, float(x), float(y))
            moved.append(replace(w, x_m=float(x), y_m=float(y), lat_deg=lat, lon_deg=lon))
    return pr, moved


def _verdict(ci: ConstructInputs, enc: MissionEncoder, wps: Sequence[MissionWaypoint], goal_wp: int
             ) -> tuple[MissionPackage, AsFlownReport]:
    """Encode, decode what the vehicle stores, fly that and judge it."""
    result = enc.result
    m = result.mission
    assert result.trajectory is not None
    pkg = _encoded(enc, wps)
    stored = read_stored(enc, pkg)
    prefix, flown, fl_loiter = stored.prefix, stored.waypoints, stored.loiter
    legs = check_legs(flown, frame=result.frame, zones=ci.zones, flat_map=enc.profile.flat_map, loiter=fl_loiter,
                      prefix_xy_m=prefix, polygons=ci.polygons)
    g = result.problem.goal
    if ci.landing is not None:  # what the vehicle stores: the route, then the landing sequence (no closing loiter)
        route, items = read_landing(enc, landing_package(ci.landing, result, enc.profile, pkg, tuple(wps), enc.loiter),
                                    ci.landing)
        flight = check_landing_flight(route, start_xy_yaw=ci.sim_start, model=ci.model, items=items, zones=ci.zones,
                                      trajectory=result.trajectory, goal_xy_yaw=(g.x_m, g.y_m, g.yaw_rad),
                                      min_turn_radius_m=m.aircraft.min_turn_radius_m, polygons=ci.polygons)
    else:
        flight = check_flight(flown, start_xy_yaw=ci.sim_start, model=ci.model, loiter=fl_loiter, zones=ci.zones,
                              trajectory=result.trajectory, goal_xy_yaw=(g.x_m, g.y_m, g.yaw_rad),
                              polygons=ci.polygons, goal_waypoint=goal_wp)
    rep = judge(legs, flight, margin_m=m.safety_margin_m, clearance_m=ci.clearance_m,
                scale_m=m.aircraft.min_turn_radius_m, goal_tol_m=ci.goal_tol_m,
                heading_tol_deg=enc.options.goal_heading_tolerance_deg, goal_required=ci.goal_required)
    return pkg, rep


def construct(ci: ConstructInputs, candidates: Sequence[tuple[FinalLoiter, tuple[float, float] | None]]) -> Constructed:
    """Pre-compensate for each loiter candidate until one keeps the clearance (module docstring).

    Raises
    ------
    AsFlownInfeasibleError
        When no attempt keeps the clearance as flown.
    ExportError
        When the mission does not fit the profile's item storage.
    """
    result = ci.encoder.result
    traj = result.trajectory
    assert traj is not None
    r_min = result.mission.aircraft.min_turn_radius_m
    path = PathSamples.from_poses(traj.sample(PATH_STEP_PER_RADIUS * r_min))
    goal_wp = len(ci.waypoints) - 1
    g = result.problem.goal
    best: Constructed | None = None
    for loiter, entry in candidates:
        enc = replace(ci.encoder, loiter=loiter)
        wps = list(ci.waypoints)
        if entry is not None:
            lat, lon = geodetic(result, *entry)
            wps.append(MissionWaypoint(x_m=entry[0], y_m=entry[1], lat_deg=lat, lon_deg=lon, role="loiter_entry",
                                       s_m=traj.length_m + math.hypot(entry[0] - g.x_m, entry[1] - g.y_m)))
        pr, moved = _attempt(ci, enc, wps, path, goal_wp)
        pkg, rep = _verdict(ci, enc, moved, goal_wp)
        got = Constructed(package=pkg, waypoints=tuple(moved), loiter=loiter, report=rep, rounds=pr.rounds,
                          max_shift_m=pr.max_shift_m, baseline_min_clearance_m=pr.baseline_min_clearance_m,
                          loiter_entry_xy_m=entry,
                          precomp=pr)
        if best is None or rep.ok:
            best = got
        if rep.ok or not pr.ok:
            break  # done, or the mission part itself fails: another loiter does not help
    assert best is not None
    if best.report.ok:
        return best
    raise _infeasible(ci, best)


def _infeasible(ci: ConstructInputs, c: Constructed) -> AsFlownInfeasibleError:
    """The refusal with the zones involved (deficit + buffer each) and the too-narrow gaps named."""
    result = ci.encoder.result
    m = result.mission
    r_min = m.aircraft.min_turn_radius_m
    names = [z.name for z in ci.zones] + [p.name for p in ci.polygons]
    zones: dict[str, float] = {}
    for _, j, deficit in c.precomp.stuck:
        zones[names[j]] = max(zones.get(names[j], 0.0), deficit)
    fl = c.report.flight
    at_xy_m = None
    if fl.min_clearance_zone and fl.min_clearance_m < ci.clearance_m:
        zones[fl.min_clearance_zone] = max(zones.get(fl.min_clearance_zone, 0.0), ci.clearance_m - fl.min_clearance_m)
        at_xy_m = (float(fl.min_clearance_xy_m[0]), float(fl.min_clearance_xy_m[1]))
    gaps: list[str] = []
    for sq in c.precomp.squeeze:
        if sq.zone_a < 0 or sq.zone_b < 0:
            continue
        for j in (sq.zone_a, sq.zone_b):
            zones[names[j]] = max(zones.get(names[j], 0.0), 0.5 * sq.deficit_m)
        gaps.append(_gap_text(sq, names, ci.clearance_m, r_min))
    what = "; ".join(c.report.problems)
    if gaps:
        what += "; " + "; ".join(gaps)
    return AsFlownInfeasibleError(
        f"{m.name}: the {ci.encoder.profile.name} mission cannot keep the margin as flown: {what}", zones=zones,
        gaps=tuple(gaps), at_xy_m=at_xy_m)


def _gap_text(sq: Squeeze, names: Sequence[str], clearance_m: float, r_min: float) -> str:
    return (f"the gap between {names[sq.zone_a]} and {names[sq.zone_b]} at "
            f"{format_length_m(sq.s_m, r_min)} along the path is {format_length_m(sq.deficit_m, r_min)} narrower "
            f"than the {format_length_m(2 * clearance_m, r_min)} the aircraft needs")


def read_landing(encoder: MissionEncoder, package: MissionPackage, plan: LandingPlan
                 ) -> tuple[tuple[FlownWaypoint, ...], LandingItems]:
    """A landing package (:func:`gcsplan.mavlink.landing.landing_package`) as the vehicle stores it: the route's
    waypoints before DO_LAND_START and the landing sequence after it (:class:`~gcsplan.asflown.check.LandingItems`).

    The spiral's descent is the altitude from the last route waypoint down to NAV_LOITER_TO_ALT's, at the planned
    gradient (:data:`~gcsplan.mission.landing.RATE_FRACTION` of the sink limit at the cruise speed).

    Raises
    ------
    ExportError
        When the package does not hold DO_LAND_START, the FAF item, a NAV_WAYPOINT and NAV_LAND in that order.
    """
    result, profile = encoder.result, encoder.profile
    items = package.items[1:] if profile.has_home_item else package.items
    route: list[FlownWaypoint] = []
    after: list[tuple[int, float, float, float, float]] = []  # command, x, y, z, param2
    last_z = math.nan
    landing = False
    for it in items:
        if it.command == MAV_CMD_DO_LAND_START:
            landing = True
            continue
        if not landing:
            if it.command == MAV_CMD_NAV_WAYPOINT:
                x, y = local(result, it)
                acc = 0.0 if profile.name == Autopilot.PX4 else float(it.param2)
                route.append(FlownWaypoint(x_m=x, y_m=y, acceptance_m=acc))
                last_z = float(it.z)
            continue
        x, y = local(result, it)
        after.append((it.command, x, y, float(it.z), float(it.param2)))
    cmds = [a[0] for a in after]
    if len(after) != 3 or cmds[1:] != [MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND] or cmds[0] not in (
            MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TO_ALT):
        raise ExportError(f"{package.name}: the landing sequence after DO_LAND_START is {cmds}, expected the "
                          f"final-approach fix ({MAV_CMD_NAV_WAYPOINT} or {MAV_CMD_NAV_LOITER_TO_ALT}), "
                          f"{MAV_CMD_NAV_WAYPOINT} and {MAV_CMD_NAV_LAND}")
    (c0, fx, fy, fz, fp2), (_, sx, sy, _, sp2), (_, tx, ty, _, _) = after
    px4 = profile.name == Autopilot.PX4
    spiral: FlownLoiter | None = None
    descent = 0.0
    if c0 == MAV_CMD_NAV_LOITER_TO_ALT:
        spiral = FlownLoiter(x_m=fx, y_m=fy, radius_m=abs(fp2), planned_radius_m=encoder.loiter.planned_radius_m,
                             ccw=fp2 < 0)
        ld = plan.landing
        grad = RATE_FRACTION * ld.max_sink_rate_m_s / result.mission.aircraft.cruise_speed_m_s
        top = last_z if math.isfinite(last_z) else result.mission.altitude_m
        descent = max(0.0, top - fz) / grad
    faf = (plan.faf.x_m, plan.faf.y_m) if spiral is not None else (fx, fy)
    return tuple(route), LandingItems(
        faf_xy_m=faf, faf_acceptance_m=0.0 if px4 or spiral is not None else fp2, spiral=spiral,
        spiral_descent_m=descent, settle_xy_m=(sx, sy), settle_acceptance_m=0.0 if px4 else sp2,
        touchdown_xy_m=(tx, ty), runway_yaw_rad=plan.runway_yaw_rad)
