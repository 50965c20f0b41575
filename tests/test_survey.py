"""Fixed-wing survey repair (docs/survey.md): camera lines kept straight, ordered for R, turns clear of zones.

The public QGC sample survey (a multicopter plan, 25 m apart) and a scaled fixed-wing survey
(``tests/fixtures/survey/fixed-wing-survey.plan``: 6 lines 600 m long, 70 m apart, QGC's 40 m turnaround, an
exclusion polygon beside the field) are repaired at fixed-wing radii; the exported ``mission.waypoints`` is read
back and the simulated flight (the flight model of the export) is measured along each camera line.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcsplan.app.pipeline import PlanOutcome, plan_and_export
from gcsplan.app.repair import load_mission_input
from gcsplan.app.survey import LEAD_SCALES
from gcsplan.app.survey_order import exact_order, heuristic_order, tour_cost
from gcsplan.errors import MissionFileError
from gcsplan.export.wpl import read_wpl
from gcsplan.mission import Mission
from gcsplan.mission.qgc_repair import RepairOptions
from gcsplan.mission.survey import lines_from_polygon

FIXTURES = Path(__file__).parent / "fixtures"
SAMPLE = FIXTURES / "qgc_public" / "qgroundcontrol_sample_with_survey.plan"
FIXED_WING = FIXTURES / "survey" / "fixed-wing-survey.plan"
M_PER_DEG = 6_371_000.0 * math.pi / 180.0


def _repair(path: Path, out: Path, radius_m: float, margin_m: float) -> tuple[Mission, PlanOutcome]:
    mission = load_mission_input(path, options=RepairOptions(min_turn_radius_m=radius_m,
                                                             safety_margin_m=margin_m)).mission
    outcome = plan_and_export(mission, out, figures=False)
    assert outcome.ok, outcome.result.failure_reason
    return mission, outcome


def _local(outcome: PlanOutcome, lat: float, lon: float) -> np.ndarray:
    e, n = outcome.result.frame.to_local(lat_deg=lat, lon_deg=lon)
    return np.array([float(e), float(n)])


def _check_lines(mission: Mission, outcome: PlanOutcome, out: Path) -> dict[str, Any]:
    """The camera legs are straight mission legs with the trigger on/off at their lead-in and lead-out."""
    r = mission.aircraft.min_turn_radius_m
    doc = json.loads((out / "trajectory.json").read_text(encoding="utf-8"))
    sv = doc["survey"]
    assert sv["n_lines"] == len(mission.survey.lines) if mission.survey else False  # every line kept
    assert sorted(ln["number"] for ln in sv["lines"]) == list(range(1, sv["n_lines"] + 1))
    items = read_wpl(out / "mission.waypoints").items[1:]
    track = outcome.export.built.report.flight.track_xy_m if outcome.export else None
    assert track is not None
    ons = [i for i, it in enumerate(items) if it.command == 206 and it.param1 > 0]
    offs = [i for i, it in enumerate(items) if it.command == 206 and it.param1 == 0]
    assert len(ons) == len(offs) == sv["n_lines"]
    worst_start = 0.0
    for ln, on, off in zip(sv["lines"], ons, offs, strict=True):
        assert on < off and ln["trigger_distance_m"] == items[on].param1
        a = _local(outcome, ln["start_lat_deg"], ln["start_lon_deg"])
        b = _local(outcome, ln["end_lat_deg"], ln["end_lon_deg"])
        assert np.allclose(a, [ln["start_x_m"], ln["start_y_m"]], atol=1e-3)
        assert np.allclose(b, [ln["end_x_m"], ln["end_y_m"]], atol=1e-3)
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        nrm = np.array([-u[1], u[0]])
        before_on = next(it for it in reversed(items[:on]) if it.command == 16)
        before_off = next(it for it in reversed(items[:off]) if it.command == 16)
        p, q = (_local(outcome, w.x / 1e7, w.y / 1e7) for w in (before_on, before_off))
        # trigger on right after the waypoint at the line start, off after the one at the line end
        assert float(np.linalg.norm(p - a)) < 0.5 and float(np.linalg.norm(q - b)) < 0.5
        # and the camera segment is straight: every waypoint between them on the line
        for it in items[on:off]:
            if it.command == 16:
                w = _local(outcome, it.x / 1e7, it.y / 1e7)
                assert abs(float((w - a) @ nrm)) < 0.03 * r and -0.5 < float((w - a) @ u) < length + 0.5
        lead_in = sv["lead_in_m"]
        p_in = _local(outcome, ln["lead_in_start_lat_deg"], ln["lead_in_start_lon_deg"])
        shortened = any(t.startswith(f"line {ln['number']}:") for t in sv.get("shortened_leads", ()))
        # the full lead-in, or (said in the report) one of the shorter ones, on the line's extension
        assert min(float(np.linalg.norm(p_in - (a - scale * lead_in * u)))
                   for scale in (LEAD_SCALES if shortened else (1.0,))) < 1e-3
        if shortened:
            continue  # the aircraft may still be converging at its start (the report says so)
        # the simulated flight is settled on the line at its start: within the stated tolerance
        rel = track[:, :2] - a
        along, cross = rel @ u, rel @ nrm
        step = np.gradient(track[:, :2], axis=0)
        aligned = (step @ u) > 0.95 * np.hypot(step[:, 0], step[:, 1])  # flying the line, not a turn crossing it
        near = np.where((along >= 0.0) & (along <= length) & aligned
                        & (np.abs(cross) < 0.4 * max(sv["line_spacing_m"], r)))[0]
        worst_start = max(worst_start, abs(float(cross[near[0]])))
        assert abs(float(cross[near[0]])) < sv["settle_tolerance_m"], ln
    sv["worst_start_cross_track_m"] = worst_start
    return dict(sv)


def test_the_public_sample_survey_at_a_fixed_wing_radius(tmp_path: Path) -> None:
    mission, outcome = _repair(SAMPLE, tmp_path, 25.0, 10.0)
    sv = _check_lines(mission, outcome, tmp_path)
    assert sv["n_lines"] == 2 and sv["where"] == "mission.items[1]"
    assert [ln["trigger_distance_m"] for ln in sv["lines"]] == [25.0, 25.0]
    assert {o["name"] for o in sv["orders"]} == {"gcsplan", "alternate", "skip-2", "qgc"}
    # the start and goal are the plan's home (nothing before or after the survey)
    home = json.loads(SAMPLE.read_text(encoding="utf-8"))["mission"]["plannedHomePosition"]
    assert (mission.start.lat_deg, mission.start.lon_deg) == (home[0], home[1]) == (mission.goal.lat_deg,
                                                                                      mission.goal.lon_deg)


def test_a_fixed_wing_survey_below_2r_beside_a_zone(tmp_path: Path) -> None:
    mission, outcome = _repair(FIXED_WING, tmp_path, 100.0, 30.0)
    sv = _check_lines(mission, outcome, tmp_path)
    orders = {o["name"]: o["length_m"] for o in sv["orders"]}
    # 70 m apart at R = 100 m: the alternate order needs a loop at every turn, the Dubins order does not
    assert orders["gcsplan"] < 0.8 * orders["alternate"]
    assert orders["gcsplan"] <= min(orders["alternate"], orders["skip-2"])
    assert sv["order_method"] == "exact" and sv["line_spacing_m"] == pytest.approx(70.0, abs=0.5)
    assert 0.0 < sv["turnaround_share"] < 1.0
    assert sv["camera_length_m"] == pytest.approx(3600.0, abs=0.5)
    # the zone beside the field: the verifier passes the route and the simulated flight keeps the margin
    res = outcome.result
    assert res.verification is not None and res.verification.ok
    assert res.metrics.clearances is not None and res.metrics.clearances.min_clearance_m > 30.0
    report = outcome.export.stats if outcome.export else None
    assert report is not None
    text = json.dumps(json.loads((tmp_path / "trajectory.json").read_text())["metrics"])
    assert "fixed-wing-survey.plan polygon 0" in text


def test_a_survey_from_a_polygon_in_a_mission_yaml(tmp_path: Path) -> None:
    lat0, lon0 = 47.40, 8.55
    k = M_PER_DEG * math.cos(math.radians(lat0))
    poly = [[lat0, lon0], [lat0, lon0 + 420 / k], [lat0 + 600 / M_PER_DEG, lon0 + 420 / k],
            [lat0 + 600 / M_PER_DEG, lon0]]
    lines = lines_from_polygon([tuple(v) for v in poly], 70.0, 0.0, 25.0)  # type: ignore[misc]
    assert len(lines) == 6
    xs = sorted(round((ln.start_lon_deg - lon0) * k, 3) for ln in lines)
    assert xs == pytest.approx([35.0 + 70.0 * i for i in range(6)], abs=0.01)  # centred on the field
    assert all(abs((ln.end_lat_deg - ln.start_lat_deg) * M_PER_DEG) == pytest.approx(600.0, abs=0.01) for ln in lines)
    assert [ln.end_lat_deg > ln.start_lat_deg for ln in lines] == [True, False] * 3  # QGC's boustrophedon
    east = lines_from_polygon([tuple(v) for v in poly], 100.0, 90.0, 0.0)  # type: ignore[misc]
    assert len(east) == 6 and all(ln.on_items == () for ln in east)
    assert abs(east[0].end_lat_deg - east[0].start_lat_deg) < 1e-12
    yaml_text = f"""
