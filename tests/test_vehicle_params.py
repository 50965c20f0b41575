"""The vehicle a mission was built for (issue 20 part 3): the record, the tolerances and the re-check.

Unit tests plan two packaged missions with ``gcsplan plan`` and fly them again with NAVL1_PERIOD 25 instead
of the 15 they were built for: uav-airfield stays clear (the upload goes on with a note), corridor-24 flies
into its margin (refused). The ``sitl`` test runs ArduPlane SITL instance 9 set to NAVL1_PERIOD 25.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcsplan.app.vehicle_check import upload_record
from gcsplan.asflown.vehicle_record import (
    RELATIVE_TOLERANCE,
    VehicleRecord,
    parse_vehicle_record,
    within_tolerance,
)
from gcsplan.cli import main, packaged_missions
from gcsplan.errors import MissionFileError
from gcsplan.export.readers import load_package_file
from gcsplan.mavlink.items import MissionPackage
from gcsplan.upload.vehicle_check import VehicleTuningError, recheck, verdict
from gcsplan.upload.vehicle_params import differences, parameter_names

ARDUPILOT_NAMES = ("AIRSPEED_CRUISE", "NAVL1_DAMPING", "NAVL1_PERIOD", "NAVL1_XTRACK_I", "RLL2SRV_RMAX",
                   "RLL2SRV_TCONST", "ROLL_LIMIT_DEG", "WP_LOITER_RAD", "WP_RADIUS")
URL = "tcpout://127.0.0.1:5850"


def _mission(name: str) -> Path:
    return next(p for p in packaged_missions() if p.name == name)


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for name in ("uav-airfield", "corridor-24"):
        folder = tmp_path_factory.mktemp(name)
        assert main(["plan", str(_mission(f"{name}.yaml")), "-o", str(folder), "--no-figures", "-q"]) == 0
        out[name] = folder
    return out


def _loaded(folder: Path) -> tuple[MissionPackage, VehicleRecord]:
    rec = upload_record(path=folder / "mission.plan")
    assert rec is not None
    return load_package_file(folder / "mission.plan"), rec


def test_tolerance_is_two_percent_relative() -> None:
    assert RELATIVE_TOLERANCE == 0.02
    assert within_tolerance(15.0, 15.29) and not within_tolerance(15.0, 15.31)
    assert within_tolerance(0.02, 0.019999999552965164)  # float32 storage on the vehicle
    assert within_tolerance(0.0, 0.0) and not within_tolerance(0.0, 0.001)
    diffs = differences({"NAVL1_PERIOD": 15.0, "WP_RADIUS": 50.0, "NAVL1_DAMPING": 0.75},
                        {"NAVL1_PERIOD": 25.0, "WP_RADIUS": 50.0, "RLL2SRV_RMAX": 60.0})
    assert [(d.name, d.recorded, d.vehicle) for d in diffs] == [("NAVL1_PERIOD", 15.0, 25.0)]
    assert diffs[0].describe() == "NAVL1_PERIOD 25 on the vehicle, 15 in the mission"
    assert parameter_names("ardupilot") == ARDUPILOT_NAMES
    assert parameter_names("px4") == ("FW_AIRSPD_TRIM", "FW_PN_R_SLEW_MAX", "FW_R_LIM", "NAV_ACC_RAD",
                                      "NAV_LOITER_RAD", "NPFG_DAMPING", "NPFG_PERIOD", "NPFG_SW_DST_MLT")
    assert parameter_names("generic") == ()


def test_the_mission_records_its_vehicle(planned: dict[str, Path]) -> None:
    folder = planned["uav-airfield"]
    plan = json.loads((folder / "mission.plan").read_text())
    doc = json.loads((folder / "trajectory.json").read_text())
    assert plan["gcsplan"]["vehicle"] == doc["vehicle"]
    v = doc["vehicle"]
    assert v["profile"] == "ardupilot" and tuple(v["parameters"]) == ARDUPILOT_NAMES
    assert v["parameters"]["NAVL1_PERIOD"] == 15.0 and v["parameters"]["AIRSPEED_CRUISE"] == 22.0
    assert v["check"]["safety_margin_m"] == 50.0 and v["check"]["asflown_buffer_m"] == 2.0
    assert v["check"]["min_clearance_m"] == pytest.approx(doc["metrics"]["asflown_sim_min_clearance_m"], abs=1e-6)
    rec = parse_vehicle_record(v, "trajectory.json")
    assert rec.as_json() == v and rec.tracking_model().l1_period_s == 15.0
    # .waypoints carries no record: the trajectory.json beside it does
    assert upload_record(path=folder / "mission.waypoints") == rec


def test_a_broken_record_names_the_field(planned: dict[str, Path]) -> None:
    v = json.loads((planned["uav-airfield"] / "trajectory.json").read_text())["vehicle"]
    v["check"]["safety_margin_m"] = "fifty"
    with pytest.raises(MissionFileError, match=r"x.json: vehicle.check.safety_margin_m must be a finite number, "
                                               r"got 'fifty'"):
        parse_vehicle_record(v, "x.json")
    v["check"]["safety_margin_m"] = 50.0
    v["model"]["l1_period_s"] = -1.0
    with pytest.raises(MissionFileError, match=r"vehicle.model: l1_period_s must be > 0"):
        parse_vehicle_record(v, "x.json")


def test_same_parameters_fly_the_recorded_clearance(planned: dict[str, Path]) -> None:
    pkg, rec = _loaded(planned["uav-airfield"])
    check = recheck(pkg, rec, dict(rec.parameters))
    assert check.differences == () and check.safe
    # the stored mission flown again from the record gives the as-flown check's clearance
    assert check.recorded_clearance_m == pytest.approx(rec.min_clearance_m, abs=1e-6)
    assert check.required_clearance_m == 52.0


def test_navl1_period_25_still_safe_uploads_with_a_note(planned: dict[str, Path]) -> None:
    pkg, rec = _loaded(planned["uav-airfield"])
    check = recheck(pkg, rec, {**rec.parameters, "NAVL1_PERIOD": 25.0})
    assert check.safe and check.vehicle_clearance_m != check.recorded_clearance_m
    assert check.vehicle_clearance_m >= 52.0
    note = verdict(check, URL)
    assert note.startswith("the vehicle's parameters differ from the mission's (NAVL1_PERIOD 25 on the vehicle, "
                           "15 in the mission): simulated clearance ")
    assert note.endswith("; still safe, uploaded")


def test_navl1_period_25_unsafe_is_refused_naming_both(planned: dict[str, Path]) -> None:
    pkg, rec = _loaded(planned["corridor-24"])
    check = recheck(pkg, rec, {**rec.parameters, "NAVL1_PERIOD": 25.0})
    assert not check.safe
    assert check.vehicle_clearance_m < rec.required_clearance_m - 10.0 < check.recorded_clearance_m
    with pytest.raises(VehicleTuningError) as info:
        verdict(check, URL)
    text = str(info.value)
    assert "\n" not in text
    assert "NAVL1_PERIOD 25 on the vehicle, 15 in the mission" in text
    assert f"{check.vehicle_clearance_m:.2f} m with the vehicle's" in text
    assert f"{check.recorded_clearance_m:.2f} m with the mission's" in text
    assert f"gcsplan plan MISSION.yaml --vehicle-from {URL}" in text
    assert info.value.vehicle_state.startswith("unchanged")
    # a shorter period tracks tighter: safe
    assert recheck(pkg, rec, {**rec.parameters, "NAVL1_PERIOD": 12.0}).vehicle_clearance_m > 0.0


def test_the_plan_with_a_record_still_imports_into_mavsdk(planned: dict[str, Path]) -> None:
    from tests.test_export import Importers

    imp = Importers()
    try:
        text = (planned["uav-airfield"] / "mission.plan").read_text()
        assert '"gcsplan": {' in text
        data = imp.import_plan(text)
        pkg = load_package_file(planned["uav-airfield"] / "mission.plan")
        assert len(data.mission_items) == len(pkg.items) - 1  # home is the plannedHomePosition
        assert len(data.geofence_items) == len(pkg.fence)
    finally:
        imp.close()


# --------------------------------------------------------------------------------------------
# ArduPlane SITL set to NAVL1_PERIOD 25
# --------------------------------------------------------------------------------------------

SITL_INSTANCE = 9


@pytest.fixture(scope="module")
def vehicle25(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    from gcsplan.sitl.flight import connect, wait_for_home
    from gcsplan.sitl.run import upload_when_ready
    from tests._sim import make_package
    from tests._sitl import STORAGE_HOME, sitl_binary

    binary = sitl_binary()
    if binary is None:
        pytest.skip("no ArduPlane SITL")
    from gcsplan.sitl.process import sitl_running

    tmp = tmp_path_factory.mktemp("sitl9")
    parm = tmp / "vehicle25.parm"
    # the vehicle differs from the SITL defaults in its L1 period only (corridor-24's aircraft cruises at 30 m/s)
    parm.write_text("NAVL1_PERIOD 25\nAIRSPEED_CRUISE 30\n", encoding="utf-8")
    with sitl_running(STORAGE_HOME, binary=binary, instance=SITL_INSTANCE, run_dir=tmp,
                      extra_defaults=(str(parm),)) as proc:
        mav = connect(proc.port)
        try:
            wait_for_home(mav)
        finally:
            mav.close()
        upload_when_ready(make_package("ardupilot", 2), proc.url)
        yield proc.url


def _stored(url: str) -> tuple[object, ...]:
    from gcsplan.sitl.flight import connect, download_items

    mav = connect(int(url.rsplit(":", 1)[1]))
    try:
        return tuple(download_items(mav))[1:]
    finally:
        mav.close()


@pytest.mark.sitl
@pytest.mark.timeout(300)
def test_sitl_navl1_period_25_refused_then_replanned(vehicle25: str, planned: dict[str, Path], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    before = _stored(vehicle25)
    assert main(["upload", str(planned["corridor-24"] / "mission.plan"), "--connect", vehicle25]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("error: the vehicle's parameters differ from the mission's (NAVL1_PERIOD 25 on the "
                             "vehicle, 15 in the mission): simulated clearance ")
    assert f"refused (nothing was sent); re-plan for this vehicle: gcsplan plan MISSION.yaml --vehicle-from " \
           f"{vehicle25}" in err[0]
    assert err[1].startswith("vehicle mission: unchanged")
    assert _stored(vehicle25) == before  # read back: the vehicle still holds its earlier mission

    out = tmp_path / "c25"
    assert main(["plan", str(_mission("corridor-24.yaml")), "--vehicle-from", vehicle25, "-o", str(out),
                 "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert f"from {vehicle25} (ardupilot): AIRSPEED_CRUISE 30, NAVL1_DAMPING 0.75, NAVL1_PERIOD 25," in text
    rec = upload_record(path=out / "mission.plan")
    assert rec is not None and rec.parameters["NAVL1_PERIOD"] == 25.0
    assert math.isclose(rec.tracking_model().l1_period_s, 25.0)
    assert main(["upload", str(out / "mission.plan"), "--connect", vehicle25]) == 0
    text = capsys.readouterr().out
    assert "mission: match" in text and "differ" not in text
    assert _stored(vehicle25) != before


def test_a_plan_without_or_with_a_bad_record(planned: dict[str, Path], tmp_path: Path) -> None:
    doc = json.loads((planned["uav-airfield"] / "mission.plan").read_text())
    doc.pop("gcsplan")
    bare = tmp_path / "bare.plan"
    bare.write_text(json.dumps(doc))
    assert upload_record(path=bare) is None  # a plan from QGroundControl: nothing to compare
    doc["gcsplan"] = [1]
    bad = tmp_path / "bad.plan"
    bad.write_text(json.dumps(doc))
    with pytest.raises(MissionFileError, match=r"bad.plan: gcsplan must be an object, got a list"):
        upload_record(path=bad)


def test_run_to_a_vehicle_without_parameters_says_they_were_not_compared(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The one test that waits for mavsdk's parameter time-out (~7.5 s): a vehicle without the protocol."""
    from tests._sim import vehicle_process

    with vehicle_process("ardupilot", tmp_path, extra_args=("--no-params",)) as vehicle:
        assert main(["run", str(_mission("uav-airfield.yaml")), "-o", str(tmp_path / "out"), "--no-figures",
                     "--connect", vehicle.url]) == 0
    text = capsys.readouterr().out
    assert "the vehicle reported none of AIRSPEED_CRUISE, NAVL1_DAMPING" in text
    assert "vehicle parameters not compared" in text and "mission: match" in text


