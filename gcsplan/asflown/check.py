"""As-flown verification: what the vehicle does with the waypoint list, not what was planned.

Independent of the resampler: it takes the waypoints *as encoded* (degE7 integers decoded back to
the local plane), the autopilot's switching rule and a tracking model, and checks two things.

1. **Straight legs** (:func:`check_legs`): every leg between consecutive waypoints, computed the
   way the autopilot computes it, keeps the margin. The exact distance from each zone centre to the
   leg's chord in the local plane is reduced by the largest distance between the autopilot's
   flat-map line and that chord (ArduPilot; PX4 flies in an azimuthal-equidistant projection
   centred at home, which is the local frame, so there is nothing to subtract), and compared with
   true radius + margin. The final loiter circle is checked the same way (exact circle-circle
   distance, for both the planned and the encoded radius).
2. **Closed-loop flight** (:func:`check_flight`): the simulated vehicle (the ArduPlane model calibrated
   against SITL, :mod:`gcsplan.flight.model`, a :class:`~gcsplan.flight.model.TrackingModel` flown by
   :func:`~gcsplan.flight.model.simulate`) flies the list from the start pose, then the final
   loiter. Its minimum clearance, its largest cross-track deviation from the planned trajectory and
   how close it passes the goal pose are reported. The flight is the verdict
   (:func:`gcsplan.asflown.construct.judge`); the straight legs are reported, not judged (the aircraft
   does not fly the chords).
3. **Landing** (:func:`gcsplan.asflown.landing_flight.check_landing_flight`, a mission with ``landing:``): the
   flight goes on past the final-approach fix through the landing sequence to the touchdown, judged the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from gcsplan import polygon_geometry as _poly
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, TrackingModel, simulate
from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import Segment, propagate_array
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray
from gcsplan.waypoints import _kernels as _wk
from gcsplan.waypoints.legs import (
    FlatMap,
    arc_center,
    circle_min_clearance,
    flat_map_leg_deviations_m,
    leg_clearances,
    merge_segments,
    point_arc_distance,
    point_clearances_m,
    polygon_vertices,
    zone_arrays,
)
from gcsplan.zones import CircleZone, PolygonZone

if TYPE_CHECKING:
    from gcsplan.asflown.landing_flight import LandingFlightReport


@dataclass(frozen=True, slots=True, kw_only=True)
class LegReport:
    """Result of :func:`check_legs`."""

    min_clearance_m: float
    min_clearance_zone: str
    min_clearance_leg: int
    loiter_min_clearance_m: float
    max_flat_map_deviation_m: float
    zone_min_clearance_m: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightReport:
    """Result of :func:`simulate`."""

    min_clearance_m: float
    min_clearance_zone: str
    min_clearance_xy_m: tuple[float, float]
    loiter_min_clearance_m: float
    max_cross_track_m: float
    max_cross_track_at_m: float
    goal_miss_m: float
    goal_heading_error_deg: float
    reached_goal: bool
    loiter_radius_error_m: float
    duration_s: float
    time_step_s: float
    steps: int
    track_xy_m: FloatArray = field(repr=False, compare=False)
    active_index: npt.NDArray[np.int64] = field(repr=False, compare=False)
    goal_index: int = 0
    #: a landing mission's approach as flown (:func:`check_landing_flight`); None: a closing loiter
    landing: LandingFlightReport | None = None


# --------------------------------------------------------------------------------------------
# Straight legs
# --------------------------------------------------------------------------------------------


def circle_clearance_m(cx_m: float, cy_m: float, radius_lo_m: float, radius_hi_m: float,
                       zones: Sequence[CircleZone], polygons: Sequence[PolygonZone] = ()) -> FloatArray:
    """Clearance of each zone, then each polygon, to the annulus of radii [lo, hi] around (cx, cy) (exact)."""
    zx, zy, zr = zone_arrays(zones)
    d = np.hypot(zx - cx_m, zy - cy_m)
    gap = np.where(d > radius_hi_m, d - radius_hi_m, np.where(d < radius_lo_m, radius_lo_m - d, 0.0))
    pc = [_poly.annulus_polygon_clearance(cx_m, cy_m, radius_lo_m, radius_hi_m, v)
          for v in polygon_vertices(polygons)]
    return np.concatenate([np.asarray(gap - zr, dtype=np.float64), np.array(pc, dtype=np.float64)])


def check_legs(
    waypoints: Sequence[FlownWaypoint],
    *,
    frame: LocalFrame,
    zones: Sequence[CircleZone],
    flat_map: FlatMap,
    loiter: FlownLoiter | None = None,
    prefix_xy_m: Sequence[tuple[float, float]] = (),
    polygons: Sequence[PolygonZone] = (),
) -> LegReport:
    """Exact clearance of the straight legs (and of the loiter circle) as the autopilot flies them.

    ``prefix_xy_m`` are points flown straight before the first waypoint (a take-off climb-out).
    Polygons (local plane, straight edges) are measured with the exact leg-to-polygon distance,
    reduced by the flat-map deviation like the circles.
    """
    pts = [*prefix_xy_m, *((w.x_m, w.y_m) for w in waypoints)]
    names = [z.name for z in zones] + [p.name for p in polygons]
    zx, zy, zr = zone_arrays(zones)
    pverts = polygon_vertices(polygons)
    n_obs = len(names)
    best = np.full(n_obs, math.inf)
    best_leg = np.zeros(n_obs, dtype=int)
    max_dev = 0.0
    xs, ys = np.array([p[0] for p in pts], dtype=np.float64), np.array([p[1] for p in pts], dtype=np.float64)
    devs = (np.zeros(max(0, len(pts) - 1)) if flat_map == FlatMap.PLANE else
            flat_map_leg_deviations_m(frame, xs[:-1], ys[:-1], xs[1:], ys[1:]))  # every leg's, all at once
    for i in range(1, len(pts)):
        (ax, ay), (bx, by) = pts[i - 1], pts[i]
        dev = float(devs[i - 1])
        # the flat-map curve is sampled; 1 % on top covers the sampling of a smooth bulge
        dev *= 1.01
        max_dev = max(max_dev, dev)
        if not n_obs:
            continue
        clr = leg_clearances(ax, ay, bx, by, zx, zy, zr, pverts) - dev
        better = clr < best
        best[better] = clr[better]
        best_leg[better] = i
    loiter_clr = math.inf
    if loiter is not None and n_obs:
        lo = min(loiter.radius_m, loiter.planned_radius_m)
        hi = max(loiter.radius_m, loiter.planned_radius_m)
        lc = circle_clearance_m(loiter.x_m, loiter.y_m, lo, hi, zones, polygons)
        loiter_clr = float(lc.min())
        best = np.minimum(best, lc)
    if not n_obs:
        return LegReport(min_clearance_m=math.inf, min_clearance_zone="", min_clearance_leg=0,
                         loiter_min_clearance_m=math.inf, max_flat_map_deviation_m=max_dev)
    j = int(np.argmin(best))
    return LegReport(
        min_clearance_m=float(best[j]), min_clearance_zone=names[j], min_clearance_leg=int(best_leg[j]),
        loiter_min_clearance_m=loiter_clr, max_flat_map_deviation_m=max_dev,
        zone_min_clearance_m={n: float(v) for n, v in zip(names, best, strict=True)},
    )


# --------------------------------------------------------------------------------------------
# Closed-loop flight
# --------------------------------------------------------------------------------------------


def check_flight(
    waypoints: Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    model: TrackingModel,
    loiter: FlownLoiter | None,
    zones: Sequence[CircleZone],
    trajectory: Trajectory,
    goal_xy_yaw: tuple[float, float, float],
    loiter_turns: float = 1.0,
    max_time_factor: float = 1.6,
    polygons: Sequence[PolygonZone] = (),
    goal_waypoint: int | None = None,
) -> FlightReport:
    """Fly the waypoint list with :func:`gcsplan.flight.model.simulate` and measure the flight.

    The flight starts at ``start_xy_yaw``, flies the list and then ``loiter_turns`` of the loiter;
    the report gives its clearance to every zone, its cross-track deviation from ``trajectory`` and
    how it passes the goal pose ``goal_xy_yaw``.
    """
    flight = simulate(waypoints, start_xy_yaw=start_xy_yaw, model=model, loiter=loiter,
                      path_length_m=trajectory.length_m, loiter_turns=loiter_turns,
                      max_time_factor=max_time_factor, goal_waypoint=goal_waypoint)
    return _flight_report(flight.track_xy_m, flight.active_index, flight.goal_index, flight.time_step_s, zones,
                          trajectory, goal_xy_yaw, loiter, model.speed_m_s, polygons)


def segment_table(segments: Sequence[Segment]) -> FloatArray:
    """The (S, SEG_COLUMNS) table of :func:`gcsplan.waypoints._kernels.path_distances`: each segment's constants
    as :func:`~gcsplan.waypoints.legs.point_arc_distance` computes them, and a box that contains it (its end
    points and, for an arc, the extreme points of its circle that it sweeps; padded for rounding)."""
    tab = np.zeros((len(segments), _wk.SEG_COLUMNS))
    for i, seg in enumerate(segments):
        x, y, yaw = seg.start
        row = tab[i]
        if seg.is_straight:
            row[_wk.SEG_STRAIGHT] = 1.0
            ux, uy = math.cos(yaw), math.sin(yaw)
            row[_wk.SEG_X], row[_wk.SEG_Y], row[_wk.SEG_UX], row[_wk.SEG_UY] = x, y, ux, uy
            row[_wk.SEG_LEN] = seg.length_m
            xs = [x, x + seg.length_m * ux]
            ys = [y, y + seg.length_m * uy]
            size = seg.length_m
        else:
            k = seg.curvature_1pm
            r = 1.0 / abs(k)
            side = 1.0 if k > 0 else -1.0
            cx, cy = arc_center(seg)
            a0 = math.atan2(y - cy, x - cx)
            sweep = abs(k) * seg.length_m
            a1 = a0 + side * sweep
            row[_wk.SEG_CX], row[_wk.SEG_CY], row[_wk.SEG_R], row[_wk.SEG_SIDE] = cx, cy, r, side
            row[_wk.SEG_A0], row[_wk.SEG_SWEEP] = a0, sweep
            row[_wk.SEG_EX0], row[_wk.SEG_EY0] = cx + r * math.cos(a0), cy + r * math.sin(a0)
            row[_wk.SEG_EX1], row[_wk.SEG_EY1] = cx + r * math.cos(a1), cy + r * math.sin(a1)
            xs = [row[_wk.SEG_EX0], row[_wk.SEG_EX1]]
            ys = [row[_wk.SEG_EY0], row[_wk.SEG_EY1]]
            for q in range(4):  # the circle's extreme points the arc passes (within a rounding allowance)
                if sweep >= 2.0 * math.pi or (side * (0.5 * math.pi * q - a0)) % (2.0 * math.pi) <= sweep + 1e-9:
                    xs.append(cx + r * (1.0, 0.0, -1.0, 0.0)[q])
                    ys.append(cy + r * (0.0, 1.0, 0.0, -1.0)[q])
            size = r
        pad = 1e-6 * (1.0 + size + abs(x) + abs(y))
        row[_wk.SEG_BOX:_wk.SEG_BOX + 4] = (min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad)
    return tab


def distance_to_path(trajectory: Trajectory, px: FloatArray, py: FloatArray) -> FloatArray:
    """Exact distance from points to the planned path (minimum over its merged segments).

    Compiled (:func:`gcsplan.waypoints._kernels.path_distances`): each point against every segment whose box is
    not farther than the nearest found so far, with the operations of
    :func:`~gcsplan.waypoints.legs.point_arc_distance` (:func:`distance_to_path_reference` is the numpy version).
    """
    if px.shape[0] == 0:
        return np.full(0, math.inf)
    tab = segment_table(merge_segments(trajectory.segments))
    out: FloatArray = _wk.path_distances(tab, np.ascontiguousarray(px, dtype=np.float64),
                                         np.ascontiguousarray(py, dtype=np.float64))
    return out


def distance_to_path_reference(trajectory: Trajectory, px: FloatArray, py: FloatArray) -> FloatArray:
    """:func:`distance_to_path` in numpy, one segment at a time (the reference the compiled kernel is tested
    against, and the baseline of ``tools/bench_live.py``).

    Each point is first measured only against the segments whose bounding box, grown by a reach
    ``c``, contains it; that minimum is exact whenever it is <= ``c`` (a nearer segment would have
    been a candidate). Points farther than ``c`` from every candidate are measured against all
    segments.
    """
    segs = merge_segments(trajectory.segments)
    out = np.full(px.shape[0], math.inf)
    if px.shape[0] == 0:
        return out
    r_min = min((1.0 / abs(s.curvature_1pm) for s in segs if not s.is_straight), default=trajectory.length_m)
    reach = max(r_min, trajectory.length_m / 2000.0)
    # the candidates of a box: the points in its x range (a slice of the points sorted by x), then in y
    by_x = np.argsort(px, kind="stable")
    sx = px[by_x]
    for seg in segs:
        n = 17
        pts = trajectory_segment_points(seg, n)
        sweep = abs(seg.curvature_1pm) * seg.length_m
        grow = reach + (0.0 if seg.is_straight else (1.0 - math.cos(min(math.pi, sweep / (n - 1)))) / abs(
            seg.curvature_1pm))
        x0, x1 = float(pts[:, 0].min()) - grow, float(pts[:, 0].max()) + grow
        y0, y1 = float(pts[:, 1].min()) - grow, float(pts[:, 1].max()) + grow
        cand = by_x[int(np.searchsorted(sx, x0, side="left")):int(np.searchsorted(sx, x1, side="right"))]
        cy = py[cand]
        idx = np.sort(cand[(cy >= y0) & (cy <= y1)])
        if idx.size:
            d, _ = point_arc_distance(seg, px[idx], py[idx])
            out[idx] = np.minimum(out[idx], d)
    far = np.nonzero(out > reach)[0]
    if far.size:
        for seg in segs:
            d, _ = point_arc_distance(seg, px[far], py[far])
            out[far] = np.minimum(out[far], d)
    return out


def trajectory_segment_points(seg: Segment, n: int) -> FloatArray:
    """``n`` points evenly spaced along a segment, (n, 2)."""
    s = np.linspace(0.0, seg.length_m, n)
    xy: FloatArray = propagate_array(seg.start, seg.curvature_1pm, s)[:, :2]
    return xy


def _flight_report(track: FloatArray, active: npt.NDArray[np.int64], goal_index: int, dt: float,
                   zones: Sequence[CircleZone], trajectory: Trajectory, goal: tuple[float, float, float],
                   loiter: FlownLoiter | None, v: float, polygons: Sequence[PolygonZone] = ()) -> FlightReport:
    n = track.shape[0]
    reached = goal_index >= 0
    g_end = goal_index if reached else n
    mission_part = track[:g_end] if g_end > 0 else track[:1]
    loiter_part = track[g_end:] if reached else track[:0]
    names = [z.name for z in zones] + [p.name for p in polygons]
    min_clr, zone, at = math.inf, "", (float("nan"), float("nan"))
    loiter_clr = math.inf
    if names and n and not polygons:
        zx, zy, zr = zone_arrays(zones)
        tx, ty = track[:, 0].copy(), track[:, 1].copy()
        min_clr, k, j = circle_min_clearance(tx, ty, zx, zy, zr)
        zone, at = names[j], (float(track[k, 0]), float(track[k, 1]))
        if loiter_part.shape[0]:
            loiter_clr = circle_min_clearance(tx[g_end:], ty[g_end:], zx, zy, zr)[0]
    elif names and n:
        clr = point_clearances_m(track[:, 0], track[:, 1], zones, polygons)
        flat = int(np.argmin(clr))
        k, j = divmod(flat, len(names))
        min_clr, zone, at = float(clr[k, j]), names[j], (float(track[k, 0]), float(track[k, 1]))
        if loiter_part.shape[0]:
            loiter_clr = float(clr[g_end:].min())
    dev = distance_to_path(trajectory, mission_part[:, 0], mission_part[:, 1]) if mission_part.shape[0] else np.zeros(1)
    jmax = int(np.argmax(dev))
    # closest approach to the goal: on the way in and in the first quarter turn of the loiter
    gx, gy, gyaw = goal
    quarter = 0
    if loiter is not None and reached:
        quarter = int(0.5 * math.pi * loiter.radius_m / (v * dt)) + 1
    near = track[: min(n, g_end + quarter)] if n else track
    dg = np.hypot(near[:, 0] - gx, near[:, 1] - gy) if near.shape[0] else np.array([math.inf])
    kg = int(np.argmin(dg))
    if near.shape[0] >= 2:
        k0 = max(0, kg - 1)
        k1 = min(near.shape[0] - 1, kg + 1)
        hdg = math.atan2(near[k1, 1] - near[k0, 1], near[k1, 0] - near[k0, 0])
        herr = abs(math.degrees((hdg - gyaw + math.pi) % (2 * math.pi) - math.pi))
    else:
        herr = 180.0
    lre = 0.0
    if loiter is not None and loiter_part.shape[0] > 10:
        # after the first half turn, the radius the aircraft settles on vs the planned one
        tail = loiter_part[loiter_part.shape[0] // 2:]
        rr = np.hypot(tail[:, 0] - loiter.x_m, tail[:, 1] - loiter.y_m)
        lre = float(np.max(np.abs(rr - loiter.planned_radius_m)))
    return FlightReport(
        min_clearance_m=min_clr, min_clearance_zone=zone, min_clearance_xy_m=at,
        loiter_min_clearance_m=loiter_clr, max_cross_track_m=float(dev[jmax]),
        max_cross_track_at_m=float(jmax) * dt * v, goal_miss_m=float(dg[kg]) if dg.size else math.inf,
        goal_heading_error_deg=herr, reached_goal=reached, loiter_radius_error_m=lre,
        duration_s=n * dt, time_step_s=dt, steps=n, track_xy_m=track, active_index=active,
        goal_index=max(goal_index, 0),
    )
