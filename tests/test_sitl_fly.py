"""``gcsplan fly`` and the SITL harness: one short flight that keeps the margin, every exit path stops SITL.

The flight and signal tests need ArduPlane SITL (marked ``sitl``; instances 1 and 2). The error
tests at the bottom run without it: a missing binary, a busy port, no heartbeat, arming refused
and a flight timeout, each one line.
"""

from __future__ import annotations

import json
import math
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gcsplan.app.fly import FlyOptions, fly_source
from gcsplan.sitl.process import SitlError, find_binary, port_listening, port_of, start_sitl
from tests._sitl import NEEDS_SITL
from tests.helpers import process_gone

SHORT = Path(__file__).parent / "fixtures" / "sitl_short.yaml"
REPO = Path(__file__).resolve().parents[1]
#: pytest-timeout for a test that flies SITL (the global limit is 300 s; a flight takes 1-2 min at speed-up 20
#: on an idle machine, several on a loaded one)
FLIGHT_TIMEOUT_S = 900


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(FLIGHT_TIMEOUT_S)
def test_short_flight_keeps_the_margin(tmp_path: Path) -> None:
    out = tmp_path / "short"
    outcome = fly_source(SHORT, outdir=out, options=FlyOptions(speedup=20.0, instance=1, progress=False))
    score, run = outcome.score, outcome.run
    assert not port_listening(port_of(1))  # SITL stopped
    assert math.isfinite(run.track.loiter_reached_s)  # flew the whole mission into the closing loiter
    assert score.flown.kept_margin and score.flown.min_clearance_m > 50.0
    assert score.predicted is not None
    assert abs(score.clearance_error_m) <= 3.0  # issue 10's target for the tracking model
    assert score.flown.goal_miss_m < 15.0
    assert len(run.stored_mission) == len(run.package.items) and len(run.stored_fence) == 2
    geo = json.loads((out / "trajectory.geojson").read_text())
    flown = [f for f in geo["features"] if f["properties"]["kind"] == "sitl_flight"]
    assert len(flown) == 1 and flown[0]["properties"]["kept_margin"] is True
    assert len(flown[0]["geometry"]["coordinates"]) > 100
    assert (out / "figures" / "sitl_flight.png").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert report.count("## Flown in ArduPlane SITL") == 1 and "| min clearance |" in report
    doc = json.loads((out / "sitl_flight.json").read_text())
    assert doc["items_sent"][1]["command"] == 22 and doc["score"]["flown"]["kept_margin"] is True


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(FLIGHT_TIMEOUT_S)
def test_flight_in_wind_keeps_the_margin_and_drifts_downwind(tmp_path: Path) -> None:
    """``--wind 8@270`` (from the west) on the eastbound short mission: a tailwind all the way.

    Flown with ``--signing-key``: the key is set on serial0, and the upload, read-back, arming and AUTO go
    signed over serial1, where the vehicle then refuses unsigned messages (tests/test_signing.py shows that).
    """
    from gcsplan.upload.signing import TimestampStore, load_key
    from gcsplan.wind import Wind

    key_file = tmp_path / "fly.key"
    key_file.write_bytes(b"a passphrase for the windy flight\n")
    key_file.chmod(0o600)
    out = tmp_path / "windy"
    outcome = fly_source(SHORT, outdir=out, options=FlyOptions(speedup=20.0, instance=7, progress=False,
                                                               wind=Wind(8.0, 270.0), signing_key=str(key_file)))
    score, run, scene = outcome.score, outcome.run, outcome.scene
    assert not port_listening(port_of(7))
    assert "signed on serial1" in run.signing_note and "signed link" in run.upload.note
    assert run.upload.url.endswith(f":{port_of(7) + 2}")
    assert TimestampStore.beside(load_key(key_file)).last() > 0  # the flight's last timestamp is kept
    assert (out / "sitl_wind.parm").read_text().split() == ["SIM_WIND_SPD", "8", "SIM_WIND_DIR", "270",
                                                            "SIM_WIND_TURB", "0"]
    assert scene.wind == Wind(8.0, 270.0)
    assert score.flown.kept_margin and score.predicted is not None and score.predicted.kept_margin
    assert abs(score.clearance_error_m) <= 3.0
    # the recorded ground speed on the mission legs (east, downwind) is the airspeed plus the wind
    e, n = scene.frame.to_local(lat_deg=run.track.lat_deg, lon_deg=run.track.lon_deg)
    seq = run.track.seq
    legs = (seq > 2) & (seq < len(scene.package.items) - 1)
    t = run.track.t_s
    v_east = np.diff(e)[legs[1:]] / np.diff(t)[legs[1:]]
    assert float(np.median(v_east)) > 23.11 + 8.0 - 2.5  # still air: 23.1 m/s
    assert float(np.median(np.diff(n)[legs[1:]] / np.diff(t)[legs[1:]])) == pytest.approx(0.0, abs=2.0)
    doc = json.loads((out / "sitl_flight.json").read_text())
    assert doc["wind"] == {"speed_m_s": 8.0, "from_deg": 270.0}
    assert doc["flown_goal_time_s"] == pytest.approx(doc["predicted_goal_time_s"], abs=5.0)
    assert dict(outcome.rows())["wind"].startswith("8 m/s from 270°")


