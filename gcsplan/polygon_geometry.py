"""Polygon geometry in the local plane (numpy): exact distances between path segments and polygons.

Used by the verifier, the resampler, the as-flown checks, the figures and the GeoJSON writer. The
point and straight-segment queries run as numba loops that give the numpy expressions' bits
(:func:`points_against`, :func:`line_against`, :func:`polygons_clear`, at the end of the module).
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
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from gcsplan.units import BoolArray, FloatArray

IntArray = npt.NDArray[np.int64]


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


# --------------------------------------------------------------------------------------------
# points
# --------------------------------------------------------------------------------------------


def points_inside(vertices: FloatArray, px: FloatArray, py: FloatArray) -> BoolArray:
    """Even-odd test of points (N,) against the polygon; points on the boundary may go either way.

    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> points_inside(sq, np.array([1.0, 3.0]), np.array([1.0, 1.0])).tolist()
    [True, False]
    """
    return _points(vertices, px, py)[3]


def _contiguous(a: object) -> FloatArray:
    """A C-contiguous float64 array (the array itself when it already is one)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def _points(vertices: FloatArray, px: FloatArray, py: FloatArray
            ) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Per point (N,): distance to the boundary, nearest boundary point (x, y), inside (even-odd).

    Per point and edge the operations of :func:`_point_edge` (nearest edge: the first least distance)
    and of the even-odd crossing test ``x0 + (y - y0) * (x1 - x0) / (y1 - y0) > x`` on the edges
    straddling the point's y, compiled (:func:`points_against`).
    """
    out: tuple[FloatArray, FloatArray, FloatArray, BoolArray] = points_against(
        _contiguous(vertices).reshape(-1, 2), _contiguous(px).reshape(-1), _contiguous(py).reshape(-1))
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
    d, qx, qy, _ = _points(vertices, px, py)
    return d, np.column_stack([qx, qy])


def point_signed_distance(vertices: FloatArray, px: FloatArray, py: FloatArray) -> FloatArray:
    """Distance (N,) from points to the boundary, negative inside the polygon.

    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> point_signed_distance(sq, np.array([1.0, 5.0]), np.array([1.0, 6.0])).tolist()
    [-1.0, 5.0]
    """
    d, _, _, inside = _points(vertices, px, py)
    return np.where(inside, -d, d)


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
    d, u, hit = line_against(_contiguous(vertices), float(ax), float(ay), float(bx), float(by))
    if hit and u == 0.0:
        # the least crossing is at A: its zero's sign as numpy's min of the crossings gives it
        x0, y0, x1, y1 = edges(vertices)
        ok, u_hit = _seg_seg_intersection(ax, ay, bx, by, x0, y0, x1, y1)
        u = u_hit[ok].min()
    return float(d), float(u)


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
# compiled loops
# --------------------------------------------------------------------------------------------
# Each loop performs, per point and edge, the same floating-point operations in the same order as the
# numpy expressions of this module it replaces (no ``fastmath``), so the results are the same bits
# (``math.hypot`` in numba is numpy's ``np.hypot``). Three entry points only: each one costs a cache
# load in a fresh process. The vertices are a C-contiguous (n, 2) float array.


def _edge_distance(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> tuple[float, float]:
    """Distance from a point to the edge and the clipped edge parameter of the foot (numpy's ``_point_edge``)."""
    dx = x1 - x0
    dy = y1 - y0
    ll = dx * dx + dy * dy
    t = ((px - x0) * dx + (py - y0) * dy) / ll if ll > 0 else 0.0
    # np.clip(t, 0, 1): -0.0 and nan stay
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    return math.hypot(px - (x0 + t * dx), py - (y0 + t * dy)), t


_edge_distance_jit: Any = njit(cache=True, inline="always")(_edge_distance)


def _point_boundary(vertices: FloatArray, x: float, y: float) -> tuple[float, int, float, bool]:
    """Distance from a point to the boundary, its nearest edge (the first least distance, numpy's
    ``argmin``) with the foot's parameter, and the even-odd inside test of the point."""
    n = vertices.shape[0]
    best = 0.0
    bj = 0
    bt = 0.0
    crossings = 0
    for i in range(n):
        x0 = vertices[i, 0]
        y0 = vertices[i, 1]
        j = i + 1 if i + 1 < n else 0
        x1 = vertices[j, 0]
        y1 = vertices[j, 1]
        dx = x1 - x0
        dy = y1 - y0
        ll = dx * dx + dy * dy
        t = ((x - x0) * dx + (y - y0) * dy) / ll if ll > 0 else 0.0
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        rx = x - (x0 + t * dx)
        ry = y - (y0 + t * dy)
        # argmin: the first least value (the first nan if any); hypot(rx, ry) >= max(|rx|, |ry|) (rounded
        # too), so an edge with |rx| or |ry| >= the best cannot take over and its hypot is skipped
        if i == 0 or not (abs(rx) >= best or abs(ry) >= best):
            d = math.hypot(rx, ry)
            if i == 0 or d < best or (d != d and best == best):  # nan test
                best = d
                bj = i
                bt = t
        if (y0 > y) != (y1 > y) and x0 + (y - y0) * (x1 - x0) / (y1 - y0) > x:
            crossings += 1
    return best, bj, bt, crossings % 2 == 1


_point_boundary_jit: Any = njit(cache=True, inline="always")(_point_boundary)


def _points_against(vertices: FloatArray, px: FloatArray, py: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Per point: distance to the boundary, the nearest boundary point (x, y) and the even-odd inside test."""
    n = vertices.shape[0]
    m = px.shape[0]
    dist = np.empty(m)
    qx = np.empty(m)
    qy = np.empty(m)
    inside = np.zeros(m, dtype=np.bool_)
    for k in range(m):
        d, bj, bt, ins = _point_boundary_jit(vertices, px[k], py[k])
        dist[k] = d
        j = bj + 1 if bj + 1 < n else 0
        qx[k] = vertices[bj, 0] + bt * (vertices[j, 0] - vertices[bj, 0])
        qy[k] = vertices[bj, 1] + bt * (vertices[j, 1] - vertices[bj, 1])
        inside[k] = ins
    return dist, qx, qy, inside


def _line_against(vertices: FloatArray, ax: float, ay: float, bx: float, by: float) -> tuple[float, float, bool]:
    """Distance between the segment A→B and the boundary (0 where they meet), the parameter u of the
    closest point on A→B (the least u of the crossings) and whether they meet.

    Where they meet at u = 0 the sign of that zero is numpy's ``min`` business (which of tied zeros it
    returns depends on the array's length): the caller recomputes it.
    """
    n = vertices.shape[0]
    rx = bx - ax
    ry = by - ay
    hit = False
    u_hit = math.inf
    for i in range(n):
        x0 = vertices[i, 0]
        y0 = vertices[i, 1]
        j = i + 1 if i + 1 < n else 0
        sx = vertices[j, 0] - x0
        sy = vertices[j, 1] - y0
        den = rx * sy - ry * sx
        if den != 0:
            qx = x0 - ax
            qy = y0 - ay
            u = (qx * sy - qy * sx) / den
            v = (qx * ry - qy * rx) / den
            if u >= 0 and u <= 1 and v >= 0 and v <= 1:
                if not hit or u < u_hit:
                    u_hit = u
                hit = True
    if hit:
        return 0.0, u_hit, True
    best = math.inf
    best_u = 0.0
    for end in range(2):
        px = ax if end == 0 else bx
        py = ay if end == 0 else by
        m = math.inf
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            d, _ = _edge_distance_jit(px, py, vertices[i, 0], vertices[i, 1], vertices[j, 0], vertices[j, 1])
            if i == 0 or d < m:
                m = d
        if m < best:
            best = m
            best_u = 0.0 if end == 0 else 1.0
    # the vertices (edge ends) to the segment: the first nearest
    dv = 0.0
    tv = 0.0
    for i in range(n):
        d, t = _edge_distance_jit(vertices[i, 0], vertices[i, 1], ax, ay, bx, by)
        if i == 0 or d < dv:
            dv = d
            tv = t
    if dv < best:
        best = dv
        best_u = tv
    return best, best_u, False


points_against: Any = njit(cache=True)(_points_against)
line_against: Any = njit(cache=True)(_line_against)


class CheckedShape(NamedTuple):
    """What one check of :class:`gcsplan.waypoints.simplify.Simplifier` tests (:func:`polygons_clear`,
    :func:`gcsplan.waypoints._kernels.simplify_check`): with ``leg`` the leg A→B and its points
    ``A + leg_fractions * (B - A)``, else the points (``px_m``, ``py_m``)."""

    leg: bool
    ax_m: float
    ay_m: float
    bx_m: float
    by_m: float
    px_m: FloatArray
    py_m: FloatArray
    leg_fractions: FloatArray


class SlackWindow(NamedTuple):
    """The path samples a check stands beside (rows ``lo:hi``) and the need they set: each obstacle's
    ``margin_m + keep * min(slack_m[lo:hi, column])``, ``slack_m`` (N, Z) the clearance beyond the margin of
    every sample to every obstacle (the circles first, then the polygons)."""

    slack_m: FloatArray
    lo: int
    hi: int
    margin_m: float
    keep: float


class PolygonSet(NamedTuple):
    """Polygons packed for :func:`polygons_clear`: polygon p has the vertices ``vertices[starts[p]:starts[p + 1]]``,
    ``boxes[p]`` = (x0, x1, y0, y1, far) its bounding box and the distance beyond which it cannot refuse anything
    (its check is skipped), and its slack in column ``first_column + p``."""

    vertices: FloatArray
    starts: IntArray
    boxes: FloatArray
    first_column: int


def _polygons_clear(polygons: PolygonSet, shape: CheckedShape, window: SlackWindow) -> bool:
    """The polygon checks of :class:`gcsplan.waypoints.simplify.Simplifier`: every checked point of ``shape``
    and, for a leg, the leg A→B itself keep each polygon's need of ``window`` (:class:`SlackWindow`).

    An empty window passes the points. A point keeps a need when its signed distance (negative inside) is >=
    it; the leg when its boundary distance (negated when A lies inside) is.
    """
    vertices = polygons.vertices
    starts = polygons.starts
    boxes = polygons.boxes
    col0 = polygons.first_column
    leg = shape.leg
    ax = shape.ax_m
    ay = shape.ay_m
    bx = shape.bx_m
    by = shape.by_m
    px = shape.px_m
    py = shape.py_m
    frac = shape.leg_fractions
    slack = window.slack_m
    lo = window.lo
    hi = window.hi
    margin = window.margin_m
    keep = window.keep
    npol = starts.shape[0] - 1
    if leg:
        ux = bx - ax
        uy = by - ay
        m = frac.shape[0]
        qx = np.empty(m)
        qy = np.empty(m)
        for i in range(m):
            qx[i] = ax + frac[i] * ux
            qy[i] = ay + frac[i] * uy
    else:
        qx = px
        qy = py
        m = qx.shape[0]
    for p in range(npol):
        v = vertices[starts[p]:starts[p + 1]]
        x0 = boxes[p, 0]
        x1 = boxes[p, 1]
        y0 = boxes[p, 2]
        y1 = boxes[p, 3]
        far = boxes[p, 4]
        need = 0.0
        have_need = False
        if hi > lo:
            near = False
            for i in range(m):
                if not max(max(x0 - qx[i], qx[i] - x1), max(y0 - qy[i], qy[i] - y1)) > far:
                    near = True
                    break
            if near:
                lowest = math.inf
                for k in range(lo, hi):
                    if slack[k, col0 + p] < lowest:
                        lowest = slack[k, col0 + p]
                need = margin + keep * lowest
                have_need = True
                for i in range(m):
                    d, _, _, ins = _point_boundary_jit(v, qx[i], qy[i])
                    if not (-d if ins else d) >= need:
                        return False
        if leg and not max(x0 - max(ax, bx), min(ax, bx) - x1, y0 - max(ay, by), min(ay, by) - y1) > far:
            if not have_need:
                lowest = math.inf
                for k in range(lo, hi):
                    if slack[k, col0 + p] < lowest:
                        lowest = slack[k, col0 + p]
                need = margin + keep * lowest
            d, _, _ = line_against(v, ax, ay, bx, by)
            if d > 0:
                _, _, _, ins = _point_boundary_jit(v, ax, ay)
                if ins:
                    d = -d
            if d < need:
                return False
    return True


polygons_clear: Any = njit(cache=True)(_polygons_clear)
