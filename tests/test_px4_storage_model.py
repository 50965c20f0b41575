"""gcsplan's PX4 models against what PX4 SITL really stored (no PX4 needed).

The fixtures in tests/fixtures/px4_storage/ were recorded from PX4 SITL (SIH fixed wing) by
tools/record_px4_storage.py: the items sent (mission through the product's mavsdk upload, rally points
through mavsdk) and what PX4 read back over pymavlink, for the paper mission, a small-UAV mission, items at
the edges of PX4's ``mission_item`` (with fence polygons and circles and rally points), single-item probes of
what PX4 refuses, a mission without landing under ``MIS_TKO_LAND_REQ`` 2, and the capacities and a refusal.
Here the storage model (:func:`gcsplan.upload.storage.model_differences`), the read-back tolerances and the
simulated PX4 vehicle (:mod:`gcsplan.testvehicle`) must reproduce those recordings.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from gcsplan.errors import VehicleRejectedError
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, MissionPackage, RawItem
from gcsplan.sitl.flight import download_items
from gcsplan.testvehicle import start_sim_vehicle_in_thread, vehicle_model
from gcsplan.testvehicle.model import check_item
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.session import upload_package_sync
from gcsplan.upload.storage import (
    PX4_FENCE_CAPACITY,
    PX4_RALLY_CAPACITY,
    mission_capacity,
    model_differences,
    same_f32,
    stored_item,
)
from tests._sim import make_package
from tests._sitl import stored_items

FIXTURES = Path(__file__).parent / "fixtures" / "px4_storage"
#: fixtures with (sent, stored) mission and fence pairs
RECORDED = ("paper", "uav", "edge", "landing_required")
_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")


def load_px4_fixture(name: str) -> dict[str, Any]:
    """One recorded document of tests/fixtures/px4_storage/."""
    data: dict[str, Any] = json.loads((FIXTURES / f"{name}.json").read_text(encoding="utf-8"))
    return data


def px4_package(doc: dict[str, Any]) -> MissionPackage:
    """The px4 MissionPackage (mission and fence) a fixture sent."""
    home = doc["home"]
    return MissionPackage(profile="px4", items=stored_items(doc, "items_sent"), fence=stored_items(doc, "fence_sent"),
                          home_lat_deg=home[0], home_lon_deg=home[1], home_alt_m=home[2], name=doc["name"])


def field_differences(model: RawItem, real: RawItem) -> list[str]:
    """Every field where two items differ (floats as float32, NaN equal to NaN)."""
    out = [f"{n}: {getattr(model, n)!r} vs {getattr(real, n)!r}" for n in _FIELDS
           if getattr(model, n) != getattr(real, n)]
    out += [f"{n}: {getattr(model, n)!r} vs {getattr(real, n)!r}" for n in ("param1", "param2", "param3", "param4", "z")
            if not same_f32(getattr(model, n), getattr(real, n))]
    return out


def pymavlink_link(url: str) -> Any:
    """A pymavlink ground station on the simulated vehicle at ``url`` once its heartbeat arrived."""
    mav = mavutil.mavlink_connection(url.replace("udpout://", "udpout:"), source_system=255, source_component=190)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None:
            mav.target_system, mav.target_component = hb.get_srcSystem(), hb.get_srcComponent()
            return mav
    raise AssertionError(f"no heartbeat from the simulated vehicle on {url}")


def raw_upload(mav: Any, items: tuple[RawItem, ...], mission_type: int, timeout_s: float = 10.0) -> int | None:
    """Upload ``items`` with pymavlink (only the count when the vehicle refuses it): the MISSION_ACK type."""
    mav.mav.mission_count_send(mav.target_system, mav.target_component, len(items), mission_type)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = mav.recv_match(type=["MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=0.5)
        if m is None or int(getattr(m, "mission_type", 0)) != mission_type:
            continue
        if m.get_type() == "MISSION_ACK":
            return int(m.type)
        it = items[int(m.seq)]
        mav.mav.mission_item_int_send(mav.target_system, mav.target_component, it.seq, it.frame, it.command,
                                      it.current, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                      it.x, it.y, it.z, mission_type)
    return None


def upload_rally_mavsdk(url: str, rally: tuple[RawItem, ...], timeout_s: float = 30.0) -> None:
    """Upload rally points with mavsdk's MissionRaw.upload_rally_points (the product uploads none)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    from gcsplan.upload.transfer import to_mavsdk

    async def go() -> None:
        instance = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await instance.add_any_connection(url)
            system = await instance.first_autopilot(timeout_s=timeout_s)
            assert system is not None, f"no autopilot on {url}"
            await MissionRawAsync(system).upload_rally_points(to_mavsdk(rally))
        finally:
            instance.destroy()

    asyncio.run(go())


