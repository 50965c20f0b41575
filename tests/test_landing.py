"""``landing:``: the mission field and its errors, the verifier's approach / go-around / altitude checks, the
exported landing sequence per profile, read back by MAVSDK's QGC importer and pymavlink (docs/landing.md)."""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.app.pipeline import plan, plan_and_export
from gcsplan.errors import MissionFileError
from gcsplan.export.wpl import load_wpl
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.landing import MAV_CMD_DO_LAND_START, MAV_CMD_NAV_LAND, MAV_FRAME_MISSION
from gcsplan.mission import load_mission, parse_mission
from gcsplan.mission.landing import DEFAULT_GLIDE_SLOPE_DEG, SETTLE_PER_RADIUS
from gcsplan.planner.problem import PlanStatus
from gcsplan.planner.state_space import Pose2
from gcsplan.verify.landing import check_altitude_profile, landing_paths, verify_landing
from gcsplan.zones import CircleZone
from tests.test_export import Importers

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "missions" / "uav-landing.yaml"

BASE: dict[str, Any] = {
    "name": "land-test",
    "start": {"lat_deg": 47.3977419, "lon_deg": 8.5455938, "heading_deg": 90},
    "landing": {"lat_deg": 47.3979, "lon_deg": 8.5760, "heading_deg": 270, "approach_length_m": 800},
    "altitude_m": 80,
    "aircraft": {"min_turn_radius_m": 150, "cruise_speed_m_s": 22},
    "safety_margin_m": 50,
    "no_fly_zones": [{"name": "wood", "lat_deg": 47.4010, "lon_deg": 8.5590, "radius_m": 180}],
    "export": {"takeoff": True, "home_altitude_amsl_m": 400},
}


