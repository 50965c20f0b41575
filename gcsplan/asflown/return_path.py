"""The failsafe return along the mission itself (issue 19, part 3): ``RTL_AUTOLAND 4`` with DO_RETURN_PATH_START.

When no rally point makes every return of a mission with a landing keep the margin (a rally point's onward leg to
the final-approach fix crosses the zones, :mod:`gcsplan.asflown.autoland`), the export marks the route as the
return path: MAV_CMD_DO_RETURN_PATH_START (188) right after NAV_TAKEOFF and ``RTL_AUTOLAND 4``
(``RtlAutoland::DO_RETURN_PATH_START``). On RTL ArduPlane calls ``jump_to_closest_mission_leg``: of the legs between
consecutive navigation items after DO_RETURN_PATH_START it takes the one nearest the aircraft, makes its end the
current item and switches to AUTO (the first leg without cross-track), so the aircraft rejoins the verified route
and flies it on through the landing sequence to the touchdown. Measured in ArduPlane SITL 4.7.0-dev
(``tools/bench_landing.py``'s first scene, RTL at 30 %): "Return path started" at once, the mission flown on from
item 23 to the touchdown 6.8 m from the landing point, minimum clearance 51.4 m against the mission's 51.3 m.

:func:`path_returns` models it from each state: the nearest leg (:func:`rejoin_index`), the flight
(:func:`gcsplan.flight.model.simulate`, direct to the leg's end, then the route's waypoints) for
:data:`REJOIN_TURN_RADII` turn radii, and from there the mission's own simulated track, whose clearance was
verified; the approach is the landing's (verified in :mod:`gcsplan.verify.landing`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from gcsplan.asflown.autoland import (
    MAV_CMD_DO_RETURN_PATH_START,
    MIRROR_TURN_RADII,
    RTL_RETURN_PATH,
    LandingSequence,
    about_turns,
)
from gcsplan.asflown.returns import MissionState, ReturnSample
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, TrackingModel, simulate
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import MissionPackage
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import point_clearances_m, track_clearance
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["MAV_CMD_DO_RETURN_PATH_START", "REJOIN_TURN_RADII", "RTL_CAPTURE_S", "RTL_RETURN_PATH", "ReturnPath",
           "path_points_of", "path_returns", "rejoin_index", "with_return_path"]

#: the rejoin is simulated for this many turn radii of flight, then the mission's own track is the return
REJOIN_TURN_RADII = 12.0
#: RTL may fly its own turn towards home this long before the jump to the mission (measured in SITL: a 49 deg turn
#: towards home before the rejoin in 1 of 60 returns of ``tools/bench_landing.py``), so it is flown both ways
RTL_CAPTURE_S = 2.0
_MAV_CMD_NAV_LAND = 21
_MAV_CMD_DO_LAND_START = 189
_MAV_FRAME_MISSION = 2


def with_return_path(pkg: MissionPackage) -> MissionPackage:
    """``pkg`` with DO_RETURN_PATH_START right after its NAV_TAKEOFF (the items after it renumbered)."""
    items = list(pkg.items)
    k = next((i for i, it in enumerate(items) if it.command == MAV_CMD_NAV_TAKEOFF), 0)
    start = replace(items[k], command=MAV_CMD_DO_RETURN_PATH_START, frame=_MAV_FRAME_MISSION, x=0, y=0, z=0.0,
                    param1=0.0, param2=0.0, param3=0.0, param4=0.0, current=0)
    items = [*items[:k + 1], start, *items[k + 1:]]
    return replace(pkg, items=tuple(replace(it, seq=n) for n, it in enumerate(items)))


@dataclass(frozen=True, slots=True, kw_only=True)
class ReturnPath:
    """The navigation points a return along the mission flies through (local metres): the route's waypoints after
    DO_RETURN_PATH_START, then the landing sequence's to NAV_LAND; RTL rejoins one of the first ``rejoin_count``
    (``distance_to_mission_leg`` stops at DO_LAND_START)."""

    points_xy_m: tuple[tuple[float, float], ...]
    rejoin_count: int


def path_points_of(pkg: MissionPackage, frame: LocalFrame) -> ReturnPath:
    """The return path of a package: the waypoints after the take-off (after DO_RETURN_PATH_START when there is
    one) to NAV_LAND, the legs before DO_LAND_START the ones RTL may rejoin."""
    items = list(pkg.items)
    k = next((i for i, it in enumerate(items) if it.command == MAV_CMD_DO_RETURN_PATH_START), None)
    if k is None:
        k = next((i for i, it in enumerate(items) if it.command == MAV_CMD_NAV_TAKEOFF), 0)
    out: list[tuple[float, float]] = []
    rejoin = -1
    for it in items[k + 1:]:
        if it.command == _MAV_CMD_DO_LAND_START and rejoin < 0:
            rejoin = len(out)
        if it.command in (MAV_CMD_NAV_WAYPOINT, _MAV_CMD_NAV_LAND):
            x, y = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
            out.append((float(x), float(y)))
    return ReturnPath(points_xy_m=tuple(out), rejoin_count=len(out) if rejoin < 0 else rejoin)


def rejoin_index(x_m: float, y_m: float, points: Sequence[tuple[float, float]]) -> int:
    """The index of the end of the leg (between consecutive ``points``) nearest (x, y): the item RTL rejoins."""
    p = np.asarray(points, dtype=np.float64)
    a, b = p[:-1], p[1:]
    d = b - a
    ll = np.maximum((d ** 2).sum(axis=1), 1e-9)
    t = np.clip(((x_m - a[:, 0]) * d[:, 0] + (y_m - a[:, 1]) * d[:, 1]) / ll, 0.0, 1.0)
    dist = np.hypot(a[:, 0] + t * d[:, 0] - x_m, a[:, 1] + t * d[:, 1] - y_m)
    return int(np.argmin(dist)) + 1


def _captured(st: MissionState, home_xy_m: tuple[float, float], model: TrackingModel, loiter_radius_m: float
              ) -> MissionState:
    """The state after :data:`RTL_CAPTURE_S` of RTL's own loiter capture towards home (before the jump)."""
    loiter = FlownLoiter(x_m=home_xy_m[0], y_m=home_xy_m[1], radius_m=loiter_radius_m,
                         planned_radius_m=loiter_radius_m, ccw=False)
    fl = simulate((), start_xy_yaw=(st.x_m, st.y_m, st.yaw_rad), model=model, loiter=loiter,
                  path_length_m=RTL_CAPTURE_S * model.speed_m_s, crosstrack_first_leg=False,
                  start_roll_deg=st.roll_deg, duration_s=RTL_CAPTURE_S)
    x, y = fl.track_xy_m[-1]
    return MissionState(along_m=st.along_m, x_m=float(x), y_m=float(y), yaw_rad=float(fl.yaw_rad[-1]),
                        roll_deg=float(fl.roll_deg[-1]))


