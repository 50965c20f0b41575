"""`gcsplan run` and `gcsplan upload` end to end over real MAVLink on loopback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcsplan.app.vehicle_check import upload_record
from gcsplan.cli import main
from tests._sim import free_udp_port, param_args, vehicle_process

REPO = Path(__file__).resolve().parent.parent


def test_run_plans_exports_uploads_and_reads_back(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                   paper_mission_path: Path):
    out = tmp_path / "paper"
    assert main(["run", str(paper_mission_path), "-o", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "solved (verified)" in text
    assert "to built-in simulated vehicle: the vehicle holds the planned mission (read-back matched)" in text
    assert "mission: match" in text and "fence: match — 4 items (4 exact)" in text
    doc = json.loads((out / "trajectory.json").read_text())
    assert f"{doc['metrics']['mission_items']} mission items in 1 attempt(s)" in text
    assert (out / "mission.plan").exists() and (out / "mission.waypoints").exists()


def _recorded_parameters(folder: Path) -> dict[str, float]:
    record = upload_record(path=folder / "mission.plan")
    assert record is not None
    return record.parameters


def test_upload_exported_files_to_a_vehicle_process(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    paper_mission_path: Path):
    """A vehicle tuned as the paper aircraft (its record's parameters): both files are compared and upload."""
    out = tmp_path / "paper"
    assert main(["plan", str(paper_mission_path), "-o", str(out), "--no-figures", "-q"]) == 0
    n_items = json.loads((out / "trajectory.json").read_text())["metrics"]["mission_items"]
    with vehicle_process("ardupilot", tmp_path, extra_args=param_args(_recorded_parameters(out))) as vehicle:
        for name in ("mission.plan", "mission.waypoints"):
            assert main(["upload", str(out / name), "--connect", vehicle.url]) == 0, name
            text = capsys.readouterr().out
            assert "ardupilot fixed_wing" in text and f"{n_items} mission items" in text
            assert "mission: match" in text
            # read and compared: the one difference is ArduPlane's int16 WP_LOITER_RAD, which cannot hold the
            # paper aircraft's 48 km (stored as 32767); the re-check flies the mission with it and it stays safe
            assert ("the vehicle's parameters differ from the mission's (WP_LOITER_RAD 32767 on the vehicle, "
                    "48000 in the mission): simulated clearance ") in text
            assert "; still safe, uploaded" in text
        assert "fence download" in vehicle.log()


def test_upload_to_the_wrong_autopilot_says_so_and_leaves_the_mission(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str],
                                                                     paper_mission_path: Path):
    out = tmp_path / "paper"
    assert main(["plan", str(paper_mission_path), "-o", str(out), "--no-figures", "-q"]) == 0
    px4_out = tmp_path / "paper-px4"  # the px4 vehicle is tuned as the paper aircraft planned for px4
    assert main(["plan", str(paper_mission_path), "--autopilot", "px4", "-o", str(px4_out), "--no-figures",
                 "-q"]) == 0
    with vehicle_process("px4", tmp_path, extra_args=param_args(_recorded_parameters(px4_out))) as vehicle:
        assert main(["upload", str(out / "mission.plan"), "--connect", vehicle.url]) == 1
        err = capsys.readouterr().err
        assert "encoded for the ardupilot profile but the vehicle" in err and "PX4" in err
        assert "vehicle mission: unchanged" in err
        # the YAML path plans for the profile asked for, and then uploads
        assert main(["upload", str(paper_mission_path), "--autopilot", "px4", "--connect", vehicle.url]) == 0
        text = capsys.readouterr().out
        assert "px4 fixed_wing" in text and "parameters" not in text


def test_no_vehicle_is_a_clear_error_within_the_timeout(tmp_path: Path, paper_mission_path: Path):
    port = free_udp_port()
    proc = subprocess.run(
        [sys.executable, "-m", "gcsplan", "run", str(paper_mission_path), "-o", str(tmp_path / "o"),
         "--no-figures", "--connect", f"udpout://127.0.0.1:{port}", "--timeout", "2"],
        capture_output=True, text=True, cwd=REPO,
    )
    assert proc.returncode == 1
    assert "no autopilot answered" in proc.stderr and "vehicle mission: unchanged" in proc.stderr
    assert "Traceback" not in proc.stderr
    # how long it takes (timeout + 2 s, plus start-up and planning) is measured by tools/bench_timing.py


def test_run_without_a_mission_uses_the_packaged_paper_mission_from_any_folder(tmp_path: Path) -> None:
    """``gcsplan run`` with no argument, in a folder with no missions/: the packaged paper-nfz.yaml."""
    proc = subprocess.run(
        [sys.executable, "-m", "gcsplan", "run", "--no-figures"], capture_output=True, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 0, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert first.startswith("gcsplan run: paper-nfz (") and first.endswith("paper-nfz.yaml)")
    assert "read-back matched" in proc.stdout
    assert (tmp_path / "out" / "paper-nfz" / "mission.plan").is_file()
    assert not (tmp_path / "missions").exists()
