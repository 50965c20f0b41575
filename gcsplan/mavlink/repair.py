"""The as-flown loop: encode, decode, check as flown, and move waypoints away from zones until safe.

:func:`fly_and_repair` encodes the waypoints (:class:`~gcsplan.mavlink.encode.MissionEncoder`), decodes what the
vehicle will hold, checks the straight legs and the simulated flight (:mod:`gcsplan.mavlink.asflown`)
and judges them (:func:`judge`). When the flight or a leg dips towards a zone (the planner leaves
next to no slack where it passes a zone closest), the waypoints flown at that moment are moved away
from the zone by the deficit (:func:`repair_push`) and everything is checked again, a bounded number
of times, each waypoint moving at most :data:`REPAIR_MAX_TOLERANCES` cross-track tolerances in all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.errors import ExportError
from gcsplan.mavlink.asflown import FlightReport, LegReport, check_flight, check_legs
from gcsplan.mavlink.encode import MissionEncoder, geodetic
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mavlink.legs import (
    leg_polygon_clearance,
    point_clearances_m,
    polygon_vertices,
    segment_distance,
    zone_arrays,
)
from gcsplan.mavlink.resample import MissionWaypoint
from gcsplan.mavlink.vehicle import FlownWaypoint, TrackingModel
from gcsplan.result import PlanResult
from gcsplan.units import FloatArray, format_length_m
from gcsplan.zones import CircleZone, PolygonZone

#: a repair aims this far (times R_min) beyond the margin; passing requires only "> margin"
REPAIR_TARGET_PER_RADIUS = 2e-4
#: a repair overshoots the measured deficit by this factor
REPAIR_GAIN = 1.25
#: the largest total move of one waypoint by repairs, in cross-track tolerances
REPAIR_MAX_TOLERANCES = 3.0


@dataclass(frozen=True, slots=True, kw_only=True)
class AsFlownReport:
    """Both as-flown checks and the verdict (``ok`` only when ``problems`` is empty)."""

    legs: LegReport
    flight: FlightReport
    margin_m: float
    ok: bool
    problems: tuple[str, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class RepairOutcome:
    """What :func:`fly_and_repair` ended with: the last package, its waypoints and their report."""

    package: MissionPackage
    waypoints: tuple[MissionWaypoint, ...]
    report: AsFlownReport
    repairs: int
    max_shift_m: float


def judge(legs: LegReport, flight: FlightReport, *, margin_m: float, scale_m: float, goal_tol_m: float,
          heading_tol_deg: float, goal_ok_required: bool = True) -> AsFlownReport:
    """The verdict on both checks: every problem as one sentence (lengths shown at ``scale_m``)."""
    problems: list[str] = []
    if not legs.min_clearance_m > margin_m:
        where = "the final loiter circle" if legs.loiter_min_clearance_m <= legs.min_clearance_m else (
            f"leg {legs.min_clearance_leg}")
        problems.append(
            f"straight legs: {where} comes {format_length_m(legs.min_clearance_m, scale_m)} from zone "
            f"'{legs.min_clearance_zone}', not more than the margin {format_length_m(margin_m, scale_m)}"
        )
    if not flight.min_clearance_m > margin_m:
        x, y = flight.min_clearance_xy_m
        problems.append(
            f"simulated flight: passes {format_length_m(flight.min_clearance_m, scale_m)} from zone "
            f"'{flight.min_clearance_zone}' at local ({x:.1f}, {y:.1f}) m, not more than the margin "
            f"{format_length_m(margin_m, scale_m)}"
        )
    if not flight.reached_goal:
        problems.append(f"simulated flight: did not reach the last waypoint within {flight.duration_s:.0f} s")
    elif goal_ok_required:
        if not flight.goal_miss_m <= goal_tol_m:
            problems.append(
                f"simulated flight: passes the goal {format_length_m(flight.goal_miss_m, scale_m)} away "
                f"(allowed {format_length_m(goal_tol_m, scale_m)})"
            )
        if not flight.goal_heading_error_deg <= heading_tol_deg:
            problems.append(
                f"simulated flight: heading at the goal is {flight.goal_heading_error_deg:.1f} deg off "
                f"(allowed {heading_tol_deg:g} deg)"
            )
    return AsFlownReport(legs=legs, flight=flight, margin_m=margin_m, ok=not problems, problems=tuple(problems))


def _away_from(flown: FlownWaypoint, j: int, zx: FloatArray, zy: FloatArray, pverts: Sequence[FloatArray]
               ) -> tuple[float, float]:
    """Direction (not normalised) from obstacle ``j`` (circles first, then polygons) to a waypoint."""
    if j < zx.shape[0]:
        return flown.x_m - zx[j], flown.y_m - zy[j]
    # away from the polygon's nearest boundary point
    v = pverts[j - zx.shape[0]]
    px, py = np.array([flown.x_m]), np.array([flown.y_m])
    _, q = _poly.point_boundary_distance(v, px, py)
    sgn = -1.0 if bool(_poly.points_inside(v, px, py)[0]) else 1.0
    return sgn * (flown.x_m - q[0, 0]), sgn * (flown.y_m - q[0, 1])


def repair_push(
    wps: list[MissionWaypoint],
    flown: Sequence[FlownWaypoint],
    flight: FlightReport,
    legs_clearance: Sequence[tuple[int, int, float]],
    zones: Sequence[CircleZone],
    target_m: float,
    polygons: Sequence[PolygonZone] = (),
) -> FloatArray | None:
    """Moves (n, 2) of the waypoints away from zones the flight or a leg came too close to.

    ``legs_clearance`` lists (leg end index, zone index, deficit) of straight-leg violations.
    Waypoints with role ``start``/``goal`` stay; ``flown[i]`` corresponds to ``wps[i]``.
    """
    n = len(wps)
    n_obs = len(zones) + len(polygons)
    if not n_obs or n != len(flown):
        return None
    zx, zy, _ = zone_arrays(zones)
    pverts = polygon_vertices(polygons)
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
                dx, dy = _away_from(flown[w], j, zx, zy, pverts)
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


def leg_deficits(flown: Sequence[FlownWaypoint], legs: LegReport, zones: Sequence[CircleZone], target_m: float,
                 polygons: Sequence[PolygonZone] = ()) -> list[tuple[int, int, float]]:
    """(waypoint index, zone index, deficit) for legs closer than the target (flat-map bound included).

    Polygons are numbered after the circles."""
    out: list[tuple[int, int, float]] = []
    dev = legs.max_flat_map_deviation_m
    pverts = polygon_vertices(polygons)
    for i in range(1, len(flown)):
        a, b = flown[i - 1], flown[i]
        for jp, v in enumerate(pverts):
            d = leg_polygon_clearance(a.x_m, a.y_m, b.x_m, b.y_m, v) - dev
            if d < target_m:
                out.append((i, len(zones) + jp, float(target_m - d)))
    if not zones:
        return out
    zx, zy, zr = zone_arrays(zones)
    for i in range(1, len(flown)):
        a, b = flown[i - 1], flown[i]
        dz = segment_distance(a.x_m, a.y_m, b.x_m, b.y_m, zx, zy) - zr - dev
        for j in np.nonzero(dz < target_m)[0]:
            out.append((i, int(j), float(target_m - dz[j])))
    return out


def _moved(result: PlanResult, wps: Sequence[MissionWaypoint], push: FloatArray) -> list[MissionWaypoint]:
    """The waypoints moved by ``push`` (n, 2), their latitude/longitude recomputed."""
    moved: list[MissionWaypoint] = []
    for w, d in zip(wps, push, strict=True):
        if d[0] == 0.0 and d[1] == 0.0:
            moved.append(w)
            continue
        nx, ny = w.x_m + float(d[0]), w.y_m + float(d[1])
        lat, lon = geodetic(result, nx, ny)
        moved.append(replace(w, x_m=nx, y_m=ny, lat_deg=lat, lon_deg=lon))
    return moved


def fly_and_repair(
    encoder: MissionEncoder,
    waypoints: Sequence[MissionWaypoint],
    *,
    model: TrackingModel,
    zones: Sequence[CircleZone],
    polygons: Sequence[PolygonZone],
    sim_start: tuple[float, float, float],
    tolerance_m: float,
) -> RepairOutcome:
    """Encode, check as flown and repair up to ``options.max_repairs`` times (see the module docstring).

    Raises
    ------
    ExportError
        When the mission does not fit the profile's item storage.
    """
    result, profile, options = encoder.result, encoder.profile, encoder.options
    m = result.mission
    assert result.trajectory is not None
    r_min = m.aircraft.min_turn_radius_m
    margin = m.safety_margin_m
    polys = polygons
    goal = result.problem.goal
    goal_tol = options.goal_tolerance_m if options.goal_tolerance_m is not None else 0.1 * r_min
    target = margin + REPAIR_TARGET_PER_RADIUS * r_min
    max_shift = REPAIR_MAX_TOLERANCES * tolerance_m
    wps = list(waypoints)
    total_push = np.zeros((len(wps), 2))
    repairs = 0
    while True:
        pkg = encoder.encode(wps)
        if profile.max_items and len(pkg.items) > profile.max_items:
            raise ExportError(
                f"{m.name}: {len(pkg.items)} mission items do not fit {profile.name} ({profile.max_items} "
                f"items{' incl. home' if profile.has_home_item else ''}); raise export.cross_track_tolerance_m "
                f"(now {tolerance_m:g} m)"
            )
        prefix, flown, flown_loiter = encoder.decode(pkg)
        legs = check_legs(flown, frame=result.frame, zones=zones, flat_map=profile.flat_map, loiter=flown_loiter,
                          prefix_xy_m=prefix, polygons=polys)
        flight = check_flight(flown, start_xy_yaw=sim_start, model=model, loiter=flown_loiter, zones=zones,
                              trajectory=result.trajectory, goal_xy_yaw=(goal.x_m, goal.y_m, goal.yaw_rad),
                              polygons=polys)
        report = judge(legs, flight, margin_m=margin, scale_m=r_min, goal_tol_m=goal_tol,
                       heading_tol_deg=options.goal_heading_tolerance_deg)
        if report.ok or repairs >= options.max_repairs:
            break
        push = repair_push(wps, flown, flight, leg_deficits(flown, legs, zones, target, polys), zones, target, polys)
        if push is None:
            break
        new_total = total_push + push
        if float(np.hypot(new_total[:, 0], new_total[:, 1]).max()) > max_shift:
            break
        total_push = new_total
        repairs += 1
        wps = _moved(result, wps, push)
    shift = float(np.hypot(total_push[:, 0], total_push[:, 1]).max()) if len(wps) else 0.0
    return RepairOutcome(package=pkg, waypoints=tuple(wps), report=report, repairs=repairs, max_shift_m=shift)
