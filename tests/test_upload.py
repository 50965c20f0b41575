"""Upload, read-back and the simulated vehicle, over real MAVLink on loopback.

Every vehicle here runs in a separate process (``python -m gcsplan.testvehicle``) unless the
test is about the in-process helper; ports come from binding port 0.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.errors import (
    LinkLostError,
    MissionFileError,
    ProfileMismatchError,
    ReadbackMismatchError,
    UploadError,
    VehicleNotFoundError,
    VehicleRejectedError,
)
from gcsplan.export.readers import load_package_file
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, RawItem
from gcsplan.testvehicle import start_sim_vehicle_in_thread
from gcsplan.upload import storage
from gcsplan.upload.readback import compare_readback
from gcsplan.upload.session import upload_package_sync

_HERE = Path(__file__).resolve().parent
if str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))

from _sim import (  # noqa: E402
    HOME_ALT_M,
    HOME_LAT_DEG,
    HOME_LON_DEG,
    LossyUdpRelay,
    free_udp_port,
    make_package,
    vehicle_process,
)

# The vehicle's home differs from the package's planned home: ArduPilot must replace item 0.
VEHICLE_HOME = (HOME_LAT_DEG + 0.0012345, HOME_LON_DEG - 0.0006789, HOME_ALT_M + 3.5)


@pytest.fixture
def sim_logs(tmp_path: Path) -> Path:
    return tmp_path


# --------------------------------------------------------------------------------------
# Round trips and autopilot behaviours
# --------------------------------------------------------------------------------------


def test_ardupilot_paper_sized_mission_round_trip(sim_logs: Path) -> None:
    pkg = make_package("ardupilot", 60, n_fence=4)
    seen: list[tuple[int, int]] = []
    with vehicle_process("ardupilot", sim_logs, home=VEHICLE_HOME) as vehicle:
        report = upload_package_sync(pkg, vehicle.url, progress=lambda done, total: seen.append((done, total)))
        log = vehicle.log()
    assert report.readback_ok
    assert report.vehicle_autopilot == "ardupilot"
    assert report.vehicle_type == "FIXED_WING"
    assert report.system_id == 1
    assert report.profile == "ardupilot" and report.note == ""
    assert report.n_mission_items == 61 and report.n_fence_items == 4
    # Item 0 came back as the vehicle's home, not the placeholder that was sent.
    mission = report.mission_readback
    assert mission.n_skipped == 1 and mission.n_received == 61
    assert f"{VEHICLE_HOME[0]:.7f}, {VEHICLE_HOME[1]:.7f}" in mission.notes[0]
    # The storage rounding (87.6 m pass radius → 87 m, cm altitudes, *_INT frames) was tolerated.
    assert mission.n_within_tolerance == 60
    assert any("param3 as whole metres" in n for n in mission.notes)
    assert any("NAV_TAKEOFF pitch in whole degrees (1×)" in n for n in mission.notes)
    assert report.fence_readback is not None and report.fence_readback.n_exact == 4
    # Progress reached the end and never went backwards.
    assert seen[-1] == (61, 61)
    assert all(a[0] <= b[0] for a, b in itertools.pairwise(seen))
    assert "mission upload accepted: 61 items" in log
    assert log.count("exclusion circle") == 4
    assert f"item 0: home {VEHICLE_HOME[0]:.7f}" in log


def test_px4_round_trip_has_no_home_item(sim_logs: Path) -> None:
    pkg = make_package("px4", 60, n_fence=2)
    with vehicle_process("px4", sim_logs) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
        log = vehicle.log()
    assert report.vehicle_autopilot == "px4" and report.profile == "px4"
    assert report.mission_readback.n_skipped == 0 and report.mission_readback.n_received == 60
    assert report.readback_ok
    assert "mission upload accepted: 60 items" in log
    assert "item 0: home" not in log


def test_generic_vehicle_gets_the_files_profile(sim_logs: Path) -> None:
    """MissionRawServer announces a generic autopilot: the package's profile is used and said so."""
    pkg = make_package("ardupilot", 60, n_fence=3)
    with vehicle_process("generic", sim_logs) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
    assert report.vehicle_autopilot == "generic"
    assert report.profile == "ardupilot"
    assert "generic autopilot" in report.note and "'ardupilot'" in report.note
    # MissionRawServer stores exactly what it receives, including the home placeholder.
    assert report.mission_readback.n_exact == 61 and report.mission_readback.n_skipped == 0
    assert report.fence_readback is not None and report.fence_readback.ok


