"""The compiled polygon loops and the shortcuts of their callers give the same bits as the numpy code they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcsplan import polygon_geometry as geom
from gcsplan.asflown import precompensate as pc
from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.polygon_geometry import CheckedShape, PolygonSet, SlackWindow, polygons_clear
from gcsplan.trajectory import Trajectory
from gcsplan.verify import verify_trajectory
from gcsplan.waypoints import resample as rs
from gcsplan.waypoints.corners import ResampleSettings
from gcsplan.waypoints.legs import leg_polygon_clearance
from gcsplan.zones import PolygonZone

# --------------------------------------------------------------------------------------------
# the numpy implementations the kernels replace (as they were)
# --------------------------------------------------------------------------------------------


def _ref_inside(v: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = geom.edges(v)
    X, Y = px[:, None], py[:, None]
    straddle = (y0[None, :] > Y) != (y1[None, :] > Y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0[None, :] + (Y - y0[None, :]) * (x1 - x0)[None, :] / (y1 - y0)[None, :]
    return np.asarray((straddle & (xc > X)).sum(axis=1) % 2 == 1)


def _ref_boundary(v: np.ndarray, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = geom.edges(v)
    d, t = geom._point_edge(px[:, None], py[:, None], x0[None, :], y0[None, :], x1[None, :], y1[None, :])
    j = np.argmin(d, axis=1)
    rows = np.arange(px.shape[0])
    tt = t[rows, j]
    q = np.column_stack([x0[j] + tt * (x1[j] - x0[j]), y0[j] + tt * (y1[j] - y0[j])])
    return d[rows, j], q


def _ref_line(ax: float, ay: float, bx: float, by: float, v: np.ndarray) -> tuple[float, float]:
    x0, y0, x1, y1 = geom.edges(v)
    hit, u_hit = geom._seg_seg_intersection(ax, ay, bx, by, x0, y0, x1, y1)
    if hit.any():
        return 0.0, float(u_hit[hit].min())
    best, best_u = math.inf, 0.0
    for (px, py), u in (((ax, ay), 0.0), ((bx, by), 1.0)):
        d, _ = geom._point_edge(np.float64(px), np.float64(py), x0, y0, x1, y1)
        m = float(d.min())
        if m < best:
            best, best_u = m, u
    d, t = geom._point_edge(v[:, 0], v[:, 1], np.float64(ax), np.float64(ay), np.float64(bx), np.float64(by))
    j = int(np.argmin(d))
    if float(d[j]) < best:
        best, best_u = float(d[j]), float(t[j])
    return best, best_u


def _cases(seed: int, n_cases: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Random polygons and points; every third case on a small integer grid (ties, vertices on legs)."""
    rng = np.random.default_rng(seed)
    out = []
    for c in range(n_cases):
        n = int(rng.integers(3, 12))
        m = int(rng.integers(1, 40))
        if c % 3 == 0:
            v = rng.integers(-5, 5, size=(n, 2)).astype(float)
            px = rng.integers(-6, 6, size=m).astype(float)
            py = rng.integers(-6, 6, size=m).astype(float)
        else:
            v = rng.normal(size=(n, 2)) * 1000.0 + rng.normal(size=2) * 3000.0
            px = rng.normal(size=m) * 2000.0 + v[0, 0]
            py = rng.normal(size=m) * 2000.0 + v[0, 1]
        out.append((v, px, py))
    return out


def test_points_match_numpy_bit_for_bit() -> None:
    for v, px, py in _cases(1, 600):
        d, q = geom.point_boundary_distance(v, px, py)
        rd, rq = _ref_boundary(v, px, py)
        assert d.tobytes() == rd.tobytes()
        assert q.tobytes() == rq.tobytes()
        inside = geom.points_inside(v, px, py)
        assert inside.tolist() == _ref_inside(v, px, py).tolist()
        sd = geom.point_signed_distance(v, px, py)
        assert sd.tobytes() == np.where(_ref_inside(v, px, py), -rd, rd).tobytes()


