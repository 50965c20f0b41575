"""As flown in wind (issue 13): predicted against flown minimum clearance and flight time in ArduPlane SITL.

Seeded small-UAV scenes (the generator of ``tools/bench_asflown.py``: R_min 150 m, 22 m/s airspeed,
margin 50 m) are flown with ``gcsplan fly SCENE.yaml --wind W@FROM``: each is planned at the
conservative ground radius for that wind, exported with the tracking model in that wind (so the
pre-compensation keeps the margin + buffer as flown in wind), and flown in SITL with the same steady
wind (``SIM_WIND_SPD``/``SIM_WIND_DIR``, ``SIM_WIND_TURB 0``). Printed per flight: predicted and flown
minimum clearance (whole flight, climb-out included), their difference, the flight time from the
climb-out end to the goal pass (predicted by the model / flown) and kept or entered.

Run: ``python3 tools/bench_wind_flown.py [--seeds 1-3] [--winds 0,5@90,5@225,10@0,10@135]``
(SITL instances 5 and 6 by default, two flights at a time; each ``gcsplan fly`` stops its SITL by pid,
and the bench stops a fly process it started by pid when interrupted).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from queue import Queue
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_asflown import _seeds, flight_arguments, on_instances, scene_yaml, work_folder  # noqa: E402

DEFAULT_WINDS = "0,5@90,5@225,10@0,10@135"


def fly_one(seed: int, wind: str, work: Path, instances: Queue[int], speedup: float) -> dict[str, Any]:
    """Fly one scene in one wind with ``gcsplan fly`` and read its ``sitl_flight.json``."""
    path = work / f"bench{seed}.yaml"
    if not path.exists():
        path.write_text(scene_yaml(seed))
    tag = wind.replace("@", "from")
    out = work / f"bench{seed}_w{tag}"
    inst = instances.get()
    t0 = time.monotonic()
    cmd = [sys.executable, "-m", "gcsplan", "-q", "fly", str(path), "--instance", str(inst),
           "--speedup", f"{speedup:g}", "-o", str(out)]
    if wind != "0":
        cmd += ["--wind", wind]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, err = proc.communicate(timeout=1200)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)  # fly stops its SITL by pid on the way out
            proc.wait(timeout=30)
        instances.put(inst)
    row: dict[str, Any] = {"seed": seed, "wind": wind, "wall_s": time.monotonic() - t0}
    if proc.returncode != 0:
        row["error"] = (err.strip().splitlines() or ["?"])[-1]
        return row
    flight = json.loads((out / "sitl_flight.json").read_text())
    metrics = json.loads((out / "trajectory.json").read_text())["metrics"]
    sc = flight["score"]
    row.update(predicted=sc["predicted"]["min_clearance_m"], flown=sc["flown"]["min_clearance_m"],
               kept=sc["flown"]["kept_margin"], pred_kept=sc["predicted"]["kept_margin"],
               t_pred=flight.get("predicted_goal_time_s", math.nan), t_flown=flight.get("flown_goal_time_s", math.nan),
               t_path=metrics.get("flight_time_s", math.nan), r_plan=metrics.get("planning_radius_m", 150.0),
               rms=sc["rms_from_predicted_m"])
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    flight_arguments(ap, "1-3")
    ap.add_argument("--winds", default=DEFAULT_WINDS, help=f"comma list of SPEED@FROM or 0 (default {DEFAULT_WINDS})")
    args = ap.parse_args()
    work = work_folder(args.keep, "bench_wind_flown-")
    cases = [(s, w) for s in _seeds(args.seeds) for w in args.winds.split(",")]
    t0 = time.monotonic()
    rows = on_instances(lambda c, q: fly_one(c[0], c[1], work, q, args.speedup), cases, args.instances)
    print("| scene | wind m/s @ from° | R_plan m | predicted min clr m | flown min clr m | flown − predicted m | "
          "time predicted / flown s | ∫ds/V_g s | RMS flown vs predicted m | margin 50 m |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    ok = [r for r in rows if "error" not in r]
    for r in rows:
        w = "0" if r["wind"] == "0" else r["wind"].replace("@", " @ ")
        if "error" in r:
            print(f"| bench{r['seed']} | {w} | | | | | | | | not flown: {r['error']} |")
            continue
        print(f"| bench{r['seed']} | {w} | {r['r_plan']:.1f} | {r['predicted']:.2f} | {r['flown']:.2f} | "
              f"{r['flown'] - r['predicted']:+.2f} | {r['t_pred']:.1f} / {r['t_flown']:.1f} | {r['t_path']:.1f} | "
              f"{r['rms']:.2f} | {'kept' if r['kept'] else 'ENTERED'} |")
    if ok:
        err = [r["flown"] - r["predicted"] for r in ok]
        dt = [r["t_flown"] - r["t_pred"] for r in ok if math.isfinite(r["t_flown"] - r["t_pred"])]
        print(f"\nflown {len(ok)} of {len(rows)}; kept the margin {sum(r['kept'] for r in ok)}, entered "
              f"{sum(not r['kept'] for r in ok)}")
        print(f"flown − predicted min clearance: {min(err):+.2f} … {max(err):+.2f} m (median "
              f"{statistics.median(err):+.2f}); flown min clearance {min(r['flown'] for r in ok):.2f} … "
              f"{max(r['flown'] for r in ok):.2f} m")
        if dt:
            print(f"flown − predicted flight time: {min(dt):+.1f} … {max(dt):+.1f} s "
                  f"(median {statistics.median(dt):+.1f})")
    print(f"wall time {time.monotonic() - t0:.0f} s ({len(args.instances)} SITL at a time, speed-up {args.speedup:g}); "
          f"outputs in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
