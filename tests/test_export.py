"""The exported files, read back by independent parsers, and the golden files.

``.plan`` and ``.waypoints`` are imported by mavsdk's own importers
(``MissionRawAsync.import_qgroundcontrol_mission_from_string`` /
``import_mission_planner_mission_from_string``). They need a connected system, so a mavsdk
``MissionRawServer`` vehicle runs on a loopback UDP port in this process and a ground-station
Mavsdk connects to it. That vehicle announces itself as a GENERIC autopilot (formats.md §3.6), and
for GENERIC the importers insert no home: the ``.plan`` import yields exactly the file's items (our
home is ``plannedHomePosition``), the ``.waypoints`` import keeps row 0 (home) as item 0. (Connected
to ArduPilot, the ``.plan`` import would insert a home item from ``plannedHomePosition`` and the
``.waypoints`` import would duplicate row 0, formats.md §3.5.) The ``.waypoints`` file is also read
by pymavlink's ``MAVWPLoader``.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcsplan.app.pipeline import plan
from gcsplan.asflown.build import build_mission
from gcsplan.errors import ExportError, MissionFileError, VerificationError
from gcsplan.export.files import FILES, build_exports, export_all, write_exports
from gcsplan.export.qgc_plan import dumps_plan
from gcsplan.export.wpl import dumps_wpl, load_wpl, wpl_items
from gcsplan.mavlink.definitions import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_GENERIC,
    MAV_AUTOPILOT_PX4,
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_TYPE_FIXED_WING,
)
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionPackage, RawItem
from gcsplan.mission import load_mission
from gcsplan.mission.export_options import ExportOptions, VehicleOptions, parse_export_options
from gcsplan.result import PlanResult
from tests.export_golden import GOLDEN_DIR, GOLDEN_FILES, golden_result

PROFILES = ("ardupilot", "px4", "generic")
NEGATIVE = GOLDEN_DIR / "negative"
M_PER_E7 = 0.011131884502145034  # metres per 1e-7 degree of latitude


# --------------------------------------------------------------------------------------------
# mavsdk importers on a loopback vehicle
# --------------------------------------------------------------------------------------------


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class Importers:
    """A MissionRawServer vehicle and a ground station connected to it, in a background loop."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.autopilot: Any = None
        self._vehicle: Any = None
        self._gcs: Any = None
        self._server: Any = None
        self._mission_raw: Any = None
        self._run(self._start())

    def _run(self, coro: Any, timeout_s: float = 30.0) -> Any:
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout_s)

    async def _start(self) -> None:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
        from mavsdk.asyncio.plugins.mission_raw_server import MissionRawServerAsync

        port = _free_udp_port()
        self._vehicle = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        await self._vehicle.add_any_connection(f"udpin://127.0.0.1:{port}")
        self._server = MissionRawServerAsync(await self._vehicle.server_component())
        self._gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await self._gcs.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = await self._gcs.first_autopilot(timeout_s=20.0)
        assert system is not None, "the loopback vehicle was not discovered"
        self.autopilot = await system.autopilot_type()
        self._mission_raw = MissionRawAsync(system)

    def import_plan(self, text: str) -> Any:
        return self._run(self._mission_raw.import_qgroundcontrol_mission_from_string(text))

    def import_wpl(self, text: str) -> Any:
        return self._run(self._mission_raw.import_mission_planner_mission_from_string(text))

    def close(self) -> None:
        for m in (self._gcs, self._vehicle):
            if m is not None:
                self.loop.call_soon_threadsafe(m.destroy)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=10)


@pytest.fixture(scope="module")
def importers() -> Iterator[Importers]:
    imp = Importers()
    try:
        yield imp
    finally:
        imp.close()


# --------------------------------------------------------------------------------------------
# comparisons
# --------------------------------------------------------------------------------------------


def f32(value: float) -> float:
    return float(np.float32(value))


def same_param(sent: float, received: float) -> bool:
    if math.isnan(sent) or math.isnan(received):
        return math.isnan(sent) and math.isnan(received)
    return f32(sent) == f32(received)


