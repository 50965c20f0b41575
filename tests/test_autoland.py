"""Failsafe returns of a mission with a landing (issue 19, part 3): RTL_AUTOLAND 1 and the return path.

``missions/uav-landing.yaml`` with ``export.rally: auto`` returns to its rally point and flies on through the
landing sequence (``RTL_AUTOLAND 1``); ``tests/fixtures/landing_path.yaml`` cannot be made safe that way and
returns along the mission (DO_RETURN_PATH_START, ``RTL_AUTOLAND 4``). The models are checked against ArduPlane
SITL in ``tests/test_landing_returns_sitl.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gcsplan.asflown.autoland import (
    MAV_CMD_DO_RETURN_PATH_START,
    RTL_RETURN_PATH,
    RTL_THEN_LAND,
    about_turns,
    autoland_of,
    landing_sequence_of,
    onward_leg,
)
from gcsplan.asflown.rally import summarise
from gcsplan.asflown.return_path import path_points_of, rejoin_index, with_return_path
from gcsplan.export.files import export_all
from gcsplan.flight.model import default_tracking_model
from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF
from gcsplan.mission import load_mission
from gcsplan.settings import Autopilot
from gcsplan.zones import CircleZone
from tests.helpers import with_rally

ROOT = Path(__file__).resolve().parents[1]
LANDING = ROOT / "missions" / "uav-landing.yaml"
PATH_SCENE = Path(__file__).parent / "fixtures" / "landing_path.yaml"


def _export(path: Path, out: Path):  # type: ignore[no-untyped-def]
    from gcsplan.app.pipeline import plan

    result = plan(load_mission(path))
    return result, export_all(result, out, count_profiles=False)


@pytest.fixture(scope="module")
def landing_export(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp("autoland")
    return _export(with_rally(LANDING, tmp / "in"), tmp / "out")


def test_the_landing_sequence_is_read_from_the_exported_package(landing_export) -> None:  # type: ignore[no-untyped-def]
    result, outcome = landing_export
    pkg = outcome.package
    seq = landing_sequence_of(pkg, result.frame)
    assert seq is not None and seq.spiral is None
    assert len(seq.points_xy_m) == 3  # the final-approach fix, the glide start, the touchdown
    assert autoland_of(pkg) == RTL_THEN_LAND
    faf, glide, td = seq.points_xy_m
    assert math.dist(faf, td) == pytest.approx(800.0, abs=2.0)  # approach_length_m
    # westbound: the touchdown west of the fix, on one line
    assert td[0] < glide[0] < faf[0] and abs(td[1] - faf[1]) < 1.0
    assert autoland_of(replace(pkg, items=pkg.items[:-4])) == 0  # without DO_LAND_START


def test_rally_returns_of_the_landing_mission_keep_the_margin_through_the_landing(landing_export) -> None:  # type: ignore[no-untyped-def]
    _result, outcome = landing_export
    plan = outcome.returns
    assert plan is not None and plan.params.autoland == RTL_THEN_LAND
    assert plan.rally_xy_m and outcome.package.rally
    assert plan.planned_clear == len(plan.planned) and not plan.stretches
    assert all(math.isfinite(s.onward_clearance_m) and s.onward_clearance_m >= plan.margin_m for s in plan.planned)
    # home's onward leg (from the take-off strip to the fix) crosses the zones: the stock returns count it
    assert plan.stock_clear < len(plan.stock)
    rows = dict(summarise(plan))
    assert "RTL_AUTOLAND 1" in rows["RTL params"]


def test_a_zone_across_the_onward_leg_makes_it_unsafe_and_is_named(landing_export) -> None:  # type: ignore[no-untyped-def]
    result, outcome = landing_export
    seq = landing_sequence_of(outcome.package, result.frame)
    assert seq is not None
    model = default_tracking_model(Autopilot.ARDUPILOT, min_turn_radius_m=150.0, cruise_speed_m_s=22.0)
    rally = outcome.returns.rally_xy_m[0]
    clear = onward_leg(rally, seq, model=model, loiter_radius_m=80.0, ccw=False, zones=(), polygons=())
    assert clear.min_clearance_m == math.inf
    faf = seq.points_xy_m[0]
    mid = ((rally[0] + faf[0]) / 2.0, (rally[1] + faf[1]) / 2.0)
    block = CircleZone(x_m=mid[0], y_m=mid[1], radius_m=60.0, name="block")
    leg = onward_leg(rally, seq, model=model, loiter_radius_m=80.0, ccw=False, zones=(block,), polygons=(),
                     keep_tracks=True)
    assert leg.zone == "block" and leg.min_clearance_m < 0.0
    assert len(leg.tracks_xy_m) == 12  # one onward leg from each point round the loiter circle


def test_an_about_turn_is_also_flown_the_other_way() -> None:
    """A track that turns about to the right at (0, 0) gets a mirrored copy turning left."""
    from gcsplan.asflown.autoland import LandingSequence

    th = np.linspace(0.0, math.pi, 50)
    loop = np.column_stack([30.0 * np.sin(th), -30.0 + 30.0 * np.cos(th)])  # east, then round to the south side
    track = np.vstack([np.column_stack([np.linspace(-200.0, 0.0, 20), np.zeros(20)]), loop,
                       np.column_stack([np.linspace(0.0, -300.0, 20), np.full(20, -60.0)])])
    seq = LandingSequence(spiral=None, points_xy_m=((0.0, 0.0), (-400.0, -60.0)), entry_alt_m=40.0)
    mirrored = about_turns(track, (-200.0, 0.0, 0.0), seq, reach_m=200.0)
    assert len(mirrored) == 1  # the turn at the fix (the start heads straight at it)
    assert mirrored[0][:, 1].max() > 50.0 and track[:, 1].max() < 1e-6  # the loop now lies north


def test_rejoin_takes_the_end_of_the_nearest_leg() -> None:
    pts = [(0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0)]
    assert rejoin_index(500.0, 20.0, pts) == 1
    assert rejoin_index(980.0, 600.0, pts) == 2
    assert rejoin_index(400.0, 1100.0, pts) == 3


@pytest.mark.timeout(600)
def test_a_landing_mission_whose_rally_points_fall_short_returns_along_the_mission(tmp_path: Path) -> None:
    result, outcome = _export(PATH_SCENE, tmp_path / "out")
    plan = outcome.returns
    pkg = outcome.package
    assert plan is not None and plan.params.autoland == RTL_RETURN_PATH
    assert not pkg.rally and not plan.rally_xy_m
    k = next(i for i, it in enumerate(pkg.items) if it.command == MAV_CMD_NAV_TAKEOFF)
    assert pkg.items[k + 1].command == MAV_CMD_DO_RETURN_PATH_START
    assert [it.seq for it in pkg.items] == list(range(len(pkg.items)))
    assert autoland_of(pkg) == RTL_RETURN_PATH
    # the rally plan it replaced kept fewer: the stock (home, then the landing) kept none
    assert plan.stock_clear == 0 and plan.planned_clear > len(plan.planned) // 2
    assert all(s.target >= 1 for s in plan.planned)  # every return rejoins a leg of the mission
    rows = dict(summarise(plan))
    assert "DO_RETURN_PATH_START" in rows["return path"] and "RTL_AUTOLAND 4" in rows["RTL params"]
    # the files carry it: QGC's .plan and the WPL file (read back by pymavlink) hold the item after the take-off
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    loader.load(str(tmp_path / "out" / "mission.waypoints"))
    commands = [loader.wp(i).command for i in range(loader.count())]
    assert commands[k + 1] == MAV_CMD_DO_RETURN_PATH_START
    path = path_points_of(pkg, result.frame)
    assert len(path.points_xy_m) == sum(it.command in (16, 21) for it in pkg.items[k + 2:])
    # RTL rejoins a leg of the route, not of the landing sequence (distance_to_mission_leg stops at DO_LAND_START)
    land_start = next(i for i, it in enumerate(pkg.items) if it.command == 189)
    assert path.rejoin_count == sum(it.command == 16 for it in pkg.items[k + 2:land_start])
    assert path.rejoin_count == len(path.points_xy_m) - 3
    # adding it again is not a no-op elsewhere: the route's items only move by one
    twice = with_return_path(replace(pkg, items=pkg.items[:k + 1] + pkg.items[k + 2:]))
    assert [(it.command, it.x, it.y) for it in twice.items] == [(it.command, it.x, it.y) for it in pkg.items]