@pytest.mark.parametrize("autopilot", ["ardupilot", "generic"])
def test_600_item_mission(sim_logs: Path, autopilot: str) -> None:
    pkg = make_package("ardupilot", 600)  # 601 items with home: fits ArduPilot's 655
    with vehicle_process(autopilot, sim_logs) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
    assert report.readback_ok and report.n_mission_items == 601
    assert report.mission_readback.n_received == 601


def test_ardupilot_refuses_656_items(sim_logs: Path) -> None:
    accepted = make_package("ardupilot", 654)  # 655 with home: the limit
    refused = make_package("ardupilot", 655)  # 656
    with vehicle_process("ardupilot", sim_logs) as vehicle:
        assert upload_package_sync(accepted, vehicle.url).readback_ok
        with pytest.raises(VehicleRejectedError) as info:
            upload_package_sync(refused, vehicle.url)
        log = vehicle.log()
    err = info.value
    assert err.result == "TOO_MANY_MISSION_ITEMS"
    assert "too many items" in str(err) and "656 items sent" in str(err) and "655" in str(err)
    assert "rejected the upload" in err.vehicle_state and "ArduPilot may hold a mix" in err.vehicle_state
    assert "only 655 are supported" in log


def test_px4_refuses_600_items(sim_logs: Path) -> None:
    with vehicle_process("px4", sim_logs) as vehicle, pytest.raises(VehicleRejectedError) as info:
        upload_package_sync(make_package("px4", 600), vehicle.url)
    assert info.value.result == "TOO_MANY_MISSION_ITEMS"
    assert "PX4 boards hold 500 items" in str(info.value)


def test_px4_refuses_terrain_frame(sim_logs: Path) -> None:
    pkg = make_package("px4", 20, frame=mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT)
    with vehicle_process("px4", sim_logs) as vehicle, pytest.raises(VehicleRejectedError) as info:
        upload_package_sync(pkg, vehicle.url)
    assert "command or frame the vehicle does not support" in str(info.value)
    assert "rejected" in info.value.vehicle_state


@pytest.mark.parametrize(("vehicle_ap", "pkg_profile"), [("ardupilot", "px4"), ("px4", "ardupilot")])
def test_profile_mismatch_sends_nothing(sim_logs: Path, vehicle_ap: str, pkg_profile: str) -> None:
    with vehicle_process(vehicle_ap, sim_logs) as vehicle:
        with pytest.raises(ProfileMismatchError) as info:
            upload_package_sync(make_package(pkg_profile, 10), vehicle.url, timeout_s=5.0)
        log = vehicle.log()
    message = str(info.value)
    assert f"encoded for the {pkg_profile} profile" in message and f"--autopilot {vehicle_ap}" in message
    assert "unchanged" in info.value.vehicle_state
    assert "upload of" not in log  # the vehicle never saw a MISSION_COUNT


def test_readback_mismatch_is_an_error(sim_logs: Path) -> None:
    pkg = make_package("ardupilot", 30)
    with (
        vehicle_process("ardupilot", sim_logs, extra_args=("--fault-readback-seq", "7")) as vehicle,
        pytest.raises(ReadbackMismatchError) as info,
    ):
        upload_package_sync(pkg, vehicle.url)
    assert "mission item 7 z" in str(info.value)
    assert "do not fly it" in info.value.vehicle_state


# --------------------------------------------------------------------------------------
# Faults
# --------------------------------------------------------------------------------------


