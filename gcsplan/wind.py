"""A steady uniform wind: its type, the wind triangle, flight time and the ground turn it allows.

A leaf module (numpy only). Conventions:

- A :class:`Wind` is what the user gives: ``speed_m_s`` and ``from_deg``, the direction it blows
  **from**, in compass degrees from **true** north, clockwise (as METAR, ArduPilot's ``SIM_WIND_DIR``
  and the MAVLink ``WIND`` message).
- Inside, the wind is the ENU velocity of the air mass in the local plane, ``(w_e, w_n)`` m/s: where
  the air goes (:func:`air_velocity_enu`; the pipeline turns ``from_deg`` into a grid direction with
  the meridian convergence, :mod:`gcsplan.wind_plan`).
- A ground course ``yaw`` is in radians, 0 = east, counter-clockwise (the planner's yaw): the
  direction the aircraft moves *over the ground*. ``va`` is the true airspeed (the mission's
  ``aircraft.cruise_speed_m_s``), which must exceed the wind speed.

With along-track wind ``w_t = W·e(yaw)`` and left cross-track wind ``w_c = W·n(yaw)``, the ground speed
on a course is ``V_g = w_t + sqrt(va² - w_c²)`` (the wind triangle), and an aircraft whose still-air
minimum turn radius is ``R`` (heading rate ``va/R``) can fly a ground-track curvature of at most

    kappa_max(yaw) = (va / R) · sqrt(va² - w_c²) / V_g²

(the curvature of the trochoid its full-bank turn draws over the ground; McGee & Hedrick 2005, Techy &
Woolsey 2009). Its minimum over all courses is at a pure tailwind: ``1 / R_g`` with the conservative
ground radius ``R_g = R (va + W)² / va²`` (:func:`conservative_ground_radius`), which gcsplan plans
with when a wind is given (:func:`planning_radius_m`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Gauss-Legendre nodes per piece of an arc in :func:`segment_flight_time_s`
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(16)
#: largest course change of one quadrature piece (rad)
_PIECE_RAD = math.pi / 8.0


@dataclass(frozen=True, slots=True)
class Wind:
    """One steady wind over the whole mission: ``speed_m_s`` >= 0 from ``from_deg`` (true, [0, 360)).

    >>> Wind(10.0, 270.0).label()
    '10 m/s from 270°'
    """

    speed_m_s: float
    from_deg: float

    @property
    def calm(self) -> bool:
        """True for a zero wind (planning is then exactly the still-air planning)."""
        return self.speed_m_s == 0.0

    def label(self) -> str:
        """``'10 m/s from 270°'``."""
        return f"{self.speed_m_s:g} m/s from {self.from_deg:g}°"


def normalized_from_deg(from_deg: float) -> float:
    """A direction in [0, 360) (``-90`` and ``270`` are the same wind).

    >>> normalized_from_deg(-90.0), normalized_from_deg(360.0)
    (270.0, 0.0)
    """
    d = float(from_deg) % 360.0
    return 0.0 if d >= 360.0 else d


def parse_wind(text: str) -> Wind:
    """``SPEED@FROM`` (m/s @ compass degrees true, the direction it comes from), e.g. ``10@270``.

    Raises
    ------
    ValueError
        With the expected form, when ``text`` is not two finite numbers around ``@`` or the speed is < 0.

    >>> parse_wind("7.5@-45")
    Wind(speed_m_s=7.5, from_deg=315.0)
    """
    expected = "SPEED@FROM: wind speed in m/s >= 0 and the direction it blows from in compass degrees, e.g. 10@270"
    speed_text, at, from_text = text.partition("@")
    try:
        speed, from_deg = float(speed_text), float(from_text)
    except ValueError:
        raise ValueError(f"expected {expected}, got {text!r}") from None
    if not at or not (math.isfinite(speed) and math.isfinite(from_deg)) or speed < 0.0:
        raise ValueError(f"expected {expected}, got {text!r}")
    return Wind(speed + 0.0, normalized_from_deg(from_deg))


def headway_problem(speed_m_s: float, airspeed_m_s: float) -> str | None:
    """Why a wind cannot be planned for at this airspeed, or None (the speed must be below the airspeed)."""
    if speed_m_s < airspeed_m_s:
        return None
    return (f"must be less than the cruise airspeed aircraft.cruise_speed_m_s = {airspeed_m_s:g} m/s (the "
            "aircraft could not make headway against it)")


def air_velocity_enu(speed_m_s: float, from_yaw_rad: float) -> tuple[float, float]:
    """ENU velocity of the air mass (east, north) for a wind coming from the ENU direction ``from_yaw_rad``.

    >>> [round(v, 12) + 0.0 for v in air_velocity_enu(8.0, math.pi)]  # from the west: the air moves east
    [8.0, 0.0]
    """
    return -speed_m_s * math.cos(from_yaw_rad), -speed_m_s * math.sin(from_yaw_rad)


def conservative_ground_radius(min_turn_radius_m: float, airspeed_m_s: float, wind_speed_m_s: float) -> float:
    """``R (va + W)² / va²``: the ground-track radius an aircraft of still-air radius R can fly at every course.

    >>> round(conservative_ground_radius(150.0, 22.0, 10.0), 1)
    317.4
    """
    return min_turn_radius_m * (airspeed_m_s + wind_speed_m_s) ** 2 / (airspeed_m_s * airspeed_m_s)


def planning_radius_m(min_turn_radius_m: float, airspeed_m_s: float, wind: Wind | None) -> float:
    """The radius gcsplan plans with: ``R_min`` without wind or in a calm, else :func:`conservative_ground_radius`."""
    if wind is None or wind.calm:
        return min_turn_radius_m
    return conservative_ground_radius(min_turn_radius_m, airspeed_m_s, wind.speed_m_s)


def _components(yaw: FloatArray, w_e: float, w_n: float) -> tuple[FloatArray, FloatArray]:
    """Along-track and left cross-track wind on ground courses ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return w_e * c + w_n * s, w_n * c - w_e * s


