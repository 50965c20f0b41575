"""Kernels for polygonal no-fly zones (numba, nopython): exact segment/edge distances.

Pure functions on floats and arrays. Polygons are passed as flat edge arrays ``ex0, ey0, ex1, ey1``
(edge i from (ex0[i], ey0[i]) to (ex1[i], ey1[i])), grouped by polygon in CSR form: the edges of
polygon p are ``poly_start[p] .. poly_start[p + 1] - 1``. ``pbox`` (4 P,) holds each polygon's
bounding box (xmin, xmax, ymin, ymax) grown by the margin, polygon after polygon.

The search kernels receive the polygons inside the grid meta array of the zone index (see
:func:`grid_poly_free`), so every collision test of both planner modes (primitives, Dubins
connections, shortcuts) sees them without a change of signature; a grid without polygons has the
5-element meta array and the polygon test does nothing.

The distance between a constant-curvature segment and a straight edge is exact: 0 where they meet,
else the least of the end-point distances and, for arcs, the radial distance of the edge ends and
of the foot of the arc's centre on the edge (where they fall inside the sweep). A segment is free of
a polygon when every edge is farther than the margin and the segment's start lies outside (a
segment that does not reach the boundary is wholly inside or wholly outside).
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.geometry import TWO_PI


@jit
def point_edge_distance(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    """Distance from a point to the edge (x0, y0)-(x1, y1)."""
    dx = x1 - x0
    dy = y1 - y0
    ll = dx * dx + dy * dy
    t = 0.0
    if ll > 0.0:
        t = ((px - x0) * dx + (py - y0) * dy) / ll
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    ex = px - (x0 + t * dx)
    ey = py - (y0 + t * dy)
    return math.sqrt(ex * ex + ey * ey)


@jit
def line_edge_distance(ax: float, ay: float, bx: float, by: float,
                       x0: float, y0: float, x1: float, y1: float) -> float:
    """Exact distance between segment A-B and an edge; 0 when they intersect."""
    rx = bx - ax
    ry = by - ay
    sx = x1 - x0
    sy = y1 - y0
    den = rx * sy - ry * sx
    if den != 0.0:
        qx = x0 - ax
        qy = y0 - ay
        u = (qx * sy - qy * sx) / den
        v = (qx * ry - qy * rx) / den
        if 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0:
            return 0.0
    d = point_edge_distance(ax, ay, x0, y0, x1, y1)
    d = min(d, point_edge_distance(bx, by, x0, y0, x1, y1))
    d = min(d, point_edge_distance(x0, y0, ax, ay, bx, by))
    return min(d, point_edge_distance(x1, y1, ax, ay, bx, by))


@jit
def _travel(ang: float, a0: float, side: float) -> float:
    r = side * (ang - a0)
    return r - TWO_PI * math.floor(r / TWO_PI)


@jit
def arc_edge_distance(cx: float, cy: float, rad: float, a0: float, side: float, sweep: float,
                      x0: float, y0: float, x1: float, y1: float) -> float:
    """Exact distance between an arc (centre, radius, start angle, direction +1/-1, sweep) and an edge."""
    tol = 1e-12 * max(1.0, sweep)
    dx = x1 - x0
    dy = y1 - y0
    fx = x0 - cx
    fy = y0 - cy
    a = dx * dx + dy * dy
    if a > 0.0:
        b = 2.0 * (fx * dx + fy * dy)
        c = fx * fx + fy * fy - rad * rad
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            for sgn in (-1.0, 1.0):
                t = (-b + sgn * sq) / (2.0 * a)
                if 0.0 <= t <= 1.0 and _travel(math.atan2(fy + t * dy, fx + t * dx), a0, side) <= sweep + tol:
                    return 0.0
    # arc ends to the edge
    a1 = a0 + side * sweep
    d = point_edge_distance(cx + rad * math.cos(a0), cy + rad * math.sin(a0), x0, y0, x1, y1)
    d = min(d, point_edge_distance(cx + rad * math.cos(a1), cy + rad * math.sin(a1), x0, y0, x1, y1))
    # edge ends to the arc, radially
    for qx, qy in ((fx, fy), (x1 - cx, y1 - cy)):
        dq = math.sqrt(qx * qx + qy * qy)
        if dq > 0.0 and _travel(math.atan2(qy, qx), a0, side) <= sweep + tol:
            d = min(d, abs(dq - rad))
    # foot of the centre on the edge
    if a > 0.0:
        tf = -(fx * dx + fy * dy) / a
        if 0.0 <= tf <= 1.0:
            gx = fx + tf * dx
            gy = fy + tf * dy
            h = math.sqrt(gx * gx + gy * gy)
            if h > 0.0:
                if _travel(math.atan2(gy, gx), a0, side) <= sweep + tol:
                    d = min(d, abs(h - rad))
            else:
                for s in (1.0, -1.0):
                    if _travel(math.atan2(-s * dx, s * dy), a0, side) <= sweep + tol:
                        d = min(d, rad)
    return d


@jit
def point_in_polygon(px: float, py: float, ex0: np.ndarray, ey0: np.ndarray, ex1: np.ndarray, ey1: np.ndarray,
                     e_lo: int, e_hi: int) -> bool:
    """Even-odd test of a point against the edges e_lo .. e_hi - 1."""
    inside = False
    for i in range(e_lo, e_hi):
        ya = ey0[i]
        yb = ey1[i]
        if (ya > py) != (yb > py):
            xc = ex0[i] + (py - ya) * (ex1[i] - ex0[i]) / (yb - ya)
            if px < xc:
                inside = not inside
    return inside


@jit
def _arc_frame(x: float, y: float, yaw: float, k: float, length: float
               ) -> tuple[float, float, float, float, float, float]:
    """Centre, radius, direction (+1 left, -1 right), start angle and sweep of an arc (k != 0)."""
    r = 1.0 / k
    cx = x - r * math.sin(yaw)
    cy = y + r * math.cos(yaw)
    return cx, cy, abs(r), (1.0 if k > 0.0 else -1.0), math.atan2(y - cy, x - cx), abs(k) * length


@jit
def segment_polygon_distance(x: float, y: float, yaw: float, k: float, length: float,
                             ex0: np.ndarray, ey0: np.ndarray, ex1: np.ndarray, ey1: np.ndarray,
                             e_lo: int, e_hi: int) -> float:
    """Exact distance between a segment (start pose, curvature, length) and edges e_lo .. e_hi - 1."""
    d = np.inf
    if abs(k) < 1e-12:
        bx = x + length * math.cos(yaw)
        by = y + length * math.sin(yaw)
        for i in range(e_lo, e_hi):
            d = min(d, line_edge_distance(x, y, bx, by, ex0[i], ey0[i], ex1[i], ey1[i]))
        return d
    cx, cy, rad, side, a0, sweep = _arc_frame(x, y, yaw, k, length)
    for i in range(e_lo, e_hi):
        d = min(d, arc_edge_distance(cx, cy, rad, a0, side, sweep, ex0[i], ey0[i], ex1[i], ey1[i]))
    return d


@jit
def segment_is_free_poly(
    x: float, y: float, yaw: float, k: float, length: float,
    ex0: np.ndarray, ey0: np.ndarray, ex1: np.ndarray, ey1: np.ndarray,
    poly_start: np.ndarray, poly_count: int, margin: float, pbox: np.ndarray,
    bx0: float, bx1: float, by0: float, by1: float,
) -> bool:
    """True when the segment keeps a distance strictly greater than ``margin`` from every polygon's
    boundary and does not lie inside one. (bx0, bx1, by0, by1) is the segment's bounding box; a
    polygon whose margin-grown box misses it is skipped, and so is each edge whose grown box does."""
    if abs(k) >= 1e-12:
        cx, cy, rad, side, a0, sweep = _arc_frame(x, y, yaw, k, length)
    else:
        cx = 0.0
        cy = 0.0
        rad = 0.0
        side = 0.0
        a0 = 0.0
        sweep = 0.0
    ax1 = x + length * math.cos(yaw)
    ay1 = y + length * math.sin(yaw)
    for p in range(poly_count):
        if pbox[4 * p + 1] < bx0 or pbox[4 * p] > bx1 or pbox[4 * p + 3] < by0 or pbox[4 * p + 2] > by1:
            continue
        lo = int(poly_start[p])
        hi = int(poly_start[p + 1])
        for i in range(lo, hi):
            xa = ex0[i]
            ya = ey0[i]
            xb = ex1[i]
            yb = ey1[i]
            if (max(xa, xb) + margin < bx0 or min(xa, xb) - margin > bx1
                    or max(ya, yb) + margin < by0 or min(ya, yb) - margin > by1):
                continue
            if side == 0.0:
                d = line_edge_distance(x, y, ax1, ay1, xa, ya, xb, yb)
            else:
                d = arc_edge_distance(cx, cy, rad, a0, side, sweep, xa, ya, xb, yb)
            if d <= margin:
                return False
        if point_in_polygon(x, y, ex0, ey0, ex1, ey1, lo, hi):
            return False
    return True


@jit
def point_is_free_poly(px: float, py: float, ex0: np.ndarray, ey0: np.ndarray, ex1: np.ndarray, ey1: np.ndarray,
                       poly_start: np.ndarray, poly_count: int, margin: float) -> int:
    """-1 when the point is farther than ``margin`` from every polygon and outside all; else the
    index of the first polygon it is inside of or within the margin of."""
    for p in range(poly_count):
        lo = int(poly_start[p])
        hi = int(poly_start[p + 1])
        if point_in_polygon(px, py, ex0, ey0, ex1, ey1, lo, hi):
            return p
        for i in range(lo, hi):
            if point_edge_distance(px, py, ex0[i], ey0[i], ex1[i], ey1[i]) <= margin:
                return p
    return -1


#: length of the zone grid's own meta array (x0, y0, cell, nx, ny); polygons follow it
GM_BASE = 5


@jit
def grid_poly_free(x: float, y: float, yaw: float, k: float, length: float, gm: np.ndarray,
                   bx0: float, bx1: float, by0: float, by1: float) -> bool:
    """:func:`segment_is_free_poly` for the polygons packed after the grid meta ``gm``.

    Layout from ``GM_BASE``: margin, P, E, poly_start (P + 1), pbox (4 P), ex0, ey0, ex1, ey1 (E each).
    True when ``gm`` carries no polygons.
    """
    if gm.shape[0] <= GM_BASE:
        return True
    margin = gm[GM_BASE]
    npoly = int(gm[GM_BASE + 1])
    ne = int(gm[GM_BASE + 2])
    o = GM_BASE + 3
    ps = gm[o:o + npoly + 1]
    o += npoly + 1
    pb = gm[o:o + 4 * npoly]
    o += 4 * npoly
    ex0 = gm[o:o + ne]
    ey0 = gm[o + ne:o + 2 * ne]
    ex1 = gm[o + 2 * ne:o + 3 * ne]
    ey1 = gm[o + 3 * ne:o + 4 * ne]
    return segment_is_free_poly(x, y, yaw, k, length, ex0, ey0, ex1, ey1, ps, npoly, margin, pb,
                                bx0, bx1, by0, by1)
