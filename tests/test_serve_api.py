"""``gcsplan serve``'s JSON API without a browser: plans, errors, exports read back, uploads, drops, tiles, load."""

from __future__ import annotations

import copy
import json
import sqlite3
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")  # starlette.testclient

from starlette.testclient import TestClient

from gcsplan.app.live import live_plan
from gcsplan.app.pipeline import plan_and_export
from gcsplan.errors import MissionFileError
from gcsplan.export.qgc_plan import loads_plan
from gcsplan.export.wpl import loads_wpl
from gcsplan.mission import load_mission, parse_mission
from gcsplan.serve.documents import document_of_file
from gcsplan.serve.server import Planner, ServeConfig, StalePlanError, create_app

REPO = Path(__file__).resolve().parent.parent
AIRFIELD = REPO / "missions" / "uav-airfield.yaml"
sys.path.insert(0, str(REPO / "tools"))


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return document_of_file(AIRFIELD)


@pytest.fixture(scope="module")
def client(doc: dict[str, Any]) -> TestClient:
    with TestClient(create_app(ServeConfig(document=doc, source="missions/uav-airfield.yaml"))) as c:
        yield c


def test_plan_answers_status_metrics_outputs_and_items(client: TestClient, doc: dict[str, Any]) -> None:
    r = client.post("/api/plan", json=doc)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "solved" and body["solved"] and body["exported"] and body["error"] == ""
    expected = live_plan(load_mission(AIRFIELD))
    assert body["items"] == list(expected.items)  # the MAVLink items the export writes
    assert body["items"][1]["command_name"] == "MAV_CMD_NAV_WAYPOINT"
    m = body["metrics"]
    assert m["min_clearance_m"] >= m["margin_m"] and m["min_clearance_zone"] == "airfield-approach"
    assert m["length_m"] == pytest.approx(expected.result.trajectory.length_m)
    points = {f["properties"]["seq"]: f["geometry"]["coordinates"] for f in body["geojson"]["features"]
              if "seq" in f["properties"]}  # the items as trajectory.geojson places them: [lon, lat]
    placed = [v for it in body["items"] for v in (it["lon_deg"], it["lat_deg"])]
    assert placed == pytest.approx([v for i in sorted(points) for v in points[i]], abs=1e-7)
    kinds = {f["properties"]["kind"] for f in body["geojson"]["features"]}
    assert {"path", "simulated_flight", "waypoint", "no_fly_zone", "margin", "final_loiter"} <= kinds
    assert len(body["trajectory"]) > 100 and len(body["flown"]) > 100
    assert ("status", "solved (verified)") in [tuple(row) for row in body["summary"]]
    lite = client.post("/api/plan?geojson=lite", json=doc).json()
    assert {f["properties"]["kind"] for f in lite["geojson"]["features"]} <= {"final_loiter", "margin",
                                                                              "no_fly_zone", "start", "goal"}


def test_a_bad_mission_is_422_with_the_loaders_message(client: TestClient, doc: dict[str, Any], tmp_path: Path
                                                        ) -> None:
    bad = copy.deepcopy(doc)
    bad["no_fly_zones"][2]["radius_m"] = -3
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps(bad))  # JSON is YAML: the file path's loader gives the reference message
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    r = client.post("/api/plan", params={"source": str(path)}, json=bad)
    assert r.status_code == 422
    assert r.json() == {"error": str(info.value)}
    assert str(info.value).endswith("no_fly_zones[2].radius_m must be > 0, got -3")


@pytest.mark.parametrize(("body", "status", "words"), [
    (b"not json", 400, "not JSON"),
    (b"[1, 2]", 422, "must be a mission"),
    (b'{"start": 1}', 422, "is required"),
    (b'{"zones_from": ["x.geojson"], "start": {}}', 422, "zones_from is not read over the API"),
])
def test_bad_requests_are_4xx_json(client: TestClient, body: bytes, status: int, words: str) -> None:
    r = client.post("/api/plan", content=body)
    assert r.status_code == status and words in r.json()["error"]
    assert "Traceback" not in r.text


