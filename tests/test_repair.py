"""Zones from files in a mission (``zones_from``, ``--zones``) and repairing a QGroundControl plan, end to end."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcsplan.app.pipeline import plan
from gcsplan.cli import main
from gcsplan.errors import MissionFileError
from gcsplan.mission import load_mission
from tests.conftest import MISSIONS
from tests.helpers import small_mission, write_mission
from tests.test_export import Importers

REPAIR = Path(__file__).parent / "fixtures" / "repair"
ZONES = Path(__file__).parent / "fixtures" / "zones"
PLAN = REPAIR / "inspection.plan"
FLAGS = ["--min-turn-radius-m", "100", "--safety-margin-m", "30"]


def _geojson(tmp_path: Path, name: str, lat: float, lon: float, radius_m: float) -> Path:
    p = tmp_path / f"{name}.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": name, "radius_m": radius_m},
         "geometry": {"type": "Point", "coordinates": [lon, lat]}}]}), encoding="utf-8")
    return p


def test_zones_from_gives_the_same_plan_as_the_zones_typed_in(tmp_path: Path) -> None:
    typed = load_mission(write_mission(tmp_path, small_mission(), "typed.yaml"))
    (tmp_path / "z").mkdir()
    z = typed.zones[0]
    _geojson(tmp_path / "z", z.name, z.lat_deg, z.lon_deg, z.radius_m)
    from_file = load_mission(write_mission(tmp_path, small_mission(no_fly_zones=[],
                                                                   zones_from=["z/tower.geojson"]), "file.yaml"))
    assert from_file.zones == typed.zones
    a, b = plan(typed), plan(from_file)
    assert a.trajectory is not None and b.trajectory is not None
    assert a.trajectory.segments == b.trajectory.segments


def test_zones_from_and_zones_flag_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    wall = _geojson(tmp_path, "wall", 46.9995, 8.006, 120.0)
    air = tmp_path / "air.txt"
    air.write_text("AC R\nAN high\nAL FL100\nAH FL200\nV X=47:00:00 N 008:00:36 E\nDC 0.2\n\n"
                   "AC R\nAN low\nAL SFC\nAH 1000ft AGL\nV X=47:00:10 N 008:01:05 E\nDC 0.05\n", encoding="utf-8")
    mission = write_mission(tmp_path, small_mission(zones_from=["air.txt"],
                                                    export={"home_altitude_amsl_m": 400}))
    out = tmp_path / "out"
    assert main(["plan", str(mission), "-o", str(out), "--zones", str(wall), "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "left out       high (air.txt): " in text and "zones from" in text and str(wall) in text
    doc = json.loads((out / "trajectory.json").read_text())
    names = [z["name"] for z in doc["mission"]["no_fly_zones"]]
    assert names == ["tower", "low", "wall"]
    assert [f["left_out"][0]["name"] for f in doc["mission"]["zones_from"][:1]] == ["high"]
    assert all(doc["metrics"]["zone_min_clearance_m"][n] > 30.0 for n in names)
    fence = json.loads((out / "mission.plan").read_text())["geoFence"]["circles"]
    assert len(fence) == 3 and math.isclose(fence[2]["circle"]["radius"], 120.0)
    assert main(["plan", str(mission), "-o", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "## Zone files" in report and "| high |" in report and "FL100" in report


def test_a_bad_zone_file_is_one_line_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = write_mission(tmp_path, small_mission())
    bad = ZONES / "bad_radius.geojson"
    assert main(["plan", str(mission), "--zones", str(bad), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}") and err.count("\n") == 1
    with pytest.raises(MissionFileError, match=r"m\.yaml: zones_from must be a list of file names"):
        load_mission(write_mission(tmp_path, small_mission(zones_from="x.geojson")))
    # a missing file names the mission, the field and the file
    with pytest.raises(MissionFileError, match=r"m\.yaml: zones_from\[0\] names 'missing\.geojson', but there is no "
                                               r"such file \(.*missing\.geojson\); expected a zone file"):
        load_mission(write_mission(tmp_path, small_mission(zones_from=["missing.geojson"])))


def test_the_example_route_mission_reads_its_zone_files() -> None:
    m = load_mission(MISSIONS / "uav-route.yaml")
    assert len(m.via) == 2 and [f.format.value for f in m.zone_files] == ["geojson", "openair"]
    assert [o.name for f in m.zone_files for o in f.left_out] == ["ZURICH TMA (example)"]
    assert {"helipad", "prison", "mast-north", "mast-east"} <= {z.name for z in m.zones} | {p.name for p in m.polygons}


# --- repairing a QGC plan -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def repaired(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, str]]:
    out = tmp_path_factory.mktemp("repair")
    extra = _geojson(out, "extra", 47.3935, 8.6560, 60.0)
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["plan", str(PLAN), *FLAGS, "--zones", str(extra), "-o", str(out / "o")])
    assert rc == 0, buf.getvalue()
    yield out / "o", buf.getvalue()


def test_a_qgc_plan_is_repaired_with_its_fence_and_rally_points(repaired: tuple[Path, str]) -> None:
    out, text = repaired
    src = json.loads(PLAN.read_text())
    doc = json.loads((out / "mission.plan").read_text())
    fence = doc["geoFence"]
    assert fence["circles"][:1] == src["geoFence"]["circles"] and fence["polygons"] == src["geoFence"]["polygons"]
    assert len(fence["circles"]) == 2 and fence["circles"][1]["circle"]["radius"] == 60.0  # --zones appended
    assert doc["rallyPoints"] == src["rallyPoints"]
    traj = json.loads((out / "trajectory.json").read_text())
    assert traj["status"] == "solved" and len(traj["metrics"]["route_legs"]) == 4
    assert traj["metrics"]["min_clearance_m"] > 30.0
    assert "inspection.plan circle 0" in traj["metrics"]["zone_min_clearance_m"]
    # start, via points and goal are the plan's positional items; the headings follow the legs
    items = [it for it in src["mission"]["items"] if it["command"] in (16, 22)]
    m = traj["mission"]
    assert (m["start"]["lat_deg"], m["goal"]["lon_deg"]) == (items[0]["params"][4], items[-1]["params"][5])
    assert [(v["lat_deg"], v["lon_deg"]) for v in m["via"]] == [tuple(it["params"][4:6]) for it in items[1:-1]]
    assert m["altitude_m"] == 80.0
    for needle in ("original       leg 2 (mission.items[2] -> mission.items[4]) "
                   "crosses inspection.plan circle 0", "too tight", "repaired       "):
        assert needle in text
    # the non-navigation items are carried (tests/test_repair_items.py checks where), nothing is left out
    assert "not placed" not in text
    carried = [it["command"] for it in doc["mission"]["items"] if it["command"] not in (16, 17, 22)]
    assert carried == [178, 206, 183]


def test_placed_rally_points_are_kept_and_the_inputs_otherwise(repaired: tuple[Path, str], tmp_path: Path) -> None:
    """A repaired plan with rally points of its own (``export.rally: auto``) keeps them; without, it gets the
    input's; the summary row says whose."""
    from gcsplan.app.repair import carry_plan_extras, repaired_rows
    from gcsplan.mission.qgc_repair import RepairOptions, mission_from_plan

    out, text = repaired
    assert "and 2 rally point(s) (the input's)" in text
    src = json.loads(PLAN.read_text())
    written = json.loads((out / "mission.plan").read_text())
    route = mission_from_plan(PLAN, RepairOptions(min_turn_radius_m=100.0, safety_margin_m=30.0))
    placed = {"version": 2, "points": [[47.3921, 8.6532, 80.0], [47.3968, 8.6611, 80.0], [47.3990, 8.6480, 80.0]]}
    assert placed["points"] != src["rallyPoints"]["points"]
    path = tmp_path / "mission.plan"
    path.write_text(json.dumps({**written, "rallyPoints": placed}))
    doc = carry_plan_extras(path, route, route.mission)
    assert doc["rallyPoints"] == placed == json.loads(path.read_text())["rallyPoints"]
    assert doc["geoFence"]["circles"][:1] == src["geoFence"]["circles"]  # the input's fence is still carried
    (_, row), = repaired_rows(path, doc, route)
    assert row.endswith("and 3 rally point(s) (placed by gcsplan; the input's 2 not carried)")
    path.write_text(json.dumps({**written, "rallyPoints": {"version": 2, "points": []}}))
    doc = carry_plan_extras(path, route, route.mission)
    assert doc["rallyPoints"] == src["rallyPoints"] == json.loads(path.read_text())["rallyPoints"]
    (_, row), = repaired_rows(path, doc, route)
    assert row.endswith("and 2 rally point(s) (the input's)")


