"""``gcsplan fly`` of a mission with ``landing:``: ArduPlane SITL (marked ``sitl``, instance 15) and PX4 SITL (marked
``px4``, instance 8) fly it to touchdown and the landing is scored; each is skipped cleanly without its SITL."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gcsplan.app.fly import FlyOptions, fly_source
from gcsplan.sitl.process import port_listening, port_of
from tests._px4 import NEEDS_PX4
from tests._sitl import NEEDS_SITL

EXAMPLE = Path(__file__).resolve().parents[1] / "missions" / "uav-landing.yaml"


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(600)
def test_landing_flown_to_touchdown(tmp_path: Path) -> None:
    out = tmp_path / "land"
    outcome = fly_source(EXAMPLE, outdir=out, options=FlyOptions(speedup=20.0, instance=15, progress=False))
    assert not port_listening(port_of(15))  # SITL stopped
    ld = outcome.landing
    assert ld is not None and ld.touched_down
    # measured (docs/landing.md): ArduPlane SITL touches down ~50 m short of the point, on the centre line
    assert ld.distance_m < 80.0 and abs(ld.across_m) < 5.0 and abs(ld.heading_error_deg) < 5.0
    assert ld.approach_min_clearance_m > 50.0 and outcome.score.flown.kept_margin
    assert math.isfinite(ld.stop_along_m) and ld.stop_along_m < 60.0
    doc = json.loads((out / "sitl_flight.json").read_text())
    assert doc["landing"]["touched_down"] is True and doc["items_sent"][-1]["command"] == 21
    assert "### Landing (flown to touchdown)" in (out / "report.md").read_text()
    assert any(q == "touchdown" for q, _ in outcome.rows())


PX4_LANDING = """
name: land-px4
start: {lat_deg: 47.3977419, lon_deg: 8.5455938, heading_deg: 90}
landing: {lat_deg: 47.3979, lon_deg: 8.5600, heading_deg: 270, approach_length_m: 700}
altitude_m: 60
aircraft: {min_turn_radius_m: 100, cruise_speed_m_s: 14}
safety_margin_m: 40
no_fly_zones:
  - {name: farm, lat_deg: 47.3950, lon_deg: 8.5560, radius_m: 80}
export: {takeoff: true, home_altitude_amsl_m: 400}
"""


@pytest.mark.px4
@NEEDS_PX4
@pytest.mark.timeout(600)
def test_px4_landing_flown_to_touchdown(tmp_path: Path) -> None:
    """PX4 SITL (SIH airplane, R_min 100 m at 14 m/s; instance 8) lands the same kind of sequence."""
    from gcsplan.settings import Autopilot

    src = tmp_path / "land-px4.yaml"
    src.write_text(PX4_LANDING, encoding="utf-8")
    outcome = fly_source(src, outdir=tmp_path / "out", options=FlyOptions(autopilot=Autopilot.PX4, speedup=10.0,
                                                                         instance=8, progress=False))
    ld = outcome.landing
    assert ld is not None and ld.touched_down
    # measured (docs/landing.md): PX4 SITL touches down ~35 m long, on the centre line
    assert ld.distance_m < 80.0 and abs(ld.across_m) < 5.0 and abs(ld.heading_error_deg) < 5.0
    assert ld.approach_min_clearance_m > 40.0 and outcome.score.flown.kept_margin
    assert outcome.run.stored_mission[-1].command == 21