def position_error_m(a: RawItem, b: Any) -> float:
    dn = (a.x - b.x) * M_PER_E7
    de = (a.y - b.y) * M_PER_E7 * math.cos(math.radians(a.x / 1e7))
    return math.hypot(dn, de)


def assert_items_match(sent: Sequence[RawItem], received: Sequence[Any], *, what: str,
                       param_eq: Any = same_param) -> None:
    assert len(received) == len(sent), f"{what}: {len(received)} items read back, {len(sent)} written"
    for k, (s, r) in enumerate(zip(sent, received, strict=True)):
        where = f"{what} item {k}"
        assert int(r.command) == s.command, where
        assert int(r.frame) == s.frame, where
        assert int(r.autocontinue) == s.autocontinue, where
        assert int(r.mission_type) == s.mission_type, where
        assert (int(r.x), int(r.y)) == (s.x, s.y), where
        assert position_error_m(s, r) <= 0.02, where
        for name in ("param1", "param2", "param3", "param4"):
            assert param_eq(getattr(s, name), float(getattr(r, name))), f"{where} {name}"
        assert f32(s.z) == f32(float(r.z)), f"{where} z"


# --------------------------------------------------------------------------------------------
# packages
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def golden() -> PlanResult:
    return golden_result()


@pytest.fixture(scope="module")
def packages(golden: PlanResult) -> dict[str, MissionPackage]:
    return {p: build_mission(golden, p).package for p in PROFILES}


@pytest.fixture(scope="module")
def takeoff_package(golden: PlanResult) -> MissionPackage:
    return build_mission(golden, "ardupilot", ExportOptions(takeoff=True, takeoff_climb_angle_deg=30.0)).package


def mission_items_of_plan(pkg: MissionPackage) -> tuple[RawItem, ...]:
    return pkg.items[1:] if pkg.profile == "ardupilot" else pkg.items


# --------------------------------------------------------------------------------------------
# golden files
# --------------------------------------------------------------------------------------------


def test_golden_files_are_byte_identical(golden: PlanResult, tmp_path: Path) -> None:
    out = export_all(golden, tmp_path / "a", "ardupilot", count_profiles=False)
    again = export_all(golden_result(), tmp_path / "b", "ardupilot", count_profiles=False)
    assert [p.name for p in out.paths] == list(FILES)
    for path, other in zip(out.paths, again.paths, strict=True):
        assert path.read_bytes() == other.read_bytes(), f"{path.name} differs between runs"
        golden_file = GOLDEN_DIR / GOLDEN_FILES[path.name]
        assert path.read_bytes() == golden_file.read_bytes(), (
            f"{path.name} differs from {golden_file.name}; if the change is intended run tools/regen_golden.py"
        )


def test_build_exports_is_export_all_without_the_files(golden: PlanResult, tmp_path: Path) -> None:
    """What a live editor builds in memory is, byte for byte, what ``gcsplan plan`` writes."""
    built = build_exports(golden, "ardupilot", count_profiles=False)
    out = write_exports(built, tmp_path)
    assert [p.name for p in out.paths] == list(FILES)
    for path in out.paths:
        golden_bytes = (GOLDEN_DIR / GOLDEN_FILES[path.name]).read_bytes()
        assert path.read_bytes() == built.text(path.name).encode() == golden_bytes
    assert built.texts() == {p.name: p.read_text() for p in out.paths}
    assert built.package.items == out.package.items and len(built.package.items) == built.stats.mission_items
    track = built.built.report.flight.track_xy_m
    assert track.ndim == 2 and track.shape[0] > 100
    assert built.geojson()["type"] == "FeatureCollection"
    with pytest.raises(ValueError, match=r"'mission\.kml': expected one of mission\.plan"):
        built.text("mission.kml")


