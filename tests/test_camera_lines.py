"""Camera lines of a survey (issue 22 part 3): read from the mission's items, scored against a flown track.

Without SITL: the lines of QGroundControl's public sample survey and of a generated survey
(``tools/make_surveys.py``, read by gcsplan's reader and by mavsdk's importer), QGC's "images in turnaround"
layout, and the scorer on synthetic tracks (on the line 100 %, offset beyond the tolerance 0 %, half a line,
triggers counted). With SITL (marked ``sitl``, instance 13): the small generated survey flown at speed-up 20,
its triggers recorded as CAMERA_FEEDBACK and scored per line.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gcsplan.export.readers import load_package_file
from gcsplan.flight.camera_lines import (
    CameraLine,
    camera_lines,
    has_camera_commands,
    line_spacing_m,
    line_tolerance_m,
    score_camera_lines,
    score_flight_lines,
)
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.items import RawItem
from tests._sitl import NEEDS_SITL

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
from make_surveys import make_survey, spec_of  # noqa: E402

SAMPLE = REPO / "tests" / "fixtures" / "qgc_public" / "qgroundcontrol_sample_with_survey.plan"
SMALL = REPO / "tests" / "fixtures" / "surveys" / "survey_22_0_small.plan"
FRAME = LocalFrame(47.0, 8.0)


def _wp(seq: int, x_m: float, y_m: float) -> RawItem:
    lat, lon = FRAME.to_geodetic(x_m, y_m)
    return RawItem(seq=seq, frame=3, command=16, x=round(float(lat) * 1e7), y=round(float(lon) * 1e7), z=100.0)


def _cam(seq: int, d: float) -> RawItem:
    return RawItem(seq=seq, frame=2, command=206, param1=d, param3=1.0)


def _line(length_m: float = 500.0, d: float = 25.0) -> CameraLine:
    lat1, lon1 = FRAME.to_geodetic(length_m, 0.0)
    return CameraLine(index=0, start_seq=2, end_seq=4, start_lat_deg=47.0, start_lon_deg=8.0,
                      end_lat_deg=float(lat1), end_lon_deg=float(lon1), trigger_distance_m=d)


def _track(y_m: float, x0: float = -200.0, x1: float = 700.0) -> tuple[np.ndarray, np.ndarray]:
    x = np.arange(x0, x1, 4.6)
    seq = np.where(x < 0.0, 2, np.where(x <= 500.0, 4, 5))
    return np.column_stack([x, np.full_like(x, y_m)]), seq


def test_qgc_sample_survey_lines() -> None:
    pkg = load_package_file(SAMPLE)
    lines = camera_lines(pkg.items)
    # QGC's "images in turnaround": on at the first turnaround and again at each entry, off at the last turnaround;
    # each line starts at the survey entry and runs on to the turnaround point straight after the exit
    assert [(ln.start_seq, ln.end_seq) for ln in lines] == [(3, 6), (8, 11)]
    assert all(ln.trigger_distance_m == 25.0 for ln in lines)
    frame = LocalFrame(pkg.home_lat_deg, pkg.home_lon_deg)
    assert line_spacing_m(lines, frame) == pytest.approx(25.0, abs=0.1)  # AdjustedFootprintSide 25
    assert line_tolerance_m(25.0) == 5.0 and line_tolerance_m(150.0) == pytest.approx(15.0)


def test_generated_survey_lines_are_its_transects(tmp_path: Path) -> None:
    path, spec = make_survey(22, 3, tmp_path)
    doc = json.loads(path.read_text())
    survey = doc["mission"]["items"][1]
    assert survey["complexItemType"] == "survey" and doc["geoFence"]["version"] == 2
    assert spec.line_spacing_m < 2 * spec.min_turn_radius_m
    assert doc["geoFence"]["circles"] or doc["geoFence"]["polygons"]
    pkg = load_package_file(path)
    lines = camera_lines(pkg.items)
    stored = survey["TransectStyleComplexItem"]["Items"]
    assert len(lines) == sum(1 for it in stored if it["command"] == 206 and it["params"][0] > 0) >= 4
    frame = LocalFrame(pkg.home_lat_deg, pkg.home_lon_deg)
    assert line_spacing_m(lines, frame) == pytest.approx(spec.line_spacing_m, rel=0.01)
    for ln in lines:  # entry waypoint + trigger on, exit waypoint + trigger off
        assert pkg.items[ln.start_seq + 1].command == 206 and pkg.items[ln.start_seq + 1].param1 > 0
        assert pkg.items[ln.end_seq + 1].command == 206 and pkg.items[ln.end_seq + 1].param1 == 0


def test_generated_survey_imports_in_mavsdk(tmp_path: Path) -> None:
    from tests.test_export import Importers

    path, _ = make_survey(22, 0, tmp_path)
    pkg = load_package_file(path)
    imp = Importers()
    try:
        theirs = list(imp.import_plan(path.read_text(encoding="utf-8")).mission_items)
    finally:
        imp.close()
    # an ardupilot package starts with its home item (the planned home), which mavsdk's import leaves out
    ours = pkg.items[1:]
    assert pkg.items[0].command == 16 and len(theirs) == len(ours) > 20
    assert [int(r.command) for r in theirs] == [it.command for it in ours]
    assert [(int(r.x), int(r.y)) for r in theirs] == [(it.x, it.y) for it in ours]
    assert [float(r.param1) for r in theirs if int(r.command) == 206] == [it.param1 for it in ours
                                                                          if it.command == 206]


def test_the_fixture_is_the_generator_output(tmp_path: Path) -> None:
    path, _ = make_survey(22, 0, tmp_path, small=True)
    assert path.read_text() == SMALL.read_text()
    assert spec_of(22, 0, small=True).name == SMALL.stem


def test_a_straight_run_with_the_camera_on_ends_where_the_path_turns() -> None:
    items = [_wp(0, 0, 0), _wp(1, -100, 0), _cam(2, 20.0), _wp(3, 0, 0), _wp(4, 300, 0), _wp(5, 400, 0),
             _wp(6, 400, 100), _wp(7, 300, 100), _cam(8, 20.0), _wp(9, 0, 100), _cam(10, 0.0)]
    lines = camera_lines(items)
    assert [(ln.start_seq, ln.end_seq) for ln in lines] == [(1, 5), (7, 9)]
    assert camera_lines([_wp(0, 0, 0), _wp(1, 100, 0)]) == ()


def test_on_the_line_scores_100_percent() -> None:
    xy, seq = _track(0.0)
    (s,) = score_camera_lines([_line()], FRAME, xy, seq, np.column_stack([np.arange(0, 501, 25.0), np.zeros(21)]),
                              tolerance_m=7.5)
    assert s.within_share == 1.0 and s.median_cross_track_m < 1e-6 and s.max_cross_track_m < 1e-6
    assert s.length_m == pytest.approx(500.0, abs=0.01)
    assert (s.triggers_on_line, s.triggers_expected) == (21, 21)


def test_offset_beyond_the_tolerance_scores_0_percent() -> None:
    xy, seq = _track(10.0)
    (s,) = score_camera_lines([_line()], FRAME, xy, seq, np.array([[100.0, 10.0]]), tolerance_m=7.5)
    assert s.within_share == 0.0 and s.median_cross_track_m == pytest.approx(10.0, abs=0.01)
    assert s.triggers_on_line == 0


def test_partial_cases() -> None:
    # half the line flown 20 m off, half on it
    x = np.arange(-200.0, 700.0, 4.6)
    y = np.where(x < 250.0, 20.0, 0.0)
    seq = np.where(x < 0.0, 2, np.where(x <= 500.0, 4, 5))
    (s,) = score_camera_lines([_line()], FRAME, np.column_stack([x, y]), seq, np.zeros((0, 2)), tolerance_m=7.5)
    assert 0.45 < s.within_share < 0.52 and s.max_cross_track_m == pytest.approx(20.0, abs=0.01)
    # the track stops half way along: the rest was not flown
    xy, sq = _track(0.0, x1=250.0)
    (h,) = score_camera_lines([_line()], FRAME, xy, sq, np.zeros((0, 2)), tolerance_m=7.5)
    assert 0.49 < h.within_share < 0.51
    # the same points flown backwards do not count, nor does the part flown while another item is active
    (b,) = score_camera_lines([_line()], FRAME, _track(0.0)[0][::-1], seq[::-1], np.zeros((0, 2)), tolerance_m=7.5)
    assert b.within_share == 0.0 and math.isnan(b.median_cross_track_m)
    (o,) = score_camera_lines([_line()], FRAME, xy, np.full(xy.shape[0], 9), np.zeros((0, 2)), tolerance_m=7.5)
    assert o.within_share == 0.0
    (p,) = score_camera_lines([_line()], FRAME, xy, None, np.zeros((0, 2)), tolerance_m=7.5)
    assert 0.49 < p.within_share < 0.51  # matched by position alone


def test_a_mission_without_camera_commands_has_no_camera_score() -> None:
    items = [_wp(0, 0, 0), _wp(1, 100, 0), _wp(2, 200, 0)]
    assert score_flight_lines(items, FRAME, np.zeros((3, 2)), np.zeros(3), np.zeros((0, 4))) is None


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(600)
def test_small_survey_flown_in_sitl_records_triggers(tmp_path: Path) -> None:
    from gcsplan.app.fly import FlyOptions, fly_source

    out = tmp_path / "small"
    outcome = fly_source(SMALL, outdir=out, options=FlyOptions(speedup=20.0, instance=13, progress=False))
    cam = outcome.camera
    assert cam is not None and len(cam.lines) == 4
    assert outcome.run.params.get("CAM1_TYPE") == 1.0
    shots = outcome.run.track.camera_feedback
    fired = sum(ln.triggers_on_line for ln in cam.lines)
    assert shots.shape[0] >= fired > 0.5 * sum(ln.triggers_expected for ln in cam.lines)
    assert np.all(np.diff(shots[:, 3]) == 1)  # image indices 1, 2, 3, ...: none lost on the link
    long_lines = [ln for ln in cam.lines if ln.length_m > 300]
    assert long_lines and all(ln.median_cross_track_m < cam.tolerance_m for ln in long_lines)
    doc = json.loads((out / "sitl_flight.json").read_text())
    assert len(doc["camera_lines"]["lines"]) == 4 and doc["camera_lines"]["triggers_total"] == shots.shape[0]
    report = (out / "report.md").read_text()
    assert "Camera lines (DO_SET_CAM_TRIGG_DIST on to off, straight): 4" in report
    assert any(k == "camera lines" for k, _ in outcome.rows())


def test_qgc_layouts_without_turnarounds_and_with_condition_gates() -> None:
    # images in turnaround, turnaround distance 0: trigger at the first entry and at each entry, off at the last exit
    items = [_wp(0, 0, 0), _wp(1, 0, 0), _cam(2, 30.0), _wp(3, 400, 0), _wp(4, 400, 80), _cam(5, 30.0),
             _wp(6, 0, 80), _wp(7, 0, 160), _cam(8, 30.0), _wp(9, 400, 160), _cam(10, 0.0)]
    assert [(ln.start_seq, ln.end_seq) for ln in camera_lines(items)] == [(1, 3), (4, 6), (7, 9)]
    # a firmware with CONDITION_GATE: QGC writes a gate instead of the waypoint at each trigger point
    gated = [_wp(0, 0, 0), _wp(1, -50, 0), replace(_wp(2, 0, 0), command=4501), _cam(3, 30.0),
             replace(_wp(4, 400, 0), command=4501), _cam(5, 0.0), _wp(6, 450, 0)]
    (only,) = camera_lines(gated)
    assert (only.start_seq, only.end_seq, only.trigger_distance_m) == (2, 4, 30.0)
    # hover and capture (IMAGE_START_CAPTURE at each hold): no line
    hover = [_wp(0, 0, 0), replace(_wp(1, 0, 0), param1=2.0), RawItem(seq=2, frame=2, command=2000, param3=1.0),
             _wp(3, 100, 0)]
    assert camera_lines(hover) == () and has_camera_commands(hover)
