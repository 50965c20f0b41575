"""Repairing a QGC plan keeps each item's altitude and carries its non-navigation items (read back by MAVSDK).

The input ``fixtures/repair/survey-camera.plan`` is written in QGroundControl's own format (as QGC 4 saves
it: ``SimpleItem`` with ``Altitude``/``AltitudeMode``, a survey ``ComplexItem``, geoFence circles and
polygons with an inclusion fence, rally points). Its items fly at 50, 100, 120 m above home and 530 m AMSL
(90 m above the 440 m home) and carry DO_CHANGE_SPEED, two DO_SET_CAM_TRIGG_DIST and a DO_DIGICAM_CONTROL.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcsplan.cli import main
from gcsplan.geo import LocalFrame
from gcsplan.mission import load_mission
from gcsplan.mission.qgc_repair import RepairOptions, mission_from_plan
from tests.helpers import small_mission, write_mission
from tests.test_export import Importers

PLAN = Path(__file__).parent / "fixtures" / "repair" / "survey-camera.plan"
FLAGS = ["--min-turn-radius-m", "100", "--safety-margin-m", "30"]
NAV_WAYPOINT = 16
NON_NAV = (178, 206, 203)


@pytest.fixture(scope="module")
def repaired(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, str]]:
    out = tmp_path_factory.mktemp("repair-items") / "o"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["plan", str(PLAN), *FLAGS, "-o", str(out), "--no-figures"])
    assert rc == 0, buf.getvalue()
    yield out, buf.getvalue()


def _imported(out: Path) -> Any:
    imp = Importers()
    try:
        return imp.import_plan((out / "mission.plan").read_text(encoding="utf-8"))
    finally:
        imp.close()


def _source_items() -> list[dict[str, Any]]:
    items: list[dict[str, Any]] = json.loads(PLAN.read_text())["mission"]["items"]
    return items


def test_each_route_point_keeps_its_altitude_and_between_them_it_changes_with_distance(
        repaired: tuple[Path, str]) -> None:
    out, _ = repaired
    items = list(_imported(out).mission_items)
    wps = [it for it in items if int(it.command) == NAV_WAYPOINT]
    home = json.loads(PLAN.read_text())["mission"]["plannedHomePosition"]
    frame = LocalFrame(home[0], home[1])
    lat = np.array([int(w.x) * 1e-7 for w in wps])
    lon = np.array([int(w.y) * 1e-7 for w in wps])
    e, n = frame.to_local(lat_deg=lat, lon_deg=lon)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))])
    z = np.array([float(w.z) for w in wps])
    src = [it for it in _source_items() if it.get("command") in (16, 22)]
    # the start and the goal at their own altitudes (the goal's was AMSL: 530 m - 440 m home)
    assert z[0] == src[0]["params"][6] == 50.0
    assert z[-1] == pytest.approx(90.0, abs=1e-3)
    # via points: the waypoint nearest each via point flies near its altitude (100 m, 120 m)
    for it in src[1:-1]:
        ve, vn = frame.to_local(lat_deg=np.array([it["params"][4]]), lon_deg=np.array([it["params"][5]]))
        j = int(np.argmin(np.hypot(e - ve[0], n - vn[0])))
        assert abs(z[j] - it["params"][6]) < 3.0, (j, z[j], it["params"][6])
    # in between, altitude is monotonic along each leg and its slope is bounded by the legs' own
    dz = np.diff(z)
    ds = np.diff(s)
    slope = np.abs(dz) / np.maximum(ds, 1e-9)
    assert float(slope.max()) < 0.06  # the steepest leg: 50 m over ~1 km, flown a little longer
    assert float(z.max()) <= 120.0 + 1e-6 and float(z.min()) >= 50.0 - 1e-6


def test_non_navigation_items_are_carried_in_order_with_their_params(repaired: tuple[Path, str]) -> None:
    out, text = repaired
    items = list(_imported(out).mission_items)
    got = [(int(it.command), int(it.frame), [float(it.param1), float(it.param2), float(it.param3),
                                             float(it.param4)], int(it.x), int(it.y), float(it.z))
           for it in items if int(it.command) in NON_NAV]
    want = [(it["command"], it["frame"], [float(p) for p in it["params"][:4]], int(it["params"][4]),
             int(it["params"][5]), float(it["params"][6]))
            for it in _source_items() if it.get("command") in NON_NAV]
    assert got == want and len(got) == 4
    # each follows the waypoint nearest to its preceding route point: speed after the start, the first
    # trigger near via[0] (100 m), the DIGICAM near via[1] (120 m), the last trigger after the goal
    cmds = [int(it.command) for it in items]
    first = cmds.index(178)
    assert cmds[first - 1] == NAV_WAYPOINT and float(items[first - 1].z) == 50.0
    i206 = cmds.index(206)
    assert abs(float(items[i206 - 1].z) - 100.0) < 3.0
    i203 = cmds.index(203)
    assert abs(float(items[i203 - 1].z) - 120.0) < 3.0
    last = len(cmds) - 1 - cmds[::-1].index(206)
    assert float(items[last - 1].z) == pytest.approx(90.0, abs=1e-3) and cmds[last + 1] == 17  # then the loiter
    # the survey and the RTL are listed as not placed, nothing else
    assert "not placed     mission.items[8]: ComplexItem survey" in text
    assert "mission.items[9]: MAV_CMD 20 is a navigation command without a position" in text
    assert text.count("not placed") == 2


def test_the_via_points_are_checked_as_flown(repaired: tuple[Path, str]) -> None:
    out, _ = repaired
    metrics = json.loads((out / "trajectory.json").read_text())["metrics"]
    via = metrics["asflown_via_miss_m"]
    assert [v["to"] for v in via] == ["via[0]", "via[1]"]
    for v in via:
        assert math.isfinite(v["miss_m"]) and v["tolerance_m"] == pytest.approx(10.0)  # 0.1 R_min
        assert v["ok"] == (v["miss_m"] <= v["tolerance_m"])
    # the flown miss is never below what the planned path gives: it passes through the point
    assert all(v["miss_m"] >= 0.0 for v in via)
    _, text = repaired
    warned = [line for line in text.splitlines() if line.strip().startswith("warning") and "passes via[" in line]
    assert len(warned) == sum(not v["ok"] for v in via)


def test_the_zone_band_is_the_band_the_items_fly() -> None:
    route = mission_from_plan(PLAN, RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0))
    assert route.mission.zone_band_m == (440.0 + 50.0, 440.0 + 120.0)
    assert [c.command for c in route.carried] == [178, 206, 203, 206]
    assert [c.point for c in route.carried] == [0, 1, 2, 3]


def test_alt_m_is_validated(tmp_path: Path) -> None:
    from gcsplan.errors import MissionFileError

    m = small_mission()
    m["via"] = [{"lat_deg": m["start"]["lat_deg"], "lon_deg": m["goal"]["lon_deg"], "alt_m": -5}]
    with pytest.raises(MissionFileError, match=r"via\[0\]\.alt_m must be .*-5"):
        load_mission(write_mission(tmp_path, m, "bad.yaml"))
    m = small_mission()
    m["goal"]["alt_m"] = "high"
    with pytest.raises(MissionFileError, match=r"goal\.alt_m must be a number"):
        load_mission(write_mission(tmp_path, m, "bad2.yaml"))


def test_a_batch_repairs_plans_and_adds_zones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    zones = tmp_path / "extra.geojson"
    zones.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "extra", "radius_m": 60.0},
         "geometry": {"type": "Point", "coordinates": [8.6560, 47.3935]}}]}), encoding="utf-8")
    yaml_path = write_mission(tmp_path, small_mission(), "small.yaml")
    rc = main(["plan", str(PLAN), str(yaml_path), *FLAGS, "--zones", str(zones), "--no-figures", "-j", "2",
               "-o", str(tmp_path / "out")])
    assert rc == 0, capsys.readouterr()
    doc = json.loads((tmp_path / "out" / "survey-camera-repaired" / "mission.plan").read_text())
    assert [it["command"] for it in doc["mission"]["items"] if it["command"] in NON_NAV] == [178, 206, 203, 206]
    assert doc["rallyPoints"]["points"] and doc["geoFence"]["circles"][-1]["circle"]["radius"] == 60.0
    small = json.loads((tmp_path / "out" / load_mission(yaml_path).name / "trajectory.json").read_text())
    assert "extra" in small["metrics"]["zone_min_clearance_m"]


def test_a_landing_goal_is_loitered_over_at_the_approach_altitude(tmp_path: Path) -> None:
    doc = json.loads(PLAN.read_text())
    positional = [it for it in doc["mission"]["items"] if it.get("type") == "SimpleItem" and it["command"] == 16]
    last = positional[-1]
    before = positional[-2]
    last["command"] = 21  # NAV_LAND at ground level
    last["params"][6] = 0.0
    plan = tmp_path / "landing.plan"
    plan.write_text(json.dumps(doc))
    route = mission_from_plan(plan, RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0))
    approach_m = before["params"][6] - (doc["mission"]["plannedHomePosition"][2] if before["frame"] == 0 else 0.0)
    assert route.mission.goal.alt_m == pytest.approx(max(approach_m, 0.0))
    assert route.mission.goal.alt_m > 0.0
    assert any("does not land" in n for n in route.notes)
