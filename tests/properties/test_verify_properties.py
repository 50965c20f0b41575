"""Properties of the independent verifier (gcsplan.verify.check), the safety argument of every plan.

Trajectories are random Dubins paths and random chains of constant-curvature segments. The oracle here
shares no code with the verifier: points along each segment come from a rotation about the turn centre,
circle clearance from numpy, polygon clearance from shapely.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gcsplan.planner import dubins
from gcsplan.planner.state_space import Pose2, Segment, propagate
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray
from gcsplan.verify.check import POSITION_TOL_M, YAW_TOL_RAD, verify_trajectory
from gcsplan.zones import CircleZone, PolygonZone

R_MIN_M = 100.0
#: step of the oracle's dense sampling; the distance to a fixed set changes by at most 1 m per metre of
#: path, so the sampled minimum exceeds the exact one by at most half a step
ORACLE_STEP_M = 0.2
FAST = settings(max_examples=100, derandomize=True, deadline=None)

coord = st.floats(-1000.0, 1000.0, allow_nan=False)
yaw = st.floats(-math.pi, math.pi, allow_nan=False)
pose = st.tuples(coord, coord, yaw)
#: curvature / (1 / R_MIN_M): exactly straight, or turning with a radius of at most 1000 R_MIN_M (the planner's
#: primitives and Dubins parts are one or the other; see test_a_nearly_straight_segment_... for the rest)
fraction = st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(1e-3, 1.0), st.floats(-1.0, -1e-3))
piece = st.tuples(fraction, st.floats(5.0, 400.0, allow_nan=False))


def _chain(start: tuple[float, float, float], pieces: list[tuple[float, float]]) -> Trajectory:
    """Segments of curvature ``fraction / R_MIN_M`` and the given lengths, each starting where the last ends."""
    p = Pose2(*start)
    segs = []
    for f, length in pieces:
        segs.append(Segment(start=p, curvature_1pm=f / R_MIN_M, length_m=length))
        p = propagate(p, f / R_MIN_M, length)
    return Trajectory(segs)


@st.composite
def trajectories(draw: st.DrawFn) -> Trajectory:
    """A random Dubins path (R_MIN_M) or a random chain of 1-6 segments with |curvature| <= 1/R_MIN_M."""
    if draw(st.booleans()):
        path = dubins.shortest_path(draw(pose), draw(pose), R_MIN_M)
        assume(path.segments())
        return Trajectory(path.segments())
    return _chain(draw(pose), draw(st.lists(piece, min_size=1, max_size=6)))


def _dense(traj: Trajectory, step_m: float = ORACLE_STEP_M) -> FloatArray:
    """Points every ``step_m`` (and both ends) of every segment: an (N, 2) array, by rotation about the centre."""
    out = []
    for sg in traj.segments:
        x, y, a = sg.start
        k = sg.curvature_1pm
        s = np.linspace(0.0, sg.length_m, math.ceil(sg.length_m / step_m) + 1)
        if abs(k) < 1e-12:  # straight (or so nearly that the arc is off by < 1e-7 m): no finite centre
            out.append(np.column_stack([x + s * math.cos(a), y + s * math.sin(a)]))
            continue
        cx, cy = x - math.sin(a) / k, y + math.cos(a) / k
        c, sn = np.cos(k * s), np.sin(k * s)
        out.append(np.column_stack([cx + c * (x - cx) - sn * (y - cy), cy + sn * (x - cx) + c * (y - cy)]))
    return np.vstack(out)


def _end(traj: Trajectory) -> tuple[float, float, float]:
    x, y = _dense(traj)[-1]
    last = traj.segments[-1]
    return float(x), float(y), last.start.yaw_rad + last.curvature_1pm * last.length_m


@st.composite
def circles_near(draw: st.DrawFn, traj: Trajectory) -> list[CircleZone]:
    """1-4 circles centred near points of ``traj`` (so some come close or cut it)."""
    pts = _dense(traj, 5.0)
    zones = []
    for i in range(draw(st.integers(1, 4))):
        j = draw(st.integers(0, len(pts) - 1))
        ang = draw(st.floats(-math.pi, math.pi))
        off = draw(st.floats(0.0, 400.0))
        zones.append(CircleZone(name=f"c{i}", x_m=float(pts[j, 0] + off * math.cos(ang)),
                                y_m=float(pts[j, 1] + off * math.sin(ang)), radius_m=draw(st.floats(5.0, 300.0))))
    return zones


@st.composite
def polygons_near(draw: st.DrawFn, traj: Trajectory) -> list[PolygonZone]:
    """1-2 star-shaped simple polygons (3-8 vertices) near points of ``traj``."""
    pts = _dense(traj, 5.0)
    out = []
    for i in range(draw(st.integers(1, 2))):
        j = draw(st.integers(0, len(pts) - 1))
        ang = draw(st.floats(-math.pi, math.pi))
        off = draw(st.floats(0.0, 400.0))
        cx, cy = pts[j, 0] + off * math.cos(ang), pts[j, 1] + off * math.sin(ang)
        n = draw(st.integers(3, 8))
        # angles spread around the centre (each in its own sector): a simple polygon with positive area
        base = draw(st.floats(0.0, 2 * math.pi))
        angles = [base + (m + draw(st.floats(0.1, 0.9))) * 2 * math.pi / n for m in range(n)]
        radii = [draw(st.floats(20.0, 300.0)) for _ in range(n)]
        verts = tuple((float(cx + r * math.cos(a)), float(cy + r * math.sin(a)))
                      for a, r in zip(angles, radii, strict=True))
        out.append(PolygonZone(name=f"p{i}", vertices_m=verts))
    return out


def _verify(traj: Trajectory, *, zones: list[CircleZone] = (), polygons: list[PolygonZone] = (),  # type: ignore[assignment]
            start: tuple[float, float, float] | None = None, goal: tuple[float, float, float] | None = None,
            margin_m: float = 0.0, r_min_m: float = R_MIN_M):
    return verify_trajectory(traj, start=start if start is not None else tuple(traj.start),
                             goal=goal if goal is not None else _end(traj), zones=zones, margin_m=margin_m,
                             min_turn_radius_m=r_min_m, polygons=polygons)


# --------------------------------------------------------------------------------------
# clearance is exact
# --------------------------------------------------------------------------------------


@FAST
@given(st.data())
def test_circle_clearance_is_the_exact_minimum_of_dense_sampling(data: st.DataObject) -> None:
    traj = data.draw(trajectories())
    zones = data.draw(circles_near(traj))
    rep = _verify(traj, zones=zones)
    pts = _dense(traj)
    for z in zones:
        sampled = float((np.hypot(pts[:, 0] - z.x_m, pts[:, 1] - z.y_m) - z.radius_m).min())
        exact = rep.zone_min_clearance_m[z.name]
        assert sampled >= exact - 1e-6, (z, sampled, exact)  # never above what the path really comes to
        assert sampled - exact <= 0.5 * ORACLE_STEP_M + 1e-6, (z, sampled, exact)  # and not below it either
        # the reported arc length is where it happens
        q = traj.pose_at(rep.zone_min_clearance_at_m[z.name])
        assert math.hypot(q.x_m - z.x_m, q.y_m - z.y_m) - z.radius_m == pytest.approx(exact, abs=1e-6)
    assert rep.min_clearance_m == min(rep.zone_min_clearance_m.values())


def test_a_nearly_straight_segment_gets_the_clearance_of_the_straight_line() -> None:
    """Found by these properties: a curvature of ~1e-123 1/m put the arc's centre 4e122 m away and the closed
    form lost every digit (-5 m reported for -4.16 m); such an arc is now measured as its chord."""
    traj = Trajectory([Segment(start=Pose2(0.0, 0.0, 1.0), curvature_1pm=2.4e-123, length_m=5.0)])
    zone = CircleZone(name="c", x_m=1.0, y_m=0.0, radius_m=5.0)
    rep = _verify(traj, zones=[zone])
    assert rep.zone_min_clearance_m["c"] == pytest.approx(math.sin(1.0) - 5.0, abs=1e-9)


@FAST
@given(start=pose, k_1pm=st.floats(1e-12, 1e-5).flatmap(lambda v: st.sampled_from([v, -v])),
       length_m=st.floats(50.0, 5000.0), cx=coord, cy=coord)
def test_the_clearance_of_a_slightly_curved_arc_is_exact_against_dense_sampling(
        start: tuple[float, float, float], k_1pm: float, length_m: float, cx: float, cy: float) -> None:
    """Across the switch between the arc formula and the chord (very large radii), the clearance stays within
    the sampling error of the truth and never above it."""
    traj = Trajectory([Segment(start=Pose2(*start), curvature_1pm=k_1pm, length_m=length_m)])
    zone = CircleZone(name="c", x_m=cx, y_m=cy, radius_m=1.0)
    rep = _verify(traj, zones=[zone])
    # the oracle: points on the arc by the chord form (exact for any curvature; the sampler's closed form, like
    # the verifier's old one, loses digits at radii of 1e12 m)
    x0, y0, yaw0 = start
    s = np.arange(0.0, length_m + 0.05, 0.05).clip(max=length_m)
    chord = 2.0 * np.sin(k_1pm * s / 2.0) / k_1pm
    px, py = x0 + chord * np.cos(yaw0 + k_1pm * s / 2.0), y0 + chord * np.sin(yaw0 + k_1pm * s / 2.0)
    sampled = float(np.hypot(px - cx, py - cy).min()) - 1.0
    assert rep.zone_min_clearance_m["c"] <= sampled + 1e-6
    assert rep.zone_min_clearance_m["c"] >= sampled - 0.05


def _polygon_signed(poly: PolygonZone, pts: FloatArray) -> FloatArray:
    shape = shapely.Polygon(poly.vertices_m)
    d = shapely.distance(shape.exterior, shapely.points(pts[:, 0], pts[:, 1]))
    inside = shapely.contains_xy(shape, pts[:, 0], pts[:, 1])
    return np.where(inside, -d, d)


@FAST
@given(st.data())
def test_polygon_clearance_is_the_exact_minimum_of_dense_sampling(data: st.DataObject) -> None:
    traj = data.draw(trajectories())
    polys = data.draw(polygons_near(traj))
    rep = _verify(traj, polygons=polys)
    pts = _dense(traj)
    for p in polys:
        sampled = float(_polygon_signed(p, pts).min())
        got = rep.zone_min_clearance_m[p.name]
        if got > 0.0:
            # outside: the closed form is exact
            assert sampled >= got - 1e-6, (p, sampled, got)
            assert sampled - got <= 0.5 * ORACLE_STEP_M + 1e-6, (p, sampled, got)
        else:
            # the path enters (or touches) the polygon: the verifier says so, with the depth of its own samples
            assert sampled <= 0.5 * ORACLE_STEP_M + 1e-6, (p, sampled, got)
            assert abs(sampled - got) <= 0.5 * (R_MIN_M / 200.0) + 0.5 * ORACLE_STEP_M + 1e-6, (p, sampled, got)
        if sampled < -1e-6:
            assert not rep.ok and any(f"zone '{p.name}'" in m for m in rep.problems)


@FAST
@given(st.data(), st.floats(0.0, 200.0))
def test_margin_is_enforced_strictly_from_the_exact_clearance(data: st.DataObject, margin_m: float) -> None:
    traj = data.draw(trajectories())
    zones = data.draw(circles_near(traj))
    rep = _verify(traj, zones=zones, margin_m=margin_m)
    for z in zones:
        violated = any(f"zone '{z.name}'" in m for m in rep.problems)
        assert violated == (not rep.zone_min_clearance_m[z.name] > margin_m)
    assert rep.ok == all(v > margin_m for v in rep.zone_min_clearance_m.values())


# --------------------------------------------------------------------------------------
# curvature bound
# --------------------------------------------------------------------------------------


@FAST
@given(pose, st.lists(piece, min_size=1, max_size=5), st.data(), st.floats(1e-7, 1.0), st.sampled_from([1.0, -1.0]))
def test_a_segment_tighter_than_r_min_is_rejected_and_one_at_r_min_accepted(
        start: tuple[float, float, float], pieces: list[tuple[float, float]], data: st.DataObject,
        excess: float, side: float) -> None:
    i = data.draw(st.integers(0, len(pieces) - 1))
    at_limit = [*pieces[:i], (side, pieces[i][1]), *pieces[i + 1:]]
    rep = _verify(_chain(start, at_limit))
    assert rep.ok, rep.problems
    tight = [*pieces[:i], (side * (1.0 + excess), pieces[i][1]), *pieces[i + 1:]]
    rep = _verify(_chain(start, tight))
    assert any(m.startswith(f"segment {i}: |curvature|") and "exceeds 1/R_min" in m for m in rep.problems), rep.problems
    assert not rep.ok
    assert rep.max_abs_curvature_1pm == abs(side * (1.0 + excess) / R_MIN_M)


# --------------------------------------------------------------------------------------
# start and goal poses
# --------------------------------------------------------------------------------------

error_m = st.floats(1.01 * POSITION_TOL_M, 500.0)
error_rad = st.floats(1.01 * YAW_TOL_RAD, math.pi - 1e-3)


@FAST
@given(st.data(), st.sampled_from(["start", "goal"]), error_m, yaw)
def test_a_pose_position_error_beyond_tolerance_is_reported(data: st.DataObject, which: str, err_m: float,
                                                            direction: float) -> None:
    traj = data.draw(trajectories())
    x, y, a = tuple(traj.start) if which == "start" else _end(traj)
    off = (x + err_m * math.cos(direction), y + err_m * math.sin(direction), a)
    rep = _verify(traj, **{which: off})  # type: ignore[arg-type]
    assert any(m.startswith(f"{which} pose missed by") for m in rep.problems), rep.problems
    assert not rep.ok
    got = rep.start_position_error_m if which == "start" else rep.goal_position_error_m
    assert math.isclose(got, err_m, rel_tol=1e-6, abs_tol=1e-6)


@FAST
@given(st.data(), st.sampled_from(["start", "goal"]), error_rad, st.sampled_from([1.0, -1.0]))
def test_a_pose_yaw_error_beyond_tolerance_is_reported(data: st.DataObject, which: str, err_rad: float,
                                                       sign: float) -> None:
    traj = data.draw(trajectories())
    x, y, a = tuple(traj.start) if which == "start" else _end(traj)
    rep = _verify(traj, **{which: (x, y, a + sign * err_rad + 2 * math.pi)})  # type: ignore[arg-type]
    assert any(m.startswith(f"{which} pose missed by") for m in rep.problems), rep.problems
    got = rep.start_yaw_error_rad if which == "start" else rep.goal_yaw_error_rad
    assert math.isclose(got, err_rad, rel_tol=1e-6, abs_tol=1e-9)


@FAST
@given(st.data(), st.floats(0.0, 0.5), yaw)
def test_pose_errors_within_tolerance_pass(data: st.DataObject, frac: float, direction: float) -> None:
    traj = data.draw(trajectories())
    x, y, a = _end(traj)
    e = frac * POSITION_TOL_M
    rep = _verify(traj, goal=(x + e * math.cos(direction), y + e * math.sin(direction), a + frac * YAW_TOL_RAD))
    assert rep.ok, rep.problems
