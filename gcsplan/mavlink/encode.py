"""Encode waypoints as MISSION_ITEM_INTs for one profile, and decode what the vehicle will hold.

:meth:`MissionEncoder.encode` writes the optional home placeholder, the optional take-off, one NAV_WAYPOINT
per resampled waypoint and the final LOITER_UNLIM (positions as degE7 integers; altitudes and carried
non-navigation items of a route: :mod:`gcsplan.mavlink.route_items`), plus one fence
item per circular zone and per polygon vertex. What the vehicle stores of them, read back
into the local plane for the flight model, is :mod:`gcsplan.flight.stored` (the encoder knows nothing of
flights).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gcsplan.mavlink.definitions import (
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
)
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.mavlink.profiles import AutopilotProfile, FinalLoiter
from gcsplan.mavlink.route_items import carried_raw_item, route_encoding
from gcsplan.mission import Mission
from gcsplan.mission.export_options import ExportOptions
from gcsplan.result import PlanResult
from gcsplan.units import deg_e7_to_deg, deg_to_deg_e7
from gcsplan.waypoints.resample import MissionWaypoint

#: the acceptance radius (m) of the goal waypoint where a profile honours one: reach the goal itself
GOAL_ACCEPTANCE_M = 1.0


def geodetic(result: PlanResult, x_m: float, y_m: float) -> tuple[float, float]:
    """(lat_deg, lon_deg) of a point of the plan's local plane."""
    lat, lon = result.frame.to_geodetic(x_m, y_m)
    return float(lat), float(lon)


def local(result: PlanResult, item: RawItem) -> tuple[float, float]:
    """(east_m, north_m) of a mission item's degE7 position in the plan's local plane."""
    e, n = result.frame.to_local(lat_deg=deg_e7_to_deg(item.x), lon_deg=deg_e7_to_deg(item.y))
    return float(e), float(n)


def fence_items(mission: Mission) -> tuple[RawItem, ...]:
    """One exclusion circle per zone (true radius), then one polygon vertex item per polygon vertex.

    A polygon's vertex items carry ``param1`` = its vertex count (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION).
    """
    fence = tuple(
        RawItem(seq=j, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, autocontinue=0,
                param1=float(z.radius_m), x=deg_to_deg_e7(z.lat_deg), y=deg_to_deg_e7(z.lon_deg), z=0.0,
                mission_type=MISSION_TYPE_FENCE)
        for j, z in enumerate(mission.zones)
    )
    poly_items: list[RawItem] = []
    for poly in mission.polygons:
        for lat, lon in poly.vertices_deg:
            poly_items.append(RawItem(
                seq=len(fence) + len(poly_items), frame=MAV_FRAME_GLOBAL,
                command=MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, autocontinue=0,
                param1=float(len(poly.vertices_deg)), x=deg_to_deg_e7(lat), y=deg_to_deg_e7(lon), z=0.0,
                mission_type=MISSION_TYPE_FENCE))
    return fence + tuple(poly_items)


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionEncoder:
    """Everything that stays fixed while waypoints are repaired: the plan, the profile, the loiter.

    ``takeoff_end_xy_m`` is where the climb-out of an optional NAV_TAKEOFF ends (local plane).
    """

    result: PlanResult
    profile: AutopilotProfile
    options: ExportOptions
    loiter: FinalLoiter
    takeoff_end_xy_m: tuple[float, float] | None

    def encode(self, waypoints: Sequence[MissionWaypoint]) -> MissionPackage:
        """MISSION_ITEM_INTs (and fence items) for the profile; positions as degE7 integers."""
        result, profile, options, loiter = self.result, self.profile, self.options, self.loiter
        m = result.mission
        alt = round(m.altitude_m, 3)
        route = route_encoding(result)  # route points' own altitudes and carried items (None: neither)
        after = route.items_after(waypoints) if route is not None else {}
        frame = profile.waypoint_frame
        items: list[RawItem] = []

        def add(*, lat_deg: float, lon_deg: float, **kw: Any) -> None:
            items.append(RawItem(seq=len(items), current=1 if not items else 0, x=deg_to_deg_e7(lat_deg),
                                 y=deg_to_deg_e7(lon_deg), **kw))

        if profile.has_home_item:
            add(frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, lat_deg=m.start.lat_deg,
                lon_deg=m.start.lon_deg, z=round(options.home_altitude_amsl_m, 3))
        if self.takeoff_end_xy_m is not None:
            lat, lon = geodetic(result, *self.takeoff_end_xy_m)
            runway_heading = None if m.runway is None else m.runway.heading_deg
            t1, t2, t3, t4 = profile.takeoff_params(pitch_deg=options.takeoff_pitch_deg,
                                                    runway_heading_deg=runway_heading)
            add(frame=frame, command=MAV_CMD_NAV_TAKEOFF, param1=t1, param2=t2, param3=t3, param4=t4, lat_deg=lat,
                lon_deg=lon, z=alt if route is None else route.altitude_m(0.0))
        for j, w in enumerate(waypoints):
            antic = GOAL_ACCEPTANCE_M if w.role == "goal" else w.anticipation_m
            p1, p2, p3, p4 = profile.waypoint_params(anticipation_m=antic, pass_radius_m=w.pass_radius_m,
                                                     acceptance_m=options.acceptance_radius_m)
            add(frame=frame, command=MAV_CMD_NAV_WAYPOINT, param1=p1, param2=p2, param3=p3, param4=p4,
                lat_deg=w.lat_deg, lon_deg=w.lon_deg, z=alt if route is None else route.altitude_m(w.s_m))
            items += [carried_raw_item(c, len(items) + k) for k, c in enumerate(after.get(j, ()))]
        lat, lon = geodetic(result, loiter.x_m, loiter.y_m)
        add(frame=frame, command=MAV_CMD_NAV_LOITER_UNLIM, param3=loiter.encoded.param, lat_deg=lat, lon_deg=lon,
            z=alt if route is None else route.altitude_m(math.inf))
        return MissionPackage(
            profile=profile.name, items=tuple(items), fence=fence_items(m), home_lat_deg=m.start.lat_deg,
            home_lon_deg=m.start.lon_deg, home_alt_m=options.home_altitude_amsl_m,
            cruise_speed_m_s=m.aircraft.cruise_speed_m_s, name=m.name,
        )
