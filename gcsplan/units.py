"""Unit conversions and array aliases: the only heading/yaw converters in gcsplan.

Inside the planner yaw is in radians, 0 = east, counter-clockwise positive.
At user-facing edges a heading is in compass degrees, 0 = north, clockwise.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

TWO_PI = 2.0 * math.pi
#: standard gravity (m/s^2)
G_M_S2 = 9.80665
#: MAVLink's integer latitude/longitude scale (degrees * 1e7)
DEG_E7 = 1e7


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
