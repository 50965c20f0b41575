"""The verifier's checks of a landing: the final approach, the go-around and the altitude profile.

Everything is in the plan's local plane in metres and takes plain numbers (the verifier knows no mission file
and no globe). :func:`landing_paths` builds the pieces as exact :class:`~gcsplan.trajectory.Trajectory` objects:

- ``approach``: the final-approach fix (FAF, the planned path's end) straight to the touchdown;
- ``go_around_left`` / ``go_around_right``: ArduPlane's abort (AP_Landing: heading hold on the FAF-to-touchdown
  bearing while climbing to the abort altitude, then ``restart_landing_sequence`` jumps to DO_LAND_START and L1
  flies back to the FAF): the approach, the straight climb past the touchdown, a turn of R_min (either way: an
  about-turn's direction is L1's) until the aircraft points at the FAF, the straight line to it;
- ``reentry_left`` / ``reentry_right``: the circle of R_min at the FAF either side (the turn back onto the
  approach after the go-around, and the spiral of a NAV_LOITER_TO_ALT there).

:func:`verify_landing` runs :func:`~gcsplan.verify.check.verify_trajectory` on each (clearance strictly greater than
the margin, curvature at most 1/R_min, continuity and end poses) and :func:`check_altitude_profile` checks an
altitude profile against the climb and sink limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.trajectory import Trajectory
from gcsplan.verify.check import VerificationReport, verify_trajectory
from gcsplan.zones import CircleZone, PolygonZone

#: relative tolerance of a climb or sink rate against its limit
RATE_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingPaths:
    """The approach, the go-around either way and the re-entry circles (module docstring)."""

    approach: Trajectory
    go_around: tuple[tuple[str, Trajectory], ...]
    reentry: tuple[tuple[str, Trajectory], ...]
    touchdown_xy_m: tuple[float, float]
    climb_end_xy_m: tuple[float, float]


def _turn_to_point(x: float, y: float, yaw: float, r: float, left: bool, tx: float, ty: float
                   ) -> tuple[float, float] | None:
    """(arc length, straight length) of a turn of radius ``r`` from (x, y, yaw) until pointing at (tx, ty)."""
    nx, ny = -math.sin(yaw), math.cos(yaw)
    s = 1.0 if left else -1.0
    cx, cy = x + s * r * nx, y + s * r * ny
    d = math.hypot(tx - cx, ty - cy)
    if d <= r:
        return None
    beta = math.atan2(ty - cy, tx - cx)
    phi0 = math.atan2(y - cy, x - cx)
    if left:
        phi = beta - math.acos(r / d)
        sweep = (phi - phi0) % (2.0 * math.pi)
    else:
        phi = beta + math.acos(r / d)
        sweep = (phi0 - phi) % (2.0 * math.pi)
    return r * sweep, math.sqrt(d * d - r * r)


def landing_paths(*, faf: Pose2, touchdown_xy_m: tuple[float, float], climb_length_m: float, min_turn_radius_m: float
                  ) -> LandingPaths:
    """The pieces of the landing in the local plane (module docstring); the approach runs FAF to touchdown."""
    tx, ty = touchdown_xy_m
    length = math.hypot(tx - faf.x_m, ty - faf.y_m)
    yaw = math.atan2(ty - faf.y_m, tx - faf.x_m)
    start = Pose2(faf.x_m, faf.y_m, yaw)
    approach = Trajectory([Segment(start=start, curvature_1pm=0.0, length_m=length, source="landing")])
    r = min_turn_radius_m
    gx, gy = tx + climb_length_m * math.cos(yaw), ty + climb_length_m * math.sin(yaw)
    go: list[tuple[str, Trajectory]] = []
    for name, left in (("left", True), ("right", False)):
        segs = [Segment(start=start, curvature_1pm=0.0, length_m=length + climb_length_m, source="landing")]
        turn = _turn_to_point(gx, gy, yaw, r, left, faf.x_m, faf.y_m)
        if turn is not None:
            arc, straight = turn
            k = (1.0 if left else -1.0) / r
            if arc > 0.0:
                segs.append(Segment(start=segs[-1].end, curvature_1pm=k, length_m=arc, source="landing"))
            if straight > 0.0:
                segs.append(Segment(start=segs[-1].end, curvature_1pm=0.0, length_m=straight, source="landing"))
        go.append((name, Trajectory(segs)))
    back = Pose2(faf.x_m, faf.y_m, yaw + math.pi)
    reentry = tuple(
        (name, Trajectory([Segment(start=back, curvature_1pm=sign / r, length_m=2.0 * math.pi * r, source="landing")]))
        for name, sign in (("left", 1.0), ("right", -1.0)))
    return LandingPaths(approach=approach, go_around=tuple(go), reentry=reentry, touchdown_xy_m=(tx, ty),
                        climb_end_xy_m=(gx, gy))


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingVerification:
    """The verdict on a landing's paths and altitude profile; ``ok`` when ``problems`` is empty."""

    ok: bool
    problems: tuple[str, ...]
    approach_min_clearance_m: float
    go_around_min_clearance_m: float
    reentry_min_clearance_m: float
    approach_heading_error_deg: float
    max_climb_rate_m_s: float = 0.0
    max_sink_rate_m_s: float = 0.0


