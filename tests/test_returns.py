"""Failsafe returns (issue 19, part 3): ArduPlane's RTL modelled, rally points placed, exported and read back.

No SITL here (tests/test_returns_sitl.py flies the returns): the RTL target rules of AP_Rally, the return
flown by the calibrated model (turn, line, loiter), the placement on a scene whose returns to home cross a
zone, the ``export.rally`` option, the ``.plan`` ``rallyPoints`` written and read back, ``--failsafe-at``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gcsplan.app.failsafe_args import failsafe_fractions
from gcsplan.app.pipeline import plan_and_export
from gcsplan.asflown.rally import plan_returns
from gcsplan.asflown.returns import (
    MissionState,
    ReturnParams,
    mission_states,
    return_clearance,
    rtl_target,
    simulate_return,
)
from gcsplan.errors import MissionFileError
from gcsplan.export.qgc_plan import read_plan
from gcsplan.flight.model import default_tracking_model
from gcsplan.mission import load_mission
from gcsplan.mission.export_options import parse_export_options
from gcsplan.zones import CircleZone
from tests.helpers import with_rally

SHORT = Path(__file__).parent / "fixtures" / "sitl_short.yaml"
MODEL = default_tracking_model("ardupilot", min_turn_radius_m=150.0, cruise_speed_m_s=22.0)


def test_rtl_target_follows_ap_rally() -> None:
    home = (0.0, 0.0)
    rally = [(3000.0, 0.0), (9000.0, 0.0)]
    p = ReturnParams()
    assert rtl_target(100.0, 0.0, home, [], p) == -1  # no rally point: home
    assert rtl_target(100.0, 0.0, home, rally, p) == 0  # nearest rally point, even with home nearer (INCL_HOME 0)
    assert rtl_target(8000.0, 0.0, home, rally, p) == 1
    assert rtl_target(-6000.0, 0.0, home, rally, p) == -1  # all beyond RALLY_LIMIT_KM 5: home
    assert rtl_target(-6000.0, 0.0, home, rally, ReturnParams(rally_limit_km=0.0)) == 0  # 0: always the nearest
    assert rtl_target(100.0, 0.0, home, rally, ReturnParams(rally_incl_home=True)) == -1  # home nearer


def test_return_turns_round_then_circles_the_target_clockwise() -> None:
    state = MissionState(along_m=0.0, x_m=0.0, y_m=0.0, yaw_rad=0.0, roll_deg=0.0)  # heading east
    target = (-2000.0, 0.0)  # behind
    track = simulate_return(state, target, MODEL, ReturnParams())
    # the turn round takes it east of the start and to one side before it flies west
    assert track[:, 0].max() > 50.0 and np.abs(track[:, 1]).max() > 100.0
    tail = track[-int(10.0 / MODEL.step_s):]
    r = np.hypot(tail[:, 0] - target[0], tail[:, 1] - target[1])
    # WP_LOITER_RAD 80 x EAS2TAS^2, flown a little wide near the roll limit
    assert 80.0 * MODEL.eas2tas_sq - 2.0 < float(np.median(r)) < 110.0
    ang = np.unwrap(np.arctan2(tail[:, 1] - target[1], tail[:, 0] - target[0]))
    assert ang[-1] < ang[0]  # clockwise (loiter.direction 1)
    z = CircleZone(name="z", x_m=-1000.0, y_m=0.0, radius_m=100.0)
    c, name, _at = return_clearance(track, [z], [])
    assert name == "z" and c < 0.0  # the straight line home crosses it


def _straight_scene() -> tuple[np.ndarray, tuple[CircleZone, ...]]:
    """A mission flown east from (0, 0) with a zone south of it between the route's end and home."""
    x = np.arange(0.0, 4000.0, MODEL.speed_m_s * MODEL.step_s)
    track = np.column_stack([x, np.zeros_like(x)])
    zones = (CircleZone(name="block", x_m=2000.0, y_m=-900.0, radius_m=300.0),
             CircleZone(name="wall", x_m=1500.0, y_m=500.0, radius_m=150.0))
    return track, zones