@pytest.mark.sitl
@NEEDS_SITL
@pytest.mark.timeout(FLIGHT_TIMEOUT_S)
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_sitl(tmp_path: Path, sig: int, code: int) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcsplan", "fly", str(SHORT), "--instance", "2", "--speedup", "10", "-o",
         str(tmp_path / "x")], cwd=REPO, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    pid = None
    assert proc.stderr is not None
    deadline = time.monotonic() + 60
    while pid is None and time.monotonic() < deadline:
        line = proc.stderr.readline()
        if "SITL pid" in line:
            pid = int(line.split("SITL pid")[1].split()[0])
        elif not line and proc.poll() is not None:
            break
    assert pid is not None, "gcsplan fly never started SITL"
    proc.send_signal(sig)
    rc = proc.wait(30)
    assert rc == code
    assert process_gone(pid), f"SITL pid {pid} still runs after {sig!r}"
    assert not port_listening(port_of(2))


# --- without SITL ------------------------------------------------------------------------------


def test_missing_binary_is_one_line(tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "arduplane"
    with pytest.raises(SitlError, match="ArduPlane SITL binary not found: --sitl"):
        find_binary(missing)
    p = subprocess.run([sys.executable, "-m", "gcsplan", "fly", str(SHORT), "--sitl", str(missing)], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    assert p.stderr.strip().splitlines()[-1].startswith("error: ArduPlane SITL binary not found")
    assert "Traceback" not in p.stderr


def test_env_binary_is_checked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = tmp_path / "arduplane"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    monkeypatch.setenv("GCSPLAN_ARDUPLANE", str(fake))
    assert find_binary() == fake.resolve()
    fake.chmod(0o644)
    with pytest.raises(SitlError, match="not executable"):
        find_binary()


def test_busy_port_is_refused(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", port_of(4)))
        s.listen()
        with pytest.raises(SitlError, match=r"TCP port 5800 \(SITL instance 4\) is busy"):
            start_sitl((47.0, 8.0, 400.0, 0.0), binary=Path(sys.executable), instance=4, run_dir=tmp_path)


def test_no_heartbeat(tmp_path: Path) -> None:
    from gcsplan.sitl.flight import connect

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(SitlError, match="no heartbeat from the autopilot"):
            connect(s.getsockname()[1], timeout_s=1.5)


def test_arming_refused_and_flight_timeout() -> None:
    """The simulated vehicle never arms and never flies: both errors, each one line."""
    from gcsplan.sitl.flight import arm_and_auto, record_flight
    from gcsplan.testvehicle import start_sim_vehicle_in_thread
    from tests.test_sitl_storage_model import _pymavlink

    with start_sim_vehicle_in_thread("ardupilot") as url:
        mav = _pymavlink(url)
        try:
            with pytest.raises(SitlError, match=r"arming refused within 1\.5 s") as info:
                arm_and_auto(mav, timeout_s=1.5)
            assert "\n" not in str(info.value)
            with pytest.raises(SitlError, match="flight timeout: 1 s of wall time"):
                record_flight(mav, loiter_seq=5, loiter_time_s=10.0, sim_timeout_s=100.0, wall_timeout_s=1.0)
        finally:
            mav.close()


@pytest.mark.sitl
@NEEDS_SITL
def test_registered_sitl_is_stopped_at_exit(tmp_path: Path) -> None:
    """A process started in a Python that exits without stopping it is stopped by the atexit hook."""
    code = ("from pathlib import Path; from gcsplan.sitl.process import start_sitl, find_binary; "
            "p = start_sitl((47.0, 8.0, 400.0, 0.0), binary=find_binary(), instance=5, "
            f"run_dir=Path({str(tmp_path)!r})); print(p.pid, flush=True)")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=90)
    pid = int(p.stdout.strip().splitlines()[-1])
    assert process_gone(pid)
    assert not port_listening(port_of(3))