def test_lines_match_numpy_bit_for_bit() -> None:
    for v, px, py in _cases(2, 600):
        for i in range(px.shape[0]):
            j = (i + 1) % px.shape[0]  # j == i: a zero-length leg
            got = geom.line_polygon_distance(float(px[i]), float(py[i]), float(px[j]), float(py[j]), v)
            ref = _ref_line(float(px[i]), float(py[i]), float(px[j]), float(py[j]), v)
            assert np.array(got).tobytes() == np.array(ref).tobytes()


def test_simplifier_polygon_check_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    frac = np.linspace(0.0, 1.0, 9)
    for c in range(300):
        polys = [geom.counter_clockwise(v) for v, _, _ in _cases(100 + c, 1 + c % 3)]
        slack = np.abs(rng.normal(size=(20, 1 + len(polys)))) * 200.0
        lo, hi = sorted(int(k) for k in rng.integers(0, 21, size=2))
        margin, keep = 50.0, float(rng.choice([0.5, 1.0]))
        ax, ay, bx, by = (float(t) for t in rng.normal(size=4) * 2000.0)
        px, py = rng.normal(size=2) * 2000.0, rng.normal(size=2) * 2000.0
        pv = np.ascontiguousarray(np.vstack(polys))
        starts = np.cumsum([0] + [p.shape[0] for p in polys], dtype=np.int64)
        for leg in (True, False):
            qx, qy = (ax + frac * (bx - ax), ay + frac * (by - ay)) if leg else (px, py)
            ok = True
            for p, v in enumerate(polys):
                need = margin + keep * slack[lo:hi, 1 + p].min() if hi > lo else math.nan
                if hi > lo and not bool((geom.point_signed_distance(v, qx, qy) >= need).all()):
                    ok = False
                if leg and leg_polygon_clearance(ax, ay, bx, by, v) < (
                        margin + keep * slack[lo:hi, 1 + p].min() if hi > lo else math.inf):
                    ok = False
            for far in (math.inf, 0.0):  # never skipped; skipped where the boxes are apart (not exact)
                boxes = np.array([(v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max(), far) for v in polys])
                got = polygons_clear(
                    PolygonSet(vertices=pv, starts=starts, boxes=boxes, first_column=1),
                    CheckedShape(leg=leg, ax_m=ax, ay_m=ay, bx_m=bx, by_m=by, px_m=px, py_m=py, leg_fractions=frac),
                    SlackWindow(slack_m=slack, lo=lo, hi=hi, margin_m=margin, keep=keep))
                if far == math.inf:
                    assert got == ok
                elif ok:
                    assert got


def _ref_band(band: pc.Band, ps: pc.PathSamples, polygons: list[np.ndarray], clearance_m: float, cap_m: float,
              first_index: int) -> pc.Band:
    """:func:`add_polygon_band` without the station filter."""
    lo, hi = band.lo.copy(), band.hi.copy()
    jlo, jhi = band.zone_lo.copy(), band.zone_hi.copy()
    t = np.linspace(-cap_m, cap_m, pc.POLYGON_BAND_SAMPLES)
    mid = pc.POLYGON_BAND_SAMPLES // 2
    for p, verts in enumerate(polygons):
        px = ps.x[:, None] + t[None, :] * ps.nx[:, None]
        py = ps.y[:, None] + t[None, :] * ps.ny[:, None]
        d = _ref_signed(verts, px.ravel(), py.ravel()).reshape(px.shape)
        bad = d < clearance_m
        for k in np.nonzero(bad.any(axis=1))[0]:
            row = bad[k]
            if not row[mid]:
                left = np.nonzero(row[:mid])[0]
                right = np.nonzero(row[mid:])[0]
                if left.size and t[left[-1] + 1] > lo[k]:
                    lo[k], jlo[k] = t[left[-1] + 1], first_index + p
                if right.size and t[mid + right[0] - 1] < hi[k]:
                    hi[k], jhi[k] = t[mid + right[0] - 1], first_index + p
            elif d[k, -1] >= d[k, 0]:
                ok = np.nonzero(~row[mid:])[0]
                if ok.size and t[mid + ok[0]] > lo[k]:
                    lo[k], jlo[k] = t[mid + ok[0]], first_index + p
            else:
                ok = np.nonzero(~row[:mid])[0]
                if ok.size and t[ok[-1]] < hi[k]:
                    hi[k], jhi[k] = t[ok[-1]], first_index + p
    return pc.Band(lo=lo, hi=hi, zone_lo=jlo, zone_hi=jhi)