def test_unknown_routes_and_options_are_json(client: TestClient, doc: dict[str, Any]) -> None:
    assert client.get("/api/nope").status_code == 404 and "error" in client.get("/api/nope").json()
    r = client.post("/api/plan?autopilot=apm", json=doc)
    assert r.status_code == 422 and "autopilot must be one of ardupilot, px4, generic" in r.json()["error"]
    r = client.post("/api/export/kml", json=doc)
    assert r.status_code == 404 and "expected one of plan, waypoints, geojson, yaml" in r.json()["error"]
    assert client.get("/api/plan").status_code == 405


def test_exports_are_the_bytes_gcsplan_plan_writes(client: TestClient, doc: dict[str, Any], tmp_path: Path) -> None:
    outcome = plan_and_export(load_mission(AIRFIELD), tmp_path, figures=False)
    assert outcome.ok
    for kind, name in (("plan", "mission.plan"), ("waypoints", "mission.waypoints"), ("geojson", "trajectory.geojson")):
        r = client.post(f"/api/export/{kind}", json=doc)
        assert r.status_code == 200
        assert r.headers["content-disposition"] == f'attachment; filename="{name}"'
        assert r.content == (tmp_path / name).read_bytes(), name
    pkg = loads_plan(client.post("/api/export/plan", json=doc).text)
    assert [(i.command, i.x, i.y) for i in pkg.items] == [(i.command, i.x, i.y) for i in outcome.export.package.items]
    wpl = loads_wpl(client.post("/api/export/waypoints", json=doc).text)
    assert len(wpl.items) == len(pkg.items)


def test_the_yaml_export_loads_as_the_same_mission(client: TestClient, doc: dict[str, Any], tmp_path: Path) -> None:
    r = client.post("/api/export/yaml", json=doc)
    assert r.status_code == 200 and r.headers["content-disposition"] == 'attachment; filename="uav-airfield.yaml"'
    path = tmp_path / "uav-airfield.yaml"
    path.write_bytes(r.content)
    again, first = load_mission(path), load_mission(AIRFIELD)
    assert (again.start, again.goal, again.zones) == (first.start, first.goal, first.zones)
    assert again.planner == first.planner


def test_a_failed_plan_has_the_command_lines_message_and_no_files(client: TestClient, doc: dict[str, Any]) -> None:
    boxed = copy.deepcopy(doc)  # the goal inside a zone
    boxed["no_fly_zones"].append({"name": "lid", "lat_deg": doc["goal"]["lat_deg"], "lon_deg": doc["goal"]["lon_deg"],
                                  "radius_m": 400})
    body = client.post("/api/plan", json=boxed).json()
    assert not body["solved"] and body["geojson"] is None
    assert body["error"] == f"uav-airfield: {body['status']}: " + body["error"].split(": ", 2)[2]
    assert "lid" in body["error"]
    r = client.post("/api/export/plan", json=boxed)
    assert r.status_code == 409 and r.json()["error"] == body["error"]


def test_the_command_says_what_is_wrong_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from gcsplan.cli import main

    assert main(["serve", str(tmp_path / "none.yaml"), "--port", "0"]) == 1
    assert capsys.readouterr().err == f"error: {tmp_path / 'none.yaml'}: no such file\n"
    with pytest.raises(SystemExit) as info:
        main(["serve", "--port", "70000"])
    assert info.value.code == 2
    assert "must be a port number in 0..65535" in capsys.readouterr().err


def test_a_mission_without_zones_has_no_clearance_point(client: TestClient, doc: dict[str, Any]) -> None:
    body = client.post("/api/plan", json={**doc, "no_fly_zones": []}).json()
    assert body["solved"] and body["metrics"]["min_clearance_m"] is None  # inf: JSON has none
    assert body["metrics"]["min_clearance_lat_deg"] is None and body["metrics"]["min_clearance_zone"] == ""


