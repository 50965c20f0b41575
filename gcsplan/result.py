"""The result of planning one mission: what every later stage (MAVLink, export, report) reads."""

from __future__ import annotations

from dataclasses import dataclass

from gcsplan.errors import NoPathFoundError
from gcsplan.geo import LocalFrame
from gcsplan.metrics import PlanMetrics
from gcsplan.mission import Mission
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchResult
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.verify import VerificationReport
from gcsplan.zones import PolygonZone


def problem_polygons(problem: PlanningProblem) -> tuple[PolygonZone, ...]:
    """The polygonal zones of ``problem`` (local plane, counter-clockwise)."""
    return problem.polygons


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanResult:
    """Everything a plan produced: status, the verified trajectory (or None), the typed metrics and the search."""

    mission: Mission
    frame: LocalFrame
    problem: PlanningProblem
    config: PlannerConfig
    status: PlanStatus
    failure_reason: str
    search: SearchResult
    trajectory: Trajectory | None
    verification: VerificationReport | None
    metrics: PlanMetrics

    @property
    def solved(self) -> bool:
        """True when a verified trajectory exists."""
        return self.status is PlanStatus.SOLVED

    def raise_for_status(self) -> None:
        """Raise :class:`NoPathFoundError` unless solved."""
        if not self.solved:
            raise NoPathFoundError(f"{self.mission.name}: {self.status.value}: {self.failure_reason}", self)
