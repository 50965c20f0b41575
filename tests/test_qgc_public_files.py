"""Public mission files that QGroundControl, MAVSDK and ArduPilot publish, through every gcsplan use (issue 22 part 1).

The files (``tests/fixtures/qgc_public/``, verbatim, sources in its README): MAVSDK's
``qgroundcontrol_sample.plan`` (an old, version-1 empty geoFence and version-1 rallyPoints),
``qgroundcontrol_sample_with_survey.plan`` (a survey ComplexItem with its stored items) and two ArduPlane
autotest missions (QGC WPL 110). Each is loaded for upload and its items compared with what mavsdk's own
importer makes of the same file; uploaded to the built-in test vehicle and read back; repaired with
``gcsplan plan`` and the repaired plan read back by gcsplan's upload reader and by mavsdk's importer.
Besides: the old geoFence is ignored with a warning, refused when it holds shapes; complex items without
stored items are refused for upload; unknown keys are never fatal and are carried into a repaired plan.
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

from gcsplan.app.repair import is_qgc_plan
from gcsplan.cli import main
from gcsplan.errors import MissionFileError
from gcsplan.export.readers import load_package_file
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.mission.qgc_repair import RepairOptions, mission_from_plan
from gcsplan.upload.session import upload_package_sync
from tests._sim import vehicle_process
from tests.test_export import Importers

PUBLIC = Path(__file__).parent / "fixtures" / "qgc_public"
SAMPLE = PUBLIC / "qgroundcontrol_sample.plan"
SURVEY = PUBLIC / "qgroundcontrol_sample_with_survey.plan"
AP1 = PUBLIC / "ardupilot_ap1.txt"
CIRCUIT = PUBLIC / "ardupilot_ap-circuit.waypoints"
FILES = (SAMPLE, SURVEY, AP1, CIRCUIT)
#: flags for ``gcsplan plan``: MAVSDK's samples are multicopter missions tens of metres across, the
#: ArduPlane missions a circuit of a few hundred metres at CMAC; a zone far off each (a mission without any
#: zone is not what these tests are about)
REPAIR_FLAGS = {
    SAMPLE: ["--min-turn-radius-m", "10", "--safety-margin-m", "5"],
    SURVEY: ["--min-turn-radius-m", "10", "--safety-margin-m", "5"],
    AP1: ["--min-turn-radius-m", "80", "--safety-margin-m", "30", "--cruise-speed-m-s", "22"],
    CIRCUIT: ["--min-turn-radius-m", "80", "--safety-margin-m", "30", "--cruise-speed-m-s", "22"],
}
FAR_ZONE = {SAMPLE: (47.405, 8.555), SURVEY: (47.405, 8.555), AP1: (-35.375, 149.18), CIRCUIT: (-35.375, 149.18)}


def _f32(value: float) -> float:
    return float(np.float32(value))


def _same(ours: float, theirs: float) -> bool:
    if math.isnan(ours) or math.isnan(theirs):
        return math.isnan(ours) and math.isnan(theirs)
    return _f32(ours) == _f32(theirs)


def _as_version_2(text: str) -> str:
    """The sample with its old geoFence and rallyPoints headers made version 2 (mavsdk 4 refuses version 1)."""
    doc = json.loads(text)
    doc["geoFence"] = {"version": 2, "circles": [], "polygons": []}
    doc["rallyPoints"] = {"version": 2, "points": []}
    return json.dumps(doc)


@pytest.fixture(scope="module")
def importers() -> Iterator[Importers]:
    imp = Importers()
    try:
        yield imp
    finally:
        imp.close()


def _mavsdk_items(importers: Importers, path: Path) -> list[Any]:
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".plan":
        if path == SAMPLE:
            from mavsdk.asyncio.plugins.mission_raw import MissionRawError

            with pytest.raises(MissionRawError, match="FAILED_TO_PARSE_QGC_PLAN"):
                importers.import_plan(text)  # mavsdk 4.1 refuses geoFence version 1, QGroundControl ignores it
            text = _as_version_2(text)
        return list(importers.import_plan(text).mission_items)
    return list(importers.import_wpl(text).mission_items)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_a_public_file_loads_for_upload_as_mavsdk_imports_it(importers: Importers, path: Path) -> None:
    pkg = load_package_file(path)
    theirs = _mavsdk_items(importers, path)
    # the test vehicle is a GENERIC autopilot: mavsdk inserts no home, so the .plan import is the file's items
    # (PX4 plans: no home item in our package either) and the .waypoints import keeps row 0 as item 0
    assert len(pkg.items) == len(theirs) > 5
    for k, (s, r) in enumerate(zip(pkg.items, theirs, strict=True)):
        where = f"{path.name} item {k}"
        assert (s.command, s.frame, s.autocontinue, s.x, s.y) == (
            int(r.command), int(r.frame), int(r.autocontinue), int(r.x), int(r.y)), where
        for name in ("param1", "param2", "param3", "param4"):
            assert _same(getattr(s, name), float(getattr(r, name))), f"{where} {name}"
        # an altitude of null is NaN for mavsdk, 0 for gcsplan (gcsplan.export._source.file_item)
        assert _same(s.z, float(r.z)) or (math.isnan(float(r.z)) and s.z == 0.0), f"{where} z"


def test_what_each_public_file_is() -> None:
    sample, survey, ap1, circuit = (load_package_file(p) for p in FILES)
    assert (sample.profile, survey.profile, ap1.profile, circuit.profile) == ("px4", "px4", "ardupilot", "ardupilot")
    # the old geoFence is ignored with a warning, as QGroundControl ignores it; nothing else is said
    assert sample.warnings == ("qgroundcontrol_sample.plan: the geoFence of version 1 (an old format) holds no "
                               "fence and is ignored, as QGroundControl ignores it",) and not sample.fence
    # the survey is flown from its 12 stored items after the SET_CAMERA_MODE item, triggers in place
    assert [it.command for it in survey.items] == [530, 16, 206, 16, 206, 16, 16, 16, 16, 206, 16, 16, 206]
    assert [it.param1 for it in survey.items if it.command == 206] == [25.0, 25.0, 25.0, 0.0]
    assert not survey.warnings
    assert ap1.items[4].command == 178 and ap1.items[4].param2 == 13.0 and ap1.items[-1].command == 21


def test_public_files_upload_to_the_test_vehicle_and_read_back(tmp_path: Path) -> None:
    pkgs: dict[str, list[MissionPackage]] = {}
    for p in FILES:
        pkg = load_package_file(p)
        pkgs.setdefault(pkg.profile, []).append(pkg)
    for profile, group in pkgs.items():
        with vehicle_process(profile, tmp_path) as vehicle:
            for pkg in group:
                report = upload_package_sync(pkg, vehicle.url)
                assert report.readback_ok, (pkg.name, report.mission_readback.summary())
                assert report.n_mission_items == len(pkg.items), pkg.name


def _far_zone(tmp_path: Path, path: Path) -> Path:
    lat, lon = FAR_ZONE[path]
    zone = tmp_path / f"far-{path.stem}.geojson"
    zone.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "far", "radius_m": 100.0},
         "geometry": {"type": "Point", "coordinates": [lon, lat]}}]}), encoding="utf-8")
    return zone


def _repair(tmp_path: Path, path: Path) -> tuple[Path, str]:
    out = tmp_path / "out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["plan", str(path), *REPAIR_FLAGS[path], "--zones", str(_far_zone(tmp_path, path)),
                   "-o", str(out), "--no-figures"])
    assert rc == 0, buf.getvalue()
    return out, buf.getvalue()


def _carried(pkg: MissionPackage) -> list[RawItem]:
    return [it for it in pkg.items[1:] if it.command not in (16, 17)]


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_a_public_file_repairs_and_reads_back(importers: Importers, tmp_path: Path, path: Path) -> None:
    assert is_qgc_plan(path)
    out, text = _repair(tmp_path, path)
    plan_text = (out / "mission.plan").read_text(encoding="utf-8")
    repaired = load_package_file(out / "mission.plan")
    assert repaired.profile == "ardupilot" and not repaired.warnings
    theirs = importers.import_plan(plan_text)
    assert len(theirs.mission_items) == len(repaired.items) - 1  # the GENERIC import: no home item
    assert len(theirs.geofence_items) == len(repaired.fence) == 1  # the far zone only
    traj = json.loads((out / "trajectory.json").read_text(encoding="utf-8"))
    assert traj["status"] == "solved" and "solved (verified)" in text
    src = load_package_file(path)
    start = next(it for it in src.items[(1 if src.profile == "ardupilot" else 0):] if it.command in (16, 22)
                 and (it.x, it.y) != (0, 0))
    home = json.loads(path.read_text(encoding="utf-8"))["mission"]["plannedHomePosition"] if path == SURVEY else None
    assert (round(traj["mission"]["start"]["lat_deg"] * 1e7), round(traj["mission"]["start"]["lon_deg"] * 1e7)) == (
        (start.x, start.y) if home is None else (round(home[0] * 1e7), round(home[1] * 1e7)))  # a survey alone: home
    doc = json.loads(plan_text)
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"] == {"points": [], "version": 2}
    carried = _carried(repaired)
    if path == SAMPLE:
        assert "note           qgroundcontrol_sample.plan: the geoFence of version 1 (an old format) holds no " \
               "fence and is ignored" in text
        assert [it.command for it in carried] == [178, 205]
    elif path == SURVEY:
        # its 2 camera lines (docs/survey.md): flown between home and home, trigger on and off at each
        assert "mission.items[1]: ComplexItem 'survey' is flown as its 2 camera line(s)" in text
        assert "0 positional item" not in text and "not placed" not in text
        assert [(it.command, it.param1) for it in carried] == [(530, 0.0), (206, 25.0), (206, 0.0), (206, 25.0),
                                                               (206, 0.0)]
        assert len(traj["mission"]["via"]) == 8  # lead-in start, line start, line end, lead-out end of each line
    elif path == AP1:
        assert [(it.command, it.param2) for it in carried] == [(178, 13.0)]
        assert "row 7: NAV_LAND is the goal" in text
    else:
        assert "not placed     row 1: MAV_CMD 22 is a navigation command without a position" in text
    # a QGC WPL file has no fence: the repaired plan's is its zones' own (--zones), not "the input's"
    wpl = path.suffix != ".plan"
    assert ("the QGC WPL input has none" in text) == wpl and ("with the input's geoFence" in text) == (not wpl)


# --------------------------------------------------------------------------------------------
# old geoFence, complex items, unknown keys, .waypoints dispatch
# --------------------------------------------------------------------------------------------


def _write(tmp_path: Path, doc: dict[str, Any], name: str = "m.plan") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


def _sample() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(SAMPLE.read_text(encoding="utf-8"))
    return doc


OPTIONS = RepairOptions(min_turn_radius_m=10.0, safety_margin_m=5.0)


@pytest.mark.parametrize(("fence", "held"), [
    ({"version": 1, "polygon": [[47.3977, 8.5452], [47.3979, 8.5452], [47.3979, 8.5456]]},
     "geoFence.polygon with 3 entries"),
    ({"version": 1, "circles": [{"circle": {"center": [47.3977, 8.5452], "radius": 30}, "inclusion": False}],
      "polygons": []}, "geoFence.circles with 1 entry"),
])
def test_an_old_geofence_with_shapes_is_refused_for_upload_and_repair(
        tmp_path: Path, fence: dict[str, Any], held: str) -> None:
    doc = _sample()
    doc["geoFence"] = fence
    p = _write(tmp_path, doc)
    for read in (load_package_file, lambda f: mission_from_plan(f, OPTIONS)):
        with pytest.raises(MissionFileError) as info:
            read(p)
        msg = str(info.value)
        assert msg.startswith(f"{p}: geoFence.version must be 2, got 1, and the fence holds shapes ({held})")
        assert "would not be flown" in msg and "QGroundControl 4" in msg


def test_a_geofence_without_version_is_ignored_with_a_warning(tmp_path: Path) -> None:
    doc = _sample()
    doc["geoFence"] = {"circles": [], "polygons": []}
    pkg = load_package_file(_write(tmp_path, doc))
    assert pkg.warnings == ("m.plan: the geoFence of version missing (an old format) holds no fence and is ignored, "
                            "as QGroundControl ignores it",)
    route = mission_from_plan(_write(tmp_path, doc), OPTIONS)
    assert route.notes[0] == pkg.warnings[0] and route.mission.zone_files == ()


@pytest.mark.parametrize(("item", "message"), [
    ({"type": "ComplexItem", "complexItemType": "survey", "version": 5, "TransectStyleComplexItem": {"Items": []}},
     "mission.items[2] (ComplexItem 'survey'): TransectStyleComplexItem.Items is empty, so there are no mission "
     "items to fly"),
    ({"type": "ComplexItem", "complexItemType": "CorridorScan", "version": 3},
     "mission.items[2] (ComplexItem 'CorridorScan'): TransectStyleComplexItem.Items is missing"),
    ({"type": "ComplexItem", "complexItemType": "StructureScan", "version": 3, "polygon": []},
     "mission.items[2].complexItemType 'StructureScan' is not supported: QGroundControl stores no mission items"),
])
def test_a_complex_item_without_stored_items_is_refused_for_upload(
        tmp_path: Path, item: dict[str, Any], message: str) -> None:
    doc = _sample()
    doc["mission"]["items"][2] = item
    p = _write(tmp_path, doc)
    with pytest.raises(MissionFileError) as info:
        load_package_file(p)
    assert str(info.value).startswith(f"{p}: {message}")
    route = mission_from_plan(p, OPTIONS)  # repair goes on without it, and says so
    assert any(n.startswith("mission.items[2]: ComplexItem") for n in route.not_placed)


def test_a_corridor_scan_is_flown_from_its_stored_items(tmp_path: Path) -> None:
    doc = json.loads(SURVEY.read_text(encoding="utf-8"))
    doc["mission"]["items"][1]["complexItemType"] = "CorridorScan"
    pkg = load_package_file(_write(tmp_path, doc))
    assert pkg.items == load_package_file(SURVEY).items


def test_unknown_keys_are_not_fatal_and_are_carried_into_the_repaired_plan(tmp_path: Path) -> None:
    doc = json.loads(SURVEY.read_text(encoding="utf-8"))
    doc["forkSettings"] = {"a": 1}
    doc["mission"]["forkMission"] = [1, 2]
    doc["mission"]["items"][0]["forkItem"] = True
    doc["mission"]["items"][1]["TransectStyleComplexItem"]["Items"][0]["forkSubItem"] = "x"
    doc["geoFence"]["forkFence"] = 3
    p = _write(tmp_path, doc, "fork.plan")
    assert load_package_file(p).items == load_package_file(SURVEY).items
    rc = main(["plan", str(p), *REPAIR_FLAGS[SURVEY], "--zones", str(_far_zone(tmp_path, SURVEY)),
               "-o", str(tmp_path / "o"), "--no-figures", "-q"])
    assert rc == 0
    repaired = json.loads((tmp_path / "o" / "mission.plan").read_text(encoding="utf-8"))
    assert repaired["forkSettings"] == {"a": 1} and repaired["mission"]["forkMission"] == [1, 2]
    assert repaired["geoFence"]["forkFence"] == 3  # the input's geoFence is copied as it is


def test_waypoints_dispatch_and_cruise_speed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    openair = tmp_path / "air.txt"
    openair.write_text("AC R\nAN x\n", encoding="utf-8")
    assert is_qgc_plan(AP1) and is_qgc_plan(CIRCUIT) and not is_qgc_plan(openair)
    assert main(["plan", str(AP1), "--min-turn-radius-m", "80", "--safety-margin-m", "30"]) == 1
    err = capsys.readouterr().err
    assert f"{AP1}: a QGC WPL (.waypoints) mission has no cruise speed; --cruise-speed-m-s is required" in err
    assert err.count("\n") == 1
