"""Invariants of Dubins paths (style.md §13): end pose, lower bound, rigid motions, scaling, optimality."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from gcsplan.planner import dubins
from gcsplan.planner.state_space import Pose2, propagate
from gcsplan.units import wrap_to_pi

coord = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False)
yaw = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)
radius = st.floats(min_value=1.0, max_value=500.0, allow_nan=False)
pose = st.tuples(coord, coord, yaw)


def _end_error(path: dubins.DubinsPath, goal: tuple[float, float, float]) -> tuple[float, float]:
    pose_ = path.start
    for seg in path.segments():
        pose_ = propagate(seg.start, seg.curvature_1pm, seg.length_m)
    return math.hypot(pose_.x_m - goal[0], pose_.y_m - goal[1]), abs(wrap_to_pi(pose_.yaw_rad - goal[2]))


@given(pose, pose, radius)
def test_every_word_reaches_the_goal_pose(start, goal, r):
    paths = dubins.all_paths(start, goal, r)
    assert paths, "at least the CSC words exist for some configuration"
    scale = max(1.0, abs(goal[0] - start[0]) + abs(goal[1] - start[1]) + r)
    for p in paths:
        dpos, dyaw = _end_error(p, goal)
        assert dpos <= 1e-6 * scale, (p.word, dpos)
        assert dyaw <= 1e-9 * max(1.0, scale / r), (p.word, dyaw)


@given(pose, pose, radius)
def test_shortest_is_no_longer_than_any_word_and_at_least_the_distance(start, goal, r):
    best = dubins.shortest_path(start, goal, r)
    lengths = [p.length_m for p in dubins.all_paths(start, goal, r)]
    assert best.length_m <= min(lengths) + 1e-9
    assert best.length_m >= math.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-6
    assert best.word in dubins.WORDS


@given(pose, pose, radius, st.floats(-math.pi, math.pi), coord, coord)
def test_length_is_invariant_under_rigid_motion(start, goal, r, rot, tx, ty):
    def move(p: tuple[float, float, float]) -> tuple[float, float, float]:
        c, s = math.cos(rot), math.sin(rot)
        return (c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty, p[2] + rot)

    a = dubins.shortest_path(start, goal, r).length_m
    b = dubins.shortest_path(move(start), move(goal), r).length_m
    assert math.isclose(a, b, rel_tol=1e-7, abs_tol=1e-6 * r)


@given(pose, pose, radius, st.floats(0.1, 10.0))
def test_length_scales_with_the_radius(start, goal, r, k):
    a = dubins.shortest_path(start, goal, r).length_m
    s2 = (start[0] * k, start[1] * k, start[2])
    g2 = (goal[0] * k, goal[1] * k, goal[2])
    b = dubins.shortest_path(s2, g2, r * k).length_m
    assert math.isclose(b, k * a, rel_tol=1e-7, abs_tol=1e-6 * r * k)


@given(pose, pose, radius)
def test_segments_respect_the_curvature_limit(start, goal, r):
    for seg in dubins.shortest_path(start, goal, r).segments():
        assert abs(seg.curvature_1pm) <= 1.0 / r * (1 + 1e-12)
        assert seg.length_m > 0


@given(pose, st.lists(st.sampled_from([-1.0, -2 / 3, -1 / 3, 0.0, 1 / 3, 2 / 3, 1.0]), min_size=1, max_size=12),
       radius, st.floats(0.05, 2.0))
def test_dubins_heuristic_is_admissible_for_primitive_chains(start, fractions, r, lp_over_r):
    """The Dubins length to the end of any chain of primitives is <= the chain's length (Eq. 23-24)."""
    lp = lp_over_r * r
    p = Pose2(*start)
    for f in fractions:
        p = propagate(p, f / r, lp)
    # up to numerical noise: a vanishing straight part is computed as sqrt(~1e-16), i.e. ~1e-8 radii
    assert dubins.shortest_length_m(start, p, r) <= len(fractions) * lp + 1e-7 * r + 1e-6
