"""The failsafe return as ArduPlane flies it (issue 19, part 3): RTL from any point of the mission.

ArduPlane's RTL (``ModeRTL::_enter`` → ``Plane::do_RTL``, ``ModeRTL::_navigate``): ``prev_WP_loc`` is the
current location, the target is :func:`rtl_target` (``AP_Rally::calc_best_rally_or_home_location``: the
nearest rally point; home when there is none or every rally point is farther than ``RALLY_LIMIT_KM``;
home also when ``RALLY_INCL_HOME`` is 1 and home is nearer), cross-tracking is off and the vehicle runs
``update_loiter(RTL_RADIUS or WP_LOITER_RAD)`` from the first step: the L1 loiter law's capture, which
turns the aircraft from its current heading onto the target and then circles it clockwise (``loiter.direction``
is 1 for a positive ``WP_LOITER_RAD``; ``RTL_RADIUS`` < 0 circles counter-clockwise).

:func:`simulate_return` flies exactly that with the calibrated flight model (:func:`gcsplan.flight.model.simulate`:
no waypoint, the loiter as the first item, ``crosstrack_first_leg`` False, so the kernel is in the loiter law
from the start), from the state (position, course, bank) of the as-flown mission at the failsafe.
:func:`mission_states` cuts the simulated mission track into such states every few metres;
:func:`evaluate_returns` flies the return from each and measures its clearance to every zone.

The altitude (``RTL_ALTITUDE``) does not enter: the horizontal track of the return is what crosses zones.
With a landing (``RTL_AUTOLAND 1``, ``ReturnParams.autoland``) the return goes on from the loiter through the
landing sequence to the touchdown: :mod:`gcsplan.asflown.autoland` flies that onward leg once per target.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcsplan.asflown.autoland import RTL_THEN_LAND, LandingSequence, OnwardLeg, onward_leg
from gcsplan.flight.model import FlownLoiter, TrackingModel, simulate
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import track_clearance
from gcsplan.zones import CircleZone, PolygonZone

__all__ = [
    "MissionState",
    "ReturnParams",
    "ReturnSample",
    "evaluate_returns",
    "fast_return_clearance",
    "mission_states",
    "onward_legs",
    "return_clearance",
    "rtl_target",
    "simulate_return",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class ReturnParams:
    """The vehicle parameters an ArduPlane RTL depends on (ArduPlane defaults; WP_LOITER_RAD as the SITL reports it)."""

    #: WP_LOITER_RAD (RTL_RADIUS 0: the loiter radius at the target); a negative value circles counter-clockwise
    loiter_radius_m: float = 80.0
    #: RTL_RADIUS (0: WP_LOITER_RAD)
    rtl_radius_m: float = 0.0
    #: RALLY_LIMIT_KM (ArduPlane default 5; 0: the nearest rally point whatever its distance)
    rally_limit_km: float = 5.0
    #: RALLY_INCL_HOME (ArduPlane default 0)
    rally_incl_home: bool = False
    #: RTL_ALTITUDE m (reported; the horizontal return does not depend on it)
    rtl_altitude_m: float = 100.0
    #: RTL_AUTOLAND: 0 loiter at the target; 1 (a mission with a landing) then the landing sequence
    autoland: int = 0

    @property
    def radius_m(self) -> float:
        """The loiter radius flown at the target (stored value, before EAS2TAS²)."""
        return abs(self.rtl_radius_m) if self.rtl_radius_m != 0.0 else abs(self.loiter_radius_m)

    @property
    def ccw(self) -> bool:
        """True when the target is circled counter-clockwise."""
        return self.rtl_radius_m < 0.0 if self.rtl_radius_m != 0.0 else self.loiter_radius_m < 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionState:
    """Where a failsafe may start: ``along_m`` along the flown mission, position, ENU course, bank (right +)."""

    along_m: float
    x_m: float
    y_m: float
    yaw_rad: float
    roll_deg: float


@dataclass(frozen=True, slots=True, kw_only=True)
class ReturnSample:
    """One return: from ``state`` to target ``target`` (-1 home, else the rally index), its minimum clearance."""

    state: MissionState
    target: int
    min_clearance_m: float
    zone: str
    at_xy_m: tuple[float, float]
    track_xy_m: FloatArray = field(repr=False, compare=False, default_factory=lambda: np.zeros((0, 2)))
    #: the least clearance of the onward leg through the landing sequence (inf: none flown, RTL_AUTOLAND 0)
    onward_clearance_m: float = math.inf


def rtl_target(x_m: float, y_m: float, home_xy_m: tuple[float, float], rally_xy_m: Sequence[tuple[float, float]],
               params: ReturnParams) -> int:
    """The RTL target from (x, y): -1 home, else the index of the rally point (``AP_Rally`` rules)."""
    if not rally_xy_m:
        return -1
    d = [math.hypot(rx - x_m, ry - y_m) for rx, ry in rally_xy_m]
    k = int(np.argmin(d))
    if params.rally_limit_km > 0.0 and d[k] > params.rally_limit_km * 1000.0:
        return -1
    if params.rally_incl_home and math.hypot(home_xy_m[0] - x_m, home_xy_m[1] - y_m) <= d[k]:
        return -1
    return k


def mission_states(track_xy_m: FloatArray, model: TrackingModel, *, spacing_m: float = 10.0,
                   start_m: float = 0.0, end_m: float | None = None) -> list[MissionState]:
    """States every ``spacing_m`` along a simulated mission track (course from the track, bank from its turn rate).

    The bank inverts the model's kinematics (course rate = k_turn·g·tan φ / V), so the state is what the
    simulated vehicle held there.
    """
    xy = np.asarray(track_xy_m, dtype=np.float64)
    if xy.shape[0] < 3:
        return []
    seg = np.diff(xy, axis=0)
    ds = np.hypot(seg[:, 0], seg[:, 1])
    along = np.concatenate([[0.0], np.cumsum(ds)])
    yaw = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    yaw = np.concatenate([yaw[:1], yaw])
    rate = np.gradient(yaw, along, edge_order=1) * model.speed_m_s  # rad/m × m/s (ENU: left +)
    rate = np.convolve(rate, np.ones(5) / 5.0, mode="same")
    roll = -np.degrees(np.arctan(rate * model.speed_m_s / (model.k_turn * model.gravity_m_s2)))
    stop = along[-1] if end_m is None else min(end_m, along[-1])
    out: list[MissionState] = []
    for s in np.arange(start_m, stop + 1e-9, spacing_m):
        i = min(int(np.searchsorted(along, s)), xy.shape[0] - 1)
        out.append(MissionState(along_m=float(s), x_m=float(xy[i, 0]), y_m=float(xy[i, 1]),
                                yaw_rad=float(yaw[i]), roll_deg=float(roll[i])))
    return out


def simulate_return(state: MissionState, target_xy_m: tuple[float, float], model: TrackingModel,
                    params: ReturnParams, *, loiter_turns: float = 1.0) -> FloatArray:
    """The RTL track (N, 2) from ``state`` to the target and ``loiter_turns`` round it (module doc)."""
    r = params.radius_m
    loiter = FlownLoiter(x_m=target_xy_m[0], y_m=target_xy_m[1], radius_m=r, planned_radius_m=r, ccw=params.ccw)
    dist = math.hypot(target_xy_m[0] - state.x_m, target_xy_m[1] - state.y_m)
    r_flown = r * model.eas2tas_sq
    # the turn round (at most a half circle at R_min and a little more for the roll-in), the line, the loiter
    # entry and its turns, with a quarter more time for the capture: the kernel flies all of it, then it is cut
    duration_s = (1.25 * (dist + 1.2 * math.pi * model.turn_radius_m + 4.0 * r_flown)
                  + 2.0 * math.pi * r_flown * loiter_turns) / model.speed_m_s + 10.0
    flight = simulate((), start_xy_yaw=(state.x_m, state.y_m, state.yaw_rad), model=model, loiter=loiter,
                      path_length_m=dist, loiter_turns=loiter_turns, crosstrack_first_leg=False,
                      start_roll_deg=state.roll_deg, duration_s=duration_s)
    return flight.track_xy_m


def return_clearance(track_xy_m: FloatArray, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone]
                     ) -> tuple[float, str, tuple[float, float]]:
    """(minimum clearance m, the zone's name, where) of a return track; (inf, "", (nan, nan)) without zones."""
    return track_clearance(track_xy_m, zones, polygons)


#: a return is simulated for this many turn radii of flight; beyond, it flies straight at the target (no cross-track)
CONVERGED_TURN_RADII = 10.0
#: the loiter entry at the target flies outside the loiter circle by up to this many turn radii (capture overshoot),
#: and the circle settles up to half as much inside and outside the flown radius
LOITER_OVERSHOOT_TURN_RADII = 0.35


def _segment_clearance(a: tuple[float, float], b: tuple[float, float], zones: Sequence[CircleZone],
                       polygons: Sequence[PolygonZone], step_m: float) -> tuple[float, str, tuple[float, float]]:
    n = max(2, math.ceil(math.dist(a, b) / step_m) + 1)
    t = np.linspace(0.0, 1.0, n)
    pts = np.column_stack([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
    return return_clearance(pts, zones, polygons)


def fast_return_clearance(state: MissionState, target_xy_m: tuple[float, float], model: TrackingModel,
                          params: ReturnParams, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone]
                          ) -> tuple[float, str, tuple[float, float]]:
    """:func:`return_clearance` of :func:`simulate_return` for a long return, without flying all of it.

    RTL has no cross-track: once the turn is flown (:data:`CONVERGED_TURN_RADII` turn radii of flight, simulated),
    the aircraft flies straight from where it is at the target, so the rest is that segment (sampled every
    R/10) and an annulus about the loiter circle (:data:`LOITER_OVERSHOOT_TURN_RADII`). Short returns are flown
    whole. Against the whole flight (200 random returns among 20 zones): up to 25 m lower, at most 1.3 m higher.
    """
    rt = model.turn_radius_m
    r_flown = params.radius_m * model.eas2tas_sq
    reach = CONVERGED_TURN_RADII * rt
    if math.hypot(target_xy_m[0] - state.x_m, target_xy_m[1] - state.y_m) <= reach + 4.0 * r_flown:
        return return_clearance(simulate_return(state, target_xy_m, model, params), zones, polygons)
    loiter = FlownLoiter(x_m=target_xy_m[0], y_m=target_xy_m[1], radius_m=params.radius_m,
                         planned_radius_m=params.radius_m, ccw=params.ccw)
    head = simulate((), start_xy_yaw=(state.x_m, state.y_m, state.yaw_rad), model=model, loiter=loiter,
                    path_length_m=reach, loiter_turns=1.0, crosstrack_first_leg=False, start_roll_deg=state.roll_deg,
                    duration_s=reach / model.speed_m_s).track_xy_m
    best = return_clearance(head, zones, polygons)
    end = (float(head[-1, 0]), float(head[-1, 1]))
    d = math.dist(end, target_xy_m)
    k = max(0.0, (d - r_flown) / d) if d > 0 else 0.0
    stop = (end[0] + k * (target_xy_m[0] - end[0]), end[1] + k * (target_xy_m[1] - end[1]))
    line = _segment_clearance(end, stop, zones, polygons, rt / 10.0)
    ang = np.tile(np.linspace(0.0, 2.0 * math.pi, 73), 5)
    rr = np.repeat(np.linspace(r_flown - 0.5 * LOITER_OVERSHOOT_TURN_RADII * rt,
                               r_flown + LOITER_OVERSHOOT_TURN_RADII * rt, 5), 73)
    ring = np.column_stack([target_xy_m[0] + rr * np.cos(ang), target_xy_m[1] + rr * np.sin(ang)])
    circle = return_clearance(ring, zones, polygons)  # the loiter entry and circle: an annulus about the flown radius
    return min(best, line, circle, key=lambda c: c[0])


def onward_legs(targets: Sequence[tuple[float, float]], landing: LandingSequence | None, *, model: TrackingModel,
                params: ReturnParams, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                keep_tracks: bool = False) -> list[OnwardLeg | None]:
    """The onward leg of each target (None each without a landing or with ``RTL_AUTOLAND`` other than 1)."""
    if landing is None or params.autoland != RTL_THEN_LAND:
        return [None] * len(targets)
    return [onward_leg(t, landing, model=model, loiter_radius_m=params.radius_m, ccw=params.ccw, zones=zones,
                       polygons=polygons, keep_tracks=keep_tracks) for t in targets]


def evaluate_returns(states: Sequence[MissionState], *, home_xy_m: tuple[float, float],
                     rally_xy_m: Sequence[tuple[float, float]], model: TrackingModel, params: ReturnParams,
                     zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], keep_tracks: bool = False,
                     landing: LandingSequence | None = None) -> list[ReturnSample]:
    """Fly the RTL from every state to its target (:func:`rtl_target`) and measure each track.

    With ``landing`` and ``params.autoland`` 1 a return also flies on through the landing sequence
    (:func:`onward_legs`), and its clearance is the lesser of the two.
    """
    legs = onward_legs([home_xy_m, *rally_xy_m], landing, model=model, params=params, zones=zones,
                       polygons=polygons)
    out: list[ReturnSample] = []
    for st in states:
        k = rtl_target(st.x_m, st.y_m, home_xy_m, rally_xy_m, params)
        target = home_xy_m if k < 0 else rally_xy_m[k]
        track = simulate_return(st, target, model, params) if keep_tracks else np.zeros((0, 2))
        c, name, at = (return_clearance(track, zones, polygons) if keep_tracks
                       else fast_return_clearance(st, target, model, params, zones, polygons))
        leg = legs[k + 1]
        onward = leg.min_clearance_m if leg is not None else math.inf
        if leg is not None and onward < c:
            c, name, at = onward, leg.zone, leg.at_xy_m
        out.append(ReturnSample(state=st, target=k, min_clearance_m=c, zone=name, at_xy_m=at,
                                track_xy_m=track, onward_clearance_m=onward))
    return out