def test_placement_makes_the_returns_keep_the_margin_and_is_deterministic() -> None:
    track, zones = _straight_scene()
    home = (1800.0, -1800.0)  # behind the block: the stock returns cross it
    a = plan_returns(track, model=MODEL, zones=zones, polygons=(), margin_m=50.0, home_xy_m=home)
    assert a.stock_clear < len(a.stock)  # some stock returns fly into the margin
    assert 1 <= len(a.rally_xy_m) <= 10
    assert a.planned_clear == len(a.planned) and not a.stretches
    for x, y in a.rally_xy_m:  # each clear of the zones by margin + loiter radius flown
        assert min(math.hypot(x - z.x_m, y - z.y_m) - z.radius_m for z in zones) >= 50.0 + 80.0 * MODEL.eas2tas_sq
    b = plan_returns(track, model=MODEL, zones=zones, polygons=(), margin_m=50.0, home_xy_m=home)
    assert b.rally_xy_m == a.rally_xy_m
    assert a.needed_params["RALLY_TOTAL"] == len(a.rally_xy_m) and a.needed_params["farthest_rally_km"] <= 5.0
    off = plan_returns(track, model=MODEL, zones=zones, polygons=(), margin_m=50.0, home_xy_m=home, place=False)
    assert not off.rally_xy_m and off.stretches  # export.rally off: the unsafe stretches are named
    assert all(s.from_m <= s.to_m and s.zone in ("block", "wall") for s in off.stretches)


def test_a_stretch_no_rally_point_can_save_is_named() -> None:
    """A mission that runs along a wall of zones: RTL from there must cross ... the plan says where and why."""
    x = np.arange(0.0, 3000.0, MODEL.speed_m_s * MODEL.step_s)
    track = np.column_stack([x, np.zeros_like(x)])
    # a corridor 2 x 140 m wide between two long rows of zones: no rally point fits in it with an 84 m loiter,
    # and every one outside it needs a crossing of a row
    zones = tuple(CircleZone(name=f"n{k}", x_m=k * 250.0 - 500.0, y_m=side * 290.0, radius_m=150.0)
                  for k in range(19) for side in (1, -1))
    plan = plan_returns(track, model=MODEL, zones=zones, polygons=(), margin_m=50.0, home_xy_m=(-1500.0, 0.0),
                        max_points=3)
    assert plan.stretches
    assert all(s.why for s in plan.stretches) and plan.planned_clear < len(plan.planned)


def test_mission_states_follow_the_track() -> None:
    t = np.linspace(0.0, math.pi, 2000)
    track = np.column_stack([500.0 * np.cos(t), 500.0 * np.sin(t)])  # a left turn of radius 500 m
    st = mission_states(track, MODEL, spacing_m=100.0)
    assert len(st) == 16 and st[0].along_m == 0.0
    mid = st[8]
    assert abs(math.hypot(mid.x_m, mid.y_m) - 500.0) < 1.0
    expected = -math.degrees(math.atan(MODEL.speed_m_s ** 2 / 500.0 / (MODEL.k_turn * MODEL.gravity_m_s2)))
    assert abs(mid.roll_deg - expected) < 1.0  # a left turn: negative bank


def test_export_rally_option() -> None:
    assert parse_export_options({}, "m.yaml").rally == "off"  # the returns cost seconds a plan: asked for
    assert parse_export_options({"rally": "auto"}, "m.yaml").rally == "auto"
    assert parse_export_options({"rally": "check"}, "m.yaml").rally == "check"
    with pytest.raises(MissionFileError, match=r"m.yaml: export.rally must be one of off, check, auto, got 'on'"):
        parse_export_options({"rally": "on"}, "m.yaml")


def test_failsafe_fractions() -> None:
    assert failsafe_fractions("0.25,0.5,0.75") == (0.25, 0.5, 0.75)
    with pytest.raises(argparse.ArgumentTypeError, match=r"1.2 is not in \(0, 1\)"):
        failsafe_fractions("0.5,1.2")
    with pytest.raises(argparse.ArgumentTypeError, match="'x' is not a number"):
        failsafe_fractions("x")


