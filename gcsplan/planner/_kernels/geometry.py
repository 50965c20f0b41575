"""Plane geometry of the kernels: angles, and exact distances and bounding boxes of segments.

A segment starts at pose (x, y, yaw) and has a constant curvature ``k`` (1/m; 0 for a line) and a
``length`` (m). Pure functions on floats and arrays (numba, nopython).
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit

TWO_PI = 2.0 * math.pi
INF = np.inf


@jit
def mod2pi(a: float) -> float:
    """a mod 2pi in [0, 2pi), with values within 1e-10 rad of a full turn snapped to 0 (as OMPL does)."""
    if a < 0.0 and a > -1e-10:
        return 0.0
    r = a - TWO_PI * math.floor(a / TWO_PI)
    if TWO_PI - r < 1e-10:
        r = 0.0
    return r


@jit
def wrap_pi(a: float) -> float:
    return mod2pi(a + math.pi) - math.pi



@jit
def segment_end(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float]:
    """End pose of a segment (yaw not wrapped)."""
    if abs(k) < 1e-12:
        return x + length * math.cos(yaw), y + length * math.sin(yaw), yaw
    yaw1 = yaw + k * length
    return x + (math.sin(yaw1) - math.sin(yaw)) / k, y + (math.cos(yaw) - math.cos(yaw1)) / k, yaw1


@jit
def segment_point_distance(
    x: float, y: float, yaw: float, k: float, length: float, px: float, py: float
) -> float:
    """Exact minimum distance from point (px, py) to the segment starting at (x, y, yaw)."""
    if abs(k) < 1e-12:
        ux = math.cos(yaw)
        uy = math.sin(yaw)
        t = (px - x) * ux + (py - y) * uy
        if t < 0.0:
            t = 0.0
        elif t > length:
            t = length
        ex = px - (x + t * ux)
        ey = py - (y + t * uy)
        return math.sqrt(ex * ex + ey * ey)
    r = 1.0 / k
    cx = x - r * math.sin(yaw)
    cy = y + r * math.cos(yaw)
    rad = abs(r)
    vx = px - cx
    vy = py - cy
    dc = math.sqrt(vx * vx + vy * vy)
    sweep = k * length
    phi0 = math.atan2(y - cy, x - cx)
    if dc > 0.0:
        phic = math.atan2(vy, vx)
        rel = mod2pi(phic - phi0) if sweep >= 0.0 else mod2pi(phi0 - phic)
        if rel <= abs(sweep):
            return abs(dc - rad)
    else:
        return rad
    # closest is an end point
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    d0 = math.sqrt((px - x) ** 2 + (py - y) ** 2)
    d1 = math.sqrt((px - x1) ** 2 + (py - y1) ** 2)
    return min(d0, d1)


@jit
def segment_bbox(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float, float]:
    """Exact axis-aligned bounding box (xmin, xmax, ymin, ymax) of a segment."""
    if abs(k) < 1e-12:
        x1 = x + length * math.cos(yaw)
        y1 = y + length * math.sin(yaw)
        return min(x, x1), max(x, x1), min(y, y1), max(y, y1)
    sweep = k * length
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    xmin = min(x, x1)
    xmax = max(x, x1)
    ymin = min(y, y1)
    ymax = max(y, y1)
    r = 1.0 / k
    cx = x - r * math.sin(yaw)
    cy = y + r * math.cos(yaw)
    rad = abs(r)
    phi0 = math.atan2(y - cy, x - cx)
    for q in range(4):
        ang = q * 0.5 * math.pi
        rel = mod2pi(ang - phi0) if sweep >= 0.0 else mod2pi(phi0 - ang)
        if rel <= abs(sweep):
            ex = cx + rad * math.cos(ang)
            ey = cy + rad * math.sin(ang)
            xmin = min(xmin, ex)
            xmax = max(xmax, ex)
            ymin = min(ymin, ey)
            ymax = max(ymax, ey)
    return xmin, xmax, ymin, ymax
