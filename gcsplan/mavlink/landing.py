"""A landing in the plan's local plane, its altitude profile, and its MAVLink items per profile (docs/landing.md).

:func:`landing_plan` places the runway of ``mission.landing`` in the plan's plane (the planned path ends at the
final-approach fix, FAF, on the runway heading), builds the approach and the go-around
(:func:`gcsplan.verify.landing.landing_paths`), the altitude profile from the take-off climb through the cruise
and the descent to the approach altitude (a spiral at the FAF when the route is too short for the descent at
:data:`~gcsplan.mission.landing.RATE_FRACTION` of the sink limit), and verifies them all
(:func:`gcsplan.verify.landing.verify_landing`).

:func:`landing_package` turns the constructed mission (waypoints to the FAF and the closing loiter the as-flown
construction placed) into the landing sequence; the closing LOITER_UNLIM and its entry waypoint are dropped:

=========================  ====================================================================================
ardupilot, generic, px4    ... route waypoints (descending on the profile), DO_LAND_START (189),
                           NAV_LOITER_TO_ALT (31) at the FAF circle when the descent needs a spiral (p1 = 1:
                           leave heading for the next waypoint, p2 = signed radius, p4 = 1: leave on the
                           tangent) else NAV_WAYPOINT at the FAF, NAV_WAYPOINT at the end of the settling
                           segment, NAV_LAND (21) at the touchdown (p1 = abort altitude, m; p4 = 0 ArduPilot,
                           +1 ArduPilot (stored as a direction, read back +-1), NaN PX4 / generic)
=========================  ====================================================================================

ArduPlane descends on the line from the waypoint before NAV_LAND (the settling segment's end, at the approach
altitude) to the touchdown; PX4's feasibility check refuses an approach steeper than FW_LND_ANG (5 deg default)
from that waypoint, which the default slope (4.5 deg) keeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.encode import geodetic
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.mavlink.profiles import AutopilotProfile, FinalLoiter
from gcsplan.mission.export_options import ExportOptions
from gcsplan.mission.landing import RATE_FRACTION, Landing
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.settings import Autopilot
from gcsplan.units import deg_to_deg_e7
from gcsplan.verify.landing import (
    LandingPaths,
    LandingVerification,
    check_altitude_profile,
    landing_paths,
    verify_landing,
)
from gcsplan.waypoints.resample import MissionWaypoint
from gcsplan.zones import CircleZone

#: pymavlink's common.xml values of the landing commands (tests/test_landing.py checks them against pymavlink)
MAV_CMD_NAV_LAND = 21
MAV_CMD_DO_LAND_START = 189
MAV_FRAME_MISSION = 2


@dataclass(frozen=True, slots=True, kw_only=True)
class AltitudeProfile:
    """Altitude (m relative to home) against distance along the path (m from the plan's start), as planned."""

    stations_m: tuple[float, ...]
    altitudes_m: tuple[float, ...]
    labels: tuple[str, ...]
    #: where the descent to the approach altitude starts (m along the planned path)
    descent_start_m: float
    #: horizontal length flown in the spiral at the FAF (0: no spiral); its turns of R_min
    spiral_length_m: float
    spiral_turns: float

    def altitude_at(self, s_m: float) -> float:
        """The profile's altitude at ``s_m`` along the planned path (linear between points)."""
        st, al = self.stations_m, self.altitudes_m
        if s_m <= st[0]:
            return al[0]
        for i in range(1, len(st)):
            if s_m <= st[i]:
                ds = st[i] - st[i - 1]
                return al[i] if ds <= 0 else al[i - 1] + (al[i] - al[i - 1]) * (s_m - st[i - 1]) / ds
        return al[-1]


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingPlan:
    """A landing placed in the plan's plane, its altitude profile and the verifier's verdict."""

    landing: Landing
    faf: Pose2
    touchdown_xy_m: tuple[float, float]
    settle_xy_m: tuple[float, float]
    runway_yaw_rad: float
    paths: LandingPaths
    profile: AltitudeProfile
    verification: LandingVerification
    touchdown_alt_m: float
    approach_alt_m: float
    abort_alt_m: float

    def as_json(self) -> dict[str, Any]:
        """The ``landing`` block of ``trajectory.json`` (lengths in m, altitudes in m relative to home)."""
        ld, v = self.landing, self.verification
        return {
            "touchdown": {"lat_deg": ld.lat_deg, "lon_deg": ld.lon_deg, "x_m": self.touchdown_xy_m[0],
                          "y_m": self.touchdown_xy_m[1], "alt_m": self.touchdown_alt_m},
            "heading_deg": ld.heading_deg, "glide_slope_deg": ld.glide_slope_deg,
            "approach_length_m": ld.approach_length_m, "settle_length_m": ld.settle_length_m,
            "approach_alt_m": self.approach_alt_m, "abort_alt_m": self.abort_alt_m,
            "faf": {"x_m": self.faf.x_m, "y_m": self.faf.y_m},
            "go_around_climb_end": {"x_m": self.paths.climb_end_xy_m[0], "y_m": self.paths.climb_end_xy_m[1]},
            "descent_start_m": self.profile.descent_start_m, "spiral_turns": self.profile.spiral_turns,
            "altitude_profile": [{"s_m": s, "alt_m": a, "at": n} for s, a, n in
                                 zip(self.profile.stations_m, self.profile.altitudes_m, self.profile.labels,
                                     strict=True)],
            "max_climb_rate_m_s": v.max_climb_rate_m_s, "max_sink_rate_m_s": v.max_sink_rate_m_s,
            "approach_min_clearance_m": v.approach_min_clearance_m,
            "go_around_min_clearance_m": v.go_around_min_clearance_m,
            "reentry_min_clearance_m": v.reentry_min_clearance_m,
            "approach_heading_error_deg": v.approach_heading_error_deg, "ok": v.ok, "problems": list(v.problems),
        }


def _profile(result: PlanResult, options: ExportOptions, ld: Landing, td_alt: float, app_alt: float, abort_alt: float,
             r_min: float) -> AltitudeProfile:
    m = result.mission
    assert result.trajectory is not None
    s_faf = result.trajectory.length_m
    cruise = m.altitude_m
    st: list[float] = []
    al: list[float] = []
    lb: list[str] = []
    cruise_from = 0.0
    if options.takeoff:
        climb = cruise / math.tan(math.radians(options.takeoff_climb_angle_deg))
        start = result.problem.start
        if math.hypot(start.x_m, start.y_m) > 1e-6 * r_min:  # the plan starts at the climb-out's end
            st += [-climb, 0.0]
        else:
            st += [0.0, climb]
            cruise_from = climb
        al += [0.0, cruise]
        lb += ["take-off", "climb-out end"]
    else:
        st, al, lb = [0.0], [cruise], ["start"]
    grad = RATE_FRACTION * ld.max_sink_rate_m_s / m.aircraft.cruise_speed_m_s
    need = max(0.0, cruise - app_alt) / grad
    avail = max(0.0, s_faf - cruise_from)
    spiral = 0.0
    if need <= avail:
        s_d = s_faf - need
        st.append(s_d)
        al.append(cruise)
        lb.append("descent start")
        st.append(s_faf)
        al.append(app_alt)
        lb.append("FAF")
    else:
        s_d = cruise_from
        at_faf = cruise - grad * avail
        spiral = (at_faf - app_alt) / grad
        st += [s_faf, s_faf + spiral]
        al += [at_faf, app_alt]
        lb += ["FAF (spiral start)", "FAF (spiral end)"]
    base = st[-1]
    st += [base + ld.settle_length_m, base + ld.approach_length_m,
           base + ld.approach_length_m + ld.abort_climb_length_m]
    al += [app_alt, td_alt, abort_alt]
    lb += ["glide start", "touchdown", "go-around climb end"]
    return AltitudeProfile(stations_m=tuple(st), altitudes_m=tuple(al), labels=tuple(lb), descent_start_m=s_d,
                           spiral_length_m=spiral, spiral_turns=spiral / (2.0 * math.pi * r_min))


def landing_plan(result: PlanResult, options: ExportOptions) -> LandingPlan | None:
    """The mission's landing in the plan's plane, verified (None: no ``landing`` or no trajectory)."""
    m = result.mission
    ld = m.landing
    if ld is None or result.trajectory is None:
        return None
    faf = result.problem.goal
    tx, ty = result.frame.to_local(lat_deg=ld.lat_deg, lon_deg=ld.lon_deg)
    td = (float(tx), float(ty))
    yaw = math.atan2(td[1] - faf.y_m, td[0] - faf.x_m)
    r_min = m.aircraft.min_turn_radius_m
    paths = landing_paths(faf=faf, touchdown_xy_m=td, climb_length_m=ld.abort_climb_length_m, min_turn_radius_m=r_min)
    settle = (faf.x_m + ld.settle_length_m * math.cos(yaw), faf.y_m + ld.settle_length_m * math.sin(yaw))
    td_alt = 0.0 if ld.alt_amsl_m is None else ld.alt_amsl_m - options.home_altitude_amsl_m
    app_alt, abort_alt = td_alt + ld.approach_alt_m, td_alt + ld.abort_alt_m
    prof = _profile(result, options, ld, td_alt, app_alt, abort_alt, r_min)
    alt = check_altitude_profile(prof.stations_m, prof.altitudes_m, speed_m_s=m.aircraft.cruise_speed_m_s,
                                 max_climb_rate_m_s=ld.max_climb_rate_m_s, max_sink_rate_m_s=ld.max_sink_rate_m_s,
                                 labels=prof.labels)
    # the take-off climb is NAV_TAKEOFF's (full throttle at the take-off pitch), not TECS's: not held to the limit
    alt_problems = [p for p in alt.problems if "take-off to" not in p]
    zones = [CircleZone(name=z.name, x_m=z.x_m, y_m=z.y_m, radius_m=z.radius_m) for z in result.problem.zones]
    ver = verify_landing(paths, runway_yaw_rad=faf.yaw_rad, zones=zones, polygons=problem_polygons(result.problem),
                         margin_m=m.safety_margin_m, min_turn_radius_m=r_min, altitude_problems=alt_problems)
    ver = replace(ver, max_climb_rate_m_s=alt.max_climb_rate_m_s, max_sink_rate_m_s=alt.max_sink_rate_m_s)
    return LandingPlan(landing=ld, faf=faf, touchdown_xy_m=td, settle_xy_m=settle, runway_yaw_rad=yaw, paths=paths,
                       profile=prof, verification=ver, touchdown_alt_m=td_alt, approach_alt_m=app_alt,
                       abort_alt_m=abort_alt)


def landing_package(plan: LandingPlan, result: PlanResult, profile: AutopilotProfile, package: MissionPackage,
                    waypoints: tuple[MissionWaypoint, ...], loiter: FinalLoiter) -> MissionPackage:
    """The constructed ``package`` with its closing loiter replaced by the landing sequence (module docstring).

    The route waypoints after the descent start carry the profile's altitude (never above what they had).
    """
    head = 1 if profile.has_home_item else 0
    items = list(package.items)
    frame = profile.waypoint_frame
    out: list[RawItem] = items[:head]
    k = 0
    goal_done = False
    for it in items[head:]:
        if it.command == MAV_CMD_NAV_LOITER_UNLIM:
            continue
        if it.command == MAV_CMD_NAV_WAYPOINT:
            w = waypoints[k]
            k += 1
            if w.role == "loiter_entry" or goal_done:
                continue
            if w.role == "goal":
                goal_done = True
                continue  # the FAF: written with the landing sequence below
            z = it.z if w.s_m < plan.profile.descent_start_m else min(it.z, round(plan.profile.altitude_at(w.s_m), 3))
            out.append(replace(it, z=z))
            continue
        if not goal_done:
            out.append(it)
    # ArduPilot stores NAV_LAND param4 as a direction (deepstall's loiter_ccw) and reads it back as +-1: send +1
    land_p4 = 1.0 if profile.name == Autopilot.ARDUPILOT else math.nan
    app_z = round(plan.approach_alt_m, 3)

    def add(command: int, xy: tuple[float, float] | None, z: float, fr: int = frame, *, param1: float = 0.0,
            param2: float = 0.0, param3: float = 0.0, param4: float = 0.0) -> None:
        lat, lon = geodetic(result, *xy) if xy is not None else (0.0, 0.0)
        out.append(RawItem(seq=len(out), frame=fr, command=command, x=deg_to_deg_e7(lat) if xy else 0,
                           y=deg_to_deg_e7(lon) if xy else 0, z=z, param1=param1, param2=param2, param3=param3,
                           param4=param4))

    add(MAV_CMD_DO_LAND_START, None, 0.0, MAV_FRAME_MISSION)
    faf = (plan.faf.x_m, plan.faf.y_m)
    if plan.profile.spiral_length_m > 0.0:
        enc = loiter.encoded
        side = 1.0 if loiter.ccw else -1.0
        r = loiter.planned_radius_m
        centre = (faf[0] - side * r * math.sin(plan.faf.yaw_rad), faf[1] + side * r * math.cos(plan.faf.yaw_rad))
        add(MAV_CMD_NAV_LOITER_TO_ALT, centre, app_z, param1=1.0, param2=enc.param, param4=1.0)
    else:
        p1, p2, p3, p4 = profile.waypoint_params(anticipation_m=1.0, pass_radius_m=0.0, acceptance_m=None)
        add(MAV_CMD_NAV_WAYPOINT, faf, app_z, param1=p1, param2=p2, param3=p3, param4=p4)
    p1, p2, p3, p4 = profile.waypoint_params(anticipation_m=0.0, pass_radius_m=0.0, acceptance_m=None)
    add(MAV_CMD_NAV_WAYPOINT, plan.settle_xy_m, app_z, param1=p1, param2=p2, param3=p3, param4=p4)
    add(MAV_CMD_NAV_LAND, plan.touchdown_xy_m, round(plan.touchdown_alt_m, 3),
        param1=float(round(plan.abort_alt_m - plan.touchdown_alt_m)), param4=land_p4)
    seq = [replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(out)]
    return replace(package, items=tuple(seq))


def landing_notes(plan: LandingPlan, profile: AutopilotProfile) -> list[str]:
    """What the operator must know of an exported landing (the summary's and the report's warnings)."""
    p = plan.profile
    spiral = f"(NAV_LOITER_TO_ALT, a spiral of {p.spiral_turns:.1f} turns) " if p.spiral_length_m > 0 else ""
    out = [f"landing: the final loiter is replaced by DO_LAND_START, the final-approach fix {spiral}at "
           f"{plan.approach_alt_m:.1f} m, the glide start and NAV_LAND (abort altitude "
           f"{plan.abort_alt_m - plan.touchdown_alt_m:.0f} m); the descent starts {p.descent_start_m:.0f} m along "
           f"the path"]
    if profile.name == Autopilot.ARDUPILOT:
        out.append("landing: ArduPlane refuses to arm with a DO_LAND_START while RTL_AUTOLAND is 0: set RTL_AUTOLAND 1 "
                   "(RTL to the nearest rally point or home, then the landing sequence: the returns gcsplan models; "
                   "gcsplan fly sets it)")
    return out


def is_landing(package: MissionPackage) -> bool:
    """True when the mission ends with NAV_LAND (a landing sequence of :func:`landing_package`)."""
    return bool(package.items) and package.items[-1].command == MAV_CMD_NAV_LAND


__all__ = ["MAV_CMD_DO_LAND_START", "MAV_CMD_NAV_LAND", "MAV_FRAME_MISSION", "AltitudeProfile", "LandingPlan",
           "is_landing", "landing_notes", "landing_package", "landing_plan"]
