"""The landing as flown (issue 19): the simulated flight on past the final-approach fix to the touchdown.

:func:`check_landing_flight` (called by :func:`gcsplan.asflown.construct.judge` for a mission with ``landing:``)
flies the route and then the landing sequence as the vehicle stores it (:class:`LandingItems`): the NAV_WAYPOINT at
the FAF, or NAV_LOITER_TO_ALT's spiral left on the heading to the next waypoint once the descent is done, the
settling segment's end and NAV_LAND, to the touchdown (:func:`simulate_landing`). The whole track is judged like
:func:`gcsplan.asflown.check.check_flight`'s, and the alignment on the runway's centre line at the FAF, the glide
start and the touchdown is measured (:class:`LandingFlightReport`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from gcsplan.asflown.check import FlightReport, _flight_report
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, SimulatedFlight, TrackingModel, simulate
from gcsplan.trajectory import Trajectory
from gcsplan.units import format_length_m
from gcsplan.waypoints.legs import point_clearances_m
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["ALIGNED_CROSS_TRACK_PER_RADIUS", "ALIGNED_HEADING_DEG", "LAND_EXTENSION_PER_RADIUS",
           "LOITER_EXIT_HEADING_DEG", "LandingAlignment", "LandingFlightReport", "LandingItems",
           "check_landing_flight", "simulate_landing"]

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
