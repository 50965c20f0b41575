"""``gcsplan fly --autopilot px4``: a short flight in the real PX4 SITL keeps the margin as predicted, PX4 is stopped.

The flight tests need PX4 SITL (marked ``px4``; instance 1); the error tests at the bottom run without it.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcsplan.app.fly import FlyOptions, fly_source
from gcsplan.settings import Autopilot
from gcsplan.sitl.process import SitlError
from gcsplan.sitl.px4 import find_px4
from tests._px4 import NEEDS_PX4
from tests.helpers import process_gone

SHORT = Path(__file__).parent / "fixtures" / "px4_short.yaml"
REPO = Path(__file__).resolve().parents[1]
FLIGHT_TIMEOUT_S = 900


def _px4_pids() -> set[int]:
    out = set()
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                args = (proc / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if args and args[0].endswith(b"/px4") and b"-i" in args and args[args.index(b"-i") + 1] == b"1":
                out.add(int(proc.name))
    return out


@pytest.mark.px4
@NEEDS_PX4
@pytest.mark.timeout(FLIGHT_TIMEOUT_S)
def test_short_px4_flight_keeps_the_margin_as_predicted(tmp_path: Path) -> None:
    out = tmp_path / "short"
    outcome = fly_source(SHORT, outdir=out, options=FlyOptions(autopilot=Autopilot.PX4, speedup=10.0, instance=1,
                                                               progress=False))
    score, run = outcome.score, outcome.run
    deadline = time.monotonic() + 10.0
    while _px4_pids() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _px4_pids()  # PX4 stopped by pid
    assert run.package.profile == "px4" and run.stored_mission[0].command == 22  # NAV_TAKEOFF is item 0
    assert math.isfinite(run.track.loiter_reached_s)  # flew the whole mission into the closing loiter
    assert run.params["NPFG_PERIOD"] == 10.0 and run.params["MIS_TKO_LAND_REQ"] == 0.0
    assert score.flown.kept_margin and score.flown.min_clearance_m > 30.0
    assert score.predicted is not None
    # one flight of a noisy vehicle: its minimum clearance lies in the band the track-noise model gives for it
    # (5th to 95th percentile, and 0.5 m for the model's own error; the +-1 m of the mean is measured over many
    # flights by tools/bench_asflown.py --autopilot px4 and on the held-out records by tests/test_px4_model.py)
    e = score.expected
    assert e is not None and e.p05_m - 0.5 <= score.flown.min_clearance_m <= e.p95_m + 0.5, score
    assert e.p05_m > 30.0  # the buffer covers the noise: 95 % of such flights keep the margin
    # the zone PX4 passed closest is one the model has within the noise's reach of its minimum (tight zones tie)
    pz = score.predicted.zone_min_clearance_m
    assert pz[score.flown.min_clearance_zone] <= score.predicted.min_clearance_m + 2.0 * 0.85
    assert len(run.stored_mission) == len(run.package.items) and len(run.stored_fence) == len(run.package.fence) > 0
    report = (out / "report.md").read_text()
    assert report.count("## Flown in PX4 SITL") == 1 and "| min clearance |" in report
    doc = json.loads((out / "sitl_flight.json").read_text())
    assert doc["score"]["flown"]["kept_margin"] is True and doc["params"]["FW_R_LIM"] == 50.0
    geo = json.loads((out / "trajectory.geojson").read_text())
    flown = [f for f in geo["features"] if f["properties"]["kind"] == "sitl_flight"]
    assert len(flown) == 1 and flown[0]["properties"]["autopilot"] == "PX4 SITL"
    assert (out / "figures" / "sitl_flight.png").stat().st_size > 10_000


@pytest.mark.px4
@NEEDS_PX4
@pytest.mark.timeout(FLIGHT_TIMEOUT_S)
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGKILL, -9)])
def test_signal_stops_px4(tmp_path: Path, sig: int, code: int) -> None:
    """SIGTERM: the ``finally`` stops PX4 by pid; SIGKILL: PX4 goes with its parent (PR_SET_PDEATHSIG)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcsplan", "fly", str(SHORT), "--autopilot", "px4", "--instance", "2", "-o",
         str(tmp_path / "x")], cwd=REPO, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    pid = None
    assert proc.stderr is not None
    deadline = time.monotonic() + 120
    while pid is None and time.monotonic() < deadline:
        line = proc.stderr.readline()
        if "PX4 pid" in line:
            pid = int(line.split("PX4 pid")[1].split(";")[0])
        elif not line and proc.poll() is not None:
            break
    assert pid is not None, "gcsplan fly never started PX4"
    proc.send_signal(sig)
    assert proc.wait(30) == code
    assert process_gone(pid, 10.0), f"PX4 pid {pid} still runs after {sig!r}"


