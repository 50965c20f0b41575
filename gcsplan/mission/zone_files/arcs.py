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
[:data:`MIN_STEP_DEG`, :data:`MAX_STEP_DEG`]. Points on the sphere come from :mod:`gcsplan.mission.sphere`
(pyproj's ``Geod``).

>>> lat, lon = destination(47.0, 8.0, 90.0, 1000.0)
>>> d, b = distance_bearing(47.0, 8.0, lat, lon)
>>> round(d, 6), round(b, 6)
(1000.0, 90.0)
"""

from __future__ import annotations

import math
from enum import StrEnum

from gcsplan.mission.sphere import EARTH_RADIUS_M, destination, destinations, distance_bearing

__all__ = ["ARC_PAD_M", "ARC_TOLERANCE_M", "EARTH_RADIUS_M", "MAX_STEP_DEG", "MIN_STEP_DEG", "NM_M", "ArcSide",
           "arc_vertices", "destination", "distance_bearing", "step_deg", "sweep"]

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
    bearings = [start_bearing_deg]
    distances = [radius_m]
    if side is ArcSide.OUTSIDE:
        r = EARTH_RADIUS_M
        far = math.atan(math.tan(radius_m / r) / math.cos(math.radians(step / 2.0))) * r + pad
        bearings += [start_bearing_deg + (k + 0.5) * step for k in range(n)]
        distances += [far] * n
    else:
        bearings += [start_bearing_deg + k * step for k in range(1, n)]
        distances += [radius_m - pad] * (n - 1)
    bearings.append(start_bearing_deg + sweep_deg)
    distances.append(radius_m)
    return destinations(lat_deg, lon_deg, bearings, distances)


def sweep(start_bearing_deg: float, end_bearing_deg: float, clockwise: bool, *, full_if_equal: bool) -> float:
    """The signed sweep (deg, positive clockwise) from one bearing to another in the given direction.

    Equal bearings give 0, or a full turn when ``full_if_equal`` (``DA 5,0,360``; ``DB`` with one point twice).
    """
    if clockwise:
        s = (end_bearing_deg - start_bearing_deg) % 360.0
        return 360.0 if s == 0.0 and full_if_equal else s
    s = (start_bearing_deg - end_bearing_deg) % 360.0
    return -360.0 if s == 0.0 and full_if_equal else -s
