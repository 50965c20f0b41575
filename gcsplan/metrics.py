"""The measures every stage hands the next: frozen, typed records, serialised only by the writers.

A plan's :class:`PlanMetrics` gathers one record per stage that measured something:

- :class:`SearchStats` - the search (nodes, the straight line, planning time): always there;
- :class:`PathMeasures` and :class:`Clearances` - the solved, verified trajectory (lengths, exact
  clearances by zone, curvature, goal errors);
- :class:`RouteLeg` - one per leg of a route through via points;
- :class:`WindMeasures` - the wind in the local plane and, for a solved path, its flight in the wind;
- :class:`Timings` - verification and whole-plan wall times;
- :class:`ExportStats` (with :class:`ViaMiss`) - the exported mission and how it flies as simulated;
- :class:`Replans` - re-planning for the as-flown margin; ``infeasible_zones_m`` - the zones that made the
  mission infeasible as flown.

:meth:`PlanMetrics.as_dict` is the ``metrics`` block of ``trajectory.json`` (docs/export.md names its keys):
the one place the records become string keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchStats:
    """What the search did. ``straight_line_m`` is start to goal (through the via points for a route)."""

    straight_line_m: float
    expanded_nodes: int
    generated_nodes: int
    open_size_at_end: int
    planning_time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PathMeasures:
    """Lengths and composition of a solved trajectory (``flight_time_s`` in the wind when there is one)."""

    length_m: float
    polyline_length_m: float
    flight_time_s: float
    length_over_straight: float
    search_length_m: float
    dubins_length_m: float
    dubins_word: str
    n_primitives: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Clearances:
    """The independent verifier's exact measures of a trajectory."""

    min_clearance_m: float
    min_clearance_at_m: float
    min_clearance_zone: str
    zone_min_clearance_m: Mapping[str, float]
    zone_min_clearance_at_m: Mapping[str, float]
    zone_pass_side: Mapping[str, str]
    max_abs_curvature_1pm: float
    max_curvature_ratio: float
    goal_position_error_m: float
    goal_yaw_error_rad: float
    verified: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class LegResult:
    """A solved leg of a route: its length, clearance and where it ended."""

    length_m: float | None
    min_clearance_m: float | None
    min_clearance_zone: str
    end_heading_deg: float
    end_offset_m: float | None
    expanded_nodes: int


@dataclass(frozen=True, slots=True, kw_only=True)
class RouteLeg:
    """One leg of a route (``leg`` counts from 1); ``solved`` only when the leg was planned."""

    leg: int
    from_label: str
    to_label: str
    straight_line_m: float | None
    searches: int
    status: str
    solved: LegResult | None = None

    def as_dict(self) -> dict[str, Any]:
        """The leg's entry of ``route_legs`` in ``trajectory.json``."""
        row: dict[str, Any] = {"leg": self.leg, "from": self.from_label, "to": self.to_label,
                               "straight_line_m": self.straight_line_m, "searches": self.searches,
                               "status": self.status}
        if self.solved is not None:
            s = self.solved
            row.update({"length_m": s.length_m, "min_clearance_m": s.min_clearance_m,
                        "min_clearance_zone": s.min_clearance_zone, "end_heading_deg": s.end_heading_deg,
                        "end_offset_m": s.end_offset_m, "expanded_nodes": s.expanded_nodes})
        return row


@dataclass(frozen=True, slots=True, kw_only=True)
class WindInFlight:
    """A solved path flown in the wind: still-air time and the worst ground-curvature ratio (None: none)."""

    still_air_flight_time_s: float
    wind_curvature_ratio_max: float | None


@dataclass(frozen=True, slots=True, kw_only=True)
class WindMeasures:
    """The mission's steady wind in the local plane and the turn radius planned for it."""

    wind_speed_m_s: float
    wind_from_deg: float
    wind_east_m_s: float
    wind_north_m_s: float
    planning_radius_m: float
    in_flight: WindInFlight | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Timings:
    """Measured wall times (the only fields that differ between runs of the same mission)."""

    verify_time_s: float
    total_time_s: float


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


