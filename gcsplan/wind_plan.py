"""A plan in wind: the wind in the local plane, flight time in wind, and the verifier's wind check.

:func:`apply_wind` is the last step of :func:`gcsplan.app.pipeline.plan` (routes included). For a mission
without ``wind`` it returns the result unchanged, so still-air plans are exactly as before. With a
wind it adds to the metrics

- ``wind_speed_m_s``, ``wind_from_deg`` (true, where it blows from), ``wind_east_m_s`` and
  ``wind_north_m_s`` (the velocity of the air mass in the local plane) and ``planning_radius_m``;
- ``flight_time_s``: the time over the ground in that wind, ``∫ ds / V_g(course)``
  (:func:`gcsplan.wind.path_flight_time_s`), and ``still_air_flight_time_s`` = length / airspeed;
- ``wind_curvature_ratio_max``: the largest ground-track curvature over what the aircraft can fly at
  that course in the wind (:func:`gcsplan.verify.wind.check_wind_curvature`, independent of the
  planner); above 1 the plan fails verification.

The wind is uniform in the local plane: its true direction ``from_deg`` is turned into a grid
direction with the meridian convergence at the midpoint of start and goal
(:meth:`gcsplan.geo.LocalFrame.true_heading_to_grid_yaw_rad`, as mission headings are). Elsewhere
the true direction of that grid wind differs by the change of convergence (at most 1.8° on the paper's
565 km mission, nil at small-UAV scale).

:func:`grid_wind` is what later stages (the as-flown model, ``fly``) read: the wind of a plan in the
local plane, or None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gcsplan.geo import LocalFrame
from gcsplan.metrics import WindInFlight, WindMeasures
from gcsplan.mission import Mission
from gcsplan.planner.problem import PlanStatus
from gcsplan.result import PlanResult
from gcsplan.verify.wind import check_wind_curvature
from gcsplan.wind import air_velocity_enu, path_flight_time_s


@dataclass(frozen=True, slots=True, kw_only=True)
class GridWind:
    """A mission's wind in its local plane, with the aircraft numbers the wind math needs.

    ``east_m_s``/``north_m_s`` are the ENU velocity of the air mass (where the wind blows to);
    ``airspeed_m_s`` is the cruise airspeed, ``min_turn_radius_m`` the still-air R_min and
    ``planning_radius_m`` the radius the plan was made with.
    """

    speed_m_s: float
    from_deg: float
    east_m_s: float
    north_m_s: float
    airspeed_m_s: float
    min_turn_radius_m: float
    planning_radius_m: float


def grid_wind(mission: Mission, frame: LocalFrame) -> GridWind | None:
    """The mission's wind in the local plane of ``frame`` (module doc), or None without a wind."""
    wind = mission.wind
    if wind is None:
        return None
    e, n = frame.to_local(lat_deg=np.array([mission.start.lat_deg, mission.goal.lat_deg]),
                          lon_deg=np.array([mission.start.lon_deg, mission.goal.lon_deg]))
    lat, lon = frame.to_geodetic(float(e.mean()), float(n.mean()))
    from_yaw = frame.true_heading_to_grid_yaw_rad(lat_deg=float(lat), lon_deg=float(lon), heading_deg=wind.from_deg)
    we, wn = air_velocity_enu(wind.speed_m_s, from_yaw)
    return GridWind(speed_m_s=wind.speed_m_s, from_deg=wind.from_deg, east_m_s=we + 0.0, north_m_s=wn + 0.0,
                    airspeed_m_s=mission.aircraft.cruise_speed_m_s,
                    min_turn_radius_m=mission.aircraft.min_turn_radius_m, planning_radius_m=mission.planning_radius_m)


def apply_wind(result: PlanResult) -> PlanResult:
    """``result`` with its wind metrics and the verifier's wind check (module doc); unchanged without wind."""
    gw = grid_wind(result.mission, result.frame)
    if gw is None:
        return result
    wind = WindMeasures(wind_speed_m_s=gw.speed_m_s, wind_from_deg=gw.from_deg, wind_east_m_s=gw.east_m_s,
                        wind_north_m_s=gw.north_m_s, planning_radius_m=gw.planning_radius_m)
    traj = result.trajectory
    if traj is None:
        return replace(result, metrics=replace(result.metrics, wind=wind))
    check = check_wind_curvature(traj, airspeed_m_s=gw.airspeed_m_s, min_turn_radius_m=gw.min_turn_radius_m,
                                 wind_east_m_s=gw.east_m_s, wind_north_m_s=gw.north_m_s)
    wind = replace(wind, in_flight=WindInFlight(
        still_air_flight_time_s=traj.length_m / gw.airspeed_m_s,
        wind_curvature_ratio_max=check.worst_ratio if math.isfinite(check.worst_ratio) else None))
    path = result.metrics.path
    if path is not None:
        path = replace(path, flight_time_s=path_flight_time_s(
            [(s.start.yaw_rad, s.curvature_1pm, s.length_m) for s in traj.segments], gw.airspeed_m_s, gw.east_m_s,
            gw.north_m_s))
    metrics = replace(result.metrics, wind=wind, path=path)
    if check.ok or result.verification is None:
        return replace(result, metrics=metrics)
    report = replace(result.verification, ok=False, problems=result.verification.problems + check.problems)
    if metrics.clearances is not None:
        metrics = replace(metrics, clearances=replace(metrics.clearances, verified=False))
    return replace(result, metrics=metrics, verification=report, trajectory=None,
                   status=PlanStatus.VERIFICATION_FAILED,
                   failure_reason="the independent verifier rejected the trajectory in the wind: "
                                  + "; ".join(check.problems))
