"""The simulated vehicle: its parameters (:class:`TrackingModel`), their defaults, and :func:`simulate`.

This is the one seam for the vehicle model. Everything the as-flown checks
(:mod:`gcsplan.mavlink.asflown`) and the resampler's switching rule need from the aircraft goes
through a :class:`TrackingModel`; :func:`simulate` flies a waypoint list with it and returns the
raw track. A model calibrated against another vehicle (ArduPlane SITL, say) replaces this module's
dataclass fields, :func:`default_tracking_model` and :func:`simulate`, and nothing else.

The model: a fixed-wing aircraft at cruise speed with bank-limited turns (turn radius >=
V²/(g tan φ_max)) and a first-order roll response, steered by ArduPlane's L1 law on the current
leg (lateral acceleration 4ζ²V²/L1 · sin η, capture angle limited to 45°) and the profile's
switching rule, then the final loiter (ArduPlane's loiter law).

Everything scales with the aircraft: the time step is a fixed fraction of the time to fly
min(turn radius, L1), and the default lengths are fractions of the minimum turn radius R (see
:func:`default_tracking_model`), so the 150 m UAV and the paper's 90 km aircraft are simulated alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gcsplan.settings import Autopilot
from gcsplan.units import G_M_S2, FloatArray, wrap_to_pi

#: simulation steps per length scale min(vehicle turn radius, L1) of flight (results change by
#: < 1e-4 of that scale between 100 and 400 steps)
STEPS_PER_RADIUS = 100.0
#: ArduPlane's capture-angle limit on the cross-track term (45 deg, as sin)
SIN_NU1_MAX = math.sqrt(0.5)

#: default tracking model, as fractions of the minimum turn radius R and of R / V (see README)
L1_PER_RADIUS = 0.25
WP_RADIUS_PER_RADIUS = 0.6
VEHICLE_TURN_RADIUS_PER_RADIUS = 0.8
ROLL_TIME_CONSTANT_PER_RADIUS_TIME = 0.05
L1_DAMPING = 0.75


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackingModel:
    """How the simulated autopilot follows legs and when it switches to the next one.

    Parameters
    ----------
    rule : Autopilot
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

    rule: Autopilot
    speed_m_s: float
    l1_distance_m: float
    l1_damping: float = L1_DAMPING
    wp_radius_m: float = 0.0
    acceptance_radius_m: float = 0.0
    bank_limit_deg: float
    roll_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        if self.rule not in Autopilot.__members__.values():
            raise ValueError(f"rule must be ardupilot, px4 or generic, got {self.rule!r}")
        object.__setattr__(self, "rule", Autopilot(self.rule))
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
        if self.rule == Autopilot.ARDUPILOT:
            if item_acceptance_m > 0:
                return item_acceptance_m
            d90 = min(self.wp_radius_m, self.l1_distance_m)
            return d90 * min(1.0, abs(turn_rad) / (0.5 * math.pi))
        if self.rule == Autopilot.PX4:
            return self.acceptance_radius_m
        return item_acceptance_m if item_acceptance_m > 0 else self.acceptance_radius_m