def path_returns(states: Sequence[MissionState], *, mission_xy_m: FloatArray, path: ReturnPath,
                 model: TrackingModel, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                 keep_tracks: bool = False, home_xy_m: tuple[float, float] | None = None,
                 loiter_radius_m: float = 80.0) -> list[ReturnSample]:
    """The return from each state along the mission (module doc); ``target`` is the index of the rejoined point.

    ``track_xy_m`` of a sample is the simulated rejoin, and with ``keep_tracks`` the mission's own track after it.
    With ``home_xy_m`` each return is also flown with :data:`RTL_CAPTURE_S` of RTL's turn towards home first,
    and its clearance is the lesser of the two.
    """
    if home_xy_m is not None:
        now = path_returns(states, mission_xy_m=mission_xy_m, path=path, model=model, zones=zones,
                           polygons=polygons, keep_tracks=keep_tracks)
        late = path_returns([_captured(s, home_xy_m, model, loiter_radius_m) for s in states],
                            mission_xy_m=mission_xy_m, path=path, model=model, zones=zones, polygons=polygons)
        return [a if a.min_clearance_m <= b.min_clearance_m else replace(a, min_clearance_m=b.min_clearance_m,
                                                                         zone=b.zone, at_xy_m=b.at_xy_m)
                for a, b in zip(now, late, strict=True)]
    xy = np.asarray(mission_xy_m, dtype=np.float64)
    names = [z.name for z in zones] + [p.name for p in polygons]
    if zones or polygons:
        clr = point_clearances_m(xy[:, 0], xy[:, 1], zones, polygons)
        j = np.argmin(clr, axis=1)
        c = clr[np.arange(clr.shape[0]), j]
        # the least clearance of the mission's own track from each sample on (and where)
        rev = np.minimum.accumulate(c[::-1])[::-1]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    reach = REJOIN_TURN_RADII * model.turn_radius_m
    out: list[ReturnSample] = []
    points = path.points_xy_m
    route = points[:max(2, path.rejoin_count)]
    for st in states:
        k = rejoin_index(st.x_m, st.y_m, route)
        wps = [FlownWaypoint(x_m=px, y_m=py) for px, py in points[k:]]
        fl = simulate(wps, start_xy_yaw=(st.x_m, st.y_m, st.yaw_rad), model=model, loiter=None,
                      path_length_m=reach, crosstrack_first_leg=False, start_roll_deg=st.roll_deg,
                      duration_s=reach / model.speed_m_s)
        head = fl.track_xy_m
        if not (zones or polygons):
            out.append(ReturnSample(state=st, target=k, min_clearance_m=math.inf, zone="", at_xy_m=(math.nan, math.nan),
                                    track_xy_m=head))
            continue
        if keep_tracks:
            e = fl.track_xy_m[-1]
            i0 = min(int(np.searchsorted(along, st.along_m)), xy.shape[0] - 1)
            i = i0 + int(np.argmin(np.hypot(xy[i0:, 0] - e[0], xy[i0:, 1] - e[1])))
            head = np.vstack([head, xy[i:]])
        # an about-turn onto the rejoined leg (a waypoint behind) goes either way: fly it mirrored too
        seq = LandingSequence(spiral=None, points_xy_m=tuple(points[k:k + 3]), entry_alt_m=0.0)
        mirrored = about_turns(fl.track_xy_m, (st.x_m, st.y_m, st.yaw_rad), seq,
                               MIRROR_TURN_RADII * model.turn_radius_m)
        pts_c = np.vstack([head, *mirrored]) if mirrored else head
        best = track_clearance(pts_c, zones, polygons)
        # the mission's own track from where the rejoin ended
        end = fl.track_xy_m[-1]
        i0 = min(int(np.searchsorted(along, st.along_m)), xy.shape[0] - 1)
        i = i0 + int(np.argmin(np.hypot(xy[i0:, 0] - end[0], xy[i0:, 1] - end[1])))
        if float(rev[i]) < best[0]:
            m = int(np.argmin(c[i:])) + i
            best = (float(c[m]), names[int(j[m])], (float(xy[m, 0]), float(xy[m, 1])))
        out.append(ReturnSample(state=st, target=k, min_clearance_m=best[0], zone=best[1], at_xy_m=best[2],
                                track_xy_m=head))
    return out