def test_plan_in_memory_writes_nothing_and_documents_what_plan_writes(tmp_path: Path) -> None:
    from gcsplan.app.pipeline import plan_and_export, plan_in_memory

    mission = golden_result().mission
    mem = plan_in_memory(mission, "px4")
    assert mem.result.solved and mem.error is None and mem.export is not None
    assert list(tmp_path.iterdir()) == []
    written = plan_and_export(mission, tmp_path, autopilot="px4", figures=False)
    assert {p.name for p in written.written} == {"trajectory.json", *FILES}
    for name in FILES:
        assert (tmp_path / name).read_text() == mem.export.text(name)
    doc = json.loads((tmp_path / "trajectory.json").read_text())
    mine = mem.document()

    def untimed(d: Any) -> Any:
        if isinstance(d, dict):
            return {k: untimed(v) for k, v in d.items() if not k.endswith("_time_s")}
        return [untimed(v) for v in d] if isinstance(d, list) else d

    assert untimed(json.loads(json.dumps(mine))) == untimed(doc)


# --------------------------------------------------------------------------------------------
# .plan
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", PROFILES)
def test_plan_document_structure(packages: dict[str, MissionPackage], golden: PlanResult, profile: str) -> None:
    pkg = packages[profile]
    doc = json.loads(dumps_plan(pkg))
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and isinstance(doc["groundStation"], str)
    mis = doc["mission"]
    assert mis["version"] == 2
    assert mis["firmwareType"] == {"ardupilot": MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": MAV_AUTOPILOT_PX4,
                                   "generic": MAV_AUTOPILOT_GENERIC}[profile]
    assert mis["vehicleType"] == MAV_TYPE_FIXED_WING
    assert mis["cruiseSpeed"] == golden.mission.aircraft.cruise_speed_m_s
    assert mis["plannedHomePosition"] == [golden.mission.start.lat_deg, golden.mission.start.lon_deg, 488.0]
    items = mis["items"]
    assert len(items) == len(mission_items_of_plan(pkg))
    for k, it in enumerate(items):
        assert it["type"] == "SimpleItem"
        assert len(it["params"]) == 7
        assert isinstance(it["autoContinue"], bool)
        assert it["doJumpId"] == k + 1
        editor = {"Altitude", "AltitudeMode", "AMSLAltAboveTerrain"} & set(it)
        assert editor in (set(), {"Altitude", "AltitudeMode", "AMSLAltAboveTerrain"})
        if it["frame"] == MAV_FRAME_GLOBAL_RELATIVE_ALT:
            assert it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6]
    if profile != "ardupilot":
        assert any(it["params"][3] is None for it in items), "NaN yaw must be written as null"
    fence = doc["geoFence"]
    assert fence["version"] == 2 and fence["polygons"] == []
    zones = golden.mission.zones
    assert [c["circle"]["radius"] for c in fence["circles"]] == [z.radius_m for z in zones]
    assert [c["circle"]["center"] for c in fence["circles"]] == [[z.lat_deg, z.lon_deg] for z in zones]
    assert all(c["inclusion"] is False and c["version"] == 1 for c in fence["circles"])
    assert doc["rallyPoints"] == {"points": [], "version": 2}


@pytest.mark.parametrize("profile", PROFILES)
def test_mavsdk_imports_the_plan(importers: Importers, packages: dict[str, MissionPackage], profile: str) -> None:
    from mavsdk.autopilot import Autopilot

    assert importers.autopilot == Autopilot.GENERIC
    pkg = packages[profile]
    data = importers.import_plan(dumps_plan(pkg))
    sent = mission_items_of_plan(pkg)
    assert_items_match(sent, data.mission_items, what=f"{profile} .plan mission")
    assert [int(r.seq) for r in data.mission_items] == list(range(len(sent)))
    assert [int(r.current) for r in data.mission_items] == [1] + [0] * (len(sent) - 1)
    fence = data.geofence_items
    assert len(fence) == len(pkg.fence)
    for f, r in zip(pkg.fence, fence, strict=True):
        assert int(r.command) == MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        assert int(r.mission_type) == MISSION_TYPE_FENCE
        assert (int(r.x), int(r.y)) == (f.x, f.y)
        assert f32(f.param1) == f32(float(r.param1))  # the true radius
    assert list(data.rally_items) == []


