"""The independent verifier catches what it must, and agrees with dense sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcsplan.planner import _kernels as kern
from gcsplan.planner import dubins
from gcsplan.planner.state_space import Pose2, Segment, propagate_array
from gcsplan.trajectory import Trajectory
from gcsplan.verify.check import _closest, verify_trajectory
from gcsplan.zones import CircleZone

R = 100.0


def _verify(traj: Trajectory, goal: tuple[float, float, float], zones: list[CircleZone], margin: float = 10.0):
    return verify_trajectory(traj, start=traj.start, goal=goal, zones=zones, margin_m=margin, min_turn_radius_m=R)


def test_valid_dubins_path_is_ok():
    goal = (1000.0, 300.0, 1.0)
    traj = Trajectory(dubins.shortest_path((0.0, 0.0, 0.0), goal, R).segments())
    rep = _verify(traj, goal, [CircleZone(name="far", x_m=500.0, y_m=-800.0, radius_m=50.0)])
    assert rep.ok, rep.problems
    assert rep.min_clearance_zone == "far"
    assert rep.zone_pass_side["far"] == "N"


def test_clearance_violation_is_reported_with_where():
    traj = Trajectory([Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=1000.0)])
    zones = [CircleZone(name="tower", x_m=500.0, y_m=55.0, radius_m=50.0)]
    rep = _verify(traj, (1000.0, 0.0, 0.0), zones, margin=10.0)
    assert not rep.ok
    assert rep.min_clearance_m == pytest.approx(5.0)
    assert rep.min_clearance_at_m == pytest.approx(500.0)
    assert any("clearance to zone 'tower' is 5.000 m at s = 500.0 m, required > 10 m" in p for p in rep.problems)


def test_strict_margin():
    traj = Trajectory([Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=1000.0)])
    zones = [CircleZone(name="edge", x_m=500.0, y_m=60.0, radius_m=50.0)]
    assert not _verify(traj, (1000.0, 0.0, 0.0), zones, margin=10.0).ok  # exactly on the margin fails
    assert _verify(traj, (1000.0, 0.0, 0.0), zones, margin=9.999).ok


def test_curvature_beyond_the_limit():
    traj = Trajectory([Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=1.5 / R, length_m=50.0)])
    rep = _verify(traj, tuple(traj.end), [])
    assert any("exceeds 1/R_min" in p for p in rep.problems)


def test_wrong_goal_pose():
    traj = Trajectory([Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=100.0)])
    rep = _verify(traj, (100.0, 0.0, 0.1), [])
    assert any("goal pose missed" in p for p in rep.problems)
    rep = _verify(traj, (100.5, 0.0, 0.0), [])
    assert any("goal pose missed by 0.5 m" in p for p in rep.problems)


def test_position_gap_is_found_even_if_the_trajectory_was_forged():
    a = Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=100.0)
    b = Segment(start=Pose2(100.0, 2.0, 0.0), curvature_1pm=0.0, length_m=100.0)
    traj = Trajectory([a])
    object.__setattr__(traj, "segments", (a, b))
    object.__setattr__(traj, "_cum_m", (0.0, 100.0, 200.0))
    rep = _verify(traj, (200.0, 2.0, 0.0), [])
    assert any("starts 2 m from the end of segment 0" in p for p in rep.problems)


seg_st = st.tuples(
    st.floats(-500, 500), st.floats(-500, 500), st.floats(-math.pi, math.pi),
    st.sampled_from([0.0, 1 / R, -1 / R, 0.5 / R, -1 / 300.0]), st.floats(1.0, 800.0),
)
pt_st = st.tuples(st.floats(-1500, 1500), st.floats(-1500, 1500))


@given(seg_st, pt_st)
def test_closed_forms_agree_with_each_other_and_with_dense_sampling(seg, pt):
    x, y, yaw, k, length = seg
    px, py = pt
    d_kernel = kern.segment_point_distance(x, y, yaw, k, length, px, py)
    d_verify, s_at = _closest(x, y, yaw, k, length, np.array([px]), np.array([py]))
    assert d_kernel == pytest.approx(float(d_verify[0]), abs=1e-6)
    s = np.linspace(0.0, length, 4001)
    poses = propagate_array(Pose2(x, y, yaw), k, s)
    dense = np.hypot(poses[:, 0] - px, poses[:, 1] - py)
    assert dense.min() >= d_kernel - 1e-6
    # dense sampling converges to the closed form (max error of a chord sample: step^2 / 8R-ish)
    assert dense.min() - d_kernel <= (length / 4000.0) + 1e-6
    # the reported arc length is where that distance is reached
    p_at = propagate_array(Pose2(x, y, yaw), k, np.array([float(s_at[0])]))[0]
    assert math.hypot(p_at[0] - px, p_at[1] - py) == pytest.approx(d_kernel, abs=1e-5)


@given(seg_st)
def test_bbox_contains_the_segment(seg):
    x, y, yaw, k, length = seg
    x0, x1, y0, y1 = kern.segment_bbox(x, y, yaw, k, length)
    poses = propagate_array(Pose2(x, y, yaw), k, np.linspace(0, length, 2001))
    eps = 1e-6
    assert (poses[:, 0] >= x0 - eps).all() and (poses[:, 0] <= x1 + eps).all()
    assert (poses[:, 1] >= y0 - eps).all() and (poses[:, 1] <= y1 + eps).all()
    # tight: the box is reached
    assert poses[:, 0].min() == pytest.approx(x0, abs=length * 0.01 + 1e-6)
    assert poses[:, 1].max() == pytest.approx(y1, abs=length * 0.01 + 1e-6)


def test_trajectory_queries():
    segs = dubins.shortest_path((0.0, 0.0, 0.0), (500.0, 500.0, math.pi / 2), R).segments()
    traj = Trajectory(segs)
    smp = traj.sample(10.0)
    assert smp[0, 0] == 0.0 and smp[-1, 0] == pytest.approx(traj.length_m)
    assert np.all(np.diff(smp[:, 0]) > 0)
    end = traj.pose_at(traj.length_m)
    assert (end.x_m, end.y_m) == pytest.approx((500.0, 500.0), abs=1e-6)
    step = np.hypot(np.diff(smp[:, 1]), np.diff(smp[:, 2]))
    assert step.max() <= 10.0 + 1e-9


def test_trajectory_rejects_gaps():
    from gcsplan.errors import PlanningError

    a = Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=100.0)
    b = Segment(start=Pose2(101.0, 0.0, 0.0), curvature_1pm=0.0, length_m=100.0)
    with pytest.raises(PlanningError, match="does not continue"):
        Trajectory([a, b])
