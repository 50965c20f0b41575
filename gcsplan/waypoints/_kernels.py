"""Numba kernel of the resampler's vertex removal (untyped numba code).

:func:`simplify_check` is one removal check of :class:`gcsplan.waypoints.simplify.Simplifier` against the
circular zones. It reads named records (:class:`typing.NamedTuple`, compiled by numba as structs): the
geometry checked (:class:`gcsplan.polygon_geometry.CheckedShape`, shared with the polygon check
:func:`gcsplan.polygon_geometry.polygons_clear`), the window of path samples and the needs it sets
(:class:`gcsplan.polygon_geometry.SlackWindow`) and the planned path's samples (:class:`SampledPath`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from gcsplan.polygon_geometry import CheckedShape, SlackWindow
from gcsplan.units import FloatArray


class SampledPath(NamedTuple):
    """The planned path's samples as :func:`simplify_check` reads them, and how near a check must stay.

    A replacing leg's largest distance to the samples of the window must stay within ``tolerance_m``; a
    checked point must lie within ``near_m`` of one of them.
    """

    x_m: FloatArray
    y_m: FloatArray
    tolerance_m: float
    near_m: float


@njit(cache=True)
def simplify_check(shape, window, path, zones):  # pragma: no cover - numba
    """One check of :class:`gcsplan.waypoints.simplify.Simplifier` against the circles: the deviation or -1.

    ``shape`` (:class:`~gcsplan.polygon_geometry.CheckedShape`): with ``leg`` the leg A→B replacing a
    vertex (its largest distance to the samples ``lo:hi`` of ``window`` must stay within the path's
    ``tolerance_m``; its points at ``leg_fractions`` are checked; the leg itself must keep each circle's
    need), else the corner points (``px_m``, ``py_m``). A checked point must lie within ``near_m`` of a
    sample of ``path`` (:class:`SampledPath`) and keep ``margin_m + keep * min(slack_m)`` (over the
    window's samples) from every circle of ``zones`` ((Z, 3) x, y, radius: the first columns of
    ``slack_m``). Returns the deviation (0 for corners) when every check passes, else -1. The minimum slack
    is computed only where a clearance falls below its bound ``margin_m + keep * slack_m[lo]`` (``keep >= 0``).
    """
    leg = shape.leg; ax = shape.ax_m; ay = shape.ay_m; bx = shape.bx_m; by = shape.by_m  # noqa: E702
    cx = shape.px_m; cy = shape.py_m; frac = shape.leg_fractions  # noqa: E702
    lo = window.lo; hi = window.hi; slack = window.slack_m; margin = window.margin_m; keep = window.keep  # noqa: E702
    sx = path.x_m; sy = path.y_m; tol = path.tolerance_m; thr = path.near_m  # noqa: E702
    dev = 0.0
    ux = bx - ax
    uy = by - ay
    ll = ux * ux + uy * uy
    if leg:
        for k in range(lo, hi):
            if ll == 0.0:
                d = math.hypot(sx[k] - ax, sy[k] - ay)
            else:
                t = min(max(((sx[k] - ax) * ux + (sy[k] - ay) * uy) / ll, 0.0), 1.0)
                d = math.hypot(sx[k] - (ax + t * ux), sy[k] - (ay + t * uy))
            if d > dev:
                dev = d
        if dev > tol:
            return -1.0
        npts = frac.shape[0]
    else:
        npts = cx.shape[0]
    if hi <= lo:
        return dev
    px = np.empty(npts)
    py = np.empty(npts)
    span = hi - lo
    for i in range(npts):
        if leg:
            px[i] = ax + frac[i] * ux
            py[i] = ay + frac[i] * uy
            start = lo + min(span - 1, int(frac[i] * span))
        else:
            px[i] = cx[i]
            py[i] = cy[i]
            start = lo + span // 2
        # some sample within thr (hypot(dx, dy) >= max(|dx|, |dy|)); any order finds the same answer
        near = False
        for q in range(span):
            k = start + q
            if k >= hi:
                k -= span
            dx = px[i] - sx[k]
            dy = py[i] - sy[k]
            if abs(dx) > thr or abs(dy) > thr:
                continue
            if math.hypot(dx, dy) <= thr:
                near = True
                break
        if not near:
            return -1.0
    nz = zones.shape[0]
    for j in range(nz):
        zx = zones[j, 0]
        zy = zones[j, 1]
        zr = zones[j, 2]
        lowest = math.inf
        for i in range(npts):
            c = math.hypot(px[i] - zx, py[i] - zy) - zr
            if c < lowest:
                lowest = c
        if leg:
            if ll == 0.0:
                c = math.hypot(zx - ax, zy - ay) - zr
            else:
                t = min(max(((zx - ax) * ux + (zy - ay) * uy) / ll, 0.0), 1.0)
                c = math.hypot(zx - (ax + t * ux), zy - (ay + t * uy)) - zr
            if c < lowest:
                lowest = c
        if keep >= 0.0 and not lowest < margin + keep * slack[lo, j]:
            continue
        m = math.inf
        for k in range(lo, hi):
            if slack[k, j] < m:
                m = slack[k, j]
        if lowest < margin + keep * m:
            return -1.0
    return dev


#: columns of the segment table of :func:`path_distances` (built by :func:`gcsplan.asflown.check.segment_table`)
SEG_STRAIGHT = 0  # 1.0 for a line, 0.0 for an arc
SEG_X = 1  # line: start x, y, direction ux, uy, length
SEG_Y = 2
SEG_UX = 3
SEG_UY = 4
SEG_LEN = 5
SEG_CX = 6  # arc: centre, radius, side (+1 left), start angle, sweep, end points
SEG_CY = 7
SEG_R = 8
SEG_SIDE = 9
SEG_A0 = 10
SEG_SWEEP = 11
SEG_EX0 = 12
SEG_EY0 = 13
SEG_EX1 = 14
SEG_EY1 = 15
SEG_BOX = 16  # x0, x1, y0, y1: a box that contains the segment
SEG_COLUMNS = 20


@njit(cache=True)
def _segment_point_distance(seg, i, px, py):  # pragma: no cover - numba
    """Distance from (px, py) to segment ``i`` of the table: the operations of
    :func:`gcsplan.waypoints.legs.point_arc_distance`, one point at a time."""
    if seg[i, SEG_STRAIGHT] != 0.0:
        x = seg[i, SEG_X]
        y = seg[i, SEG_Y]
        ux = seg[i, SEG_UX]
        uy = seg[i, SEG_UY]
        t = min(max((px - x) * ux + (py - y) * uy, 0.0), seg[i, SEG_LEN])
        return math.hypot(px - (x + t * ux), py - (y + t * uy))
    cx = seg[i, SEG_CX]
    cy = seg[i, SEG_CY]
    r = seg[i, SEG_R]
    ang = math.atan2(py - cy, px - cx)
    travel = np.mod(seg[i, SEG_SIDE] * (ang - seg[i, SEG_A0]), 2 * math.pi)
    on_arc = travel <= seg[i, SEG_SWEEP]
    dc = math.hypot(px - cx, py - cy)
    d0 = math.hypot(px - seg[i, SEG_EX0], py - seg[i, SEG_EY0])
    d1 = math.hypot(px - seg[i, SEG_EX1], py - seg[i, SEG_EY1])
    d_end = min(d0, d1)
    d_arc = abs(dc - r)
    if on_arc and d_arc <= d_end:
        return d_arc
    return d_end


@njit(cache=True)
def path_distances(seg, px, py):  # pragma: no cover - numba
    """Exact distance from each point to the nearest segment of the table ``seg`` ((S, SEG_COLUMNS)).

    A segment whose box lies farther from the point than the nearest distance found so far cannot be nearer
    and is skipped (the box contains the segment); the previous point's nearest segment is tried first.
    """
    n = px.shape[0]
    ns = seg.shape[0]
    out = np.empty(n)
    last = 0
    for p in range(n):
        x = px[p]
        y = py[p]
        best = _segment_point_distance(seg, last, x, y) if ns else math.inf
        arg = last
        for i in range(ns):
            if i == last:
                continue
            dx = max(seg[i, SEG_BOX] - x, 0.0, x - seg[i, SEG_BOX + 1])
            dy = max(seg[i, SEG_BOX + 2] - y, 0.0, y - seg[i, SEG_BOX + 3])
            if dx > best or dy > best or dx * dx + dy * dy > best * best * (1.0 + 1e-9):
                continue
            d = _segment_point_distance(seg, i, x, y)
            if d < best:
                best = d
                arg = i
        out[p] = best
        last = arg
    return out


@njit(cache=True)
def circle_clearance_matrix(px, py, zx, zy, zr):  # pragma: no cover - numba
    """(N, Z) ``hypot(px - zx, py - zy) - zr``: the operations of the numpy broadcast, without its temporaries."""
    n = px.shape[0]
    nz = zx.shape[0]
    out = np.empty((n, nz))
    for i in range(n):
        for j in range(nz):
            out[i, j] = math.hypot(px[i] - zx[j], py[i] - zy[j]) - zr[j]
    return out


@njit(cache=True)
def circle_min_clearance_kernel(px, py, zx, zy, zr, block):  # pragma: no cover - numba
    """The least ``hypot(px - zx, py - zy) - zr`` and its first (point, circle) in row-major order.

    A block of ``block`` consecutive points is measured only when some centre's distance to the block's
    bounding box, less the radius (a lower bound), does not exceed the best value so far.
    """
    n = px.shape[0]
    nz = zx.shape[0]
    best = math.inf
    bi = 0
    bj = 0
    for b0 in range(0, n, block):
        b1 = min(n, b0 + block)
        x0 = px[b0]
        x1 = px[b0]
        y0 = py[b0]
        y1 = py[b0]
        for i in range(b0 + 1, b1):
            x0 = min(x0, px[i])
            x1 = max(x1, px[i])
            y0 = min(y0, py[i])
            y1 = max(y1, py[i])
        near = False
        for j in range(nz):
            gx = max(max(x0 - zx[j], zx[j] - x1), 0.0)
            gy = max(max(y0 - zy[j], zy[j] - y1), 0.0)
            if math.hypot(gx, gy) - zr[j] <= best:
                near = True
                break
        if not near:
            continue
        for i in range(b0, b1):
            for j in range(nz):
                d = math.hypot(px[i] - zx[j], py[i] - zy[j]) - zr[j]
                if d < best:
                    best = d
                    bi = i
                    bj = j
    return best, bi, bj


@njit(cache=True)
def simplify_check_args(leg, ax, ay, bx, by, px, py, fractions, slack, lo, hi, margin, keep, sx, sy, tol, near,
                        zones):  # pragma: no cover - numba
    """:func:`simplify_check` with its records' fields as plain arguments (built here): a call numba types
    without looking into records, for the simplifier's many small checks."""
    shape = CheckedShape(leg, ax, ay, bx, by, px, py, fractions)
    return simplify_check(shape, SlackWindow(slack, lo, hi, margin, keep), SampledPath(sx, sy, tol, near), zones)
