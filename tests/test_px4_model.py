"""The PX4 tracking model (NPFG, PX4's switching, the SIH airframe) against flights of the real PX4 SITL.

The held-out flights (tests/fixtures/px4_flights_holdout, recorded by tools/record_px4_flights.py; the model's
two airframe constants and its track noise were fitted on tests/fixtures/px4_flights only, with
tools/calibrate_tracking.py --autopilot px4) are replayed from the recorded state after the first waypoint with
the product's PX4 model and the parameters PX4 reported: the flown track within the stated RMS, the minimum
clearance expected with the measured track noise within ±1 m of the flown one (issue 18), the closest zone one
the model has within the noise's reach. No PX4 is needed.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from gcsplan.flight.model import TrackingModel, default_tracking_model, px4_model
from gcsplan.flight.noise import noisy_minimum
from gcsplan.flight.record import compare, load_record, replay
from gcsplan.mission.export_options import parse_export_options
from gcsplan.settings import Autopilot

FIXTURES = Path(__file__).parent / "fixtures"
HOLDOUT = sorted((FIXTURES / "px4_flights_holdout").glob("*.json"))
CALIBRATION = sorted((FIXTURES / "px4_flights").glob("*.json"))
#: flown vs simulated track after the join (stated in docs/flight-model.md)
RMS_BOUND_M = 1.5
CLEARANCE_BOUND_M = 1.0


def _closest_zone(x: np.ndarray, y: np.ndarray, zones: np.ndarray) -> int:
    d = np.hypot(x[:, None] - zones[:, 0], y[:, None] - zones[:, 1]) - zones[:, 2]
    return int(np.unravel_index(int(np.argmin(d)), d.shape)[1])


def test_there_are_held_out_and_calibration_flights() -> None:
    assert len(HOLDOUT) >= 3 and len(CALIBRATION) >= 4
    assert not {p.name for p in HOLDOUT} & {p.name for p in CALIBRATION}


@pytest.mark.parametrize("path", HOLDOUT, ids=[p.stem for p in HOLDOUT])
def test_model_predicts_a_held_out_px4_flight(path: Path) -> None:
    rec = load_record(path)
    assert rec.autopilot == Autopilot.PX4 and rec.zones.shape[0] >= 11
    model = rec.model()
    assert model.rule == Autopilot.PX4 and model.npfg_period_s == rec.params["NPFG_PERIOD"]
    c = compare(rec, model)
    assert c.rms_m <= RMS_BOUND_M, c
    sim = replay(rec, model)
    k = rec.join_index
    noise = model.track_noise
    assert noise is not None
    expected = noisy_minimum(sim.track_xy_m, sim.yaw_rad, sim.time_step_s, rec.zones, noise=noise)
    # the flown minimum lies below the deterministic simulation (the noise at several tight places) ...
    assert c.flown_min_clearance_m < c.simulated_min_clearance_m
    # ... and within 1 m of the minimum expected with the vehicle's measured track noise (issue 18)
    assert abs(c.flown_min_clearance_m - expected.expected_m) <= CLEARANCE_BOUND_M, (c, expected)
    assert expected.p05_m <= c.flown_min_clearance_m + CLEARANCE_BOUND_M
    # the zone PX4 passed closest is one of those the noise makes the closest in >= 5 % of the draws (the
    # construction leaves several tied at margin + buffer: which one a flight passes closest is chance)
    flown_zone = _closest_zone(rec.x_m[k:], rec.y_m[k:], rec.zones)
    assert flown_zone in expected.candidates, (flown_zone, expected.candidates)


def test_px4_defaults_are_what_the_px4_sitl_reports() -> None:
    params = load_record(HOLDOUT[0]).params
    m = default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=14.0)
    assert m.roll_limit_deg == params["FW_R_LIM"] == 50.0
    assert m.acceptance_radius_m == params["NAV_ACC_RAD"] and m.wp_loiter_radius_m == params["NAV_LOITER_RAD"]
    assert math.isclose(m.npfg_period_s, params["NPFG_PERIOD"]) and math.isclose(m.npfg_damping, params["NPFG_DAMPING"],
                                                                                   rel_tol=1e-6)
    assert math.isclose(m.npfg_switch_multiplier, params["NPFG_SW_DST_MLT"], rel_tol=1e-6)
    # PX4 switches at max(NAV_ACC_RAD, NPFG_SW_DST_MLT x ground speed x period x damping): 31.4 m at 14 m/s
    assert math.isclose(m.switch_distance_m(0.5), 0.32 * 14.0 * 10.0 * 0.7)
    assert m.switch_distance_m(0.1) == m.switch_distance_m(2.0)  # PX4 ignores the turn angle and param2
    slow = default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=3.0)
    assert slow.switch_distance_m(1.0) == 10.0  # NAV_ACC_RAD below 4.5 m/s


def test_export_vehicle_takes_px4_parameter_names() -> None:
    opts = parse_export_options({"vehicle": {"NPFG_PERIOD": 12, "FW_R_LIM": 45, "NAV_ACC_RAD": 15,
                                             "npfg_damping": 0.8}}, "m.yaml")
    m = default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=14.0, **opts.vehicle.overrides())
    assert (m.npfg_period_s, m.roll_limit_deg, m.acceptance_radius_m, m.npfg_damping) == (12.0, 45.0, 15.0, 0.8)
    with pytest.raises(Exception, match=r"export.vehicle gives both NPFG_PERIOD and npfg_period_s"):
        parse_export_options({"vehicle": {"NPFG_PERIOD": 12, "npfg_period_s": 10}}, "m.yaml")
    with pytest.raises(Exception, match=r"m.yaml: export.vehicle.NPFG_DAMPING must be in \(0, 1\], got 1.5"):
        parse_export_options({"vehicle": {"NPFG_DAMPING": 1.5}}, "m.yaml")


def test_px4_model_is_not_the_ardupilot_one() -> None:
    ap = TrackingModel()
    px = px4_model()
    assert px.describe().startswith("PX4 NPFG period 10 s") and "L1" not in px.describe()
    assert ap.describe().startswith("L1 period")


def _scene(seed: int) -> str:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    from bench_asflown import scene_yaml

    return scene_yaml(seed, "px4")


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_px4_missions_are_few_items_and_warn_of_no_allowance(seed: int, tmp_path: Path) -> None:
    """Item counts follow from PX4's switching: at most 1.5 x the ArduPilot profile's, no allowance warnings."""
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.mission import load_mission

    path = tmp_path / f"s{seed}.yaml"
    path.write_text(_scene(seed))
    result = plan(load_mission(path))
    assert result.solved
    ap = build_mission(result, "ardupilot")
    px = build_mission(result, "px4")
    assert px.item_count <= 1.5 * ap.item_count, (px.item_count, ap.item_count)
    assert not [w for w in px.warnings if "no vertex placement" in w]
    assert px.report.flight.reached_goal


def test_noisy_minimum_is_the_minimum_of_a_noisy_flight() -> None:
    """Along a straight 30 m from a circle, then past a polygon: noise lowers the expected minimum, reproducibly."""
    from gcsplan.flight.noise import TrackNoise

    t = np.arange(0.0, 120.0, 0.1)
    track = np.column_stack([t * 14.0, np.zeros_like(t)])
    yaw = np.zeros_like(t)
    zones = np.array([[500.0, 80.0, 50.0]])  # 30 m to the left at x = 500
    square = np.array([[1200.0, -60.0], [1300.0, -60.0], [1300.0, -30.0], [1200.0, -30.0]])  # 30 m to the right
    still = noisy_minimum(track, yaw, 0.1, zones, [square], noise=TrackNoise(sd_m=0.0, correlation_s=4.0))
    assert still.expected_m == still.p05_m == pytest.approx(30.0, abs=1e-9)
    noise = TrackNoise(sd_m=0.85, correlation_s=3.9)
    a = noisy_minimum(track, yaw, 0.1, zones, [square], noise=noise)
    b = noisy_minimum(track, yaw, 0.1, zones, [square], noise=noise)
    assert a == b  # seeded
    assert a.simulated_m == pytest.approx(30.0, abs=1e-9)
    assert a.p05_m < a.expected_m < 30.0 - 0.5 * noise.sd_m  # two tight passes: the minimum lies ~1 sigma lower
    assert a.closest_obstacle in (0, 1)
    one = noisy_minimum(track[:600], yaw[:600], 0.1, zones, noise=noise)  # only the circle's pass
    assert one.expected_m > a.expected_m  # more tight places, lower expected minimum
    with pytest.raises(ValueError, match="sd_m must be >= 0"):
        TrackNoise(sd_m=-1.0, correlation_s=1.0)


def test_px4_buffer_covers_the_track_noise() -> None:
    from gcsplan.asflown.construct import NOISE_BUFFER_SD, default_buffer_m

    m = default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=14.0)
    assert m.track_noise is not None and m.noise_sd_m == 0.85
    assert default_buffer_m(100.0, m.noise_sd_m) == pytest.approx(2.0 * 100 / 150 + NOISE_BUFFER_SD * 0.85)
    assert default_tracking_model("ardupilot", min_turn_radius_m=150.0, cruise_speed_m_s=22.0).track_noise is None


def test_a_steep_climb_out_warns_for_px4(tmp_path: Path) -> None:
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.mission import load_mission

    text = (FIXTURES / "px4_short.yaml").read_text().replace(
        "home_altitude_amsl_m: 488", "home_altitude_amsl_m: 488\n  takeoff: true\n  takeoff_climb_angle_deg: {a}")
    warned = {}
    for angle in (15, 30):
        path = tmp_path / f"a{angle}.yaml"
        path.write_text(text.replace("{a}", str(angle)))
        built = build_mission(plan(load_mission(path)), "px4")
        warned[angle] = [w for w in built.warnings if "runway take-off" in w]
    assert not warned[15] and "173.21 m at 30 deg" in warned[30][0]