name: yaml-survey
start: {{lat_deg: {lat0 - 0.006}, lon_deg: {lon0 - 0.01}, heading_deg: 45}}
goal: {{lat_deg: {lat0 - 0.006}, lon_deg: {lon0 - 0.01}, heading_deg: 225}}
altitude_m: 120
aircraft: {{min_turn_radius_m: 100, cruise_speed_m_s: 22}}
safety_margin_m: 30
survey: {{polygon: {poly}, line_spacing_m: 70, trigger_distance_m: 25}}
"""
    path = tmp_path / "s.yaml"
    path.write_text(yaml_text, encoding="utf-8")
    mission = load_mission_input(path).mission
    assert mission.survey is not None and mission.survey_route is not None and len(mission.via) == 24  # 4 a line
    out = tmp_path / "out"
    outcome = plan_and_export(mission, out, figures=False)
    assert outcome.ok, outcome.result.failure_reason
    sv = _check_lines(mission, outcome, out)
    assert sv["kind"] == "polygon" and sv["n_lines"] == 6


def _yaml(tmp_path: Path, survey: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text("start: {lat_deg: 47.39, lon_deg: 8.54, heading_deg: 0}\n"
                    "goal: {lat_deg: 47.39, lon_deg: 8.54, heading_deg: 0}\n"
                    "altitude_m: 120\naircraft: {min_turn_radius_m: 100, cruise_speed_m_s: 22}\n"
                    f"safety_margin_m: 30\nsurvey: {survey}\n", encoding="utf-8")
    return path


SQUARE = "[[47.40, 8.55], [47.40, 8.555], [47.405, 8.555], [47.405, 8.55]]"


@pytest.mark.parametrize(("survey", "message"), [
    (f"{{polygon: {SQUARE}, line_spacing_m: 0}}", r"bad\.yaml: survey\.line_spacing_m must be > 0, got 0$"),
    ("{polygon: [[47.40, 8.55], [47.405, 8.555], [47.40, 8.555], [47.405, 8.55]], line_spacing_m: 50}",
     r"bad\.yaml: survey\.polygon: edges \d and \d cross; the polygon must be simple"),
    (f"{{polygon: {SQUARE}, line_spacing_m: 5000}}", r"bad\.yaml: survey has no camera lines: no line 5000 m apart"),
    (f"{{polygon: {SQUARE}, line_spacing_m: 0.01}}", r"bad\.yaml: survey\.line_spacing_m is too small for the "
                                                      r"polygon: 0\.01 m apart, about \d+ lines cross the polygon; "
                                                      r"at most 200$"),
    (f"{{polygon: {SQUARE}, line_spacing_m: 50, angle_deg: 360}}", r"bad\.yaml: survey\.angle_deg must be < 360"),
    (f"{{polygon: {SQUARE}, spacing: 50}}", r"bad\.yaml: survey"),
])
def test_bad_survey_fields_are_one_line_errors(tmp_path: Path, survey: str, message: str) -> None:
    with pytest.raises(MissionFileError, match=message) as err:
        load_mission_input(_yaml(tmp_path, survey))
    assert "\n" not in str(err.value)


def _fixed_wing_doc() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(FIXED_WING.read_text(encoding="utf-8"))
    return doc


def test_a_line_inside_a_zone_is_an_error_naming_it(tmp_path: Path) -> None:
    doc = _fixed_wing_doc()
    line3 = [it for it in doc["mission"]["items"][1]["TransectStyleComplexItem"]["Items"] if it["command"] == 16][9]
    doc["geoFence"]["circles"] = [{"circle": {"center": line3["params"][4:6], "radius": 20}, "inclusion": False,
                                   "version": 1}]
    path = tmp_path / "zone.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(MissionFileError, match=r"zone\.plan: mission\.items\[1\] line 3 \(47\.\d+, 8\.\d+ -> "
                                               r"47\.\d+, 8\.\d+\): its camera line is inside zone zone\.plan circle 0 "
                                               r"\(-\d+\.\d m from it\); every camera line must be clear of the "
                                               r"zones by the margin \(30 m\)$"):
        load_mission_input(path, options=RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0))


def test_a_survey_without_lines_is_an_error(tmp_path: Path) -> None:
    doc = _fixed_wing_doc()
    tsc = doc["mission"]["items"][1]["TransectStyleComplexItem"]
    tsc["Items"] = [it for it in tsc["Items"] if it["command"] != 16]
    path = tmp_path / "empty.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(MissionFileError, match=r"empty\.plan: mission\.items\[1\]\.TransectStyleComplexItem\.Items has "
                                               r"no waypoints; a survey needs at least one camera line"):
        load_mission_input(path, options=RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0))


def test_the_exact_order_is_the_best_tour_and_the_heuristic_is_no_better() -> None:
    rng = np.random.default_rng(7)
    m = 5
    pts = rng.uniform(0, 1000, size=(2 * m, 2))
    first = np.hypot(*(pts - 0.0).T)
    last = np.hypot(*(pts - 500.0).T)
    between = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1]) + rng.uniform(
        0, 300, size=(2 * m, 2 * m))
    for k in range(2 * m):
        between[k, k] = between[k, k ^ 1] = np.inf
    straight = np.full(2 * m, 100.0)
    best = min(tour_cost([2 * i + d for i, d in zip(perm, dirs, strict=True)], first, between, last, straight)
               for perm in itertools.permutations(range(m)) for dirs in itertools.product((0, 1), repeat=m))
    exact = exact_order(first, between, last)
    assert sorted(k // 2 for k in exact) == list(range(m))
    assert tour_cost(exact, first, between, last, straight) == pytest.approx(best)
    heur = heuristic_order(first, between, last, straight)
    assert sorted(k // 2 for k in heur) == list(range(m))
    assert tour_cost(heur, first, between, last, straight) >= best - 1e-9
    assert heur == heuristic_order(first, between, last, straight)  # deterministic


def _lines(path: Path) -> list[tuple[float, float, float, float]]:
    m = load_mission_input(path, options=RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0)).mission
    assert m.survey is not None
    return [(ln.start_lat_deg, ln.start_lon_deg, ln.end_lat_deg, ln.end_lon_deg) for ln in m.survey.lines]


def test_lines_are_the_inner_points_and_condition_gates_count_as_line_ends(tmp_path: Path) -> None:
    doc = _fixed_wing_doc()
    stored = doc["mission"]["items"][1]["TransectStyleComplexItem"]["Items"]
    wps = [it["params"][4:6] for it in stored if it["command"] == 16]
    # QGC writes turnaround entry, line start, line end, turnaround exit: the line is the inner two
    assert _lines(FIXED_WING) == [(*wps[4 * i + 1], *wps[4 * i + 2]) for i in range(6)]
    # where the firmware has CONDITION_GATE, QGC gates the line ends instead of a waypoint (no altitude)
    for it in stored:
        if it["command"] == 16 and it["params"][4:6] in [wps[4 * i + j] for i in range(6) for j in (1, 2)]:
            it["command"], it["params"][6] = 4501, 0
    path = tmp_path / "gates.plan"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert _lines(path) == _lines(FIXED_WING)
    # the public sample (CameraTriggerInTurnAround, 10 m turnaround): its two lines and its trigger distance
    sample = load_mission_input(SAMPLE, options=RepairOptions(min_turn_radius_m=25.0, safety_margin_m=10.0)).mission
    assert sample.survey is not None and sample.survey.turnaround_m == 10.0
    assert [ln.trigger_distance_m for ln in sample.survey.lines] == [25.0, 25.0]
    assert [round(ln.start_lon_deg, 9) for ln in sample.survey.lines] == [8.546206837, 8.545764463]


def test_leads_are_shortened_where_a_zone_is_close(tmp_path: Path) -> None:
    """Seeded survey 4 of tools/make_surveys.py: line 2's full lead-in and lead-out come within the margin of a
    zone both ways; halved, one way is clear. The repair says so, instead of refusing the survey."""
    import sys

    from gcsplan.cli import main

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    from make_surveys import make_survey

    path, spec = make_survey(22, 4, tmp_path)
    out = tmp_path / "r"
    assert main(["plan", str(path), "--min-turn-radius-m", f"{spec.min_turn_radius_m:.1f}", "--safety-margin-m",
                 "30", "-o", str(out), "--no-figures", "-q"]) == 0
    sv = json.loads((out / "trajectory.json").read_text(encoding="utf-8"))["survey"]
    assert len(sv["shortened_leads"]) == 1
    assert sv["shortened_leads"][0].startswith("line 2: lead-in 166 m and lead-out 41 m (0.5 of the full ones")


def test_a_pose_facing_a_polygon_wall_is_trapped_and_the_circle_kernel_agrees() -> None:
    """The survey's trap test (``_escapes``) sees polygons, which the route's compiled one
    (:func:`gcsplan.planner.infeasible.trap_length`) does not; on circles both answer alike."""
    from gcsplan.app.survey_clearance import escapes
    from gcsplan.planner.infeasible import trap_length
    from gcsplan.planner.problem import PlanningProblem
    from gcsplan.planner.state_space import Pose2
    from gcsplan.zones import CircleZone, PolygonZone

    r, margin = 100.0, 10.0
    wall = PolygonZone(name="wall", vertices_m=((0.0, -2000.0), (500.0, -2000.0), (500.0, 2000.0), (0.0, 2000.0)))
    walls = PlanningProblem(start=Pose2(0, 0, 0), goal=Pose2(1, 0, 0), zones=(), margin_m=margin,
                            min_turn_radius_m=r, polygons=(wall,))
    # facing the wall (east) from d metres: a turn away needs R ahead, so d - margin < R is trapped
    assert not escapes(walls, Pose2(-(margin + 0.9 * r), 0.0, 0.0), r)
    assert escapes(walls, Pose2(-(margin + 1.1 * r), 0.0, 0.0), r)
    assert escapes(walls, Pose2(-(margin + 0.5 * r), 0.0, math.pi / 2), r)  # beside it, along it
    disc = CircleZone(name="disc", x_m=0.0, y_m=0.0, radius_m=400.0)
    circles = PlanningProblem(start=Pose2(0, 0, 0), goal=Pose2(1, 0, 0), zones=(disc,), margin_m=margin,
                              min_turn_radius_m=r, polygons=())
    zx, zy, zr = np.array([0.0]), np.array([0.0]), np.array([400.0 + margin])
    agree = 0
    for d, yaw in itertools.product((0.75, 0.95, 1.05, 1.3, 2.0), (0.0, 0.3, 0.8, 1.3)):
        pose = Pose2(-(400.0 + margin + d * r), 0.0, yaw)  # west of the disc, heading at it or past it
        trapped = trap_length(pose, r, zx, zy, zr, math.pi * r)[0] > 0
        agree += trapped == (not escapes(circles, pose, r))
    assert agree == 20


@pytest.mark.parametrize("k", [3, 5])
def test_seeded_surveys_with_tight_polygons_are_repaired(tmp_path: Path, k: int) -> None:
    """Seeded surveys 3 and 5 of tools/make_surveys.py (polygons past the line ends): survey 5's cheapest order
    has a turn the search cannot fly (re-ordered round it), survey 3's lead-outs end facing a polygon (trapped:
    that direction is not flown) and its first orders fly too close as simulated (the as-flown re-plan orders
    the lines again without those turns). Every line is kept, straight, triggered on the line only."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    from make_surveys import make_survey

    path, spec = make_survey(22, k, tmp_path)
    mission, outcome = _repair(path, tmp_path / "r", round(spec.min_turn_radius_m, 1), 30.0)
    sv = _check_lines(mission, outcome, tmp_path / "r")
    assert outcome.export is not None and outcome.export.stats.asflown_sim_min_clearance_m > 30.0
    assert sv["n_lines"] == _spec_lines(path)


