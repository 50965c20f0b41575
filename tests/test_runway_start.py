"""``start.runway``: a mission that takes off from a runway (the roll, then the climb along its heading; issue 19,
docs/landing.md "A runway start"): the field, its defaults and one-line errors, the climb-out check of
``export.takeoff`` (circles and polygons), the take-off item per profile, and a flight in ArduPlane SITL (marked
``sitl``, instance 23) that rolls and climbs along the runway heading and keeps the margin."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gcsplan.app.pipeline import plan, plan_and_export
from gcsplan.errors import MissionFileError
from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF
from gcsplan.mission import parse_mission
from gcsplan.mission.runway import SITL_TAKEOFF_ROLL_M, default_takeoff_roll_m
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import Autopilot
from gcsplan.verify.climbout import verify_climbout
from gcsplan.zones import CircleZone, PolygonZone
from tests._sitl import NEEDS_SITL

LAT0, LON0 = 47.3977419, 8.5455938
#: a polygon south of the runway line, beside the roll and the climb: its north edge 77 m from the centre line
SHED = {"name": "shed", "vertices": [[47.3950, 8.5480], [47.3950, 8.5520], [47.39705, 8.5520], [47.39705, 8.5480]]}
BASE: dict[str, Any] = {
    "name": "runway-test",
    "start": {"lat_deg": LAT0, "lon_deg": LON0, "heading_deg": 90, "runway": {"length_m": 400}},
    "goal": {"lat_deg": 47.3990, "lon_deg": 8.5800, "heading_deg": 0},
    "altitude_m": 80,
    "aircraft": {"min_turn_radius_m": 150, "cruise_speed_m_s": 22, "max_climb_rate_m_s": 5},
    "safety_margin_m": 50,
    "no_fly_zones": [{"name": "wood", "lat_deg": 47.4010, "lon_deg": 8.5590, "radius_m": 180}, SHED],
    "export": {"home_altitude_amsl_m": 400},
}
SRC = "rw.yaml"


def _data(runway: dict[str, Any] | None = None, **changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    if runway is not None:
        data["start"]["runway"].update(runway)
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def _east_m(lon_deg: float, lat_deg: float = LAT0) -> float:
    return (lon_deg - LON0) * math.pi / 180.0 * 6_371_000.0 * math.cos(math.radians(lat_deg))


# ---------------------------------------------------------------- the field, its defaults and errors

def test_defaults_resolved_and_export_climb_angle() -> None:
    m = parse_mission(_data(), SRC)
    rw = m.runway
    assert rw is not None
    assert rw.takeoff_roll_m == SITL_TAKEOFF_ROLL_M == default_takeoff_roll_m(22.0)
    assert rw.pitch_deg == 15.0 and rw.length_m == 400.0 and rw.climb_alt_m == 80.0
    assert rw.climb_angle_deg == pytest.approx(math.degrees(math.asin(5.0 / 22.0)))  # the climb limit, 13.14 deg
    assert rw.climbout_length_m == pytest.approx(35.0 + 80.0 / math.tan(math.asin(5.0 / 22.0)), abs=1e-9)
    # the export's one climb-out ends where the roll and the climb end
    assert m.export.takeoff is True and m.export.takeoff_pitch_deg == 15.0
    assert 80.0 / math.tan(math.radians(m.export.takeoff_climb_angle_deg)) == pytest.approx(rw.climbout_length_m)
    # a faster aircraft rolls further ((V / 22)^2), a given roll and angle are kept
    assert default_takeoff_roll_m(44.0) == pytest.approx(4 * SITL_TAKEOFF_ROLL_M)
    given = parse_mission(_data({"takeoff_roll_m": 120, "climb_angle_deg": 8, "pitch_deg": 12}), SRC).runway
    assert given is not None and (given.takeoff_roll_m, given.climb_angle_deg, given.pitch_deg) == (120.0, 8.0, 12.0)
    assert parse_mission(_data({}), SRC).runway is not None  # an empty block: every default
    assert parse_mission(_data(start={"lat_deg": LAT0, "lon_deg": LON0, "heading_deg": 90}), SRC).runway is None


@pytest.mark.parametrize(("data", "message"), [
    (_data({"takeoff_roll_m": 500}), "rw.yaml: start.runway.takeoff_roll_m is longer than the runway "
                                     "(start.runway.length_m 400 m), got 500; expected at most 400 m"),
    (_data({"length_m": 20}), "rw.yaml: start.runway.takeoff_roll_m is longer than the runway (start.runway.length_m "
                              "20 m), got 35 (the default); expected at most 20 m"),
    (_data({"climb_angle_deg": 20}), "rw.yaml: start.runway.climb_angle_deg needs a climb of 7.52 m/s at the cruise "
                                     "speed 22 m/s, more than aircraft.max_climb_rate_m_s (5 m/s), got 20; expected "
                                     "at most 13.14 deg"),
    (_data({"climb_angle_deg": 12, "pitch_deg": 10}), "rw.yaml: start.runway.climb_angle_deg is steeper than the "
                                                      "take-off pitch (start.runway.pitch_deg 10 deg), got 12; "
                                                      "expected at most 10 deg"),
    (_data({"takeoff_roll_m": -1}), "rw.yaml: start.runway.takeoff_roll_m must be >= 0, got -1"),
    (_data({"length": 400}), "rw.yaml: start.runway.length is not a known key (expected one of: climb_angle_deg, "
                             "length_m, pitch_deg, takeoff_roll_m)"),
    (_data(export={"takeoff_climb_angle_deg": 10}),
     "rw.yaml: export.takeoff_climb_angle_deg and start.runway are both given, got 10; expected "
     "start.runway.climb_angle_deg (a runway start's climb-out is the roll and the climb)"),
    (_data(export={"takeoff": False}), "rw.yaml: export.takeoff is false with a start.runway, got false; expected "
                                       "true or no export.takeoff (a runway start takes off with NAV_TAKEOFF)"),
    (_data(heading_reference="grid"), "rw.yaml: start.runway needs heading_reference: true (the runway heading is a "
                                      "true heading), got heading_reference 'grid'"),
])
def test_field_errors(data: dict[str, Any], message: str) -> None:
    with pytest.raises(MissionFileError) as exc:
        parse_mission(data, SRC)
    assert str(exc.value) == message


def _zone(name: str, lat_deg: float, lon_deg: float, radius_m: float) -> dict[str, Any]:
    return {"name": name, "lat_deg": lat_deg, "lon_deg": lon_deg, "radius_m": radius_m}


@pytest.mark.parametrize(("zone", "message"), [
    # a circle over the runway's start point
    (_zone("tower", LAT0, LON0 - 0.0002, 60.0),
     "rw.yaml: start.runway: the runway's start point is inside zone 'tower', expected a clearance > "
     "safety_margin_m (50 m); move the runway or change start.heading_deg / start.runway.climb_angle_deg"),
    # a circle beside the runway, 30 m from its line (the start point itself is clear)
    (_zone("mast", LAT0 - 0.0009, 8.5500, 70.0), "rw.yaml: start.runway: the runway (400 m along start.heading_deg) "
                                                 "is 30.1 m from zone 'mast'"),
    # a polygon across the climb-out (the runway's length not stated)
    ({"name": "barn", "vertices": [[47.3970, 8.5490], [47.3970, 8.5495], [47.3985, 8.5495], [47.3985, 8.5490]]},
     "rw.yaml: start.runway: the climb-out (343 m at 13.1 deg to 80 m) is inside zone 'barn'"),
])
def test_runway_zone_errors(zone: dict[str, Any], message: str) -> None:
    data = _data()
    data["no_fly_zones"] = [zone]
    if zone["name"] == "barn":
        data["start"]["runway"].pop("length_m")
    with pytest.raises(MissionFileError) as exc:
        parse_mission(data, SRC)
    assert str(exc.value).startswith(message)


def test_roll_crossing_a_polygon_without_a_stated_length() -> None:
    data = _data({"takeoff_roll_m": 200})
    data["no_fly_zones"] = [{"name": "pen", "vertices": [[47.3974, 8.5470], [47.3974, 8.5475], [47.3981, 8.5475],
                                                         [47.3981, 8.5470]]}]
    data["start"]["runway"].pop("length_m", None)
    with pytest.raises(MissionFileError, match=r"start.runway: the take-off roll \(200 m\) is inside zone 'pen'"):
        parse_mission(data, SRC)


# ---------------------------------------------------------------- export.takeoff: the climb-out check in the plan

TAKEOFF_ONLY: dict[str, Any] = {
    **{k: v for k, v in BASE.items() if k != "start"},
    "start": {"lat_deg": LAT0, "lon_deg": LON0, "heading_deg": 90},
    "export": {"takeoff": True, "home_altitude_amsl_m": 400},
}


def test_export_takeoff_climbout_sees_polygons() -> None:
    """export.takeoff's climb-out (altitude / tan(15 deg) = 299 m) crossing a polygon is an error, not ignored."""
    data = copy.deepcopy(TAKEOFF_ONLY)
    data["no_fly_zones"] = [{"name": "barn", "vertices": [[47.3970, 8.5480], [47.3970, 8.5485], [47.3985, 8.5485],
                                                          [47.3985, 8.5480]]}]
    with pytest.raises(MissionFileError) as exc:
        plan(parse_mission(data, SRC))
    assert str(exc.value) == (
        "rw.yaml: export.takeoff: the climb-out (299 m) is inside zone 'barn' (straight along the start heading), "
        "expected a clearance > safety_margin_m (50.00 m); move the start or change start.heading_deg / "
        "export.takeoff_climb_angle_deg")
    # a circle the climb-out passes 30 m from (its start point is clear of it): reported too
    data["no_fly_zones"] = [_zone("mast", LAT0 - 0.0009, 8.5480, 70.0)]
    with pytest.raises(MissionFileError, match=r"export.takeoff: the climb-out \(299 m\) is 30\.1 m from zone 'mast'"):
        plan(parse_mission(data, SRC))
    # clear of both: planned from the climb-out end, 299 m east
    data["no_fly_zones"] = [SHED]
    res = plan(parse_mission(data, SRC))
    assert res.solved and res.problem.start.x_m == pytest.approx(80.0 / math.tan(math.radians(15.0)))


