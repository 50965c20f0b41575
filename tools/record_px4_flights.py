"""Record PX4 SITL flights for the PX4 tracking model: tests/fixtures/px4_flights{,_holdout}/*.json.

Each flight is a seeded random small-UAV scene sized for the PX4 SIH airplane (``tools/bench_asflown.py``
``scene_yaml(seed, "px4")``: R_min 100 m, 14 m/s, margin 30 m, 11-20 circles), flown through the product's
path (:func:`gcsplan.app.fly.fly_source` with ``autopilot`` px4: planned with NAV_TAKEOFF from the climb-out
end, exported for px4, uploaded with mavsdk, PX4 started at speed-up 10 on ``--instances`` and stopped by pid
however the flight ends) and kept at 2 Hz as a ``gcsplan.sitlflight/1`` document (``autopilot: px4``; item 0
is the NAV_TAKEOFF) that :func:`gcsplan.flight.record.load_record` reads.

The calibration set (:data:`CALIBRATION`) is what ``tools/calibrate_tracking.py --autopilot px4`` fits; the
held-out set (:data:`HOLDOUT`, other seeds) is what ``tests/test_px4_model.py`` checks the calibrated model on.
Run: ``GCSPLAN_PX4=../shared/px4-sitl python3 tools/record_px4_flights.py [--set calibration|holdout]
[--seeds N ...] [--instance N]`` (about 1.5 min a flight, one at a time: two mavsdk uploads in two threads of
one process crashed the native binding (segfault); run a second recorder with other seeds on another instance
to fly two at a time).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
import time
from pathlib import Path
from queue import Queue
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_asflown import on_instances, scene_yaml

from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.mavlink.items import RawItem

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures"
SETS = {"calibration": (FIXTURES / "px4_flights", (101, 102, 103, 104, 105, 106)),
        "holdout": (FIXTURES / "px4_flights_holdout", (201, 202, 203, 204))}
CALIBRATION, HOLDOUT = SETS["calibration"][1], SETS["holdout"][1]
RECORD_HZ = 2.0


def _items(items: tuple[RawItem, ...]) -> list[dict[str, Any]]:
    return [{"alt": it.z, "autocontinue": it.autocontinue, "command": it.command, "frame": it.frame,
             "lat": it.lat_deg, "lon": it.lon_deg, "param1": it.param1, "param2": it.param2, "param3": it.param3,
             "param4": it.param4 if it.param4 == it.param4 else None} for it in items]


def record(seed: int, instances: Queue[int], workdir: Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Fly scene ``seed`` in PX4 SITL and return its ``gcsplan.sitlflight/1`` document."""
    import yaml

    from gcsplan.app.fly import FlyOptions, fly_source
    from gcsplan.flight.record import FORMAT
    from gcsplan.settings import Autopilot

    name = f"px4_{seed}"
    text = scene_yaml(seed, "px4").replace(f"name: bench{seed}", f"name: {name}")
    src = workdir / f"{name}.yaml"
    src.write_text(text, encoding="utf-8")
    doc = yaml.safe_load(text)
    inst = instances.get()
    try:
        outcome = fly_source(src, outdir=workdir / name, options=FlyOptions(
            autopilot=Autopilot.PX4, instance=inst, speedup=10.0, progress=False))
    finally:
        instances.put(inst)
    run, scene = outcome.run, outcome.scene
    tr = run.track
    keep, nxt = [], -1.0
    for i, t in enumerate(tr.t_s):
        if t >= nxt - 1e-6:
            keep.append(i)
            nxt = float(t) + 1.0 / RECORD_HZ
    return {
        "format": FORMAT, "name": name, "autopilot": "px4",
        "source": f"PX4 SITL ({meta['firmware']}), speedup {run.speedup:g}, instance {run.instance}",
        "origin_lat_lon_deg": [scene.frame.origin_lat_deg, scene.frame.origin_lon_deg],
        "home": [run.package.home_lat_deg, run.package.home_lon_deg, run.package.home_alt_m, scene.heading_deg],
        "items_sent": _items(run.package.items), "items_readback": _items(run.stored_mission),
        "fence_sent": _items(run.package.fence), "fence_readback": _items(run.stored_fence),
        "params": dict(run.params),
        "track": {"t": [round(float(tr.t_s[i]), 3) for i in keep],
                  "lat": [round(float(tr.lat_deg[i]), 8) for i in keep],
                  "lon": [round(float(tr.lon_deg[i]), 8) for i in keep],
                  "alt": [round(float(tr.alt_m[i]), 2) for i in keep],
                  "ve": [round(float(tr.ve_m_s[i]), 3) for i in keep],
                  "vn": [round(float(tr.vn_m_s[i]), 3) for i in keep],
                  "roll_deg": [round(float(tr.roll_deg[i]), 2) for i in keep],
                  "mc": [int(tr.seq[i]) for i in keep]},
        "track_hz": int(RECORD_HZ),
        "meta": {**meta, "kind": "px4", "mission": name, "mode": "fly", "seed": seed,
                 "mission_yaml": {k: v for k, v in doc.items() if k != "export"},
                 "fly_score": {"rms_from_predicted_m": outcome.score.rms_from_predicted_m,
                               "clearance_error_m": outcome.score.clearance_error_m,
                               "flown_min_clearance_m": outcome.score.flown.min_clearance_m}},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=sorted(SETS), nargs="+", default=sorted(SETS))
    ap.add_argument("--instance", type=int, default=4)
    ap.add_argument("--seeds", type=int, nargs="+", help="only these seeds of the chosen set(s)")
    args = ap.parse_args()
    from gcsplan.sitl.px4 import find_px4

    binary = find_px4()
    meta = {"binary_sha256": hashlib.sha256(binary.read_bytes()).hexdigest()[:16],
            "firmware": "PX4 main 2026-06-30 (289f3203ec), px4_sitl SIH airframe 10041_sihsim_airplane, defaults"}
    cases = [(folder, seed) for s in args.set for folder, seeds in [SETS[s]] for seed in seeds
             if not args.seeds or seed in args.seeds]
    with tempfile.TemporaryDirectory(prefix="gcsplan-px4-record-") as tmp:
        def fly(case: tuple[Path, int], q: Queue[int]) -> dict[str, Any]:
            folder, seed = case
            t0 = time.monotonic()
            try:
                doc = record(seed, q, Path(tmp), meta)
            except Exception as exc:  # one scene that cannot be flown does not stop the others
                print(f"seed {seed}: not recorded: {exc}", file=sys.stderr, flush=True)
                return {}
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"{doc['name']}.json"
            write_atomic(path, dumps_json(doc))
            print(f"wrote {path} ({path.stat().st_size} bytes, {len(doc['track']['t'])} samples, "
                  f"{time.monotonic() - t0:.0f} s; flown min clearance "
                  f"{doc['meta']['fly_score']['flown_min_clearance_m']:.2f} m)", file=sys.stderr, flush=True)
            return doc

        on_instances(fly, cases, [args.instance])
    return 0


if __name__ == "__main__":
    sys.exit(main())