def test_mavsdk_imports_the_takeoff_plan(importers: Importers, takeoff_package: MissionPackage) -> None:
    data = importers.import_plan(dumps_plan(takeoff_package))
    assert int(data.mission_items[0].command) == MAV_CMD_NAV_TAKEOFF
    assert_items_match(mission_items_of_plan(takeoff_package), data.mission_items, what="takeoff .plan")


# --------------------------------------------------------------------------------------------
# .waypoints
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", PROFILES)
def test_wpl_format(packages: dict[str, MissionPackage], profile: str) -> None:
    text = dumps_wpl(packages[profile])
    assert "\r" not in text and text.endswith("\n")
    lines = text.split("\n")[:-1]
    assert lines[0] == "QGC WPL 110"
    rows = [ln.split("\t") for ln in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert all(ln.strip() and not ln.startswith("#") for ln in lines)
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    assert [int(r[1]) for r in rows] == [1] + [0] * (len(rows) - 1)
    home = rows[0]
    assert int(home[2]) == MAV_FRAME_GLOBAL and int(home[3]) == MAV_CMD_NAV_WAYPOINT
    for r in rows:
        for col in (8, 9):
            assert len(r[col].split(".")[1]) >= 7, r[col]


@pytest.mark.parametrize("profile", PROFILES)
def test_pymavlink_reads_the_waypoints(packages: dict[str, MissionPackage], profile: str, tmp_path: Path) -> None:
    pkg = packages[profile]
    path = tmp_path / "mission.waypoints"
    path.write_text(dumps_wpl(pkg), encoding="utf-8")
    back = load_wpl(path)
    sent = wpl_items(pkg)

    def close(a: float, b: float) -> bool:
        return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 5e-7

    assert_items_match(sent, back, what=f"{profile} pymavlink", param_eq=close)
    assert [w.seq for w in back] == list(range(len(sent)))


@pytest.mark.parametrize("profile", PROFILES)
def test_mavsdk_imports_the_waypoints(importers: Importers, packages: dict[str, MissionPackage],
                                      profile: str) -> None:
    pkg = packages[profile]
    data = importers.import_wpl(dumps_wpl(pkg))
    sent = wpl_items(pkg)
    assert_items_match(sent, data.mission_items, what=f"{profile} .waypoints")
    # home (row 0) is kept as item 0 for a GENERIC system and nothing is inserted
    assert int(data.mission_items[0].frame) == MAV_FRAME_GLOBAL
    assert (int(data.mission_items[0].x), int(data.mission_items[0].y)) == (
        round(pkg.home_lat_deg * 1e7), round(pkg.home_lon_deg * 1e7))


# --------------------------------------------------------------------------------------------
# negative fixtures
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["plan-wrong-version.plan", "plan-wrong-mission-version.plan",
                                  "plan-without-fence-and-rally.plan"])
def test_mavsdk_rejects_bad_plans(importers: Importers, name: str) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    with pytest.raises(MissionRawError) as err:
        importers.import_plan((NEGATIVE / name).read_text(encoding="utf-8"))
    assert err.value.result.name == "FAILED_TO_PARSE_QGC_PLAN"


@pytest.mark.parametrize("name", ["wpl-wrong-header.waypoints", "wpl-eleven-fields.waypoints",
                                  "wpl-space-separated.waypoints"])
def test_mavsdk_rejects_bad_waypoints(importers: Importers, name: str) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    with pytest.raises(MissionRawError) as err:
        importers.import_wpl((NEGATIVE / name).read_text(encoding="utf-8"))
    assert err.value.result.name == "FAILED_TO_PARSE_MISSION_PLANNER_PLAN"


def test_pymavlink_rejects_bad_waypoints_but_accepts_spaces() -> None:
    with pytest.raises(ExportError, match="pymavlink cannot read"):
        load_wpl(NEGATIVE / "wpl-wrong-header.waypoints")
    # pymavlink splits on any whitespace, mavsdk (and QGC) only on tabs: we always write tabs
    assert len(load_wpl(NEGATIVE / "wpl-space-separated.waypoints")) == 2