def test_verify_climbout_names_the_piece_and_zone() -> None:
    start = Pose2(0.0, 0.0, 0.0)  # east
    poly = PolygonZone(name="pen", vertices_m=((10.0, 30.0), (20.0, 30.0), (20.0, 60.0), (10.0, 60.0)))
    circle = CircleZone(name="mast", x_m=300.0, y_m=-100.0, radius_m=40.0)
    ok = verify_climbout(start, roll_m=35.0, climb_m=300.0, zones=[circle], polygons=[poly], margin_m=20.0,
                         min_turn_radius_m=150.0)
    assert ok.ok and ok.roll_min_clearance_m == pytest.approx(30.0) and ok.min_clearance_zone == "pen"
    assert ok.climb_min_clearance_m == pytest.approx(math.hypot(15.0, 30.0))  # the corner (20, 30) behind it
    assert (ok.end.x_m, ok.end.y_m) == pytest.approx((335.0, 0.0))
    bad = verify_climbout(start, roll_m=35.0, climb_m=300.0, zones=[circle], polygons=[poly], margin_m=60.0,
                          min_turn_radius_m=150.0)
    assert not bad.ok and bad.problems == ("the take-off roll (35 m) is 30.0 m from zone 'pen'",
                                           "the climb-out (300 m) is 33.5 m from zone 'pen'")


