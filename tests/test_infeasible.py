"""Fast, explained failure: proofs of infeasibility (issue 6), each reason, and their soundness."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gcsplan.app.solve import run_search
from gcsplan.planner import _kernels as _ko
from gcsplan.planner.infeasible import prove_infeasible, separating_zones
from gcsplan.planner.problem import PlanningProblem, PlanStatus
from gcsplan.planner.search import plan_path
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import PlannerConfig
from gcsplan.zones import CircleZone
from tests.scenarios import random_problem, scenario_set

R = 1000.0


def _problem(start: Pose2, goal: Pose2, zones: list[tuple[str, float, float, float]], margin: float = 0.0,
             radius: float = R) -> PlanningProblem:
    return PlanningProblem(
        start=start, goal=goal, zones=tuple(CircleZone(name=n, x_m=x, y_m=y, radius_m=r) for n, x, y, r in zones),
        margin_m=margin, min_turn_radius_m=radius,
    )


def _config(mode: str = "paper", radius: float = R) -> PlannerConfig:
    return PlannerConfig.for_radius(radius, mode=mode, time_budget_s=0.5)


def _ring(cx: float, cy: float, ring_r: float, n: int, r: float, prefix: str) -> list[tuple[str, float, float, float]]:
    return [(f"{prefix}{i}", cx + ring_r * math.cos(a), cy + ring_r * math.sin(a), r)
            for i, a in enumerate(np.linspace(0.0, 2.0 * math.pi, n, endpoint=False))]


# ----------------------------------------------------------------------------------------------
# each reason, on a scene built for it, in both modes


@pytest.mark.parametrize("mode", ["paper", "optimize"])
def test_start_boxed_in(mode: str):
    # a zone 200 m ahead of an aircraft that turns on 1000 m: both hardest turns hit it
    prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(6000.0, 4000.0, 0.0),
                    [("wall", 650.0, 0.0, 400.0), ("far", 3000.0, -3000.0, 300.0)], margin=50.0)
    r = run_search(prob, _config(mode))
    assert r.status is PlanStatus.INFEASIBLE
    assert r.zones_involved == ("wall",)
    assert "start is boxed in" in r.failure_reason
    assert "wall" in r.failure_reason and r.expanded_nodes == 0


@pytest.mark.parametrize("mode", ["paper", "optimize"])
def test_goal_boxed_in(mode: str):
    # the goal must be reached heading east, but a zone sits 250 m west of it
    prob = _problem(Pose2(0.0, 3000.0, 0.0), Pose2(8000.0, 0.0, 0.0), [("behind", 7300.0, 0.0, 450.0)])
    r = run_search(prob, _config(mode))
    assert r.status is PlanStatus.INFEASIBLE
    assert r.zones_involved == ("behind",)
    assert "goal is boxed in" in r.failure_reason


@pytest.mark.parametrize("mode", ["paper", "optimize"])
@pytest.mark.parametrize("which", ["goal", "start"])
def test_enclosed_by_a_ring(mode: str, which: str):
    centre = (8000.0, 0.0) if which == "goal" else (0.0, 0.0)
    ring = _ring(*centre, 2500.0, 10, 900.0, "ring-")
    prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(8000.0, 0.0, 0.0), [*ring, ("other", 4000.0, 3000.0, 500.0)],
                    radius=100.0)
    r = run_search(prob, _config(mode, radius=100.0))
    assert r.status is PlanStatus.INFEASIBLE
    assert set(r.zones_involved) == {n for n, *_ in ring}
    assert f"the {which} is enclosed by a ring of 10 overlapping no-fly zones" in r.failure_reason


def test_in_zone_statuses_come_first():
    prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(8000.0, 0.0, 0.0), [("z", 100.0, 0.0, 400.0)])
    assert plan_path(prob, _config()).status is PlanStatus.START_IN_ZONE
    prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(8000.0, 0.0, 0.0), [("z", 8100.0, 0.0, 400.0)])
    assert plan_path(prob, _config()).status is PlanStatus.GOAL_IN_ZONE


def test_a_gap_in_the_ring_is_not_reported():
    ring = _ring(8000.0, 0.0, 2500.0, 10, 900.0, "ring-")
    del ring[5]  # opens the ring on the side away from the start
    prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(8000.0, 0.0, 0.0), ring, radius=100.0)
    zx, zy, zr = (np.array(v) for v in zip(*[z[1:] for z in ring], strict=True))
    assert separating_zones((0.0, 0.0), (8000.0, 0.0), zx, zy, zr) is None
    assert prove_infeasible(prob, 0.0) is None


# ----------------------------------------------------------------------------------------------
# soundness


def test_reachable_set_bounds_hold_for_random_paths():
    """The sector of the trap test contains the point at arc length u of every curvature-bounded
    path (piecewise constant random curvatures), for u <= pi R."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        n = 200
        ds = math.pi * R / n
        k = rng.uniform(-1.0, 1.0, n) / R
        if rng.uniform() < 0.3:
            k = np.sign(k) / R  # bang-bang paths reach the edges of the set
        x = y = yaw = 0.0
        for i in range(n):
            if abs(k[i]) < 1e-15:
                x += ds * math.cos(yaw)
                y += ds * math.sin(yaw)
            else:
                y1 = yaw + k[i] * ds
                x += (math.sin(y1) - math.sin(yaw)) / k[i]
                y += (math.cos(yaw) - math.cos(y1)) / k[i]
                yaw = y1
            u = (i + 1) * ds
            rho = math.hypot(x, y)
            tol = 1e-9 * R
            assert rho <= u + tol
            assert rho >= 2 * R * math.sin(u / (2 * R)) - tol
            assert x >= R * math.sin(u / R) - tol
            if u <= 0.5 * math.pi * R:
                assert abs(y) <= R * (1 - math.cos(u / R)) + tol


