"""Routes through via points: parsing, heading choice, per-leg metrics, the joined trajectory, failures."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcsplan.app.pipeline import plan
from gcsplan.app.route import N_HEADINGS, candidate_poses, route_points
from gcsplan.cli import main
from gcsplan.errors import MissionFileError
from gcsplan.mission import load_mission, parse_mission
from gcsplan.planner.dubins import shortest_length_m
from gcsplan.planner.problem import PlanStatus
from tests.helpers import small_mission, write_mission

M_PER_DEG_LAT = 111_194.9  # on the 6371 km sphere


def _via_mission(**overrides: Any) -> dict[str, Any]:
    """1.5 km east with one via point north of the line and the tower zone between."""
    return small_mission(via=[{"lat_deg": 47.004, "lon_deg": 8.01}], **overrides)


@pytest.mark.parametrize(("via", "message"), [
    ("north", "via must be a list of {lat_deg, lon_deg, heading_deg?, pass_within_m?}, got 'north'"),
    ([{"lat_deg": 47.0}], "via[0].lon_deg is required"),
    ([{"lat_deg": 47.0, "lon_deg": 8.0, "heading_deg": 360}], "via[0].heading_deg must be < 360, got 360"),
    ([{"lat_deg": 47.0, "lon_deg": 8.0, "pass_within_m": -1}], "via[0].pass_within_m must be >= 0, got -1"),
    ([{"lat_deg": 47.0, "lon_deg": 8.0}, {"lat_deg": 95, "lon_deg": 8.0}], "via[1].lat_deg must be <= 90, got 95"),
    ([{"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 3}], "via[0].radius_m is not a known key"),
])
def test_bad_via_is_one_line_naming_file_field_and_value(tmp_path: Path, via: object, message: str,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    path = write_mission(tmp_path, small_mission(via=via))
    with pytest.raises(MissionFileError) as exc:
        load_mission(path)
    assert str(exc.value).startswith(f"{path}: {message}")
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_via_is_parsed_in_order_with_defaults() -> None:
    m = parse_mission(small_mission(via=[{"lat_deg": 47.001, "lon_deg": 8.005},
                                         {"lat_deg": 47.002, "lon_deg": 8.01, "heading_deg": 45,
                                          "pass_within_m": 20}]), "m.yaml")
    assert [(v.lat_deg, v.heading_deg, v.pass_within_m) for v in m.via] == [(47.001, None, 0.0), (47.002, 45.0, 20.0)]


def test_a_free_heading_is_chosen_from_16_headings_and_the_bisector() -> None:
    m = parse_mission(_via_mission(), "m.yaml")
    result = plan(m)
    pts = route_points(m, result.frame, result.problem)
    cands = candidate_poses(pts, 1)
    assert len(cands) == N_HEADINGS + 1
    assert all((c.x_m, c.y_m) == (pts[1].x_m, pts[1].y_m) for c in cands)
    yin = math.atan2(pts[1].y_m - pts[0].y_m, pts[1].x_m - pts[0].x_m)
    yout = math.atan2(pts[2].y_m - pts[1].y_m, pts[2].x_m - pts[1].x_m)
    assert math.isclose(math.cos(cands[0].yaw_rad - (yin + yout) / 2), 1.0)
    # the chosen pose is one of the candidates, and the route passes the via point exactly
    leg1_end = result.trajectory.pose_at(result.metrics.route_legs[0].solved.length_m) if result.trajectory else None
    assert leg1_end is not None
    assert math.hypot(leg1_end.x_m - pts[1].x_m, leg1_end.y_m - pts[1].y_m) < 1e-6
    assert min(abs(math.remainder(leg1_end.yaw_rad - c.yaw_rad, 2 * math.pi)) for c in cands) < 1e-6
    again = plan(m)
    assert again.trajectory is not None and again.trajectory.segments == result.trajectory.segments


def test_the_chosen_heading_is_no_worse_than_any_fixed_candidate_heading() -> None:
    """Leg 1's length plus the Dubins distance on to the goal is what the choice minimises."""
    far = {"name": "far", "lat_deg": 46.98, "lon_deg": 8.0, "radius_m": 100.0}  # widens the search region
    data = small_mission(heading_reference="grid", no_fly_zones=[far],
                         goal={"lat_deg": 47.0, "lon_deg": 8.008, "heading_deg": 90.0},
                         via=[{"lat_deg": 47.0 + 400 / M_PER_DEG_LAT, "lon_deg": 8.004}])
    m = parse_mission(data, "m.yaml")
    result = plan(m)
    assert result.solved
    r = m.aircraft.min_turn_radius_m
    goal = result.problem.goal

    def score(res: Any) -> float:
        assert res.solved and res.trajectory is not None
        end = res.trajectory.pose_at(res.metrics.route_legs[0].solved.length_m)
        return float(res.metrics.route_legs[0].solved.length_m) + shortest_length_m(end, goal, r)

    best = score(result)
    for h in (0.0, 45.0, 90.0, 135.0, 180.0, 270.0, 315.0):  # candidate headings (multiples of 22.5 deg)
        other = plan(parse_mission(dict(data, via=[dict(data["via"][0], heading_deg=h)]), "m.yaml"))
        assert score(other) >= best - 1e-6, h