# --------------------------------------------------------------------------------------
# The storage model and the read-back
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", RECORDED)
def test_storage_model_predicts_what_px4_stored(name: str) -> None:
    doc = load_px4_fixture(name)
    pairs = [(MISSION_TYPE_MISSION, "items_sent", "mission_stored"), (MISSION_TYPE_FENCE, "fence_sent", "fence_stored")]
    if "rally_sent" in doc:
        pairs.append((MISSION_TYPE_RALLY, "rally_sent", "rally_stored"))
    problems = {}
    for mtype, sent_key, stored_key in pairs:
        sent, stored = stored_items(doc, sent_key), stored_items(doc, stored_key)
        if mtype == MISSION_TYPE_FENCE and not sent:
            continue  # the fence of an earlier recording is still on the vehicle
        assert len(stored) == len(sent), f"{name} {stored_key}: {len(sent)} sent, {len(stored)} stored"
        problems.update({(mtype, s.seq): model_differences("px4", s, g) for s, g in zip(sent, stored, strict=True)})
    assert {k: v for k, v in problems.items() if v} == {}


@pytest.mark.parametrize("name", RECORDED)
def test_readback_tolerances_accept_what_px4_stored(name: str) -> None:
    doc = load_px4_fixture(name)
    pkg = px4_package(doc)
    mission = compare_readback(pkg.items, stored_items(doc, "mission_stored"), "px4")
    assert mission.ok, [d.describe() for d in mission.differences]
    if pkg.fence:
        fence = compare_readback(pkg.fence, stored_items(doc, "fence_stored"), "px4", kind="fence")
        assert fence.ok, [d.describe() for d in fence.differences]


def test_edge_fixture_exercises_the_px4_rules() -> None:
    """The recording holds the changes the rules describe (else the tests above would prove little)."""
    doc = load_px4_fixture("edge")
    sent, got = stored_items(doc, "items_sent"), stored_items(doc, "mission_stored")
    changed = [s.seq for s, g in zip(sent, got, strict=True) if field_differences(replace(s, current=g.current), g)]
    assert len(changed) >= 12
    assert sent[0].command == 22 and sent[0].param1 == 15.0 and got[0].param1 == 0.0 and got[0].param4 == 90.0
    assert sent[3].param4 == -170.0 and got[3].param4 == 190.0          # yaw wrapped to [0, 360)
    assert sent[1].param3 == 30.0 and got[1].param3 == 0.0              # pass radius not stored
    assert (sent[3].frame, got[3].frame) == (3, 6) and (sent[4].frame, got[4].frame) == (0, 5)
    assert sent[10].frame == 2 and got[10].x != sent[10].x               # DO_CHANGE_SPEED: x as float32
    assert sent[7].param3 == -120.25 and got[7].param3 == -120.25       # loiter radius kept, sign and all
    assert (got[13].param2, got[13].param4) == (1.0, 1.0)               # LOITER_TIME flags
    rally = stored_items(doc, "rally_stored")
    assert [r.frame for r in rally] == [6, 6, 5] and rally[2].param1 == 0.0 and rally[0].current == 1


def test_probes_are_refused_and_stored_like_px4() -> None:
    """Single items PX4 refused or accepted: the simulated vehicle's check and the storage model agree."""
    model = vehicle_model("px4")
    probes = load_px4_fixture("edge")["probes"]
    assert any(p["mission_ack"] != 0 for p in probes) and any(p["mission_ack"] == 0 for p in probes)
    for p in probes:
        item = RawItem(**{k: (math.nan if v is None else v) for k, v in p["sent"].items()})
        assert check_item(model, item) == p["mission_ack"], p
        if "stored" in p:
            got = RawItem(**{k: (math.nan if v is None else v) for k, v in p["stored"][0].items()})
            assert model_differences("px4", item, got) == [], p


def test_landing_required_is_accepted_then_rejected_by_the_navigator() -> None:
    doc = load_px4_fixture("landing_required")
    assert doc["params"]["MIS_TKO_LAND_REQ"] == 2.0
    assert doc["upload"]["ok"] is True and doc["raw"]["mission_ack"] == 0  # the upload itself is accepted
    assert any("Landing waypoint/pattern required" in line for line in doc["px4_log"])
    assert doc["arm"]["armed"] is False
    assert len(stored_items(doc, "mission_stored")) == len(doc["items_sent"])  # and PX4 holds the mission