def test_no_vehicle_times_out_within_timeout_plus_2s() -> None:
    url = f"udpout://127.0.0.1:{free_udp_port()}"  # nothing listens there
    started = time.monotonic()
    with pytest.raises(VehicleNotFoundError) as info:
        upload_package_sync(make_package("ardupilot", 5), url, timeout_s=2.0)
    elapsed_s = time.monotonic() - started
    # it waits the whole timeout for a heartbeat, and gives up within 2 s after it (mavsdk_server's start and stop
    # included)
    assert 2.0 <= elapsed_s <= 2.0 + 2.0, elapsed_s
    assert "within 2 s" in str(info.value)
    assert "no mission was sent" in info.value.vehicle_state and "unchanged" in info.value.vehicle_state


def test_killing_the_vehicle_mid_upload_leaves_mission_undefined(sim_logs: Path) -> None:
    pkg = make_package("ardupilot", 300)
    killed_at: list[int] = []
    with (
        vehicle_process("ardupilot", sim_logs) as vehicle,
        LossyUdpRelay(vehicle.port, delay_s=0.02, drop=0.0) as relay,
    ):

        def kill_midway(done: int, total: int) -> None:
            if done >= 20 and not killed_at:
                vehicle.kill()
                killed_at.append(done)

        with pytest.raises(LinkLostError) as info:
            upload_package_sync(pkg, relay.gcs_url, message_timeout_s=0.4, retries=2, progress=kill_midway)
        assert vehicle.proc.wait(5) == -signal.SIGKILL
    assert killed_at and killed_at[0] < 300
    assert "mission upload" in str(info.value)
    assert "now undefined and must be uploaded again" in info.value.vehicle_state


def test_message_timeout_is_applied() -> None:
    """A vehicle that hears nothing but heartbeats: mavsdk gives up after 5 per-message timeouts."""
    with start_sim_vehicle_in_thread("ardupilot") as url:
        port = int(url.rsplit(":", 1)[1])
        with LossyUdpRelay(port, delay_s=0.0, drop=0.0, drop_gcs_msgids=frozenset({44})) as relay:  # MISSION_COUNT
            for message_timeout_s in (0.2, 1.2):
                with pytest.raises(LinkLostError) as info:
                    upload_package_sync(
                        make_package("ardupilot", 5), relay.gcs_url, message_timeout_s=message_timeout_s, retries=0
                    )
                assert f"per-message timeout of {message_timeout_s:g} s" in str(info.value)
    # how long each timeout takes is measured by tools/bench_timing.py, not asserted here


#: the mission protocol's messages: MISSION_ITEM, _REQUEST, _COUNT, _ACK, _REQUEST_INT, _ITEM_INT, _REQUEST_LIST
_MISSION_MSGIDS = frozenset({39, 40, 44, 47, 51, 73, 43})


def test_upload_through_delaying_lossy_relay(sim_logs: Path) -> None:
    """100 ms each way and 10 % loss each way (seeded), default timeouts and retries.

    Every lost mission message costs a retry time-out (the vehicle's 1 s re-request, mavsdk's 1.5 s per-message
    time-out), so the time grows with the losses, not the items: 20 waypoints lose about a dozen mission
    messages (12 waypoints: about 20 s; 60 took 70 s and proved no more). The relay counts what it lost by message id.
    """
    pkg = make_package("ardupilot", 12, n_fence=3)
    with (
        vehicle_process("ardupilot", sim_logs) as vehicle,
        LossyUdpRelay(vehicle.port, delay_s=0.1, drop=0.1, seed=7) as relay,
    ):
        report = upload_package_sync(pkg, relay.gcs_url)
        dropped, lost = relay.dropped, relay.lost(_MISSION_MSGIDS)
    assert dropped >= 5 and sum(lost) >= 3, (dropped, lost)  # the link really lost mission messages
    assert report.readback_ok
    assert report.mission_readback.n_received == 13
    assert report.fence_readback is not None and report.fence_readback.n_exact == 3


