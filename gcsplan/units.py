"""Unit conversions, length formatting and array aliases: the only such helpers in gcsplan.

Inside the planner yaw is in radians, 0 = east, counter-clockwise positive.
At user-facing edges a heading is in compass degrees, 0 = north, clockwise; latitude and longitude
travel to MAVLink as integer degrees * 1e7; lengths are shown in km for aircraft whose minimum turn
radius is at least :data:`KM_THRESHOLD_M`, else in metres (:class:`LengthScale`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

TWO_PI = 2.0 * math.pi
#: standard gravity (m/s^2)
G_M_S2 = 9.80665
#: MAVLink's integer latitude/longitude scale (degrees * 1e7)
DEG_E7 = 1e7
#: lengths are shown in km for aircraft with a minimum turn radius of at least this (m)
KM_THRESHOLD_M = 10_000.0


def deg_to_deg_e7(value_deg: float) -> int:
    """Degrees to MAVLink's integer degrees * 1e7 (rounded to nearest).

    >>> deg_to_deg_e7(47.3977419)
    473977419
    """
    return round(float(value_deg) * DEG_E7)


def deg_e7_to_deg(value_deg_e7: int) -> float:
    """MAVLink's integer degrees * 1e7 back to degrees.

    >>> deg_e7_to_deg(473977419)
    47.3977419
    """
    return value_deg_e7 / DEG_E7


def wrap_to_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi).

    >>> wrap_to_pi(3 * math.pi)
    -3.141592653589793
    """
    return (angle_rad + math.pi) % TWO_PI - math.pi


def wrap_to_2pi(angle_rad: float) -> float:
    """Wrap an angle to [0, 2*pi)."""
    return angle_rad % TWO_PI


def heading_deg_to_yaw_rad(heading_deg: float) -> float:
    """Compass heading (deg, 0 = north, clockwise) to ENU yaw (rad, 0 = east, CCW), in [-pi, pi).

    >>> round(heading_deg_to_yaw_rad(290.0), 6) == round(math.radians(160.0), 6)
    True
    """
    return wrap_to_pi(math.radians(90.0 - heading_deg))


def yaw_rad_to_heading_deg(yaw_rad: float) -> float:
    """ENU yaw (rad) to compass heading in degrees, in [0, 360).

    >>> yaw_rad_to_heading_deg(math.pi / 2)
    0.0
    """
    h = (90.0 - math.degrees(yaw_rad)) % 360.0
    return 0.0 if h >= 360.0 else h


def yaw_rad_to_heading_deg_array(yaw_rad: FloatArray) -> FloatArray:
    """Vectorised :func:`yaw_rad_to_heading_deg`; same shape in and out."""
    h: FloatArray = np.mod(90.0 - np.degrees(yaw_rad), 360.0)
    return np.where(h >= 360.0, 0.0, h)


@dataclass(frozen=True, slots=True)
class LengthScale:
    """How lengths are displayed: ``unit`` (``"km"`` or ``"m"``) and ``factor_m`` metres per unit.

    Examples
    --------
    >>> s = length_scale(90_000.0)
    >>> s.unit, s.fmt(565_663.2)
    ('km', '565.663 km')
    >>> length_scale(150.0).fmt(1234.56)
    '1234.6 m'
    """

    unit: str
    factor_m: float
    digits: int

    def to_unit(self, value_m: float) -> float:
        """A length in metres expressed in :attr:`unit`."""
        return value_m / self.factor_m

    def fmt(self, value_m: float | None, digits: int | None = None, *, missing: str = "n/a") -> str:
        """A length in metres as text in :attr:`unit`, e.g. ``"5.056 km"``; ``missing`` for None or inf."""
        if value_m is None or not math.isfinite(value_m):
            return missing
        d = self.digits if digits is None else digits
        return f"{value_m / self.factor_m:.{d}f} {self.unit}"

    def fmt_vs(self, value_m: float | None, reference_m: float) -> str:
        """Like :meth:`fmt`, with extra digits until the text differs from ``reference_m``'s.

        A clearance of 50.0004 m against a 50 m margin reads ``"50.0004 m"``, not ``"50.0 m"``.

        >>> length_scale(150.0).fmt_vs(50.0004, 50.0)
        '50.0004 m'
        """
        if value_m is None or not (math.isfinite(value_m) and math.isfinite(reference_m)):
            return self.fmt(value_m)
        for d in range(self.digits, self.digits + 7):
            if round(value_m / self.factor_m, d) != round(reference_m / self.factor_m, d):
                return self.fmt(value_m, d)
        return self.fmt(value_m, self.digits + 6)


def length_scale(min_turn_radius_m: float, *, metre_digits: int = 1) -> LengthScale:
    """The display scale for an aircraft: km when ``min_turn_radius_m`` >= 10 km, else metres.

    Parameters
    ----------
    min_turn_radius_m : float
        Minimum turn radius of the aircraft in metres, > 0.
    metre_digits : int
        Decimals of the metre scale (the km scale always has 3).
    """
    if min_turn_radius_m >= KM_THRESHOLD_M:
        return LengthScale("km", 1000.0, 3)
    return LengthScale("m", 1.0, metre_digits)


def format_length_m(value_m: float, scale_m: float) -> str:
    """A length for warnings and summary rows: ``"1.234 km"`` when ``scale_m`` >= 10 km, else ``"12.34 m"``.

    ``scale_m`` is the aircraft's minimum turn radius; a non-finite value reads ``"none"``.

    >>> format_length_m(30.004, 150.0), format_length_m(5056.0, 90_000.0), format_length_m(math.inf, 1.0)
    ('30.00 m', '5.056 km', 'none')
    """
    return length_scale(scale_m, metre_digits=2).fmt(value_m, missing="none")