@dataclass(frozen=True, slots=True, kw_only=True)
class ExportStats:
    """The exported mission for one profile and how the flight model flies it."""

    export_autopilot: str
    mission_items: int
    mission_items_by_profile: Mapping[str, int | None]
    mission_waypoints: int
    resample_tolerance_m: float
    flat_map_tolerance_m: float
    asflown_leg_min_clearance_m: float
    asflown_leg_min_clearance_zone: str
    asflown_sim_min_clearance_m: float
    asflown_sim_min_clearance_zone: str
    asflown_max_cross_track_m: float
    asflown_goal_miss_m: float
    asflown_goal_heading_error_deg: float
    asflown_repairs: int
    asflown_max_repair_shift_m: float
    asflown_buffer_m: float
    asflown_unmodified_min_clearance_m: float
    exported_length_m: float
    asflown_length_m: float
    final_loiter_radius_m: float
    final_loiter_direction: str
    via_passes: tuple[ViaMiss, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The keys the export adds to ``trajectory.json``'s ``metrics``."""
        out = {name: getattr(self, name) for name in self.__slots__ if name != "via_passes"}
        out["mission_items_by_profile"] = dict(self.mission_items_by_profile)
        if self.via_passes:
            out["asflown_via_miss_m"] = [{"leg": v.leg, "to": v.label, "miss_m": v.miss_m,
                                          "tolerance_m": v.tolerance_m, "ok": v.ok} for v in self.via_passes]
        return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Replans:
    """Re-planning with more clearance where the flight needed it (``exported_path_length_m``: after one)."""

    replans: int
    inflation_m: Mapping[str, float]
    exported_path_length_m: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanMetrics:
    """Everything measured of one plan, one record per stage (module docstring)."""

    search: SearchStats
    path: PathMeasures | None = None
    clearances: Clearances | None = None
    route_legs: tuple[RouteLeg, ...] | None = None
    wind: WindMeasures | None = None
    timings: Timings | None = None
    export: ExportStats | None = None
    replans: Replans | None = None
    infeasible_zones_m: Mapping[str, float] | None = field(default=None)

    def as_dict(self) -> dict[str, Any]:
        """The flat ``metrics`` block of ``trajectory.json`` (its keys: docs/export.md)."""
        out: dict[str, Any] = {}
        for part in (self.search, self.path, self.clearances, self.timings):
            if part is not None:
                out.update({name: getattr(part, name) for name in part.__slots__})
        if self.clearances is not None:
            c = self.clearances
            out.update(zone_min_clearance_m=dict(c.zone_min_clearance_m),
                       zone_min_clearance_at_m=dict(c.zone_min_clearance_at_m), zone_pass_side=dict(c.zone_pass_side))
        if self.route_legs is not None:
            out["route_legs"] = [leg.as_dict() for leg in self.route_legs]
        if self.wind is not None:
            w = self.wind
            out.update(wind_speed_m_s=w.wind_speed_m_s, wind_from_deg=w.wind_from_deg, wind_east_m_s=w.wind_east_m_s,
                       wind_north_m_s=w.wind_north_m_s, planning_radius_m=w.planning_radius_m)
            if w.in_flight is not None:
                out.update(still_air_flight_time_s=w.in_flight.still_air_flight_time_s,
                           wind_curvature_ratio_max=w.in_flight.wind_curvature_ratio_max)
        if self.export is not None:
            out.update(self.export.as_dict())
        if self.replans is not None:
            out["asflown_replans"] = self.replans.replans
            out["asflown_replan_inflation_m"] = dict(sorted(self.replans.inflation_m.items()))
            if self.replans.exported_path_length_m is not None:
                out["exported_path_length_m"] = self.replans.exported_path_length_m
        if self.infeasible_zones_m is not None:
            out["asflown_infeasible_zones_m"] = dict(sorted(self.infeasible_zones_m.items()))
        return out