def default_tracking_model(
    rule: Autopilot | str,
    *,
    min_turn_radius_m: float,
    cruise_speed_m_s: float,
    l1_distance_m: float | None = None,
    wp_radius_m: float | None = None,
    acceptance_radius_m: float | None = None,
    bank_limit_deg: float | None = None,
    roll_time_constant_s: float | None = None,
) -> TrackingModel:
    """The simulated vehicle for ``rule``: defaults scale with the aircraft (fractions of R_min and R_min/V).

    L1 = R/4, ArduPlane WP_RADIUS = 0.6 R, PX4/generic acceptance radius = L1 (PX4 switches at
    its L1/NPFG distance), bank limit so that V²/(g tan φ) = 0.8 R, roll time constant
    0.05 R/V. A value given overrides its default.

    >>> m = default_tracking_model("px4", min_turn_radius_m=150.0, cruise_speed_m_s=20.0)
    >>> m.rule, m.l1_distance_m, m.acceptance_radius_m, round(m.turn_radius_m, 9)
    (<Autopilot.PX4: 'px4'>, 37.5, 37.5, 120.0)
    """
    r = min_turn_radius_m
    v = cruise_speed_m_s
    l1 = L1_PER_RADIUS * r if l1_distance_m is None else l1_distance_m
    bank = (math.degrees(math.atan(v * v / (G_M_S2 * VEHICLE_TURN_RADIUS_PER_RADIUS * r)))
            if bank_limit_deg is None else bank_limit_deg)
    return TrackingModel(
        rule=Autopilot(rule),
        speed_m_s=v,
        l1_distance_m=l1,
        l1_damping=L1_DAMPING,
        wp_radius_m=WP_RADIUS_PER_RADIUS * r if wp_radius_m is None else wp_radius_m,
        acceptance_radius_m=l1 if acceptance_radius_m is None else acceptance_radius_m,
        bank_limit_deg=bank,
        roll_time_constant_s=(ROLL_TIME_CONSTANT_PER_RADIUS_TIME * r / v
                              if roll_time_constant_s is None else roll_time_constant_s),
    )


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
class SimulatedFlight:
    """The raw track of :func:`simulate`.

    ``track_xy_m`` (n, 2) are the positions after each step, ``active_index`` the waypoint flown to
    at each step (``len(waypoints)`` in the loiter), ``goal_index`` the step at which the last
    waypoint was passed (-1 when it was not) and ``time_step_s`` the step.
    """

    track_xy_m: FloatArray = field(repr=False)
    active_index: npt.NDArray[np.int64] = field(repr=False)
    goal_index: int
    time_step_s: float


def _turn_angle(wps: Sequence[FlownWaypoint], i: int) -> float:
    """Heading change at waypoint i (90 deg when no next leg exists, like ArduPlane's default)."""
    if i <= 0 or i + 1 >= len(wps):
        return 0.5 * math.pi
    h0 = math.atan2(wps[i].y_m - wps[i - 1].y_m, wps[i].x_m - wps[i - 1].x_m)
    h1 = math.atan2(wps[i + 1].y_m - wps[i].y_m, wps[i + 1].x_m - wps[i].x_m)
    return abs(wrap_to_pi(h1 - h0))


def _leg_accel(x: float, y: float, vx: float, vy: float, prev_x: float, prev_y: float, b: FlownWaypoint,
               v: float, l1: float, k_l1: float) -> float:
    """ArduPlane's AP_L1_Control::update_waypoint on the leg prev → b in ENU (positive = left)."""
    bx, by = b.x_m, b.y_m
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
    return k_l1 * v * v / l1 * math.sin(nu)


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


def simulate(
    waypoints: Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    model: TrackingModel,
    loiter: FlownLoiter | None,
    path_length_m: float,
    loiter_turns: float = 1.0,
    max_time_factor: float = 3.0,
) -> SimulatedFlight:
    """Fly the waypoint list from ``start_xy_yaw`` and then ``loiter_turns`` of the loiter.

    The aircraft starts heading for waypoint 0 with the current position as the previous
    waypoint (as ArduPlane does for the first leg). The time step is the time to fly
    ``min(turn radius, L1) / STEPS_PER_RADIUS``; the flight stops after ``max_time_factor`` times
    the time to fly ``path_length_m`` and the loiter, plus ten turn radii.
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
    loiter_len = 2 * math.pi * loiter.radius_m * loiter_turns if loiter is not None else 0.0
    t_max = max_time_factor * (path_length_m + loiter_len) / v + 10 * r_turn / v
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
            a_cmd = _leg_accel(x, y, vx, vy, prev_x, prev_y, waypoints[i], v, l1, k_l1)
        else:
            assert loiter is not None
            a_cmd = _loiter_accel(x, y, vx, vy, loiter, v, l1, k_l1, model.l1_damping)
            ang = math.atan2(y - loiter.y_m, x - loiter.x_m)
            loiter_angle += abs(wrap_to_pi(ang - last_angle))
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
    return SimulatedFlight(track_xy_m=track, active_index=act[:step].copy(), goal_index=goal_index, time_step_s=dt)