@pytest.mark.parametrize("autopilot", ["px4", "generic"])
def test_sim_vehicle_exits_0_on_sigint_and_sigterm(sim_logs: Path, autopilot: str) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        with vehicle_process(autopilot, sim_logs) as vehicle:
            vehicle.proc.send_signal(sig)
            assert vehicle.proc.wait(5) == 0
            assert "sim-vehicle stopped" in vehicle.log()


def test_sim_vehicle_bad_url_exits_1() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "gcsplan.testvehicle", "--connect", "udpin://127.0.0.1", "--autopilot", "px4"],
        capture_output=True,
        text=True,
        timeout=30,
        cwd=str(_HERE.parent),
        env={**os.environ, "PYTHONPATH": str(_HERE.parent)},
    )
    assert proc.returncode == 1
    assert "needs HOST:PORT" in proc.stderr


@pytest.mark.parametrize("autopilot", ["px4", "generic"])
def test_in_process_vehicle_for_gcsplan_run(autopilot: str) -> None:
    pkg = make_package("px4", 25, n_fence=1)
    threads_before = threading.active_count()
    with start_sim_vehicle_in_thread(autopilot) as url:
        assert url.startswith("udpout://127.0.0.1:")
        report = upload_package_sync(pkg, url)
    assert report.readback_ok and report.vehicle_autopilot == autopilot and report.profile == "px4"
    deadline = time.monotonic() + 5.0
    while threading.active_count() > threads_before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert threading.active_count() <= threads_before  # the vehicle thread has ended


# --------------------------------------------------------------------------------------
# compare_readback on altered item lists
# --------------------------------------------------------------------------------------


def _wp(seq: int, **changes: float) -> RawItem:
    base = RawItem(
        seq=seq,
        frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command=mavlink2.MAV_CMD_NAV_WAYPOINT,
        param2=30.0,
        param3=12.7,
        param4=math.nan,
        x=473977000 + seq,
        y=85456000 - seq,
        z=120.25,
    )
    return replace(base, **changes)  # type: ignore[arg-type]


def test_compare_generic_is_exact() -> None:
    sent = [_wp(0, current=1), _wp(1), _wp(2)]
    assert compare_readback(sent, sent, "generic").ok
    shifted = [sent[0], replace(sent[1], x=sent[1].x + 1), sent[2]]
    result = compare_readback(sent, shifted, "generic")
    assert not result.ok and [(d.seq, d.field) for d in result.differences] == [(1, "x")]
    assert not compare_readback(sent, sent[:2], "generic").ok  # count differs
    assert not compare_readback(sent, [*sent[:2], replace(sent[2], command=17)], "generic").ok
    # current is vehicle state, not mission content
    assert compare_readback(sent, [replace(sent[0], current=0), *sent[1:]], "generic").ok


def test_compare_ardupilot_storage_tolerances() -> None:
    home = _wp(0, current=1, frame=mavlink2.MAV_FRAME_GLOBAL)
    sent = [home, _wp(1), _wp(2, param3=300.0), _wp(3, param3=-5.0)]
    stored = [
        replace(home, x=1, y=2, z=400.0),  # ArduPilot's home: not compared
        replace(sent[1], frame=3, param3=12.0, param4=0.0),
        replace(sent[2], frame=3, param3=255.0, param4=0.0),
        replace(sent[3], frame=3, param3=255.0, param4=0.0, z=120.24),
    ]
    result = compare_readback(sent, stored, "ardupilot")
    assert result.ok, result.differences
    assert result.n_skipped == 1 and result.n_within_tolerance == 3
    bad = compare_readback(sent, [stored[0], replace(stored[1], param3=11.0), *stored[2:]], "ardupilot")
    assert [(d.seq, d.field) for d in bad.differences] == [(1, "param3")]
    bad_z = compare_readback(sent, [*stored[:3], replace(stored[3], z=120.3)], "ardupilot")
    assert [(d.seq, d.field) for d in bad_z.differences] == [(3, "z")]
    bad_frame = compare_readback(sent, [stored[0], replace(stored[1], frame=0), *stored[2:]], "ardupilot")
    assert [(d.seq, d.field) for d in bad_frame.differences] == [(1, "frame")]


