"""Invariants of Dubins paths (style.md §13): continuity between every segment, end pose, lower bound, rigid
motions, scaling, optimality."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcsplan.planner import dubins
from gcsplan.planner.state_space import Pose2, Segment, propagate
from gcsplan.units import wrap_to_pi

coord = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False)
yaw = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)
radius = st.floats(min_value=1.0, max_value=500.0, allow_nan=False)
pose = st.tuples(coord, coord, yaw)


def _arc_end(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float]:
    """The end of a constant-curvature piece by rotating the start about the turn centre (not ``propagate``)."""
    if k == 0.0:
        return x + length * math.cos(yaw), y + length * math.sin(yaw), yaw
    cx, cy = x - math.sin(yaw) / k, y + math.cos(yaw) / k
    dpsi = k * length
    c, s = math.cos(dpsi), math.sin(dpsi)
    dx, dy = x - cx, y - cy
    return cx + c * dx - s * dy, cy + s * dx + c * dy, yaw + dpsi


def _continuity_errors(path: dubins.DubinsPath, goal: tuple[float, float, float]
                       ) -> tuple[list[tuple[float, float]], tuple[float, float]]:
    """Position and yaw gap at the start of the path and between EVERY pair of consecutive segments (each
    segment's end recomputed independently), and the end pose's error against ``goal``."""
    gaps: list[tuple[float, float]] = []
    x, y, yaw = path.start
    for seg in path.segments():
        sx, sy, syaw = seg.start
        gaps.append((math.hypot(sx - x, sy - y), abs(wrap_to_pi(syaw - yaw))))
        x, y, yaw = _arc_end(sx, sy, syaw, seg.curvature_1pm, seg.length_m)
    return gaps, (math.hypot(x - goal[0], y - goal[1]), abs(wrap_to_pi(yaw - goal[2])))


def test_the_continuity_check_sees_a_gap_between_inner_segments():
    """The check must fail for a break in the middle of a path, not only at its end."""
    path = dubins.shortest_path((0.0, 0.0, 0.0), (0.0, 300.0, math.pi), 100.0)
    segs = path.segments()
    assert len(segs) == 3, path.word
    broken = (segs[0], replace(segs[1], start=Pose2(segs[1].start.x_m + 1.0, *segs[1].start[1:])), segs[2])

    class Forged:
        start = path.start

        @staticmethod
        def segments() -> tuple[Segment, ...]:
            return broken

    gaps, _ = _continuity_errors(Forged(), (0.0, 300.0, math.pi))  # type: ignore[arg-type]
    # the moved middle segment leaves a 1 m gap on both of its sides; the path still starts right
    assert gaps[0][0] < 1e-9
    assert gaps[1][0] == pytest.approx(1.0, abs=1e-9)
    assert gaps[2][0] == pytest.approx(1.0, abs=1e-9)


@given(pose, pose, radius)
def test_every_word_is_continuous_and_reaches_the_goal_pose(start, goal, r):
    paths = dubins.all_paths(start, goal, r)
    assert paths, "at least the CSC words exist for some configuration"
    scale = max(1.0, abs(goal[0] - start[0]) + abs(goal[1] - start[1]) + r)
    for p in paths:
        segs = p.segments()
        assert [s.curvature_1pm for s in segs] == [
            {"L": 1.0, "S": 0.0, "R": -1.0}[c] / r for c, n in zip(p.word, p.lengths_m, strict=True) if n > 0.0]
        assert math.isclose(sum(s.length_m for s in segs), p.length_m, rel_tol=1e-12, abs_tol=1e-9)
        gaps, (dpos, dyaw) = _continuity_errors(p, goal)
        for i, (gpos, gyaw) in enumerate(gaps):
            assert gpos <= 1e-6 * scale, (p.word, i, gpos)
            assert gyaw <= 1e-9 * max(1.0, scale / r), (p.word, i, gyaw)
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
