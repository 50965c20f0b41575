"""Polygon geometry in the local plane (numpy): exact distances between path segments and polygons.

Used by the verifier, the resampler, the as-flown checks, the figures and the GeoJSON writer.
The planner has its own compiled implementation (:mod:`gcsplan.planner._kernels_poly`); this one
is written independently so that the verifier cross-checks the planner.

A polygon is an (n, 2) array of (east_m, north_m) vertices, counter-clockwise, without the
closing vertex; its edges are straight in the local plane. Distances are to the polygon's
boundary; :func:`point_signed_distance` is negative inside.

Exactness: the minimum distance between a constant-curvature segment (line or arc) and a straight
edge is attained at an intersection (distance 0), at an end of either, or at an interior pair
where the connecting line is normal to both curves. For an arc that pair lies on the line
through the arc's centre perpendicular to the edge (the foot of the centre on the edge), so the
minimum is the least of: arc ends to the edge, edge ends to the arc (radially, where their angle
lies in the arc's sweep) and ``|h - R|`` at the foot (where it lies on the edge and its angle in the
sweep). At a convex vertex the clearance is therefore decided by the point-arc distance.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from gcsplan.units import BoolArray, FloatArray

#: relative tolerance of the orientation tests of segment intersection
_EPS = 1e-12


def as_vertices(vertices: object) -> FloatArray:
    """An (n, 2) float array of vertices (a copy)."""
    v = np.array(vertices, dtype=np.float64).reshape(-1, 2)
    return v


def signed_area(vertices: FloatArray) -> float:
    """Shoelace area (m²): positive for counter-clockwise vertices."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def counter_clockwise(vertices: FloatArray) -> FloatArray:
    """The vertices in counter-clockwise order (reversed when clockwise)."""
    v = as_vertices(vertices)
    return v if signed_area(v) > 0 else v[::-1].copy()


