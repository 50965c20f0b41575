"""gcsplan's vehicle models against what ArduPlane SITL really stored (no SITL needed).

The fixtures in tests/fixtures/sitl_storage/ were recorded from ArduPlane SITL by
tools/record_sitl_fixtures.py: the items sent and what the vehicle read back, for the paper
mission, a small-UAV mission, items at the storage limits and a 656-item refusal. Here the storage
model (:func:`gcsplan.upload.storage.model_differences`), the read-back tolerances and the
simulated ArduPilot vehicle (:mod:`gcsplan.testvehicle`) must reproduce those recordings.
"""

from __future__ import annotations

import time
from typing import Any

import pytest
from pymavlink import mavutil

from gcsplan.errors import VehicleRejectedError
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, RawItem
from gcsplan.sitl.flight import download_items
from gcsplan.testvehicle import start_sim_vehicle_in_thread
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.session import upload_package_sync
from gcsplan.upload.storage import model_differences, same_f32
from tests._sim import make_package
from tests._sitl import load_fixture, package_from_json, stored_items

RECORDED = ("paper", "uav", "edge")


def _field_differences(model: RawItem, real: RawItem) -> list[str]:
    out = []
    for name in ("frame", "command", "autocontinue", "x", "y", "mission_type", "seq"):
        if getattr(model, name) != getattr(real, name):
            out.append(f"{name}: {getattr(model, name)!r} vs {getattr(real, name)!r}")
    for name in ("param1", "param2", "param3", "param4", "z"):
        if not same_f32(getattr(model, name), getattr(real, name)):
            out.append(f"{name}: {getattr(model, name)!r} vs {getattr(real, name)!r}")
    return out


@pytest.mark.parametrize("name", RECORDED)
def test_storage_model_predicts_what_sitl_stored(name: str) -> None:
    doc = load_fixture(name)
    pkg = package_from_json(doc)
    stored = stored_items(doc, "mission_stored")
    fence = stored_items(doc, "fence_stored")
    assert len(stored) == len(pkg.items) and len(fence) == len(pkg.fence)
    problems = {it.seq: model_differences("ardupilot", it, got) for it, got in zip(pkg.items[1:], stored[1:],
                                                                                   strict=True)}
    problems.update({1000 + it.seq: model_differences("ardupilot", it, got) for it, got in zip(pkg.fence, fence,
                                                                                              strict=True)})
    assert {k: v for k, v in problems.items() if v} == {}


@pytest.mark.parametrize("name", RECORDED)
def test_readback_tolerances_accept_what_sitl_stored(name: str) -> None:
    doc = load_fixture(name)
    pkg = package_from_json(doc)
    mission = compare_readback(pkg.items, stored_items(doc, "mission_stored"), "ardupilot")
    fence = compare_readback(pkg.fence, stored_items(doc, "fence_stored"), "ardupilot", kind="fence")
    assert mission.ok, [d.describe() for d in mission.differences]
    assert fence.ok and fence.n_exact == len(pkg.fence)


def test_edge_fixture_exercises_the_rounding_rules() -> None:
    """The recording really contains changed values (else the tests above would prove little)."""
    doc = load_fixture("edge")
    sent, stored = package_from_json(doc).items, stored_items(doc, "mission_stored")
    changed = [s.seq for s, g in zip(sent[1:], stored[1:], strict=True) if _field_differences(s, g)]
    assert len(changed) >= 8
    assert stored[2].param3 == 255.0 and stored[3].param2 == 255.0 and stored[8].param3 == -300.0


def _pymavlink(url: str) -> Any:
    mav = mavutil.mavlink_connection(url.replace("udpout://", "udpout:"), source_system=255, source_component=190)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None:
            mav.target_system, mav.target_component = hb.get_srcSystem(), hb.get_srcComponent()
            return mav
    raise AssertionError(f"no heartbeat from the simulated vehicle on {url}")


@pytest.mark.parametrize("name", RECORDED)
def test_simulated_vehicle_stores_what_sitl_stored(name: str) -> None:
    doc = load_fixture(name)
    pkg = package_from_json(doc)
    real = stored_items(doc, "mission_stored")
    real_fence = stored_items(doc, "fence_stored")
    home = real[0]
    with start_sim_vehicle_in_thread("ardupilot", home_lat_deg=home.lat_deg, home_lon_deg=home.lon_deg,
                                     home_alt_m=home.z) as url:
        try:
            upload_package_sync(pkg, url)
        except Exception as exc:  # the recorded upload's outcome must repeat
            assert not doc["upload"]["ok"] and type(exc).__name__ == doc["upload"]["error"]
        mav = _pymavlink(url)
        try:
            got = download_items(mav)
            got_fence = download_items(mav, mission_type=MISSION_TYPE_FENCE)
        finally:
            mav.close()
    diffs = {g.seq: _field_differences(g, r) for g, r in zip(got, real, strict=True)}
    diffs.update({1000 + g.seq: _field_differences(g, r) for g, r in zip(got_fence, real_fence, strict=True)})
    assert len(got) == len(real) and len(got_fence) == len(real_fence)
    assert {k: v for k, v in diffs.items() if v} == {}


def test_simulated_vehicle_refuses_like_sitl() -> None:
    doc = load_fixture("refusal")
    assert doc["upload"]["ok"] is False and doc["raw"]["mission_ack"] == mavutil.mavlink.MAV_MISSION_NO_SPACE
    before = stored_items(doc["before"], "mission_stored")
    big = make_package("ardupilot", doc["items_sent_count"] - 1)
    assert len(big.items) == doc["items_sent_count"]
    with start_sim_vehicle_in_thread("ardupilot", home_lat_deg=before[0].lat_deg, home_lon_deg=before[0].lon_deg,
                                     home_alt_m=before[0].z) as url:
        upload_package_sync(package_from_json(doc["before"]), url)
        with pytest.raises(VehicleRejectedError) as info:
            upload_package_sync(big, url)
        assert type(info.value).__name__ == doc["upload"]["error"]
        mav = _pymavlink(url)
        try:
            mav.mav.mission_count_send(mav.target_system, mav.target_component, len(big.items), 0)
            texts, ack = [], None
            deadline = time.monotonic() + 5.0
            while ack is None and time.monotonic() < deadline:
                m = mav.recv_match(type=["MISSION_ACK", "STATUSTEXT"], blocking=True, timeout=0.5)
                if m is not None and m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
                elif m is not None:
                    ack = m.type
            after = download_items(mav)
        finally:
            mav.close()
    assert ack == doc["raw"]["mission_ack"]
    assert texts == doc["raw"]["statustext"]
    # SITL kept the mission it held before the refused upload; so must the model
    real_after = stored_items(doc, "mission_stored_after")
    assert len(real_after) == len(before) == len(after)
    assert [_field_differences(a, r) for a, r in zip(after[1:], real_after[1:], strict=True)] == [[]] * (len(after) - 1)
