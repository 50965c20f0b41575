"""As-flown verification: exact leg clearance, the closed-loop simulation, scale invariance,
refusal of unsafe missions, and the numbers for the paper mission and a small UAV."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from gcsplan.app.pipeline import plan
from gcsplan.asflown.build import AsFlownInfeasibleError, build_mission
from gcsplan.asflown.check import (
    check_flight,
    check_legs,
    circle_clearance_m,
    distance_to_path,
    distance_to_path_reference,
)
from gcsplan.asflown.construct import LOITER_OUTSIDE_PER_RADIUS
from gcsplan.errors import VerificationError
from gcsplan.flight.model import K_TURN, FlownLoiter, FlownWaypoint, TrackingModel, default_tracking_model
from gcsplan.geo import LocalFrame
from gcsplan.mission import load_mission
from gcsplan.mission.export_options import ExportOptions, VehicleOptions
from gcsplan.planner.state_space import Pose2, Segment, propagate
from gcsplan.trajectory import Trajectory
from gcsplan.units import G_M_S2
from gcsplan.waypoints.resample import ResampleSettings, resample
from gcsplan.zones import CircleZone
from tests.export_golden import dubins_result
from tests.helpers import write_mission

FRAME = LocalFrame(47.0, 8.0)


def model(r: float, v: float, rule: str = "ardupilot") -> TrackingModel:
    return default_tracking_model(rule, min_turn_radius_m=r, cruise_speed_m_s=v)


def test_default_vehicle_is_the_sitl_plane_or_its_similar_copy() -> None:
    m = model(150.0, 22.0)
    # what the shared SITL reports, and the calibrated ground speed / turn factor
    assert (m.l1_period_s, m.l1_damping, m.wp_radius_m, m.roll_limit_deg, m.roll_time_constant_s) == (
        15.0, 0.75, 50.0, 65.0, 0.25)
    assert m.speed_m_s == pytest.approx(23.11)
    assert m.l1_distance_m == pytest.approx(0.75 * 15.0 * 23.11 / math.pi)
    assert m.turn_radius_m == pytest.approx(23.11**2 / (K_TURN * G_M_S2 * math.tan(math.radians(65.0))))
    assert not m.scaled_from_reference
    paper = model(90_000.0, 1870.0)
    assert paper.scaled_from_reference
    s_l = 90_000.0 / 150.0
    s_t = (90_000.0 / 1870.0) / (150.0 / 23.11)
    assert paper.l1_distance_m == pytest.approx(s_l * TrackingModel().l1_distance_m, rel=1e-12)
    assert paper.l1_period_s == pytest.approx(15.0 * s_t)
    assert paper.roll_limit_deg == 65.0 and paper.k_turn == K_TURN
    # the lateral-acceleration limit scales with V^2/R: the R_min turn needs the same share of it
    assert paper.turn_radius_m / 90_000.0 == pytest.approx(TrackingModel().turn_radius_m / 150.0, rel=1e-9)


def test_switching_rules() -> None:
    ap = model(150.0, 20.0, "ardupilot")
    # ArduPlane: param2 wins; else min(WP_RADIUS * EAS2TAS^2, L1) scaled by turn angle / 90 deg
    assert ap.switch_distance_m(0.3, 17.0) == 17.0
    d90 = min(ap.wp_radius_m * ap.eas2tas_sq, ap.l1_distance_m)
    assert d90 == pytest.approx(50.0 * 1.053)
    assert ap.switch_distance_m(math.radians(45), 0.0) == pytest.approx(d90 / 2)
    assert ap.switch_distance_m(math.radians(135), 0.0) == pytest.approx(d90)
    px4 = model(150.0, 20.0, "px4")
    # PX4: item value and turn ignored; max(NAV_ACC_RAD, NPFG_SW_DST_MLT x V x NPFG_PERIOD x NPFG_DAMPING)
    assert px4.switch_distance_m(0.1, 99.0) == px4.switch_distance_m(2.0, 0.0) == pytest.approx(0.32 * 20.0 * 7.0)
    gen = model(150.0, 20.0, "generic")
    assert gen.switch_distance_m(0.1, 12.5) == 12.5


def test_leg_clearance_is_exact() -> None:
    zones = [CircleZone(name="z", x_m=500.0, y_m=80.0, radius_m=30.0)]
    legs = check_legs([FlownWaypoint(x_m=0, y_m=0), FlownWaypoint(x_m=1000, y_m=0)], frame=FRAME, zones=zones,
                      flat_map="plane")
    assert legs.min_clearance_m == pytest.approx(50.0, abs=1e-12)
    assert legs.min_clearance_zone == "z"
    end = check_legs([FlownWaypoint(x_m=0, y_m=0), FlownWaypoint(x_m=400, y_m=0)], frame=FRAME, zones=zones,
                     flat_map="plane")
    assert end.min_clearance_m == pytest.approx(math.hypot(100.0, 80.0) - 30.0, abs=1e-12)


def test_loiter_annulus_clearance() -> None:
    zones = [CircleZone(name="in", x_m=0, y_m=10, radius_m=5), CircleZone(name="out", x_m=0, y_m=300, radius_m=20)]
    clr = circle_clearance_m(0.0, 0.0, 150.0, 200.0, zones)
    assert clr.tolist() == pytest.approx([150 - 10 - 5, 300 - 200 - 20])


def test_straight_flight_tracks_exactly_and_reaches_the_goal() -> None:
    traj = Trajectory([Segment(start=Pose2(0, 0, 0), curvature_1pm=0.0, length_m=3000.0)])
    wps = [FlownWaypoint(x_m=0, y_m=0), FlownWaypoint(x_m=3000, y_m=0, acceptance_m=1.0)]
    fr = check_flight(wps, start_xy_yaw=(0, 0, 0), model=model(150, 20), loiter=None, zones=[], trajectory=traj,
                  goal_xy_yaw=(3000, 0, 0))
    assert fr.reached_goal
    # on the line all the way; navigation runs at 10 Hz, so the goal is switched up to one navigation period
    # (2.1 m) late, beyond the end of the path: that overshoot is the only distance from the path
    assert fr.max_cross_track_m < 0.1 * model(150, 20).speed_m_s * 0.1
    # switched at the 1 m acceptance radius, within one step
    assert fr.goal_miss_m <= 1.0 + 20.0 * fr.time_step_s


def test_simulation_is_scale_invariant() -> None:
    """The similar aircraft (TrackingModel.scaled) at 150 m and 90 km flies the same track relative to R."""
    ratios = []
    for r, v in ((150.0, 20.0), (90_000.0, 20.0 * math.sqrt(600.0))):
        pose = Pose2(0, 0, 0)
        segs = []
        for k, length in ((0.0, 2 * r), (1 / r, math.pi / 2 * r), (0.0, 2 * r), (-1 / r, math.pi * r), (0.0, 2 * r)):
            segs.append(Segment(start=pose, curvature_1pm=k, length_m=length))
            pose = propagate(pose, k, length)
        traj = Trajectory(segs)
        m = TrackingModel().scaled(r, v)
        st = ResampleSettings(tolerance_m=0.01 * r, flat_map_tolerance_m=0.01 * r,
                              vehicle_turn_radius_m=m.turn_radius_m, flat_map="plane")
        rs = resample(traj, FRAME, zones=[], margin_m=0.0, settings=st)
        wps = [FlownWaypoint(x_m=w.x_m, y_m=w.y_m, acceptance_m=1e-9 * r if w.role == "goal" else w.anticipation_m)
               for w in rs.waypoints]
        fr = check_flight(wps, start_xy_yaw=tuple(traj.start), model=m, loiter=None, zones=[], trajectory=traj,
                      goal_xy_yaw=tuple(traj.end))
        assert fr.reached_goal
        ratios.append(fr.max_cross_track_m / r)
    assert ratios[0] == pytest.approx(ratios[1], rel=1e-6)
    # the calibrated ArduPlane (L1 83 m for a 150 m turn) lags the raw resampled list by ~0.12 R on these
    # reversals; pre-compensation corrects that where a zone is near
    assert ratios[0] < 0.15


def test_loiter_is_captured_at_its_radius() -> None:
    r = 150.0
    traj = Trajectory([Segment(start=Pose2(0, 0, 0), curvature_1pm=0.0, length_m=500.0)])
    lo = FlownLoiter(x_m=500.0, y_m=r, radius_m=r, planned_radius_m=r, ccw=True)
    fr = check_flight([FlownWaypoint(x_m=0, y_m=0), FlownWaypoint(x_m=500, y_m=0, acceptance_m=1.0)],
                  start_xy_yaw=(0, 0, 0), model=model(r, 20), loiter=lo, zones=[], trajectory=traj,
                  goal_xy_yaw=(500, 0, 0), loiter_turns=2.0)
    tail = fr.track_xy_m[fr.goal_index:]
    second = tail[tail.shape[0] // 2:]  # the second turn: captured
    rr = np.hypot(second[:, 0] - 500.0, second[:, 1] - r)
    # ArduPlane flies the stored radius times EAS2TAS^2 (loiter_radius()) plus the PD offset; the loiter
    # checks assume the annulus [R, R EAS2TAS^2 + 0.06 R] (SITL: 158 m mean for 150 m)
    assert float(rr.min()) >= r
    assert float(rr.max()) <= r * model(r, 20).eas2tas_sq + LOITER_OUTSIDE_PER_RADIUS * r
    # counter-clockwise: the angle about the centre increases
    ang = np.unwrap(np.arctan2(tail[:, 1] - r, tail[:, 0] - 500.0))
    assert ang[-1] - ang[0] > 3.5 * math.pi


def test_distance_to_path_matches_dense_sampling() -> None:
    traj = Trajectory([Segment(start=Pose2(0, 0, 0), curvature_1pm=1 / 150, length_m=300.0)])
    rng = np.random.default_rng(42)
    px, py = rng.uniform(-200, 300, 50), rng.uniform(-100, 400, 50)
    exact = distance_to_path(traj, px, py)
    smp = traj.sample(0.01)
    dense = np.hypot(px[:, None] - smp[None, :, 1], py[:, None] - smp[None, :, 2]).min(1)
    assert exact == pytest.approx(dense, abs=1e-4)
    assert (exact <= dense + 1e-12).all()


def test_compiled_distance_to_path_is_the_numpy_reference_bit_for_bit(uav_result) -> None:  # type: ignore[no-untyped-def]
    """The kernel takes the same operations point by point: equal floats, near the path and far from it."""
    traj = uav_result.trajectory
    rng = np.random.default_rng(7)
    smp = traj.sample(traj.length_m / 1500)
    px = np.concatenate([smp[:, 1] + rng.normal(0, 20, smp.shape[0]), rng.uniform(-3000, 6000, 500)])
    py = np.concatenate([smp[:, 2] + rng.normal(0, 20, smp.shape[0]), rng.uniform(-3000, 3000, 500)])
    fast = distance_to_path(traj, px, py)
    assert np.array_equal(fast, distance_to_path_reference(traj, px, py))
    assert float(fast[: smp.shape[0]].max()) < 100 < float(fast[smp.shape[0]:].max())
    assert distance_to_path(traj, np.zeros(0), np.zeros(0)).shape == (0,)


# ------------------------------------------------------------------------------------------ missions


def uav_mission(tmp_path: Path) -> Path:
    """A small UAV through three zones (the planner passes them at the margin)."""
    return write_mission(tmp_path, {
        "name": "uav-three",
        "start": {"lat_deg": 47.3977, "lon_deg": 8.5456, "heading_deg": 90},
        "goal": {"lat_deg": 47.4037, "lon_deg": 8.5856, "heading_deg": 45},
        "altitude_m": 100,
        "aircraft": {"min_turn_radius_m": 150, "cruise_speed_m_s": 20},
        "safety_margin_m": 30,
        "no_fly_zones": [
            {"name": "tower", "lat_deg": 47.3985, "lon_deg": 8.5560, "radius_m": 250},
            {"name": "school", "lat_deg": 47.4030, "lon_deg": 8.5700, "radius_m": 300},
            {"name": "farm", "lat_deg": 47.3990, "lon_deg": 8.5780, "radius_m": 200},
        ],
    })


@pytest.fixture(scope="module")
def uav_result(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    res = plan(load_mission(uav_mission(tmp_path_factory.mktemp("uav"))))
    assert res.solved
    return res


@pytest.fixture(scope="module")
def grazing_result(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A plan the simulated flight cannot fly without a repair (independent of the planner).

    The path is the shortest Dubins path of the golden mission; the zone 'mast' stands outside its
    first turn, 30.59 m (margin + 0.59 m) from the path, where the simulated ArduPlane without the
    zone swings 1.17 m out of the turn: the planned path keeps the margin, the flight does not.
    """
    path = write_mission(tmp_path_factory.mktemp("graze"), {
        "name": "graze",
        "start": {"lat_deg": 47.3977, "lon_deg": 8.5456, "heading_deg": 90},
        "goal": {"lat_deg": 47.4012, "lon_deg": 8.5530, "heading_deg": 10},
        "altitude_m": 100,
        "aircraft": {"min_turn_radius_m": 150, "cruise_speed_m_s": 20},
        "safety_margin_m": 30,
        "no_fly_zones": [{"name": "mast", "lat_deg": 47.3972398, "lon_deg": 8.547353, "radius_m": 60}],
    })
    return dubins_result(load_mission(path))  # verified: the planned path keeps the margin


