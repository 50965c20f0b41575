"""Resampling: merging, polygon tolerance, side-aware placement, fewest points, flat-map splits."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import Pose2, Segment, propagate
from gcsplan.trajectory import Trajectory
from gcsplan.waypoints.legs import flat_map_leg_deviation_m, merge_segments, point_arc_distance
from gcsplan.waypoints.resample import MissionWaypoint, ResampleSettings, resample
from gcsplan.zones import CircleZone

R = 150.0
FRAME = LocalFrame(47.0, 8.0)


def chain(start: Pose2, parts: list[tuple[float, float]]) -> Trajectory:
    """A trajectory from (curvature, length) parts."""
    segs = []
    pose = start
    for k, length in parts:
        segs.append(Segment(start=pose, curvature_1pm=k, length_m=length))
        pose = propagate(pose, k, length)
    return Trajectory(segs)


def polygon_deviation(traj: Trajectory, wps: tuple[MissionWaypoint, ...], step: float = 0.2) -> float:
    """Hausdorff distance between the waypoint polygon and the path (both directions, sampled)."""
    px = np.array([w.x_m for w in wps])
    py = np.array([w.y_m for w in wps])
    legs_x, legs_y = [], []
    for i in range(1, len(wps)):
        n = max(2, int(math.hypot(px[i] - px[i - 1], py[i] - py[i - 1]) / step) + 1)
        t = np.linspace(0.0, 1.0, n)
        legs_x.append(px[i - 1] + t * (px[i] - px[i - 1]))
        legs_y.append(py[i - 1] + t * (py[i] - py[i - 1]))
    lx, ly = np.concatenate(legs_x), np.concatenate(legs_y)
    d_poly = np.full(lx.shape[0], math.inf)
    for seg in merge_segments(traj.segments):
        d, _ = point_arc_distance(seg, lx, ly)
        d_poly = np.minimum(d_poly, d)
    smp = traj.sample(step)
    d_path = np.full(smp.shape[0], math.inf)
    for i in range(1, len(wps)):
        ax, ay, bx, by = px[i - 1], py[i - 1], px[i], py[i]
        ux, uy = bx - ax, by - ay
        t = np.clip(((smp[:, 1] - ax) * ux + (smp[:, 2] - ay) * uy) / (ux * ux + uy * uy), 0, 1)
        d_path = np.minimum(d_path, np.hypot(smp[:, 1] - ax - t * ux, smp[:, 2] - ay - t * uy))
    return float(max(d_poly.max(), d_path.max()))


def settings(tol: float, **kw: object) -> ResampleSettings:
    base: dict[str, object] = {"tolerance_m": tol, "flat_map_tolerance_m": tol, "vehicle_turn_radius_m": 0.8 * R}
    base.update(kw)
    return ResampleSettings(**base)  # type: ignore[arg-type]


def test_merge_joins_equal_curvatures_and_keeps_the_path() -> None:
    traj = chain(Pose2(0, 0, 0.3), [(1 / R, 20)] * 5 + [(0.0, 30)] * 3 + [(-1 / R, 10), (-1 / R, 10), (1 / R, 5)])
    merged = merge_segments(traj.segments)
    assert [round(s.length_m, 9) for s in merged] == [100.0, 90.0, 20.0, 5.0]
    joined = Trajectory(merged)
    assert joined.length_m == pytest.approx(traj.length_m)
    assert math.hypot(joined.end.x_m - traj.end.x_m, joined.end.y_m - traj.end.y_m) < 1e-9


@pytest.mark.parametrize("tol", [0.2, 1.0, 5.0])
def test_polygon_stays_within_tolerance_of_a_free_path(tol: float) -> None:
    traj = chain(Pose2(0, 0, 0), [(0.0, 200), (1 / R, 300), (0.0, 100), (-1 / R, 250), (-0.5 / R, 200)])
    rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(tol))
    assert rs.waypoints[0].role == "start" and rs.waypoints[-1].role == "goal"
    assert (rs.waypoints[0].x_m, rs.waypoints[0].y_m) == (0.0, 0.0)
    end = traj.end
    assert math.hypot(rs.waypoints[-1].x_m - end.x_m, rs.waypoints[-1].y_m - end.y_m) < 1e-9
    assert polygon_deviation(traj, rs.waypoints) <= tol * (1 + 1e-6) + 0.2


def test_tighter_tolerance_needs_more_points() -> None:
    traj = chain(Pose2(0, 0, 0), [(1 / R, 2 * math.pi * R * 0.75)])
    counts = [len(resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(t)).waypoints)
              for t in (8.0, 2.0, 0.5, 0.125)]
    assert counts == sorted(counts) and counts[0] < counts[-1]


def test_straddling_uses_no_more_points_than_chords() -> None:
    """Symmetric tolerance: vertices outside, chord midpoints inside - never more than chord points."""
    sweep = 1.5 * math.pi
    traj = chain(Pose2(0, 0, 0), [(1 / R, sweep * R)])
    for tol in (0.5, 2.0, 6.0):
        rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(tol, simplify=False))
        n_vertices = rs.arcs[0].n_vertices
        # chord points: vertices on the arc, sagitta R (1 - cos(delta/2)) <= tol
        delta = 2 * math.acos(1 - tol / R)
        n_chord = math.ceil(sweep / delta) + 1
        assert n_vertices <= n_chord, (tol, n_vertices, n_chord)
        assert rs.arcs[0].placement in ("straddle", "circumscribed")


def test_arc_bending_away_from_a_close_zone_gets_chord_points() -> None:
    """Zone outside the arc, next to it: the polygon must never be closer to it than the arc."""
    traj = chain(Pose2(0, 0, 0), [(0.0, 100), (1 / R, math.pi / 2 * R), (0.0, 100)])
    # the arc centre is (100, 150); put a zone outside, 20.001 m beyond margin 30 from the arc's middle
    ang = -math.pi / 4
    cx, cy = 100 + R * math.cos(ang), 150 + R * math.sin(ang)
    dist = 30.0 + 50.0 + 0.001
    zone = CircleZone(name="z", x_m=cx + dist * math.cos(ang), y_m=cy + dist * math.sin(ang), radius_m=50.0)
    rs = resample(traj, FRAME, zones=[zone], margin_m=30.0, settings=settings(2.0))
    arc = rs.arcs[0]
    assert arc.placement == "chord"
    assert arc.allow_out_m < 1e-3
    for w in rs.waypoints:
        assert math.hypot(w.x_m - zone.x_m, w.y_m - zone.y_m) - zone.radius_m > 30.0


def test_arc_wrapped_around_a_zone_gets_the_circumscribed_polygon() -> None:
    """Zone inside the turn: the polygon stays outside the arc (legs tangent to it)."""
    traj = chain(Pose2(0, 0, 0), [(0.0, 100), (1 / R, math.pi * R), (0.0, 100)])
    zone = CircleZone(name="z", x_m=100.0, y_m=150.0, radius_m=R - 30.0 - 0.001)
    rs = resample(traj, FRAME, zones=[zone], margin_m=30.0, settings=settings(2.0, simplify=False))
    assert rs.arcs[0].placement in ("circumscribed", "outside")
    for w in rs.waypoints:
        assert math.hypot(w.x_m - 100.0, w.y_m - 150.0) >= R - 1e-9


def test_wiggly_primitive_chain_is_simplified() -> None:
    """A search-like chain of tiny alternating turns needs far fewer points than segments."""
    parts = [(((-1) ** i) * (2 / 3) / R, 20.0) for i in range(40)] + [(0.0, 300.0)]
    traj = chain(Pose2(0, 0, 0.1), parts)
    rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(1.0))
    assert rs.n_merged_segments == 41
    assert len(rs.waypoints) < 10
    assert polygon_deviation(traj, rs.waypoints) <= 1.0 + 0.2


def test_flat_map_splits_long_legs() -> None:
    """At 60 N a 200 km east-west line of the local plane is not ArduPilot's flat-map line."""
    frame = LocalFrame(60.0, 10.0)
    traj = chain(Pose2(0, 0, 0.0), [(0.0, 200_000.0)])
    dev = flat_map_leg_deviation_m(frame, 0.0, 0.0, 200_000.0, 0.0)
    assert dev > 100.0
    rs = resample(traj, frame, zones=[], margin_m=0.0, settings=settings(50.0, flat_map_tolerance_m=20.0))
    assert rs.n_split_points > 0
    wps = rs.waypoints
    for a, b in itertools.pairwise(wps):
        assert flat_map_leg_deviation_m(frame, a.x_m, a.y_m, b.x_m, b.y_m) <= 20.0
    plane = resample(traj, frame, zones=[], margin_m=0.0,
                     settings=settings(50.0, flat_map_tolerance_m=20.0, flat_map="plane"))
    assert plane.n_split_points == 0