def ground_speed(yaw: FloatArray | float, va: float, w_e: float, w_n: float) -> FloatArray:
    """Ground speed on ground course ``yaw``: ``w_t + sqrt(va² - w_c²)`` (the wind triangle).

    >>> float(ground_speed(0.0, 22.0, 10.0, 0.0)), float(ground_speed(math.pi, 22.0, 10.0, 0.0))
    (32.0, 12.0)
    """
    w_t, w_c = _components(np.asarray(yaw, dtype=np.float64), w_e, w_n)
    out: FloatArray = w_t + np.sqrt(va * va - w_c * w_c)
    return out


def kappa_max(yaw: FloatArray | float, va: float, min_turn_radius_m: float, w_e: float, w_n: float) -> FloatArray:
    """The largest ground-track curvature (1/m) the aircraft can fly on course ``yaw`` in the wind (module doc)."""
    w_t, w_c = _components(np.asarray(yaw, dtype=np.float64), w_e, w_n)
    root = np.sqrt(va * va - w_c * w_c)
    vg = w_t + root
    out: FloatArray = (va / min_turn_radius_m) * root / (vg * vg)
    return out


def segment_flight_time_s(yaw0_rad: float, curvature_1pm: float, length_m: float, va: float,
                          w_e: float, w_n: float) -> float:
    """Time (s) to fly a line or arc over the ground: ``∫ ds / V_g(yaw0 + curvature·s)``.

    A line is closed form; an arc is integrated by 16-point Gauss-Legendre quadrature on pieces of
    at most 22.5° of course (the integrand is analytic; the error is far below 1e-9 relative for
    wind speeds up to 0.9 of the airspeed).
    """
    if curvature_1pm == 0.0 or length_m == 0.0:
        return length_m / float(ground_speed(yaw0_rad, va, w_e, w_n))
    n = max(1, math.ceil(abs(curvature_1pm) * length_m / _PIECE_RAD))
    h = length_m / n
    s = (np.arange(n)[:, None] + 0.5 * (_GL_NODES[None, :] + 1.0)) * h
    inv = 1.0 / ground_speed(yaw0_rad + curvature_1pm * s, va, w_e, w_n)
    return float(0.5 * h * (inv @ _GL_WEIGHTS).sum())


def path_flight_time_s(segments: Sequence[tuple[float, float, float]], va: float, w_e: float, w_n: float) -> float:
    """Flight time of a path of ``(start yaw rad, curvature 1/m, length m)`` segments in the wind."""
    return sum(segment_flight_time_s(y, k, ln, va, w_e, w_n) for y, k, ln in segments)
