"""What the route points add to an exported mission: their own altitudes and carried items.

- :func:`route_encoding` (used by :meth:`gcsplan.mavlink.encode.MissionEncoder.encode`): when a route point
  (start, via point, goal) has its own altitude (``alt_m``), each mission item's altitude follows the route:
  between consecutive route points it changes linearly with the distance along the path (what the
  autopilot does between items at different altitudes), the start and goal at their own; points without
  their own altitude fly at the mission's ``altitude_m``. The take-off climbs to the start's altitude and
  the closing loiter flies at the goal's. The non-navigation items of a repaired QGC plan
  (:class:`~gcsplan.mission.route.CarriedItem`) go in just after the mission waypoint nearest, along the
  path, to the route point they follow (ties: the later waypoint), with their params unchanged. A mission
  with neither encodes exactly as before.

How the simulated flight passes the via points is :mod:`gcsplan.asflown.via`.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from gcsplan.mavlink.items import RawItem
from gcsplan.mission.route import CarriedItem
from gcsplan.result import PlanResult
from gcsplan.waypoints.resample import MissionWaypoint


def route_stations_m(result: PlanResult) -> list[float]:
    """Distance along the planned path (m) at each route point: 0 at the start, the legs' lengths summed."""
    assert result.trajectory is not None
    legs = result.metrics.route_legs
    if not legs:
        return [0.0, result.trajectory.length_m]
    lengths = [leg.solved.length_m if leg.solved is not None else None for leg in legs]
    return [0.0, *itertools.accumulate(float(v) if v is not None else math.nan for v in lengths)]


def route_altitudes_m(result: PlanResult) -> list[float] | None:
    """Each route point's altitude (m relative to home), or None when none has its own (one altitude)."""
    m = result.mission
    own = [m.start.alt_m, *(v.alt_m for v in m.via), m.goal.alt_m]
    if all(a is None for a in own):
        return None
    return [m.altitude_m if a is None else a for a in own]


@dataclass(frozen=True, slots=True, kw_only=True)
class RouteEncoding:
    """Route points along the path: their stations, altitudes (None: the mission's) and carried items."""

    stations_m: tuple[float, ...]
    altitudes_m: tuple[float, ...] | None
    carried: tuple[CarriedItem, ...]
    default_altitude_m: float

    def altitude_m(self, s_m: float) -> float:
        """The altitude at distance ``s_m`` along the path (clamped to the start and goal), rounded to mm."""
        if self.altitudes_m is None:
            return round(self.default_altitude_m, 3)
        st, alt = self.stations_m, self.altitudes_m
        k = min(max(bisect.bisect_right(st, s_m) - 1, 0), len(st) - 2)
        span = st[k + 1] - st[k]
        f = 0.0 if span <= 0 else min(1.0, max(0.0, (s_m - st[k]) / span))
        return round(alt[k] + f * (alt[k + 1] - alt[k]), 3)

    def items_after(self, waypoints: Sequence[MissionWaypoint]) -> dict[int, list[CarriedItem]]:
        """Waypoint index -> the carried items that follow it (in input order)."""
        out: dict[int, list[CarriedItem]] = {}
        route = [j for j, w in enumerate(waypoints) if w.role != "loiter_entry"]
        if not route:
            return out
        for c in self.carried:
            s = self.stations_m[min(c.point, len(self.stations_m) - 1)]
            j = min(reversed(route), key=lambda i: abs(waypoints[i].s_m - s))
            out.setdefault(j, []).append(c)
        return out


def route_encoding(result: PlanResult) -> RouteEncoding | None:
    """The route's altitudes and carried items for the encoder; None when the mission has neither."""
    alts = route_altitudes_m(result)
    carried = result.mission.carried_items
    if alts is None and not carried:
        return None
    return RouteEncoding(stations_m=tuple(route_stations_m(result)), altitudes_m=None if alts is None else tuple(alts),
                         carried=carried, default_altitude_m=result.mission.altitude_m)


def carried_raw_item(c: CarriedItem, seq: int) -> RawItem:
    """The MISSION_ITEM_INT of a carried item at position ``seq``: its own command, frame and params."""
    p1, p2, p3, p4 = c.params
    return RawItem(seq=seq, frame=c.frame, command=c.command, autocontinue=c.autocontinue, param1=p1, param2=p2,
                   param3=p3, param4=p4, x=c.x, y=c.y, z=c.z)