def test_compare_ardupilot_loiter_radii() -> None:
    turns = RawItem(
        seq=1,
        frame=3,
        command=mavlink2.MAV_CMD_NAV_LOITER_TURNS,
        param1=2.5,
        param3=-305.0,
        x=1,
        y=2,
        z=100.0,
    )
    home = _wp(0, current=1)
    ok = compare_readback([home, turns], [home, replace(turns, param1=2.0, param3=-300.0)], "ardupilot")
    assert ok.ok
    wrong_sign = compare_readback([home, turns], [home, replace(turns, param1=2.0, param3=300.0)], "ardupilot")
    assert not wrong_sign.ok
    too_far = compare_readback([home, turns], [home, replace(turns, param1=2.0, param3=-290.0)], "ardupilot")
    assert not too_far.ok


def test_compare_fence_exact() -> None:
    circle = RawItem(
        seq=0, frame=0, command=mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, param1=319.85, x=1, y=2,
        mission_type=MISSION_TYPE_FENCE,
    )  # fmt: skip
    assert compare_readback([circle], [circle], "ardupilot", kind="fence").ok
    assert not compare_readback([circle], [replace(circle, param1=319.0)], "ardupilot", kind="fence").ok


# (sent, read back) pairs observed on ArduPlane SITL (formats.md §0), as field changes on one item.
# Real read-backs recorded as fixtures later go through the same two checks.
_ARDUPLANE_OBSERVED: list[tuple[dict[str, float | int], dict[str, float | int]]] = [
    ({"command": 16, "param2": 12.7, "param3": 12.7}, {"param2": 12.0, "param3": 12.0}),
    ({"command": 16, "param2": 300.0, "param3": 300.0}, {"param2": 255.0, "param3": 255.0}),
    ({"command": 16, "param3": -30.0}, {"param3": 255.0}),
    ({"command": 16, "param1": 5.0, "param4": 45.0}, {"param1": 0.0, "param4": 0.0}),
    ({"command": 18, "param3": 256.0}, {"param3": 250.0}),
    ({"command": 18, "param3": -305.0}, {"param3": -300.0}),
    ({"command": 18, "param3": 2600.0}, {"param3": 2550.0}),
    ({"command": 18, "param1": 0.5}, {"param1": 0.5}),
    ({"command": 18, "param1": 2.5}, {"param1": 2.0}),
    ({"command": 18, "param1": 300.0}, {"param1": 255.0}),
    ({"frame": 6}, {"frame": 3}),
    ({"frame": 5}, {"frame": 0}),
    ({"frame": 11}, {"frame": 10}),
]


@pytest.mark.parametrize(("sent_fields", "stored_fields"), _ARDUPLANE_OBSERVED)
def test_storage_model_matches_observed_arduplane(
    sent_fields: dict[str, float | int], stored_fields: dict[str, float | int]
) -> None:
    """The one storage model predicts what ArduPlane stored, and the read-back accepts it."""
    base = RawItem(seq=1, frame=3, command=16, x=473977419, y=85455938, z=120.0)
    sent = replace(base, **sent_fields)  # type: ignore[arg-type]
    stored = replace(sent, **stored_fields)  # type: ignore[arg-type]
    assert storage.model_differences("ardupilot", sent, stored) == []
    home = RawItem(seq=0, frame=0, command=16, current=1)
    assert compare_readback([home, sent], [home, stored], "ardupilot").ok
    assert storage.stored_item("ardupilot", sent) == stored


# --------------------------------------------------------------------------------------
# Upload sources
# --------------------------------------------------------------------------------------


