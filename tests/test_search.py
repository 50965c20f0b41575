"""The paper's search: section 4 reproduced within tolerances (plus labelled pins), failure codes, determinism."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import gcsplan
from gcsplan.app.solve import build_problem, verify
from gcsplan.mission import load_mission
from gcsplan.planner import _kernels as kern
from gcsplan.planner.problem import PlanningProblem, PlanStatus
from gcsplan.planner.search import plan_path
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.zones import CircleZone
from tests.helpers import small_mission, write_mission


@pytest.fixture(scope="module")
def paper_result(paper_mission_path: Path) -> gcsplan.PlanResult:
    return gcsplan.plan(gcsplan.load_mission(paper_mission_path))


def test_paper_reproduction(paper_result: gcsplan.PlanResult):
    r = paper_result
    assert r.status is PlanStatus.SOLVED and r.status == "solved"
    m = r.metrics.as_dict()
    # length within 1 % of the paper's 565.942 km
    assert m["length_m"] == pytest.approx(565_942.0, rel=0.01)
    # the same route: north of NFZ-1 and NFZ-4, south of NFZ-2, north of NFZ-3
    side = m["zone_pass_side"]
    assert side["NFZ-1"] in ("N", "NE", "NW") and side["NFZ-4"] in ("N", "NE", "NW")
    assert side["NFZ-2"] in ("S", "SE", "SW") and side["NFZ-3"] in ("N", "NE", "NW")
    # continuous minimum clearance above the 5 km margin, at NFZ-2 around 190 km along track
    assert m["min_clearance_m"] > 5_000.0
    assert m["min_clearance_zone"] == "NFZ-2"
    assert 150_000 < m["min_clearance_at_m"] < 230_000
    # exact end poses
    assert m["goal_position_error_m"] < 1e-3 and m["goal_yaw_error_rad"] < 1e-9
    # expansions of the same order as the paper's 608
    assert 100 < m["expanded_nodes"] < 3000
    # regression pins of our Eq. 3 (the paper prints B 527.6 km W and 102.9 km N, rounded): B is
    # 527.446 km west and 102.258 km north of A
    assert r.problem.goal.x_m == pytest.approx(-527_446, abs=2)
    assert r.problem.goal.y_m == pytest.approx(102_258, abs=2)
    assert m["straight_line_m"] == pytest.approx(537_500, rel=0.002)
    # the trajectory ends with the Dubins connection
    assert r.trajectory is not None and r.trajectory.segments[-1].source == "dubins"
    assert m["max_curvature_ratio"] <= 1.0 + 1e-12


def test_paper_heading_profile(paper_result: gcsplan.PlanResult):
    """Headings in the paper's convention (east-based CCW): rise to ~200, fall to ~135, end at 170."""
    assert paper_result.trajectory is not None
    smp = paper_result.trajectory.sample(2000.0)
    psi = np.degrees(np.unwrap(smp[:, 3]))
    assert psi[0] == pytest.approx(160.0)
    assert psi[-1] == pytest.approx(170.0, abs=1e-6)
    assert 190.0 < psi.max() < 215.0
    assert 120.0 < psi.min() < 150.0


def test_same_mission_gives_the_same_plan(paper_mission_path: Path, paper_result: gcsplan.PlanResult):
    again = gcsplan.plan(gcsplan.load_mission(paper_mission_path))
    assert again.trajectory is not None and paper_result.trajectory is not None
    assert again.trajectory.segments == paper_result.trajectory.segments
    assert again.metrics.search.expanded_nodes == paper_result.metrics.search.expanded_nodes


def test_paper_runs_without_planner_block(tmp_path: Path, paper_mission_path: Path):
    """The paper's planner values are the defaults scaled from the 90 km radius."""
    text = paper_mission_path.read_text().split("\nplanner:")[0]
    f = tmp_path / "p.yaml"
    f.write_text(text)
    r = gcsplan.plan(load_mission(f))
    assert r.status is PlanStatus.SOLVED
    assert r.metrics.path.length_m == pytest.approx(565_942.0, rel=0.01)


def _small(tmp_path: Path, **kw: object) -> gcsplan.Mission:
    return load_mission(write_mission(tmp_path, small_mission(**kw)))


def test_small_uav_mission_without_planner_block(tmp_path: Path):
    r = gcsplan.plan(_small(tmp_path))
    assert r.status is PlanStatus.SOLVED
    assert r.metrics.clearances.min_clearance_m > 30.0
    assert r.verification is not None and r.verification.ok


def test_start_in_zone(tmp_path: Path):
    zones = [{"name": "hangar", "lat_deg": 47.0, "lon_deg": 8.0005, "radius_m": 60.0}]
    r = gcsplan.plan(_small(tmp_path, no_fly_zones=zones))
    assert r.status is PlanStatus.START_IN_ZONE
    assert "start is inside no-fly zone 'hangar'" in r.failure_reason
    assert r.search.zones_involved == ("hangar",)
    assert r.trajectory is None
    assert r.metrics.search.expanded_nodes == 0


def test_goal_in_zone(tmp_path: Path):
    zones = [{"name": "school", "lat_deg": 47.0, "lon_deg": 8.0199, "radius_m": 80.0}]
    r = gcsplan.plan(_small(tmp_path, no_fly_zones=zones))
    assert r.status is PlanStatus.GOAL_IN_ZONE
    assert "goal is inside no-fly zone 'school'" in r.failure_reason


