"""Proofs that a pose cannot turn away from the zones in front of it (numba, nopython)."""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.geometry import INF, TWO_PI


@jit
def _sector_in_disc(r0: float, r1: float, a0: float, a1: float, cx: float, cy: float, cr: float) -> bool:
    """The annular sector {r0 <= rho <= r1, a0 <= phi <= a1} lies in the open disc (cx, cy, cr)."""
    # the farthest point from the centre is a corner, or on an arc in the direction away from it
    cr2 = cr * cr
    for rr in (r0, r1):
        for aa in (a0, a1):
            dx = rr * math.cos(aa) - cx
            dy = rr * math.sin(aa) - cy
            if dx * dx + dy * dy >= cr2:
                return False
    away = math.atan2(-cy, -cx)
    rel = away - a0
    rel = rel - TWO_PI * math.floor(rel / TWO_PI)
    if rel <= a1 - a0:
        for rr in (r0, r1):
            dx = rr * math.cos(away) - cx
            dy = rr * math.sin(away) - cy
            if dx * dx + dy * dy >= cr2:
                return False
    return True


@jit
def _point_covered(px: float, py: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray) -> bool:
    for j in range(zx.shape[0]):
        dx = px - zx[j]
        dy = py - zy[j]
        if dx * dx + dy * dy < zr[j] * zr[j]:
            return True
    return False


@jit
def sector_covered(r0: float, r1: float, a0: float, a1: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                   min_size: float, used: np.ndarray) -> bool:
    """True when the union of the open discs covers the annular sector (subdividing it until each
    piece lies in one disc; False as soon as a piece is smaller than ``min_size`` or a sample point
    is uncovered). ``used[j]`` is set for the discs of the covering. Sound: True only if covered."""
    stack = [(r0, r1, a0, a1)]
    n = zx.shape[0]
    count = 0
    while len(stack) > 0:
        s0, s1, b0, b1 = stack.pop()
        count += 1
        if count > 20000:
            return False
        sm = 0.5 * (s0 + s1)
        bm = 0.5 * (b0 + b1)
        # the centre must be covered
        mx = sm * math.cos(bm)
        my = sm * math.sin(bm)
        if not _point_covered(mx, my, zx, zy, zr):
            return False
        inside = -1
        reach = math.hypot(s1 - s0, s1 * (b1 - b0))
        for j in range(n):
            dx = mx - zx[j]
            dy = my - zy[j]
            if dx * dx + dy * dy >= zr[j] * zr[j]:
                continue  # a disc holding the piece holds its centre
            if _sector_in_disc(s0, s1, b0, b1, zx[j], zy[j], zr[j]):
                inside = j
                break
        if inside >= 0:
            used[inside] = True
            continue
        if reach < min_size:
            return False
        # split the longer side
        if s1 - s0 > sm * (b1 - b0):
            stack.append((s0, sm, b0, b1))
            stack.append((sm, s1, b0, b1))
        else:
            stack.append((s0, s1, b0, bm))
            stack.append((s0, s1, bm, b1))
    return True


@jit
def trap_length(x: float, y: float, yaw: float, radius: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                u_max: float, du: float, used: np.ndarray) -> float:
    """The smallest arc length u <= min(u_max, pi R) (scanned every ``du``) such that every path
    with curvature <= 1/R from pose (x, y, yaw) is inside a zone at arc length u; -1 if none.

    For u <= pi R the point p(u) of any such path, in the pose's frame (heading +x), satisfies
    2R sin(u/2R) <= |p| <= u (Schur's comparison theorem), p_x >= R sin(u/R) (heading error at s is
    at most s/R <= pi) and, for u <= pi R / 2, |p_y| <= R (1 - cos(u/R)). So p(u) lies in the annular
    sector rho in [2R sin(u/2R), u], |phi| <= Phi(u); when the zones cover that sector, no path of
    length >= u is free.
    """
    n = zx.shape[0]
    c = math.cos(yaw)
    s = math.sin(yaw)
    lx = np.empty(n)
    ly = np.empty(n)
    near = INF
    for j in range(n):
        dx = zx[j] - x
        dy = zy[j] - y
        lx[j] = c * dx + s * dy
        ly[j] = -s * dx + c * dy
        near = min(near, math.hypot(dx, dy) - zr[j])
    R = radius
    u_top = min(u_max, math.pi * R)
    u = max(du, math.floor(max(near, 0.0) / du) * du)
    while u <= u_top:
        r0 = 2.0 * R * math.sin(u / (2.0 * R))
        r1 = u
        X = R * math.sin(u / R)
        ph = math.acos(min(1.0, max(-1.0, X / r1)))
        if u <= 0.5 * math.pi * R:
            Y = R * (1.0 - math.cos(u / R))
            ph = min(ph, math.asin(min(1.0, Y / r0)))
        # quick rejects: the straight path and both hardest turns are real paths
        ok = _point_covered(u, 0.0, lx, ly, zr)
        if ok:
            ok = _point_covered(R * math.sin(u / R), R * (1.0 - math.cos(u / R)), lx, ly, zr)
        if ok:
            ok = _point_covered(R * math.sin(u / R), -R * (1.0 - math.cos(u / R)), lx, ly, zr)
        if ok:
            used[:] = False
            if sector_covered(r0, r1, -ph, ph, lx, ly, zr, 1e-6 * R, used):
                return u
        u += du
    used[:] = False
    return -1.0
