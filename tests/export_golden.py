"""The golden export: one small mission, its files written by the export stage.

Shared by ``tests/test_export.py`` (compares byte for byte) and ``tools/regen_golden.py`` (the only
writer of ``tests/golden/export-small.*``). The trajectory is the shortest Dubins path from start
to goal, verified like a plan, so the golden files change only when the export stage changes.
"""

from __future__ import annotations

from pathlib import Path

from gcsplan import dubins
from gcsplan.app.solve import build_problem, compute_metrics, verify
from gcsplan.mission import Mission, load_mission
from gcsplan.planner.problem import PlanStatus, SearchResult
from gcsplan.planner.state_space import Segment
from gcsplan.result import PlanResult
from gcsplan.trajectory import Trajectory

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
GOLDEN_MISSION = GOLDEN_DIR / "export-small.yaml"
GOLDEN_FILES = {
    "mission.plan": "export-small.plan",
    "mission.waypoints": "export-small.waypoints",
    "trajectory.geojson": "export-small.geojson",
}


def plan_result_from_segments(mission: Mission, segments: tuple[Segment, ...]) -> PlanResult:
    """A solved :class:`PlanResult` for given exact segments (verified like a plan)."""
    frame, problem = build_problem(mission)
    traj = Trajectory(segments)
    report = verify(problem, mission.planner, traj)
    assert report.ok, report.problems
    search = SearchResult(status=PlanStatus.SOLVED, segments=segments)
    return PlanResult(
        mission=mission, frame=frame, problem=problem, config=mission.planner, status=PlanStatus.SOLVED,
        failure_reason="", search=search, trajectory=traj, verification=report,
        metrics=compute_metrics(mission, problem, mission.planner, search, traj, report),
    )


def dubins_result(mission: Mission) -> PlanResult:
    """The mission flown as its shortest Dubins path."""
    _, problem = build_problem(mission)
    path = dubins.shortest_path(problem.start, problem.goal, mission.aircraft.min_turn_radius_m)
    return plan_result_from_segments(mission, path.segments())


def golden_result() -> PlanResult:
    """The golden mission's plan result."""
    return dubins_result(load_mission(GOLDEN_MISSION))
