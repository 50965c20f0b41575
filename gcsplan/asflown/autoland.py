"""What an ArduPlane RTL flies after its loiter when the mission lands (issue 19, part 3): ``RTL_AUTOLAND 1``.

ArduPlane refuses to arm with a DO_LAND_START while ``RTL_AUTOLAND`` is 0, so a mission with a landing returns
with the landing sequence. gcsplan states ``RTL_AUTOLAND 1`` (``RtlAutoland::RTL_THEN_DO_LAND_START``):
``ModeRTL::navigate`` flies to the nearest rally point or home as without it (:mod:`gcsplan.asflown.returns`),
and once ``reached_loiter_target()`` (L1's switch from capture to circling) with the altitude within 10 m it
calls ``jump_to_landing_sequence`` and switches to AUTO with ``set_force_resume``. Entering a mode clears
``auto_state.next_wp_crosstrack``, so the first navigation item after DO_LAND_START is flown to without cross-track
(``verify_nav_wp`` steers from the current location: straight at it once turned), then the approach and NAV_LAND
(measured: the flown leg is the straight line from where the turn ended, not the line from the jump point).
``RTL_AUTOLAND 2`` would jump at once and fly a straight line from the failsafe point to the final-approach fix,
which no rally point can keep clear.

The *onward leg* is that flight from the target's loiter to the touchdown. Where on the circle the jump comes
depends on the approach to it, so :func:`onward_leg` flies it (:func:`gcsplan.flight.model.simulate`) from
:data:`CIRCLE_POINTS` points round the flown loiter circle, each on its tangent in the loiter direction, and takes
the least clearance. Arriving at a waypoint of the sequence against its next leg, L1 turns about either way
(the direction is a matter of metres), so every turn of more than :data:`ABOUT_TURN_DEG` is also flown mirrored
(:func:`about_turns`): the track within :data:`MIRROR_TURN_RADII` turn radii after the waypoint reflected about the
incoming line; so is the first turn, from the heading at the jump onto the line to the first waypoint. A
NAV_LOITER_TO_ALT first (the spiral) is flown as a loiter of two turns and its annulus checked as for the RTL.

Measured in ArduPlane SITL 4.7.0-dev (``missions/uav-landing.yaml``, RTL at half the mission): the jump came
7.4 s after the RTL, 150 m from the rally point (before the circle, when L1 switched to circling), the about-turn
at the final-approach fix went right where the model went left (115 m apart at most; the mirror covers it), and
the vehicle touched down 11.6 m from the landing point.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcsplan.flight.model import FlownLoiter, FlownWaypoint, TrackingModel, simulate
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import MissionPackage
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import track_clearance
from gcsplan.zones import CircleZone, PolygonZone

__all__ = [
    "ABOUT_TURN_DEG",
    "CIRCLE_POINTS",
    "CLEARANCE_STRIDE",
    "MAV_CMD_DO_RETURN_PATH_START",
    "MIRROR_TURN_RADII",
    "RTL_RETURN_PATH",
    "RTL_THEN_LAND",
    "LandingSequence",
    "OnwardLeg",
    "about_turns",
    "autoland_of",
    "fly_onward",
    "landing_sequence_of",
    "onward_leg",
]

#: the ``RTL_AUTOLAND`` value gcsplan states for a mission with a landing (RTL, loiter, then the landing sequence)
RTL_THEN_LAND = 1
#: ``RTL_AUTOLAND`` for a return along the mission (:mod:`gcsplan.asflown.return_path`)
RTL_RETURN_PATH = 4
#: MAVLink's MAV_CMD_DO_RETURN_PATH_START (ArduPilot 4.5 and later)
MAV_CMD_DO_RETURN_PATH_START = 188
#: the onward leg is flown from this many points round the loiter circle
CIRCLE_POINTS = 12
#: its clearance is measured at every this many steps of the flight model (0.08 s: under 2 m apart at 22 m/s)
CLEARANCE_STRIDE = 4
#: a turn at a waypoint of the sequence sharper than this (deg) is also flown the other way (mirrored)
ABOUT_TURN_DEG = 120.0
#: the mirrored part of the track: this many turn radii of flight after the waypoint
MIRROR_TURN_RADII = 4.0
_MAV_CMD_DO_LAND_START = 189
_MAV_CMD_NAV_LAND = 21


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingSequence:
    """The navigation items after DO_LAND_START in the local plane: an optional spiral, then waypoints to NAV_LAND."""

    #: NAV_LOITER_TO_ALT first (the spiral at the final-approach fix), else None
    spiral: FlownLoiter | None
    #: the NAV_WAYPOINTs and NAV_LAND's touchdown, in order (local metres)
    points_xy_m: tuple[tuple[float, float], ...]
    #: the altitude (m above home) of the first item, which the leg from the loiter descends to
    entry_alt_m: float

    @property
    def length_m(self) -> float:
        """The straight length through the points (the approach)."""
        return float(sum(math.dist(a, b) for a, b in itertools.pairwise(self.points_xy_m)))


@dataclass(frozen=True, slots=True, kw_only=True)
class OnwardLeg:
    """The onward legs from one target: the least clearance, its zone and where, and the tracks flown."""

    target_xy_m: tuple[float, float]
    min_clearance_m: float
    zone: str
    at_xy_m: tuple[float, float]
    tracks_xy_m: tuple[FloatArray, ...] = field(repr=False, compare=False, default=())


def autoland_of(pkg: MissionPackage) -> int:
    """The ``RTL_AUTOLAND`` a package needs: 4 with DO_RETURN_PATH_START, 1 with DO_LAND_START, else 0 (ArduPlane
    refuses to arm with either item while it is 0)."""
    commands = {it.command for it in pkg.items}
    if MAV_CMD_DO_RETURN_PATH_START in commands:
        return RTL_RETURN_PATH
    return RTL_THEN_LAND if _MAV_CMD_DO_LAND_START in commands else 0


def landing_sequence_of(pkg: MissionPackage, frame: LocalFrame) -> LandingSequence | None:
    """The landing sequence of an exported package in ``frame`` (None: the mission has no DO_LAND_START)."""
    items = list(pkg.items)
    start = next((k for k, it in enumerate(items) if it.command == _MAV_CMD_DO_LAND_START), None)
    if start is None:
        return None
    spiral: FlownLoiter | None = None
    pts: list[tuple[float, float]] = []
    entry_alt = math.nan
    for it in items[start + 1:]:
        if it.command not in (MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_WAYPOINT, _MAV_CMD_NAV_LAND):
            continue
        x, y = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
        if math.isnan(entry_alt):
            entry_alt = float(it.z)
        if it.command == MAV_CMD_NAV_LOITER_TO_ALT and spiral is None and not pts:
            r = abs(float(it.param2))
            spiral = FlownLoiter(x_m=float(x), y_m=float(y), radius_m=r, planned_radius_m=r, ccw=float(it.param2) < 0)
            continue
        pts.append((float(x), float(y)))
    if not pts:
        return None
    return LandingSequence(spiral=spiral, points_xy_m=tuple(pts), entry_alt_m=entry_alt)


def _mirror(track: FloatArray, at: tuple[float, float], u: FloatArray, reach_m: float) -> FloatArray:
    """The ``reach_m`` of ``track`` after its point nearest ``at``, reflected about the line along ``u`` through it."""
    i0 = int(np.argmin(np.hypot(track[:, 0] - at[0], track[:, 1] - at[1])))
    seg = track[i0:]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(seg, axis=0).T))])
    part = seg[along <= reach_m] - np.array(at)
    normal = np.array([-u[1], u[0]])
    return np.asarray(part - 2.0 * (part @ normal)[:, None] * normal[None, :] + np.array(at))


def about_turns(track: FloatArray, start_xy_yaw: tuple[float, float, float], sequence: LandingSequence,
                reach_m: float) -> list[FloatArray]:
    """The about-turns of an onward ``track`` flown the other way: its start (from the heading there onto the line
    to the first point) and each waypoint of the sequence entered against its next leg by more than
    :data:`ABOUT_TURN_DEG`, the ``reach_m`` after it reflected about the incoming line."""
    x0, y0, yaw0 = start_xy_yaw
    pts = [(x0, y0), *sequence.points_xy_m]
    dirs = [np.array([math.cos(yaw0), math.sin(yaw0)])]
    dirs += [np.array([b[0] - a[0], b[1] - a[1]]) for a, b in itertools.pairwise(pts)]
    out: list[FloatArray] = []
    for k in range(len(pts) - 1):
        u, v = dirs[k], dirs[k + 1]
        if np.linalg.norm(u) < 1e-6 or np.linalg.norm(v) < 1e-6:
            continue
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
        if math.degrees(math.acos(max(-1.0, min(1.0, float(u @ v))))) >= ABOUT_TURN_DEG:
            out.append(_mirror(track, pts[k], u, reach_m))
    return out


def fly_onward(start_xy_yaw: tuple[float, float, float], sequence: LandingSequence, *, model: TrackingModel,
               start_roll_deg: float = 0.0, path_length_m: float | None = None) -> FloatArray:
    """The track (N, 2) of the landing sequence flown from ``start_xy_yaw`` (AUTO after the jump): to the touchdown,
    or with a spiral first, to its loiter and two turns of it."""
    x0, y0, _ = start_xy_yaw
    sp = sequence.spiral
    if sp is not None:
        r = sp.radius_m * model.eas2tas_sq
        return simulate((), start_xy_yaw=start_xy_yaw, model=model, loiter=sp, loiter_turns=2.0,
                        path_length_m=math.dist((x0, y0), (sp.x_m, sp.y_m)) + 4.0 * r,
                        start_roll_deg=start_roll_deg).track_xy_m
    length = (path_length_m if path_length_m is not None else
              math.dist((x0, y0), sequence.points_xy_m[0]) + sequence.length_m + 2.0 * math.pi * model.turn_radius_m)
    wps = [FlownWaypoint(x_m=x, y_m=y) for x, y in sequence.points_xy_m]
    fl = simulate(wps, start_xy_yaw=start_xy_yaw, model=model, loiter=None, path_length_m=length,
                  start_roll_deg=start_roll_deg, crosstrack_first_leg=False)
    return fl.track_xy_m if fl.goal_index < 0 else fl.track_xy_m[:fl.goal_index + 1]


def onward_leg(target_xy_m: tuple[float, float], sequence: LandingSequence, *, model: TrackingModel,
               loiter_radius_m: float, ccw: bool, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
               keep_tracks: bool = False, circle_points: int = CIRCLE_POINTS,
               stop_below_m: float = -math.inf) -> OnwardLeg:
    """Fly the landing sequence from ``circle_points`` points round the loiter at the target (module doc).

    ``stop_below_m``: stop at the first leg whose clearance is below it (a verdict, not the least clearance).
    """
    r = loiter_radius_m * model.eas2tas_sq
    rt = model.turn_radius_m
    first = ((sequence.spiral.x_m, sequence.spiral.y_m) if sequence.spiral is not None
             else sequence.points_xy_m[0])
    length = math.dist(target_xy_m, first) + r + sequence.length_m + 2.0 * math.pi * rt
    best: tuple[float, str, tuple[float, float]] = (math.inf, "", (math.nan, math.nan))
    tracks: list[FloatArray] = []
    sign = 1.0 if ccw else -1.0
    for n in range(circle_points):
        th = 2.0 * math.pi * n / circle_points
        sx, sy = target_xy_m[0] + r * math.cos(th), target_xy_m[1] + r * math.sin(th)
        start = (sx, sy, th + sign * 0.5 * math.pi)
        xy = fly_onward(start, sequence, model=model, path_length_m=length)[::CLEARANCE_STRIDE]
        sp = sequence.spiral
        if sp is None:
            parts = [xy, *about_turns(xy, start, sequence, MIRROR_TURN_RADII * rt)]
        else:
            rs = sp.radius_m * model.eas2tas_sq
            ang = np.tile(np.linspace(0.0, 2.0 * math.pi, 73), 3)
            rr = np.repeat(np.linspace(rs - 0.2 * rt, rs + 0.35 * rt, 3), 73)
            parts = [xy, np.column_stack([sp.x_m + rr * np.cos(ang), sp.y_m + rr * np.sin(ang)])]
        for part in parts:
            c = track_clearance(part, zones, polygons)
            if c[0] < best[0]:
                best = c
        if keep_tracks:
            tracks.append(parts[0])
        if best[0] < stop_below_m:
            break
    return OnwardLeg(target_xy_m=target_xy_m, min_clearance_m=best[0], zone=best[1], at_xy_m=best[2],
                     tracks_xy_m=tuple(tracks))