def _mission(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        elif isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(value)
        else:
            data[key] = value
    return data


def _dist_m(lat0: float, lon0: float, lat1: float, lon1: float) -> float:
    k = math.pi / 180.0 * 6_371_000.0
    return math.hypot((lon1 - lon0) * k * math.cos(math.radians(lat0)), (lat1 - lat0) * k)


# ---------------------------------------------------------------- the field, its defaults and errors


def test_landing_constants_are_pymavlinks() -> None:
    from pymavlink.dialects.v20 import common as mavlink

    assert (MAV_CMD_NAV_LAND, MAV_CMD_DO_LAND_START, MAV_FRAME_MISSION) == (
        mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_DO_LAND_START, mavlink.MAV_FRAME_MISSION)


def test_defaults_and_the_goal_is_the_final_approach_fix() -> None:
    m = parse_mission(_mission(landing={"approach_length_m": None}), "x.yaml")
    ld = m.landing
    assert ld is not None and ld.glide_slope_deg == DEFAULT_GLIDE_SLOPE_DEG
    settle = SETTLE_PER_RADIUS * 150
    assert ld.approach_length_m == pytest.approx(80 / math.tan(math.radians(4.5)) + settle)
    assert ld.approach_alt_m == pytest.approx(80.0)  # the default glide starts at the cruise altitude
    assert _dist_m(ld.lat_deg, ld.lon_deg, m.goal.lat_deg, m.goal.lon_deg) == pytest.approx(ld.approach_length_m,
                                                                                            abs=0.05)
    assert m.goal.lon_deg > ld.lon_deg and m.goal.heading_deg == 270  # the FAF lies east of a westbound runway
    short = parse_mission(_mission(), "x.yaml").landing
    assert short is not None and short.approach_alt_m == pytest.approx(500 * math.tan(math.radians(4.5)))


@pytest.mark.parametrize(("changes", "expected"), [
    ({"goal": {"lat_deg": 47.40, "lon_deg": 8.58, "heading_deg": 90}},
     "x.yaml: landing and goal are both given; expected one of them"),
    ({"landing": None}, "x.yaml: goal is required"),
    ({"landing": {"glide_slope_deg": 12}},
     "x.yaml: landing.glide_slope_deg needs a sink of 4.68 m/s at the cruise speed 22 m/s, more than 0.8 x "
     "aircraft.max_sink_rate_m_s (5 m/s), got 12; expected at most 10.30 deg"),
    ({"aircraft": {"max_sink_rate_m_s": 1.5}}, "x.yaml: landing.glide_slope_deg needs a sink of 1.73 m/s"),
    ({"no_fly_zones": [{"name": "tower", "lat_deg": 47.3979, "lon_deg": 8.5762, "radius_m": 60}]},
     "x.yaml: landing: the runway's touchdown point is inside zone 'tower', expected a clearance > "
     "safety_margin_m (50 m)"),
    ({"no_fly_zones": [{"name": "barn", "lat_deg": 47.3984, "lon_deg": 8.5830, "radius_m": 20}]},
     "x.yaml: landing: the final approach is 35.6 m from zone 'barn'"),
    ({"no_fly_zones": [{"name": "mast", "lat_deg": 47.3979, "lon_deg": 8.5745, "radius_m": 30}]},
     "x.yaml: landing: the go-around's straight climb is inside zone 'mast'"),
    ({"no_fly_zones": [{"name": "pen", "vertices": [[47.4003, 8.5725], [47.4003, 8.5740], [47.4012, 8.5732]]}]},
     "x.yaml: landing: the go-around's turn back (R_min either side of the climb's end) is inside zone 'pen'"),
    ({"landing": {"approach_length_m": 350}}, "x.yaml: landing.approach_length_m must be at least"),
    ({"aircraft": {"max_climb_rate_m_s": -1}}, "x.yaml: aircraft.max_climb_rate_m_s must be > 0, got -1"),
    ({"heading_reference": "grid"}, "x.yaml: landing needs heading_reference: true"),
])
def test_bad_landings_are_one_line_errors(changes: dict[str, Any], expected: str) -> None:
    with pytest.raises(MissionFileError) as err:
        parse_mission(_mission(**changes), "x.yaml")
    text = str(err.value)
    assert text.startswith(expected), text
    assert "\n" not in text


# ---------------------------------------------------------------- the verifier


def test_altitude_profile_check_names_a_descent_too_steep() -> None:
    ok = check_altitude_profile([0, 1000, 1400], [80, 80, 40], speed_m_s=22, max_climb_rate_m_s=5,
                                max_sink_rate_m_s=5, labels=["a", "b", "c"])
    assert not ok.problems and ok.max_sink_rate_m_s == pytest.approx(2.2)
    bad = check_altitude_profile([0, 1000, 1100], [80, 80, 40], speed_m_s=22, max_climb_rate_m_s=5,
                                 max_sink_rate_m_s=5, labels=["a", "b", "c"])
    assert bad.problems == ("altitude: b to c sinks at 8.80 m/s, more than the sink limit 5 m/s",)
    step = check_altitude_profile([0, 0], [10, 20], speed_m_s=22, max_climb_rate_m_s=5, max_sink_rate_m_s=5)
    assert "over no distance" in step.problems[0]


def test_go_around_turns_back_to_the_fix_and_a_zone_beside_it_is_refused() -> None:
    faf = Pose2(1000.0, 0.0, math.pi)
    paths = landing_paths(faf=faf, touchdown_xy_m=(0.0, 0.0), climb_length_m=300.0, min_turn_radius_m=150.0)
    assert paths.approach.length_m == pytest.approx(1000.0)
    for _, traj in paths.go_around:  # ends pointing at the FAF, on it
        end = traj.end
        assert math.hypot(end.x_m - 1000.0, end.y_m) < 1e-6
    clear = verify_landing(paths, runway_yaw_rad=math.pi, zones=[], polygons=[], margin_m=50, min_turn_radius_m=150)
    assert clear.ok and clear.approach_heading_error_deg < 1e-9
    # 350 m north of the climb's end: clear of the straight parts, inside the left or right turn back
    zone = CircleZone(name="farm", x_m=-300.0, y_m=320.0, radius_m=40.0)
    v = verify_landing(paths, runway_yaw_rad=math.pi, zones=[zone], polygons=[], margin_m=50, min_turn_radius_m=150)
    assert not v.ok and v.approach_min_clearance_m > 50 and v.go_around_min_clearance_m < 50
    assert any(p.startswith("go-around (turning") and "'farm'" in p for p in v.problems)


# ---------------------------------------------------------------- plan and export per profile


@pytest.fixture(scope="module")
def importers() -> Iterator[Importers]:
    imp = Importers()
    try:
        yield imp
    finally:
        imp.close()


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    mission = load_mission(EXAMPLE)
    out: dict[str, Path] = {}
    for profile in ("ardupilot", "px4", "generic"):
        folder = tmp_path_factory.mktemp(f"land-{profile}")
        outcome = plan_and_export(mission, folder, autopilot=profile, figures=False)
        assert outcome.ok, outcome.result.failure_reason
        out[profile] = folder
    return out


@pytest.mark.parametrize("profile", ["ardupilot", "px4", "generic"])
def test_export_ends_with_the_landing_sequence(exported: dict[str, Path], importers: Importers, profile: str) -> None:
    folder = exported[profile]
    items = load_wpl(folder / "mission.waypoints")  # pymavlink's reader
    cmds = [it.command for it in items]
    assert MAV_CMD_NAV_LOITER_UNLIM not in cmds
    assert cmds[-4:] == [MAV_CMD_DO_LAND_START, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND]
    land = items[-1]
    assert _dist_m(47.3979, 8.5760, land.lat_deg, land.lon_deg) < 0.05 and land.z == 0.0
    assert land.param1 == pytest.approx(39.0)  # the abort altitude: the approach altitude, at least 30 m
    fix, settle = items[-3], items[-2]
    assert fix.z == settle.z == pytest.approx(39.35, abs=0.01)
    assert _dist_m(fix.lat_deg, fix.lon_deg, land.lat_deg, land.lon_deg) == pytest.approx(800.0, abs=0.5)
    assert _dist_m(settle.lat_deg, settle.lon_deg, land.lat_deg, land.lon_deg) == pytest.approx(500.0, abs=0.5)
    # route waypoints descend towards the approach at no more than 0.8 x the 5 m/s sink limit
    wps = [it for it in items if it.command == MAV_CMD_NAV_WAYPOINT][1:]  # row 0: home (AMSL)
    for a, b in itertools.pairwise(wps):
        d = _dist_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)
        if d > 1.0:
            assert (a.z - b.z) / d * 22.0 <= 5.0  # planned at 4 m/s along the path; a chord is shorter than its arc
    # MAVSDK's QGC importer reads the same sequence from mission.plan
    imported = importers.import_plan((folder / "mission.plan").read_text())
    got = [int(it.command) for it in imported.mission_items]
    assert got[-4:] == cmds[-4:]
    assert int(imported.mission_items[-1].x) == land.x and int(imported.mission_items[-1].y) == land.y


