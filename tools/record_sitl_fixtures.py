"""Record what ArduPlane SITL stores for the missions the tests send: tests/fixtures/sitl_storage/*.json.

One SITL (instance 5 unless --instance), home STORAGE_HOME, default parameters. For each package:
upload through the product's path (mavsdk, :func:`gcsplan.upload.session.upload_package_sync`), then
read mission and fence back with pymavlink (an independent parser) and write the (sent, stored) pairs:

* ``paper``: the packaged paper-nfz.yaml, planned and exported for ardupilot, with its fence;
* ``uav``: the packaged uav-airfield.yaml (small UAV, fence circles);
* ``edge``: hand-made items at the storage limits (whole metres, 255 clamps, loiter radii, frames), a
  polygon fence;
* ``refusal``: a 5-item mission, then 656 items (one more than the storage holds): what mavsdk
  reports, the raw MISSION_ACK and STATUSTEXT, and what the vehicle holds afterwards.

The tests without SITL (tests/test_sitl_storage_model.py) check gcsplan's storage model and the
simulated vehicle against these files. Run: ``python3 tools/record_sitl_fixtures.py`` (about 30 s).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcsplan.errors import UploadError
from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.sitl.flight import connect, download_items
from gcsplan.sitl.process import find_binary, sitl_running
from gcsplan.sitl.record import items_document
from gcsplan.sitl.run import upload_when_ready
from gcsplan.upload.session import upload_package_sync
from tests._sim import make_package
from tests._sitl import FIXTURES, STORAGE_HOME

E7 = 10_000_000


def planned_package(mission_name: str) -> MissionPackage:
    """A packaged mission planned and exported for ardupilot."""
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.cli import packaged_missions
    from gcsplan.mission import load_mission

    path = next(p for p in packaged_missions() if p.name == mission_name)
    result = plan(load_mission(path))
    result.raise_for_status()
    return build_mission(result, "ardupilot").package


def edge_package() -> MissionPackage:
    """Items at the edges of ArduPlane's storage (formats.md §0 lists what is expected)."""
    lat, lon = round(STORAGE_HOME[0] * E7), round(STORAGE_HOME[1] * E7)
    rows: list[dict[str, Any]] = [
        dict(frame=0, command=16, z=488.0),
        dict(frame=6, command=22, param1=12.7, param4=0.0, z=50.004),
        dict(frame=6, command=16, param1=5.0, param2=12.7, param3=-3.0, param4=45.0, z=100.377),
        dict(frame=6, command=16, param2=300.0, param3=300.0, z=100.0),
        dict(frame=6, command=16, param2=0.4, param3=254.9, z=99.999),
        dict(frame=5, command=16, param2=20.0, z=600.5),
        dict(frame=3, command=16, param2=1.0, z=120.74),
        dict(frame=6, command=18, param1=2.5, param3=256.0, z=100.0),
        dict(frame=6, command=18, param1=0.5, param3=-305.0, z=100.0),
        dict(frame=6, command=18, param1=300.0, param3=2600.0, z=100.0),
        dict(frame=6, command=19, param1=30.0, param3=-80.0, z=100.0),
        dict(frame=6, command=31, param1=1.0, param2=123.4, z=100.0),
        dict(frame=6, command=17, param3=-150.7, z=100.0),
    ]
    items = tuple(RawItem(seq=i, current=1 if i == 0 else 0, x=lat + 900 * i, y=lon + 700 * i, **r)
                  for i, r in enumerate(rows))
    fence = tuple(
        RawItem(seq=j, frame=0, command=5004, autocontinue=0, param1=r, x=lat + 5000 * (j + 1), y=lon - 4000 * j,
                mission_type=MISSION_TYPE_FENCE)
        for j, r in enumerate((250.5, 1000.0, 33.3))
    )
    square = ((1, 1), (1, 3), (3, 3), (3, 1))
    fence += tuple(
        RawItem(seq=len(fence) + k, frame=0, command=5002, autocontinue=0, param1=4.0, x=lat + 4000 * a,
                y=lon + 4000 * b, mission_type=MISSION_TYPE_FENCE)
        for k, (a, b) in enumerate(square)
    )
    return MissionPackage(profile="ardupilot", items=items, fence=fence, home_lat_deg=STORAGE_HOME[0],
                          home_lon_deg=STORAGE_HOME[1], home_alt_m=STORAGE_HOME[2], name="edge")


