"""The as-flown simulation flies the landing: the approach and NAV_LOITER_TO_ALT's spiral (docs/landing.md).

The model is checked against two ArduPlane SITL landings recorded as data (``tests/data/landing_sitl_*.json``,
made by ``tests/data/make_landing_fixtures.py``; how they were flown is in its docstring): the modelled track
from where the FAF item became active to the touchdown against the flown one.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.asflown.landing_flight import LandingItems, simulate_landing
from gcsplan.flight.model import FlownLoiter, default_tracking_model
from gcsplan.mavlink.landing import MAV_CMD_NAV_LAND
from gcsplan.mission.landing import RATE_FRACTION

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).resolve().parent.parent
LOITER_TO_ALT = 31


def _fixture(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((DATA / name).read_text())
    return doc


def _modelled(fx: dict[str, Any]) -> tuple[np.ndarray, int]:
    """The model's track from the fixture's start state (the stored items, the SITL plane's model)."""
    it = fx["items"]
    model = default_tracking_model("ardupilot", min_turn_radius_m=150.0, cruise_speed_m_s=22.0)
    faf = tuple(it["faf"])
    td = tuple(it["touchdown"])
    spiral = None
    descent = 0.0
    if it["faf_command"] == LOITER_TO_ALT:
        spiral = FlownLoiter(x_m=faf[0], y_m=faf[1], radius_m=abs(it["faf_p2"]), planned_radius_m=150.0,
                             ccw=it["faf_p2"] < 0)
        descent = (it["prev_alt_m"] - it["faf_alt_m"]) / (RATE_FRACTION * 5.0 / 22.0)
    yaw = math.atan2(td[1] - it["settle"][1], td[0] - it["settle"][0])
    items = LandingItems(faf_xy_m=faf if spiral is None else (it["settle"][0] - 300.0 * math.cos(yaw),
                                                                it["settle"][1] - 300.0 * math.sin(yaw)),
                         faf_acceptance_m=it["faf_p2"] if spiral is None else 0.0, spiral=spiral,
                         spiral_descent_m=descent, settle_xy_m=tuple(it["settle"]), settle_acceptance_m=it["settle_p2"],
                         touchdown_xy_m=td, runway_yaw_rad=yaw)
    st = fx["start"]
    flight, faf_k = simulate_landing([], start_xy_yaw=(st["xy_m"][0], st["xy_m"][1], st["course_rad"]), model=model,
                                     items=items, path_length_m=0.0, min_turn_radius_m=150.0,
                                     prev_xy_m=tuple(it["prev"]), start_roll_deg=st["roll_deg"])
    return flight.track_xy_m, faf_k


def _distance_to_polyline(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    a, b = line[:-1], line[1:]
    ab = b - a
    out = np.full(p.shape[0], np.inf)
    for i in range(p.shape[0]):
        t = np.clip(((p[i] - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0.0, 1.0)
        out[i] = float(np.hypot(*(a + t[:, None] * ab - p[i]).T).min())
    return out


def compare(name: str) -> dict[str, float]:
    """Flown (SITL) against modelled: the distance of each flown sample from the FAF to the touchdown to the
    modelled track (max, RMS) and the heading where each leaves the FAF item."""
    fx = _fixture(name)
    flown = np.array(fx["track"]["xy_m"])
    seq = np.array(fx["track"]["seq"])
    model_xy, faf_k = _modelled(fx)
    # the FAF left: the first flown sample on the next item, and the modelled step it was left at
    k_f = int(np.nonzero(seq > fx["faf_seq"])[0][0])
    after = flown[k_f:]  # from the FAF to the touchdown
    d = _distance_to_polyline(after, model_xy)
    hf = math.degrees(math.atan2(*(flown[k_f + 1] - flown[k_f - 1])[::-1]))
    hm = math.degrees(math.atan2(*(model_xy[faf_k + 5] - model_xy[faf_k - 5])[::-1]))
    whole = _distance_to_polyline(flown, model_xy)
    it = fx["items"]
    runway = math.degrees(math.atan2(it["touchdown"][1] - it["settle"][1], it["touchdown"][0] - it["settle"][0]))
    return {"max_m": float(d.max()), "rms_m": float(np.sqrt((d * d).mean())), "faf_heading_flown_deg": hf,
            "faf_heading_model_deg": hm, "faf_off_runway_flown_deg": (hf - runway + 180.0) % 360.0 - 180.0,
            "faf_off_runway_model_deg": (hm - runway + 180.0) % 360.0 - 180.0, "whole_max_m": float(whole.max()),
            "whole_rms_m": float(np.sqrt((whole * whole).mean()))}


def test_model_flies_the_recorded_approach() -> None:
    """ArduPlane SITL's approach of missions/uav-landing.yaml (NAV_WAYPOINT at the FAF): the model stays within
    a few metres of it from the FAF to the touchdown."""
    c = compare("landing_sitl_uav.json")
    assert c["max_m"] < 3.0, c
    assert c["rms_m"] < 1.5, c
    assert abs(c["faf_heading_flown_deg"] - c["faf_heading_model_deg"]) < 3.0, c


def test_model_flies_the_recorded_spiral() -> None:
    """ArduPlane SITL's NAV_LOITER_TO_ALT spiral (tests/data/landing_spiral.yaml) and the approach after it."""
    c = compare("landing_sitl_spiral.json")
    assert c["whole_max_m"] < 15.0, c
    assert c["max_m"] < 6.0, c
    assert abs(c["faf_heading_flown_deg"] - c["faf_heading_model_deg"]) < 5.0, c


def _built(path: Path, profile: str = "ardupilot") -> Any:
    from gcsplan.app.pipeline import plan_in_memory
    from gcsplan.mission import load_mission

    mem = plan_in_memory(load_mission(path), profile)
    assert mem.export is not None, (mem.result.status, mem.result.failure_reason, mem.error)
    return mem.export.built


def test_the_simulated_flight_continues_to_the_touchdown() -> None:
    """missions/uav-landing.yaml: the as-flown flight goes on past the FAF on the runway line to the touchdown;
    its clearance covers the approach (the mast beside it is the approach's nearest zone), the alignment is
    measured at the FAF, the glide start and the touchdown, and it is in the export's notes."""
    built = _built(REPO / "missions" / "uav-landing.yaml")
    fl = built.report.flight
    ld = fl.landing
    assert ld is not None and ld.touched_down and ld.aligned
    assert built.package.items[-1].command == MAV_CMD_NAV_LAND
    assert [a.at for a in ld.alignment] == ["FAF", "glide start", "touchdown"]
    glide, td = ld.at("glide start"), ld.at("touchdown")
    assert glide is not None and td is not None
    assert abs(glide.cross_track_m) < 3.0 and abs(glide.heading_error_deg) < 1.0
    assert abs(td.cross_track_m) < 0.5 and abs(td.heading_error_deg) < 0.5
    # the track ends at the touchdown, on the runway line
    tdx, tdy = built.landing.touchdown_xy_m
    assert math.dist(fl.track_xy_m[-1], (tdx, tdy)) < 1.0
    assert ld.min_clearance_zone == "approach-mast" and 280.0 < ld.min_clearance_m < 310.0  # SITL: 295.8 m
    assert fl.min_clearance_m <= ld.min_clearance_m and fl.loiter_min_clearance_m == ld.min_clearance_m
    assert any(w.startswith("landing as flown (simulated") for w in built.warnings)


def test_the_spiral_is_flown_and_left_on_the_heading_to_the_glide_start() -> None:
    """tests/data/landing_spiral.yaml: NAV_LOITER_TO_ALT's circle is flown until the descent is done and left where
    the course points at the glide start: 1.15 turns (the profile's 0.1 turns of descent, then the rest of the
    circle to the heading; ArduPlane SITL flew about 1.1, tests/data/landing_sitl_spiral.json)."""
    built = _built(DATA / "landing_spiral.yaml")
    ld = built.report.flight.landing
    assert ld is not None and ld.touched_down and ld.aligned
    assert built.landing.profile.spiral_length_m > 0
    assert 1.0 < ld.spiral_turns < 1.3
    assert ld.alignment[0].at == "spiral exit"
    # the flown circle is R x EAS2TAS^2 (158 m) and the loiter law's offset: 164 m (SITL: 159-163 m), outside the
    # planned 150 m one; the clearance sees the flown circle
    lta = next(it for it in built.package.items if it.command == LOITER_TO_ALT)
    assert lta.param2 == -150.0
    faf = built.landing.faf
    side = 1.0  # counter-clockwise (param2 < 0): the centre left of the runway heading
    cx, cy = faf.x_m - side * 150.0 * math.sin(faf.yaw_rad), faf.y_m + side * 150.0 * math.cos(faf.yaw_rad)
    part = built.report.flight.track_xy_m[ld.start_index:ld.faf_index]
    r = np.hypot(part[:, 0] - cx, part[:, 1] - cy)[part.shape[0] // 2:]
    assert float(r.min()) > 158.0 and float(r.max()) < 168.0


def test_a_spiral_too_close_to_a_zone_is_infeasible_as_flown_naming_it(tmp_path: Path) -> None:
    """Zones 52 m outside the planned spiral circle on either side of the FAF (the load-time check and the landing
    verifier's re-entry circles pass): the flown circle (R x EAS2TAS^2 and its overshoot) comes within 38 m of
    one, the construction refuses, the re-plan cannot help and the outcome names the zone."""
    from gcsplan.app.pipeline import plan_in_memory
    from gcsplan.mission import load_mission
    from gcsplan.planner.problem import PlanStatus

    text = (DATA / "landing_spiral.yaml").read_text()
    shed = "  - {name: north-shed, lat_deg: 47.4030, lon_deg: 8.5600, radius_m: 60}\n"
    assert shed in text
    path = tmp_path / "blocked.yaml"
    path.write_text(text.replace(shed, "  - {name: zn, lat_deg: 47.4013354, lon_deg: 8.5589285, radius_m: 30}\n"
                                       "  - {name: zs, lat_deg: 47.3944646, lon_deg: 8.5589285, radius_m: 30}\n"))
    mem = plan_in_memory(load_mission(path))
    assert mem.result.status == PlanStatus.INFEASIBLE_AS_FLOWN
    reason = mem.result.failure_reason or ""
    assert "on the landing spiral or approach" in reason and ("'zn'" in reason or "'zs'" in reason), reason


def test_missions_without_landing_keep_their_closing_loiter() -> None:
    """A mission without ``landing:`` flies its closing loiter as before and has no landing report."""
    built = _built(REPO / "missions" / "uav-airfield.yaml")
    assert built.report.flight.landing is None and built.landing is None


def test_a_late_alignment_is_measured() -> None:
    """The model flown onto a short settling segment from 30 deg off: not aligned by the glide start."""
    from gcsplan.asflown.landing_flight import ALIGNED_CROSS_TRACK_PER_RADIUS, ALIGNED_HEADING_DEG, _alignment

    model = default_tracking_model("ardupilot", min_turn_radius_m=150.0, cruise_speed_m_s=22.0)
    items = LandingItems(faf_xy_m=(0.0, 0.0), faf_acceptance_m=1.0, spiral=None, spiral_descent_m=0.0,
                         settle_xy_m=(60.0, 0.0), settle_acceptance_m=0.0, touchdown_xy_m=(400.0, 0.0),
                         runway_yaw_rad=0.0)
    yaw = math.radians(30.0)
    flight, faf_k = simulate_landing([], start_xy_yaw=(-300.0 * math.cos(yaw), -300.0 * math.sin(yaw), yaw),
                                     model=model, items=items, path_length_m=300.0, min_turn_radius_m=150.0)
    assert faf_k > 0 and flight.goal_index > 0
    glide = _alignment("glide start", int(np.nonzero(flight.active_index >= 2)[0][0]), flight, items)
    assert (abs(glide.cross_track_m) > ALIGNED_CROSS_TRACK_PER_RADIUS * 150.0
            or abs(glide.heading_error_deg) > ALIGNED_HEADING_DEG), glide
    assert glide.cross_track_m < -10.0  # still left of the centre line, coming in from the left


def test_the_report_shows_the_approach_as_flown() -> None:
    """The report's landing table: the alignment rows of the ``as_flown`` part of the ``landing`` block."""
    from gcsplan.app.pipeline import plan_in_memory
    from gcsplan.mission import load_mission
    from gcsplan.report.landing_section import landing_section

    mem = plan_in_memory(load_mission(REPO / "missions" / "uav-landing.yaml"))
    assert mem.export is not None
    doc = mem.document()
    ld = mem.export.built.report.flight.landing
    assert ld is not None
    assert doc["landing"]["as_flown"] == ld.as_json()  # trajectory.json carries it
    plain = dict(doc)
    plain["landing"] = {k: v for k, v in doc["landing"].items() if k != "as_flown"}
    assert "as flown" not in "\n".join(landing_section(plain))
    text = "\n".join(landing_section(json.loads(json.dumps(doc))))
    assert "| as flown at the glide start |" in text and "aligned by the glide start" in text
    assert "(approach-mast)" in text


def test_the_spiral_turns_the_way_that_keeps_the_margin_as_flown(tmp_path: Path) -> None:
    """One zone 52 m outside the planned circle north of the FAF: the spiral turns clockwise, on the south side."""
    from gcsplan.app.pipeline import plan_in_memory
    from gcsplan.mission import load_mission

    text = (DATA / "landing_spiral.yaml").read_text()
    path = tmp_path / "north.yaml"
    path.write_text(text.replace("{name: north-shed, lat_deg: 47.4030, lon_deg: 8.5600, radius_m: 60}",
                                 "{name: zn, lat_deg: 47.4013354, lon_deg: 8.5589285, radius_m: 30}"))
    mem = plan_in_memory(load_mission(path))
    assert mem.export is not None, mem.result.failure_reason
    built = mem.export.built
    lta = next(it for it in built.package.items if it.command == LOITER_TO_ALT)
    assert lta.param2 == 150.0  # clockwise
    ld = built.report.flight.landing
    assert ld is not None and ld.min_clearance_zone == "zn" and ld.min_clearance_m > 300.0


def test_trajectory_json_carries_the_landing_as_flown(tmp_path: Path) -> None:
    """``gcsplan plan`` writes the simulated approach into ``trajectory.json``'s ``landing.as_flown``."""
    from gcsplan.cli import main

    assert main(["-q", "plan", str(Path(__file__).resolve().parents[1] / "missions" / "uav-landing.yaml"),
                 "-o", str(tmp_path)]) == 0
    flown = json.loads((tmp_path / "trajectory.json").read_text(encoding="utf-8"))["landing"]["as_flown"]
    assert flown["touched_down"] and flown["aligned"]
    by = {a["at"]: a for a in flown["alignment"]}
    assert abs(by["touchdown"]["cross_track_m"]) < 2.0 and abs(by["touchdown"]["heading_error_deg"]) < 2.0
    assert flown["min_clearance_m"] >= 50.0