def test_trajectory_json_and_report_carry_the_landing(exported: dict[str, Path]) -> None:
    import json

    doc = json.loads((exported["ardupilot"] / "trajectory.json").read_text())
    ld = doc["landing"]
    assert ld["ok"] and ld["approach_min_clearance_m"] > 50 and ld["go_around_min_clearance_m"] > 50
    assert ld["max_sink_rate_m_s"] == pytest.approx(4.0, abs=1e-6)
    assert [p["at"] for p in ld["altitude_profile"]][-3:] == ["glide start", "touchdown", "go-around climb end"]
    geo = json.loads((exported["ardupilot"] / "trajectory.geojson").read_text())
    kinds = {f["properties"]["kind"]: f for f in geo["features"]}
    assert "final_loiter" not in kinds  # the mission lands: no closing loiter is drawn
    approach = kinds["approach"]["geometry"]["coordinates"]
    assert approach[-1] == pytest.approx([ld["touchdown"]["lon_deg"], ld["touchdown"]["lat_deg"]], abs=1e-6)
    assert kinds["approach"]["properties"]["length_m"] == pytest.approx(ld["approach_length_m"], abs=0.01)
    assert {"go_around_left", "go_around_right"} <= set(kinds)


def test_a_short_route_descends_in_a_spiral_at_the_fix(tmp_path: Path) -> None:
    # from a strip 460 m west of the touchdown at 250 m: 1.6 km of descent, 950 m of route
    data = _mission(altitude_m=250, start={"lat_deg": 47.3979, "lon_deg": 8.5700, "heading_deg": 90})
    outcome = plan_and_export(parse_mission(data, "x.yaml"), tmp_path, figures=False)
    assert outcome.ok, outcome.result.failure_reason
    items = load_wpl(tmp_path / "mission.waypoints")
    cmds = [it.command for it in items]
    assert cmds[-4:] == [MAV_CMD_DO_LAND_START, MAV_CMD_NAV_LOITER_TO_ALT, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND]
    loiter = items[-3]
    assert abs(loiter.param2) == 150.0 and loiter.param4 == 1.0 and loiter.z == pytest.approx(39.35, abs=0.01)
    assert outcome.export is not None and outcome.export.built.landing is not None
    assert outcome.export.built.landing.profile.spiral_turns > 0.1
    mission_row = dict(outcome.export.rows)["mission"]  # the summary says how it ends: no final loiter
    assert "landing: DO_LAND_START" in mission_row and "final loiter" not in mission_row


