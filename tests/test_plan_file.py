"""The one QGC ``.plan`` reader (:mod:`gcsplan.mission.plan_file`): records, absent sections, messages.

Its users are tested where they are used (tests/test_repair.py, tests/test_repair_items.py,
tests/test_zone_files.py, tests/test_upload.py); here: what the reader itself gives and refuses, that the
three users refuse a malformed plan with the same message, and that a written plan reads back unchanged.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from gcsplan.errors import MissionFileError
from gcsplan.export.qgc_plan import dumps_plan, loads_plan
from gcsplan.export.readers import load_package_file
from gcsplan.mission.plan_file import (
    PlanCircle,
    PlanComplexItem,
    PlanHome,
    PlanPolygon,
    PlanRallyPoint,
    PlanSimpleItem,
    loads_plan_file,
    plan_from_json,
)
from gcsplan.mission.qgc_repair import RepairOptions, mission_from_plan
from gcsplan.mission.zone_files import read_zone_file

FIXTURES = Path(__file__).parent / "fixtures"
SURVEY = FIXTURES / "repair" / "survey-camera.plan"
GOLDEN = Path(__file__).parent / "golden" / "export-small.plan"


def _doc() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(SURVEY.read_text(encoding="utf-8"))
    return doc


def test_a_qgc_plan_reads_into_records() -> None:
    plan = loads_plan_file(SURVEY.read_text(encoding="utf-8"), str(SURVEY))
    assert plan.source == str(SURVEY) and plan.version == 1
    m = plan.mission
    assert m is not None and m.items is not None
    assert (m.version, m.firmware_type, m.vehicle_type, m.cruise_speed_m_s, m.hover_speed_m_s) == (2, 3, 1, 18.0, 5.0)
    assert m.home == PlanHome(lat_deg=47.395, lon_deg=8.63, alt_amsl_m=440.0)
    first = m.items[0]
    assert isinstance(first, PlanSimpleItem)
    assert (first.where, first.command, first.frame, first.auto_continue, first.do_jump_id) == (
        "mission.items[0]", 22, 3, True, 1)
    assert first.params[:3] == (15.0, 0.0, 0.0) and math.isnan(first.params[3])  # null is NaN
    assert first.params[4:] == (47.395, 8.63, 50.0)
    survey = m.items[8]
    # a survey saved without its items (TransectStyleComplexItem.Items is empty): none stored
    assert survey == PlanComplexItem(index=8, type="ComplexItem", complex_item_type="survey", items=())
    assert survey.kind == "ComplexItem 'survey'"
    assert [type(it).__name__ for it in m.items].count("PlanSimpleItem") == len(m.items) - 1
    fence = plan.geofence
    assert fence is not None and fence.version == 2 and not fence.has_breach_return
    assert fence.circles == (PlanCircle(index=0, inclusion=False, lat_deg=47.404, lon_deg=8.648, radius_m=250.0),)
    assert fence.polygons is not None and [p.inclusion for p in fence.polygons] == [False, True]
    assert fence.polygons[0] == PlanPolygon(index=0, inclusion=False, vertices_deg=(
        (47.3975, 8.645), (47.3975, 8.652), (47.4, 8.652), (47.4, 8.645)))
    assert plan.rally is not None and plan.rally.points == (
        PlanRallyPoint(lat_deg=47.399, lon_deg=8.64, alt_m=60.0),
        PlanRallyPoint(lat_deg=47.393, lon_deg=8.67, alt_m=60.0))
    # the JSON as read is kept for copying sections verbatim (unknown keys included)
    assert plan.document["geoFence"]["circles"][0]["version"] == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.version = 2  # type: ignore[misc]


def test_absent_sections_and_fields_are_none() -> None:
    plan = plan_from_json({"fileType": "Plan", "geoFence": {"version": 2}, "mission": {}, "rallyPoints": None},
                          "bare.plan")
    assert plan.version is None and plan.rally is None
    assert plan.mission is not None and plan.mission.items is None and plan.mission.home is None
    assert plan.mission.cruise_speed_m_s is None and plan.mission.firmware_type is None
    assert plan.geofence is not None and plan.geofence.circles is None and plan.geofence.polygons is None
    bare = plan_from_json({"fileType": "Plan"}, "bare.plan")
    assert (bare.mission, bare.geofence, bare.rally) == (None, None, None)


def test_a_complex_items_stored_items_and_an_old_geofence() -> None:
    doc = _doc()
    stored = {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "doJumpId": 9,
              "params": [0, 0, 0, None, 47.391, 8.691, 60], "forkKey": 1}
    doc["mission"]["items"][8]["TransectStyleComplexItem"]["Items"] = [stored]
    doc["geoFence"] = {"version": 1, "polygon": [[47.39, 8.69], [47.4, 8.69], [47.4, 8.7]], "breachReturn": [1, 2, 3]}
    plan = plan_from_json(doc, "s.plan")
    assert plan.mission is not None and plan.mission.items is not None
    survey = plan.mission.items[8]
    assert isinstance(survey, PlanComplexItem) and survey.items is not None
    (item,) = survey.items
    assert item.where == "mission.items[8].TransectStyleComplexItem.Items[0]" and item.index == 8
    assert (item.command, item.do_jump_id, item.params[4:]) == (16, 9, (47.391, 8.691, 60.0))
    # a geoFence of another version than 2 is not read (QGroundControl ignores it), what it holds is counted
    fence = plan.geofence
    assert fence is not None and (fence.version, fence.circles, fence.polygons) == (1, None, None)
    assert fence.ignored_entries == (("polygon", 3),) and fence.has_breach_return  # a point is not a fence
    doc["mission"]["items"][8]["TransectStyleComplexItem"]["Items"] = [{**stored, "params": [0, 0]}]
    with pytest.raises(MissionFileError, match=r"^s\.plan: mission\.items\[8\]\.TransectStyleComplexItem\.Items\[0\]"
                                               r"\.params must have 7 entries, got 2$"):
        plan_from_json(doc, "s.plan")


def _set(path: str, value: object) -> Callable[[dict[str, Any]], None]:
    """A mutation that sets ``doc[a][b]...`` (keys and list indices separated by dots) to ``value``."""
    *head, last = [int(k) if k.isdigit() else k for k in path.split(".")]

    def mutate(doc: dict[str, Any]) -> None:
        obj: Any = doc
        for k in head:
            obj = obj[k]
        obj[last] = value

    return mutate


def _drop(path: str) -> Callable[[dict[str, Any]], None]:
    *head, last = [int(k) if k.isdigit() else k for k in path.split(".")]

    def mutate(doc: dict[str, Any]) -> None:
        obj: Any = doc
        for k in head:
            obj = obj[k]
        del obj[last]

    return mutate


@pytest.mark.parametrize(("mutate", "message"), [
    (_set("fileType", "Mission"), "fileType must be 'Plan' (a QGroundControl plan), got 'Mission'"),
    (_set("version", 2), "version must be 1, got 2"),
    (_set("mission", []), "mission must be a mapping, got []"),
    (_set("mission.version", 1), "mission.version must be 2, got 1"),
    (_set("mission.firmwareType", 3.5), "mission.firmwareType must be a MAV_AUTOPILOT number, got 3.5"),
    (_set("mission.cruiseSpeed", "fast"), "mission.cruiseSpeed must be a number (m/s), got 'fast'"),
    (_set("mission.plannedHomePosition", [47.4, 8.6]),
     "mission.plannedHomePosition must be [lat, lon, altitude AMSL], got [47.4, 8.6]"),
    (_set("mission.items", {}), "mission.items must be a list, got a mapping"),
    (_set("mission.items.1", 5), "mission.items[1] must be a mapping, got 5"),
    (_drop("mission.items.1.type"), "mission.items[1].type is missing"),
    (_drop("mission.items.1.autoContinue"), "mission.items[1].autoContinue is missing"),
    (_set("mission.items.1.command", "x"), "mission.items[1].command must be an integer (MAV_CMD), got 'x'"),
    (_set("mission.items.2.frame", 3.0), "mission.items[2].frame must be an integer (MAV_FRAME), got 3.0"),
    (_set("mission.items.1.autoContinue", 1), "mission.items[1].autoContinue must be true or false, got 1"),
    (_set("mission.items.1.params", [0, 0, 0]), "mission.items[1].params must have 7 entries, got 3"),
    (_set("mission.items.2.params.4", "47.4"), "mission.items[2].params[4] must be a number or null, got '47.4'"),
    (_set("mission.items.2.doJumpId", True), "mission.items[2].doJumpId must be an integer, got True"),
    (_set("geoFence", []), "geoFence must be a mapping, got []"),
    (_set("geoFence.circles", None), "geoFence.circles must be a list, got nothing (null)"),
    (_set("geoFence.circles.0.inclusion", 0), "geoFence.circles[0].inclusion must be true or false, got 0"),
    (_set("geoFence.circles.0.circle.center", [47.4]),
     "geoFence.circles[0].circle.center must be a [lat_deg, lon_deg] pair of numbers, got [47.4]"),
    (_set("geoFence.circles.0.circle.radius", "250"),
     "geoFence.circles[0].circle.radius must be a number (metres), got '250'"),
    (_set("geoFence.polygons.1.polygon.2", "v"),
     "geoFence.polygons[1].polygon[2] must be a [lat_deg, lon_deg] pair of numbers, got 'v'"),
    (_set("rallyPoints.points.0", [47.4, 8.6]),
     "rallyPoints.points[0] must be [lat_deg, lon_deg, alt_m] (numbers), got [47.4, 8.6]"),
])
def test_a_malformed_plan_is_refused_alike_by_every_reader(
        tmp_path: Path, mutate: Callable[[dict[str, Any]], None], message: str) -> None:
    doc = copy.deepcopy(_doc())
    mutate(doc)
    path = tmp_path / "bad.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    readers: list[Callable[[Path], object]] = [
        lambda p: loads_plan_file(p.read_text(encoding="utf-8"), str(p)),
        lambda p: mission_from_plan(p, RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0)),
        read_zone_file,
        load_package_file,
    ]
    for read in readers:
        with pytest.raises(MissionFileError) as info:
            read(path)
        assert str(info.value) == f"{path}: {message}"


def test_invalid_json_names_the_line_and_column() -> None:
    with pytest.raises(MissionFileError, match=r"^b\.plan: line 2 column 3: not valid JSON: "):
        loads_plan_file('{"fileType": "Plan",\n  oops}', "b.plan")
    with pytest.raises(MissionFileError, match=r"^b\.plan: the top level must be a JSON object, got \[1\]"):
        loads_plan_file("[1]", "b.plan")


def test_a_written_plan_reads_back_to_the_same_text() -> None:
    import json

    text = GOLDEN.read_text(encoding="utf-8")
    pkg = loads_plan(text, GOLDEN)
    assert pkg.profile == "ardupilot" and len(pkg.items) == 9 and len(pkg.fence) == 2
    # the items and fence are the package; the vehicle record (gcsplan.vehicle, issue 20) travels beside it
    vehicle = json.loads(text)["gcsplan"]["vehicle"]
    assert dumps_plan(pkg, vehicle) == text