def edges(vertices: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(x0, y0, x1, y1) of every edge, each of shape (n,); edge i runs from vertex i to vertex i+1."""
    v = vertices
    w = np.roll(v, -1, axis=0)
    return v[:, 0].copy(), v[:, 1].copy(), w[:, 0].copy(), w[:, 1].copy()


def first_crossing(vertices: FloatArray) -> tuple[int, int] | None:
    """The first pair of edges (i, j) that cross or touch other than at their shared vertex, or None.

    Adjacent edges only fail when they fold back onto each other (collinear, opposite directions).
    """
    x0, y0, x1, y1 = edges(vertices)
    n = x0.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            adjacent = j == i + 1 or (i == 0 and j == n - 1)
            if adjacent:
                # shared vertex: they fail only when collinear and overlapping
                a = (x1[i] - x0[i], y1[i] - y0[i])
                b = (x1[j] - x0[j], y1[j] - y0[j])
                cr = a[0] * b[1] - a[1] * b[0]
                dot = a[0] * b[0] + a[1] * b[1]
                scale = math.hypot(*a) * math.hypot(*b)
                if abs(cr) <= _EPS * scale and dot < 0:
                    return i, j
                continue
            if _segments_touch(x0[i], y0[i], x1[i], y1[i], x0[j], y0[j], x1[j], y1[j]):
                return i, j
    return None


def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _segments_touch(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float) -> bool:
    scale = max(abs(bx - ax), abs(by - ay), abs(dx - cx), abs(dy - cy), 1e-300) ** 2
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    tol = _EPS * scale
    if ((o1 > tol and o2 < -tol) or (o1 < -tol and o2 > tol)) and (
            (o3 > tol and o4 < -tol) or (o3 < -tol and o4 > tol)):
        return True

    def on(px: float, py: float, qx: float, qy: float, rx: float, ry: float, o: float) -> bool:
        return abs(o) <= tol and min(px, qx) - 1e-12 <= rx <= max(px, qx) + 1e-12 and \
            min(py, qy) - 1e-12 <= ry <= max(py, qy) + 1e-12

    return (on(ax, ay, bx, by, cx, cy, o1) or on(ax, ay, bx, by, dx, dy, o2)
            or on(cx, cy, dx, dy, ax, ay, o3) or on(cx, cy, dx, dy, bx, by, o4))


# --------------------------------------------------------------------------------------------
# points
# --------------------------------------------------------------------------------------------


def points_inside(vertices: FloatArray, px: FloatArray, py: FloatArray) -> BoolArray:
    """Even-odd test of points (N,) against the polygon; points on the boundary may go either way.

    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> points_inside(sq, np.array([1.0, 3.0]), np.array([1.0, 1.0])).tolist()
    [True, False]
    """
    px = np.asarray(px, dtype=np.float64)
    py = np.asarray(py, dtype=np.float64)
    x0, y0, x1, y1 = edges(vertices)
    X, Y = px[:, None], py[:, None]
    straddle = (y0[None, :] > Y) != (y1[None, :] > Y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0[None, :] + (Y - y0[None, :]) * (x1 - x0)[None, :] / (y1 - y0)[None, :]
    hits = straddle & (xc > X)
    out: BoolArray = (hits.sum(axis=1) % 2) == 1
    return out


def _point_edge(px: Any, py: Any, x0: Any, y0: Any, x1: Any, y1: Any) -> tuple[FloatArray, FloatArray]:
    """Distance from points to edges (broadcast) and the edge parameter t in [0, 1] of the foot."""
    dx, dy = x1 - x0, y1 - y0
    ll = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ll > 0, ((px - x0) * dx + (py - y0) * dy) / np.where(ll > 0, ll, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(px - (x0 + t * dx), py - (y0 + t * dy)), t


def point_boundary_distance(vertices: FloatArray, px: FloatArray, py: FloatArray
                            ) -> tuple[FloatArray, FloatArray]:
    """Distance (N,) from each point to the polygon boundary and the nearest boundary point (N, 2)."""
    px = np.asarray(px, dtype=np.float64)
    py = np.asarray(py, dtype=np.float64)
    x0, y0, x1, y1 = edges(vertices)
    d, t = _point_edge(px[:, None], py[:, None], x0[None, :], y0[None, :], x1[None, :], y1[None, :])
    j = np.argmin(d, axis=1)
    rows = np.arange(px.shape[0])
    tt = t[rows, j]
    q = np.column_stack([x0[j] + tt * (x1[j] - x0[j]), y0[j] + tt * (y1[j] - y0[j])])
    return d[rows, j], q


def point_signed_distance(vertices: FloatArray, px: FloatArray, py: FloatArray) -> FloatArray:
    """Distance (N,) from points to the boundary, negative inside the polygon.

    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> point_signed_distance(sq, np.array([1.0, 5.0]), np.array([1.0, 6.0])).tolist()
    [-1.0, 5.0]
    """
    d, _ = point_boundary_distance(vertices, px, py)
    return np.where(points_inside(vertices, px, py), -d, d)


# --------------------------------------------------------------------------------------------
# path segments
# --------------------------------------------------------------------------------------------


def _seg_seg_intersection(ax: float, ay: float, bx: float, by: float, x0: FloatArray, y0: FloatArray,
                          x1: FloatArray, y1: FloatArray) -> tuple[BoolArray, FloatArray]:
    """Whether segment A→B meets each edge, and the parameter u in [0, 1] along A→B where it does."""
    rx, ry = bx - ax, by - ay
    sx, sy = x1 - x0, y1 - y0
    den = rx * sy - ry * sx
    qx, qy = x0 - ax, y0 - ay
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (qx * sy - qy * sx) / den
        v = (qx * ry - qy * rx) / den
    ok = (den != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    return ok, np.where(ok, u, 0.0)


def line_polygon_distance(ax: float, ay: float, bx: float, by: float, vertices: FloatArray
                          ) -> tuple[float, float]:
    """Exact distance between the straight segment A→B and the polygon boundary (0 where they meet),
    and the parameter u in [0, 1] along A→B of the closest point."""
    x0, y0, x1, y1 = edges(vertices)
    hit, u_hit = _seg_seg_intersection(ax, ay, bx, by, x0, y0, x1, y1)
    if hit.any():
        return 0.0, float(u_hit[hit].min())
    best, best_u = math.inf, 0.0
    for (px, py), u in (((ax, ay), 0.0), ((bx, by), 1.0)):
        d, _ = _point_edge(np.float64(px), np.float64(py), x0, y0, x1, y1)
        m = float(d.min())
        if m < best:
            best, best_u = m, u
    # edge ends to the segment
    vx, vy = vertices[:, 0], vertices[:, 1]
    d, t = _point_edge(vx, vy, np.float64(ax), np.float64(ay), np.float64(bx), np.float64(by))
    j = int(np.argmin(d))
    if float(d[j]) < best:
        best, best_u = float(d[j]), float(t[j])
    return best, best_u


def arc_polygon_distance(cx: float, cy: float, radius_m: float, a0_rad: float, side: float, sweep_rad: float,
                         vertices: FloatArray) -> tuple[float, float]:
    """Exact distance between an arc and the polygon boundary (0 where they meet), and the swept
    angle (rad, in [0, sweep]) of the arc's closest point.

    The arc has centre (cx, cy), radius R, starts at polar angle ``a0_rad`` and turns ``side``
    (+1 counter-clockwise, -1 clockwise) through ``sweep_rad``.
    """
    x0, y0, x1, y1 = edges(vertices)
    r = radius_m

    def travel(ang: FloatArray) -> FloatArray:
        return np.asarray(np.mod(side * (ang - a0_rad), 2.0 * math.pi), dtype=np.float64)

    tol = 1e-12 * max(1.0, sweep_rad)
    best, best_t = math.inf, 0.0
    # intersections of the circle with each edge
    dx, dy = x1 - x0, y1 - y0
    fx, fy = x0 - cx, y0 - cy
    a = dx * dx + dy * dy
    b = 2.0 * (fx * dx + fy * dy)
    c = fx * fx + fy * fy - r * r
    disc = b * b - 4.0 * a * c
    okd = (disc >= 0) & (a > 0)
    sq = np.sqrt(np.where(okd, disc, 0.0))
    for sgn in (-1.0, 1.0):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-b + sgn * sq) / (2.0 * np.where(a > 0, a, 1.0))
        ok = okd & (t >= 0) & (t <= 1)
        if ok.any():
            tr = travel(np.arctan2(fy + t * dy, fx + t * dx))
            on = ok & (tr <= sweep_rad + tol)
            if on.any():
                best, best_t = 0.0, min(best_t if best == 0.0 else math.inf, float(tr[on].min()))
    if best == 0.0:
        return 0.0, best_t
    # arc ends to the edges
    a1 = a0_rad + side * sweep_rad
    for ang, tr0 in ((a0_rad, 0.0), (a1, sweep_rad)):
        px, py = cx + r * math.cos(ang), cy + r * math.sin(ang)
        d, _ = _point_edge(np.float64(px), np.float64(py), x0, y0, x1, y1)
        m = float(d.min())
        if m < best:
            best, best_t = m, tr0
    # vertices (edge ends) to the arc, radially
    vx, vy = vertices[:, 0] - cx, vertices[:, 1] - cy
    dv = np.hypot(vx, vy)
    trv = travel(np.arctan2(vy, vx))
    on = (trv <= sweep_rad + tol) & (dv > 0)
    if on.any():
        dd = np.where(on, np.abs(dv - r), math.inf)
        j = int(np.argmin(dd))
        if float(dd[j]) < best:
            best, best_t = float(dd[j]), float(min(trv[j], sweep_rad))
    # foot of the centre on each edge
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = np.where(a > 0, -(fx * dx + fy * dy) / np.where(a > 0, a, 1.0), -1.0)
    onf = (tf >= 0) & (tf <= 1)
    if onf.any():
        gx, gy = fx + tf * dx, fy + tf * dy
        h = np.hypot(gx, gy)
        # the centre on the edge line: the radial normal to the edge, either way
        nx, ny = dy, -dx
        angs = [np.where(h > 0, np.arctan2(gy, gx), np.arctan2(ny, nx))]
        angs.append(np.where(h > 0, angs[0], np.arctan2(-ny, -nx)))
        for angv in angs:
            trf = travel(angv)
            ok = onf & (trf <= sweep_rad + tol)
            if ok.any():
                dd = np.where(ok, np.abs(h - r), math.inf)
                j = int(np.argmin(dd))
                if float(dd[j]) < best:
                    best, best_t = float(dd[j]), float(min(trf[j], sweep_rad))
    return best, best_t


def segment_polygon_distance(x_m: float, y_m: float, yaw_rad: float, curvature_1pm: float, length_m: float,
                             vertices: FloatArray) -> tuple[float, float]:
    """Exact distance between a constant-curvature segment and the polygon boundary, and the arc
    length (m, from the segment start) of the segment's closest point. 0 where they meet.

    >>> sq = np.array([[0.0, 10.0], [10.0, 10.0], [10.0, 20.0], [0.0, 20.0]])
    >>> segment_polygon_distance(-5.0, 7.0, 0.0, 0.0, 30.0, sq)[0]
    3.0
    """
    if abs(curvature_1pm) < 1e-12:
        bx = x_m + length_m * math.cos(yaw_rad)
        by = y_m + length_m * math.sin(yaw_rad)
        d, u = line_polygon_distance(x_m, y_m, bx, by, vertices)
        return d, u * length_m
    k = curvature_1pm
    r = 1.0 / abs(k)
    side = 1.0 if k > 0 else -1.0
    cx = x_m - side * r * math.sin(yaw_rad)
    cy = y_m + side * r * math.cos(yaw_rad)
    a0 = math.atan2(y_m - cy, x_m - cx)
    d, t = arc_polygon_distance(cx, cy, r, a0, side, abs(k) * length_m, vertices)
    return d, t * r


def segment_polygon_clearance(x_m: float, y_m: float, yaw_rad: float, curvature_1pm: float, length_m: float,
                              vertices: FloatArray) -> tuple[float, float]:
    """Signed clearance of a segment to a polygon: exact boundary distance when the segment stays
    outside, 0 when it touches or crosses the boundary, minus the distance of its start to the
    boundary when it lies wholly inside. Returns (clearance, arc length of the closest point)."""
    d, s = segment_polygon_distance(x_m, y_m, yaw_rad, curvature_1pm, length_m, vertices)
    if d > 0 and bool(points_inside(vertices, np.array([x_m]), np.array([y_m]))[0]):
        dd, _ = point_boundary_distance(vertices, np.array([x_m]), np.array([y_m]))
        return -float(dd[0]), 0.0
    return d, s


def annulus_polygon_clearance(cx_m: float, cy_m: float, radius_lo_m: float, radius_hi_m: float,
                              vertices: FloatArray) -> float:
    """Clearance between the ring of radii [lo, hi] around (cx, cy) and the polygon (exact; <= 0 when
    the ring meets or lies inside the polygon)."""
    x0, y0, x1, y1 = edges(vertices)
    dmin, _ = _point_edge(np.float64(cx_m), np.float64(cy_m), x0, y0, x1, y1)
    dmax = np.maximum(np.hypot(x0 - cx_m, y0 - cy_m), np.hypot(x1 - cx_m, y1 - cy_m))
    overlap = (dmin <= radius_hi_m) & (dmax >= radius_lo_m)
    if overlap.any():
        return 0.0
    gap = np.where(dmin > radius_hi_m, dmin - radius_hi_m, radius_lo_m - dmax)
    clr = float(gap.min())
    if bool(points_inside(vertices, np.array([cx_m + radius_lo_m]), np.array([cy_m]))[0]):
        return -clr
    return clr


# --------------------------------------------------------------------------------------------
# display
# --------------------------------------------------------------------------------------------


def offset_outline(vertices: FloatArray, distance_m: float, *, max_step_rad: float = math.radians(3.0)
                   ) -> FloatArray:
    """The outline at ``distance_m`` outside a counter-clockwise polygon, (M, 2), for display.

    Edges are moved out along their normals; convex vertices get round arcs (sampled every
    ``max_step_rad``), concave vertices the intersection of the neighbouring offset edges.
    """
    v = counter_clockwise(vertices)
    n = v.shape[0]
    if distance_m <= 0:
        return v.copy()
    d = np.roll(v, -1, axis=0) - v  # edge i: v[i] -> v[i+1]
    ln = np.hypot(d[:, 0], d[:, 1])
    nrm = np.column_stack([d[:, 1], -d[:, 0]]) / ln[:, None]  # outward for ccw
    out: list[npt.ArrayLike] = []
    for i in range(n):
        p = i - 1  # edge into vertex i
        cr = d[p, 0] * d[i, 1] - d[p, 1] * d[i, 0]
        a0 = math.atan2(nrm[p, 1], nrm[p, 0])
        a1 = math.atan2(nrm[i, 1], nrm[i, 0])
        if cr > 0:  # convex: arc from the previous edge's normal to the next one's (counter-clockwise)
            sweep = (a1 - a0) % (2.0 * math.pi)
            m = max(1, math.ceil(sweep / max_step_rad))
            for t in np.linspace(0.0, sweep, m + 1):
                out.append(v[i] + distance_m * np.array([math.cos(a0 + t), math.sin(a0 + t)]))
        else:  # concave (or straight): miter
            bis = nrm[p] + nrm[i]
            nb = math.hypot(bis[0], bis[1])
            if nb < 1e-12:
                out.append(v[i] + distance_m * nrm[i])
                continue
            bis = bis / nb
            cos_half = float(bis @ nrm[i])
            out.append(v[i] + distance_m / max(cos_half, 1e-6) * bis)
    return np.asarray(out, dtype=np.float64)
