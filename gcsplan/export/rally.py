"""Rally points of an exported mission (issue 19, part 3): planned from the as-flown track, added to the package.

:func:`export_returns` runs :func:`gcsplan.asflown.rally.plan_returns` on the export's simulated flight (ArduPilot
profile; ``export.rally: check`` models and reports the returns without rally points, ``off``, the default,
skips them);
:func:`with_rally` puts the points into the package as mission_type RALLY items (MAV_CMD_NAV_RALLY_POINT,
relative altitude = the mission's altitude, whole metres as ArduPilot stores them), which the ``.plan``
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

__all__ = ["MAV_CMD_NAV_RALLY_POINT", "ReturnPlan", "export_returns", "rally_items", "summarise", "with_rally"]

MAV_CMD_NAV_RALLY_POINT = 5100


def rally_items(points: list[tuple[float, float]], altitude_m: float) -> tuple[RawItem, ...]:
    """(lat, lon) points as mission_type RALLY items at ``altitude_m`` above home (whole metres)."""
    return tuple(RawItem(seq=k, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, command=MAV_CMD_NAV_RALLY_POINT, autocontinue=0,
                         x=deg_to_deg_e7(lat), y=deg_to_deg_e7(lon), z=float(round(altitude_m)),
                         mission_type=MISSION_TYPE_RALLY) for k, (lat, lon) in enumerate(points))


def export_returns(result: PlanResult, built: BuiltMission, opts: ExportOptions) -> ReturnPlan | None:
    """The failsafe returns of the built mission and its rally points (None: not an ArduPilot build)."""
    if built.profile.name != Autopilot.ARDUPILOT or result.trajectory is None or opts.rally == "off":
        return None
    pkg = built.package
    frame = result.frame
    hx, hy = frame.to_local(lat_deg=pkg.home_lat_deg, lon_deg=pkg.home_lon_deg)
    flight = built.report.flight
    end = flight.goal_index if flight.reached_goal else flight.track_xy_m.shape[0]
    landing = landing_sequence_of(pkg, frame)  # a mission with a landing returns with RTL_AUTOLAND 1
    params = ReturnParams(loiter_radius_m=built.model.wp_loiter_radius_m,
                          autoland=RTL_THEN_LAND if landing is not None else 0)
    track = flight.track_xy_m[:end]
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


def with_rally(pkg: MissionPackage, plan: ReturnPlan | None, frame: LocalFrame, altitude_m: float) -> MissionPackage:
    """``pkg`` with the plan's rally points, or DO_RETURN_PATH_START for a return along the mission (unchanged when
    the plan has neither)."""
    if plan is not None and plan.params.autoland == RTL_RETURN_PATH:
        return with_return_path(pkg)
    if plan is None or not plan.rally_xy_m:
        return pkg
    pts = []
    for x, y in plan.rally_xy_m:
        lat, lon = frame.to_geodetic(x, y)
        pts.append((float(lat), float(lon)))
    return replace(pkg, rally=rally_items(pts, altitude_m))