def test_the_as_flown_re_plan_finds_a_survey_turn_and_orders_the_lines_without_it(tmp_path: Path) -> None:
    """What :func:`gcsplan.asflown.replan.export_with_replans` does when the simulated flight of a repaired survey
    comes too close on a turn: the turn is named from the point (:func:`survey_turn_at`) and the lines are ordered
    again without it (``Survey.avoid_turns``)."""
    import dataclasses
    import sys

    from gcsplan.app.pipeline import plan
    from gcsplan.app.survey import expand_survey
    from gcsplan.asflown.replan import survey_turn_at
    from gcsplan.mission.survey import unexpanded

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    from make_surveys import make_survey

    path, spec = make_survey(22, 5, tmp_path)
    mission = load_mission_input(path, options=RepairOptions(min_turn_radius_m=round(spec.min_turn_radius_m, 1),
                                                             safety_margin_m=30.0)).mission
    result = plan(mission)
    assert result.solved and result.trajectory is not None and mission.survey_route is not None
    lines = mission.survey_route.lines
    signed = [-ln.line.number if ln.reversed else ln.line.number for ln in lines]
    samples = result.trajectory.sample(1.0)

    def s_near(lat: float, lon: float) -> float:
        e, n = result.frame.to_local(lat_deg=lat, lon_deg=lon)
        return float(samples[int(np.argmin(np.hypot(samples[:, 1] - e, samples[:, 2] - n))), 0])

    def xy_at(s_m: float) -> tuple[float, float]:
        pose = result.trajectory.pose_at(s_m)
        return (pose.x_m, pose.y_m)

    starts = [s_near(ln.start_lat_deg, ln.start_lon_deg) for ln in lines]
    ends = [s_near(ln.end_lat_deg, ln.end_lon_deg) for ln in lines]
    assert survey_turn_at(result, xy_at(0.5 * starts[0])) == (0, signed[0])
    assert survey_turn_at(result, xy_at(0.5 * (starts[1] + ends[1]))) is None  # on a camera line
    assert survey_turn_at(result, xy_at(0.5 * (ends[-1] + result.trajectory.length_m))) == (signed[-1], 0)
    turns = [(signed[p], signed[p + 1]) for p in range(len(lines) - 1)]
    for p, turn in enumerate(turns):
        assert survey_turn_at(result, xy_at(0.5 * (ends[p] + starts[p + 1]))) == turn
    source = unexpanded(mission)
    assert source.survey_route is None and len(source.via) == len(mission.via) - 4 * len(lines)
    again = expand_survey(dataclasses.replace(source, survey=dataclasses.replace(source.survey, avoid_turns=(
        turns[0], (0, signed[0])))))
    assert again.survey_route is not None
    order = [-ln.line.number if ln.reversed else ln.line.number for ln in again.survey_route.lines]
    assert sorted(abs(v) for v in order) == sorted(abs(v) for v in signed)
    assert order[0] != signed[0] and turns[0] not in set(itertools.pairwise(order))