def _verify(traj: Trajectory, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float,
            r_min: float) -> VerificationReport:
    s, g = traj.start, traj.end
    return verify_trajectory(traj, start=(s.x_m, s.y_m, s.yaw_rad), goal=(g.x_m, g.y_m, g.yaw_rad), zones=zones,
                             margin_m=margin_m, min_turn_radius_m=r_min, polygons=polygons)


def verify_landing(paths: LandingPaths, *, runway_yaw_rad: float, zones: Sequence[CircleZone],
                   polygons: Sequence[PolygonZone], margin_m: float, min_turn_radius_m: float,
                   altitude_problems: Sequence[str] = ()) -> LandingVerification:
    """Check every piece of :func:`landing_paths` (clearance > margin, curvature, continuity) and the approach's
    alignment with the runway heading (within 0.5 deg)."""
    problems: list[str] = []

    def run(label: str, traj: Trajectory) -> float:
        rep = _verify(traj, zones, polygons, margin_m, min_turn_radius_m)
        problems.extend(f"{label}: {p}" for p in rep.problems)
        return rep.min_clearance_m

    app = run("final approach", paths.approach)
    ga = min(run(f"go-around (turning {n})", t) for n, t in paths.go_around)
    re = min(run(f"re-entry circle at the FAF ({n})", t) for n, t in paths.reentry)
    err = math.degrees(abs(math.remainder(paths.approach.start.yaw_rad - runway_yaw_rad, 2.0 * math.pi)))
    if err > 0.5:
        problems.append(f"final approach: its heading is {err:.2f} deg off the runway heading (allowed 0.5 deg)")
    problems.extend(altitude_problems)
    return LandingVerification(ok=not problems, problems=tuple(problems), approach_min_clearance_m=app,
                               go_around_min_clearance_m=ga, reentry_min_clearance_m=re,
                               approach_heading_error_deg=err)


@dataclass(frozen=True, slots=True, kw_only=True)
class AltitudeCheck:
    """The steepest climb and sink of a profile at the cruise speed, and what exceeds the limits."""

    max_climb_rate_m_s: float
    max_sink_rate_m_s: float
    problems: tuple[str, ...]


def check_altitude_profile(stations_m: Sequence[float], altitudes_m: Sequence[float], *, speed_m_s: float,
                           max_climb_rate_m_s: float, max_sink_rate_m_s: float, labels: Sequence[str] | None = None
                           ) -> AltitudeCheck:
    """Climb and sink rates between consecutive profile points (horizontal distance flown at ``speed_m_s``).

    A point with no horizontal distance from the previous one must have the same altitude (a vertical step
    cannot be flown).
    """
    climb = sink = 0.0
    problems: list[str] = []
    names = list(labels) if labels is not None else [f"point {i}" for i in range(len(stations_m))]
    for i in range(1, len(stations_m)):
        ds = stations_m[i] - stations_m[i - 1]
        dz = altitudes_m[i] - altitudes_m[i - 1]
        if ds <= 0.0:
            if abs(dz) > 1e-6:
                problems.append(f"altitude: {names[i - 1]} to {names[i]} changes {dz:+.1f} m over no distance")
            continue
        rate = dz / ds * speed_m_s
        climb, sink = max(climb, rate), max(sink, -rate)
        if rate > max_climb_rate_m_s * (1 + RATE_TOL):
            problems.append(f"altitude: {names[i - 1]} to {names[i]} climbs at {rate:.2f} m/s, more than the "
                            f"climb limit {max_climb_rate_m_s:g} m/s")
        if -rate > max_sink_rate_m_s * (1 + RATE_TOL):
            problems.append(f"altitude: {names[i - 1]} to {names[i]} sinks at {-rate:.2f} m/s, more than the "
                            f"sink limit {max_sink_rate_m_s:g} m/s")
    return AltitudeCheck(max_climb_rate_m_s=climb, max_sink_rate_m_s=sink, problems=tuple(problems))