# --------------------------------------------------------------------------------------
# The simulated PX4 vehicle
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", RECORDED)
def test_simulated_px4_stores_what_px4_stored(name: str) -> None:
    doc = load_px4_fixture(name)
    pkg = px4_package(doc)
    rally = stored_items(doc, "rally_sent") if "rally_sent" in doc else ()
    home = doc["home"]
    with start_sim_vehicle_in_thread("px4", home_lat_deg=home[0], home_lon_deg=home[1], home_alt_m=home[2]) as url:
        report = upload_package_sync(pkg, url)  # the read-back must accept what PX4 stores
        assert report.readback_ok
        mav = pymavlink_link(url)
        try:
            if rally:
                assert raw_upload(mav, rally, MISSION_TYPE_RALLY) == 0
            got = download_items(mav)
            got_fence = download_items(mav, mission_type=MISSION_TYPE_FENCE)
            got_rally = download_items(mav, mission_type=MISSION_TYPE_RALLY)
        finally:
            mav.close()
    real = stored_items(doc, "mission_stored")
    diffs = {(0, g.seq): field_differences(g, r) for g, r in zip(got, real, strict=True)}
    if pkg.fence:
        diffs.update({(1, g.seq): field_differences(g, r) for g, r in zip(got_fence, stored_items(doc, "fence_stored"),
                                                                          strict=True)})
    if rally:
        diffs.update({(2, g.seq): field_differences(g, r) for g, r in zip(got_rally, stored_items(doc, "rally_stored"),
                                                                          strict=True)})
    assert {k: v for k, v in diffs.items() if v} == {}


def test_capacities_recorded() -> None:
    """PX4 SITL's announced capacities; the simulated vehicle's fence and rally limits are the same."""
    doc = load_px4_fixture("refusal")
    caps = {k: v["capacity"] for k, v in doc["capacity"].items()}
    assert caps == {"mission": 10000, "fence": PX4_FENCE_CAPACITY, "rally": PX4_RALLY_CAPACITY}
    assert all(v["refused_with"] == mavutil.mavlink.MAV_MISSION_NO_SPACE for v in doc["capacity"].values())
    model = vehicle_model("px4")
    assert (model.fence_limit, model.rally_limit) == (PX4_FENCE_CAPACITY, PX4_RALLY_CAPACITY)
    # the profile plans for NuttX boards (500), below what SITL holds: a 501-item mission is stored whole
    limit = mission_capacity("px4")
    assert limit is not None and limit < caps["mission"]
    before = doc["before"]
    assert before["upload"]["ok"] and before["mission_stored_count"] == before["items_sent_count"] == 501
    assert before["model_differences"] == 0
    # and it holds what it announces: 10000 waypoints sent raw are all stored, the last one as sent
    filled = doc["filled"]
    assert filled["mission_ack"] == 0 and filled["held_count"] == filled["count"] == caps["mission"]
    assert filled["model_differences"] == 0 and filled["last_item_stored"]["seq"] == caps["mission"] - 1


def test_simulated_px4_refuses_like_px4() -> None:
    """Above its limit PX4 answers MISSION_COUNT with NO_SPACE (no STATUSTEXT), mavsdk says
    TOO_MANY_MISSION_ITEMS, and the mission held before stays; fence and rally too."""
    doc = load_px4_fixture("refusal")
    assert doc["upload"]["ok"] is False and doc["upload"]["error"] == "VehicleRejectedError"
    assert "TOO_MANY_MISSION_ITEMS" in doc["upload"]["message"]
    assert doc["raw"]["mission_ack"] == mavutil.mavlink.MAV_MISSION_NO_SPACE and doc["raw"]["items_sent"] == 0
    assert doc["mission_stored_after_count"] == doc["before"]["items_sent_count"]
    model = vehicle_model("px4")
    assert model.mission_limit is not None
    small = replace(make_package("px4", 5), name="before")
    with start_sim_vehicle_in_thread("px4") as url:
        upload_package_sync(small, url)
        with pytest.raises(VehicleRejectedError) as info:
            upload_package_sync(make_package("px4", model.mission_limit + 1), url)
        assert type(info.value).__name__ == doc["upload"]["error"] and info.value.result == "TOO_MANY_MISSION_ITEMS"
        mav = pymavlink_link(url)
        try:
            texts: list[str] = []
            ack = raw_upload(mav, tuple(make_package("px4", model.mission_limit + 1).items), MISSION_TYPE_MISSION)
            fence_item = RawItem(seq=0, frame=0, command=5004, param1=50.0, mission_type=MISSION_TYPE_FENCE)
            fence_ack = raw_upload(mav, (fence_item,) * (PX4_FENCE_CAPACITY + 1), MISSION_TYPE_FENCE)
            rally_item = RawItem(seq=0, frame=3, command=5100, mission_type=MISSION_TYPE_RALLY)
            rally_ack = raw_upload(mav, (rally_item,) * (PX4_RALLY_CAPACITY + 1), MISSION_TYPE_RALLY)
            while (m := mav.recv_match(type="STATUSTEXT", blocking=False)) is not None:
                texts.append(str(m.text))
            after = download_items(mav)
        finally:
            mav.close()
    assert ack == fence_ack == rally_ack == doc["capacity"]["fence"]["refused_with"] == doc["raw"]["mission_ack"]
    assert texts == []
    assert [field_differences(a, stored_item("px4", s)) for a, s in zip(after, small.items, strict=True)] == \
        [[]] * len(small.items)
