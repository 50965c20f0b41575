"""The improvement mode (planner.mode: optimize, issue 6) and the spatial index."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pytest

import gcsplan
from gcsplan.app.solve import build_problem, run_search, verify
from gcsplan.mission import load_mission
from gcsplan.planner import _kernels as _k
from gcsplan.planner import optimize as opt
from gcsplan.planner.lower_bound import euclidean_lower_bound_m
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchProgress
from gcsplan.planner.search import plan_path
from gcsplan.planner.spatial import ZoneGrid
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from tests.scenarios import random_problem, scenario_set

SOURCES = {"search", "dubins", "shortcut"}


def _length(res: gcsplan.planner.search.SearchResult) -> float:
    return float(sum(s.length_m for s in res.segments))


def _lb(p: PlanningProblem) -> float:
    return euclidean_lower_bound_m(p.start[:2], p.goal[:2], [(z.x_m, z.y_m) for z in p.zones],
                                   [z.radius_m + p.margin_m for z in p.zones])


@pytest.fixture(scope="module")
def paper() -> tuple[PlanningProblem, PlannerConfig]:
    mission = load_mission("missions/paper-nfz.yaml")
    _, prob = build_problem(mission)
    return prob, mission.planner


def test_paper_mission_optimize_target(paper: tuple[PlanningProblem, PlannerConfig]):
    """Issue 6: <= 552.2 km (BIT*'s best after 60 s, 0.4 % over the lower bound) in under 0.5 s."""
    prob, cfg = paper
    ocfg = dataclasses.replace(cfg, mode="optimize", time_budget_s=0.5)
    run_search(prob, ocfg)  # warm (numba cache load)
    r = run_search(prob, ocfg)  # (its time is measured by tools/bench_plan.py, not asserted here)
    assert r.status is PlanStatus.SOLVED
    length = _length(r)
    assert _lb(prob) < length <= 552_200.0
    traj = Trajectory(r.segments)
    rep = verify(prob, ocfg, traj)
    assert rep.ok, rep.problems
    assert {s.source for s in r.segments} <= SOURCES
    # the route of the lower bound and of the paper
    assert rep.zone_pass_side["NFZ-2"].startswith("S")
    assert rep.zone_pass_side["NFZ-1"].startswith("N") and rep.zone_pass_side["NFZ-3"].startswith("N")


def test_paper_mode_is_unchanged(paper: tuple[PlanningProblem, PlannerConfig]):
    """A regression pin, not a reproduction: this implementation's own paper-mode result, to the
    millimetre and the node, so a change to the lattice shows. The paper's figures (565.942 km,
    608 expansions) are compared, within tolerances, in tests/test_search.py."""
    prob, cfg = paper
    r = plan_path(prob, cfg)
    assert _length(r) == pytest.approx(565_663.229, abs=0.01), "pinned paper-mode length changed"
    assert (r.expanded_nodes, r.generated_nodes) == (416, 502), "pinned paper-mode node counts changed"


def test_optimize_through_the_pipeline(tmp_path: Path):
    text = Path("missions/paper-nfz.yaml").read_text(encoding="utf-8")
    text = text.replace("planner:\n", "planner:\n  mode: optimize\n  time_budget_s: 0.4\n")
    path = tmp_path / "opt.yaml"
    path.write_text(text, encoding="utf-8")
    res = gcsplan.plan(gcsplan.load_mission(path))
    assert res.solved and res.metrics.clearances.verified
    assert res.metrics.path.length_m < 552_200.0


SCENES = [p for p in scenario_set(16, seed=300)]


@pytest.mark.parametrize("i", range(len(SCENES)))
def test_optimize_never_longer_than_paper(i: int):
    """On seeded random scenes: optimize <= paper, >= the lower bound, verified, ends on the goal."""
    p = SCENES[i]
    cfg = PlannerConfig.for_radius(p.min_turn_radius_m, node_limit=100_000)
    a = run_search(p, cfg)
    b = run_search(p, dataclasses.replace(cfg, mode="optimize", time_budget_s=0.4))
    if a.status is PlanStatus.SOLVED:
        assert b.status is PlanStatus.SOLVED
    if b.status is not PlanStatus.SOLVED:
        return
    lb = _lb(p)
    lo = _length(b)
    assert lo >= lb * (1 - 1e-12)
    if a.status is PlanStatus.SOLVED:
        assert lo <= _length(a)
        assert _length(a) >= lb
    rep = verify(p, cfg, Trajectory(b.segments))
    assert rep.ok, rep.problems
    assert {s.source for s in b.segments} <= SOURCES
    end = b.segments[-1].end
    assert math.hypot(end.x_m - p.goal.x_m, end.y_m - p.goal.y_m) < 1e-3
    assert abs(_k.wrap_pi(end.yaw_rad - p.goal.yaw_rad)) < 1e-9


def test_post_optimisation_never_lengthens(paper: tuple[PlanningProblem, PlannerConfig]):
    prob, cfg = paper
    scene = opt._Scene.build(prob, cfg)
    base = list(plan_path(prob, cfg).segments)
    channel = opt._Channel(time.perf_counter() + 5.0)
    out = opt.post_optimize(scene, base, channel)
    again = opt.post_optimize(scene, out, channel)
    assert sum(s.length_m for s in out) < sum(s.length_m for s in base)
    assert sum(s.length_m for s in again) <= sum(s.length_m for s in out)
    assert verify(prob, cfg, Trajectory(out)).ok
    assert {s.source for s in out} <= SOURCES


def test_time_limit_and_cancel():
    """A scene the lattice cannot solve ends at the budget with TIME_LIMIT (or the search's own
    failure) and a user cancel ends it with CANCELLED, both quickly."""
    p = random_problem(2051, 54)
    cfg = PlannerConfig.for_radius(p.min_turn_radius_m, mode="optimize", time_budget_s=0.2)
    r = run_search(p, cfg)  # how quickly the budget ends it is measured by tools/bench_timing.py
    assert r.status in (PlanStatus.TIME_LIMIT, PlanStatus.OPEN_EXHAUSTED, PlanStatus.NODE_LIMIT)
    assert r.failure_reason
    prog = SearchProgress()
    prog.cancel()
    r = run_search(p, dataclasses.replace(cfg, time_budget_s=5.0), prog)
    assert r.status is PlanStatus.CANCELLED


def test_grid_index_gives_the_loop_answers():
    """The grid-indexed segment test equals the loop over all zones (arcs and long lines)."""
    rng = np.random.default_rng(0)
    region = np.array([-700.0, 700.0, -500.0, 500.0])
    for trial in range(12):
        n = int(rng.integers(1, 400))
        zx, zy = rng.uniform(-500, 500, n), rng.uniform(-300, 300, n)
        zr = rng.uniform(1, 60, n) * (rng.uniform() ** 2 + 0.05)
        g = ZoneGrid.build(zx, zy, zr, tuple(region), cell_m=[None, 5.0, 13.0, 200.0][trial % 4])
        for _ in range(1500):
            x, y, yaw = rng.uniform(-600, 600), rng.uniform(-450, 450), rng.uniform(-4, 4)
            length = float(rng.choice([1.0, 10.0, 100.0, 800.0])) * rng.uniform()
            k = float(rng.choice([0.0, 0.0, 1 / 90, -1 / 90, 1 / 300, 1 / 20]))
            a = _k.segment_is_free(x, y, yaw, k, length, zx, zy, zr, region)
            b = _k.seg_free_grid(x, y, yaw, k, length, zx, zy, zr, region, *g.kernel_index())
            assert a == b


def test_many_zones_plan_fast():
    """500 zones (a 1400 km wide map at the density of the 40-zone scenes): the improvement mode plans
    within its budget and the paper mode quickly, with the same answers as without the index."""
    s = math.sqrt(500 / 40.0)
    p = random_problem(2028, 500, corridor_width_m=400_000.0 * s, distance_m=(450_000.0 * s, 600_000.0 * s))
    cfg = PlannerConfig.for_radius(p.min_turn_radius_m, mode="optimize", time_budget_s=0.8)
    run_search(p, cfg)
    r = run_search(p, cfg)
    assert r.status is PlanStatus.SOLVED
    assert verify(p, cfg, Trajectory(r.segments)).ok
    a = run_search(p, dataclasses.replace(cfg, mode="paper"))
    assert a.status is PlanStatus.SOLVED and _length(r) <= _length(a)
