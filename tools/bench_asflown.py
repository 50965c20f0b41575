"""Predicted vs flown: random small-UAV scenes planned, exported and flown in ArduPlane SITL or PX4 SITL.

Seeded scenes (R_min 150 m, 22 m/s, margin 50 m, 8-20 circular zones weaving across a 5-8 km
route, home 400 m AMSL, 120 m altitude) are each flown with ``gcsplan fly`` (a subprocess per
scene, SITL instances 5 and 6 by default, two at a time). Printed per scene: the predicted (the
export's simulated as-flown) and the SITL-flown minimum clearance, their difference, kept/entered,
the RMS distance of the flown from the predicted track, and the exported waypoint length against
the planned one; then the error distribution.

``--autopilot px4`` flies the scenes sized for the PX4 SIH airplane (R_min 100 m, 14 m/s, margin 30 m, 11-20
zones) in PX4 SITL (``$GCSPLAN_PX4``), NAV_TAKEOFF first; the table adds the zone PX4 passed closest against
the predicted closest (with the zones predicted within 0.5 m of it: the construction leaves several tight) and
the mission items against the ArduPilot profile's for the same plan.

Run: ``python3 tools/bench_asflown.py [--autopilot px4] [--seeds 1-10] [--instances 5 6] [--speedup 10]``
(~4 min; PX4 ~8 min).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from queue import Queue
from typing import Any, TypeVar

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gcsplan.geo import LocalFrame  # noqa: E402

LAT0, LON0 = 47.47, 8.42


T = TypeVar("T")


#: scene sizes per autopilot: (R_min m, cruise m/s, margin m, zone count range); PX4: the SIH airplane
SIZES = {"ardupilot": (150.0, 22.0, 50.0, (8, 20)), "px4": (100.0, 14.0, 30.0, (11, 20))}


def scene_yaml(seed: int, autopilot: str = "ardupilot") -> str:
    """A random small-UAV scene: zones alternate sides of the start-goal line (S-turns).

    ``autopilot`` px4 sizes it for the PX4 SIH airplane (R_min 100 m, 14 m/s, margin 30 m, 11-20 zones) with
    the zone geometry scaled by 100/150.
    """
    radius, speed, margin, counts = SIZES[autopilot]
    k = radius / 150.0
    rnd = random.Random(seed)
    fr = LocalFrame(LAT0, LON0)
    length = rnd.uniform(5000, 8000)
    brg = rnd.uniform(0, 2 * math.pi)
    gx, gy = length * math.cos(brg), length * math.sin(brg)
    n = rnd.randint(*counts)
    zones: list[tuple[float, float, float]] = []
    tries = 0
    while len(zones) < n and tries < 5000:
        tries += 1
        s = rnd.uniform(0.12, 0.88)
        off = (-1) ** len(zones) * rnd.uniform(0, 700 * k)
        r = rnd.uniform(80, 350) * k
        cx, cy = s * gx - off * math.sin(brg), s * gy + off * math.cos(brg)
        if math.hypot(cx, cy) < r + 700 or math.hypot(cx - gx, cy - gy) < r + 700:
            continue
        if any(math.hypot(cx - a, cy - b) < r + c + 40 * k for a, b, c in zones):
            continue
        zones.append((cx, cy, r))
    h0 = (90 - math.degrees(brg) + rnd.uniform(-30, 30)) % 360
    h1 = (90 - math.degrees(brg) + rnd.uniform(-30, 30)) % 360
    glat, glon = fr.to_geodetic(gx, gy)
    lines = [f"name: bench{seed}", f"description: random small-UAV scene, seed {seed}",
             f"start: {{lat_deg: {LAT0}, lon_deg: {LON0}, heading_deg: {h0:.1f}}}",
             f"goal: {{lat_deg: {float(glat):.7f}, lon_deg: {float(glon):.7f}, heading_deg: {h1:.1f}}}",
             "altitude_m: 120", f"aircraft: {{min_turn_radius_m: {radius:g}, cruise_speed_m_s: {speed:g}}}",
             f"safety_margin_m: {margin:g}", "export: {home_altitude_amsl_m: 400}", "no_fly_zones:"]
    for k, (cx, cy, r) in enumerate(zones):
        la, lo = fr.to_geodetic(cx, cy)
        lines.append(f"  - {{name: z{k}, lat_deg: {float(la):.7f}, lon_deg: {float(lo):.7f}, radius_m: {r:.1f}}}")
    return "\n".join(lines) + "\n"


def ardupilot_items(path: Path) -> int:
    """Mission items of the ArduPilot profile for the plan of ``path`` (planned with NAV_TAKEOFF, as flown)."""
    from dataclasses import replace

    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission, export_options_of
    from gcsplan.mission import load_mission

    m = load_mission(path)
    m = replace(m, export=replace(export_options_of(m), takeoff=True))
    return build_mission(plan(m), "ardupilot").item_count


def fly_one(seed: int, work: Path, instances: Queue[int], speedup: float, autopilot: str = "ardupilot"
            ) -> dict[str, Any]:
    path = work / f"bench{seed}.yaml"
    path.write_text(scene_yaml(seed, autopilot))
    out = work / f"bench{seed}"
    inst = instances.get()
    t0 = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-m", "gcsplan", "-q", "fly", str(path), "--instance", str(inst),
                            "--speedup", f"{speedup:g}", "--autopilot", autopilot, "-o", str(out)], cwd=REPO,
                           capture_output=True, text=True, timeout=900)
    finally:
        instances.put(inst)
    row: dict[str, Any] = {"seed": seed, "wall_s": time.monotonic() - t0}
    if p.returncode != 0:
        row["error"] = (p.stderr.strip().splitlines() or ["?"])[-1]
        return row
    flight = json.loads((out / "sitl_flight.json").read_text())
    metrics = json.loads((out / "trajectory.json").read_text())["metrics"]
    sc = flight["score"]
    ex = sc.get("expected_with_track_noise")
    row["expected"] = ex["expected_min_clearance_m"] if ex else None
    row["p05"] = ex["p05_min_clearance_m"] if ex else None
    row["candidates"] = ex.get("closest_zone_candidates", []) if ex else []
    pz = sc["predicted"]["zone_min_clearance_m"]
    tied = sorted(z for z, v in pz.items() if v <= sc["predicted"]["min_clearance_m"] + 0.5)
    row.update(predicted=sc["predicted"]["min_clearance_m"], flown=sc["flown"]["min_clearance_m"],
               zone=sc["flown"]["min_clearance_zone"], kept=sc["flown"]["kept_margin"],
               pred_zone=sc["predicted"]["min_clearance_zone"], tied=tied, items=len(flight["items_sent"]),
               ap_items=ardupilot_items(path) if autopilot == "px4" else len(flight["items_sent"]),
               inside_s=sc["flown"]["time_inside_margin_s"], rms=sc["rms_from_predicted_m"],
               planned_m=metrics["length_m"], exported_m=metrics.get("exported_length_m", math.nan),
               zones=len(json.loads((out / "trajectory.json").read_text())["mission"]["no_fly_zones"]))
    return row


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b) + 1)) if b else [int(x) for x in text.split(",")]


def flight_arguments(ap: argparse.ArgumentParser, seeds: str) -> None:
    """The options every SITL flight bench takes: seeds, instances, speed-up, a folder to keep."""
    ap.add_argument("--seeds", default=seeds, help=f"a range a-b or a comma list (default {seeds})")
    ap.add_argument("--instances", type=int, nargs="+", default=[5, 6])
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--keep", type=Path, help="keep the scenes and outputs in this folder")


def work_folder(keep: Path | None, prefix: str) -> Path:
    """``keep`` (created) or a new temporary folder."""
    work = keep or Path(tempfile.mkdtemp(prefix=prefix))
    work.mkdir(parents=True, exist_ok=True)
    return work


def on_instances(fly: Callable[[T, Queue[int]], dict[str, Any]], cases: list[T], instances: list[int]
                 ) -> list[dict[str, Any]]:
    """``fly(case, instances)`` for every case, as many at a time as there are SITL instances."""
    q: Queue[int] = Queue()
    for i in instances:
        q.put(i)
    with ThreadPoolExecutor(len(instances)) as pool:
        return list(pool.map(lambda c: fly(c, q), cases))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    flight_arguments(ap, "1-10")
    ap.add_argument("--autopilot", choices=sorted(SIZES), default="ardupilot")
    args = ap.parse_args()
    work = work_folder(args.keep, "bench_asflown-")
    t0 = time.monotonic()
    rows = on_instances(lambda s, q: fly_one(s, work, q, args.speedup, args.autopilot), _seeds(args.seeds),
                        args.instances)
    margin = SIZES[args.autopilot][2]
    noisy = any(r.get("expected") is not None for r in rows)
    print(f"| scene | zones | predicted min clr m | flown min clr m | flown - predicted m | margin {margin:g} m | "
          "time inside s | RMS flown vs predicted m | exported / planned length | closest zone: flown "
          "(predicted; tied) | items (ArduPilot) |" + (" expected with track noise m (5 %) | flown - expected m |"
                                                      if noisy else ""))
    print("|---|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if noisy else ""))
    ok = [r for r in rows if "error" not in r]
    for r in rows:
        if "error" in r:
            print(f"| bench{r['seed']} | | | | | not flown: {r['error']} | | | | | |")
            continue
        hit = "=" if r["zone"] == r["pred_zone"] else ("in tie" if r["zone"] in r["tied"] else "OTHER")
        print(f"| bench{r['seed']} | {r['zones']} | {r['predicted']:.2f} | {r['flown']:.2f} | "
              f"{r['flown'] - r['predicted']:+.2f} | {'kept' if r['kept'] else 'ENTERED'} | {r['inside_s']:.1f} | "
              f"{r['rms']:.2f} | {r['exported_m'] / r['planned_m']:.4f} | {r['zone']} {hit} ({r['pred_zone']}; "
              f"{', '.join(r['tied'])}) | {r['items']} ({r['ap_items']}) |"
              + (f" {r['expected']:.2f} ({r['p05']:.2f}) | {r['flown'] - r['expected']:+.2f} |" if noisy else ""))
    if ok:
        err = [r["flown"] - r["predicted"] for r in ok]
        print(f"\nflown {len(ok)} of {len(rows)}; kept the margin {sum(r['kept'] for r in ok)}, entered "
              f"{sum(not r['kept'] for r in ok)}")
        print(f"flown - predicted min clearance: min {min(err):+.2f}, median {statistics.median(err):+.2f}, "
              f"max {max(err):+.2f}, mean {statistics.mean(err):+.2f}, sd {statistics.pstdev(err):.2f} m; "
              f"|error| <= 3 m: {sum(abs(e) <= 3.0 for e in err)}/{len(err)}, <= 1 m: "
              f"{sum(abs(e) <= 1.0 for e in err)}/{len(err)}")
        if noisy:
            ee = [r["flown"] - r["expected"] for r in ok]
            print(f"flown - expected (track noise) min clearance: min {min(ee):+.2f}, median "
                  f"{statistics.median(ee):+.2f}, max {max(ee):+.2f}, mean {statistics.mean(ee):+.2f}, sd "
                  f"{statistics.pstdev(ee):.2f} m; |error| <= 1 m: {sum(abs(e) <= 1.0 for e in ee)}/{len(ee)}")
        cands = (f", among the zones the track noise makes the closest in >= 5 % of draws "
                 f"{sum(r['zone'] in r['candidates'] for r in ok)}/{len(ok)} (median "
                 f"{statistics.median(len(r['candidates']) for r in ok):g} zones)" if noisy else "")
        print(f"closest zone predicted: {sum(r['zone'] == r['pred_zone'] for r in ok)}/{len(ok)}, among the tied "
              f"{sum(r['zone'] in r['tied'] or r['zone'] == r['pred_zone'] for r in ok)}/{len(ok)}{cands}; "
              f"items / ArduPilot "
              f"items: max {max(r['items'] / r['ap_items'] for r in ok):.2f}, median "
              f"{statistics.median(r['items'] / r['ap_items'] for r in ok):.2f}")
        print(f"flown min clearance: {min(r['flown'] for r in ok):.2f} .. {max(r['flown'] for r in ok):.2f} m; "
              f"exported / planned length: median {statistics.median(r['exported_m'] / r['planned_m'] for r in ok):.4f}"
              f", max {max(r['exported_m'] / r['planned_m'] for r in ok):.4f}")
    print(f"wall time {time.monotonic() - t0:.0f} s ({len(args.instances)} SITL at a time, speed-up {args.speedup:g}); "
          f"outputs in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