def test_plan_writes_rally_points_and_reads_them_back(tmp_path: Path) -> None:
    outcome = plan_and_export(load_mission(with_rally(SHORT, tmp_path / "in")), tmp_path, figures=False)
    assert outcome.export is not None and outcome.export.returns is not None
    ret = outcome.export.returns
    assert ret.stock_clear < len(ret.stock) and ret.rally_xy_m and ret.planned_clear == len(ret.planned)
    doc = json.loads((tmp_path / "mission.plan").read_text())
    points = doc["rallyPoints"]["points"]
    assert doc["rallyPoints"]["version"] == 2 and len(points) == len(ret.rally_xy_m)
    assert all(p[2] == 100.0 for p in points)  # the mission's altitude above home
    pkg = read_plan(tmp_path / "mission.plan")
    assert [(it.x, it.y, it.command, it.mission_type) for it in pkg.rally] == \
        [(it.x, it.y, 5100, 2) for it in outcome.export.package.rally]
    assert not any("rally" in w for w in pkg.warnings)
    rows = dict(outcome.export.rows)
    assert "rally points" in rows and "RALLY_TOTAL" in rows["RTL params"]


def test_rally_check_and_off_keep_the_plan_without_rally_points(tmp_path: Path) -> None:
    from dataclasses import replace

    m = load_mission(SHORT)
    m = replace(m, export=replace(m.export, rally="check"))
    outcome = plan_and_export(m, tmp_path, figures=False)
    assert outcome.export is not None and outcome.export.returns is not None
    assert json.loads((tmp_path / "mission.plan").read_text())["rallyPoints"]["points"] == []
    assert outcome.export.returns.stretches  # reported
    default = plan_and_export(load_mission(SHORT), tmp_path / "off", figures=False)  # off: not even modelled
    assert default.export is not None and default.export.returns is None
    assert json.loads((tmp_path / "off" / "mission.plan").read_text())["rallyPoints"]["points"] == []


def test_rally_points_round_trip_through_the_test_vehicle(tmp_path: Path) -> None:
    """mavsdk's upload_rally_points / download_rallypoints against the mission-protocol test vehicle."""
    from dataclasses import replace

    from gcsplan.export.rally import rally_items
    from gcsplan.upload.session import upload_package_sync
    from tests._sim import make_package, vehicle_process

    pkg = make_package("ardupilot", 6, n_fence=1)
    pkg = replace(pkg, rally=rally_items([(47.40, 8.55), (47.41, 8.56)], 120.0))
    with vehicle_process("ardupilot", tmp_path) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
    assert report.readback_ok and report.rally_readback is not None
    assert report.rally_readback.ok and report.rally_readback.n_received == 2
    assert any(line.startswith("read-back rally") for line in report.summary_lines())


def test_cli_refuses_a_fraction_outside_the_mission() -> None:
    from gcsplan.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["fly", "m.yaml", "--failsafe-at", "0.5,1.5"])
    assert exc.value.code == 2




def test_a_stretch_returning_to_the_mission_landing_is_named_so() -> None:
    """PX4's Return to the mission landing (target -2) is not called "home" in the stretch's reason."""
    from gcsplan.asflown.rally import _stretches
    from gcsplan.asflown.returns import MissionState, ReturnSample

    def sample(along: float, target: int, clr: float) -> ReturnSample:
        st = MissionState(along_m=along, x_m=along, y_m=0.0, yaw_rad=0.0, roll_deg=0.0)
        return ReturnSample(state=st, target=target, min_clearance_m=clr, zone="z", at_xy_m=(along, 0.0))

    samples = [sample(0.0, -2, 80.0), sample(25.0, -2, 10.0), sample(50.0, -2, 20.0), sample(75.0, -1, 90.0)]
    (stretch,) = _stretches(samples, (), (0.0, 0.0), (), (), 50.0, 25.0, [True] * 4)
    assert (stretch.from_m, stretch.to_m, stretch.min_clearance_m) == (25.0, 50.0, 10.0)
    assert "mission landing" in stretch.why and "home" not in stretch.why
