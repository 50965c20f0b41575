"""Numba kernel of the resampler's vertex removal (untyped numba code).

:func:`simplify_check` is one removal check of :class:`gcsplan.waypoints.simplify.Simplifier` against the
circular zones.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def simplify_check(leg, ax, ay, bx, by, qx0, qy0, qx1, qy1, nq, lo, hi, sx, sy, slack, zones, margin, keep, tol,
                   thr, frac):  # pragma: no cover - numba
    """One check of :class:`gcsplan.waypoints.simplify.Simplifier` against the circles: the deviation or -1.

    ``leg``: the leg A→B replacing a vertex (its largest distance to the samples ``lo:hi`` must stay within
    ``tol``; its points at the fractions ``frac`` are checked; the leg itself must keep each circle's
    need). Else the ``nq`` (1 or 2) corner points ``q``. A checked point must lie within ``thr`` of a
    sample and keep ``margin + keep * min(slack)`` (over the samples) from every circle (first columns of
    ``slack``). Returns the deviation (0 for corners) when every check passes, else -1. The minimum slack
    is computed only where a clearance falls below its bound ``margin + keep * slack[lo]`` (``keep >= 0``).
    """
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
        npts = nq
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
            px[i] = qx0 if i == 0 else qx1
            py[i] = qy0 if i == 0 else qy1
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