def test_a_go_around_into_a_zone_fails_verification() -> None:
    # 300 m east of the touchdown, 150 m north of the approach: clear of the approach, the climb and the turn
    # circles the load-time check looks at, but on the line back from the right-hand turn to the FAF
    data = _mission(no_fly_zones=[{"name": "hill", "lat_deg": 47.3979 + 150 / 111_195,
                                   "lon_deg": 8.5760 + 300 / 75_250, "radius_m": 40}])
    result = plan(parse_mission(data, "x.yaml"))
    assert result.status is PlanStatus.VERIFICATION_FAILED
    assert "the independent verifier rejected the landing: go-around" in result.failure_reason


def test_landing_score_measures_the_touchdown_along_and_across() -> None:
    """A synthetic westbound landing: ground contact 30 m past the point and 2 m right of the line, roll-out 20 m."""
    from types import SimpleNamespace

    import numpy as np

    from gcsplan.mavlink.items import MissionPackage, RawItem
    from gcsplan.sitl.landing import score_landing

    k = 1e7 / 111_195.0  # degE7 per metre (north); a local plane where 1e-5 deg of latitude is ~1.1 m

    def item(seq: int, command: int, north_m: float, east_m: float, z: float) -> RawItem:
        return RawItem(seq=seq, frame=3, command=command, x=round(north_m * k), y=round(east_m * k), z=z)

    pkg = MissionPackage(profile="ardupilot", items=(
        item(0, 16, 0.0, 0.0, 0.0), item(1, MAV_CMD_DO_LAND_START, 0.0, 0.0, 0.0), item(2, 16, 0.0, 500.0, 40.0),
        item(3, MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0)))
    east = np.linspace(500.0, -50.0, 551)  # 1 m per sample, westbound
    north = np.full_like(east, 2.0)  # right of a westbound landing is north
    alt = np.clip((east + 30.0) * 40.0 / 530.0, 0.0, None)
    t = np.arange(east.size, dtype=float) * 0.05
    speed = np.where(east > -30.0, 20.0, np.maximum(0.0, 20.0 * (east + 50.0) / 20.0))
    track = SimpleNamespace(seq=np.full(east.size, 3), alt_m=alt, ve_m_s=-speed, vn_m_s=np.zeros_like(east), t_s=t)
    xy = np.column_stack([east, north])
    zone = CircleZone(name="barn", x_m=200.0, y_m=-100.0, radius_m=20.0)
    got = score_landing(pkg, xy, track, to_local=lambda la, lo: (lo * 111_195.0, la * 111_195.0), zones=[zone],
                        polygons=[], margin_m=50.0)
    assert got.touched_down
    assert got.along_m == pytest.approx(30.0, abs=1.1) and got.across_m == pytest.approx(2.0, abs=0.01)
    assert abs(got.heading_error_deg) < 1e-6 and got.stop_along_m == pytest.approx(50.0, abs=0.01)
    assert got.approach_min_clearance_m == pytest.approx(math.hypot(0.0, 102.0) - 20.0, abs=1.0)
    assert got.approach_min_clearance_zone == "barn" and got.rows()[0][0] == "touchdown"
