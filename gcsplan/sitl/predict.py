"""The predicted flight of a mission file: the one place that asks gcsplan's vehicle model for a track.

A mission planned here carries its own prediction (the export's as-flown simulation); a ``.plan``
or ``.waypoints`` file does not, so :func:`predict_track` flies its waypoints with the ArduPilot (or PX4)
tracking model of :mod:`gcsplan.flight.model`, from where the climb-out ends.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcsplan.flight.model import FlownLoiter, FlownWaypoint, default_tracking_model, simulate
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import RawItem
from gcsplan.settings import Autopilot
from gcsplan.units import FloatArray
from gcsplan.wind import Wind, air_velocity_enu

__all__ = ["predict_track"]


def predict_track(items: Sequence[RawItem], frame: LocalFrame, *, start_xy_yaw: tuple[float, float, float],
                  min_turn_radius_m: float, cruise_speed_m_s: float, wind: Wind | None = None,
                  autopilot: Autopilot = Autopilot.ARDUPILOT) -> tuple[FloatArray, float, int]:
    """(track (N, 2) in ``frame``, time step s, index where the goal was passed or -1) of ``items``.

    ``wind`` (true direction, turned into the grid at the frame's origin) flies the model in that wind.

    ``items`` is a whole ArduPilot mission (item 0 home) or PX4 mission (``autopilot`` px4: item 0 is an item,
    the model PX4's); its NAV_WAYPOINTs and closing loiter are flown (after a NAV_TAKEOFF: direct to the first).
    """
    wps: list[FlownWaypoint] = []
    loiter: FlownLoiter | None = None
    after_takeoff = False
    for it in items[1:] if autopilot == Autopilot.ARDUPILOT else items:
        after_takeoff = after_takeoff or it.command == MAV_CMD_NAV_TAKEOFF
        e, n = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
        if it.command == MAV_CMD_NAV_WAYPOINT:
            wps.append(FlownWaypoint(x_m=float(e), y_m=float(n), acceptance_m=float(it.param2)))
        elif it.command == MAV_CMD_NAV_LOITER_UNLIM:
            r = abs(it.param3) or min_turn_radius_m
            loiter = FlownLoiter(x_m=float(e), y_m=float(n), radius_m=r, planned_radius_m=r, ccw=it.param3 < 0)
    if not wps:
        return np.zeros((0, 2)), 0.1, -1
    model = default_tracking_model(autopilot, min_turn_radius_m=min_turn_radius_m, cruise_speed_m_s=cruise_speed_m_s)
    if wind is not None and not wind.calm:
        from_yaw = frame.true_heading_to_grid_yaw_rad(lat_deg=frame.origin_lat_deg, lon_deg=frame.origin_lon_deg,
                                                      heading_deg=wind.from_deg)
        model = model.in_wind(*air_velocity_enu(wind.speed_m_s, from_yaw))
    xy = np.array([[w.x_m, w.y_m] for w in wps])
    length = float(np.hypot(*np.diff(np.vstack([start_xy_yaw[:2], xy]), axis=0).T).sum()) + math.pi * min_turn_radius_m
    flight = simulate(wps, start_xy_yaw=start_xy_yaw, model=model, loiter=loiter, path_length_m=length,
                      crosstrack_first_leg=not (after_takeoff and autopilot == Autopilot.PX4))
    return flight.track_xy_m, flight.time_step_s, flight.goal_index
