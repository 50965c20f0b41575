"""Rally points over the adaptive transfer (issue 19, part 5): uploaded after mission and fence, read back, compared.

Without SITL: the built-in simulated vehicles (ArduPilot's and PX4's storage) directly and through a delaying,
lossy relay; a PX4 vehicle that has no room for the rally points (NO_SPACE at the count), after which its mission
and fence must be the previous ones again and the error must say so, plan by plan.

With ArduPlane SITL (``sitl``; instance 21, real-time speed, one for the module): a mission with rally points
over a 1.5 s round trip with 5 % loss and over a 57 600-baud SiK radio, checked on serial0 by an independent
reader (``gcsplan.sitl.flight.download_items``); a rally upload the vehicle refuses half-way (it has replaced
the first point already), after which mission, fence and rally points are the previous ones again; a link that
dies during the rally upload; and a real export (``export.rally: auto``) through ``gcsplan upload --transfer
adaptive`` of its ``mission.plan``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.errors import LinkLostError, VehicleRejectedError
from gcsplan.export.rally import MAV_CMD_NAV_RALLY_POINT, rally_items
from gcsplan.mavlink.items import MISSION_TYPE_RALLY, MissionPackage, RawItem
from gcsplan.upload.adaptive import upload_package_adaptive
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.storage import PX4_RALLY_CAPACITY
from tests._links import PROFILES, LinkProfile, RadioLink
from tests._sim import HOME_LAT_DEG, HOME_LON_DEG, LossyUdpRelay, make_package, vehicle_process
from tests._sitl import NEEDS_SITL, sitl

INSTANCE = 21
SERIAL0_PORT, SERIAL1_PORT = 5970, 5972


def _with_rally(pkg: MissionPackage, n_points: int, altitude_m: float = 100.0, east_m: float = 0.0
                ) -> MissionPackage:
    """``pkg`` with ``n_points`` rally points on a line north of home (300 m apart, ``east_m`` east)."""
    lon_m = 111_320.0 * math.cos(math.radians(HOME_LAT_DEG))
    pts = [(HOME_LAT_DEG + 300.0 * (k + 1) / 111_320.0, HOME_LON_DEG + east_m / lon_m) for k in range(n_points)]
    return dataclasses.replace(pkg, rally=rally_items(pts, altitude_m))


def _same_points(sent: tuple[RawItem, ...], stored: tuple[RawItem, ...]) -> bool:
    """The stored rally points are the package's, field by field (lat/lon degE7, altitude, command, frame)."""
    return [(r.x, r.y, r.z, r.command) for r in sent] == [(r.x, r.y, r.z, r.command) for r in stored]


def _download(url: str) -> tuple[tuple[RawItem, ...], ...]:
    """Mission, fence and rally points the vehicle on ``url`` holds (gcsplan's mission protocol client)."""
    from gcsplan.upload.adaptive import _open

    link = _open(url, None, 10.0)
    try:
        client = link.client(1.0)
        return tuple(client.download(t) for t in (0, 1, MISSION_TYPE_RALLY))
    finally:
        link.close()


# --- the built-in simulated vehicles -------------------------------------------------------------------------

@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_rally_points_go_up_and_are_read_back(tmp_path: Path, autopilot: str) -> None:
    pkg = _with_rally(make_package(autopilot, 10, n_fence=2), 3)
    with (vehicle_process(autopilot, tmp_path) as vehicle,
          LossyUdpRelay(vehicle.port, delay_s=0.05, drop=0.1, seed=11) as relay):
        report = upload_package_adaptive(pkg, relay.gcs_url)
    assert report.readback_ok and report.rally_readback is not None
    assert (report.rally_readback.n_sent, report.rally_readback.n_received) == (3, 3)
    assert report.rally_readback.kind == "rally" and not report.rally_readback.differences
    assert "read-back rally: match — 3 items" in "\n".join(report.summary_lines())


def test_a_package_without_rally_points_leaves_the_vehicles(tmp_path: Path) -> None:
    with vehicle_process("ardupilot", tmp_path) as vehicle:
        upload_package_adaptive(_with_rally(make_package("ardupilot", 5), 2), vehicle.url)
        report = upload_package_adaptive(make_package("ardupilot", 6), vehicle.url)
        stored = _download(vehicle.url)[2]
    assert report.rally_readback is None and "rally" not in "\n".join(report.summary_lines())
    assert len(stored) == 2  # the earlier rally points are still there


