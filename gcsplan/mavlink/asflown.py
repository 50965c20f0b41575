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
2. **Closed-loop flight** (:func:`simulate`): a fixed-wing aircraft at cruise speed with
   bank-limited turns (turn radius ≥ V²/(g tan φ_max)) and a first-order roll response, steered by
   ArduPlane's L1 law on the current leg (lateral acceleration 4ζ²V²/L1 · sin η, capture angle
   limited to 45°) and the profile's switching rule, flies the list from the start pose, then the
   final loiter (ArduPlane's loiter law). Its minimum clearance, its largest cross-track deviation
   from the planned trajectory and how close it passes the goal pose are reported.

Everything scales with the aircraft: the time step is a fixed fraction of the time to fly
min(turn radius, L1), and the tracking model's lengths are fractions of the turn radius (see
:class:`TrackingModel`), so the 150 m UAV and the paper's 90 km aircraft are simulated alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gcsplan import polygon_geometry as _poly
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.resample import flat_map_leg_deviation_m, leg_polygon_clearance, merge_segments, point_arc_distance
from gcsplan.planner.state_space import Segment, propagate_array
from gcsplan.trajectory import Trajectory
from gcsplan.units import G_M_S2, FloatArray
from gcsplan.zones import CircleZone, PolygonZone

#: simulation steps per length scale min(vehicle turn radius, L1) of flight (results change by
#: < 1e-4 of that scale between 100 and 400 steps)
STEPS_PER_RADIUS = 100.0
#: ArduPlane's capture-angle limit on the cross-track term (45 deg, as sin)
SIN_NU1_MAX = math.sqrt(0.5)


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingModel:
    """How the simulated autopilot follows legs and when it switches to the next one.

    Parameters
    ----------
    rule : str
        ``"ardupilot"``: a waypoint is reached within its param2 acceptance radius if > 0, else
        within ``min(wp_radius_m, l1_distance_m)`` scaled by ``min(1, turn/90°)``
        (``AP_L1_Control::turn_distance``), or past the finish line through it.
        ``"px4"``: within ``acceptance_radius_m`` (the vehicle's, item values are ignored by
        fixed-wing PX4) or past the finish line. ``"generic"``: within param2 if > 0 else
        ``acceptance_radius_m``, or past the finish line.
    speed_m_s : float
        Ground speed (cruise, no wind), > 0.
    l1_distance_m : float
        L1 distance, > 0.
    l1_damping : float
        ζ of the L1 law, > 0.
    wp_radius_m : float
        ArduPlane WP_RADIUS, >= 0.
    acceptance_radius_m : float
        PX4 / generic vehicle acceptance radius, >= 0.
    bank_limit_deg : float
        Largest bank angle, in (0, 90).
    roll_time_constant_s : float
        First-order lag from commanded to achieved lateral acceleration, >= 0.
    """

    rule: str
    speed_m_s: float
    l1_distance_m: float
    l1_damping: float = 0.75
    wp_radius_m: float = 0.0
    acceptance_radius_m: float = 0.0
    bank_limit_deg: float
    roll_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        if self.rule not in ("ardupilot", "px4", "generic"):
            raise ValueError(f"rule must be ardupilot, px4 or generic, got {self.rule!r}")
        for name in ("speed_m_s", "l1_distance_m", "l1_damping"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v}")
        if not 0.0 < self.bank_limit_deg < 90.0:
            raise ValueError(f"bank_limit_deg must be in (0, 90), got {self.bank_limit_deg}")

    @property
    def turn_radius_m(self) -> float:
        """The tightest turn: V² / (g tan φ_max)."""
        return self.speed_m_s**2 / (G_M_S2 * math.tan(math.radians(self.bank_limit_deg)))

    def switch_distance_m(self, turn_rad: float, item_acceptance_m: float = 0.0) -> float:
        """Distance before a waypoint at which the vehicle moves on to the next leg."""
        if self.rule == "ardupilot":
            if item_acceptance_m > 0:
                return item_acceptance_m
            d90 = min(self.wp_radius_m, self.l1_distance_m)
            return d90 * min(1.0, abs(turn_rad) / (0.5 * math.pi))
        if self.rule == "px4":
            return self.acceptance_radius_m
        return item_acceptance_m if item_acceptance_m > 0 else self.acceptance_radius_m


