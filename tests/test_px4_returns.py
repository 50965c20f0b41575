"""PX4's failsafe return (issue 19, parts 3-5): the destination rule, the modelled track, the rally points of a PX4
export, and one Return flown in PX4 SITL with them (marked ``px4``; PX4 instance 3).

The SITL test plans ``tests/fixtures/px4_short.yaml`` with ``export.rally: auto`` (the stock return to home crosses
north-wood), flies it in PX4 SITL, commands Return at 60 % of the mission and asserts that the vehicle went to a
rally point gcsplan placed, kept the margin and flew within :data:`MODEL_TOLERANCE_M` of the model started from its
own state (measured: 2.4-4.5 m, docs/returns.md).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcsplan.asflown.px4_returns import (
    MISSION_LAND,
    Px4ReturnParams,
    px4_return_params,
    px4_rtl_target,
    simulate_px4_return,
)
from gcsplan.asflown.returns import MissionState
from gcsplan.flight.model import TrackingModel, default_tracking_model
from tests._px4 import NEEDS_PX4

SHORT = Path(__file__).parent / "fixtures" / "px4_short.yaml"
#: the flown Return may lie this far from the model started from the SITL's state (max over the return, m)
MODEL_TOLERANCE_M = 15.0
HOME = (0.0, 0.0)


def _model() -> TrackingModel:
    return default_tracking_model("px4", min_turn_radius_m=100.0, cruise_speed_m_s=14.0)


def test_fixed_wing_default_goes_to_the_nearest_rally_point_even_when_home_is_nearer() -> None:
    p = px4_return_params()  # RTL_TYPE 1, the SIH airplane's
    assert p.rtl_type == 1 and not p.rally_incl_home and p.rally_limit_km == 0.0
    assert px4_rtl_target(100.0, 0.0, HOME, (), p) == -1  # no rally point: home
    assert px4_rtl_target(100.0, 0.0, HOME, [(2000.0, 0.0), (900.0, 0.0)], p) == 1
    # a rally point within 10 m of home is home's, not a safe point
    assert px4_rtl_target(100.0, 0.0, HOME, [(5.0, 0.0), (900.0, 0.0)], p) == 1
    # the mission landing comes first: a rally point must be nearer by more than 2 m
    assert px4_rtl_target(0.0, 0.0, HOME, [(501.0, 0.0)], p, land_xy_m=(0.0, 502.0)) == MISSION_LAND
    assert px4_rtl_target(0.0, 0.0, HOME, [(499.0, 0.0)], p, land_xy_m=(0.0, 502.0)) == 0


def test_rtl_type_0_lets_home_compete_and_needs_2_m_to_switch() -> None:
    p = px4_return_params({"RTL_TYPE": 0})
    assert p.rally_incl_home
    assert px4_rtl_target(100.0, 0.0, HOME, [(300.0, 0.0)], p) == -1
    assert px4_rtl_target(250.0, 0.0, HOME, [(300.0, 0.0)], p) == 0
    # 1 m nearer than the first point is not enough: the first stays
    assert px4_rtl_target(0.0, 0.0, (5000.0, 0.0), [(0.0, 400.0), (399.0, 0.0)], p) == 0
    assert px4_rtl_target(0.0, 0.0, (5000.0, 0.0), [(0.0, 400.0), (397.0, 0.0)], p) == 1
    # a mission landing is no destination for RTL_TYPE 0
    assert px4_rtl_target(0.0, 0.0, (5000.0, 0.0), [], p, land_xy_m=(10.0, 0.0)) == -1
    # RTL_TYPE 5: rally points only, one at home too
    assert px4_rtl_target(100.0, 0.0, HOME, [(5.0, 0.0)], px4_return_params({"RTL_TYPE": 5})) == 0


def test_a_return_that_flies_the_mission_back_is_refused_with_the_value() -> None:
    with pytest.raises(ValueError, match="RTL_TYPE 2"):
        px4_return_params({"RTL_TYPE": 2})


def test_a_rally_point_at_the_mission_altitude_costs_a_climb_circling_the_failsafe_point() -> None:
    model = _model()
    at_mission = px4_return_params(mission_altitude_m=100.0, rally_altitude_m=100.0)
    ground = px4_return_params(mission_altitude_m=100.0, rally_altitude_m=0.0)
    assert at_mission.climb_s(100.0) == pytest.approx((200.0 - 10.0 - 97.5) / 2.6)
    assert ground.climb_s(0.0) == 0.0
    st = MissionState(along_m=0.0, x_m=0.0, y_m=0.0, yaw_rad=0.0, roll_deg=0.0)
    target = (600.0, 600.0)
    climbing = simulate_px4_return(st, target, model, at_mission, destination_alt_m=100.0)
    direct = simulate_px4_return(st, target, model, ground, destination_alt_m=0.0)
    n = int(at_mission.climb_s(100.0) / model.step_s)
    ring = np.hypot(climbing[n // 2:n, 0], climbing[n // 2:n, 1])
    assert ring.mean() == pytest.approx(80.0, abs=4.0)  # the climb loiter about where Return began
    assert climbing.shape[0] > direct.shape[0] + n // 2
    for track in (climbing, direct):  # both end on the destination's loiter, RTL_LOITER_RAD
        tail = track[-int(2.0 * math.pi * 80.0 / model.speed_m_s / model.step_s) // 2:]
        r = np.hypot(tail[:, 0] - target[0], tail[:, 1] - target[1])
        assert r.mean() == pytest.approx(80.0, abs=4.0)
    # clockwise (RTL_LOITER_RAD > 0): the angle about the target decreases
    tail = direct[-200:]
    ang = np.unwrap(np.arctan2(tail[:, 1] - target[1], tail[:, 0] - target[0]))
    assert ang[-1] < ang[0]


def _rally_mission(tmp_path: Path) -> Path:
    doc = yaml.safe_load(SHORT.read_text(encoding="utf-8"))
    doc["export"] = {**doc.get("export", {}), "rally": "auto"}
    path = tmp_path / "px4_rally.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_a_px4_export_places_ground_rally_points_and_states_px4_parameters(tmp_path: Path) -> None:
    from gcsplan.app.pipeline import plan_and_export
    from gcsplan.mission import load_mission
    from gcsplan.settings import Autopilot

    mission = load_mission(_rally_mission(tmp_path))
    outcome = plan_and_export(mission, tmp_path / "out", autopilot=Autopilot.PX4, figures=False)
    assert outcome.export is not None
    pkg = outcome.export.built.package
    assert pkg.rally and all(it.z == 0.0 and it.command == 5100 for it in pkg.rally)
    plan = outcome.export.returns
    assert plan is not None and isinstance(plan.params, Px4ReturnParams)
    assert plan.stock_clear < len(plan.stock)  # the return to home crosses north-wood
    assert plan.planned_clear == len(plan.planned)
    need = plan.needed_params
    assert need["RTL_TYPE"] == 1.0 and need["RTL_LOITER_RAD"] == 80.0 and need["NAV_DLL_ACT"] == 2.0
    off = replace(mission, export=replace(mission.export, rally="off"))
    quiet = plan_and_export(off, tmp_path / "off", autopilot=Autopilot.PX4, figures=False)
    assert quiet.export is not None and not quiet.export.built.package.rally and quiet.export.returns is None


@pytest.mark.px4
@NEEDS_PX4
@pytest.mark.timeout(900)
def test_a_px4_return_with_rally_points_keeps_the_margin_and_the_model(tmp_path: Path) -> None:
    from gcsplan.app.failsafe import px4_scene_failsafes
    from gcsplan.app.fly import _scene_from_yaml
    from gcsplan.settings import Autopilot
    from tests._px4 import px4_binary

    scene, _ = _scene_from_yaml(_rally_mission(tmp_path), tmp_path / "out", lambda _t: None, None, Autopilot.PX4)
    assert scene.package.rally
    binary = px4_binary()
    assert binary is not None
    (ret,) = px4_scene_failsafes(scene, [0.6], binary=binary, instance=3, speedup=10.0, kinds=["rtl"])
    assert ret.rally_stored == len(scene.package.rally)
    assert ret.target.startswith("rally"), ret.target
    assert ret.rtl_delay_s < 2.0
    assert ret.kept_margin and ret.flown_min_clearance_m >= scene.margin_m
    assert ret.model_max_deviation_m < MODEL_TOLERANCE_M
    assert ret.model_min_clearance_m >= scene.margin_m


def test_a_return_to_the_mission_landing_flies_to_its_start_then_its_legs() -> None:
    model = _model()
    p = px4_return_params()
    st = MissionState(along_m=0.0, x_m=0.0, y_m=0.0, yaw_rad=0.0, roll_deg=0.0)
    path = ((1500.0, 300.0), (1300.0, 300.0), (900.0, 300.0))  # land start (FAF), glide start, NAV_LAND
    assert px4_rtl_target(0.0, 0.0, (-50.0, 0.0), [], p, land_xy_m=path[-1]) == MISSION_LAND  # RTL_TYPE 1
    track = simulate_px4_return(st, path[-1], model, p, landing_path_xy_m=path)
    d_start = np.hypot(track[:, 0] - path[0][0], track[:, 1] - path[0][1])
    k = int(np.argmin(d_start))
    assert d_start[k] < 40.0  # it reached the landing's start (PX4 switches ~31 m early)
    assert np.hypot(track[-1, 0] - path[-1][0], track[-1, 1] - path[-1][1]) < 40.0  # and flew the legs to NAV_LAND
    on_leg = track[k + int(5.0 / model.step_s):]
    assert np.abs(on_leg[:, 1] - 300.0).max() < 25.0  # along the approach line, not a loiter
