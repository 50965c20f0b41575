"""The local east-north frame: azimuthal equidistant projection centred on the mission start.

The planner side's only module that imports pyproj (the mission readers' great circles are
:mod:`gcsplan.mission.sphere`). By default the Earth is a sphere of 6371 km (paper Eq. 3).
Points are ``(east_m, north_m)``; geodetic values are passed by keyword.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pyproj

from gcsplan.units import FloatArray, wrap_to_pi

DEFAULT_EARTH_RADIUS_M = 6_371_000.0


@functools.lru_cache(maxsize=64)
def _projections(lat_deg: float, lon_deg: float, r: float
                 ) -> tuple[pyproj.Transformer, pyproj.Transformer, pyproj.Geod]:
    """The forward and inverse transformers and the sphere of a frame, made once per centre (creating a
    Transformer costs about a millisecond; a live editor re-plans around the same start). pyproj's
    Transformer and Geod are thread-safe."""
    geog = pyproj.CRS.from_proj4(f"+proj=longlat +R={r!r} +no_defs")
    aeqd = pyproj.CRS.from_proj4(
        f"+proj=aeqd +lat_0={lat_deg!r} +lon_0={lon_deg!r} +x_0=0 +y_0=0 +R={r!r} +units=m +no_defs"
    )
    return (pyproj.Transformer.from_crs(geog, aeqd, always_xy=True),
            pyproj.Transformer.from_crs(aeqd, geog, always_xy=True), pyproj.Geod(a=r, b=r))


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """Azimuthal equidistant plane at (``origin_lat_deg``, ``origin_lon_deg``) on a sphere of ``earth_radius_m``."""

    origin_lat_deg: float
    origin_lon_deg: float
    earth_radius_m: float = DEFAULT_EARTH_RADIUS_M
    _fwd: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _inv: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _geod: pyproj.Geod = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        fwd, inv, geod = _projections(float(self.origin_lat_deg), float(self.origin_lon_deg),
                                      float(self.earth_radius_m))
        object.__setattr__(self, "_fwd", fwd)
        object.__setattr__(self, "_inv", inv)
        object.__setattr__(self, "_geod", geod)

    def to_local(self, *, lat_deg: FloatArray | float, lon_deg: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """Geodetic degrees to (east_m, north_m); scalars or arrays of equal shape."""
        e, n = self._fwd.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return np.asarray(e, dtype=np.float64), np.asarray(n, dtype=np.float64)

    def to_geodetic(self, east_m: FloatArray | float, north_m: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """(east_m, north_m) to (lat_deg, lon_deg); scalars or arrays of equal shape."""
        lon, lat = self._inv.transform(np.asarray(east_m, dtype=np.float64), np.asarray(north_m, dtype=np.float64))
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def true_heading_to_grid_yaw_rad(self, *, lat_deg: float, lon_deg: float, heading_deg: float) -> float:
        """Local ENU yaw of a true (compass) heading at a point.

        A 10 m step each way along the heading on the sphere is projected, so the result is the
        direction of that course in the plane, including the meridian convergence.
        """
        step = 10.0
        lon1, lat1, _ = self._geod.fwd(lon_deg, lat_deg, heading_deg, step)
        lon0, lat0, _ = self._geod.fwd(lon_deg, lat_deg, heading_deg + 180.0, step)
        e, n = self.to_local(lat_deg=np.array([lat0, lat1]), lon_deg=np.array([lon0, lon1]))
        return wrap_to_pi(math.atan2(float(n[1] - n[0]), float(e[1] - e[0])))

    def grid_yaw_to_true_heading_deg(self, *, east_m: float, north_m: float, yaw_rad: float) -> float:
        """Inverse of :meth:`true_heading_to_grid_yaw_rad`: true heading (deg, [0, 360)) of a local yaw."""
        out = self.grid_yaw_to_true_heading_deg_array(
            np.array([east_m], dtype=np.float64), np.array([north_m], dtype=np.float64),
            np.array([yaw_rad], dtype=np.float64),
        )
        return float(out[0])

    def convergence_deg(self, *, lat_deg: float, lon_deg: float) -> float:
        """Meridian convergence at a point in degrees, with the sign of pyproj's ``Factors.meridian_convergence``.

        It is the angle from true north to grid north (clockwise positive): a true heading becomes
        the grid heading ``heading_deg - convergence_deg`` (-3.63 deg at the paper's goal).
        """
        yaw = self.true_heading_to_grid_yaw_rad(lat_deg=lat_deg, lon_deg=lon_deg, heading_deg=0.0)
        return -math.degrees(wrap_to_pi(math.pi / 2 - yaw))

    def grid_yaw_to_true_heading_deg_array(self, east_m: FloatArray, north_m: FloatArray, yaw_rad: FloatArray
                                           ) -> FloatArray:
        """True headings (deg, [0, 360)) of local yaws at local points; arrays of shape (N,) in and out.

        The points 10 m ahead and behind along the yaw are projected back; the heading is the mean
        of the geodesic azimuths from the point towards the one ahead and away from the one behind.
        """
        e = np.asarray(east_m, dtype=np.float64)
        n = np.asarray(north_m, dtype=np.float64)
        c = 10.0 * np.cos(np.asarray(yaw_rad, dtype=np.float64))
        s = 10.0 * np.sin(np.asarray(yaw_rad, dtype=np.float64))
        lat, lon = self.to_geodetic(e, n)
        lat0, lon0 = self.to_geodetic(e - c, n - s)
        lat1, lon1 = self.to_geodetic(e + c, n + s)
        fwd, _, _ = self._geod.inv(lon, lat, lon1, lat1)
        back, _, _ = self._geod.inv(lon, lat, lon0, lat0)
        a = np.radians(np.asarray(fwd, dtype=np.float64))
        b = np.radians(np.asarray(back, dtype=np.float64)) + np.pi
        mean = np.degrees(np.arctan2(np.sin(a) + np.sin(b), np.cos(a) + np.cos(b)))
        out: FloatArray = np.mod(mean, 360.0)
        return np.where(out >= 360.0, 0.0, out)
