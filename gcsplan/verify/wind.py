"""Independent check of a trajectory against what the aircraft can fly over the ground in a steady wind.

It shares no code with :mod:`gcsplan.wind` (the planner side). The limit is derived here from the
air-relative kinematics, through the air heading rather than the wind triangle: an aircraft whose
still-air minimum turn radius is ``R`` turns its heading ``psi`` at most at ``omega = V/R`` (airspeed
``V``); over the ground it moves with ``v = V u(psi) + W`` and accelerates with ``a = V omega u'(psi)``
(``u'`` is ``u`` turned left by 90°), so the ground-track curvature is at most

    k_lim = (v x a) / |v|³ = (V² / R) (V + W·u(psi)) / |V u(psi) + W|³,

where ``psi`` is the heading that holds the ground course ``chi``: ``V sin(psi - chi) = -W·n(chi)``
(``n`` the left normal of the course), with ``cos(psi - chi) > 0``.

**Exact on every arc.** Write ``c = cos(psi - theta)`` with ``theta`` the downwind direction. Then
``|v|² = V² + W² + 2VWc`` and ``k_lim ∝ h(c) = (V + Wc) / (V² + W² + 2VWc)^(3/2)``, whose derivative
``W sqrt(D) (W² - 2V² - VWc) / D³`` is negative for ``W < V`` (``W² - 2V² - VWc < W² - V² < 0``): the
limit falls monotonically as the heading turns downwind. The course ``chi`` turns with the heading
(``dchi/dpsi = V (V + W·u) / |v|² > 0``) and both are symmetric about the wind axis, so on any set of
courses the smallest limit is at the course nearest ``theta``. An arc sweeps the courses from its
start yaw over ``curvature × length``: its tightest limit is at the downwind course when the sweep
contains it, else at the end of the sweep nearer to it. The check evaluates exactly those courses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcsplan.trajectory import Trajectory
from gcsplan.units import TWO_PI, wrap_to_pi

#: relative tolerance on |curvature| / limit (an arc at exactly the limit passes)
WIND_CURVATURE_REL_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class WindCurvatureReport:
    """Result of :func:`check_wind_curvature`.

    ``worst_ratio`` is the largest |curvature| / limit over all arcs (<= 1 flyable; 0 for a path of
    lines only); ``worst_segment`` (-1 without arcs), ``worst_at_m`` (along track) and
    ``worst_course_rad`` (ground course, ENU) locate where it is reached.
    """

    ok: bool
    problems: tuple[str, ...]
    worst_ratio: float
    worst_segment: int
    worst_at_m: float
    worst_course_rad: float


def ground_curvature_limit_1pm(course_rad: float, *, airspeed_m_s: float, min_turn_radius_m: float,
                               wind_east_m_s: float, wind_north_m_s: float) -> float:
    """The largest ground-track curvature (1/m) flyable on ground course ``course_rad`` (module doc).

    >>> round(ground_curvature_limit_1pm(0.0, airspeed_m_s=22.0, min_turn_radius_m=150.0,
    ...                                  wind_east_m_s=0.0, wind_north_m_s=0.0) * 150.0, 12)
    1.0
    """
    v, we, wn = airspeed_m_s, wind_east_m_s, wind_north_m_s
    w_normal = -we * math.sin(course_rad) + wn * math.cos(course_rad)
    psi = course_rad + math.asin(max(-1.0, min(1.0, -w_normal / v)))
    ux, uy = math.cos(psi), math.sin(psi)
    gx, gy = v * ux + we, v * uy + wn
    speed = math.hypot(gx, gy)
    return (v * v / min_turn_radius_m) * (v + we * ux + wn * uy) / speed**3


def _tightest_course(yaw0: float, sweep: float, downwind: float) -> list[float]:
    """The courses of an arc where its limit can be smallest: its ends, and the downwind course if swept."""
    out = [yaw0, yaw0 + sweep]
    travel = (math.copysign(1.0, sweep) * (downwind - yaw0)) % TWO_PI
    if abs(sweep) >= TWO_PI or travel <= abs(sweep):
        out.append(downwind)
    return out


def check_wind_curvature(trajectory: Trajectory, *, airspeed_m_s: float, min_turn_radius_m: float,
                         wind_east_m_s: float, wind_north_m_s: float) -> WindCurvatureReport:
    """Check |curvature| <= the ground-track limit at every course of every arc (exact, module doc).

    Parameters
    ----------
    trajectory : Trajectory
        The planned ground path (local ENU plane).
    airspeed_m_s : float
        The true airspeed (the mission's cruise speed); must exceed the wind speed.
    min_turn_radius_m : float
        The aircraft's still-air minimum turn radius R_min (not the planning radius).
    wind_east_m_s, wind_north_m_s : float
        The velocity of the air mass in the local plane (where the wind blows to).
    """
    w = math.hypot(wind_east_m_s, wind_north_m_s)
    if not w < airspeed_m_s:
        return WindCurvatureReport(
            ok=False, problems=(f"wind {w:.6g} m/s is not slower than the airspeed {airspeed_m_s:g} m/s",),
            worst_ratio=math.inf, worst_segment=-1, worst_at_m=0.0, worst_course_rad=0.0)
    downwind = math.atan2(wind_north_m_s, wind_east_m_s)
    worst, worst_i, worst_at, worst_chi = 0.0, -1, 0.0, 0.0
    s0 = 0.0
    for i, sg in enumerate(trajectory.segments):
        k = sg.curvature_1pm
        if k != 0.0:
            sweep = k * sg.length_m
            for chi in _tightest_course(sg.start.yaw_rad, sweep, downwind):
                lim = ground_curvature_limit_1pm(chi, airspeed_m_s=airspeed_m_s, min_turn_radius_m=min_turn_radius_m,
                                                 wind_east_m_s=wind_east_m_s, wind_north_m_s=wind_north_m_s)
                ratio = abs(k) / lim
                if ratio > worst:
                    along = (math.copysign(1.0, k) * (chi - sg.start.yaw_rad)) % TWO_PI / abs(k)
                    worst, worst_i, worst_chi = ratio, i, wrap_to_pi(chi)
                    worst_at = s0 + min(along, sg.length_m)
        s0 += sg.length_m
    problems: tuple[str, ...] = ()
    if worst > 1.0 + WIND_CURVATURE_REL_TOL:
        heading = (90.0 - math.degrees(worst_chi)) % 360.0
        problems = (f"segment {worst_i}: ground-track curvature {worst:.6g} × what the aircraft can fly in the "
                    f"wind at grid course {heading:.1f}° ({w:.6g} m/s, still-air R_min {min_turn_radius_m:g} m) "
                    f"at {worst_at:.6g} m along track",)
    return WindCurvatureReport(ok=not problems, problems=problems, worst_ratio=worst, worst_segment=worst_i,
                               worst_at_m=worst_at, worst_course_rad=worst_chi)
