"""The as-flown model checked against what the real autopilot recorded (ArduPlane SITL flights).

``tests/fixtures/sitl_flights/*.json`` are flights of ArduPlane SITL (V4.7.0-dev, its ``plane.parm``
defaults): the items as sent and as read back, the parameters the vehicle reported and the flown track at
2 Hz. Each is replayed with :class:`gcsplan.flight.model.TrackingModel` from the recorded state at the join
(first planned waypoint reached) and compared with the flight. These are the flights the model was
calibrated on (``tools/calibrate_tracking.py``), so ``test_calibration_fit_*`` checks the fit, in sample.

``tests/fixtures/sitl_flights_holdout/*.json`` are flights the model has never seen (recorded by
``tools/record_sitl_fixtures.py --flights`` through ``gcsplan fly``'s path: other places, start headings
and turn radii 120, 200 and 250 m, and a scene of polygons, which no calibration flight had). The
held-out test checks the prediction on them against what :mod:`gcsplan.flight.model` claims from the
calibration (track RMS 0.23-0.42 m, minimum clearance error -0.69...+0.12 m), with a stated margin.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gcsplan.flight._kernels import FlightParams
from gcsplan.flight.model import FlownWaypoint, TrackingModel, simulate
from gcsplan.flight.record import SITL_PARAMETERS, FlightRecord, compare, load_record, replay
from gcsplan.settings import Autopilot
from gcsplan.waypoints.legs import point_clearances_m
from gcsplan.zones import CircleZone, PolygonZone

FIXTURES = sorted((Path(__file__).parent / "fixtures" / "sitl_flights").glob("*.json"))
HOLDOUT = sorted((Path(__file__).parent / "fixtures" / "sitl_flights_holdout").glob("*.json"))
#: flown-vs-simulated track RMS after the join (measured 0.21-0.39 m on missions, 0.85 m on the loiter)
RMS_BOUND_M = 1.0
#: predicted minus flown minimum clearance (issue 10 target +-3 m; measured -0.37...+0.48 m)
CLEARANCE_BOUND_M = 3.0


def test_fixtures_are_present_and_small() -> None:
    assert len(FIXTURES) >= 6
    assert sum(p.stat().st_size for p in FIXTURES) < 1_000_000


@pytest.mark.parametrize("path", FIXTURES + HOLDOUT, ids=lambda p: p.stem)
def test_defaults_are_what_the_sitl_reports(path: Path) -> None:
    rec = load_record(path)
    default = TrackingModel()
    for param, fld in SITL_PARAMETERS.items():
        assert rec.params[param] == pytest.approx(getattr(default, fld), rel=1e-6), param


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_calibration_fit_follows_the_recorded_flight(path: Path) -> None:
    """In sample: the flights the model constants were fitted on."""
    rec = load_record(path)
    cmp = compare(rec, rec.model())
    assert cmp.rms_m <= RMS_BOUND_M, f"{rec.name}: track RMS {cmp.rms_m:.2f} m"
    if rec.zones.shape[0]:
        assert abs(cmp.clearance_error_m) <= CLEARANCE_BOUND_M, (
            f"{rec.name}: predicted {cmp.simulated_min_clearance_m:.2f} m, flown {cmp.flown_min_clearance_m:.2f} m")


def test_the_old_assumption_would_not_follow_the_flight() -> None:
    """The check can fail: an L1 of R/4 (the model this replaced) misses the S-turn flight by metres."""
    rec = load_record(next(p for p in FIXTURES if p.stem == "rnd11_runin"))
    good = compare(rec, rec.model())
    l1 = 150.0 / 4
    wrong = compare(rec, TrackingModel(l1_period_s=math.pi * l1 / (0.75 * TrackingModel().speed_m_s)))
    assert wrong.rms_m > 4 * good.rms_m
    assert abs(wrong.clearance_error_m) > 3.0


def test_precompensated_mission_kept_the_margin_in_sitl() -> None:
    """A mission built by the construction (margin 50 m + 2 m buffer) flown in SITL keeps the margin."""
    rec = load_record(next(p for p in FIXTURES if p.stem.startswith("construct_")))
    cmp = compare(rec, rec.model())
    assert cmp.flown_min_clearance_m >= rec.margin_m
    # while the same plan as plain resampled waypoints was predicted well inside the margin
    assert rec.raw["meta"]["baseline_min_clearance_m"] < rec.margin_m - 5.0


# --- held out: flights the model was not calibrated on ------------------------------------------------------------

#: what gcsplan/flight/model.py claims from the calibration flights
CLAIMED_RMS_M = (0.23, 0.42)
CLAIMED_CLEARANCE_ERROR_M = (-0.69, 0.12)
#: the margin allowed on data the model has not seen: the RMS may exceed the claimed range by half of its top, the
#: clearance error leave it by 0.5 m either way (held-out measured: see the README of the fixtures folder)
HOLDOUT_RMS_BOUND_M = 1.5 * CLAIMED_RMS_M[1]
HOLDOUT_CLEARANCE_ERROR_M = (CLAIMED_CLEARANCE_ERROR_M[0] - 0.5, CLAIMED_CLEARANCE_ERROR_M[1] + 0.5)


def _zones(rec: FlightRecord) -> tuple[tuple[CircleZone, ...], tuple[PolygonZone, ...]]:
    """The record's circles and its polygons (``meta.polygon_zones``) in the record's plane."""
    circles = tuple(CircleZone(name=f"c{i}", x_m=float(x), y_m=float(y), radius_m=float(r))
                    for i, (x, y, r) in enumerate(rec.zones))
    polygons = []
    for z in rec.raw["meta"].get("polygon_zones", []):
        lat, lon = np.array(z["vertices"], dtype=np.float64).T
        e, n = rec.frame.to_local(lat_deg=lat, lon_deg=lon)
        polygons.append(PolygonZone(name=z["name"], vertices_m=tuple(zip(map(float, e), map(float, n), strict=True))))
    return circles, tuple(polygons)


def holdout_measures(rec: FlightRecord) -> tuple[float, float, float]:
    """(track RMS, flown min clearance, predicted minus flown min clearance) after the join, polygons included."""
    model = rec.model()
    cmp = compare(rec, model)
    sim = replay(rec, model).track_xy_m
    circles, polygons = _zones(rec)
    k = rec.join_index

    def clearance(x: np.ndarray, y: np.ndarray) -> float:
        return float(point_clearances_m(x, y, circles, polygons).min())

    flown = clearance(rec.x_m[k:], rec.y_m[k:])
    return cmp.rms_m, flown, clearance(sim[:, 0], sim[:, 1]) - flown


def test_holdout_flights_are_present_small_and_not_calibration_flights() -> None:
    assert len(HOLDOUT) >= 4
    assert sum(p.stat().st_size for p in HOLDOUT) < 400_000
    assert not {p.stem for p in HOLDOUT} & {p.stem for p in FIXTURES}
    recs = [load_record(p) for p in HOLDOUT]
    radii = {r.raw["meta"]["mission_yaml"]["aircraft"]["min_turn_radius_m"] for r in recs}
    assert len(radii) >= 3, radii
    assert any(r.raw["meta"]["polygon_zones"] for r in recs)
    for r in recs:
        assert r.raw["meta"]["kind"] == "holdout"
        assert r.join_index > 0 and r.t_s[-1] - r.t_s[r.join_index] > 60.0  # a real flight after the join


@pytest.mark.parametrize("path", HOLDOUT, ids=lambda p: p.stem)
def test_model_predicts_a_held_out_flight(path: Path) -> None:
    rec = load_record(path)
    rms, flown, error = holdout_measures(rec)
    assert rms <= HOLDOUT_RMS_BOUND_M, f"{rec.name}: track RMS {rms:.2f} m"
    assert HOLDOUT_CLEARANCE_ERROR_M[0] <= error <= HOLDOUT_CLEARANCE_ERROR_M[1], (
        f"{rec.name}: predicted minus flown min clearance {error:+.2f} m (flown {flown:.2f} m)")
    assert flown >= rec.margin_m  # gcsplan's exported mission kept the margin in SITL


def test_the_holdout_check_can_fail() -> None:
    """The old L1 = R/4 model misses a held-out flight by far more than the bounds allow."""
    rec = load_record(HOLDOUT[0])
    l1 = 150.0 / 4
    wrong = compare(rec, TrackingModel(l1_period_s=math.pi * l1 / (0.75 * TrackingModel().speed_m_s)))
    assert wrong.rms_m > HOLDOUT_RMS_BOUND_M
@pytest.mark.parametrize("rule", ["ardupilot", "px4", "generic"])
def test_kernel_params_carry_each_model_field_under_its_name(rule: str) -> None:
    # every field a distinct value, so that a field built from the wrong one shows
    names = ("speed_m_s", "l1_period_s", "l1_damping", "l1_xtrack_i", "wp_radius_m", "wp_loiter_radius_m",
             "roll_limit_deg", "roll_time_constant_s", "roll_rate_max_deg_s", "rate_lag_s", "k_turn", "nav_period_s",
             "step_s", "past_b_s", "gravity_m_s2", "wind_east_m_s", "wind_north_m_s")
    values = {name: 10.0 + 1.25 * i for i, name in enumerate(names)}
    values.update(wind_east_m_s=1.5, wind_north_m_s=-2.5, acceptance_radius_m=33.0)
    model = TrackingModel(rule=Autopilot(rule), eas2tas=1.02, **values)
    params = model.kernel_params()
    for name in names:
        assert getattr(params, name) == getattr(model, name), name
        assert type(getattr(params, name)) is float, name
    assert params.eas2tas_sq == model.eas2tas_sq
    assert params.acceptance_radius_m == model.vehicle_acceptance_m == 33.0
    assert params.bank_command_delay_s == 0.0
    assert params.rule == {"ardupilot": 0, "px4": 1, "generic": 2}[rule]
    assert set(FlightParams._fields) == {*names, "eas2tas_sq", "acceptance_radius_m", "bank_command_delay_s", "rule"}


def test_simulate_returns_the_kernel_track_by_name() -> None:
    model = TrackingModel(wind_east_m_s=3.0, wind_north_m_s=1.0)
    wps = [FlownWaypoint(x_m=600.0, y_m=0.0), FlownWaypoint(x_m=1200.0, y_m=400.0)]
    flight = simulate(wps, start_xy_yaw=(0.0, 0.0, 0.0), model=model, loiter=None, path_length_m=1300.0)
    assert flight.goal_index > 0
    # the yaw is the ground course (in wind it differs from the air heading), the positions east/north
    step = np.diff(flight.track_xy_m[: flight.goal_index], axis=0)
    course = np.arctan2(step[:, 1], step[:, 0])
    err = np.angle(np.exp(1j * (course - flight.yaw_rad[1: flight.goal_index])))
    assert float(np.abs(err).max()) < 0.02
    assert flight.active_index[0] == 0 and flight.active_index[flight.goal_index] == 2
    assert np.isclose(flight.track_xy_m[flight.goal_index, 0], 1200.0, atol=150.0)


@pytest.mark.parametrize("rule", ["ardupilot", "px4"])
def test_the_kernel_stops_after_the_loiter_turns_with_the_same_track(rule: str) -> None:
    """simulate() lets the kernel stop once the closing loiter's turns are flown: the track it keeps is, step for
    step, the one of the kernel flying the whole duration."""
    from gcsplan.flight._kernels import FlightPlan, FlightState, fly_kernel
    from gcsplan.flight._npfg import fly_npfg_kernel
    from gcsplan.flight.model import FlownLoiter, default_tracking_model

    model = default_tracking_model(rule, min_turn_radius_m=150.0, cruise_speed_m_s=22.0)
    wps = [FlownWaypoint(x_m=800.0, y_m=0.0), FlownWaypoint(x_m=1600.0, y_m=500.0)]
    loiter = FlownLoiter(x_m=1600.0, y_m=650.0, radius_m=150.0, planned_radius_m=150.0, ccw=True)
    flight = simulate(wps, start_xy_yaw=(0.0, 0.0, 0.0), model=model, loiter=loiter, path_length_m=1700.0)
    plan = FlightPlan(kind=np.array([0, 0, 1]), north_m=np.array([0.0, 500.0, 650.0]),
                      east_m=np.array([800.0, 1600.0, 1600.0]), acceptance_m=np.zeros(3),
                      loiter_radius_m=np.array([0.0, 0.0, 150.0]), loiter_direction=np.array([1.0, 1.0, -1.0]))
    state = FlightState(item_index=0, prev_north_m=0.0, prev_east_m=0.0, crosstrack=True, north_m=0.0, east_m=0.0,
                        course_rad=0.5 * math.pi, roll_rad=0.0)
    whole = (fly_npfg_kernel(plan, state, model.npfg_params(), 600.0) if rule == "px4"
             else fly_kernel(plan, state, model.kernel_params(), 600.0))
    end = flight.track_xy_m.shape[0]
    assert 0 < flight.goal_index < end < whole.north_m.shape[0] // 2, "the loiter turn ends well before 600 s"
    assert np.array_equal(flight.track_xy_m, np.column_stack([whole.east_m[:end], whole.north_m[:end]]))
    ang = np.unwrap(np.arctan2(flight.track_xy_m[:, 1] - 650.0, flight.track_xy_m[:, 0] - 1600.0)[
        int(np.nonzero(flight.active_index >= 2)[0][0]):])
    assert abs(ang[-1] - ang[0]) >= 2 * math.pi > abs(ang[-2] - ang[0]), "cut right after one full turn"
