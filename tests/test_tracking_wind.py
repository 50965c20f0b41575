"""The tracking model in a steady wind, checked against ArduPlane SITL flights flown in wind.

``tests/fixtures/sitl_wind_flights/*.json`` are flights of the shared SITL with ``SIM_WIND_SPD`` /
``SIM_WIND_DIR`` set (``SIM_WIND_TURB 0``; the parameters are in each record), recorded at 5 Hz and kept at
2 Hz. Each is replayed from the recorded state at the join with the model in the recorded wind.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gcsplan.flight.model import FlownWaypoint, TrackingModel, simulate
from gcsplan.flight.record import FlightRecord, compare, load_record
from gcsplan.wind import air_velocity_enu

FIXTURES = sorted((Path(__file__).parent / "fixtures" / "sitl_wind_flights").glob("*.json"))
#: flown-vs-simulated track RMS after the join (the research measured 0.19-0.30 m on these flights)
RMS_BOUND_M = 1.0


def _wind_model(rec: FlightRecord) -> TrackingModel:
    """The record's vehicle in the wind SITL was given (true direction turned into the record's plane)."""
    spd, frm = rec.params["SIM_WIND_SPD"], rec.params["SIM_WIND_DIR"]
    lat, lon = rec.frame.origin_lat_deg, rec.frame.origin_lon_deg
    yaw = rec.frame.true_heading_to_grid_yaw_rad(lat_deg=lat, lon_deg=lon, heading_deg=frm)
    return rec.model().in_wind(*air_velocity_enu(spd, yaw))


def test_fixtures_are_windy_and_small() -> None:
    assert len(FIXTURES) >= 3
    assert sum(p.stat().st_size for p in FIXTURES) < 300_000
    assert all(load_record(p).params["SIM_WIND_SPD"] >= 5.0 for p in FIXTURES)


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_wind_model_follows_the_flight_and_still_air_does_not(path: Path) -> None:
    rec = load_record(path)
    windy = compare(rec, _wind_model(rec))
    still = compare(rec, rec.model())
    assert windy.rms_m <= RMS_BOUND_M, f"{rec.name}: track RMS {windy.rms_m:.2f} m in wind"
    assert still.rms_m > 4.0 * windy.rms_m, f"{rec.name}: still air {still.rms_m:.2f} m, wind {windy.rms_m:.2f} m"


def test_ground_speed_is_airspeed_plus_wind_on_a_straight_leg() -> None:
    """Downwind the track covers V + W per second, upwind V - W; still air is the zero-wind model."""
    base = TrackingModel()
    v = base.speed_m_s
    wp = [FlownWaypoint(x_m=20_000.0, y_m=0.0)]
    for w, expect in ((8.0, v + 8.0), (-8.0, v - 8.0)):
        fl = simulate(wp, start_xy_yaw=(0.0, 0.0, 0.0), model=base.in_wind(w, 0.0), loiter=None,
                      path_length_m=20_000.0, duration_s=100.0)
        step = np.diff(fl.track_xy_m[:, 0]) / fl.time_step_s
        assert step[-100:].mean() == pytest.approx(expect, rel=1e-6)
    calm = simulate(wp, start_xy_yaw=(0.0, 0.0, 0.3), model=base.in_wind(0.0, 0.0), loiter=None,
                    path_length_m=20_000.0, duration_s=60.0)
    ref = simulate(wp, start_xy_yaw=(0.0, 0.0, 0.3), model=base, loiter=None, path_length_m=20_000.0,
                   duration_s=60.0)
    assert np.array_equal(calm.track_xy_m, ref.track_xy_m) and np.array_equal(calm.yaw_rad, ref.yaw_rad)


def test_a_crosswind_start_keeps_its_ground_course() -> None:
    """The start yaw is a ground course: the model crabs into a crosswind and holds the course."""
    m = TrackingModel().in_wind(0.0, 10.0)  # the air moves north; the aircraft flies east
    fl = simulate([FlownWaypoint(x_m=5_000.0, y_m=0.0)], start_xy_yaw=(0.0, 0.0, 0.0), model=m, loiter=None,
                  path_length_m=5_000.0, duration_s=20.0)
    assert abs(fl.track_xy_m[-1, 1]) < 0.5
    assert float(np.abs(fl.yaw_rad).max()) < math.radians(0.5)


def test_a_wind_as_fast_as_the_aircraft_is_refused() -> None:
    with pytest.raises(ValueError, match="slower than the airspeed"):
        TrackingModel().in_wind(30.0, 0.0)


def test_takeoff_drift_follows_the_wind() -> None:
    """Tailwind: the climb ends further on; crosswind from the left: it ends to the right, downwind."""
    from gcsplan.flight.model import TAKEOFF_DRIFT_CLIMB_M, TAKEOFF_SHORT_M, takeoff_drift_m

    climb = TAKEOFF_DRIFT_CLIMB_M
    tail = takeoff_drift_m(TrackingModel().in_wind(10.0, 0.0), 0.0, climb)  # heading east, air moving east
    assert tail[0] == pytest.approx(10.0 * 10.8 - TAKEOFF_SHORT_M) and tail[1] == pytest.approx(0.0)
    cross = takeoff_drift_m(TrackingModel().in_wind(0.0, -10.0), 0.0, climb)  # air moving south
    assert cross[1] == pytest.approx(-85.0) and cross[0] == pytest.approx(-TAKEOFF_SHORT_M)


def test_export_in_wind_keeps_the_margin_as_flown_in_that_wind() -> None:
    """The export flies its own model in the mission's wind: the margin is kept in that wind, not in still air."""
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.mission import load_mission
    from gcsplan.mission.wind import with_wind
    from gcsplan.wind import Wind

    mission = with_wind(load_mission(Path(__file__).parent / "fixtures" / "sitl_short.yaml"), Wind(10.0, 0.0))
    result = plan(mission)
    built = build_mission(result, "ardupilot")
    assert built.model.wind_speed_m_s == pytest.approx(10.0)
    assert built.model.wind_north_m_s == pytest.approx(-10.0, abs=0.01)  # from the north: the air moves south
    assert built.report.flight.min_clearance_m >= mission.safety_margin_m + built.buffer_m - 1e-6
    # the same waypoints flown in still air are a different flight (the wind is in the check)
    from dataclasses import replace as _replace

    from gcsplan.flight.record import simulate_mission

    still = simulate_mission(built.package, start_xy_yaw=(built.report.flight.track_xy_m[0, 0],
                                                          built.report.flight.track_xy_m[0, 1],
                                                          result.problem.start.yaw_rad),
                             vehicle=_replace(built.model, wind_east_m_s=0.0, wind_north_m_s=0.0), frame=result.frame)
    n = min(still.track_xy_m.shape[0], built.report.flight.track_xy_m.shape[0])
    gap = np.hypot(*(still.track_xy_m[:n] - built.report.flight.track_xy_m[:n]).T)
    assert float(gap.max()) > 100.0
