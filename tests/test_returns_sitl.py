"""Failsafe returns in ArduPlane SITL (issue 19): rally points uploaded and read back, RTL and link loss flown.

Marked ``sitl`` (instances 17 and 18). One flight each, in parallel, at speed-up 20 on the short mission (its
stock returns cross a zone, so the export places rally points): RTL commanded at 60 % of the mission, and the
ground-station heartbeat stopped there (the vehicle's own long failsafe). Each return goes to the nearest rally
point, keeps the margin and stays within a few metres of the model started from the SITL's state.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from gcsplan.app.failsafe import scene_failsafes
from gcsplan.app.fly import _scene_from_yaml
from gcsplan.sitl.process import find_binary, port_listening, port_of
from tests._sitl import SITL
from tests.helpers import with_rally

pytestmark = SITL
SHORT = Path(__file__).parent / "fixtures" / "sitl_short.yaml"


@pytest.mark.timeout(600)
def test_failsafe_returns_reach_a_rally_point_clear_of_the_zones(tmp_path: Path) -> None:
    scene, _out = _scene_from_yaml(with_rally(SHORT, tmp_path / "in"), tmp_path / "short", lambda _t: None, None)
    assert scene.package.rally  # the stock returns of this mission cross a zone
    t0 = time.monotonic()
    rtl, gcs = scene_failsafes(scene, (0.6,), binary=find_binary(), instances=(17, 18), speedup=20.0,
                               kinds=("rtl", "gcs"))
    wall = time.monotonic() - t0
    assert not port_listening(port_of(17)) and not port_listening(port_of(18))
    for r in (rtl, gcs):
        assert r.rally_stored == len(scene.package.rally)  # read back with pymavlink from the vehicle
        assert r.target.startswith("rally")
        assert r.kept_margin and r.flown_min_clearance_m >= scene.margin_m
        assert r.model_max_deviation_m < 15.0, r
        assert abs(r.flown_min_clearance_m - r.model_min_clearance_m) < 10.0
    assert rtl.rtl_delay_s < 1.0  # commanded: at once
    assert 3.0 < gcs.rtl_delay_s < 7.0  # FS_LONG_TIMEOUT 5 s after the last heartbeat
    assert wall < 120.0


@pytest.mark.timeout(600)
def test_fly_failsafe_at_writes_the_returns_into_the_flight_record_and_report(tmp_path: Path) -> None:
    """``gcsplan fly --failsafe-at``: the mission flown, then a return at the fraction, in the files fly writes."""
    import json

    from gcsplan.cli import main

    out = tmp_path / "out"
    assert main(["-q", "fly", str(with_rally(SHORT, tmp_path / "in")), "--failsafe-at", "0.6", "--speedup", "20",
                 "--instance", "17", "-o", str(out)]) == 0
    assert not port_listening(port_of(17))
    returns = json.loads((out / "sitl_flight.json").read_text(encoding="utf-8"))["failsafe_returns"]
    assert [(r["fraction"], r["kind"]) for r in returns] == [(0.6, "rtl"), (0.6, "gcs")]
    assert all(r["kept_margin"] and r["target"].startswith("rally") for r in returns)
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Failsafe returns" in report and (out / "figures" / "returns.png").exists()
