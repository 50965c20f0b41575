"""``gcsplan fly`` of a mission with ``landing:``: ArduPlane SITL flies it to touchdown and the landing is scored
(marked ``sitl``; instance 15; skipped cleanly without ``$GCSPLAN_ARDUPLANE``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gcsplan.app.fly import FlyOptions, fly_source
from gcsplan.sitl.process import port_listening, port_of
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
