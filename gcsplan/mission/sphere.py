"""Great-circle helpers of the mission readers on a sphere: pyproj's ``Geod`` with ``f = 0``.

The zone-file arcs (:mod:`gcsplan.mission.zone_files.arcs`) and the headings of a repaired QGC plan
(:mod:`gcsplan.mission.qgc_repair`) use them; pyproj is imported on the first call. A sphere of
``earth_radius_m`` is ``Geod(a=R, b=R)``, as in :class:`gcsplan.geo.LocalFrame` (``ellps="sphere"`` would
be PROJ's sphere of 6 370 997 m, not this one).

>>> lat, lon = destination(47.0, 8.0, 90.0, 1000.0)
>>> d, b = distance_bearing(47.0, 8.0, lat, lon)
>>> round(d, 6), round(b, 6)
(1000.0, 90.0)
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pyproj

EARTH_RADIUS_M = 6_371_000.0


@cache
def sphere(earth_radius_m: float = EARTH_RADIUS_M) -> pyproj.Geod:
    """The geodesic calculator of a sphere of ``earth_radius_m`` (one per radius)."""
    import pyproj  # only the readers that need the sphere pay for it

    return pyproj.Geod(a=earth_radius_m, b=earth_radius_m)


def _wrap_lon_deg(lon_deg: float) -> float:
    return (lon_deg + 180.0) % 360.0 - 180.0


def destination(lat_deg: float, lon_deg: float, bearing_deg: float, distance_m: float,
                earth_radius_m: float = EARTH_RADIUS_M) -> tuple[float, float]:
    """The point (lat_deg, lon_deg in [-180, 180)) at great-circle ``distance_m`` and initial ``bearing_deg``."""
    lon, lat, _ = sphere(earth_radius_m).fwd(lon_deg, lat_deg, bearing_deg, distance_m)
    return float(lat), _wrap_lon_deg(float(lon))


def destinations(lat_deg: float, lon_deg: float, bearings_deg: Sequence[float], distances_m: Sequence[float],
                 earth_radius_m: float = EARTH_RADIUS_M) -> list[tuple[float, float]]:
    """:func:`destination` for many bearings and distances from one point, in one call (the same numbers)."""
    n = len(bearings_deg)
    if n == 0:
        return []
    lon, lat, _ = sphere(earth_radius_m).fwd(np.full(n, float(lon_deg)), np.full(n, float(lat_deg)),
                                             np.asarray(bearings_deg, dtype=np.float64),
                                             np.asarray(distances_m, dtype=np.float64))
    return [(float(a), _wrap_lon_deg(float(o))) for a, o in zip(lat, lon, strict=True)]


def distance_bearing(lat0_deg: float, lon0_deg: float, lat1_deg: float, lon1_deg: float,
                     earth_radius_m: float = EARTH_RADIUS_M) -> tuple[float, float]:
    """Great-circle distance (m) and initial bearing (deg, [0, 360)) from point 0 to point 1.

    The bearing between equal points is 0.
    """
    if (lat0_deg, lon0_deg) == (lat1_deg, lon1_deg):
        return 0.0, 0.0
    az, _, d = sphere(earth_radius_m).inv(lon0_deg, lat0_deg, lon1_deg, lat1_deg)
    return float(d), float(az) % 360.0


def bearing_deg(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float, *, final: bool = False
                ) -> float:
    """The initial (or, with ``final``, the arrival) great-circle bearing from point 1 to point 2, compass deg,
    rounded to 1e-9 deg. The bearing between equal points is 0 (``final``: 180).

    >>> round(bearing_deg(0.0, 0.0, 0.0, 1.0), 9), round(bearing_deg(0.0, 0.0, 1.0, 0.0), 9)
    (90.0, 0.0)
    """
    if final:
        return (bearing_deg(lat2_deg, lon2_deg, lat1_deg, lon1_deg) + 180.0) % 360.0
    if (lat1_deg, lon1_deg) == (lat2_deg, lon2_deg):
        return 0.0
    az, _, _ = sphere().inv(lon1_deg, lat1_deg, lon2_deg, lat2_deg)
    return round(float(az) % 360.0, 9) % 360.0
