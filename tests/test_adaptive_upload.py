"""The adaptive transfer (gcsplan's own mission protocol client, issue 20 part 2) over real links.

Without SITL: the retransmission timer, and uploads to the built-in simulated vehicle (mavsdk's own
``MissionRawServer`` and the pymavlink vehicle) directly and through a delaying, lossy relay.

With ArduPlane SITL (``sitl``; instance 11, real-time speed, one for the module): mission A is uploaded on
serial0; then every test talks to serial1 through a :class:`~tests._links.RadioLink`: a link with a 1.5 s
round trip and 5 % loss each way (where mavsdk's transfer fails), a 57 600-baud SiK radio carrying the
vehicle's telemetry streams, and uploads that cannot finish (a vehicle that refuses an item half-way, a
link that dies), after which the vehicle must hold mission A again, or the error must say it does not.
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.errors import LinkLostError, UploadError, VehicleRejectedError
from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.upload.adaptive import upload_package_adaptive, uses_adaptive_transfer
from gcsplan.upload.mission_protocol import MAX_RTO_S, MIN_RTO_S, RoundTrip
from gcsplan.upload.readback import compare_readback
from tests._links import PROFILES, LinkProfile, RadioLink
from tests._sim import LossyUdpRelay, make_package, vehicle_process
from tests._sitl import NEEDS_SITL, sitl

INSTANCE = 11
SERIAL0_PORT, SERIAL1_PORT = 5870, 5872


# --- the retransmission timer -----------------------------------------------------------------------------

def test_round_trip_timer_follows_the_link() -> None:
    rt = RoundTrip(initial_rto_s=1.5)
    assert rt.rto_s == 1.5 and rt.duplicate_guard_s == 0.0
    for _ in range(30):
        rt.sample(1.5)
    assert 1.5 < rt.rto_s < 1.8  # srtt + 4 rttvar: the variance has decayed
    assert 1.3 < rt.duplicate_guard_s < 1.5  # ArduPilot's 1 s re-request of an item in flight is not answered
    rt.timed_out()
    assert rt.rto_s > 3.0  # doubled
    rt.sample(1.5)
    assert rt.rto_s < 1.8  # a new sample ends the back-off
    fast = RoundTrip()
    for _ in range(10):
        fast.sample(0.001)
    assert fast.rto_s == MIN_RTO_S
    slow = RoundTrip()
    slow.sample(20.0)
    assert slow.rto_s == MAX_RTO_S


def test_transfer_choice() -> None:
    assert uses_adaptive_transfer("serial:///dev/ttyUSB0:57600", "auto")
    assert not uses_adaptive_transfer("udpin://0.0.0.0:14550", "auto")
    assert uses_adaptive_transfer("udpin://0.0.0.0:14550", "adaptive")
    assert not uses_adaptive_transfer("serial:///dev/ttyUSB0:57600", "mavsdk")


# --- the built-in simulated vehicle (mavsdk's MissionRawServer; the pymavlink vehicle) -----------------------

@pytest.mark.parametrize("autopilot", ["ardupilot", "px4", "generic"])
def test_adaptive_upload_to_the_simulated_vehicle(tmp_path: Path, autopilot: str) -> None:
    pkg = make_package(autopilot if autopilot != "generic" else "ardupilot", 30, n_fence=2)
    done: list[int] = []
    with vehicle_process(autopilot, tmp_path) as vehicle:
        report = upload_package_adaptive(pkg, vehicle.url, progress=lambda d, _n: done.append(d))
    assert report.readback_ok and report.mission_readback.n_received == len(pkg.items)
    assert report.fence_readback is not None and report.fence_readback.n_received == 2
    assert done[-1] == len(pkg.items) and done == sorted(done)
    assert "adaptive transfer" in report.link_note and report.identity is not None


def test_adaptive_upload_through_a_lossy_relay(tmp_path: Path) -> None:
    pkg = make_package("ardupilot", 8, n_fence=2)
    with (vehicle_process("ardupilot", tmp_path) as vehicle,
          LossyUdpRelay(vehicle.port, delay_s=0.1, drop=0.1, seed=7) as relay):
        report = upload_package_adaptive(pkg, relay.gcs_url)
        dropped = relay.dropped
    assert dropped >= 3 and report.readback_ok
    assert report.mission_readback.n_received == 9
    assert "round trip 0.2" in report.link_note  # measured: 2 × 100 ms


def test_adaptive_upload_finds_no_vehicle() -> None:
    from tests._sim import free_udp_port

    with pytest.raises(UploadError, match="no autopilot answered") as info:
        upload_package_adaptive(make_package("ardupilot", 3), f"udpout://127.0.0.1:{free_udp_port()}", timeout_s=1.0)
    assert info.value.vehicle_state.startswith("unchanged")


# --- ArduPlane SITL at real-time speed ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def vehicle_a(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """SITL 11 at speed-up 1 holding mission A (uploaded on serial0 once the vehicle is ready)."""
    from gcsplan.sitl.run import upload_when_ready

    with sitl(INSTANCE, speedup=1.0, tmp=tmp_path_factory.mktemp("adaptive")) as proc:
        assert proc.port == SERIAL0_PORT
        mission_a = make_package("ardupilot", 8, n_fence=2, spacing_m=120.0)
        upload_when_ready(mission_a, f"tcpout://127.0.0.1:{SERIAL0_PORT}")
        yield {"proc": proc, "a": mission_a}


def _stored() -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    """Mission and fence as SITL's serial0 holds them (an independent reader: gcsplan.sitl.flight)."""
    from gcsplan.sitl.flight import connect, download_items

    mav = connect(SERIAL0_PORT)
    try:
        return download_items(mav, timeout_s=20.0), download_items(mav, mission_type=1, timeout_s=20.0)
    finally:
        mav.close()


