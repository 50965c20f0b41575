"""Rally points of an exported mission (issue 19, part 3): planned from the as-flown track, added to the package.

:func:`export_returns` runs :func:`gcsplan.asflown.rally.plan_returns` on the export's simulated flight (ArduPilot
profile: ArduPlane's RTL; px4 profile: PX4's Return, :mod:`gcsplan.asflown.px4_returns`; ``export.rally: check``
models and reports the returns without rally points, ``off``, the default, skips them);
:func:`with_rally` puts the points into the package as mission_type RALLY items (MAV_CMD_NAV_RALLY_POINT,
relative altitude = the mission's altitude for ArduPilot, 0 for PX4 — PX4 takes a safe point's altitude as the
ground there and returns ``RTL_RETURN_ALT`` above it, so a point at the mission's altitude would make it climb
100 m circling the failsafe point first — whole metres as ArduPilot stores them), which the ``.plan``
writer turns into ``rallyPoints`` and the upload sends and reads back. A mission whose stock returns all keep
the margin gets none: its files are what they were. A mission with a landing returns with ``RTL_AUTOLAND 1``
(the landing sequence after the loiter); when its rally points still leave returns that miss the margin and the
return along the mission (``RTL_AUTOLAND 4``, :mod:`gcsplan.asflown.return_path`) keeps more, the package gets
DO_RETURN_PATH_START instead of rally points.
"""

from __future__ import annotations

from dataclasses import replace

from gcsplan.asflown.autoland import RTL_RETURN_PATH, RTL_THEN_LAND, landing_sequence_of
from gcsplan.asflown.build import BuiltMission, polygons_of, zones_of
from gcsplan.asflown.px4_returns import Px4ReturnParams, px4_return_params, px4_rule
from gcsplan.asflown.rally import ReturnPlan, path_plan, plan_returns, summarise
from gcsplan.asflown.return_path import path_points_of, with_return_path
from gcsplan.asflown.returns import ReturnParams
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_FRAME_GLOBAL_RELATIVE_ALT
from gcsplan.mavlink.items import MISSION_TYPE_RALLY, MissionPackage, RawItem
from gcsplan.mission.export_options import ExportOptions
from gcsplan.result import PlanResult
from gcsplan.settings import Autopilot
from gcsplan.units import deg_to_deg_e7

__all__ = ["MAV_CMD_NAV_RALLY_POINT", "ReturnPlan", "export_returns", "mission_landing_path", "rally_items",
           "summarise", "with_rally"]

MAV_CMD_NAV_RALLY_POINT = 5100


def rally_items(points: list[tuple[float, float]], altitude_m: float) -> tuple[RawItem, ...]:
    """(lat, lon) points as mission_type RALLY items at ``altitude_m`` above home (whole metres)."""
    return tuple(RawItem(seq=k, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, command=MAV_CMD_NAV_RALLY_POINT, autocontinue=0,
                         x=deg_to_deg_e7(lat), y=deg_to_deg_e7(lon), z=float(round(altitude_m)),
                         mission_type=MISSION_TYPE_RALLY) for k, (lat, lon) in enumerate(points))


def export_returns(result: PlanResult, built: BuiltMission, opts: ExportOptions) -> ReturnPlan | None:
    """The failsafe returns of the built mission and its rally points (None: not an ArduPilot or PX4 build)."""
    if (built.profile.name not in (Autopilot.ARDUPILOT, Autopilot.PX4) or result.trajectory is None
            or opts.rally == "off"):
        return None
    pkg = built.package
    frame = result.frame
    hx, hy = frame.to_local(lat_deg=pkg.home_lat_deg, lon_deg=pkg.home_lon_deg)
    flight = built.report.flight
    end = flight.goal_index if flight.reached_goal else flight.track_xy_m.shape[0]
    track = flight.track_xy_m[:end]
    if built.profile.name == Autopilot.PX4:
        px4 = px4_return_params(mission_altitude_m=result.mission.altitude_m, rally_altitude_m=0.0,
                                model=built.model)
        return plan_returns(track, model=built.model, zones=zones_of(result), polygons=polygons_of(result),
                            margin_m=result.mission.safety_margin_m, home_xy_m=(float(hx), float(hy)),
                            params=px4, place=opts.rally == "auto",
                            min_turn_radius_m=result.mission.aircraft.min_turn_radius_m,
                            rule=px4_rule(mission_landing_path(pkg, frame)))
    landing = landing_sequence_of(pkg, frame)  # a mission with a landing returns with RTL_AUTOLAND 1
    params = ReturnParams(loiter_radius_m=built.model.wp_loiter_radius_m,
                          autoland=RTL_THEN_LAND if landing is not None else 0)
    plan = plan_returns(track, model=built.model, zones=zones_of(result), polygons=polygons_of(result),
                        margin_m=result.mission.safety_margin_m, home_xy_m=(float(hx), float(hy)), params=params,
                        place=opts.rally == "auto", min_turn_radius_m=result.mission.aircraft.min_turn_radius_m,
                        landing=landing)
    if landing is None or opts.rally != "auto" or plan.planned_clear == len(plan.planned):
        return plan
    # rally points leave returns that miss the margin: return along the mission instead, when that keeps more
    path = path_plan(plan, track, path_points_of(pkg, frame), model=built.model, zones=zones_of(result),
                     polygons=polygons_of(result))
    return path if path.planned_clear > plan.planned_clear else plan


def mission_landing_path(pkg: MissionPackage, frame: LocalFrame) -> tuple[tuple[float, float], ...]:
    """The local positions of a mission's landing from DO_LAND_START to NAV_LAND (PX4's "mission landing"); empty
    without a DO_LAND_START or a NAV_LAND after it."""
    from gcsplan.mavlink.landing import MAV_CMD_DO_LAND_START, MAV_CMD_NAV_LAND

    start = next((k for k, it in enumerate(pkg.items) if it.command == MAV_CMD_DO_LAND_START), None)
    if start is None:
        return ()
    out: list[tuple[float, float]] = []
    for it in pkg.items[start + 1:]:
        if it.command in _POSITION_COMMANDS:
            x, y = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
            out.append((float(x), float(y)))
        if it.command == MAV_CMD_NAV_LAND:
            return tuple(out)
    return ()


#: NAV_WAYPOINT, LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, NAV_LAND, LOITER_TO_ALT: items with a position
_POSITION_COMMANDS = frozenset((16, 17, 18, 19, 21, 31))


def with_rally(pkg: MissionPackage, plan: ReturnPlan | None, frame: LocalFrame, altitude_m: float) -> MissionPackage:
    """``pkg`` with the plan's rally points (for PX4 at the ground: module doc), or DO_RETURN_PATH_START for a
    return along the mission (unchanged when the plan has neither)."""
    if plan is not None and plan.params.autoland == RTL_RETURN_PATH:
        return with_return_path(pkg)
    if plan is None or not plan.rally_xy_m:
        return pkg
    if pkg.profile == Autopilot.PX4 and isinstance(plan.params, Px4ReturnParams):
        altitude_m = plan.params.rally_altitude_m
    pts = []
    for x, y in plan.rally_xy_m:
        lat, lon = frame.to_geodetic(x, y)
        pts.append((float(lat), float(lon)))
    return replace(pkg, rally=rally_items(pts, altitude_m))
