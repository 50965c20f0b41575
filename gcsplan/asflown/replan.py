"""The closed loop around the construction: re-plan with more clearance around the zones the flight needs.

:func:`export_with_replans` exports a plan; when the construction (:mod:`gcsplan.asflown.construct`) finds
that the simulated flight cannot keep the margin, the zones it names are inflated by ``2^round × (deficit +
buffer)`` and the mission is planned again (at most :data:`REPLAN_ROUNDS` times). The re-planned
trajectory is judged against the *true* zones: only the planner sees the inflated ones. When no re-plan
succeeds, the :class:`~gcsplan.asflown.construct.AsFlownInfeasibleError` is raised with the zones named:
the pipeline turns it into the planning outcome ``infeasible_as_flown``.

:func:`climbout_problem` moves the planning start to the end of the take-off climb-out
(``export.takeoff``), so the climb is part of the path and the aircraft joins the first leg on heading.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from gcsplan.asflown.build import export_options_of
from gcsplan.asflown.construct import AsFlownInfeasibleError, default_buffer_m
from gcsplan.mission import Mission
from gcsplan.planner.problem import PlanningProblem, PlanStatus
from gcsplan.planner.state_space import Pose2
from gcsplan.result import PlanResult
from gcsplan.units import format_length_m
from gcsplan.waypoints.legs import segment_distance

T = TypeVar("T")

#: re-plans tried before a mission is reported as infeasible as flown
REPLAN_ROUNDS = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class Replanned:
    """How the exported mission came about: the plan it follows, re-plans and the extra clearance per zone."""

    result: PlanResult
    replans: int = 0
    inflation_m: dict[str, float] = field(default_factory=dict)

    def note(self) -> str:
        """One sentence for the report ('' without re-plans)."""
        if not self.replans:
            return ""
        r = self.result.mission.aircraft.min_turn_radius_m
        extra = ", ".join(f"{k} +{format_length_m(v, r)}" for k, v in sorted(self.inflation_m.items()))
        length_m = self.result.trajectory.length_m if self.result.trajectory is not None else math.nan
        return (f"as flown: re-planned {self.replans}x with more clearance around {extra}; the exported mission "
                f"follows the re-planned path ({format_length_m(length_m, r)})")


def with_true_zones(replanned: PlanResult, original: PlanResult) -> PlanResult:
    """The re-planned trajectory with the original mission and true zones (what the export must clear)."""
    return replace(replanned, mission=original.mission,
                   problem=replace(replanned.problem, zones=original.problem.zones))


def inflated_mission(mission: Mission, inflation_m: dict[str, float]) -> Mission:
    """The mission with the named circular zones grown by the given amounts."""
    zones = tuple(replace(z, radius_m=z.radius_m + inflation_m.get(z.name, 0.0)) for z in mission.zones)
    return replace(mission, zones=zones)


def export_with_replans(result: PlanResult, export_fn: Callable[[PlanResult], T],
                        plan_fn: Callable[[Mission], PlanResult], rounds: int = REPLAN_ROUNDS) -> tuple[T, Replanned]:
    """Export ``result``; on :class:`AsFlownInfeasibleError` inflate the zones named and re-plan.

    Raises
    ------
    AsFlownInfeasibleError
        When no plan within ``rounds`` re-plans can be flown keeping the margin (zones and gaps named).
    """
    opts = export_options_of(result.mission)
    r_min = result.mission.aircraft.min_turn_radius_m
    buffer = opts.asflown_buffer_m if opts.asflown_buffer_m is not None else default_buffer_m(r_min)
    circles = {z.name for z in result.mission.zones}
    inflation: dict[str, float] = {}
    res = result
    for rnd in range(rounds + 1):
        try:
            return export_fn(res), Replanned(result=res, replans=rnd, inflation_m=dict(inflation))
        except AsFlownInfeasibleError as exc:
            named = {k: v for k, v in exc.zones.items() if k in circles}
            if rnd == rounds or not named:
                raise
            for name, deficit in named.items():
                inflation[name] = inflation.get(name, 0.0) + (2**rnd) * (deficit + buffer)
            again = plan_fn(inflated_mission(result.mission, inflation))
            if not again.solved:
                extra = ", ".join(f"{k} +{format_length_m(v, r_min)}" for k, v in sorted(inflation.items()))
                raise AsFlownInfeasibleError(
                    f"{exc}; no path keeps the extra clearance the vehicle needs ({extra}): "
                    f"{again.status.value}", zones=exc.zones, gaps=exc.gaps) from None
            res = with_true_zones(again, result)
    raise AssertionError("unreachable")  # pragma: no cover


def climbout_problem(mission: Mission, problem: PlanningProblem) -> PlanningProblem:
    """With ``export.takeoff``, the problem from the end of the climb-out (straight along the start heading).

    The climb-out is ``altitude / tan(takeoff_climb_angle_deg)`` long; the original problem is returned when
    take-off is off or the climb-out itself does not keep the margin.
    """
    opts = export_options_of(mission)
    if not opts.takeoff:
        return problem
    climb = mission.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
    s = problem.start
    ex, ey = s.x_m + climb * math.cos(s.yaw_rad), s.y_m + climb * math.sin(s.yaw_rad)
    if problem.zones:
        zx = np.array([z.x_m for z in problem.zones])
        zy = np.array([z.y_m for z in problem.zones])
        zr = np.array([z.radius_m for z in problem.zones])
        if float((segment_distance(s.x_m, s.y_m, ex, ey, zx, zy) - zr).min()) <= problem.margin_m:
            return problem
    return replace(problem, start=Pose2(ex, ey, s.yaw_rad))


def as_flown_infeasible(result: PlanResult, exc: AsFlownInfeasibleError) -> PlanResult:
    """The planning outcome ``infeasible_as_flown``: the planned trajectory kept, the reason naming the zones."""
    metrics = replace(result.metrics, infeasible_zones_m=dict(sorted(exc.zones.items())))
    return replace(result, status=PlanStatus.INFEASIBLE_AS_FLOWN, failure_reason=str(exc), metrics=metrics)


__all__ = ["REPLAN_ROUNDS", "AsFlownInfeasibleError", "Replanned", "as_flown_infeasible", "climbout_problem",
           "export_with_replans", "inflated_mission", "with_true_zones"]