@pytest.fixture(scope="module")
def paper_result(paper_mission_path: Path):  # type: ignore[no-untyped-def]
    res = plan(load_mission(paper_mission_path))
    assert res.solved
    return res


@pytest.mark.parametrize("profile", ["ardupilot", "px4", "generic"])
def test_uav_mission_is_safe_as_flown(uav_result, profile: str) -> None:  # type: ignore[no-untyped-def]
    built = build_mission(uav_result, profile)
    margin = uav_result.mission.safety_margin_m
    rep = built.report
    assert rep.ok, rep.problems
    assert rep.legs.min_clearance_m > margin
    assert rep.flight.min_clearance_m >= margin + built.buffer_m
    assert rep.flight.reached_goal and rep.flight.goal_miss_m <= 15.0
    assert built.item_count <= (built.profile.max_items or 10**9)
    # fewer items than the planner's segments
    assert len(built.waypoints) < len(uav_result.trajectory.segments)


@pytest.mark.parametrize("profile", ["ardupilot", "px4", "generic"])
def test_paper_mission_is_safe_as_flown(paper_result, profile: str) -> None:  # type: ignore[no-untyped-def]
    built = build_mission(paper_result, profile)
    rep = built.report
    assert rep.ok, rep.problems
    # the verdict is the flight (the legs are reported: the aircraft turns well before a chord's end)
    assert math.isfinite(rep.legs.min_clearance_m)
    assert rep.flight.min_clearance_m >= 5000.0 + built.buffer_m
    # 2 m x R/150 m; PX4 adds 2.5 x its SIH airplane's track noise, scaled to the similar aircraft
    noise = built.model.noise_sd_m
    assert (noise > 0) == (profile == "px4")
    assert built.buffer_m == pytest.approx(2.0 * 90_000.0 / 150.0 + 2.5 * noise)
    assert built.item_count < 100
    if profile == "ardupilot":
        assert any("65530" in w for w in built.warnings)  # 90 km loiter does not fit ArduPilot
        assert built.loiter.encoded.clamped