def _plan_doc(firmware: int) -> dict[str, object]:
    def item(jump_id: int, command: int, params: list[float | None], frame: int = 3) -> dict[str, object]:
        return {
            "type": "SimpleItem",
            "command": command,
            "frame": frame,
            "autoContinue": True,
            "doJumpId": jump_id,
            "params": params,
        }

    return {
        "fileType": "Plan",
        "groundStation": "QGroundControl",
        "version": 1,
        "mission": {
            "version": 2,
            "firmwareType": firmware,
            "vehicleType": 1,
            "cruiseSpeed": 22,
            "hoverSpeed": 5,
            "plannedHomePosition": [HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M],
            "items": [
                item(1, 16, [0, 0, 0, None, 47.39812346, 8.54611111, 100]),
                item(2, 16, [0, 0, 0, None, 47.40012346, 8.54711111, 110]),
                item(3, 177, [1, 2, 0, 0, 0, 0, 0], frame=2),  # DO_JUMP to doJumpId 1, twice
                item(4, 17, [0, 0, -150, 0, 47.40112346, 8.54811111, 120]),
            ],
        },
        "geoFence": {
            "version": 2,
            "circles": [{"circle": {"center": [47.399, 8.543], "radius": 319.85}, "inclusion": False, "version": 1}],
            "polygons": [],
        },
        "rallyPoints": {"points": [], "version": 2},
    }


def test_ardupilot_refuses_nan_loiter_param4(sim_logs: Path) -> None:
    pkg = make_package("ardupilot", 10)
    last = pkg.items[-1]
    assert last.command == mavlink2.MAV_CMD_NAV_LOITER_UNLIM
    broken = replace(pkg, items=(*pkg.items[:-1], replace(last, param4=math.nan)))
    with vehicle_process("ardupilot", sim_logs) as vehicle, pytest.raises(VehicleRejectedError) as info:
        upload_package_sync(broken, vehicle.url)
    assert info.value.result == "INVALID_ARGUMENT" and "NaN" in str(info.value)


def test_load_plan_ardupilot_and_upload(tmp_path: Path, sim_logs: Path) -> None:
    path = tmp_path / "m.plan"
    path.write_text(json.dumps(_plan_doc(3)))
    pkg = load_package_file(path)
    assert pkg.profile == "ardupilot" and pkg.name == "m" and pkg.cruise_speed_m_s == 22.0
    assert len(pkg.items) == 5  # home + 4
    assert pkg.items[0].current == 1 and pkg.items[0].x == round(HOME_LAT_DEG * 1e7)
    assert pkg.items[1].x == 473981235 and pkg.items[1].y == 85461111
    assert math.isnan(pkg.items[1].param4)
    assert pkg.items[3].command == mavlink2.MAV_CMD_DO_JUMP and pkg.items[3].param1 == 1.0  # seq of doJumpId 1
    assert [f.command for f in pkg.fence] == [mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert pkg.fence[0].param1 == 319.85 and pkg.fence[0].mission_type == MISSION_TYPE_FENCE
    with vehicle_process("ardupilot", sim_logs) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
    assert report.readback_ok and report.n_fence_items == 1


def test_load_plan_px4_has_no_home_and_renumbers_jumps(tmp_path: Path) -> None:
    path = tmp_path / "p.plan"
    path.write_text(json.dumps(_plan_doc(12)))
    pkg = load_package_file(path)
    assert pkg.profile == "px4" and len(pkg.items) == 4
    assert pkg.items[0].current == 1 and pkg.items[0].x == 473981235
    assert pkg.items[2].param1 == 0.0  # doJumpId 1 is seq 0 without a home item


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d.update(version=2), "version must be 1, got 2"),
        (lambda d: d["mission"].update(firmwareType=7), "mission.firmwareType must be 0 (generic), 3"),
        (lambda d: d["mission"]["items"][1].update(params=[0, 0, 0]), "mission.items[1].params must have 7"),
        (lambda d: d["mission"]["items"][0]["params"].__setitem__(4, "x"), "mission.items[0].params[4] must be"),
        (lambda d: d["mission"]["items"][2].update(type="ComplexItem", complexItemType="survey"), "'survey'"),
        (lambda d: d["mission"]["items"][2]["params"].__setitem__(0, 9), "doJumpId 9 not found"),
        (lambda d: d["geoFence"].update(version=1), "geoFence.version must be 2, got 1"),
        (lambda d: d.pop("geoFence"), "geoFence is missing"),
        (lambda d: d["geoFence"]["circles"][0]["circle"].update(radius=0), "circle.radius must be > 0"),
    ],
)
def test_load_plan_errors_name_file_field_and_value(tmp_path: Path, mutate: object, expected: str) -> None:
    doc = _plan_doc(3)
    mutate(doc)  # type: ignore[operator]
    path = tmp_path / "bad.plan"
    path.write_text(json.dumps(doc))
    with pytest.raises(MissionFileError) as info:
        load_package_file(path)
    assert str(path) in str(info.value) and expected in str(info.value)


