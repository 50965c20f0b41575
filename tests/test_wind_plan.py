"""Wind in a mission: validation, --wind, planning at the conservative radius, metrics, report, zero wind.

The zero-wind identity: a mission without wind and the same mission in a calm plan the same
problem with the same settings, and their outputs are byte-identical except for the wind metrics.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest

from gcsplan.app.pipeline import plan, plan_and_export
from gcsplan.app.solve import build_problem
from gcsplan.cli import main
from gcsplan.errors import MissionFileError
from gcsplan.mission import load_mission
from gcsplan.mission.wind import with_wind
from gcsplan.settings import PRIMITIVE_LENGTH_PER_RADIUS, PlannerConfig
from gcsplan.wind import Wind, conservative_ground_radius, path_flight_time_s
from gcsplan.wind_plan import apply_wind, grid_wind
from tests.helpers import small_mission, write_mission

REPO = Path(__file__).resolve().parent.parent
MISSIONS = REPO / "missions"
WIND_KEYS = {"wind_speed_m_s", "wind_from_deg", "wind_east_m_s", "wind_north_m_s", "planning_radius_m",
             "still_air_flight_time_s", "wind_curvature_ratio_max"}


@pytest.fixture(scope="module")
def airfield_10_from_270() -> Any:
    return plan(with_wind(load_mission(MISSIONS / "uav-airfield.yaml"), Wind(10.0, 270.0)))


# --- the mission file and --wind ----------------------------------------------------------------


def test_wind_block_is_read_and_scales_the_planner(tmp_path: Path):
    p = write_mission(tmp_path, small_mission(wind={"speed_m_s": 8, "from_deg": -45}))
    m = load_mission(p)
    assert m.wind == Wind(8.0, 315.0)
    rg = conservative_ground_radius(150.0, 20.0, 8.0)
    assert m.planning_radius_m == pytest.approx(rg)
    assert m.aircraft.min_turn_radius_m == 150.0  # the aircraft is unchanged; only the planning radius grows
    assert m.planner == PlannerConfig.for_radius(rg)
    assert build_problem(m)[1].min_turn_radius_m == pytest.approx(rg)


def test_planner_overrides_stay_as_given_in_wind(tmp_path: Path):
    m = load_mission(write_mission(tmp_path, small_mission(wind={"speed_m_s": 8, "from_deg": 0},
                                                           planner={"cell_m": 7.0})))
    assert m.planner.cell_m == 7.0
    assert m.planner.primitive_length_m == pytest.approx(PRIMITIVE_LENGTH_PER_RADIUS * m.planning_radius_m)


@pytest.mark.parametrize(("wind", "message"), [
    ({"speed_m_s": 20, "from_deg": 0}, "wind.speed_m_s must be less than the cruise airspeed "
                                       "aircraft.cruise_speed_m_s = 20 m/s (the aircraft could not make headway "
                                       "against it), got 20"),
    ({"speed_m_s": 35.5, "from_deg": 0}, "wind.speed_m_s must be less than the cruise airspeed"),
    ({"speed_m_s": -1, "from_deg": 0}, "wind.speed_m_s must be >= 0, got -1"),
    ({"speed_m_s": "strong", "from_deg": 0}, "wind.speed_m_s must be a number, got 'strong'"),
    ({"speed_m_s": 5, "from_deg": float("nan")}, "wind.from_deg must be finite, got nan"),
    ({"speed_m_s": 5, "from_deg": float("inf")}, "wind.from_deg must be finite"),
    ({"speed_m_s": 5}, "wind.from_deg is required"),
    ({"speed_m_s": 5, "from_deg": 0, "gust_m_s": 3}, "wind.gust_m_s is not a known key (expected one of: from_deg, "
                                                     "speed_m_s)"),
    ("10@270", "wind must be a mapping, got '10@270'"),
])
def test_bad_wind_blocks(tmp_path: Path, wind: object, message: str):
    p = write_mission(tmp_path, small_mission(wind=wind))
    with pytest.raises(MissionFileError) as exc:
        load_mission(p)
    assert str(exc.value).startswith(f"{p}: ")
    assert message in str(exc.value)


def test_with_wind_rejects_a_wind_as_fast_as_the_aircraft(tmp_path: Path):
    m = load_mission(write_mission(tmp_path, small_mission()))
    with pytest.raises(MissionFileError, match=r"m\.yaml: --wind 20@90: the wind speed must be less than the "
                                               r"cruise airspeed .* got 20 m/s"):
        with_wind(m, Wind(20.0, 90.0))
    assert with_wind(m, None) == m


def test_cli_wind_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    p = write_mission(tmp_path, small_mission())
    with pytest.raises(SystemExit) as exc:
        main(["plan", str(p), "--wind", "10", "-o", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert "argument --wind: expected SPEED@FROM" in capsys.readouterr().err
    assert main(["plan", str(p), "--wind", "25@270", "-o", str(tmp_path / "o"), "--no-figures", "-q"]) == 1
    err = capsys.readouterr().err
    assert "--wind 25@270: the wind speed must be less than the cruise airspeed" in err and str(p) in err
    assert not (tmp_path / "o").exists()


def test_cli_wind_overrides_the_file_and_shows_the_flight_time(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    p = write_mission(tmp_path, small_mission(wind={"speed_m_s": 3, "from_deg": 0}))
    out = tmp_path / "o"
    assert main(["plan", str(p), "--wind", "6@90", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    row = next(line for line in text.splitlines() if line.strip().startswith("wind "))
    assert "6 m/s from 90° (true); flight time" in row and "planned at R_g" in row
    metrics = json.loads((out / "trajectory.json").read_text())["metrics"]
    assert metrics["wind_speed_m_s"] == 6.0 and metrics["wind_from_deg"] == 90.0
    assert metrics["planning_radius_m"] == pytest.approx(conservative_ground_radius(150.0, 20.0, 6.0), abs=1e-6)
    report = (out / "report.md").read_text()
    assert "## Wind" in report and "Flight time in this wind" in report


# --- planning in wind ----------------------------------------------------------------------------


def test_planned_at_the_conservative_radius_and_verified_in_the_wind(airfield_10_from_270: Any):
    res = airfield_10_from_270
    assert res.solved
    rg = conservative_ground_radius(150.0, 22.0, 10.0)
    assert res.problem.min_turn_radius_m == pytest.approx(rg)
    assert res.config.primitive_length_m == pytest.approx(PRIMITIVE_LENGTH_PER_RADIUS * rg)
    assert max(abs(s.curvature_1pm) for s in res.trajectory.segments) <= (1 + 1e-9) / rg
    m = res.metrics.as_dict()
    assert set(m) >= WIND_KEYS
    assert m["wind_curvature_ratio_max"] <= 1.0 + 1e-9
    assert m["still_air_flight_time_s"] == pytest.approx(m["length_m"] / 22.0)
    gw = grid_wind(res.mission, res.frame)
    assert gw is not None and math.hypot(gw.east_m_s, gw.north_m_s) == pytest.approx(10.0)
    assert gw.east_m_s == pytest.approx(10.0, abs=0.01)  # from the west: the air moves east (grid ~ true here)
    segs = [(s.start.yaw_rad, s.curvature_1pm, s.length_m) for s in res.trajectory.segments]
    assert m["flight_time_s"] == pytest.approx(path_flight_time_s(segs, 22.0, gw.east_m_s, gw.north_m_s))
    assert m["flight_time_s"] < m["still_air_flight_time_s"]  # the route runs west to east, with the wind


def test_a_still_air_plan_fails_verification_in_the_wind():
    still = plan(load_mission(MISSIONS / "uav-airfield.yaml"))
    assert still.solved
    windy = apply_wind(dataclasses.replace(still, mission=with_wind(still.mission, Wind(10.0, 270.0))))
    assert windy.status.value == "verification_failed" and windy.trajectory is None
    assert "in the wind" in windy.failure_reason and windy.metrics.wind.in_flight.wind_curvature_ratio_max > 1.0
    assert windy.verification is not None and not windy.verification.ok


def test_wind_shown_on_the_map(airfield_10_from_270: Any):
    from gcsplan.report.figures.maps import figure_geographic, figure_local

    for fig in (figure_local(airfield_10_from_270), figure_geographic(airfield_10_from_270)):
        texts = [a.get_text() for a in fig.axes[0].texts]
        assert "wind 10 m/s\nfrom 270°" in texts
        assert any(a.get_gid() == "wind" for a in fig.axes[0].texts)


# --- zero wind: exactly the still-air plan ---------------------------------------------------------


@pytest.mark.parametrize("name", sorted(p.name for p in MISSIONS.glob("*.yaml")))
def test_a_calm_plans_the_same_problem_with_the_same_settings(name: str):
    m = load_mission(MISSIONS / name)
    calm = with_wind(m, Wind(0.0, 123.0))
    assert calm.planner == m.planner and calm.planning_radius_m == m.aircraft.min_turn_radius_m
    assert build_problem(calm)[1] == build_problem(m)[1]


def _strip(doc: Any) -> Any:
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if not k.endswith("_time_s") and k not in WIND_KEYS}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


def test_a_calm_writes_the_same_files(tmp_path: Path):
    m = load_mission(MISSIONS / "uav-airfield.yaml")
    a = plan_and_export(m, tmp_path / "none", figures=False)
    b = plan_and_export(with_wind(m, Wind(0.0, 0.0)), tmp_path / "calm", figures=False)
    assert a.ok and b.ok
    for f in ("mission.plan", "mission.waypoints", "trajectory.geojson"):
        assert (tmp_path / "none" / f).read_bytes() == (tmp_path / "calm" / f).read_bytes(), f
    da = json.loads((tmp_path / "none" / "trajectory.json").read_text())
    db = json.loads((tmp_path / "calm" / "trajectory.json").read_text())
    assert not WIND_KEYS & set(da["metrics"])  # no wind given: no wind keys at all
    assert db["metrics"]["wind_speed_m_s"] == 0.0 and db["metrics"]["wind_curvature_ratio_max"] <= 1 + 1e-9
    assert db["metrics"]["flight_time_s"] == pytest.approx(da["metrics"]["flight_time_s"], rel=1e-12)
    assert _strip(da) == _strip(db)