def test_no_room_for_the_rally_points_restores_mission_and_fence(tmp_path: Path) -> None:
    """PX4 holds at most PX4_RALLY_CAPACITY rally points: NO_SPACE at the rally COUNT, after the new mission and
    fence were accepted; gcsplan puts the previous mission and fence back and says which plan is in which state."""
    before = _with_rally(make_package("px4", 4, n_fence=1), 2)
    too_many = _with_rally(make_package("px4", 7, n_fence=2), PX4_RALLY_CAPACITY + 1)
    with vehicle_process("px4", tmp_path) as vehicle:
        upload_package_adaptive(before, vehicle.url)
        with pytest.raises(VehicleRejectedError, match="rally points upload: MAV_MISSION_NO_SPACE") as info:
            upload_package_adaptive(too_many, vehicle.url)
        mission, fence, rally = _download(vehicle.url)
    n_mission = len(before.items)
    assert info.value.vehicle_state == (
        f"restored: the vehicle holds its previous mission ({n_mission} items) and fence (1 item) again, uploaded by "
        "gcsplan after the failure of the rally points upload and checked by reading them back; unchanged: its rally "
        "points (2 items)")
    assert compare_readback(before.items, mission, "px4").ok  # what the vehicle holds, read again
    assert compare_readback(before.fence, fence, "px4", kind="fence").ok
    assert compare_readback(before.rally, rally, "px4", kind="rally").ok


# --- ArduPlane SITL at real-time speed ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def vehicle_a(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """SITL 21 at speed-up 1 holding mission A with three rally points (uploaded on serial0 once ready)."""
    from gcsplan.sitl.run import upload_when_ready

    with sitl(INSTANCE, speedup=1.0, tmp=tmp_path_factory.mktemp("adaptive_rally")) as proc:
        assert proc.port == SERIAL0_PORT
        mission_a = make_package("ardupilot", 8, n_fence=2, spacing_m=120.0)
        upload_when_ready(mission_a, f"tcpout://127.0.0.1:{SERIAL0_PORT}")
        mission_a = _with_rally(mission_a, 3, altitude_m=90.0, east_m=-200.0)
        upload_package_adaptive(mission_a, f"tcpout://127.0.0.1:{SERIAL0_PORT}")
        yield {"proc": proc, "a": mission_a}


def _stored() -> tuple[tuple[RawItem, ...], tuple[RawItem, ...], tuple[RawItem, ...]]:
    """Mission, fence and rally points as SITL's serial0 holds them (an independent reader: gcsplan.sitl.flight)."""
    from gcsplan.sitl.flight import connect, download_items

    mav = connect(SERIAL0_PORT)
    try:
        return (download_items(mav, timeout_s=20.0), download_items(mav, mission_type=1, timeout_s=20.0),
                download_items(mav, mission_type=MISSION_TYPE_RALLY, timeout_s=20.0))
    finally:
        mav.close()


def _holds(pkg: MissionPackage) -> bool:
    mission, fence, rally = _stored()
    return (compare_readback(pkg.items, mission, "ardupilot", kind="mission").ok
            and compare_readback(pkg.fence, fence, "ardupilot", kind="fence").ok
            and compare_readback(pkg.rally, rally, "ardupilot", kind="rally").ok and _same_points(pkg.rally, rally))


def _restore_a(vehicle_a: dict[str, Any]) -> None:
    if not _holds(vehicle_a["a"]):
        upload_package_adaptive(vehicle_a["a"], f"tcpout://127.0.0.1:{SERIAL0_PORT}")


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.parametrize("profile_name", ["long-rtt", "sik-57600"])
def test_rally_points_over_a_slow_link(vehicle_a: dict[str, Any], profile_name: str) -> None:
    """Mission, fence and five rally points over a 1.5 s round trip with loss, and over a SiK radio; serial0 then
    holds exactly the package's rally points."""
    _restore_a(vehicle_a)
    profile = PROFILES[profile_name]
    pkg = _with_rally(make_package("ardupilot", 6, n_fence=1), 5, altitude_m=120.0, east_m=150.0)
    with RadioLink(SERIAL1_PORT, profile, seed=8) as link:
        t0 = time.monotonic()
        report = upload_package_adaptive(pkg, link.gcs_url)
        elapsed_s = time.monotonic() - t0
    print(f"{profile.describe()}: {len(pkg.items)} + {len(pkg.fence)} + {len(pkg.rally)} rally items in "
          f"{elapsed_s:.1f} s (upload {report.upload_time_s:.1f} s, read-back {report.readback_time_s:.1f} s); "
          f"{report.link_note}")
    assert report.rally_readback is not None and report.rally_readback.ok
    assert report.rally_readback.n_exact == 5  # ArduPlane stores them exactly
    _mission, _fence, rally = _stored()
    assert _same_points(pkg.rally, rally) and not _same_points(vehicle_a["a"].rally, rally)
    assert all(r.command == MAV_CMD_NAV_RALLY_POINT for r in rally)