# --------------------------------------------------------------------------------------------
# The built-in simulated vehicle answers the parameter protocol (gcsplan.testvehicle.params)
# --------------------------------------------------------------------------------------------


def test_the_test_vehicle_holds_the_stock_record(planned: dict[str, Path]) -> None:
    """The stock simulated vehicle has the parameters a mission built by default records (ArduPilot and PX4)."""
    from gcsplan.testvehicle.params import STOCK_CRUISE_SPEED_M_S, stock_parameters

    assert STOCK_CRUISE_SPEED_M_S == 22.0
    _, rec = _loaded(planned["uav-airfield"])
    stock = {p.name: p.value for p in stock_parameters("ardupilot")}
    assert set(rec.parameters) <= set(stock) and stock["SYSID_THISMAV"] == 1.0
    assert differences(rec.parameters, stock) == ()
    px4 = {p.name: p.value for p in stock_parameters("px4")}
    assert set(parameter_names("px4")) <= set(px4)
    assert (px4["NPFG_PERIOD"], px4["FW_R_LIM"], px4["NAV_ACC_RAD"], px4["FW_AIRSPD_TRIM"]) == (10.0, 50.0, 10.0, 22.0)
    assert stock_parameters("generic") == ()


def test_upload_to_the_test_vehicle_compares_its_parameters(planned: dict[str, Path], tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    from tests._sim import vehicle_process

    with vehicle_process("ardupilot", tmp_path) as vehicle:
        assert main(["upload", str(planned["uav-airfield"] / "mission.plan"), "--connect", vehicle.url]) == 0
    text = capsys.readouterr().out
    assert "mission: match" in text and "parameters" not in text  # read, compared, equal: no note


@pytest.mark.parametrize("transfer", ["mavsdk", "adaptive"])
def test_test_vehicle_navl1_period_25_uploads_with_a_note_or_refuses(planned: dict[str, Path], tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str],
                                                                    transfer: str) -> None:
    """The SITL test below without SITL: the simulated vehicle started with ``--param NAVL1_PERIOD=25``.

    Both transfers read the parameters first (mavsdk's Param plugin; the adaptive one with pymavlink).
    """
    from tests._sim import vehicle_process

    with vehicle_process("ardupilot", tmp_path, extra_args=("--param", "NAVL1_PERIOD=25")) as vehicle:
        assert main(["upload", str(planned["uav-airfield"] / "mission.plan"), "--connect", vehicle.url,
                     "--transfer", transfer]) == 0
    text = capsys.readouterr().out
    assert ("the vehicle's parameters differ from the mission's (NAVL1_PERIOD 25 on the vehicle, 15 in the "
            "mission): simulated clearance ") in text
    assert "; still safe, uploaded" in text and "mission: match" in text

    # corridor-24 (30 m/s) on a vehicle that differs in its L1 period only: refused, nothing sent; re-planned: uploads
    args = ("--param", "NAVL1_PERIOD=25", "--param", "AIRSPEED_CRUISE=30")
    with vehicle_process("ardupilot", tmp_path, extra_args=args) as vehicle:
        assert main(["upload", str(planned["corridor-24"] / "mission.plan"), "--connect", vehicle.url,
                     "--transfer", transfer]) == 1
        err = capsys.readouterr().err.splitlines()
        assert err[0].startswith("error: the vehicle's parameters differ from the mission's (NAVL1_PERIOD 25 on the "
                                 "vehicle, 15 in the mission): simulated clearance ")
        assert f"refused (nothing was sent); re-plan for this vehicle: gcsplan plan MISSION.yaml --vehicle-from " \
               f"{vehicle.url}" in err[0]
        assert err[1].startswith("vehicle mission: unchanged")
        assert "upload of" not in vehicle.log()  # the vehicle saw no MISSION_COUNT

        out = tmp_path / "c25"
        assert main(["plan", str(_mission("corridor-24.yaml")), "--vehicle-from", vehicle.url, "-o", str(out),
                     "--no-figures"]) == 0
        text = capsys.readouterr().out
        assert f"from {vehicle.url} (ardupilot): AIRSPEED_CRUISE 30, NAVL1_DAMPING 0.75, NAVL1_PERIOD 25," in text
        assert "not reported" not in text
        rec = upload_record(path=out / "mission.plan")
        assert rec is not None and rec.parameters["NAVL1_PERIOD"] == 25.0
        assert main(["upload", str(out / "mission.plan"), "--connect", vehicle.url]) == 0
        text = capsys.readouterr().out
        assert "mission: match" in text and "differ" not in text
        assert "mission upload accepted" in vehicle.log()
