"""Measure upload and read-back time against the simulated vehicle.

Runs the vehicle in a child process (as the tests do) and uploads a paper-sized mission and a
600-item mission, directly over loopback UDP and through a relay that delays every packet by
100 ms and drops 10 % each way, with the default per-message timeout and retries. Prints a
table. Loopback only.

``--sitl`` measures against ArduPlane SITL at real-time speed instead (``$GCSPLAN_ARDUPLANE``, instance 12):
for each link profile of ``tests/_links.py`` (direct TCP; 1.5 s round trip with 5 % loss each way; a
57 600-baud SiK radio carrying 4 Hz telemetry) and each mission size, mavsdk's transfer and the adaptive
one, the upload and read-back times (or how it failed) and the adaptive/mavsdk time ratio.

    python tools/bench_upload.py                      # ardupilot, 80 and 600 items, both links
    python tools/bench_upload.py --autopilot px4 --sizes 80 --repeat 3
    python tools/bench_upload.py --sitl --sizes 10,40   # ArduPlane SITL, every link profile
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from _sim import LossyUdpRelay, make_package, vehicle_process  # noqa: E402

from gcsplan.settings import Autopilot  # noqa: E402
from gcsplan.upload.session import DEFAULT_MESSAGE_TIMEOUT_S, DEFAULT_RETRIES, upload_package_sync  # noqa: E402
from gcsplan.upload.storage import mission_capacity  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--autopilot", choices=[a.value for a in Autopilot], default=Autopilot.ARDUPILOT.value)
    parser.add_argument("--sizes", default="80,600", help="flight items per mission, comma-separated")
    parser.add_argument("--repeat", type=int, default=1, help="runs per cell (median is shown)")
    parser.add_argument("--no-relay", action="store_true", help="only the direct loopback link")
    parser.add_argument("--seed", type=int, default=1, help="relay drop RNG seed")
    parser.add_argument("--sitl", action="store_true", help="ArduPlane SITL through the link profiles (slow)")
    args = parser.parse_args(argv)
    if args.sitl:
        return _sitl_bench([int(s) for s in args.sizes.split(",") if s] if args.sizes != "80,600" else [10, 40],
                           args.seed)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    links = ["loopback"] if args.no_relay else ["loopback", "relay 100 ms / 10 % loss"]
    profile = Autopilot.PX4 if args.autopilot == Autopilot.PX4 else Autopilot.ARDUPILOT
    px4_limit = mission_capacity(Autopilot.PX4)

    rows: list[tuple[str, int, int, float, float, float, int, int]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            if args.autopilot == Autopilot.PX4 and px4_limit is not None and size > px4_limit:
                print(f"skipping {size} items: over PX4's {px4_limit}-item limit", file=sys.stderr)
                continue
            pkg = make_package(profile, size, n_fence=4)
            for link in links:
                ups, downs, totals, attempts, dropped = [], [], [], 0, 0
                for run in range(args.repeat):
                    with vehicle_process(args.autopilot, Path(tmp)) as vehicle:
                        started = time.monotonic()
                        if link == "loopback":
                            report = upload_package_sync(pkg, vehicle.url)
                        else:
                            with LossyUdpRelay(vehicle.port, delay_s=0.1, drop=0.1, seed=args.seed + run) as relay:
                                report = upload_package_sync(pkg, relay.gcs_url)
                                dropped += relay.dropped
                        totals.append(time.monotonic() - started)
                    assert report.readback_ok
                    ups.append(report.upload_time_s)
                    downs.append(report.readback_time_s)
                    attempts = max(attempts, report.mission_attempts)
                rows.append(
                    (
                        link,
                        report.n_mission_items,
                        report.n_fence_items,
                        statistics.median(ups),
                        statistics.median(downs),
                        statistics.median(totals),
                        attempts,
                        dropped // args.repeat,
                    )
                )
                print(f"done: {link}, {report.n_mission_items} items", file=sys.stderr)

    print(
        f"\nsim vehicle: {args.autopilot}; per-message timeout {DEFAULT_MESSAGE_TIMEOUT_S} s, "
        f"retries {DEFAULT_RETRIES}; median of {args.repeat} run(s); total includes connecting\n"
    )
    header = ("link", "mission", "fence", "upload s", "read-back s", "total s", "attempts", "dropped")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for link, n, nf, up, down, total, att, drop in rows:
        print(f"| {link} | {n} | {nf} | {up:.2f} | {down:.2f} | {total:.2f} | {att} | {drop} |")
    return 0


def _sitl_bench(sizes: list[int], seed: int) -> int:
    """Upload time against item count for each link profile, mavsdk's transfer and the adaptive one."""
    from _links import PROFILES, LinkProfile, RadioLink
    from _sitl import sitl, sitl_binary

    from gcsplan.errors import UploadError
    from gcsplan.sitl.run import upload_when_ready
    from gcsplan.upload.adaptive import upload_package_adaptive

    if sitl_binary() is None:
        print("no ArduPlane SITL: set GCSPLAN_ARDUPLANE", file=sys.stderr)
        return 2
    profiles = [LinkProfile(name="direct", one_way_s=0.0, drop=0.0), *PROFILES.values()]
    rows: list[tuple[str, int, str, str, str]] = []
    with tempfile.TemporaryDirectory() as tmp, sitl(12, speedup=1.0, tmp=Path(tmp)) as proc:
        upload_when_ready(make_package("ardupilot", 3), f"tcpout://127.0.0.1:{proc.port}")
        for profile in profiles:
            for size in sizes:
                pkg = make_package("ardupilot", size, n_fence=4)
                totals: dict[str, float] = {}
                for name, upload in (("mavsdk", upload_package_sync), ("adaptive", upload_package_adaptive)):
                    with RadioLink(proc.port + 2, profile, seed=seed) as link:
                        started = time.monotonic()
                        try:
                            r = upload(pkg, link.gcs_url)
                            totals[name] = time.monotonic() - started
                            cell = f"{r.upload_time_s:.1f} + {r.readback_time_s:.1f} s"
                        except UploadError as exc:
                            cell = f"failed after {time.monotonic() - started:.0f} s ({type(exc).__name__})"
                    rows.append((profile.describe(), len(pkg.items) + len(pkg.fence), name, cell, ""))
                    print(f"done: {profile.name} {size} {name}: {cell}", file=sys.stderr)
                if len(totals) == 2:
                    rows[-1] = (*rows[-1][:4], f"{totals['adaptive'] / totals['mavsdk']:.2f}")
    print("\nArduPlane SITL at speed-up 1, serial1 through the link; upload + read-back (fence 4 items); "
          "ratio: adaptive / mavsdk total time\n")
    header = ("link", "items", "transfer", "upload + read-back", "ratio")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for row in rows:
        print("| " + " | ".join(str(c) for c in row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