def test_legs_join_into_one_continuous_verified_trajectory_with_per_leg_metrics() -> None:
    m = parse_mission(small_mission(via=[{"lat_deg": 47.004, "lon_deg": 8.006},
                                         {"lat_deg": 46.997, "lon_deg": 8.013, "heading_deg": 120}]), "m.yaml")
    result = plan(m)
    assert result.solved, result.failure_reason
    traj = result.trajectory
    assert traj is not None and result.verification is not None and result.verification.ok
    segs = traj.segments
    for a, b in itertools.pairwise(segs):
        e = a.end
        assert math.hypot(e.x_m - b.start.x_m, e.y_m - b.start.y_m) < 1e-6
        assert abs(math.remainder(e.yaw_rad - b.start.yaw_rad, 2 * math.pi)) < 1e-9
    r = m.aircraft.min_turn_radius_m
    assert max(abs(s.curvature_1pm) for s in segs) * r <= 1.0 + 1e-9
    legs = [leg.as_dict() for leg in result.metrics.route_legs or ()]
    assert [(leg["leg"], leg["from"], leg["to"]) for leg in legs] == [
        (1, "start", "via[0]"), (2, "via[0]", "via[1]"), (3, "via[1]", "goal")]
    assert sum(leg["length_m"] for leg in legs) == pytest.approx(traj.length_m, abs=1e-5)
    lowest_m = result.metrics.clearances.min_clearance_m
    assert min(leg["min_clearance_m"] for leg in legs) == pytest.approx(lowest_m, abs=1e-5)
    assert all(leg["min_clearance_m"] > m.safety_margin_m for leg in legs)
    assert all(leg["end_offset_m"] == 0.0 for leg in legs)
    assert legs[1]["end_heading_deg"] == pytest.approx(120.0, abs=1e-6)
    # the via points lie on segment boundaries of the joined trajectory
    pts = route_points(m, result.frame, result.problem)
    ends = np.array([[s.end.x_m, s.end.y_m] for s in segs])
    for p in pts[1:-1]:
        assert float(np.hypot(ends[:, 0] - p.x_m, ends[:, 1] - p.y_m).min()) < 1e-6
    assert result.metrics.search.straight_line_m == pytest.approx(sum(leg["straight_line_m"] for leg in legs), abs=1e-5)


def test_an_infeasible_leg_is_named_by_its_index_and_end_points(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    data = small_mission(via=[{"lat_deg": 47.004, "lon_deg": 8.006},
                              {"lat_deg": 47.0003, "lon_deg": 8.01}])  # via[1] is the tower's centre
    result = plan(parse_mission(data, "m.yaml"))
    assert result.status is PlanStatus.GOAL_IN_ZONE
    assert result.failure_reason.startswith(
        "leg 2 of 3 (via[0] 47.004000, 8.006000 -> via[1] 47.000300, 8.010000): ")
    assert "tower" in result.failure_reason
    assert result.trajectory is None
    path = write_mission(tmp_path, data)
    assert main(["plan", str(path), "-o", str(tmp_path / "out"), "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert "leg 2 of 3 (via[0]" in err and err.count("\n") == 1
    doc = json.loads((tmp_path / "out" / "trajectory.json").read_text())
    assert doc["status"] == "goal_in_zone" and doc["metrics"]["route_legs"][1]["status"] == "goal_in_zone"


def test_pass_within_lets_a_leg_end_near_a_point_it_cannot_reach() -> None:
    # a via point 10 m inside the tower's margin: exactly it fails, within 60 m it is passed
    north = 47.0003 + (150.0 + 20.0) / M_PER_DEG_LAT
    exact = plan(parse_mission(small_mission(via=[{"lat_deg": north, "lon_deg": 8.01}]), "m.yaml"))
    assert exact.status is PlanStatus.GOAL_IN_ZONE and exact.failure_reason.startswith("leg 1 of 2 (start")
    near = plan(parse_mission(small_mission(via=[{"lat_deg": north, "lon_deg": 8.01, "pass_within_m": 60}]),
                              "m.yaml"))
    assert near.solved, near.failure_reason
    offset = near.metrics.route_legs[0].solved.end_offset_m
    assert 0.0 < offset < 60.0
    assert near.metrics.clearances.min_clearance_m > 30.0