def test_upload_is_refused_without_connect(client: TestClient, doc: dict[str, Any]) -> None:
    r = client.post("/api/upload", json=doc)
    assert r.status_code == 403 and "gcsplan serve --connect URL" in r.json()["error"]


def test_upload_with_connect_reads_back(doc: dict[str, Any]) -> None:
    from gcsplan.testvehicle import start_sim_vehicle_in_thread

    with start_sim_vehicle_in_thread("ardupilot") as url, \
            TestClient(create_app(ServeConfig(document=doc, connect=url))) as c:
        assert c.get("/api/config").json()["upload"] is True
        r = c.post("/api/upload", json=doc)
        assert r.status_code == 200, r.text
        body = r.json()
        expected = live_plan(load_mission(AIRFIELD))
        assert body["ok"] and body["mission_items"] == len(expected.items) and body["url"] == url
        assert "match" in body["readback"]


def test_a_dropped_zone_file_becomes_zones(client: TestClient) -> None:
    data = (REPO / "missions" / "uav-route-zones.geojson").read_bytes()
    r = client.post("/api/drop", params=[("name", "zones.geojson"), ("taken", "helipad")], content=data)
    assert r.status_code == 200
    body = r.json()
    assert body["kind"] == "zones" and body["zones"]
    names = [z["name"] for z in body["zones"]]
    assert "helipad" not in names and "helipad (2)" in names  # renamed as --zones renames it
    assert any("already used" in n and n.startswith("zones.geojson") for n in body["notes"])
    r = client.post("/api/drop", params={"name": "air.txt"},
                    content=(REPO / "missions" / "uav-route-airspace.txt").read_bytes())
    assert r.status_code == 200 and r.json()["zones"]


def test_a_bad_zone_file_names_the_dropped_file(client: TestClient) -> None:
    r = client.post("/api/drop", params={"name": "broken.geojson"}, content=b'{"type": "FeatureCollection"')
    assert r.status_code == 422
    assert r.json()["error"].startswith("broken.geojson: ") and "/tmp" not in r.json()["error"]


def test_a_dropped_mission_yaml_and_plan(client: TestClient, doc: dict[str, Any]) -> None:
    r = client.post("/api/drop", params={"name": "uav-polygons.yaml"},
                    content=(REPO / "missions" / "uav-polygons.yaml").read_bytes())
    assert r.status_code == 200 and r.json()["kind"] == "mission"
    assert parse_mission(r.json()["document"], "x.yaml").polygons
    plan = client.post("/api/export/plan", json=doc).content
    q = {"name": "mine.plan", "min_turn_radius_m": 150, "safety_margin_m": 50, "cruise_speed_m_s": 22}
    r = client.post("/api/drop", params=q, content=plan)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["kind"] == "mission" and body["document"]["via"]
    assert client.post("/api/plan", json=body["document"]).json()["solved"]
    r = client.post("/api/drop", params={"name": "mine.plan"}, content=plan)  # no turn radius: its fence as zones
    assert r.status_code == 200 and r.json()["kind"] == "zones" and len(r.json()["zones"]) == len(doc["no_fly_zones"])
    r = client.post("/api/drop", params={"name": "mine.waypoints"}, content=b"QGC WPL 110\n")
    assert r.status_code == 422 and r.json()["error"].startswith("mine.waypoints: ")