@dataclass(frozen=True, slots=True, kw_only=True)
class FlownWaypoint:
    """A waypoint as the vehicle holds it: local position and its param2 acceptance radius."""

    x_m: float
    y_m: float
    acceptance_m: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class FlownLoiter:
    """The final loiter as the vehicle holds it: centre, radius, direction (and the planned radius)."""

    x_m: float
    y_m: float
    radius_m: float
    planned_radius_m: float
    ccw: bool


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


# --------------------------------------------------------------------------------------------
# Straight legs
# --------------------------------------------------------------------------------------------


def _segment_distance(ax: float, ay: float, bx: float, by: float, cx: FloatArray, cy: FloatArray) -> FloatArray:
    ux, uy = bx - ax, by - ay
    ll = ux * ux + uy * uy
    if ll == 0.0:
        return np.asarray(np.hypot(cx - ax, cy - ay), dtype=np.float64)
    t = np.clip(((cx - ax) * ux + (cy - ay) * uy) / ll, 0.0, 1.0)
    return np.asarray(np.hypot(cx - (ax + t * ux), cy - (ay + t * uy)), dtype=np.float64)


def circle_clearance_m(cx_m: float, cy_m: float, radius_lo_m: float, radius_hi_m: float,
                       zones: Sequence[CircleZone], polygons: Sequence[PolygonZone] = ()) -> FloatArray:
    """Clearance of each zone, then each polygon, to the annulus of radii [lo, hi] around (cx, cy) (exact)."""
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    d = np.hypot(zx - cx_m, zy - cy_m)
    gap = np.where(d > radius_hi_m, d - radius_hi_m, np.where(d < radius_lo_m, radius_lo_m - d, 0.0))
    pc = [_poly.annulus_polygon_clearance(cx_m, cy_m, radius_lo_m, radius_hi_m, _poly.counter_clockwise(p.array))
          for p in polygons]
    return np.concatenate([np.asarray(gap - zr, dtype=np.float64), np.array(pc, dtype=np.float64)])


def point_clearances_m(px: FloatArray, py: FloatArray, zones: Sequence[CircleZone],
                       polygons: Sequence[PolygonZone] = ()) -> FloatArray:
    """(N, Z + P) clearance of points to each zone, then each polygon (negative inside)."""
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    cols = [np.hypot(px[:, None] - zx[None, :], py[:, None] - zy[None, :]) - zr[None, :]]
    cols += [_poly.point_signed_distance(_poly.counter_clockwise(p.array), px, py)[:, None] for p in polygons]
    return np.concatenate(cols, axis=1)


