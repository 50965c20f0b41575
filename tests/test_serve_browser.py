"""``gcsplan serve`` in a real browser: headless Chromium (the system's) driven by Playwright.

One server (``gcsplan serve`` as a subprocess, on a port the OS picks) and one page for the module; the tests
run in order on that page: the map, a drag of the goal, zones added, resized and dropped, a download read back,
an error shown. Skipped when Playwright or chromium (``$GCSPLAN_CHROMIUM`` or PATH) is not there.
The drag-to-plan time is recorded (``record_property``), not asserted: ``tools/bench_serve.py`` measures it.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.errors import MissionFileError
from gcsplan.export.qgc_plan import read_plan
from gcsplan.mission import load_mission, parse_mission

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
from bench_serve import CHROMIUM_ARGS, chromium_path, drag_goal, open_page, serve_process  # noqa: E402

SOURCE = "missions/uav-airfield.yaml"


@pytest.fixture(scope="module")
def page() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (the test extra)")
    exe = chromium_path()
    if exe is None:
        pytest.skip("no chromium: set GCSPLAN_CHROMIUM or install chromium (apt-get install chromium)")
    # a tile source that answers 404 to every tile (this server's /tiles without --tiles): the graticule must follow
    with serve_process(SOURCE, "--tiles-url", "/tiles/{z}/{x}/{y}") as url, sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            yield open_page(browser, url)
        finally:
            browser.close()


def _state(page: Any, expr: str) -> Any:
    return page.evaluate(f"window.gcsplan.{expr}")


def _wait_plan(page: Any, count: int) -> None:
    page.wait_for_function(f"window.gcsplan.planCount > {count} && !window.gcsplan.inFlight", timeout=30_000)


def test_the_map_shows_zones_margins_path_waypoints_and_track(page: Any) -> None:
    assert page.locator("path.zone").count() == 5
    assert page.locator("path.margin-ring").count() == 5
    assert page.locator("path.plan-path").count() == 1
    assert page.locator("path.flown-track").count() == 1
    assert page.locator("path.min-clearance").count() == 1
    placed = _state(page, "lastPlan.items.filter(i => i.lat_deg !== 0 || i.lon_deg !== 0).length")
    assert placed > 20 and page.locator("path.waypoint").count() == placed  # every item with a position
    first, start = _state(page, "lastPlan.items[1]"), _state(page, "doc.start")
    assert (first["lat_deg"], first["lon_deg"]) == pytest.approx((start["lat_deg"], start["lon_deg"]), abs=1e-3)
    assert page.locator(".pose-start").count() == 1 and page.locator(".heading-goal").count() == 1
    assert page.locator("#wind").inner_text() == "no wind"
    assert "solved (verified)" in page.locator("#summary").inner_text()
    assert page.locator("#status").inner_text() == "solved"
    page.wait_for_function("window.gcsplan.baseMap === 'graticule'", timeout=10_000)  # the tiles failed
    assert _state(page, "tileErrors") >= 2 and _state(page, "tileLoads") == 0
    assert page.locator("#error").is_hidden()


def test_dragging_the_goal_changes_the_route(page: Any, record_property: Any) -> None:
    before = _state(page, "lastPlan.trajectory")
    goal0 = _state(page, "doc.goal")
    ms = drag_goal(page, -60, 40)
    record_property("drag_to_plan_ms", round(ms, 1))
    print(f"drag-to-plan {ms:.0f} ms")
    goal1 = _state(page, "doc.goal")
    after = _state(page, "lastPlan.trajectory")
    assert goal1["lat_deg"] < goal0["lat_deg"] and goal1["lon_deg"] < goal0["lon_deg"]
    assert after != before
    assert after[-1] == pytest.approx([goal1["lat_deg"], goal1["lon_deg"]], abs=2e-4)  # ends at the moved goal
    assert _state(page, "lastPlan.solved")
    heading0 = _state(page, "doc.start.heading_deg")
    handle = page.locator(".heading-start").bounding_box()
    x, y = handle["x"] + handle["width"] / 2, handle["y"] + handle["height"] / 2
    count = _state(page, "planCount")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y + 30, steps=3)  # round the start point, clockwise
    page.mouse.up()
    _wait_plan(page, count)
    heading1 = _state(page, "doc.start.heading_deg")
    assert 20 < (heading1 - heading0) % 360 < 120
    assert _state(page, "lastPlan.trajectory")[1] != after[1]  # the path leaves the start on the new heading


def test_zones_are_added_resized_and_deleted(page: Any) -> None:
    n = _state(page, "doc.no_fly_zones.length")
    count = _state(page, "planCount")
    page.click("#add-zone")
    box = page.locator("#map").bounding_box()
    page.mouse.click(box["x"] + 230, box["y"] + 50)  # top left, away from the route and the map controls
    _wait_plan(page, count)
    assert _state(page, "doc.no_fly_zones.length") == n + 1 and page.locator("path.zone").count() == n + 1
    r0 = _state(page, f"doc.no_fly_zones[{n}].radius_m")
    handle = page.locator(".zone-radius").bounding_box()
    x, y = handle["x"] + handle["width"] / 2, handle["y"] + handle["height"] / 2
    count = _state(page, "planCount")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 25, y, steps=3)
    page.mouse.up()
    _wait_plan(page, count)
    assert _state(page, f"doc.no_fly_zones[{n}].radius_m") > r0
    count = _state(page, "planCount")
    page.click("#delete-zone")
    _wait_plan(page, count)
    assert _state(page, "doc.no_fly_zones.length") == n


def _drop(page: Any, name: str, text: str) -> None:
    dt = page.evaluate_handle("""([name, text]) => {
        const dt = new DataTransfer();
        dt.items.add(new File([text], name, { type: "application/octet-stream" }));
        return dt;
    }""", [name, text])
    page.dispatch_event("#map", "drop", {"dataTransfer": dt})


def test_a_dropped_zone_file_adds_its_zones(page: Any) -> None:
    n = _state(page, "doc.no_fly_zones.length")
    count = _state(page, "planCount")
    _drop(page, "zones.geojson", (REPO / "missions" / "uav-route-zones.geojson").read_text())
    _wait_plan(page, count)
    names = _state(page, "doc.no_fly_zones.map(z => z.name)")
    assert len(names) > n and "helipad (2)" in names  # the file's helipad, renamed beside the mission's
    assert page.locator("path.zone").count() == len(names)
    k = next(i for i, z in enumerate(_state(page, "doc.no_fly_zones")) if "vertices" in z)  # a polygon: move it
    before = _state(page, f"doc.no_fly_zones[{k}].vertices")
    box = page.locator("path.zone").nth(k).bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    centre = page.locator(".zone-centre").bounding_box()
    x, y = centre["x"] + centre["width"] / 2, centre["y"] + centre["height"] / 2
    count = _state(page, "planCount")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x, y + 30, steps=3)
    page.mouse.up()
    _wait_plan(page, count)
    after = _state(page, f"doc.no_fly_zones[{k}].vertices")
    shifts = [(a[0] - b[0], a[1] - b[1]) for a, b in zip(after, before, strict=True)]
    assert shifts[0][0] < -1e-3  # moved south (30 px), the shape kept: every vertex by the same amount
    assert all(d == pytest.approx(shifts[0], abs=2e-7) for d in shifts)


def test_mission_plan_and_yaml_download_and_read_back(page: Any, tmp_path: Path) -> None:
    with page.expect_download() as info:
        page.click("button[data-kind=plan]")
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    assert path.name == "mission.plan"
    pkg = read_plan(path)
    items = _state(page, "lastPlan.items")
    assert [(i.seq, i.command) for i in pkg.items] == [(i["seq"], i["command"]) for i in items]
    assert pkg.fence  # the dropped zones are in the fence too
    from tests.test_export import Importers  # mavsdk's own .plan importer (a loopback vehicle, about 2 s)

    importers = Importers()
    try:
        imported = importers.import_plan(path.read_text()).mission_items
    finally:
        importers.close()
    mission = [i for i in pkg.items if i.seq > 0]  # the home is the file's plannedHomePosition
    assert [(m.command, m.x, m.y) for m in imported] == [(i.command, i.x, i.y) for i in mission]
    with page.expect_download() as info:
        page.click("button[data-kind=yaml]")
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    doc = _state(page, "doc")
    assert load_mission(path) == parse_mission(doc, str(path))  # the page's mission, every field


def test_an_error_is_shown_as_the_command_lines_line_and_the_server_keeps_going(page: Any) -> None:
    doc = _state(page, "doc")
    bad = copy.deepcopy(doc)
    bad["safety_margin_m"] = -1
    with pytest.raises(MissionFileError) as info:
        parse_mission(bad, SOURCE)
    count = _state(page, "planCount")
    page.evaluate("window.gcsplan.doc.safety_margin_m = -1")
    page.click("#autopilot")  # any edit re-plans; the autopilot menu is one
    page.select_option("#autopilot", "px4")
    _wait_plan(page, count)
    assert page.locator("#error").inner_text() == f"error: {info.value}"
    assert page.locator("#status").inner_text() == "invalid"
    _drop(page, "broken.geojson", '{"type": "Feature')
    page.wait_for_function("document.getElementById('error').innerText.startsWith('error: broken.geojson: ')")
    count = _state(page, "planCount")
    page.evaluate(f"window.gcsplan.doc.safety_margin_m = {doc['safety_margin_m']}")
    page.select_option("#autopilot", "ardupilot")
    _wait_plan(page, count)
    assert page.locator("#error").is_hidden() and _state(page, "lastPlan.solved")