@pytest.mark.sitl
@NEEDS_SITL
def test_rally_refused_half_way_restores_all_three(vehicle_a: dict[str, Any]) -> None:
    """ArduPlane refuses rally point 2 (latitude out of range) after storing points 0 and 1 over mission A's: gcsplan
    puts mission A's mission, fence and rally points back, and the error says so."""
    _restore_a(vehicle_a)
    good = _with_rally(make_package("ardupilot", 12, n_fence=1), 4)
    rally = list(good.rally)
    rally[2] = dataclasses.replace(rally[2], x=1_900_000_000)  # 190°: ArduPilot answers INVALID_PARAM5_X
    bad = dataclasses.replace(good, rally=tuple(rally))
    with (RadioLink(SERIAL1_PORT, LinkProfile(name="loopback", one_way_s=0.0, drop=0.0)) as link,
          pytest.raises(VehicleRejectedError, match="rejected the rally points upload at item 2") as info):
        upload_package_adaptive(bad, link.gcs_url)
    print(info.value, "|", info.value.vehicle_state)
    a = vehicle_a["a"]
    assert info.value.vehicle_state == (
        f"restored: the vehicle holds its previous mission ({len(a.items)} items), fence (2 items) and rally points "
        "(3 items) again, uploaded by gcsplan after the failure of the rally points upload and checked by reading "
        "them back")
    assert _holds(a)  # read back on another channel


@pytest.mark.sitl
@NEEDS_SITL
def test_link_lost_in_the_rally_upload_says_what_the_vehicle_holds(vehicle_a: dict[str, Any]) -> None:
    """The link dies after the mission, the fence and one rally point: the state names the new mission and fence
    (which the vehicle does hold) and rally points that may be partly replaced."""
    _restore_a(vehicle_a)
    pkg = _with_rally(make_package("ardupilot", 5, n_fence=1), 3, east_m=400.0)
    n_before_rally = len(pkg.items) + len(pkg.fence)

    class Dying(RadioLink):
        forwarded_items = 0

        def _deliver(self, frame: tuple[bool, bytes]) -> None:
            if self.forwarded_items >= n_before_rally + 1:
                return  # the radio is gone both ways
            if frame[0] and len(frame[1]) > 9 and frame[1][0] == 0xFD and frame[1][7] == 73:
                self.forwarded_items += 1  # MISSION_ITEM_INT
            super()._deliver(frame)

    with (Dying(SERIAL1_PORT, LinkProfile(name="dying", one_way_s=0.01, drop=0.0)) as link,
          pytest.raises(LinkLostError, match="rally points upload") as info):
        upload_package_adaptive(pkg, link.gcs_url)
    assert info.value.vehicle_state.startswith(
        "undefined: the link to the vehicle was lost during the rally points upload; it holds the new mission and "
        "fence (accepted, not read back) and may hold part of the new rally points")
    mission, fence, rally = _stored()
    assert compare_readback(pkg.items, mission, "ardupilot").ok  # true: the new mission ...
    assert compare_readback(pkg.fence, fence, "ardupilot", kind="fence").ok  # ... and fence
    assert not _same_points(pkg.rally, rally) and not _same_points(vehicle_a["a"].rally, rally)  # a mix


@pytest.mark.sitl
@NEEDS_SITL
def test_an_exported_plan_with_rally_points_goes_up_adaptively(vehicle_a: dict[str, Any], tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    """``export.rally: auto`` places rally points; ``gcsplan upload mission.plan --transfer adaptive`` sends them
    (from the .plan's rallyPoints) over the slow link, and serial0 holds the .plan's points."""
    import json

    from gcsplan.cli import main
    from gcsplan.export.qgc_plan import read_plan
    from tests.helpers import with_rally
    from tests.test_returns_sitl import SHORT

    out = tmp_path / "out"
    assert main(["-q", "plan", str(with_rally(SHORT, tmp_path / "in")), "-o", str(out)]) == 0
    plan = out / "mission.plan"
    points = json.loads(plan.read_text())["rallyPoints"]["points"]
    assert points  # the stock returns of this mission cross a zone
    pkg = read_plan(plan)
    capsys.readouterr()
    with RadioLink(SERIAL1_PORT, PROFILES["sik-57600"], seed=9) as link:
        t0 = time.monotonic()
        rc = main(["upload", str(plan), "--connect", link.gcs_url, "--transfer", "adaptive"])
        elapsed_s = time.monotonic() - t0
    text = capsys.readouterr().out
    print(f"exported plan: {len(pkg.items)} + {len(pkg.fence)} + {len(points)} rally items in {elapsed_s:.1f} s")
    assert rc == 0, text  # 0 only when the read-back matched, the rally points' too
    assert f"rally: match — {len(points)} items" in text  # the summary's read-back rows name the rally points
    _mission, _fence, rally = _stored()
    assert _same_points(pkg.rally, rally)
    assert [(r.x, r.y) for r in rally] == [(round(p[0] * 1e7), round(p[1] * 1e7)) for p in points]
