"""Failsafe returns of missions with a landing, flown to touchdown in ArduPlane SITL (issue 19, parts 3 and 4).

Marked ``sitl`` (instance 16, one flight after the other, speed-up 20):

- ``missions/uav-landing.yaml`` with its rally point (``RTL_AUTOLAND 1``): RTL commanded and the ground-station
  link lost at half the mission; each return loiters at the rally point, jumps to the landing sequence and lands;
- ``tests/fixtures/landing_path.yaml`` (``RTL_AUTOLAND 4``, DO_RETURN_PATH_START): RTL at 35 % rejoins the mission
  and lands.

Each return keeps the margin all the way to the touchdown, and the model's clearance is at most a few metres above
the flown one (the onward legs from round the loiter and the mirrored about-turns make it a bound).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gcsplan.app.failsafe import scene_failsafes
from gcsplan.app.fly import _scene_from_yaml
from gcsplan.sitl.process import find_binary, port_listening, port_of
from tests._sitl import SITL
from tests.helpers import with_rally

pytestmark = SITL
ROOT = Path(__file__).resolve().parents[1]
INSTANCE = 16


@pytest.mark.timeout(900)
def test_rally_returns_of_a_landing_mission_land_clear_of_the_zones(tmp_path: Path) -> None:
    scene, _out = _scene_from_yaml(with_rally(ROOT / "missions" / "uav-landing.yaml", tmp_path / "in"),
                                   tmp_path / "out", lambda _t: None, None)
    assert scene.package.rally
    rtl, gcs = scene_failsafes(scene, (0.5,), binary=find_binary(), instances=(INSTANCE,), speedup=20.0,
                               kinds=("rtl", "gcs"))
    assert not port_listening(port_of(INSTANCE))
    for r in (rtl, gcs):
        assert r.target.startswith("rally"), r
        assert r.kept_margin and r.flown_min_clearance_m >= scene.margin_m
        assert math.isfinite(r.jump_delay_s) and r.jump_delay_s < 60.0  # RTL_AUTOLAND 1: on to the landing
        assert r.rest_distance_m < 30.0  # where it came to rest after the landing
        assert r.model_min_clearance_m <= r.flown_min_clearance_m + 5.0  # the model is a bound, not a guess
        assert r.model_max_deviation_m < 60.0, r


@pytest.mark.timeout(900)
def test_a_return_along_the_mission_rejoins_it_and_lands(tmp_path: Path) -> None:
    scene, _out = _scene_from_yaml(Path(__file__).parent / "fixtures" / "landing_path.yaml", tmp_path / "out",
                                   lambda _t: None, None)
    assert not scene.package.rally and any(it.command == 188 for it in scene.package.items)
    (r,) = scene_failsafes(scene, (0.35,), binary=find_binary(), instances=(INSTANCE,), speedup=20.0,
                           kinds=("rtl",))
    assert not port_listening(port_of(INSTANCE))
    assert r.target.startswith("return path"), r
    assert r.kept_margin and r.rest_distance_m < 30.0
    assert r.model_min_clearance_m <= r.flown_min_clearance_m + 5.0  # a bound (the rejoin flown both ways)
    assert r.model_max_deviation_m < 30.0, r