def test_unsafe_mission_is_refused(uav_result) -> None:  # type: ignore[no-untyped-def]
    """A sluggish vehicle (long L1, late switching) and no repairs: the export is refused."""
    opts = ExportOptions(max_repairs=0, vehicle=VehicleOptions(l1_distance_m=140.0, wp_radius_m=5.0))
    with pytest.raises(AsFlownInfeasibleError, match="cannot keep the margin as flown") as err:
        build_mission(uav_result, "ardupilot", opts)
    assert "margin" in str(err.value)


def test_goal_must_be_reached(uav_result) -> None:  # type: ignore[no-untyped-def]
    """A goal tolerance below what the vehicle achieves is reported as such."""
    with pytest.raises(VerificationError, match="passes the goal"):
        build_mission(uav_result, "px4", ExportOptions(goal_tolerance_m=1e-6))


@pytest.mark.parametrize("profile", ["ardupilot", "generic"])
def test_repairs_move_waypoints_away_from_the_zone(grazing_result, profile: str  # type: ignore[no-untyped-def]
                                                    ) -> None:
    """Where the plan grazes the margin, repairs move waypoints away from the nearest zone, never towards."""
    built = build_mission(grazing_result, profile)
    before = built.resampling.waypoints
    assert len(before) == len(built.waypoints)
    assert built.repairs > 0
    assert built.report.ok
    zones = [(z.x_m, z.y_m) for z in grazing_result.problem.zones]
    moved_any = False
    for b, w in zip(before, built.waypoints, strict=True):
        moved = math.hypot(w.x_m - b.x_m, w.y_m - b.y_m)
        if moved == 0.0:
            continue
        moved_any = True
        assert b.role not in ("start", "goal")
        near = min(zones, key=lambda z: math.hypot(b.x_m - z[0], b.y_m - z[1]))
        assert math.hypot(w.x_m - near[0], w.y_m - near[1]) > math.hypot(b.x_m - near[0], b.y_m - near[1])
        assert moved <= 0.3 * grazing_result.mission.aircraft.min_turn_radius_m  # PrecompSettings.max_shift
    assert moved_any
    # without pre-compensation the same plan is refused: it was needed
    with pytest.raises(AsFlownInfeasibleError):
        build_mission(grazing_result, profile, ExportOptions(max_repairs=0))