def check_legs(
    waypoints: Sequence[FlownWaypoint],
    *,
    frame: LocalFrame,
    zones: Sequence[CircleZone],
    flat_map: str,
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
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    pverts = [_poly.counter_clockwise(p.array) for p in polygons]
    n_obs = len(names)
    best = np.full(n_obs, math.inf)
    best_leg = np.zeros(n_obs, dtype=int)
    max_dev = 0.0
    for i in range(1, len(pts)):
        (ax, ay), (bx, by) = pts[i - 1], pts[i]
        dev = 0.0 if flat_map == "plane" else flat_map_leg_deviation_m(frame, ax, ay, bx, by)
        # the flat-map curve is sampled; 1 % on top covers the sampling of a smooth bulge
        dev *= 1.01
        max_dev = max(max_dev, dev)
        if not n_obs:
            continue
        clr = np.concatenate([
            _segment_distance(ax, ay, bx, by, zx, zy) - zr,
            np.array([leg_polygon_clearance(ax, ay, bx, by, v) for v in pverts], dtype=np.float64),
        ]) - dev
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


def _turn_angle(wps: Sequence[FlownWaypoint], i: int) -> float:
    """Heading change at waypoint i (90 deg when no next leg exists, like ArduPlane's default)."""
    if i <= 0 or i + 1 >= len(wps):
        return 0.5 * math.pi
    h0 = math.atan2(wps[i].y_m - wps[i - 1].y_m, wps[i].x_m - wps[i - 1].x_m)
    h1 = math.atan2(wps[i + 1].y_m - wps[i].y_m, wps[i + 1].x_m - wps[i].x_m)
    return abs((h1 - h0 + math.pi) % (2 * math.pi) - math.pi)


def simulate(
    waypoints: Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    model: TrackingModel,
    loiter: FlownLoiter | None,
    zones: Sequence[CircleZone],
    trajectory: Trajectory,
    goal_xy_yaw: tuple[float, float, float],
    loiter_turns: float = 1.0,
    max_time_factor: float = 3.0,
    polygons: Sequence[PolygonZone] = (),
) -> FlightReport:
    """Fly the waypoint list from ``start_xy_yaw`` and then ``loiter_turns`` of the loiter.

    The aircraft starts heading for waypoint 0 with the current position as the previous
    waypoint (as ArduPlane does for the first leg). The time step is the time to fly
    ``min(turn radius, L1) / STEPS_PER_RADIUS``.
    """
    v = model.speed_m_s
    r_turn = model.turn_radius_m
    a_max = v * v / r_turn
    l1 = model.l1_distance_m
    k_l1 = 4.0 * model.l1_damping**2
    ref_len = min(r_turn, l1)
    dt = ref_len / (STEPS_PER_RADIUS * v)
    tau = model.roll_time_constant_s
    alpha = 1.0 if tau <= 0 else 1.0 - math.exp(-dt / tau)
    path_len = trajectory.length_m
    loiter_len = 2 * math.pi * loiter.radius_m * loiter_turns if loiter is not None else 0.0
    t_max = max_time_factor * (path_len + loiter_len) / v + 10 * r_turn / v
    n_max = int(t_max / dt) + 2

    x, y, psi = start_xy_yaw
    a_lat = 0.0
    xs = np.empty(n_max)
    ys = np.empty(n_max)
    act = np.empty(n_max, dtype=np.int64)
    nwp = len(waypoints)
    prev_x, prev_y = x, y
    i = 0  # index of the waypoint being flown to
    step = 0
    goal_index = -1
    in_loiter = False
    loiter_angle = 0.0
    last_angle = 0.0
    # cache leg data
    acc = [w.acceptance_m for w in waypoints]
    turns = [_turn_angle(waypoints, j) for j in range(nwp)]
    while step < n_max:
        # ---- navigation: switching
        if not in_loiter:
            while i < nwp:
                bx, by = waypoints[i].x_m, waypoints[i].y_m
                dist = math.hypot(bx - x, by - y)
                abx, aby = bx - prev_x, by - prev_y
                ab = math.hypot(abx, aby)
                past = ab > 0 and ((x - bx) * abx + (y - by) * aby) >= 0.0
                if dist <= model.switch_distance_m(turns[i], acc[i]) or past or ab == 0.0:
                    prev_x, prev_y = bx, by
                    i += 1
                    if i == nwp:
                        goal_index = step
                    continue
                break
            if i >= nwp:
                if loiter is None:
                    break
                in_loiter = True
                last_angle = math.atan2(y - loiter.y_m, x - loiter.x_m)
        vx, vy = v * math.cos(psi), v * math.sin(psi)
        # ---- guidance: lateral acceleration, positive = left (ENU)
        if not in_loiter:
            bx, by = waypoints[i].x_m, waypoints[i].y_m
            abx, aby = bx - prev_x, by - prev_y
            ab = math.hypot(abx, aby)
            ux, uy = abx / ab, aby / ab
            ax_, ay_ = x - prev_x, y - prev_y
            dist_a = math.hypot(ax_, ay_)
            along = ax_ * ux + ay_ * uy
            if dist_a > l1 and along < -SIN_NU1_MAX * dist_a:
                # well behind A: fly to A first (AP_L1_Control::update_waypoint)
                tx, ty = -ax_, -ay_
                nu = math.atan2(vx * ty - vy * tx, vx * tx + vy * ty)
            elif along > ab + 3.0 * v:
                # beyond B by more than 3 s of travel: fly to B
                tx, ty = bx - x, by - y
                nu = math.atan2(vx * ty - vy * tx, vx * tx + vy * ty)
            else:
                xtrack = ux * ay_ - uy * ax_  # + = left of the leg
                s1 = max(-SIN_NU1_MAX, min(SIN_NU1_MAX, -xtrack / l1))
                nu1 = math.asin(s1)  # turn back towards the leg
                nu2 = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)  # velocity left of leg: +
                nu = nu1 - nu2
            nu = max(-0.5 * math.pi, min(0.5 * math.pi, nu))
            a_cmd = k_l1 * v * v / l1 * math.sin(nu)
        else:
            assert loiter is not None
            a_cmd = _loiter_accel(x, y, vx, vy, loiter, v, l1, k_l1, model.l1_damping)
            ang = math.atan2(y - loiter.y_m, x - loiter.x_m)
            loiter_angle += abs((ang - last_angle + math.pi) % (2 * math.pi) - math.pi)
            last_angle = ang
            if loiter_angle >= 2 * math.pi * loiter_turns:
                break
        a_cmd = max(-a_max, min(a_max, a_cmd))
        a_lat += alpha * (a_cmd - a_lat)
        # ---- kinematics (midpoint heading)
        dpsi = a_lat / v * dt
        pm = psi + 0.5 * dpsi
        x += v * math.cos(pm) * dt
        y += v * math.sin(pm) * dt
        psi += dpsi
        xs[step] = x
        ys[step] = y
        act[step] = i
        step += 1

    track = np.column_stack([xs[:step], ys[:step]])
    return _flight_report(track, act[:step].copy(), goal_index, dt, zones, trajectory, goal_xy_yaw, loiter, v,
                          polygons)