def test_mavsdk_imports_the_repaired_plan(repaired: tuple[Path, str]) -> None:
    out, _ = repaired
    doc = json.loads((out / "mission.plan").read_text())
    imp = Importers()
    try:
        data = imp.import_plan((out / "mission.plan").read_text())
    finally:
        imp.close()
    assert len(data.mission_items) == len(doc["mission"]["items"])
    assert len(data.rally_items) == 2
    n_fence = len(doc["geoFence"]["circles"]) + sum(len(p["polygon"]) for p in doc["geoFence"]["polygons"])
    assert len(data.geofence_items) == n_fence


@pytest.mark.parametrize(("args", "message"), [
    ([str(PLAN), "--safety-margin-m", "30"], "--min-turn-radius-m is required"),
    ([str(PLAN), "--min-turn-radius-m", "100"], "--safety-margin-m is required"),
    ([str(MISSIONS / "uav-airfield.yaml"), "--min-turn-radius-m", "100"],
     "--min-turn-radius-m applies to a QGroundControl .plan only"),
])
def test_repair_option_errors(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", *args]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_plan_with_one_positional_item_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = json.loads(PLAN.read_text())
    doc["mission"]["items"] = doc["mission"]["items"][:2]
    p = tmp_path / "one.plan"
    p.write_text(json.dumps(doc), encoding="utf-8")
    assert main(["plan", str(p), *FLAGS, "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert f"{p}: mission.items has 1 positional item(s); a route needs at least 2" in err
    with pytest.raises(SystemExit) as exc:
        main(["plan", str(p), "--min-turn-radius-m", "-5", "--safety-margin-m", "1"])
    assert exc.value.code == 2
    assert "argument --min-turn-radius-m: expected a number of metres > 0, got -5" in capsys.readouterr().err