def test_load_plan_invalid_json_names_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.plan"
    path.write_text('{\n  "fileType": "Plan",\n  oops\n}')
    with pytest.raises(MissionFileError, match=r"broken\.plan: line 3 column 3"):
        load_package_file(path)


_WPL = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t47.3977419\t8.5455938\t488.000000\t1\n"
    "1\t0\t3\t22\t15\t0\t0\t0\t47.3990000\t8.5460000\t100.000000\t1\n"
    "2\t0\t3\t16\t0\t0\t0\t0\t47.40012346\t8.54711111\t110.000000\t1\n"
    "3\t0\t3\t17\t0\t0\t-150\t0\t47.4011234\t8.5481111\t120.000000\t1\n"
)


def test_load_waypoints_row0_is_home_and_upload(tmp_path: Path, sim_logs: Path) -> None:
    path = tmp_path / "m.waypoints"
    path.write_text(_WPL)
    pkg = load_package_file(path)
    assert pkg.profile == "ardupilot" and len(pkg.items) == 4 and not pkg.fence
    assert pkg.items[0].current == 1 and pkg.home_alt_m == 488.0
    assert pkg.items[2].x == 474001235 and pkg.items[2].y == 85471111
    with vehicle_process("ardupilot", sim_logs, home=VEHICLE_HOME) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
    assert report.readback_ok and report.n_mission_items == 4
    assert "package has no fence items" in report.fence_note


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("QGC WPL 120\n" + _WPL.split("\n", 1)[1], "line 1: expected the header 'QGC WPL 110', got 'QGC WPL 120'"),
        (_WPL.replace("\t1\n", "\n", 1), "line 2: expected 12 tab-separated fields, got 11"),
        (_WPL.replace("47.3990000", "47.39.9"), "line 3, field 9 (latitude): '47.39.9' is not a number"),
        (_WPL.replace("2\t0\t3\t16", "5\t0\t3\t16"), "line 4, field 1 (index): got 5, expected 2"),
        (_WPL.replace("47.4011234", "147.4"), "line 5, field 9 (latitude): 147.4 is outside -90..90"),
    ],
)
def test_load_waypoints_errors_name_line_and_field(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "bad.waypoints"
    path.write_text(text)
    with pytest.raises(MissionFileError) as info:
        load_package_file(path)
    assert str(path) in str(info.value) and expected in str(info.value)


def test_load_unknown_extension(tmp_path: Path) -> None:
    path = tmp_path / "m.kml"
    path.write_text("")
    with pytest.raises(MissionFileError, match=r"expected \.plan, \.waypoints or a mission YAML"):
        load_package_file(path)


def test_invalid_package_is_refused_before_connecting() -> None:
    pkg = make_package("px4", 5)
    broken = replace(pkg, items=tuple(replace(it, current=0) for it in pkg.items))
    with pytest.raises(UploadError, match="exactly one mission item must have current=1") as info:
        upload_package_sync(broken, "udpout://127.0.0.1:9", timeout_s=1.0)
    assert "unchanged" in info.value.vehicle_state