def _loiter_accel(x: float, y: float, vx: float, vy: float, lo: FlownLoiter, v: float, l1: float,
                  k_l1: float, zeta: float) -> float:
    """ArduPlane's AP_L1_Control::update_loiter in ENU (positive = left)."""
    direction = 1.0 if lo.ccw else -1.0  # + = counter-clockwise = left turns
    omega = 2.0 * math.pi / (l1 * math.pi / (zeta * v))  # L1 = zeta * period * v / pi
    kx = omega * omega
    kv = 2.0 * zeta * omega
    rx, ry = x - lo.x_m, y - lo.y_m
    dist = math.hypot(rx, ry)
    if dist < 1e-9:
        rx, ry, dist = 1.0, 0.0, 1.0
    ux, uy = rx / dist, ry / dist
    # capture: L1 towards the centre
    xtrack_vel_cap = ux * vy - uy * vx  # velocity component to the left of the outward radial
    ltrack_vel_cap = -(vx * ux + vy * uy)  # towards the centre
    nu = math.atan2(xtrack_vel_cap, ltrack_vel_cap)
    nu = max(-0.5 * math.pi, min(0.5 * math.pi, nu))
    a_cap = k_l1 * v * v / l1 * math.sin(nu)  # turn so that the velocity points at the centre
    # circle tracking: PD on the radius error plus centripetal feed-forward
    xtrack_err = dist - lo.radius_m
    xtrack_vel = -ltrack_vel_cap  # outward speed
    pd = xtrack_err * kx + xtrack_vel * kv
    vel_tangent = xtrack_vel_cap * direction
    if ltrack_vel_cap < 0.0 and vel_tangent < 0.0:
        pd = max(pd, 0.0)
    ctr = vel_tangent * vel_tangent / max(0.5 * lo.radius_m, lo.radius_m + xtrack_err)
    a_circ = direction * (pd + ctr)
    if xtrack_err > 0.0 and direction * a_cap < direction * a_circ:
        return a_cap
    return a_circ


def distance_to_path(trajectory: Trajectory, px: FloatArray, py: FloatArray) -> FloatArray:
    """Exact distance from points to the planned path (minimum over its merged segments).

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
    for seg in segs:
        n = 17
        pts = trajectory_segment_points(seg, n)
        sweep = abs(seg.curvature_1pm) * seg.length_m
        grow = reach + (0.0 if seg.is_straight else (1.0 - math.cos(min(math.pi, sweep / (n - 1)))) / abs(
            seg.curvature_1pm))
        x0, x1 = float(pts[:, 0].min()) - grow, float(pts[:, 0].max()) + grow
        y0, y1 = float(pts[:, 1].min()) - grow, float(pts[:, 1].max()) + grow
        idx = np.nonzero((px >= x0) & (px <= x1) & (py >= y0) & (py <= y1))[0]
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
    if names and n:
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
