"""The public API surface (design.md §4)."""

from __future__ import annotations

from pathlib import Path

import gcsplan
from tests.helpers import small_mission, write_mission


def test_all_is_sorted_and_importable():
    assert gcsplan.__all__ == sorted(gcsplan.__all__)
    for name in gcsplan.__all__:
        assert hasattr(gcsplan, name), name


def test_stable_names():
    assert callable(gcsplan.load_mission)
    assert callable(gcsplan.plan)
    p = gcsplan.dubins.shortest_path((0.0, 0.0, 0.0), (1000.0, 0.0, 0.0), radius_m=150.0)
    assert p.word == "LSL" or p.word == "RSR"
    assert p.length_m == 1000.0


def test_plan_and_export_writes_what_gcsplan_plan_writes(tmp_path: Path) -> None:
    mission = gcsplan.load_mission(write_mission(tmp_path, small_mission()))
    outcome = gcsplan.plan_and_export(mission, tmp_path / "out")
    assert isinstance(outcome, gcsplan.PlanOutcome) and outcome.ok
    assert outcome.result.solved and outcome.export is not None and outcome.error is None
    names = [p.name for p in outcome.written]
    assert names == ["trajectory.json", "mission.plan", "mission.waypoints", "trajectory.geojson", "report.md",
                     "figures"]
    assert all(p.exists() for p in outcome.written)
    assert outcome.result.metrics.export.mission_items == len(outcome.export.package.items)
