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
3. **Landing** (:func:`check_landing_flight`, a mission with ``landing:``): the flight goes on past the
   final-approach fix through the landing sequence as the vehicle stores it (:class:`LandingItems`): the
   NAV_WAYPOINT at the FAF, or NAV_LOITER_TO_ALT's spiral left on the heading to the next waypoint once the
   descent is done, the settling segment's end and NAV_LAND, to the touchdown. The whole track is judged (the
   approach and the spiral keep the margin as flown too) and the alignment on the runway's centre line at the
   FAF, the glide start and the touchdown is measured (:class:`LandingFlightReport`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from gcsplan import polygon_geometry as _poly
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, SimulatedFlight, TrackingModel, simulate
from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import Segment, propagate_array
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, format_length_m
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



# --------------------------------------------------------------------------------------------
# Landing: the approach as flown
# --------------------------------------------------------------------------------------------

#: ArduPlane leaves NAV_LOITER_TO_ALT (heading required) once its ground course is within 10 deg of the bearing
#: to the next waypoint (``verify_loiter_heading``: 1000 cd), after the altitude was reached
LOITER_EXIT_HEADING_DEG = 10.0
#: NAV_LAND is flown as the leg from the waypoint before it to a point this far (times R_min) past the touchdown:
#: ArduPlane keeps its L1 target 200 m ahead on that line (``AP_Landing_Slope``), never switching
LAND_EXTENSION_PER_RADIUS = 3.0
#: aligned at the glide start: within this cross-track (times R_min; 7.5 m at 150 m) and heading error
ALIGNED_CROSS_TRACK_PER_RADIUS = 0.05
ALIGNED_HEADING_DEG = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingItems:
    """The landing sequence as the vehicle stores it, in the local plane (after DO_LAND_START).

    ``spiral`` is NAV_LOITER_TO_ALT's circle (None: a NAV_WAYPOINT at the FAF with ``faf_acceptance_m``);
    ``spiral_descent_m`` the horizontal distance the descent to its altitude takes (from where the item
    becomes active, at the planned gradient); ``runway_yaw_rad`` the landing direction (ENU).
    """

    faf_xy_m: tuple[float, float]
    faf_acceptance_m: float
    spiral: FlownLoiter | None
    spiral_descent_m: float
    settle_xy_m: tuple[float, float]
    settle_acceptance_m: float
    touchdown_xy_m: tuple[float, float]
    runway_yaw_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingAlignment:
    """Where the simulated aircraft is against the runway's centre line at one point of the approach.

    ``cross_track_m`` + right of the landing direction; ``heading_error_deg`` the ground course minus the
    runway heading, + clockwise (right).
    """

    at: str
    cross_track_m: float
    heading_error_deg: float
    time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingFlightReport:
    """The approach as flown (:func:`check_landing_flight`): the alignment and the clearance from DO_LAND_START."""

    alignment: tuple[LandingAlignment, ...]
    touched_down: bool
    aligned: bool
    min_clearance_m: float
    min_clearance_zone: str
    spiral_turns: float
    #: track steps: DO_LAND_START's sequence starts (the route's last waypoint passed), the FAF left, the glide
    #: start passed, the touchdown (-1: not reached)
    start_index: int
    faf_index: int
    glide_index: int
    touchdown_index: int

    def at(self, name: str) -> LandingAlignment | None:
        """The alignment at ``name`` (``FAF`` or ``spiral exit``, ``glide start``, ``touchdown``), None when not
        reached."""
        return next((a for a in self.alignment if a.at == name), None)

    def as_json(self) -> dict[str, object]:
        """The approach as flown for ``trajectory.json``'s ``landing`` block and the report."""
        return {
            "touched_down": self.touched_down, "aligned": self.aligned,
            "min_clearance_m": self.min_clearance_m if math.isfinite(self.min_clearance_m) else None,
            "min_clearance_zone": self.min_clearance_zone,
            "spiral_turns": self.spiral_turns,
            "alignment": [{"at": a.at, "cross_track_m": a.cross_track_m, "heading_error_deg": a.heading_error_deg}
                          for a in self.alignment],
        }

    def summary(self, scale_m: float) -> str:
        """One line for the export's notes: the alignment at each point and the approach's clearance."""
        parts = [f"{a.at} {format_length_m(a.cross_track_m, scale_m)} across / {a.heading_error_deg:+.1f} deg"
                 for a in self.alignment]
        spiral = f", spiral {self.spiral_turns:.2f} turns" if self.spiral_turns > 0 else ""
        clr = (f"; min clearance from DO_LAND_START {format_length_m(self.min_clearance_m, scale_m)} "
               f"({self.min_clearance_zone})" if self.min_clearance_zone else "")
        return (f"landing as flown (simulated, + right of the runway heading): {', '.join(parts)}{spiral}{clr}"
                + ("" if self.touched_down else "; the simulated flight did not reach the touchdown"))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def simulate_landing(waypoints: Sequence[FlownWaypoint], *, start_xy_yaw: tuple[float, float, float],
                     model: TrackingModel, items: LandingItems, path_length_m: float, min_turn_radius_m: float,
                     max_time_factor: float = 1.6, prev_xy_m: tuple[float, float] | None = None,
                     start_roll_deg: float = 0.0) -> tuple[SimulatedFlight, int]:
    """Fly the route ``waypoints`` (the FAF not among them) and the landing sequence ``items`` to the touchdown.

    Returns the flight (cut at the touchdown's line across the runway, or where the simulation ended) and the
    step at which the FAF was left (-1: never). The active index counts the route's waypoints, then the FAF
    item, the glide start and NAV_LAND. NAV_LOITER_TO_ALT is flown as the closing loiter until the descent is done
    (``items.spiral_descent_m`` flown since it became active, and at least a little of the circle), then left at
    the first step whose ground course is within :data:`LOITER_EXIT_HEADING_DEG` of the bearing to the glide start;
    the leg after it starts there (param4 = 1: cross-track from the exit point). ``prev_xy_m`` and
    ``start_roll_deg`` pick a flight up mid-mission (:func:`gcsplan.flight.model.simulate`).
    """
    n = len(waypoints)
    yaw = items.runway_yaw_rad
    ux, uy = math.cos(yaw), math.sin(yaw)
    tdx, tdy = items.touchdown_xy_m
    ext = LAND_EXTENSION_PER_RADIUS * min_turn_radius_m
    far = FlownWaypoint(x_m=tdx + ext * ux, y_m=tdy + ext * uy)
    tail = [FlownWaypoint(x_m=items.settle_xy_m[0], y_m=items.settle_xy_m[1], acceptance_m=items.settle_acceptance_m),
            far]
    approach = math.dist(items.faf_xy_m, items.touchdown_xy_m) + ext
    faf_k = -1
    if items.spiral is None:
        wps = [*waypoints, FlownWaypoint(x_m=items.faf_xy_m[0], y_m=items.faf_xy_m[1],
                                         acceptance_m=items.faf_acceptance_m), *tail]
        fl = simulate(wps, start_xy_yaw=start_xy_yaw, model=model, loiter=None,
                      path_length_m=path_length_m + approach, max_time_factor=max_time_factor,
                      goal_waypoint=len(wps) - 1, prev_xy_m=prev_xy_m, start_roll_deg=start_roll_deg)
        track, act, yaws, roll = fl.track_xy_m, fl.active_index, fl.yaw_rad, fl.roll_deg
        passed = np.nonzero(act > n)[0]
        faf_k = int(passed[0]) if passed.size else -1
    else:
        lo = items.spiral
        r_flown = lo.radius_m * model.eas2tas_sq
        turns = items.spiral_descent_m / (2.0 * math.pi * r_flown) + 2.0
        fl = simulate(waypoints, start_xy_yaw=start_xy_yaw, model=model, loiter=lo, path_length_m=path_length_m,
                      loiter_turns=turns, max_time_factor=max_time_factor, prev_xy_m=prev_xy_m,
                      start_roll_deg=start_roll_deg)
        track, act, yaws, roll = fl.track_xy_m, fl.active_index, fl.yaw_rad, fl.roll_deg
        on = np.nonzero(act >= n)[0]
        if on.size:
            k0 = int(on[0])
            step = np.hypot(*np.diff(track[k0:], axis=0).T)
            flown = np.concatenate([[0.0], np.cumsum(step)])
            ang = np.unwrap(np.arctan2(track[k0:, 1] - lo.y_m, track[k0:, 0] - lo.x_m))
            sx, sy = items.settle_xy_m
            brg = np.arctan2(sy - track[k0:, 1], sx - track[k0:, 0])
            err = np.abs((brg - yaws[k0:] + math.pi) % (2.0 * math.pi) - math.pi)
            # ArduPlane: labs(loiter.sum_cd) > 1 (some of the circle swept) and the altitude reached, then heading
            ok = (flown >= items.spiral_descent_m) & (np.abs(ang - ang[0]) > 1e-3) & (
                err <= math.radians(LOITER_EXIT_HEADING_DEG))
            hit = np.nonzero(ok)[0]
            if hit.size:
                faf_k = k0 + int(hit[0])
        if faf_k >= 0:
            x, y = float(track[faf_k, 0]), float(track[faf_k, 1])
            fl2 = simulate(tail, start_xy_yaw=(x, y, float(yaws[faf_k])), model=model, loiter=None,
                           path_length_m=approach, max_time_factor=max_time_factor, goal_waypoint=len(tail) - 1,
                           prev_xy_m=(x, y), start_roll_deg=float(roll[faf_k]))
            track = np.concatenate([track[:faf_k + 1], fl2.track_xy_m])
            act = np.concatenate([act[:faf_k + 1], fl2.active_index + n + 1])
            yaws = np.concatenate([yaws[:faf_k + 1], fl2.yaw_rad])
            roll = np.concatenate([roll[:faf_k + 1], fl2.roll_deg])
    # the touchdown: the first step past the line across the runway there, once NAV_LAND is active
    along = (track[:, 0] - tdx) * ux + (track[:, 1] - tdy) * uy
    past = np.nonzero((act >= n + 2) & (along >= 0.0))[0]
    end = int(past[0]) + 1 if past.size else track.shape[0]
    out = SimulatedFlight(track_xy_m=track[:end], active_index=act[:end].copy(),
                          goal_index=int(past[0]) if past.size else -1, time_step_s=fl.time_step_s,
                          yaw_rad=yaws[:end], roll_deg=roll[:end])
    return out, faf_k


def _alignment(name: str, k: int, flight: SimulatedFlight, items: LandingItems) -> LandingAlignment:
    yaw = items.runway_yaw_rad
    x, y = flight.track_xy_m[k]
    tdx, tdy = items.touchdown_xy_m
    cross = (x - tdx) * math.sin(yaw) - (y - tdy) * math.cos(yaw)
    herr = -math.degrees(_wrap(float(flight.yaw_rad[k]) - yaw))
    return LandingAlignment(at=name, cross_track_m=float(cross), heading_error_deg=herr,
                            time_s=float(k + 1) * flight.time_step_s)


def check_landing_flight(
    waypoints: Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    model: TrackingModel,
    items: LandingItems,
    zones: Sequence[CircleZone],
    trajectory: Trajectory,
    goal_xy_yaw: tuple[float, float, float],
    min_turn_radius_m: float,
    max_time_factor: float = 1.6,
    polygons: Sequence[PolygonZone] = (),
) -> FlightReport:
    """:func:`check_flight` of a landing mission: the route ``waypoints`` (without the FAF), then the landing
    sequence ``items`` to the touchdown (:func:`simulate_landing`).

    The report's mission part ends at the FAF's NAV_WAYPOINT (a spiral: where DO_LAND_START's sequence starts; the
    cross-track from the planned path is measured on it); ``loiter_min_clearance_m`` is the approach's, from
    DO_LAND_START to the touchdown; the goal pass is the closest approach to the FAF before the glide start;
    ``reached_goal`` means touched down. ``landing`` holds the alignment (:class:`LandingFlightReport`).
    """
    n = len(waypoints)
    flight, faf_k = simulate_landing(waypoints, start_xy_yaw=start_xy_yaw, model=model, items=items,
                                     path_length_m=trajectory.length_m, min_turn_radius_m=min_turn_radius_m,
                                     max_time_factor=max_time_factor)
    act = flight.active_index
    track = flight.track_xy_m
    started = np.nonzero(act >= n)[0]
    k_start = int(started[0]) if started.size else -1
    glide = np.nonzero(act >= n + 2)[0]
    k_glide = int(glide[0]) if glide.size else -1
    k_td = flight.goal_index
    # the mission part: to the FAF's NAV_WAYPOINT passed, or (a spiral) to the route's end
    k_mission = faf_k if items.spiral is None else k_start
    base = _flight_report(track, act, k_mission if k_td >= 0 else -1, flight.time_step_s, zones, trajectory,
                          goal_xy_yaw, None, model.speed_m_s, polygons)
    if k_start < 0:
        k_start = track.shape[0]
    # the FAF pass: the closest approach to it from DO_LAND_START to the glide start
    gx, gy, gyaw = goal_xy_yaw
    k_end = k_glide if k_glide >= 0 else track.shape[0]
    goal_miss, goal_herr = base.goal_miss_m, base.goal_heading_error_deg
    if k_end > k_start:
        dg = np.hypot(track[k_start:k_end, 0] - gx, track[k_start:k_end, 1] - gy)
        kg = k_start + int(np.argmin(dg))
        goal_miss = float(dg[kg - k_start])
        k0, k1 = max(0, kg - 1), min(track.shape[0] - 1, kg + 1)  # as _flight_report measures it
        hdg = math.atan2(track[k1, 1] - track[k0, 1], track[k1, 0] - track[k0, 0])
        goal_herr = abs(math.degrees((hdg - gyaw + math.pi) % (2 * math.pi) - math.pi))
    align = []
    if faf_k >= 0:
        align.append(_alignment("FAF" if items.spiral is None else "spiral exit", faf_k, flight, items))
    if k_glide >= 0:
        align.append(_alignment("glide start", k_glide, flight, items))
    if k_td >= 0:
        align.append(_alignment("touchdown", k_td, flight, items))
    glide_al = next((a for a in align if a.at == "glide start"), None)
    aligned = (glide_al is not None and k_td >= 0
               and abs(glide_al.cross_track_m) <= ALIGNED_CROSS_TRACK_PER_RADIUS * min_turn_radius_m
               and abs(glide_al.heading_error_deg) <= ALIGNED_HEADING_DEG)
    app_clr, app_zone = math.inf, ""
    names = [z.name for z in zones] + [p.name for p in polygons]
    if names and k_start < track.shape[0]:
        clr = point_clearances_m(track[k_start:, 0], track[k_start:, 1], zones, polygons)
        k, j = divmod(int(np.argmin(clr)), len(names))
        app_clr, app_zone = float(clr[k, j]), names[j]
    spiral_turns = 0.0
    if items.spiral is not None and faf_k > k_start:
        part = track[k_start:faf_k + 1]
        ang = np.unwrap(np.arctan2(part[:, 1] - items.spiral.y_m, part[:, 0] - items.spiral.x_m))
        spiral_turns = float(abs(ang[-1] - ang[0]) / (2.0 * math.pi))
    lr = LandingFlightReport(alignment=tuple(align), touched_down=k_td >= 0, aligned=aligned,
                             min_clearance_m=app_clr, min_clearance_zone=app_zone, spiral_turns=spiral_turns,
                             start_index=k_start, faf_index=faf_k, glide_index=k_glide, touchdown_index=k_td)
    return replace(base, goal_miss_m=goal_miss, goal_heading_error_deg=goal_herr, reached_goal=k_td >= 0,
                   loiter_min_clearance_m=app_clr, landing=lr)