def _holds(pkg: MissionPackage) -> bool:
    mission, fence = _stored()
    return (compare_readback(pkg.items, mission, "ardupilot", kind="mission").ok
            and compare_readback(pkg.fence, fence, "ardupilot", kind="fence").ok)


def _restore_a(vehicle_a: dict[str, Any]) -> None:
    if not _holds(vehicle_a["a"]):
        upload_package_adaptive(vehicle_a["a"], f"tcpout://127.0.0.1:{SERIAL0_PORT}")


@pytest.mark.sitl
@NEEDS_SITL
def test_long_round_trip_with_loss(vehicle_a: dict[str, Any]) -> None:
    """1.5 s round trip with jitter (frames overtake each other), 5 % loss each way: mavsdk's transfer gives up,
    the adaptive one completes."""
    from gcsplan.upload.session import upload_package_sync

    profile = PROFILES["long-rtt"]
    pkg = make_package("ardupilot", 5, n_fence=1)
    with RadioLink(SERIAL1_PORT, profile, seed=3) as link, pytest.raises(UploadError):
        upload_package_sync(pkg, link.gcs_url)  # ArduPlane's re-requests cross the items: INVALID_SEQUENCE
    _restore_a(vehicle_a)
    with RadioLink(SERIAL1_PORT, profile, seed=4) as link:
        t0 = time.monotonic()
        report = upload_package_adaptive(pkg, link.gcs_url)
        elapsed_s = time.monotonic() - t0
        dropped = link.dropped
    print(f"{profile.describe()}: {len(pkg.items)} + {len(pkg.fence)} items in {elapsed_s:.1f} s; {report.link_note}")
    assert dropped >= 3 and report.readback_ok and _holds(pkg)
    assert re.search(r"round trip 1\.[3-7]\d s", report.link_note)  # measured: 1.4 s + the jitter


@pytest.mark.sitl
@NEEDS_SITL
def test_sik_radio_with_telemetry(vehicle_a: dict[str, Any]) -> None:
    """57 600 baud shared both ways, the vehicle streaming its telemetry at 4 Hz beside the transfer."""
    profile = PROFILES["sik-57600"]
    pkg = make_package("ardupilot", 30, n_fence=2)
    with RadioLink(SERIAL1_PORT, profile, seed=5) as link:
        time.sleep(1.5)
        before = link.forwarded
        time.sleep(1.5)
        telemetry_per_s = (link.forwarded - before) / 1.5
        report = upload_package_adaptive(pkg, link.gcs_url)
    print(f"{profile.describe()}: {telemetry_per_s:.0f} frames/s of telemetry; {report.link_note}")
    assert telemetry_per_s > 20  # the streams really share the radio
    assert report.readback_ok and _holds(pkg)


