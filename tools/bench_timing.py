"""Measure the time bounds the tests used to assert, and check them here instead.

How long something takes depends on the machine and its load, so the test suite checks behaviour
only and this benchmark checks the time each behaviour takes against the bound the tests used to
carry. Each row prints the measured time and the bound; the exit code is 1 when any is outside it.

=============================  ==================================================  ===============
check                          what is timed                                       bound
=============================  ==================================================  ===============
``cli-no-vehicle``             ``gcsplan run --connect <nobody> --timeout 2``      < 7 s
``upload-no-vehicle``          ``upload_package_sync(..., timeout_s=2)``, nobody   1.9 - 4.0 s
``upload-vehicle-killed``      a 300-item upload whose vehicle is killed at 20     < 20 s
``upload-message-timeout``     per-message timeout 1.2 s minus 0.2 s, 5 rounds     3.5 - 6.5 s
``optimize-budget``            ``optimize`` mode, 0.2 s budget, unsolvable scene   < budget + 5 s
``ctrl-c``                     SIGINT to a running search until it returns         < 5 s
=============================  ==================================================  ===============

    python tools/bench_timing.py                 # every check
    python tools/bench_timing.py ctrl-c optimize-budget
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from tests._sim import LossyUdpRelay, free_udp_port, make_package, vehicle_process  # noqa: E402
from tests.test_progress import CTRL_C_CHILD  # noqa: E402  (the child process the test interrupts)

PAPER = REPO / "missions" / "paper-nfz.yaml"


def cli_no_vehicle() -> tuple[float, float, float]:
    """``gcsplan run`` against a port nobody listens on, 2 s timeout: interpreter, planning, timeout."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-m", "gcsplan", "run", str(PAPER), "-o", str(Path(tmp) / "o"), "--no-figures",
             "--connect", f"udpout://127.0.0.1:{free_udp_port()}", "--timeout", "2"],
            capture_output=True, text=True, cwd=REPO,
        )
        elapsed = time.monotonic() - t0
    assert proc.returncode == 1 and "no autopilot answered" in proc.stderr, proc.stderr
    return elapsed, 0.0, 2 + 2 + 3.0


def upload_no_vehicle() -> tuple[float, float, float]:
    """The upload's own wait for an autopilot: the 2 s timeout, plus at most 2 s."""
    from gcsplan.errors import VehicleNotFoundError
    from gcsplan.upload.session import upload_package_sync

    t0 = time.monotonic()
    try:
        upload_package_sync(make_package("ardupilot", 5), f"udpout://127.0.0.1:{free_udp_port()}", timeout_s=2.0)
    except VehicleNotFoundError:
        pass
    else:
        raise AssertionError("an upload to nobody succeeded")
    return time.monotonic() - t0, 1.9, 4.0


def upload_vehicle_killed() -> tuple[float, float, float]:
    """A vehicle killed 20 items into a 300-item upload through a 20 ms relay: the link loss is noticed."""
    from gcsplan.errors import LinkLostError
    from gcsplan.upload.session import upload_package_sync

    with tempfile.TemporaryDirectory() as tmp, vehicle_process("ardupilot", Path(tmp)) as vehicle, \
            LossyUdpRelay(vehicle.port, delay_s=0.02, drop=0.0) as relay:

        def kill_midway(done: int, total: int) -> None:
            if done >= 20 and vehicle.proc.poll() is None:
                vehicle.kill()

        t0 = time.monotonic()
        try:
            upload_package_sync(make_package("ardupilot", 300), relay.gcs_url, message_timeout_s=0.4, retries=2,
                                progress=kill_midway)
        except LinkLostError:
            pass
        else:
            raise AssertionError("the upload survived its vehicle")
        return time.monotonic() - t0, 0.0, 20.0


def upload_message_timeout() -> tuple[float, float, float]:
    """A vehicle that never hears MISSION_COUNT: 5 per-message timeouts of 1.2 s against 5 of 0.2 s."""
    from gcsplan.errors import LinkLostError
    from gcsplan.testvehicle import start_sim_vehicle_in_thread
    from gcsplan.upload.session import upload_package_sync

    elapsed: dict[float, float] = {}
    with start_sim_vehicle_in_thread("ardupilot") as url:
        port = int(url.rsplit(":", 1)[1])
        with LossyUdpRelay(port, delay_s=0.0, drop=0.0, drop_gcs_msgids=frozenset({44})) as relay:
            for message_timeout_s in (0.2, 1.2):
                t0 = time.monotonic()
                with contextlib.suppress(LinkLostError):
                    upload_package_sync(make_package("ardupilot", 5), relay.gcs_url,
                                        message_timeout_s=message_timeout_s, retries=0)
                elapsed[message_timeout_s] = time.monotonic() - t0
    # 5 x 1.0 s more of waiting, give or take the up-to-1 s heartbeat phase of discovery
    return elapsed[1.2] - elapsed[0.2], 3.5, 6.5


def optimize_budget() -> tuple[float, float, float]:
    """``optimize`` mode on a scene the lattice cannot solve ends at its 0.2 s budget."""
    from gcsplan.app.solve import run_search
    from gcsplan.settings import PlannerConfig
    from tests.scenarios import random_problem

    p = random_problem(2051, 54)
    cfg = PlannerConfig.for_radius(p.min_turn_radius_m, mode="optimize", time_budget_s=0.2)
    run_search(p, cfg)  # the first call compiles the kernels when the cache is cold
    t0 = time.perf_counter()
    run_search(p, cfg)
    return time.perf_counter() - t0, 0.0, cfg.time_budget_s + 5.0


def ctrl_c() -> tuple[float, float, float]:
    """From SIGINT to a process running a 30 s search under run_with_search_progress until it returns."""
    child = subprocess.Popen([sys.executable, "-c", CTRL_C_CHILD], stdout=subprocess.PIPE, text=True, cwd=REPO,
                             env={**os.environ, "PYTHONPATH": str(REPO)})
    assert child.stdout is not None and child.stdout.readline() == "started\n"
    time.sleep(0.2)
    t0 = time.perf_counter()
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=60)
    elapsed = time.perf_counter() - t0
    assert out == "cancelled\n", out
    return elapsed, 0.0, 5.0


CHECKS: dict[str, Callable[[], tuple[float, float, float]]] = {
    "cli-no-vehicle": cli_no_vehicle,
    "upload-no-vehicle": upload_no_vehicle,
    "upload-vehicle-killed": upload_vehicle_killed,
    "upload-message-timeout": upload_message_timeout,
    "optimize-budget": optimize_budget,
    "ctrl-c": ctrl_c,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checks", nargs="*", metavar="CHECK",
                        help=f"which checks to run (default all): {', '.join(CHECKS)}")
    args = parser.parse_args(argv)
    unknown = [c for c in args.checks if c not in CHECKS]
    if unknown:
        parser.error(f"unknown check {unknown[0]!r}; expected one of {', '.join(CHECKS)}")
    failed = 0
    for name in args.checks or list(CHECKS):
        elapsed, low, high = CHECKS[name]()
        ok = low <= elapsed <= high
        failed += not ok
        bound = f"{low:g} - {high:g} s" if low > 0 else f"< {high:g} s"
        print(f"{name:24s} {elapsed:7.2f} s   bound {bound:12s} {'ok' if ok else 'OUTSIDE THE BOUND'}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
