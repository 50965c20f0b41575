"""The as-flown model checked against what the real autopilot recorded (ArduPlane SITL flights).

``tests/fixtures/sitl_flights/*.json`` are flights of the shared ArduPlane SITL (V4.7.0-dev, its default
parameters): the items as sent and as read back, the parameters the vehicle reported and the flown track at
2 Hz. Each is replayed with :class:`gcsplan.flight.model.TrackingModel` from the recorded state at the join
(first planned waypoint reached) and compared with the flight.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gcsplan.flight._kernels import FlightParams
from gcsplan.flight.model import FlownWaypoint, TrackingModel, simulate
from gcsplan.flight.record import SITL_PARAMETERS, compare, load_record
from gcsplan.settings import Autopilot

FIXTURES = sorted((Path(__file__).parent / "fixtures" / "sitl_flights").glob("*.json"))
#: flown-vs-simulated track RMS after the join (measured 0.21-0.39 m on missions, 0.85 m on the loiter)
RMS_BOUND_M = 1.0
#: predicted minus flown minimum clearance (issue 10 target +-3 m; measured -0.37...+0.48 m)
CLEARANCE_BOUND_M = 3.0


def test_fixtures_are_present_and_small() -> None:
    assert len(FIXTURES) >= 6
    assert sum(p.stat().st_size for p in FIXTURES) < 1_000_000


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_defaults_are_what_the_sitl_reports(path: Path) -> None:
    rec = load_record(path)
    default = TrackingModel()
    for param, fld in SITL_PARAMETERS.items():
        assert rec.params[param] == pytest.approx(getattr(default, fld), rel=1e-6), param


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_model_follows_the_recorded_flight(path: Path) -> None:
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
