"""The exact Euclidean lower bound (tangent graph around circles) and the goal-distance heuristic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcsplan.app.solve import build_problem
from gcsplan.mission import load_mission
from gcsplan.planner.lower_bound import GoalDistanceBound, euclidean_lower_bound_m, shortest_path_around_circles
from gcsplan.planner.spatial import ZoneGrid
from tests.scenarios import random_problem


def _around_one_circle(a: float, r: float) -> float:
    """From (-a, 0) to (a, 0) around the circle (0, 0, r): two tangents and the arc between them."""
    t = math.sqrt(a * a - r * r)
    return 2.0 * t + r * (math.pi - 2.0 * math.acos(r / a))


@pytest.mark.parametrize(("a", "r"), [(2.0, 1.0), (10.0, 9.0), (1.0001, 1.0), (500_000.0, 35_000.0)])
def test_one_circle_is_analytic(a: float, r: float):
    p = shortest_path_around_circles((-a, 0.0), (a, 0.0), [(0.0, 0.0)], [r])
    assert p.length_m == pytest.approx(_around_one_circle(a, r), rel=1e-12)
    # the path touches the circle: the two tangent points are on it
    on_circle = [v for v in p.vertices if v[2] == 0]
    assert len(on_circle) == 2
    for x, y, _ in on_circle:
        assert math.hypot(x, y) == pytest.approx(r, rel=1e-12)


def test_offset_circle_and_rotation_invariance():
    """The same scene rotated and moved gives the same length."""
    base = shortest_path_around_circles((-3.0, 0.2), (4.0, -0.1), [(0.5, 0.0)], [1.5]).length_m
    th = 0.7
    c, s = math.cos(th), math.sin(th)

    def tf(x: float, y: float) -> tuple[float, float]:
        return (c * x - s * y + 100.0, s * x + c * y - 50.0)

    moved = shortest_path_around_circles(tf(-3.0, 0.2), tf(4.0, -0.1), [tf(0.5, 0.0)], [1.5]).length_m
    assert moved == pytest.approx(base, rel=1e-12)


def test_no_circle_or_unblocked_is_the_straight_line():
    assert euclidean_lower_bound_m((0.0, 0.0), (3.0, 4.0), np.zeros((0, 2)), np.zeros(0)) == pytest.approx(5.0)
    assert euclidean_lower_bound_m((0.0, 0.0), (10.0, 0.0), [(5.0, 3.0)], [2.9]) == pytest.approx(10.0)


def test_grazing_counts_as_free():
    # the straight line touches the circle: the bound is the straight line (closure of the free space)
    assert euclidean_lower_bound_m((0.0, 0.0), (10.0, 0.0), [(5.0, 2.0)], [2.0]) == pytest.approx(10.0)


def test_two_overlapping_circles_peanut():
    """Over the top of two overlapping equal circles: tangent, arc to the top, the common tangent
    line y = r between the tops, arc, tangent."""
    r, d, x = 1.0, 1.2, 5.0
    c = [(-d / 2, 0.0), (d / 2, 0.0)]
    got = shortest_path_around_circles((-x, 0.0), (x, 0.0), c, [r, r]).length_m
    big_d = x - d / 2
    want = 2.0 * (math.sqrt(big_d ** 2 - r ** 2) + r * (math.pi / 2 - math.acos(r / big_d))) + d
    assert got == pytest.approx(want, rel=1e-12)


def test_end_point_on_a_circle():
    # start exactly on the boundary: the tangent point is the start itself
    r = 1.0
    got = euclidean_lower_bound_m((-1.0, 0.0), (3.0, 0.0), [(0.0, 0.0)], [r])
    t = math.sqrt(9.0 - 1.0)
    want = t + r * (math.pi - math.acos(1.0 / 3.0))
    assert got == pytest.approx(want, rel=1e-9)


def test_enclosed_goal_is_unreachable():
    ring = [(10.0 * math.cos(a), 10.0 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    p = shortest_path_around_circles((0.0, 0.0), (50.0, 0.0), ring, [3.0] * 12)
    assert not p.reachable and math.isinf(p.length_m)
    # a gap in the ring (at 90 degrees, away from the straight line) opens it
    p = shortest_path_around_circles((0.0, 0.0), (50.0, 0.0), ring[:3] + ring[4:], [3.0] * 11)
    assert p.reachable and p.length_m > 50.0


def test_point_inside_a_circle_is_unreachable():
    assert math.isinf(euclidean_lower_bound_m((0.0, 0.0), (10.0, 0.0), [(0.0, 0.0)], [1.0]))


def test_adding_circles_never_shortens():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 25))
        c = rng.uniform(-100, 100, (n, 2))
        r = rng.uniform(2, 20, n)
        s, g = (-150.0, rng.uniform(-50, 50)), (150.0, rng.uniform(-50, 50))
        keep = [i for i in range(n) if math.dist(s, c[i]) > r[i] and math.dist(g, c[i]) > r[i]]
        c, r = c[keep], r[keep]
        full = euclidean_lower_bound_m(s, g, c, r)
        part = euclidean_lower_bound_m(s, g, c[::2], r[::2])
        assert part <= full + 1e-9
        assert full >= math.dist(s, g) - 1e-9


def test_paper_case_lower_bound():
    """549.9 km per the issue, and the route of the paper (N of NFZ-1, S of NFZ-2, N of NFZ-3)."""
    mission = load_mission("missions/paper-nfz.yaml")
    _, prob = build_problem(mission)
    c = [(z.x_m, z.y_m) for z in prob.zones]
    r = [z.radius_m + prob.margin_m for z in prob.zones]
    p = shortest_path_around_circles(prob.start[:2], prob.goal[:2], c, r)
    assert p.length_m == pytest.approx(549_907.0, abs=1.0)
    touched = {prob.zones[v[2]].name: v for v in p.vertices if v[2] >= 0}
    assert set(touched) == {"NFZ-1", "NFZ-2", "NFZ-3"}
    assert touched["NFZ-1"][1] > prob.zones[0].y_m  # north of NFZ-1
    assert touched["NFZ-2"][1] < prob.zones[1].y_m  # south of NFZ-2
    assert touched["NFZ-3"][1] > prob.zones[2].y_m  # north of NFZ-3


def test_goal_distance_bound_is_admissible_and_mostly_exact():
    """The heuristic never exceeds the exact free distance to the goal and equals it at most points."""
    prob = random_problem(11, 30)
    zx = np.array([z.x_m for z in prob.zones])
    zy = np.array([z.y_m for z in prob.zones])
    zr = np.array([z.radius_m + prob.margin_m for z in prob.zones])
    grid = ZoneGrid.build(zx, zy, zr, (-200e3, 800e3, -500e3, 500e3))
    goal = (prob.goal.x_m, prob.goal.y_m)
    bound = GoalDistanceBound(goal, grid)
    rng = np.random.default_rng(5)
    exact_hits = 0
    n = 0
    while n < 150:
        x, y = float(rng.uniform(-100e3, 650e3)), float(rng.uniform(-300e3, 300e3))
        if (np.hypot(zx - x, zy - y) <= zr).any():
            continue
        n += 1
        exact = euclidean_lower_bound_m((x, y), goal, np.c_[zx, zy], zr)
        h = bound.distance_m(x, y)
        assert h <= exact * (1 + 1e-9) + 1e-6
        assert h >= math.dist((x, y), goal) - 1e-6
        exact_hits += abs(h - exact) <= 1e-6 * exact
    assert exact_hits >= 0.8 * n
