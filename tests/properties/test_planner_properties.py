"""Invariants of the planner (paper mode) on random small scenes, solvable or not.

A solved plan starts at the start pose, ends at the goal pose, is continuous, never turns tighter than
R_min and keeps the margin according to the independent verifier; an unsolved one has a failure status
and a reason; the same problem gives the same result. Segment ends are recomputed here by rotation about
the turn centre, not with the planner's propagation.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from gcsplan.app.solve import verify
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchResult
from gcsplan.planner.search import plan_path
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import PlannerConfig
from gcsplan.trajectory import Trajectory
from gcsplan.units import wrap_to_pi
from gcsplan.zones import CircleZone

R_MIN_M = 100.0
CONFIG = PlannerConfig.for_radius(R_MIN_M, node_limit=20_000)
FAST = settings(max_examples=120, derandomize=True, deadline=None)

angle = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def scenes(draw: st.DrawFn) -> PlanningProblem:
    """Start at the origin, the goal 300-2000 m away, 0-4 circles of 20-300 m near the line, margin 0-50 m.

    Nothing keeps the zones off the start or the goal, or leaves a way between them: some scenes have no plan.
    """
    dist = draw(st.floats(300.0, 2000.0))
    bearing = draw(angle)
    gx, gy = dist * math.cos(bearing), dist * math.sin(bearing)
    zones = []
    for i in range(draw(st.integers(0, 4))):
        along = draw(st.floats(0.3, 1.1)) * dist
        across = draw(st.floats(-500.0, 500.0))
        zones.append(CircleZone(
            name=f"z{i}", x_m=along * math.cos(bearing) - across * math.sin(bearing),
            y_m=along * math.sin(bearing) + across * math.cos(bearing), radius_m=draw(st.floats(20.0, 300.0))))
    return PlanningProblem(start=Pose2(0.0, 0.0, draw(angle)), goal=Pose2(gx, gy, draw(angle)), zones=tuple(zones),
                           margin_m=draw(st.floats(0.0, 50.0)), min_turn_radius_m=R_MIN_M)


def _end(x: float, y: float, a: float, k: float, length: float) -> tuple[float, float, float]:
    """The end of a constant-curvature piece by rotating its start about the turn centre."""
    if k == 0.0:
        return x + length * math.cos(a), y + length * math.sin(a), a
    cx, cy = x - math.sin(a) / k, y + math.cos(a) / k
    c, s = math.cos(k * length), math.sin(k * length)
    return cx + c * (x - cx) - s * (y - cy), cy + s * (x - cx) + c * (y - cy), a + k * length


def _check_solved(problem: PlanningProblem, res: SearchResult) -> None:
    segs = res.segments
    assert segs, "a solved plan has segments"
    assert res.failure_reason == ""
    # starts at the start pose
    s0 = segs[0].start
    assert math.hypot(s0.x_m - problem.start.x_m, s0.y_m - problem.start.y_m) <= 1e-9
    assert abs(wrap_to_pi(s0.yaw_rad - problem.start.yaw_rad)) <= 1e-12
    # continuous: every segment starts where the one before ends; and ends at the goal pose
    x, y, a = s0
    for i, sg in enumerate(segs):
        assert sg.length_m > 0.0, (i, sg)
        assert abs(sg.curvature_1pm) <= (1.0 + 1e-12) / R_MIN_M, (i, sg.curvature_1pm)
        assert math.hypot(sg.start.x_m - x, sg.start.y_m - y) <= 1e-6, (i, sg.start, (x, y))
        assert abs(wrap_to_pi(sg.start.yaw_rad - a)) <= 1e-9, (i, sg.start.yaw_rad, a)
        x, y, a = _end(*sg.start, sg.curvature_1pm, sg.length_m)
    assert math.hypot(x - problem.goal.x_m, y - problem.goal.y_m) <= 1e-3, ((x, y), problem.goal)
    assert abs(wrap_to_pi(a - problem.goal.yaw_rad)) <= 1e-6, (a, problem.goal.yaw_rad)
    # the independent verifier: margin kept (strictly) to every zone, inside the region, no gap, no tight turn
    rep = verify(problem, CONFIG, Trajectory(segs))
    assert rep.ok, rep.problems
    for name, clearance in rep.zone_min_clearance_m.items():
        assert clearance > problem.margin_m, (name, clearance, problem.margin_m)
    assert rep.sampled_min_clearance_m >= rep.min_clearance_m - 1e-6


@FAST
@given(scenes())
def test_a_plan_is_sound_or_says_why_not(problem: PlanningProblem) -> None:
    res = plan_path(problem, CONFIG)
    assert isinstance(res.status, PlanStatus)
    if res.status is PlanStatus.SOLVED:
        _check_solved(problem, res)
    else:
        assert res.segments == ()
        assert isinstance(res.failure_reason, str) and res.failure_reason.strip(), res
        assert "\n" not in res.failure_reason
        if res.status is PlanStatus.START_IN_ZONE:
            assert any(math.hypot(z.x_m, z.y_m) <= z.radius_m + problem.margin_m for z in problem.zones)
        if res.status is PlanStatus.GOAL_IN_ZONE:
            assert any(math.hypot(z.x_m - problem.goal.x_m, z.y_m - problem.goal.y_m) <= z.radius_m + problem.margin_m
                       for z in problem.zones)


@settings(max_examples=20, derandomize=True, deadline=None)
@given(scenes())
def test_the_same_problem_gives_the_same_result(problem: PlanningProblem) -> None:
    a = plan_path(problem, CONFIG)
    b = plan_path(problem, CONFIG)
    assert (a.status, a.failure_reason, a.dubins_word) == (b.status, b.failure_reason, b.dubins_word)
    assert a.segments == b.segments  # bit for bit
    assert (a.expanded_nodes, a.generated_nodes, a.open_size_at_end) == (b.expanded_nodes, b.generated_nodes,
                                                                         b.open_size_at_end)
    assert (a.trace.f_m.tobytes(), a.trace.x_m.tobytes()) == (b.trace.f_m.tobytes(), b.trace.x_m.tobytes())


def test_the_scenes_include_both_outcomes() -> None:
    """The property above is only worth something if the random scenes give plans and failures."""
    seen: set[bool] = set()

    @settings(max_examples=60, derandomize=True, deadline=None, database=None)
    @given(scenes())
    def collect(problem: PlanningProblem) -> None:
        seen.add(plan_path(problem, CONFIG).status is PlanStatus.SOLVED)

    collect()
    assert seen == {True, False}