def test_simulate_mission_predicts_the_exported_flight(uav_result) -> None:  # type: ignore[no-untyped-def]
    """The public prediction from the package (as `gcsplan fly` uses it) is the flight the export judged."""
    from gcsplan.flight.record import simulate_mission

    built = build_mission(uav_result, "ardupilot")
    s = uav_result.problem.start
    pred = simulate_mission(built.package, frame=uav_result.frame, start_xy_yaw=(s.x_m, s.y_m, s.yaw_rad),
                            vehicle=built.model)
    judged = built.report.flight.track_xy_m
    n = min(judged.shape[0], pred.track_xy_m.shape[0])
    assert n > 1000
    assert np.abs(pred.track_xy_m[:n] - judged[:n]).max() < 1e-9


def test_vehicle_record_of_a_mission_without_zones_round_trips_through_json() -> None:
    """No zone: nothing to clear, min clearance inf, written as null (JSON has no inf) and read back as inf."""
    import json
    import math

    from gcsplan.asflown.vehicle_record import VehicleRecord, parse_vehicle_record
    from gcsplan.flight.model import TrackingModel

    model = {f.name: getattr(TrackingModel(), f.name) for f in dataclasses.fields(TrackingModel)}
    rec = VehicleRecord(profile="ardupilot", parameters={"NAVL1_PERIOD": 15.0}, model=model, origin_lat_deg=47.0,
                        origin_lon_deg=8.0, earth_radius_m=6371008.8, start_xy_yaw=(0.0, 0.0, 0.0),
                        safety_margin_m=50.0, asflown_buffer_m=5.0, min_clearance_m=math.inf)
    text = json.dumps(rec.as_json(), allow_nan=False)
    assert '"min_clearance_m": null' in text
    assert parse_vehicle_record(json.loads(text), "t.plan").min_clearance_m == math.inf