# --------------------------------------------------------------------------------------------
# encodings
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", PROFILES)
def test_packages_are_uploadable_and_profile_correct(packages: dict[str, MissionPackage], profile: str) -> None:
    pkg = packages[profile]
    assert [it.seq for it in pkg.items] == list(range(len(pkg.items)))
    assert sum(it.current for it in pkg.items) == 1 and pkg.items[0].current == 1
    assert all(isinstance(it.x, int) and isinstance(it.y, int) for it in (*pkg.items, *pkg.fence))
    assert all(it.mission_type == MISSION_TYPE_MISSION for it in pkg.items)
    assert all(it.mission_type == MISSION_TYPE_FENCE for it in pkg.fence)
    body = pkg.items[1:] if profile == "ardupilot" else pkg.items
    if profile == "ardupilot":
        home = pkg.items[0]
        assert home.frame == MAV_FRAME_GLOBAL and home.command == MAV_CMD_NAV_WAYPOINT and home.z == 488.0
    assert all(it.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT for it in body)
    wps = [it for it in body if it.command == MAV_CMD_NAV_WAYPOINT]
    loiter = body[-1]
    assert loiter.command == MAV_CMD_NAV_LOITER_UNLIM
    if profile == "ardupilot":
        for it in wps:
            assert it.param3 == 0.0 and it.param2 == int(it.param2) and 0 <= it.param2 <= 255
            assert not any(math.isnan(p) for p in (it.param1, it.param2, it.param3, it.param4))
        assert abs(loiter.param3) == int(abs(loiter.param3))
    if profile == "px4":
        assert all(it.param2 == 0.0 and it.param3 == 0.0 for it in wps)
    if profile == "generic":
        assert any(it.param3 != 0.0 for it in wps), "generic carries the signed pass radius"
    # the golden path ends in a left turn: the loiter continues counter-clockwise (negative radius)
    assert loiter.param3 < 0
    # the loiter circle is tangent to the final heading at the goal
    assert abs(loiter.param3) >= 150.0


def test_paper_mission_counts_and_clamped_loiter(paper_mission_path: Path, tmp_path: Path) -> None:
    res = plan(load_mission(paper_mission_path))
    out = export_all(res, tmp_path, "ardupilot")
    counts = out.items_by_profile
    assert set(counts) == set(PROFILES) and all(c is not None for c in counts.values())
    assert counts["ardupilot"] is not None and counts["ardupilot"] <= 655
    assert counts["px4"] is not None and counts["px4"] <= 500
    loiter = out.package.items[-1]
    assert loiter.command == MAV_CMD_NAV_LOITER_UNLIM and abs(loiter.param3) == 65530.0
    assert any("65530" in w for w in out.warnings)
    m = out.stats.as_dict()
    assert m["asflown_leg_min_clearance_m"] > 5000.0 and m["asflown_sim_min_clearance_m"] > 5000.0
    assert m["mission_items"] == counts["ardupilot"]
    json.dumps(m, allow_nan=False)
    assert {k for k, _ in out.rows} >= {"mission", "resampling", "as flown", "tracking", "warning"}


# --------------------------------------------------------------------------------------------
# geojson
# --------------------------------------------------------------------------------------------


def test_geojson_features(golden: PlanResult, tmp_path: Path) -> None:
    out = export_all(golden, tmp_path, "ardupilot", count_profiles=False)
    doc = json.loads((tmp_path / "trajectory.geojson").read_text(encoding="utf-8"))
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    for kind in ("path", "simulated_flight", "start", "goal", "home", "waypoint", "loiter", "final_loiter",
                 "no_fly_zone", "margin"):
        assert kind in kinds, kind
    assert kinds.count("waypoint") == sum(1 for it in out.package.items[1:] if it.command == MAV_CMD_NAV_WAYPOINT)
    frame = golden.frame
    margin = golden.mission.safety_margin_m
    for f in doc["features"]:
        if f["geometry"]["type"] != "Polygon":
            continue
        ring = np.array(f["geometry"]["coordinates"][0])
        assert (ring[0] == ring[-1]).all()
        area2 = float(np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1]))
        assert area2 > 0, "exterior rings are counter-clockwise (RFC 7946)"
        zone = next(z for z in golden.problem.zones if z.name == f["properties"]["name"])
        e, n = frame.to_local(lat_deg=ring[:, 1], lon_deg=ring[:, 0])
        r = np.hypot(e - zone.x_m, n - zone.y_m)
        want = zone.radius_m + (margin if f["properties"]["kind"] == "margin" else 0.0)
        assert r == pytest.approx(np.full_like(r, want), abs=0.01)