def test_mbtiles_are_served_as_xyz(doc: dict[str, Any], tmp_path: Path) -> None:
    path = tmp_path / "area.mbtiles"
    png = b"\x89PNG\r\n\x1a\n" + b"tile-3-4-2"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE metadata (name text, value text)")
        db.execute("CREATE TABLE tiles (zoom_level integer, tile_column integer, tile_row integer, tile_data blob)")
        db.executemany("INSERT INTO metadata VALUES (?, ?)", [("format", "png"), ("attribution", "test tiles")])
        db.execute("INSERT INTO tiles VALUES (3, 4, ?, ?)", ((1 << 3) - 1 - 2, png))  # TMS row of XYZ y=2
    with TestClient(create_app(ServeConfig(document=doc, tiles_file=str(path)))) as c:
        cfg = c.get("/api/config").json()
        assert cfg["tiles_url"] == "/tiles/{z}/{x}/{y}" and cfg["tiles_attribution"] == "test tiles"
        r = c.get("/tiles/3/4/2")
        assert r.status_code == 200 and r.content == png and r.headers["content-type"] == "image/png"
        assert c.get("/tiles/3/4/3").status_code == 404


def test_a_stale_plan_is_discarded(doc: dict[str, Any]) -> None:
    planner = Planner(workers=1)
    planner.note_edit("page", 5)
    with pytest.raises(StalePlanError):
        planner.plan_sync(doc, "m.yaml", "ardupilot", "page", 4)
    assert planner.discarded == 1 and planner.planned == 0  # not even started
    with TestClient(create_app(ServeConfig(document=doc))) as c:
        head = {"X-Gcsplan-Client": "tab", "X-Gcsplan-Seq": "7"}
        assert c.post("/api/plan", json=doc, headers=head).status_code == 200
        r = c.post("/api/plan", json={**doc, "name": "older"}, headers={**head, "X-Gcsplan-Seq": "6"})
        assert r.status_code == 409 and r.json()["stale"] is True


def test_a_later_edit_cancels_the_running_search(doc: dict[str, Any]) -> None:
    from gcsplan.planner._kernels.lattice import PR_CANCEL
    from gcsplan.planner.problem import SearchProgress

    cancelled = SearchProgress()
    cancelled.cancel()
    stopped = live_plan(load_mission(AIRFIELD), progress=cancelled)
    assert stopped.status == "cancelled" and not stopped.exported
    assert stopped.error.startswith("uav-airfield: cancelled: the search was stopped after")
    planner = Planner(workers=1)
    outcome: list[BaseException] = []
    moved = {**doc, "goal": {**doc["goal"], "lat_deg": doc["goal"]["lat_deg"] + 0.002}}  # not a cached plan
    worker = threading.Thread(target=lambda: outcome.extend(_raised(planner.plan_sync, moved, "m.yaml", "ardupilot",
                                                                    "page", 1)))
    worker.start()
    while not planner._running and worker.is_alive():
        threading.Event().wait(0.001)
    running = dict(planner._running)
    planner.note_edit("page", 2)
    worker.join(30)
    assert running, "the plan ran without registering its search"
    assert all(p.array[PR_CANCEL] == 1.0 for p in running.values())  # its search was asked to stop
    assert len(outcome) == 1 and isinstance(outcome[0], StalePlanError)
    assert planner.planned == 0 and planner.discarded == 1 and not planner._running  # nothing kept


def _raised(fn: Any, *args: Any) -> list[BaseException]:
    try:
        fn(*args)
    except BaseException as exc:
        return [exc]
    return []


def test_concurrent_plans_each_get_their_own_answer(doc: dict[str, Any]) -> None:
    import uvicorn
    from bench_serve import run_load, scenes, wrong_answers

    docs = scenes(10, 7)
    server = uvicorn.Server(uvicorn.Config(create_app(ServeConfig(document=doc)), host="127.0.0.1", port=0,
                                           log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        while not server.started:
            threading.Event().wait(0.02)
        port = server.servers[0].sockets[0].getsockname()[1]
        res = run_load(f"http://127.0.0.1:{port}/", docs)
    finally:
        server.should_exit = True
        thread.join(10)
    assert wrong_answers(docs, res.answers) == []
    assert len({b["name"] for _, b in res.answers}) == 10
    assert res.health_s and max(res.health_s) < 2.0  # the event loop kept answering while 10 plans ran
