"""Upload and read-back against the real ArduPlane SITL (marked ``sitl``; skipped without a binary).

One SITL (instance 0) for the module. The missions go through the product's upload path (mavsdk,
:func:`gcsplan.upload.session.upload_package_sync`); what the vehicle then stores is read back with
pymavlink (:func:`gcsplan.sitl.flight.download_items`) and checked field by field.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from gcsplan.errors import VehicleRejectedError
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.sitl.flight import connect, download_items, wait_for_home
from gcsplan.sitl.process import SitlProcess
from gcsplan.sitl.run import upload_when_ready
from gcsplan.upload.session import upload_package_sync
from gcsplan.upload.storage import model_differences
from tests._sim import make_package
from tests._sitl import SITL, STORAGE_HOME, LossyTcpRelay, sitl

#: pytest-timeout: the module's SITL boots in the first test, and the lossy relay runs at speed-up 1
pytestmark = [*SITL, pytest.mark.timeout(600)]

INSTANCE = 0
RELAY_INSTANCE = 3


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SitlProcess]:
    with sitl(INSTANCE, tmp=tmp_path_factory.mktemp("sitl0")) as proc:
        mav = connect(proc.port)
        try:
            wait_for_home(mav)  # until then item 0 (home) reads back as 0, 0
        finally:
            mav.close()
        upload_when_ready(make_package("ardupilot", 2), proc.url)
        yield proc


def _planned(name: str) -> MissionPackage:
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.cli import packaged_missions
    from gcsplan.mission import load_mission

    result = plan(load_mission(next(p for p in packaged_missions() if p.name == name)))
    result.raise_for_status()
    return build_mission(result, "ardupilot").package


def _stored(proc: SitlProcess) -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    mav = connect(proc.port)
    try:
        return download_items(mav), download_items(mav, mission_type=MISSION_TYPE_FENCE)
    finally:
        mav.close()


@pytest.mark.parametrize("mission", ["paper-nfz.yaml", "uav-airfield.yaml"])
def test_mission_and_fence_round_trip(vehicle: SitlProcess, mission: str) -> None:
    pkg = _planned(mission)
    assert pkg.fence, "the mission has zones, so a fence"
    report = upload_package_sync(pkg, vehicle.url, timeout_s=30.0)
    assert report.readback_ok and report.vehicle_autopilot == "ardupilot"
    stored, fence = _stored(vehicle)
    assert len(stored) == len(pkg.items) and len(fence) == len(pkg.fence)
    # item 0 is the vehicle's home (SITL's --home), not the placeholder that was sent
    assert abs(stored[0].lat_deg - STORAGE_HOME[0]) < 1e-6 and abs(stored[0].lon_deg - STORAGE_HOME[1]) < 1e-6
    assert (stored[0].x, stored[0].y) != (pkg.items[0].x, pkg.items[0].y)
    # everything else is what the storage model says, field by field
    assert [model_differences("ardupilot", s, g) for s, g in zip(pkg.items[1:], stored[1:], strict=True)] == [
        []] * (len(stored) - 1)
    assert {g.frame for g in stored[1:]} == {3}  # sent as 6 (GLOBAL_RELATIVE_ALT_INT), back without _INT
    # fence circles: exact centre and radius
    assert [(f.command, f.x, f.y, f.param1) for f in fence] == [(f.command, f.x, f.y, f.param1) for f in pkg.fence]


def test_item_limit_refused_and_mission_kept(vehicle: SitlProcess) -> None:
    small = make_package("ardupilot", 4)
    upload_package_sync(small, vehicle.url, timeout_s=30.0)
    before, _ = _stored(vehicle)
    big = make_package("ardupilot", 655)
    assert len(big.items) == 656
    with pytest.raises(VehicleRejectedError) as info:
        upload_package_sync(big, vehicle.url, timeout_s=30.0)
    assert "too many items" in str(info.value) and "656 items sent" in str(info.value)
    assert info.value.vehicle_state.startswith("rejected")
    after, _ = _stored(vehicle)
    # what ArduPlane really does: the refused upload left the mission alone (item 0, home, follows the
    # vehicle's GPS home, which SITL may still be settling just after boot)
    assert len(after) == len(before) and after[1:] == before[1:]


def test_upload_through_delaying_lossy_relay(tmp_path: Path) -> None:
    """100 ms each way and 10 % loss each way (seeded) between mavsdk and SITL's TCP port.

    Its own SITL at speed-up 1: ArduPlane's mission-protocol timers run on simulated time, so at
    speed-up 10 it re-requests an item every 100 ms of wall time, the 200 ms round trip makes it
    receive items twice, it answers MAV_MISSION_INVALID_SEQUENCE and mavsdk abandons the upload.
    """
    pkg = make_package("ardupilot", 8, n_fence=2)
    with sitl(RELAY_INSTANCE, speedup=1.0, tmp=tmp_path) as proc:
        upload_when_ready(make_package("ardupilot", 2), proc.url)
        with LossyTcpRelay(proc.port, delay_s=0.1, drop=0.1, seed=5) as relay:
            report = upload_package_sync(pkg, relay.gcs_url, timeout_s=30.0)
            dropped = relay.dropped
        stored, fence = _stored(proc)
    assert dropped >= 5  # the link really lost frames
    assert report.readback_ok
    assert report.mission_readback.n_received == len(pkg.items)
    assert report.fence_readback is not None and report.fence_readback.n_exact == len(pkg.fence)
    assert len(stored) == len(pkg.items) and len(fence) == len(pkg.fence)



def test_fixture_recording_is_current(vehicle: SitlProcess, tmp_path: Path) -> None:
    """The edge-case recording repeats on this SITL (the model tests rely on those files)."""
    from tests._sitl import load_fixture, package_from_json, stored_items

    doc = load_fixture("edge")
    pkg = package_from_json(doc)
    upload_package_sync(pkg, vehicle.url, timeout_s=30.0)
    stored, fence = _stored(vehicle)
    assert stored[1:] == stored_items(doc, "mission_stored")[1:]
    assert fence == stored_items(doc, "fence_stored")
