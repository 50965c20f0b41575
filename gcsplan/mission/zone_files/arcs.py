"""Circular arcs on the sphere as polygon vertices that never make a zone smaller.

An arc is the set of points at great-circle distance ``radius_m`` from a centre, between two bearings.
Where the zone lies on the centre's side of the arc (a bulge), the polygon is *circumscribed*: its
edges are tangent to the arc (vertices at half steps, at distance ``atan(tan(r/R) / cos(step/2))``, the
spherical form of ``r / cos(step/2)``), so every point of the arc is inside or on the polygon. Where
the zone lies on the far side (a bite out of the zone), the polygon is *inscribed*: its vertices are
on the arc and its chords cut into the circle, which again adds area to the zone. Both are moved
:data:`ARC_PAD_M` further outward, which covers the difference between a straight edge in the
mission's plane (azimuthal equidistant at the mission start) and one on the sphere.

The step is the largest that keeps the polygon within :data:`ARC_TOLERANCE_M` of the arc, bounded to
[:data:`MIN_STEP_DEG`, :data:`MAX_STEP_DEG`].

>>> lat, lon = destination(47.0, 8.0, 90.0, 1000.0)
>>> d, b = distance_bearing(47.0, 8.0, lat, lon)
>>> round(d, 6), round(b, 6)
(1000.0, 90.0)
"""

from __future__ import annotations

import math
from enum import StrEnum

EARTH_RADIUS_M = 6_371_000.0
NM_M = 1852.0
ARC_TOLERANCE_M = 10.0
ARC_PAD_M = 0.5
MIN_STEP_DEG = 1.0
MAX_STEP_DEG = 5.0


class ArcSide(StrEnum):
    """How an arc is approximated: vertices on it, or the polygon outside it, or inside it."""

    EXACT = "exact"        # vertices on the arc, no pad (to find the outline's orientation)
    OUTSIDE = "outside"    # circumscribed: the zone is on the centre's side
    INSIDE = "inside"      # inscribed: the zone is on the far side of the arc


def destination(lat_deg: float, lon_deg: float, bearing_deg: float, distance_m: float,
                earth_radius_m: float = EARTH_RADIUS_M) -> tuple[float, float]:
    """The point (lat_deg, lon_deg) at great-circle ``distance_m`` and initial ``bearing_deg`` from a point."""
    p1, l1, th = math.radians(lat_deg), math.radians(lon_deg), math.radians(bearing_deg)
    d = distance_m / earth_radius_m
    sp = math.sin(p1) * math.cos(d) + math.cos(p1) * math.sin(d) * math.cos(th)
    p2 = math.asin(max(-1.0, min(1.0, sp)))
    l2 = l1 + math.atan2(math.sin(th) * math.sin(d) * math.cos(p1), math.cos(d) - math.sin(p1) * sp)
    return math.degrees(p2), (math.degrees(l2) + 180.0) % 360.0 - 180.0


def distance_bearing(lat0_deg: float, lon0_deg: float, lat1_deg: float, lon1_deg: float,
                     earth_radius_m: float = EARTH_RADIUS_M) -> tuple[float, float]:
    """Great-circle distance (m) and initial bearing (deg, [0, 360)) from point 0 to point 1."""
    p0, p1 = math.radians(lat0_deg), math.radians(lat1_deg)
    dl = math.radians(lon1_deg - lon0_deg)
    h = math.sin((p1 - p0) / 2) ** 2 + math.cos(p0) * math.cos(p1) * math.sin(dl / 2) ** 2
    d = 2.0 * math.asin(min(1.0, math.sqrt(h))) * earth_radius_m
    b = math.degrees(math.atan2(math.sin(dl) * math.cos(p1),
                                math.cos(p0) * math.sin(p1) - math.sin(p0) * math.cos(p1) * math.cos(dl)))
    return d, b % 360.0


def step_deg(radius_m: float, tolerance_m: float = ARC_TOLERANCE_M) -> float:
    """The angular step (deg) that keeps the polygon within ``tolerance_m`` of an arc of ``radius_m``."""
    half = math.acos(radius_m / (radius_m + tolerance_m))
    return min(MAX_STEP_DEG, max(MIN_STEP_DEG, math.degrees(2.0 * half)))


def arc_vertices(lat_deg: float, lon_deg: float, radius_m: float, start_bearing_deg: float, sweep_deg: float,
                 side: ArcSide, *, tolerance_m: float = ARC_TOLERANCE_M) -> list[tuple[float, float]]:
    """Vertices (lat_deg, lon_deg) from the arc's start point to its end point, both on the arc.

    Parameters
    ----------
    lat_deg, lon_deg : float
        The arc's centre.
    radius_m : float
        Great-circle radius in metres, > 0.
    start_bearing_deg : float
        Bearing of the start point from the centre (deg, clockwise from true north).
    sweep_deg : float
        Signed sweep in degrees: positive clockwise (bearings increasing), at most 360 either way.
    side : ArcSide
        Where the polygon lies against the arc (see the module docstring).
    """
    n = max(1, math.ceil(abs(sweep_deg) / step_deg(radius_m, tolerance_m) - 1e-9))
    step = sweep_deg / n
    pad = 0.0 if side is ArcSide.EXACT else ARC_PAD_M
    out = [destination(lat_deg, lon_deg, start_bearing_deg, radius_m)]
    if side is ArcSide.OUTSIDE:
        r = EARTH_RADIUS_M
        far = math.atan(math.tan(radius_m / r) / math.cos(math.radians(step / 2.0))) * r + pad
        out += [destination(lat_deg, lon_deg, start_bearing_deg + (k + 0.5) * step, far) for k in range(n)]
    else:
        out += [destination(lat_deg, lon_deg, start_bearing_deg + k * step, radius_m - pad) for k in range(1, n)]
    out.append(destination(lat_deg, lon_deg, start_bearing_deg + sweep_deg, radius_m))
    return out


def sweep(start_bearing_deg: float, end_bearing_deg: float, clockwise: bool, *, full_if_equal: bool) -> float:
    """The signed sweep (deg, positive clockwise) from one bearing to another in the given direction.

    Equal bearings give 0, or a full turn when ``full_if_equal`` (``DA 5,0,360``; ``DB`` with one point twice).
    """
    if clockwise:
        s = (end_bearing_deg - start_bearing_deg) % 360.0
        return 360.0 if s == 0.0 and full_if_equal else s
    s = (start_bearing_deg - end_bearing_deg) % 360.0
    return -360.0 if s == 0.0 and full_if_equal else -s