def test_sector_cover_is_sound():
    """``sector_covered`` says True only when random points of the sector are all inside discs."""
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(400):
        n = int(rng.integers(1, 6))
        zx = rng.uniform(0.0, 3.0, n)
        zy = rng.uniform(-1.5, 1.5, n)
        zr = rng.uniform(0.3, 2.0, n)
        r0 = rng.uniform(0.5, 2.0)
        r1 = r0 + rng.uniform(0.0, 0.5)
        ph = rng.uniform(0.0, 1.0)
        used = np.zeros(n, dtype=np.bool_)
        if _ko.sector_covered(r0, r1, -ph, ph, zx, zy, zr, 1e-4, used):
            hits += 1
            rho = rng.uniform(r0, r1, 2000)
            phi = rng.uniform(-ph, ph, 2000)
            px, py = rho * np.cos(phi), rho * np.sin(phi)
            inside = (np.hypot(px[:, None] - zx[used][None, :], py[:, None] - zy[used][None, :]) < zr[used]).any(1)
            assert inside.all()
    assert hits > 20


@pytest.fixture
def no_proofs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Searches that skip the proofs of infeasibility (the in-zone checks stay)."""
    from gcsplan.planner import infeasible

    monkeypatch.setattr(infeasible, "prove_infeasible", lambda *_a, **_k: None)


def test_never_infeasible_when_a_path_is_found(no_proofs: None):
    """On 64 random scenes at the paper's scale, no scene that a planner solves is reported infeasible:
    with the proofs switched off, the searches (paper and improvement mode) find no path where a proof
    was given, and a proof is given nowhere a path is found."""
    cfg = dataclasses.replace(PlannerConfig.for_radius(90_000.0), node_limit=40_000, time_budget_s=0.3)
    solved = proved = 0
    for p in scenario_set(32) + scenario_set(32, seed=9000):
        proof = _real_proof(p, cfg.region_margin_m)
        found = any(run_search(p, dataclasses.replace(cfg, mode=m)).status is PlanStatus.SOLVED
                    for m in ("paper", "optimize"))
        assert not (found and proof is not None), proof
        solved += found
        proved += proof is not None
    assert solved > 40 and proved > 8


def _real_proof(prob: PlanningProblem, margin: float) -> object:
    from gcsplan.planner.infeasible import _trap_and_separation

    return _trap_and_separation(prob, margin)


def test_trap_stress_near_zones_is_sound(no_proofs: None):
    """Poses close to one or two zones, the tight cases for the trap test: whenever a search with a
    fine lattice finds a path, no proof is reported."""
    rng = np.random.default_rng(7)
    cfg = PlannerConfig.for_radius(R, primitive_length_m=R / 15, cell_m=R / 36, n_headings=144,
                                   node_limit=30_000, curvature_fractions=(1.0, -1.0, 0.5, -0.5, 0.0))
    proofs = 0
    found = 0
    for _ in range(60):
        zones = [("a", float(rng.uniform(300, 1500)), float(rng.uniform(-700, 700)), float(rng.uniform(100, 700)))]
        if rng.uniform() < 0.5:
            zones.append(("b", float(rng.uniform(300, 1500)), float(rng.uniform(-900, 900)),
                          float(rng.uniform(100, 700))))
        zones = [z for z in zones if math.hypot(z[1], z[2]) > z[3] + 20.0]
        prob = _problem(Pose2(0.0, 0.0, 0.0), Pose2(6000.0, float(rng.uniform(-3000, 3000)), 0.0), zones)
        proof = _real_proof(prob, cfg.region_margin_m)
        r = plan_path(prob, cfg)
        if r.status is not PlanStatus.SOLVED:
            r = run_search(prob, dataclasses.replace(cfg, mode="optimize", time_budget_s=0.2))
        if r.status is PlanStatus.SOLVED:
            found += 1
            assert proof is None, (zones, proof)
        proofs += proof is not None
    assert proofs > 5 and found > 10


def test_random_problem_is_seeded():
    a, b = random_problem(5, 12), random_problem(5, 12)
    assert a == b and random_problem(6, 12) != a
