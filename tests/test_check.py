"""``gcsplan check``: the vehicle still holds a file's mission and fence, read back without changing anything.

Against the built-in simulated vehicle (no SITL), ArduPlane SITL instance 8 (``sitl``) and PX4 SITL
instance 7 (``px4``). The SITL tests prove the check changed nothing by the vehicle's own ids: PX4's
MAVLink opaque ids, ArduPlane's read-back hash (ArduPlane sends opaque_id 0).
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import pytest

from gcsplan.cli import main
from gcsplan.export.qgc_plan import dumps_plan
from gcsplan.export.readers import load_package_file
from gcsplan.mavlink.items import MissionPackage
from gcsplan.sitl.run import upload_when_ready
from gcsplan.testvehicle import start_sim_vehicle_in_thread
from gcsplan.upload.check import check_package_sync
from gcsplan.upload.session import upload_package_sync

_HERE = Path(__file__).resolve().parent
if str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))

from _px4 import NEEDS_PX4, px4  # noqa: E402
from _sim import free_udp_port, make_package  # noqa: E402
from _sitl import NEEDS_SITL, STORAGE_HOME, sitl  # noqa: E402

SITL_INSTANCE = 8
PX4_INSTANCE = 4


def _plan_file(tmp_path: Path, pkg: MissionPackage, name: str = "mission.plan") -> tuple[Path, MissionPackage]:
    """``pkg`` written as a .plan, and the package read back from it (what check compares with)."""
    path = tmp_path / name
    path.write_text(dumps_plan(pkg))
    return path, load_package_file(path)


def _moved(pkg: MissionPackage, seq: int, dz_m: float) -> MissionPackage:
    """``pkg`` with item ``seq`` ``dz_m`` higher."""
    items = list(pkg.items)
    items[seq] = replace(items[seq], z=items[seq].z + dz_m)
    return replace(pkg, items=tuple(items))


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_check_after_upload_holds_exactly(tmp_path: Path, capsys: pytest.CaptureFixture[str], autopilot: str) -> None:
    path, pkg = _plan_file(tmp_path, make_package(autopilot, 8, n_fence=2))
    with start_sim_vehicle_in_thread(autopilot) as url:
        uploaded = upload_package_sync(pkg, url)
        capsys.readouterr()
        rc = main(["check", "--connect", url, str(path)])
        out = capsys.readouterr().out
        report = check_package_sync(pkg, url)
    assert rc == 0, out
    assert f"the vehicle holds exactly the mission and fence of {path}" in out
    assert "difference" not in out
    # the simulated vehicle sends no opaque ids: the read-back hash identifies the mission, and is stable
    assert uploaded.identity is not None and not uploaded.identity.has_opaque_ids
    assert report.holds and report.identity.mission_hash == uploaded.identity.mission_hash
    assert report.identity.fence_hash == uploaded.identity.fence_hash is not None
    assert uploaded.identity.mission_hash[:16] in out


def test_check_lists_differences_after_another_upload(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, pkg = _plan_file(tmp_path, make_package("ardupilot", 8, n_fence=2))
    other = _moved(pkg, 4, 25.0)
    with start_sim_vehicle_in_thread("ardupilot") as url:
        first = upload_package_sync(pkg, url)
        second = upload_package_sync(replace(other, fence=pkg.fence[:1]), url)
        capsys.readouterr()
        rc = main(["check", "--connect", url, str(path)])
        captured = capsys.readouterr()
    out = captured.out
    assert rc == 1, out
    assert f"the vehicle does NOT hold the mission and fence of {path}" in out
    assert "difference   mission item 4 z: FILE has 121.11, vehicle has 146.11 (allowed: ±0.01 m" in out
    assert "difference   fence: FILE has 2 items, the vehicle holds 1" in out
    assert ": 2 differences" in out
    assert first.identity is not None and second.identity is not None
    assert first.identity.mission_hash != second.identity.mission_hash
    assert second.identity.mission_hash[:16] in out


def test_check_no_fence_compares_the_mission_only(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, pkg = _plan_file(tmp_path, make_package("ardupilot", 5, n_fence=2))
    with start_sim_vehicle_in_thread("ardupilot") as url:
        upload_package_sync(replace(pkg, fence=()), url, fence=False)
        capsys.readouterr()
        assert main(["check", "--connect", url, str(path)]) == 1  # the file has a fence, the vehicle none
        assert main(["check", "--connect", url, str(path), "--no-fence"]) == 0
    assert "mission (fence not compared)" in capsys.readouterr().out


def test_check_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = _plan_file(tmp_path, make_package("ardupilot", 3))
    url = f"udpout://127.0.0.1:{free_udp_port()}"
    assert main(["check", "--connect", url, str(path), "--timeout", "1"]) == 1
    err = capsys.readouterr().err
    assert "no autopilot answered" in err and "Traceback" not in err
    assert "unchanged: gcsplan check only reads" in err
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json")
    assert main(["check", "--connect", url, str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err and "Traceback" not in err
    assert main(["check", "--connect", url, str(tmp_path / "missing.plan")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.plan" in err


def test_check_mission_yaml_is_planned_as_upload_plans_it(capsys: pytest.CaptureFixture[str]) -> None:
    # uav-airfield is built for the stock simulated vehicle: the upload compares its parameters and they match
    mission = Path(__file__).resolve().parents[1] / "gcsplan" / "missions" / "uav-airfield.yaml"
    with start_sim_vehicle_in_thread("ardupilot") as url:
        assert main(["upload", "--connect", url, str(mission)]) == 0
        upload_out = capsys.readouterr().out
        assert "parameters" not in upload_out  # read, compared, equal: no note
        rc = main(["check", "--connect", url, str(mission)])
        out = capsys.readouterr().out
    assert rc == 0, out
    assert f"the vehicle holds exactly the mission and fence of {mission}\n" in out
    ids = [line.split("vehicle ids", 1)[1].strip() for line in (upload_out + out).splitlines() if "vehicle ids" in line]
    assert len(ids) == 2 and ids[0] == ids[1]  # the upload's ids, found again by the check


def test_check_refuses_a_file_for_another_autopilot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = _plan_file(tmp_path, make_package("px4", 4))
    with start_sim_vehicle_in_thread("ardupilot") as url:
        assert main(["check", "--connect", url, str(path)]) == 1
    err = capsys.readouterr().err
    assert "encoded for the px4 profile" in err and "unchanged: gcsplan check only reads" in err


@pytest.mark.sitl
@NEEDS_SITL
def test_check_arduplane_sitl_changes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, pkg = _plan_file(tmp_path, make_package("ardupilot", 10, n_fence=2))
    with sitl(SITL_INSTANCE, STORAGE_HOME, tmp=tmp_path) as proc:
        uploaded = upload_when_ready(pkg, proc.url)  # a just-booted ArduPlane refuses with NO_SPACE a while
        capsys.readouterr()
        rc = main(["check", "--connect", proc.url, str(path)])
        out = capsys.readouterr().out
        again = check_package_sync(pkg, proc.url)
        moved = upload_package_sync(_moved(pkg, 5, 10.0), proc.url)
    assert rc == 0, out
    assert f"the vehicle holds exactly the mission and fence of {path}" in out
    assert uploaded.identity is not None and moved.identity is not None
    # ArduPlane 4.7-dev sends opaque_id 0: its mission is identified by the read-back hash
    assert not uploaded.identity.has_opaque_ids and "no MAVLink opaque ids" in out
    assert again.holds
    assert again.identity.mission_hash == uploaded.identity.mission_hash  # the check changed nothing
    assert again.identity.fence_hash == uploaded.identity.fence_hash
    assert moved.identity.mission_hash != uploaded.identity.mission_hash  # ... and the hash sees a change


@pytest.mark.px4
@NEEDS_PX4
def test_check_px4_sitl_changes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, pkg = _plan_file(tmp_path, make_package("px4", 10, n_fence=2))
    with px4(PX4_INSTANCE, tmp=tmp_path) as proc:
        uploaded = upload_package_sync(pkg, proc.url, timeout_s=30.0)
        capsys.readouterr()
        rc = main(["check", "--connect", proc.url, str(path)])
        out = capsys.readouterr().out
        again = check_package_sync(pkg, proc.url)
        moved = upload_package_sync(_moved(pkg, 5, 10.0), proc.url)
    assert rc == 0, out
    assert f"the vehicle holds exactly the mission and fence of {path}" in out
    ids = uploaded.identity
    assert ids is not None and ids.has_opaque_ids and ids.fence_opaque_id is not None
    assert f"mission opaque_id {ids.mission_opaque_id}" in out
    assert again.holds
    # the check changed nothing: the vehicle names the same plans, and they read back the same
    assert (again.identity.mission_opaque_id, again.identity.fence_opaque_id) == (
        ids.mission_opaque_id, ids.fence_opaque_id)
    assert again.identity.mission_hash == ids.mission_hash and again.identity.fence_hash == ids.fence_hash
    assert moved.identity is not None and moved.identity.mission_opaque_id != ids.mission_opaque_id
