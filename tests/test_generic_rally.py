"""Rally points with the generic profile (MAVLink spec, ``autopilot: generic``; issue 19).

The MAVLink spec defines rally points as MAV_CMD_NAV_RALLY_POINT items of a mission_type RALLY plan and does not
define how a vehicle flies its return, so the generic profile has no returns model: it places no rally point
(``export.rally: auto`` is a no-op there, docs/returns.md), but carries the rally points it is given, a
``.plan``'s ``rallyPoints``, through reading, writing, repairing and both upload transfers.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from gcsplan.cli import main
from gcsplan.export.qgc_plan import dumps_plan, read_plan
from gcsplan.export.rally import MAV_CMD_NAV_RALLY_POINT
from gcsplan.mavlink.definitions import MAV_FRAME_GLOBAL_RELATIVE_ALT
from gcsplan.mavlink.items import MISSION_TYPE_RALLY
from gcsplan.settings import Autopilot
from gcsplan.upload.adaptive import upload_package_adaptive
from gcsplan.upload.session import upload_package_sync
from tests._sim import vehicle_process
from tests.helpers import with_rally

PLAN = Path(__file__).parent / "fixtures" / "repair" / "inspection.plan"
SHORT = Path(__file__).parent / "fixtures" / "sitl_short.yaml"
POINTS = [[47.399, 8.64, 60.0], [47.393, 8.67, 60.0], [47.396, 8.655, 75.0]]


def _generic_plan(tmp_path: Path) -> Path:
    """The repair fixture as a generic plan (firmwareType 0, MAV_AUTOPILOT_GENERIC) with three rally points."""
    doc = json.loads(PLAN.read_text())
    doc["mission"]["firmwareType"] = 0
    doc["rallyPoints"] = {"version": 2, "points": POINTS}
    path = tmp_path / "generic.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def test_a_generic_plans_rally_points_are_read_and_written(tmp_path: Path) -> None:
    pkg = read_plan(_generic_plan(tmp_path))
    assert pkg.profile == Autopilot.GENERIC and not pkg.warnings
    assert [(r.command, r.frame, r.mission_type) for r in pkg.rally] == [
        (MAV_CMD_NAV_RALLY_POINT, MAV_FRAME_GLOBAL_RELATIVE_ALT, MISSION_TYPE_RALLY)] * 3
    assert [(r.x, r.y, r.z) for r in pkg.rally] == [(round(a * 1e7), round(b * 1e7), c) for a, b, c in POINTS]
    assert json.loads(dumps_plan(pkg))["rallyPoints"] == {"version": 2, "points": POINTS}


@pytest.mark.parametrize("transfer", ["adaptive", "mavsdk"])
def test_a_generic_plans_rally_points_are_uploaded_and_read_back(tmp_path: Path, transfer: str) -> None:
    pkg = read_plan(_generic_plan(tmp_path))
    upload = upload_package_adaptive if transfer == "adaptive" else upload_package_sync
    with vehicle_process("generic", tmp_path) as vehicle:
        report = upload(pkg, vehicle.url)
    assert report.profile == Autopilot.GENERIC and report.readback_ok
    assert report.rally_readback is not None
    assert (report.rally_readback.n_received, report.rally_readback.n_exact) == (3, 3)  # the spec: stored as sent


def test_a_generic_repair_keeps_the_inputs_rally_points(tmp_path: Path) -> None:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["plan", str(_generic_plan(tmp_path)), "--autopilot", "generic", "--min-turn-radius-m", "100",
                   "--safety-margin-m", "30", "--no-figures", "-o", str(tmp_path / "o")])
    assert rc == 0, buf.getvalue()
    doc = json.loads((tmp_path / "o" / "mission.plan").read_text())
    assert doc["mission"]["firmwareType"] == 0
    assert doc["rallyPoints"] == {"version": 2, "points": POINTS}
    assert "and 3 rally point(s) (the input's)" in buf.getvalue()
    assert len(read_plan(tmp_path / "o" / "mission.plan").rally) == 3  # and an upload of it carries them


def test_the_generic_profile_places_no_rally_points(tmp_path: Path) -> None:
    """No returns model for generic: ``export.rally: auto`` leaves the files as with ``off`` (ArduPilot places
    rally points for this mission: tests/test_returns_sitl.py)."""
    auto, off = with_rally(SHORT, tmp_path / "auto"), with_rally(SHORT, tmp_path / "off", "off")
    for src, out in ((auto, "oa"), (off, "oo")):
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["-q", "plan", str(src), "--autopilot", "generic", "--no-figures", "-o",
                         str(tmp_path / out)]) == 0
    a, o = (json.loads((tmp_path / d / "mission.plan").read_text()) for d in ("oa", "oo"))
    assert a["rallyPoints"] == {"version": 2, "points": []} and a["mission"] == o["mission"]