@pytest.mark.sitl
@NEEDS_SITL
def test_refused_half_way_leaves_the_previous_mission(vehicle_a: dict[str, Any]) -> None:
    """ArduPlane refuses item 6 (an unknown command) after replacing 0-5: gcsplan puts mission A back."""
    _restore_a(vehicle_a)
    good = make_package("ardupilot", 12, n_fence=2)
    items = list(good.items)
    items[6] = dataclasses.replace(items[6], command=31999)
    bad = dataclasses.replace(good, items=tuple(items))
    with (RadioLink(SERIAL1_PORT, LinkProfile(name="loopback", one_way_s=0.0, drop=0.0)) as link,
          pytest.raises(VehicleRejectedError, match="at item 6") as info):
        upload_package_adaptive(bad, link.gcs_url)
    assert info.value.vehicle_state.startswith("restored: the vehicle holds its previous mission")
    assert _holds(vehicle_a["a"])  # read back on another channel


@pytest.mark.sitl
@NEEDS_SITL
def test_dead_link_says_the_mission_is_undefined(vehicle_a: dict[str, Any]) -> None:
    """The link dies after a few items: no restore is possible, and the state says what the vehicle may hold."""
    _restore_a(vehicle_a)
    pkg = make_package("ardupilot", 20)

    class Dying(RadioLink):
        forwarded_items = 0

        def _deliver(self, frame: tuple[bool, bytes]) -> None:
            if self.forwarded_items >= 5:
                return  # the radio is gone both ways
            if frame[0] and len(frame[1]) > 9 and frame[1][0] == 0xFD and frame[1][7] == 73:
                self.forwarded_items += 1  # MISSION_ITEM_INT
            super()._deliver(frame)

    with (Dying(SERIAL1_PORT, LinkProfile(name="dying", one_way_s=0.01, drop=0.0)) as link,
          pytest.raises(LinkLostError, match="link was lost") as info):
        upload_package_adaptive(pkg, link.gcs_url)
    assert info.value.vehicle_state.startswith("undefined: the link to the vehicle was lost")
    assert not _holds(vehicle_a["a"])  # true: the vehicle holds neither mission A ...
    assert not _holds(pkg)  # ... nor the new one


def test_cli_upload_and_check_with_the_adaptive_transfer(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from gcsplan.cli import main
    from gcsplan.export.wpl import dumps_wpl

    pkg = make_package("ardupilot", 9)
    path = tmp_path / "m.waypoints"
    path.write_text(dumps_wpl(pkg))
    with vehicle_process("ardupilot", tmp_path) as vehicle:
        assert main(["upload", str(path), "--connect", vehicle.url, "--transfer", "adaptive"]) == 0
        out = capsys.readouterr().out
        assert "adaptive transfer (gcsplan's mission protocol client): round trip" in out
        assert "retransmission time-out" in out and "match" in out
        assert main(["check", str(path), "--connect", vehicle.url, "--transfer", "adaptive"]) == 0
        assert "the vehicle holds exactly the mission" in capsys.readouterr().out


def test_refused_at_the_count_leaves_the_mission_unchanged(tmp_path: Path) -> None:
    """More items than the vehicle holds: NO_SPACE at MISSION_COUNT; the read-back proves nothing changed."""
    with vehicle_process("ardupilot", tmp_path) as vehicle:
        upload_package_adaptive(make_package("ardupilot", 5), vehicle.url, fence=False)
        with pytest.raises(VehicleRejectedError, match="MAV_MISSION_NO_SPACE") as info:
            upload_package_adaptive(make_package("ardupilot", 700), vehicle.url, fence=False)
    assert info.value.vehicle_state == ("unchanged: the vehicle still holds its previous mission (6 items), checked "
                                        "by reading it back")
    assert "not even home" not in str(info.value)