def _spec_lines(path: Path) -> int:
    doc = json.loads(path.read_text(encoding="utf-8"))
    items = next(it for it in doc["mission"]["items"] if it.get("type") == "ComplexItem")["TransectStyleComplexItem"]
    return sum(1 for it in items["Items"] if it.get("command") == 206 and it["params"][0] > 0)


def test_a_grown_polygon_holds_every_point_within_the_distance() -> None:
    """The as-flown re-plan grows a polygon by moving its edges out (:func:`gcsplan.asflown.replan.inflated_polygon`):
    the grown zone holds every point within the distance of the old one, and its corners stay sharp."""
    import shapely

    from gcsplan.app.solve import local_frame
    from gcsplan.asflown.replan import inflated_polygon
    from gcsplan.mission import NoFlyPolygon, load_mission

    m = load_mission(Path(__file__).resolve().parent.parent / "missions" / "uav-polygons.yaml")
    frame = local_frame(m)

    def local(p: NoFlyPolygon) -> shapely.Polygon:
        e, n = frame.to_local(lat_deg=np.array([v[0] for v in p.vertices_deg]),
                              lon_deg=np.array([v[1] for v in p.vertices_deg]))
        return shapely.Polygon(np.column_stack([e, n]))

    for poly in m.polygons:
        grown = inflated_polygon(m, poly, 25.0)
        assert grown.name == poly.name
        old, new = local(poly), local(grown)
        assert new.buffer(1e-6).contains(old.buffer(25.0, quad_segs=32))
        # mitred: no wider than the distance along each edge (the old edges' distance to the new outline)
        assert abs(old.exterior.hausdorff_distance(new.exterior) - 25.0) < 25.0 * 9.0
        assert len(grown.vertices_deg) <= 2 * len(poly.vertices_deg)