def _upload(pkg: MissionPackage, url: str) -> dict[str, Any]:
    t0 = time.monotonic()
    try:
        report = upload_package_sync(pkg, url, timeout_s=30.0)
    except UploadError as exc:
        return {"ok": False, "error": type(exc).__name__, "message": str(exc), "vehicle_state": exc.vehicle_state,
                "time_s": round(time.monotonic() - t0, 2)}
    return {"ok": True, "mission_readback": report.mission_readback.summary(),
            "fence_readback": report.fence_readback.summary() if report.fence_readback else None,
            "time_s": round(time.monotonic() - t0, 2)}


def record(pkg: MissionPackage, port: int, url: str) -> dict[str, Any]:
    up = _upload(pkg, url)
    mav = connect(port)
    try:
        stored = download_items(mav)
        fence = download_items(mav, mission_type=MISSION_TYPE_FENCE) if pkg.fence else ()
    finally:
        mav.close()
    return {"name": pkg.name, "home": list(STORAGE_HOME), "upload": up, "items_sent": items_document(pkg.items),
            "fence_sent": items_document(pkg.fence), "mission_stored": items_document(stored),
            "fence_stored": items_document(fence)}


def raw_count_refusal(port: int, count: int) -> dict[str, Any]:
    """Send MISSION_COUNT ``count`` with pymavlink: the vehicle's MISSION_ACK and STATUSTEXTs."""
    mav = connect(port)
    try:
        mav.mav.mission_count_send(mav.target_system, mav.target_component, count, 0)
        texts: list[str] = []
        ack = None
        end = time.monotonic() + 5.0
        while ack is None and time.monotonic() < end:
            m = mav.recv_match(type=["MISSION_ACK", "STATUSTEXT", "MISSION_REQUEST", "MISSION_REQUEST_INT"],
                               blocking=True, timeout=0.5)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                texts.append(str(m.text))
            elif m.get_type() == "MISSION_ACK":
                ack = int(m.type)
            else:
                return {"count": count, "requested_item": int(m.seq), "statustext": texts}
        time.sleep(0.3)
        while (m := mav.recv_match(type="STATUSTEXT", blocking=False)) is not None:
            texts.append(str(m.text))
        stored = download_items(mav)
    finally:
        mav.close()
    return {"count": count, "mission_ack": ack, "statustext": texts, "mission_stored_after": items_document(stored)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=int, default=5)
    ap.add_argument("-o", "--outdir", type=Path, default=FIXTURES)
    args = ap.parse_args()
    binary = find_binary()
    meta = {"binary_sha256": hashlib.sha256(binary.read_bytes()).hexdigest()[:16],
            "firmware": "ArduPlane V4.7.0-dev (ArduPilot 90700977), SITL defaults plane.parm, wiped eeprom"}
    docs: dict[str, dict[str, Any]] = {}
    with sitl_running(STORAGE_HOME, binary=binary, instance=args.instance, speedup=10.0) as proc:
        upload_when_ready(make_package("ardupilot", 2), proc.url)  # storage is ready some seconds after boot
        for name, pkg in (("paper", planned_package("paper-nfz.yaml")), ("uav", planned_package("uav-airfield.yaml")),
                          ("edge", edge_package())):
            pkg = replace(pkg, name=name, home_lat_deg=STORAGE_HOME[0], home_lon_deg=STORAGE_HOME[1])
            docs[name] = record(pkg, proc.port, proc.url)
            print(f"{name}: {len(pkg.items)} items, {len(pkg.fence)} fence: {docs[name]['upload']}", file=sys.stderr)
        small = replace(make_package("ardupilot", 4), name="refusal-before")
        before = record(small, proc.port, proc.url)
        big = replace(make_package("ardupilot", 655), name="refusal")
        refusal = {"name": "refusal", "home": list(STORAGE_HOME), "before": before, "items_sent_count": len(big.items),
                   "upload": _upload(big, proc.url), "raw": raw_count_refusal(proc.port, len(big.items))}
        mav = connect(proc.port)
        try:
            refusal["mission_stored_after"] = items_document(download_items(mav))
        finally:
            mav.close()
        docs["refusal"] = refusal
        print(f"refusal: {refusal['upload']}", file=sys.stderr)
    for name, doc in docs.items():
        doc["meta"] = meta
        path = args.outdir / f"{name}.json"
        write_atomic(path, dumps_json(doc))
        print(f"wrote {path} ({path.stat().st_size} bytes)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