# ---------------------------------------------------------------- the take-off item per profile

@pytest.mark.parametrize(("profile", "p4"), [(Autopilot.ARDUPILOT, 0.0), (Autopilot.PX4, math.nan),
                                             (Autopilot.GENERIC, 90.0)])
def test_takeoff_item_at_the_climbout_end(tmp_path: Path, profile: Autopilot, p4: float) -> None:
    m = parse_mission(_data(), SRC)
    assert m.runway is not None
    out = plan_and_export(m, tmp_path, autopilot=profile, figures=False)
    assert out.result.solved and out.export is not None
    items = out.export.built.package.items
    take = next(it for it in items if it.command == MAV_CMD_NAV_TAKEOFF)
    assert take.param1 == 15.0 and take.z == 80.0
    assert (math.isnan(take.param4) and math.isnan(p4)) or take.param4 == p4
    lat, lon = take.x / 1e7, take.y / 1e7
    # on the runway line, where the roll and the climb end (378 m along the heading)
    assert abs(_east_m(lon, lat) - m.runway.climbout_length_m) < 0.2 and abs(lat - LAT0) * 111_195.0 < 0.2
    # the plan starts there, on the runway heading
    s = out.result.problem.start
    assert math.hypot(s.x_m, s.y_m) == pytest.approx(m.runway.climbout_length_m, abs=1e-6)
    assert out.result.verification is not None and out.result.verification.min_clearance_m > 50.0