def _ref_signed(v: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    d, _ = _ref_boundary(v, px, py)
    return np.where(_ref_inside(v, px, py), -d, d)


def _wavy_trajectory() -> Trajectory:
    segs = []
    pose = Pose2(0.0, 0.0, 0.3)
    for i in range(14):
        k = 0.0 if i % 3 == 0 else (1.0 if i % 2 else -1.0) / 150.0
        seg = Segment(start=pose, curvature_1pm=k, length_m=120.0 + 10.0 * i)
        segs.append(seg)
        pose = seg.end
    return Trajectory(segs)


#: a rotated rectangle and a concave L near the wavy path
POLYS = [
    geom.counter_clockwise(np.array([[300.0, 250.0], [700.0, 450.0], [650.0, 550.0], [250.0, 350.0]])),
    geom.counter_clockwise(np.array([[900.0, 0.0], [1200.0, 0.0], [1200.0, 80.0], [980.0, 80.0],
                                     [980.0, 300.0], [900.0, 300.0]])),
]


def test_polygon_band_filter_keeps_the_band() -> None:
    poses = _wavy_trajectory().sample(2.0)
    ps = pc.PathSamples.from_poses(poses)
    band = pc.lateral_band(ps, np.zeros((0, 3)), 52.0, 75.0)
    got = pc.add_polygon_band(band, ps, POLYS, 52.0, 75.0, 0)
    ref = _ref_band(band, ps, POLYS, 52.0, 75.0, 0)
    for a, b in ((got.lo, ref.lo), (got.hi, ref.hi), (got.zone_lo, ref.zone_lo), (got.zone_hi, ref.zone_hi)):
        assert a.tobytes() == b.tobytes()
    assert (got.zone_lo >= 0).any() or (got.zone_hi >= 0).any()  # the polygons do shape the band


@pytest.mark.parametrize("fraction", [1.0, 0.5, 0.05])
def test_far_polygons_leave_the_arc_allowances(fraction: float) -> None:
    settings = ResampleSettings(tolerance_m=5.0, flat_map_tolerance_m=1.0, slack_fraction=fraction,
                                vehicle_turn_radius_m=150.0)
    boxes = [rs._box(v) for v in POLYS]
    for seg in _wavy_trajectory().segments:
        if seg.is_straight:
            continue
        full = rs._slacks(seg, [], 50.0, POLYS)
        fast = rs._slacks(seg, [], 50.0, POLYS, settings, boxes)
        for a, b in zip(full, fast, strict=True):
            assert min(settings.tolerance_m, fraction * a) == min(settings.tolerance_m, fraction * b)


def test_verifier_polygon_scan_matches_the_full_scan() -> None:
    traj = _wavy_trajectory()
    end = traj.segments[-1].end
    polygons = [PolygonZone(name=f"p{i}", vertices_m=tuple(map(tuple, v.tolist()))) for i, v in enumerate(POLYS)]
    rep = verify_trajectory(traj, start=tuple(traj.segments[0].start), goal=(end.x_m, end.y_m, end.yaw_rad),
                            zones=[], margin_m=10.0, min_turn_radius_m=150.0, polygons=polygons)
    for p, v in zip(polygons, POLYS, strict=True):
        best, at, s_base = math.inf, 0.0, 0.0
        for sg in traj.segments:
            x, y, yaw = sg.start
            d, s = geom.segment_polygon_clearance(x, y, yaw, sg.curvature_1pm, sg.length_m, v)
            if d < best:
                best, at = d, s_base + s
            s_base += sg.length_m
        if best <= 0.0:  # the path enters the polygon: the depth from the dense samples
            smp = traj.sample(150.0 / 200.0)
            sd = geom.point_signed_distance(v, smp[:, 1], smp[:, 2])
            k = int(np.argmin(sd))
            if float(sd[k]) < best:
                best, at = float(sd[k]), float(smp[k, 0])
        assert rep.zone_min_clearance_m[p.name] == best
        assert rep.zone_min_clearance_at_m[p.name] == at
    assert rep.zone_min_clearance_m["p0"] > 0.0 >= rep.zone_min_clearance_m["p1"]  # both branches
