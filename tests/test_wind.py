"""Wind math (gcsplan.wind) and the verifier's wind check (gcsplan.verify.wind), against simulations.

The simulations here fly the point-mass aircraft of the issue in a steady wind: air heading psi,
ground velocity V u(psi) + W, heading rate at most V / R_min. They solve the heading for a course by
bisection on the ground-velocity direction, so they do not use the wind-triangle formulas under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.trajectory import Trajectory
from gcsplan.verify.wind import check_wind_curvature, ground_curvature_limit_1pm
from gcsplan.wind import (
    Wind,
    air_velocity_enu,
    conservative_ground_radius,
    ground_speed,
    kappa_max,
    normalized_from_deg,
    parse_wind,
    planning_radius_m,
    segment_flight_time_s,
)

VA, R = 22.0, 150.0


def _heading_for_course(chi: float, va: float, we: float, wn: float) -> float:
    """The air heading whose ground velocity points along ``chi`` (bisection on the direction error)."""
    def err(psi: float) -> float:
        return math.remainder(math.atan2(va * math.sin(psi) + wn, va * math.cos(psi) + we) - chi, 2 * math.pi)
    lo, hi = chi - math.pi / 2, chi + math.pi / 2  # |crab| < 90 deg when W < V
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if err(lo) * err(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def _simulated_ground_speed(chi: float, va: float, we: float, wn: float) -> float:
    psi = _heading_for_course(chi, va, we, wn)
    return math.hypot(va * math.cos(psi) + we, va * math.sin(psi) + wn)


def test_wind_vector_points_where_the_air_goes():
    # from the west (270 deg true = ENU yaw pi): the air moves east; from the north: it moves south
    e, n = air_velocity_enu(8.0, math.radians(90.0 - 270.0))
    assert (round(e, 9), round(n, 9)) == (8.0, 0.0)
    e, n = air_velocity_enu(5.0, math.radians(90.0 - 0.0))
    assert (round(e, 9), round(n, 9)) == (0.0, -5.0)


@pytest.mark.parametrize("chi_deg", [0, 30, 90, 135, 180, 250, 300])
@pytest.mark.parametrize("w", [(10.0, 0.0), (-3.0, 7.0), (0.0, 0.0), (14.0, -9.0)])
def test_ground_speed_matches_the_vector_sum(chi_deg: float, w: tuple[float, float]):
    chi = math.radians(chi_deg)
    assert float(ground_speed(chi, VA, *w)) == pytest.approx(_simulated_ground_speed(chi, VA, *w), rel=1e-9)


@pytest.mark.parametrize(("yaw0", "k", "length", "w"), [
    (0.3, 0.0, 1234.0, (10.0, 0.0)),
    (0.3, 1.0 / 317.4, 2.0 * math.pi * 317.4, (10.0, 0.0)),   # a full circle at R_g in 10 m/s
    (2.0, -1.0 / 200.0, 900.0, (-4.0, 6.0)),
    (-1.0, 1.0 / 150.0, 300.0, (0.0, -18.0)),                # 18 m/s: 0.82 of the airspeed
])
def test_flight_time_matches_a_time_stepped_flight(yaw0: float, k: float, length: float, w: tuple[float, float]):
    """RK4 in time of ds/dt = |V u(psi(s)) + W|, psi solved for the course of the ground path at s."""
    def rate(s: float) -> float:
        return _simulated_ground_speed(yaw0 + k * s, VA, *w)

    s, t, dt = 0.0, 0.0, 0.05
    while True:
        k1 = rate(s)
        k2 = rate(s + 0.5 * dt * k1)
        k3 = rate(s + 0.5 * dt * k2)
        k4 = rate(s + dt * k3)
        step = dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        if s + step >= length:  # last partial step at the local speed
            t += (length - s) / rate(s)
            break
        s, t = s + step, t + dt
    assert segment_flight_time_s(yaw0, k, length, VA, *w) == pytest.approx(t, rel=2e-5)
    if w == (0.0, 0.0):
        assert segment_flight_time_s(yaw0, k, length, VA, *w) == pytest.approx(length / VA, rel=1e-12)


def test_kappa_max_against_the_closed_forms_of_wind_md():
    w = 10.0
    tail = float(kappa_max(0.0, VA, R, w, 0.0))       # course east, air moving east
    head = float(kappa_max(math.pi, VA, R, w, 0.0))
    cross = float(kappa_max(math.pi / 2, VA, R, w, 0.0))
    assert 1.0 / tail == pytest.approx(R * (VA + w) ** 2 / VA**2, rel=1e-12)
    assert 1.0 / head == pytest.approx(R * (VA - w) ** 2 / VA**2, rel=1e-12)
    assert 1.0 / cross == pytest.approx(R * math.sqrt(VA**2 - w**2) / VA, rel=1e-12)
    assert float(kappa_max(1.234, VA, R, 0.0, 0.0)) == pytest.approx(1.0 / R, rel=1e-12)
    yaw = np.linspace(-math.pi, math.pi, 3601)
    assert 1.0 / float(kappa_max(yaw, VA, R, w, 0.0).min()) == pytest.approx(conservative_ground_radius(R, VA, w),
                                                                             rel=1e-6)


@pytest.mark.parametrize("w", [(10.0, 0.0), (-6.0, -7.0), (0.0, 17.0)])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_kappa_max_is_the_curvature_of_a_simulated_full_bank_turn(w: tuple[float, float], direction: float):
    """Fly psi_dot = +-V/R in the wind (RK4), measure the ground-track curvature by finite differences."""
    we, wn = w
    om = direction * VA / R
    dt, n = 0.01, 6000
    p = np.zeros((n, 2))
    psi = 0.4
    for i in range(1, n):  # the ground velocity depends on psi only: integrate it exactly per step (midpoint)
        pm = psi + 0.5 * dt * om
        p[i] = p[i - 1] + dt * np.array([VA * math.cos(pm) + we, VA * math.sin(pm) + wn]) * (
            math.sin(0.5 * dt * om) / (0.5 * dt * om))
        psi += dt * om
    d1 = np.gradient(p, dt, axis=0)
    d2 = np.gradient(d1, dt, axis=0)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(d1[:, 0], d1[:, 1]) ** 3
    chi = np.arctan2(d1[:, 1], d1[:, 0])
    inner = slice(5, n - 5)
    assert np.allclose(np.abs(kappa[inner]), kappa_max(chi[inner], VA, R, we, wn), rtol=2e-4)
    verifier = np.array([ground_curvature_limit_1pm(c, airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=we,
                                                    wind_north_m_s=wn) for c in chi[inner][::50]])
    assert np.allclose(verifier, kappa_max(chi[inner][::50], VA, R, we, wn), rtol=1e-12)


def _circle(radius: float, yaw0: float = 0.0, sweep: float = 2 * math.pi) -> Trajectory:
    return Trajectory([Segment(start=Pose2(0.0, 0.0, yaw0), curvature_1pm=1.0 / radius, length_m=sweep * radius)])


def test_verifier_rejects_a_still_air_turn_in_wind_and_accepts_r_g():
    we, wn = air_velocity_enu(10.0, math.radians(90.0 - 270.0))
    bad = check_wind_curvature(_circle(R), airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=we, wind_north_m_s=wn)
    assert not bad.ok and bad.problems
    assert bad.worst_ratio == pytest.approx((VA + 10.0) ** 2 / VA**2, rel=1e-9)  # at the downwind course
    assert bad.worst_course_rad == pytest.approx(0.0, abs=1e-9)
    rg = conservative_ground_radius(R, VA, 10.0)
    good = check_wind_curvature(_circle(rg), airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=we,
                                wind_north_m_s=wn)
    assert good.ok and good.worst_ratio == pytest.approx(1.0, abs=1e-9)
    # a still-air radius turn that never faces downwind can be flyable: a quarter turn into the wind
    upwind = check_wind_curvature(_circle(R * 0.9, yaw0=math.pi * 0.75, sweep=math.pi / 2), airspeed_m_s=VA,
                                  min_turn_radius_m=R, wind_east_m_s=we, wind_north_m_s=wn)
    assert upwind.ok
    calm = check_wind_curvature(_circle(R), airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=0.0,
                                wind_north_m_s=0.0)
    assert calm.ok and calm.worst_ratio == pytest.approx(1.0, abs=1e-12)


def test_verifier_is_exact_against_dense_sampling():
    rng = np.random.default_rng(7)
    for _ in range(200):
        we, wn = rng.uniform(-15, 15, 2)
        k = rng.choice([-1, 1]) / rng.uniform(150, 400)
        yaw0, length = rng.uniform(-math.pi, math.pi), rng.uniform(50, 3000)
        arc = Trajectory([Segment(start=Pose2(0, 0, yaw0), curvature_1pm=k, length_m=length)])
        rep = check_wind_curvature(arc, airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=we, wind_north_m_s=wn)
        chi = yaw0 + k * np.linspace(0.0, length, 20001)
        sampled = float((abs(k) / kappa_max(chi, VA, R, we, wn)).max())
        assert rep.worst_ratio >= sampled * (1 - 1e-12)
        assert rep.worst_ratio == pytest.approx(sampled, rel=1e-6)


def test_wind_not_slower_than_the_airspeed_fails_the_check():
    rep = check_wind_curvature(_circle(400.0), airspeed_m_s=VA, min_turn_radius_m=R, wind_east_m_s=VA,
                               wind_north_m_s=0.0)
    assert not rep.ok and "not slower than the airspeed" in rep.problems[0]


def test_planning_radius():
    assert planning_radius_m(R, VA, None) == R
    assert planning_radius_m(R, VA, Wind(0.0, 123.0)) == R
    assert planning_radius_m(R, VA, Wind(10.0, 0.0)) == pytest.approx(317.355, abs=1e-3)
    assert planning_radius_m(R, VA, Wind(5.0, 0.0)) == pytest.approx(225.93, abs=1e-2)


@pytest.mark.parametrize(("text", "expected"), [
    ("10@270", Wind(10.0, 270.0)), ("0@0", Wind(0.0, 0.0)), ("7.5@-90", Wind(7.5, 270.0)),
    ("3@360", Wind(3.0, 0.0)), ("-0@45", Wind(0.0, 45.0)),
])
def test_parse_wind(text: str, expected: Wind):
    assert parse_wind(text) == expected


@pytest.mark.parametrize("text", ["10", "10@", "@270", "ten@270", "-1@270", "nan@0", "5@inf", "5@270@3", ""])
def test_parse_wind_rejects(text: str):
    with pytest.raises(ValueError, match="expected SPEED@FROM"):
        parse_wind(text)


def test_normalized_from_deg():
    assert [normalized_from_deg(d) for d in (-90.0, 0.0, 359.5, 720.0, -1e-20)] == [270.0, 0.0, 359.5, 0.0, 0.0]