# ---------------------------------------------------------------- flown in ArduPlane SITL

#: the flown take-off may leave the runway's centre line by this much (m) and its ground course the heading by
#: this much (deg) while rolling and climbing (measured: 0.1 m, 0.1 deg)
CROSS_TOL_M = 3.0
HEADING_TOL_DEG = 2.0


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(600)
def test_runway_start_flown(tmp_path: Path) -> None:
    from gcsplan.app.fly import FlyOptions, fly_source
    from gcsplan.waypoints.legs import point_clearances_m

    src = tmp_path / "runway-fly.yaml"
    src.write_text(yaml.safe_dump(_data()), encoding="utf-8")
    m = parse_mission(_data(), SRC)
    assert m.runway is not None
    outcome = fly_source(src, outdir=tmp_path / "out", options=FlyOptions(speedup=20.0, instance=23, progress=False))
    t = outcome.run.track
    e, n = (np.asarray(v, dtype=float) for v in outcome.scene.frame.to_local(lat_deg=t.lat_deg, lon_deg=t.lon_deg))
    h0 = np.asarray(outcome.scene.frame.to_local(lat_deg=LAT0, lon_deg=LON0), dtype=float)
    sx, sy = outcome.scene.start_xy_m  # where the planned path starts: the climb-out end, on the runway line
    yaw = math.atan2(sy - h0[1], sx - h0[0])
    assert math.hypot(sx - h0[0], sy - h0[1]) == pytest.approx(m.runway.climbout_length_m, abs=0.5)
    along = (e - h0[0]) * math.cos(yaw) + (n - h0[1]) * math.sin(yaw)
    cross = -(e - h0[0]) * math.sin(yaw) + (n - h0[1]) * math.cos(yaw)
    end = m.runway.climbout_length_m
    moving = np.hypot(t.ve_m_s, t.vn_m_s) > 5.0
    first = int(np.argmax(moving))
    past = int(np.argmax(along > end))
    assert past > first > 0
    take = slice(first, past)
    # the roll and the climb follow the runway: on its centre line and heading
    assert float(np.abs(cross[take]).max()) < CROSS_TOL_M
    course_err = np.degrees(np.abs(np.remainder(np.arctan2(t.vn_m_s[take], t.ve_m_s[take]) - yaw + math.pi,
                                                2.0 * math.pi) - math.pi))
    assert float(course_err.max()) < HEADING_TOL_DEG
    # it lifts off within the stated roll (+ 10 m) and reaches the climb-out altitude by the climb-out end
    lift = int(np.argmax(t.alt_m > 0.3))
    assert along[lift] < m.runway.takeoff_roll_m + 10.0
    assert float(t.alt_m[past]) > 0.9 * m.altitude_m
    # the take-off keeps the margin to the polygon beside it (and every zone), and so does the whole flight
    clr = point_clearances_m(e[take], n[take], outcome.scene.zones, outcome.scene.polygons)
    assert float(clr.min()) > m.safety_margin_m
    assert outcome.score.flown.kept_margin
    print(f"runway start flown: lift-off {along[lift]:.1f} m along, max cross {np.abs(cross[take]).max():.2f} m, "
          f"max course error {course_err.max():.2f} deg, alt {t.alt_m[past]:.1f} m at "
          f"{end:.0f} m, take-off min clearance {clr.min():.1f} m, flight min clearance "
          f"{outcome.score.flown.min_clearance_m:.1f} m")