def test_margin_counts_for_start_in_zone(tmp_path: Path):
    # 100 m from the centre of a 80 m zone, with a 30 m margin: inside the inflated zone
    zones = [{"name": "mast", "lat_deg": 47.0, "lon_deg": 8.0 + 100.0 / 75_900.0, "radius_m": 80.0}]
    r = gcsplan.plan(_small(tmp_path, no_fly_zones=zones))
    assert r.status is PlanStatus.START_IN_ZONE
    assert "safety margin 30" in r.failure_reason


def _wall_problem() -> tuple[PlanningProblem, PlannerConfig]:
    """A column of overlapping zones across the whole (margin-less) region between start and goal."""
    zones = tuple(CircleZone(name=f"w{i}", x_m=600.0, y_m=-600.0 + 150.0 * i, radius_m=100.0) for i in range(9))
    problem = PlanningProblem(start=Pose2(0.0, 0.0, 0.0), goal=Pose2(1200.0, 0.0, 0.0), zones=zones,
                              margin_m=10.0, min_turn_radius_m=150.0)
    config = PlannerConfig.for_radius(150.0, region_margin_m=0.0, primitive_length_m=40.0, cell_m=20.0,
                                      n_headings=24)
    return problem, config


def test_open_exhausted():
    problem, config = _wall_problem()
    r = plan_path(problem, config)
    assert r.status is PlanStatus.OPEN_EXHAUSTED, r.failure_reason
    assert "exhausted OPEN" in r.failure_reason
    assert r.expanded_nodes > 10


def test_node_limit(tmp_path: Path):
    problem, config = _wall_problem()
    r = plan_path(problem, replace(config, node_limit=50))
    assert r.status is PlanStatus.NODE_LIMIT
    assert r.generated_nodes >= 50
    assert "node limit reached" in r.failure_reason
    m = _small(tmp_path, planner={"node_limit": 5})
    res = gcsplan.plan(m)
    assert res.status is PlanStatus.NODE_LIMIT and res.trajectory is None


def test_exact_check_catches_an_arc_that_dips_between_samples():
    """A primitive whose arc enters a zone between 0.8 km samples but not at them (design.md §2)."""
    r = 90_000.0
    k = 1.0 / r
    lp = 12_000.0
    # arc from the origin heading east, turning left; its mid point:
    start = Pose2(0.0, 0.0, 0.0)
    s_mid = 6_000.0  # half-way between the samples at 5.6 and 6.4 km
    yaw = k * s_mid
    mx, my = math.sin(yaw) / k, (1 - math.cos(yaw)) / k
    # a zone just outside the arc at s_mid whose inflated boundary the arc pierces by 1 m
    nx, ny = -math.sin(yaw), math.cos(yaw)  # left normal at s_mid (towards the turn centre)
    r_eff = 2_000.0
    cx, cy = mx - nx * (r_eff - 1.0), my - ny * (r_eff - 1.0)
    samples = np.arange(1, 16) * 800.0
    xs = np.sin(k * samples) / k
    ys = (1 - np.cos(k * samples)) / k
    assert (np.hypot(xs - cx, ys - cy) > r_eff).all(), "the sampled check of the paper sees no collision"
    region = np.array([-1e6, 1e6, -1e6, 1e6])
    free = kern.segment_is_free(0.0, 0.0, 0.0, k, lp, np.array([cx]), np.array([cy]), np.array([r_eff]), region)
    assert not free
    d = kern.segment_point_distance(start.x_m, start.y_m, start.yaw_rad, k, lp, cx, cy)
    assert d == pytest.approx(r_eff - 1.0, abs=1e-6)


def test_search_results_pass_the_independent_verifier(tmp_path: Path):
    m = _small(tmp_path, no_fly_zones=[
        {"name": "a", "lat_deg": 47.0, "lon_deg": 8.008, "radius_m": 120.0},
        {"name": "b", "lat_deg": 47.0012, "lon_deg": 8.013, "radius_m": 90.0},
        {"name": "c", "lat_deg": 46.9988, "lon_deg": 8.013, "radius_m": 90.0},
    ])
    _, problem = build_problem(m)
    res = plan_path(problem, m.planner)
    assert res.status is PlanStatus.SOLVED
    rep = verify(problem, m.planner, Trajectory(res.segments))
    assert rep.ok, rep.problems
    assert rep.min_clearance_m > m.safety_margin_m


def test_true_heading_reference_corrects_the_goal_yaw(tmp_path: Path, paper_mission_path: Path):
    text = paper_mission_path.read_text().replace("heading_reference: grid", "heading_reference: true")
    f = tmp_path / "p-true.yaml"
    f.write_text(text)
    _, problem = build_problem(load_mission(f))
    # paper goal course 280 deg true; the grid course at B is 280 - (-3.63) = 283.63 deg
    grid_heading = (90.0 - math.degrees(problem.goal.yaw_rad)) % 360.0
    assert grid_heading == pytest.approx(283.63, abs=0.01)


def test_config_problems_are_reported():
    c = PlannerConfig.for_radius(100.0, primitive_length_m=5.0, cell_m=1.0)
    probs = c.problems(100.0)
    assert probs and probs[0][0] == "primitive_length_m"
    assert PlannerConfig.for_radius(100.0).problems(100.0) == []
