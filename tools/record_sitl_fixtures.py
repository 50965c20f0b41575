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

``--flights`` records the held-out flights instead: tests/fixtures/sitl_flights_holdout/*.json
(``gcsplan.sitlflight/1``, the format of tests/fixtures/sitl_flights/ that gcsplan.flight.record reads),
missions the tracking model was NOT calibrated on (:data:`HOLDOUT`: other turn radii, headings and places,
and a polygon scene). Each is flown through the product's path (:func:`gcsplan.app.fly.fly_source`:
planned from the climb-out end, exported for ardupilot, NAV_TAKEOFF at the start, SITL started with
``--instance`` at speed-up 10 and stopped by pid however the flight ends) and kept at 2 Hz. Polygon zones
go to ``meta.polygon_zones`` ([lat_deg, lon_deg] vertices, edges straight in the plane of
``origin_lat_lon_deg``); ``meta.mission_yaml`` keeps the circles, as the calibration records do. Run:
``GCSPLAN_ARDUPLANE=.../arduplane python3 tools/record_sitl_fixtures.py --flights`` (about 1 min a flight).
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
HOLDOUT_DIR = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "sitl_flights_holdout"
#: kept samples per second of a flight record (the calibration records' rate)
RECORD_HZ = 2.0

#: held-out missions: none of these scenes, radii or headings is among the calibration flights
#: (rnd2/5/11/14, uav-airfield, construct_uav9 at R_min 150 m near 47.47 N 8.42 E; synthetic arc, S-turn, loiter)
HOLDOUT: dict[str, dict[str, Any]] = {
    "ho_r200_north": {
        "description": "held-out: R_min 200 m, northbound, three circles (near Bern)",
        "start": {"lat_deg": 46.9300, "lon_deg": 7.4400, "heading_deg": 0.0},
        "goal": {"lat_deg": 46.9620, "lon_deg": 7.4450, "heading_deg": 20.0},
        "aircraft": {"min_turn_radius_m": 200, "cruise_speed_m_s": 22}, "safety_margin_m": 60,
        "no_fly_zones": [{"name": "a", "lat_deg": 46.9430, "lon_deg": 7.4400, "radius_m": 220},
                         {"name": "b", "lat_deg": 46.9520, "lon_deg": 7.4510, "radius_m": 180},
                         {"name": "c", "lat_deg": 46.9560, "lon_deg": 7.4360, "radius_m": 150}],
    },
    "ho_r250_west": {
        "description": "held-out: R_min 250 m, westbound, two circles (near Lausanne)",
        "start": {"lat_deg": 46.5500, "lon_deg": 6.6500, "heading_deg": 270.0},
        "goal": {"lat_deg": 46.5420, "lon_deg": 6.6020, "heading_deg": 240.0},
        "aircraft": {"min_turn_radius_m": 250, "cruise_speed_m_s": 22}, "safety_margin_m": 50,
        "no_fly_zones": [{"name": "a", "lat_deg": 46.5495, "lon_deg": 6.6310, "radius_m": 260},
                         {"name": "b", "lat_deg": 46.5440, "lon_deg": 6.6160, "radius_m": 200}],
    },
    "ho_r120_southwest": {
        "description": "held-out: R_min 120 m, south-westbound, three circles (near Geneva)",
        "start": {"lat_deg": 46.2400, "lon_deg": 6.1500, "heading_deg": 225.0},
        "goal": {"lat_deg": 46.2200, "lon_deg": 6.1180, "heading_deg": 200.0},
        "aircraft": {"min_turn_radius_m": 120, "cruise_speed_m_s": 22}, "safety_margin_m": 40,
        "no_fly_zones": [{"name": "a", "lat_deg": 46.2330, "lon_deg": 6.1390, "radius_m": 150},
                         {"name": "b", "lat_deg": 46.2260, "lon_deg": 6.1330, "radius_m": 120},
                         {"name": "c", "lat_deg": 46.2270, "lon_deg": 6.1230, "radius_m": 140}],
    },
    "ho_polygons": {
        "description": "held-out: the packaged uav-polygons scene (two polygons and a circle, start heading 60)",
        "packaged": "uav-polygons.yaml",
    },
}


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


def _holdout_yaml(name: str) -> dict[str, Any]:
    """The mission YAML document of a held-out flight."""
    import yaml

    spec = HOLDOUT[name]
    if "packaged" in spec:
        from gcsplan.cli import packaged_missions

        path = next(p for p in packaged_missions() if p.name == spec["packaged"])
        doc: dict[str, Any] = yaml.safe_load(path.read_text(encoding="utf-8"))
        doc["description"] = spec["description"]
    else:
        doc = {k: v for k, v in spec.items()}
        doc["altitude_m"] = 100
    doc["name"] = name
    doc.setdefault("export", {})["home_altitude_amsl_m"] = 400
    return doc


def _flight_items(items: tuple[RawItem, ...]) -> list[dict[str, Any]]:
    return [{"alt": it.z, "autocontinue": it.autocontinue, "command": it.command, "frame": it.frame,
             "lat": it.lat_deg, "lon": it.lon_deg, "param1": it.param1, "param2": it.param2, "param3": it.param3,
             "param4": it.param4} for it in items]


def record_holdout(name: str, *, instance: int, workdir: Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Fly one held-out mission in SITL and return its ``gcsplan.sitlflight/1`` document."""
    import yaml

    from gcsplan.app.fly import FlyOptions, fly_source
    from gcsplan.flight.record import FORMAT

    doc = _holdout_yaml(name)
    src = workdir / f"{name}.yaml"
    src.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    outcome = fly_source(src, outdir=workdir / name, options=FlyOptions(instance=instance, speedup=10.0,
                                                                         progress=False))
    run, scene = outcome.run, outcome.scene
    tr = run.track
    keep, nxt = [], -1.0
    for i, t in enumerate(tr.t_s):
        if t >= nxt - 1e-6:
            keep.append(i)
            nxt = float(t) + 1.0 / RECORD_HZ
    circles = [z for z in doc["no_fly_zones"] if "vertices" not in z]
    polygons = [{"name": z["name"], "vertices": z["vertices"]} for z in doc["no_fly_zones"] if "vertices" in z]
    return {
        "format": FORMAT, "name": name,
        "source": f"ArduPlane SITL ({meta['firmware']}), speedup {run.speedup:g}, instance {run.instance}",
        "origin_lat_lon_deg": [scene.frame.origin_lat_deg, scene.frame.origin_lon_deg],
        "home": [run.package.home_lat_deg, run.package.home_lon_deg, run.package.home_alt_m, scene.heading_deg],
        "items_sent": _flight_items(run.package.items), "items_readback": _flight_items(run.stored_mission),
        "fence_sent": _flight_items(run.package.fence), "fence_readback": _flight_items(run.stored_fence),
        "params": dict(run.params),
        "track": {"t": [round(float(tr.t_s[i]), 3) for i in keep],
                  "lat": [round(float(tr.lat_deg[i]), 8) for i in keep],
                  "lon": [round(float(tr.lon_deg[i]), 8) for i in keep],
                  "ve": [round(float(tr.ve_m_s[i]), 3) for i in keep],
                  "vn": [round(float(tr.vn_m_s[i]), 3) for i in keep],
                  "roll_deg": [round(float(tr.roll_deg[i]), 2) for i in keep],
                  "mc": [int(tr.seq[i]) for i in keep]},
        "track_hz": int(RECORD_HZ),
        "meta": {**meta, "kind": "holdout", "mission": name, "mode": "fly",
                 "mission_yaml": {**{k: v for k, v in doc.items() if k != "export"}, "no_fly_zones": circles},
                 "polygon_zones": polygons,
                 "fly_score": {"rms_from_predicted_m": outcome.score.rms_from_predicted_m,
                               "clearance_error_m": outcome.score.clearance_error_m,
                               "flown_min_clearance_m": outcome.score.flown.min_clearance_m}},
    }


def record_holdouts(names: list[str], *, instance: int, outdir: Path, meta: dict[str, Any]) -> None:
    """Record the held-out flights ``names`` one after the other (one SITL at a time)."""
    import tempfile

    outdir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="gcsplan-holdout-") as tmp:
        for name in names:
            t0 = time.monotonic()
            doc = record_holdout(name, instance=instance, workdir=Path(tmp), meta=meta)
            path = outdir / f"{name}.json"
            write_atomic(path, dumps_json(doc))
            print(f"wrote {path} ({path.stat().st_size} bytes, {len(doc['track']['t'])} samples, "
                  f"{time.monotonic() - t0:.0f} s)", file=sys.stderr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=int, default=5)
    ap.add_argument("-o", "--outdir", type=Path, default=None,
                    help=f"default {FIXTURES} ({HOLDOUT_DIR} with --flights)")
    ap.add_argument("--flights", nargs="*", metavar="NAME", default=None,
                    help=f"record the held-out flights (default all: {', '.join(HOLDOUT)}) instead of the storage")
    args = ap.parse_args()
    binary = find_binary()
    meta = {"binary_sha256": hashlib.sha256(binary.read_bytes()).hexdigest()[:16],
            "firmware": "ArduPlane V4.7.0-dev (ArduPilot 90700977), SITL defaults plane.parm, wiped eeprom"}
    if args.flights is not None:
        unknown = sorted(set(args.flights) - set(HOLDOUT))
        if unknown:
            ap.error(f"unknown held-out flight(s) {', '.join(unknown)}; known: {', '.join(HOLDOUT)}")
        record_holdouts(args.flights or list(HOLDOUT), instance=args.instance, outdir=args.outdir or HOLDOUT_DIR,
                        meta=meta)
        return 0
    args.outdir = args.outdir or FIXTURES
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