# --------------------------------------------------------------------------------------------
# options and refusals
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("raw", "message"), [
    ({"cross_track_tolerance_m": 0}, "export.cross_track_tolerance_m must be > 0, got 0"),
    ({"takeoff": "yes"}, "export.takeoff must be true or false, got 'yes'"),
    ({"final_loiter_direction": "left"}, "export.final_loiter_direction must be one of auto, cw, ccw"),
    ({"vehicle": {"bank_limit_deg": 95}}, "export.vehicle.bank_limit_deg must be in (0, 90), got 95"),
    ({"tolerance": 1}, "export.tolerance is not a known key"),
    ({"vehicle": {"l1": 3}}, "export.vehicle.l1 is not a known key"),
])
def test_export_option_errors(raw: dict[str, Any], message: str) -> None:
    with pytest.raises(MissionFileError) as err:
        parse_export_options(raw, "m.yaml")
    assert str(err.value).startswith("m.yaml: ")
    assert message in str(err.value)


def test_nothing_is_written_when_the_mission_is_refused(golden: PlanResult, tmp_path: Path) -> None:
    opts = ExportOptions(max_repairs=0, goal_tolerance_m=1e-9, vehicle=VehicleOptions(l1_distance_m=140.0))
    with pytest.raises(VerificationError):
        export_all(golden, tmp_path, "ardupilot", opts)
    assert list(tmp_path.iterdir()) == []


def test_existing_files_are_replaced_whole(golden: PlanResult, tmp_path: Path) -> None:
    (tmp_path / "mission.plan").write_text("old", encoding="utf-8")
    export_all(golden, tmp_path, "px4", count_profiles=False)
    assert json.loads((tmp_path / "mission.plan").read_text(encoding="utf-8"))["mission"]["firmwareType"] == 12
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FILES)


def test_loiter_below_the_turn_radius_is_refused(golden: PlanResult) -> None:
    with pytest.raises(ExportError, match="final_loiter_radius_m"):
        build_mission(golden, "ardupilot", ExportOptions(final_loiter_radius_m=100.0))


def test_loiter_radius_rounding_is_reported(golden: PlanResult) -> None:
    built = build_mission(golden, "ardupilot", ExportOptions(final_loiter_radius_m=300.4))
    assert abs(built.package.items[-1].param3) == 310.0
    assert any("rounded up to 310 m" in w for w in built.warnings)
    px4 = build_mission(golden, "px4", ExportOptions(final_loiter_radius_m=300.4))
    assert abs(px4.package.items[-1].param3) == 300.4


def test_mavsdk_imports_polygon_fences(importers: Importers) -> None:
    """Exclusion polygons in the .plan come back from mavsdk's QGC importer as one
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION per vertex (param1 = vertex count); the .waypoints file carries
    no fence, so the Mission Planner importer returns none."""
    from tests.test_polygons import polygon_fence, polygon_package

    pkg = polygon_package("px4")
    data = importers.import_plan(dumps_plan(pkg))
    got = [(int(r.command), f32(float(r.param1)), int(r.x), int(r.y), int(r.mission_type))
           for r in data.geofence_items]
    want = [(f.command, f32(f.param1), f.x, f.y, MISSION_TYPE_FENCE) for f in polygon_fence()]
    assert [g for g in got if g[0] == want[0][0]] == want
    assert sum(1 for g in got if g[0] == MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION) == 2
    wpl = importers.import_wpl(dumps_wpl(pkg))
    assert list(wpl.geofence_items) == []