def test_pass_radius_sign_follows_the_mavlink_convention() -> None:
    traj = chain(Pose2(0, 0, 0), [(0.0, 100), (1 / R, 200), (0.0, 100), (-1 / (2 * R), 300)])
    rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(1.0, simplify=False))
    lefts = [w for w in rs.waypoints if w.curvature_1pm > 0]
    rights = [w for w in rs.waypoints if w.curvature_1pm < 0]
    assert lefts and rights
    assert all(w.pass_radius_m == pytest.approx(-R) for w in lefts)  # counter-clockwise: negative
    assert all(w.pass_radius_m == pytest.approx(2 * R) for w in rights)
    assert all(w.pass_radius_m == 0.0 for w in rs.waypoints if w.role in ("start", "goal"))


def test_anticipation_is_the_tangent_point_distance() -> None:
    traj = chain(Pose2(0, 0, 0), [(0.0, 100), (1 / R, math.pi / 2 * R), (0.0, 100)])
    rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=settings(3.0, simplify=False))
    arc_vertices = [w for w in rs.waypoints if w.role == "arc"]
    assert len(arc_vertices) >= 2  # a quarter turn at a 3 m tolerance needs several vertices
    for w in arc_vertices:
        assert w.anticipation_m == pytest.approx(R * math.tan(abs(w.turn_rad) / 2))
        assert w.anticipation_m > 0.0


def test_settings_are_validated() -> None:
    with pytest.raises(ValueError, match="tolerance_m"):
        settings(0.0)
    with pytest.raises(ValueError, match="slack_fraction"):
        settings(1.0, slack_fraction=0.0)
    with pytest.raises(ValueError, match="switch_model"):
        settings(1.0, hint_limit_m=255.0)
