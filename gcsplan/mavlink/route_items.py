"""What the route points add to an exported mission: their own altitudes, carried items, the via-point check.

- :func:`route_encoding` (used by :meth:`gcsplan.mavlink.encode.MissionEncoder.encode`): when a route point
  (start, via point, goal) has its own altitude (``alt_m``), each mission item's altitude follows the route:
  between consecutive route points it changes linearly with the distance along the path (what the
  autopilot does between items at different altitudes), the start and goal at their own; points without
  their own altitude fly at the mission's ``altitude_m``. The take-off climbs to the start's altitude and
  the closing loiter flies at the goal's. The non-navigation items of a repaired QGC plan
  (:class:`~gcsplan.mission.route.CarriedItem`) go in just after the mission waypoint nearest, along the
  path, to the route point they follow (ties: the later waypoint), with their params unchanged. A mission
  with neither encodes exactly as before.
- :func:`via_misses`: how close the simulated flight passes each via point; a via point with
  ``pass_within_m`` must be passed within it, one passed exactly within the tolerance the goal is passed
  with (``export.goal_tolerance_m``, default 0.1 R_min): the planned path passes through the point, but
  ArduPlane's L1 tracking overshoots the exit of tight turns by up to about 0.1 R_min (the model's
  ``asflown_max_cross_track_m`` is 18.7 m at R_min 150 m on ``missions/uav-route.yaml``), which the
  resampling's cross-track tolerance (1.5 m there) does not cover.
  A miss beyond the tolerance is a warning, not a refusal: the clearance to the zones is judged (and
  refused) on its own, a re-plan (which only widens zones) cannot bring the flight closer to a point, and
  the miss is measured on the calibrated model, whose own error is inside the tolerance.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.mavlink.asflown import FlightReport
from gcsplan.mavlink.items import RawItem
from gcsplan.mavlink.resample import MissionWaypoint
from gcsplan.mission.route import CarriedItem
from gcsplan.result import PlanResult
from gcsplan.units import format_length_m


def route_stations_m(result: PlanResult) -> list[float]:
    """Distance along the planned path (m) at each route point: 0 at the start, the legs' lengths summed."""
    assert result.trajectory is not None
    legs = result.metrics.get("route_legs")
    if not isinstance(legs, list) or not legs:
        return [0.0, result.trajectory.length_m]
    return [0.0, *itertools.accumulate(float(leg["length_m"]) for leg in legs)]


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


@dataclass(frozen=True, slots=True, kw_only=True)
class ViaMiss:
    """How the simulated flight passes one via point (the end of leg ``leg``)."""

    leg: int
    label: str
    miss_m: float
    tolerance_m: float

    @property
    def ok(self) -> bool:
        """True when the flight passes within the tolerance."""
        return self.miss_m <= self.tolerance_m


def _polyline_distance_m(track: np.ndarray, x: float, y: float) -> float:
    if track.shape[0] == 1:
        return float(math.hypot(track[0, 0] - x, track[0, 1] - y))
    a, b = track[:-1], track[1:]
    d = b - a
    ll = (d * d).sum(axis=1)
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return float(np.hypot(a[:, 0] + t * d[:, 0] - x, a[:, 1] + t * d[:, 1] - y).min())


def via_misses(result: PlanResult, flight: FlightReport, exact_tolerance_m: float) -> tuple[ViaMiss, ...]:
    """The simulated flight's closest pass to each via point (up to the goal) and its tolerance."""
    m = result.mission
    if not m.via or flight.track_xy_m.shape[0] == 0:
        return ()
    end = flight.goal_index if flight.reached_goal and flight.goal_index > 0 else flight.track_xy_m.shape[0]
    track = np.asarray(flight.track_xy_m[:end], dtype=np.float64)
    e, n = result.frame.to_local(lat_deg=np.array([v.lat_deg for v in m.via]),
                                 lon_deg=np.array([v.lon_deg for v in m.via]))
    out = []
    for i, v in enumerate(m.via):
        tol = v.pass_within_m if v.pass_within_m > 0 else exact_tolerance_m
        out.append(ViaMiss(leg=i + 1, label=f"via[{i}]", miss_m=_polyline_distance_m(track, float(e[i]), float(n[i])),
                           tolerance_m=tol))
    return tuple(out)


def via_warnings(misses: Sequence[ViaMiss], scale_m: float) -> list[str]:
    """One warning per via point the simulated flight passes farther from than its tolerance."""
    return [f"simulated flight: passes {m.label} (the end of leg {m.leg}) {format_length_m(m.miss_m, scale_m)} "
            f"away, more than the {format_length_m(m.tolerance_m, scale_m)} allowed" for m in misses if not m.ok]


def via_metrics(misses: Sequence[ViaMiss]) -> dict[str, list[dict[str, object]]]:
    """``asflown_via_miss_m``: one entry per via point (the end of legs 1 .. n-1); empty without via points."""
    if not misses:
        return {}
    return {"asflown_via_miss_m": [{"leg": m.leg, "to": m.label, "miss_m": m.miss_m, "tolerance_m": m.tolerance_m,
                                    "ok": m.ok} for m in misses]}