def test_missing_px4_is_one_clear_line(tmp_path: Path) -> None:
    with pytest.raises(SitlError, match=r"PX4 SITL not found: --px4 .*nowhere"):
        find_px4(tmp_path / "nowhere")
    p = subprocess.run([sys.executable, "-m", "gcsplan", "fly", str(SHORT), "--autopilot", "px4", "--px4",
                        str(tmp_path / "nowhere"), "-o", str(tmp_path / "o")], cwd=REPO, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert "PX4 SITL not found: --px4" in p.stderr and "nowhere" in p.stderr


def test_px4_folder_without_romfs_is_refused(tmp_path: Path) -> None:
    (tmp_path / "bin").mkdir()
    binary = tmp_path / "bin" / "px4"
    binary.write_text("#!/bin/sh\n")
    binary.chmod(0o755)
    with pytest.raises(SitlError, match=r"no etc/init\.d-posix/rcS"):
        find_px4(tmp_path)


def test_a_px4_plan_file_is_flown_as_stored_with_a_takeoff(tmp_path: Path) -> None:
    """A ``px4`` ``.plan`` without NAV_TAKEOFF gets one towards its first waypoint and a PX4 prediction (no PX4)."""
    from gcsplan.app.fly import _px4_scene_from_file

    out = tmp_path / "p"
    p = subprocess.run([sys.executable, "-m", "gcsplan", "-q", "plan", str(SHORT), "--autopilot", "px4", "-o", str(out),
                        "--no-figures"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    scene, folder = _px4_scene_from_file(out / "mission.plan", None, lambda _s: None)
    assert folder == out and scene.package.profile == "px4"
    assert scene.package.items[0].command == 22 and scene.package.items[1].command == 16
    assert [it.seq for it in scene.package.items] == list(range(len(scene.package.items)))
    assert scene.margin_m == 30.0 and scene.min_turn_radius_m == 100.0  # from trajectory.json beside it
    assert scene.predicted_xy_m is not None and scene.predicted_xy_m.shape[0] > 1000
    assert scene.noise is not None and scene.noise.sd_m == 0.85
    assert any("NAV_TAKEOFF" in n for n in scene.notes)
    with pytest.raises(Exception, match="encoded for ardupilot; PX4 SITL flies px4 missions"):
        q = subprocess.run([sys.executable, "-m", "gcsplan", "-q", "plan", str(SHORT), "-o", str(tmp_path / "a"),
                            "--no-figures"], cwd=REPO, capture_output=True, text=True, timeout=300)
        assert q.returncode == 0
        _px4_scene_from_file(tmp_path / "a" / "mission.plan", None, lambda _s: None)


def test_px4_flight_in_wind_is_refused_in_one_line(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "gcsplan", "fly", str(SHORT), "--autopilot", "px4", "--px4",
                        str(tmp_path), "--wind", "5@270", "-o", str(tmp_path / "o")], cwd=REPO, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("error: gcsplan fly --autopilot px4 flies in still air")
    assert not (tmp_path / "o").exists()  # nothing planned or written


def test_a_windy_mission_is_refused_before_planning(tmp_path: Path) -> None:
    from gcsplan.errors import GcsplanError

    windy = tmp_path / "windy.yaml"
    windy.write_text(SHORT.read_text() + "wind: {speed_m_s: 5, from_deg: 270}\n")
    fake = tmp_path / "px4"  # looks like a PX4 SITL folder; it is never started
    (fake / "bin").mkdir(parents=True)
    (fake / "etc" / "init.d-posix").mkdir(parents=True)
    (fake / "etc" / "init.d-posix" / "rcS").write_text("")
    (fake / "bin" / "px4").write_text("#!/bin/sh\nexit 1\n")
    (fake / "bin" / "px4").chmod(0o755)
    with pytest.raises(GcsplanError, match=r"windy.yaml: wind: the mission has a wind, but gcsplan fly"):
        fly_source(windy, outdir=tmp_path / "o", options=FlyOptions(autopilot=Autopilot.PX4, px4=str(fake),
                                                                    progress=False))
    assert not (tmp_path / "o").exists()


def test_a_busy_px4_instance_is_refused_before_starting(tmp_path: Path) -> None:
    import socket

    from gcsplan.sitl.px4 import free_px4_instance, start_px4

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 18579))  # PX4 instance 9's ground-station port
        with pytest.raises(SitlError, match=r"PX4 instance 9 is busy \(UDP 18579"):
            start_px4((47.0, 8.0, 400.0), binary=tmp_path / "px4", instance=9, run_dir=tmp_path / "run")
        with pytest.raises(SitlError, match=r"PX4 instances 9\.\.9 are all busy"):
            free_px4_instance((9,))
    assert not (tmp_path / "run").exists()  # nothing started, nothing written
