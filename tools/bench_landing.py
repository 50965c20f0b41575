"""Landings flown to touchdown in ArduPlane SITL: seeded small-UAV scenes that end on a runway (issue 19).

The scenes are ``tools/bench_asflown.py``'s (R_min 150 m, 22 m/s, margin 50 m, 8-20 circular zones across a
5-8 km route, 120 m altitude, home 400 m AMSL) with the goal made a runway: ``landing:`` at the goal point,
along the goal heading, the approach and glide slope at their defaults (docs/landing.md), take-off first; the
zones on the runway's line are left out (:data:`RUNWAY_CLEAR_M`). A scene whose approach or go-around the
loader still refuses (a one-line error, as for a user) is counted and the next seed taken, until ``--count``
scenes fly. Each is flown with ``gcsplan fly`` (a
subprocess per scene, SITL instances 5 and 6 by default, two at a time) and scored: touchdown distance from the
NAV_LAND point, along (negative: short) and across the runway, heading error, the approach's minimum clearance,
and the mission's flown minimum clearance against the margin.

Each scene is planned with ``export.rally: auto`` and flown with ``--failsafe-at`` (default
:data:`FAILSAFE_AT`: RTL commanded at 5 points of the mission, and the ground-station link lost at the first):
``RTL_AUTOLAND 1``, so every return flies to its rally point (or home), loiters and goes on through the landing
sequence to the touchdown (:mod:`gcsplan.asflown.autoland`). Per scene: the returns that kept the margin, the
worst flown clearance of a return, the largest distance of a flown return from the model, and where the aircraft
came to rest after the returns' landings (from the landing point; ArduPlane touches down about 40 m short and rolls
out).

Run: ``python3 tools/bench_landing.py [--count 10] [--first-seed 1] [--instances 5 6] [--speedup 20]
[--failsafe-at 0.15,0.35,0.5,0.65,0.85 | --failsafe-at none]`` (about 3 min a scene on two cores with returns).
"""

from __future__ import annotations

import argparse
import json
import math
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

from bench_asflown import flight_arguments, on_instances, scene_yaml, work_folder  # noqa: E402

#: zones nearer than this to the runway's line (from 2 km before the touchdown to 1 km past it) are left out of a
#: scene: margin + 2 R + 80 m, so the approach, the go-around and the turns at the final-approach fix fit
RUNWAY_CLEAR_M = 50.0 + 2 * 150.0 + 80.0
#: the fractions of the mission at which each scene's failsafe returns are flown
FAILSAFE_AT = "0.15,0.35,0.5,0.65,0.85"


def landing_yaml(seed: int) -> str:
    """:func:`bench_asflown.scene_yaml` with its goal made a runway (touchdown at the goal, the goal heading) and
    the zones on the runway's line left out (:data:`RUNWAY_CLEAR_M`), as a user would not put a runway there."""
    import yaml
    from bench_asflown import LAT0, LON0

    from gcsplan.geo import LocalFrame

    doc = yaml.safe_load(scene_yaml(seed))
    goal = doc.pop("goal")
    doc["landing"] = goal
    doc["export"] = {"home_altitude_amsl_m": 400, "takeoff": True, "rally": "auto"}
    fr = LocalFrame(LAT0, LON0)
    gx, gy = (float(v) for v in fr.to_local(lat_deg=goal["lat_deg"], lon_deg=goal["lon_deg"]))
    ux, uy = math.sin(math.radians(goal["heading_deg"])), math.cos(math.radians(goal["heading_deg"]))
    kept = []
    for z in doc["no_fly_zones"]:
        zx, zy = (float(v) for v in fr.to_local(lat_deg=z["lat_deg"], lon_deg=z["lon_deg"]))
        t = min(1000.0, max(-2000.0, (zx - gx) * ux + (zy - gy) * uy))
        if math.hypot(zx - gx - t * ux, zy - gy - t * uy) > z["radius_m"] + RUNWAY_CLEAR_M:
            kept.append(z)
    doc["no_fly_zones"] = kept
    doc["description"] = f"random small-UAV scene ending on a runway, seed {seed}"
    return yaml.safe_dump(doc, sort_keys=False)


def landing_scenes(count: int, first_seed: int, work: Path) -> tuple[list[int], list[tuple[int, str]]]:
    """The first ``count`` seeds from ``first_seed`` on whose landing loads, and the refused ones with why."""
    from gcsplan.errors import MissionFileError
    from gcsplan.mission import load_mission

    ok: list[int] = []
    refused: list[tuple[int, str]] = []
    seed = first_seed
    while len(ok) < count and seed < first_seed + 20 * count:
        path = work / f"land{seed}.yaml"
        path.write_text(landing_yaml(seed), encoding="utf-8")
        try:
            load_mission(path)
        except MissionFileError as exc:
            refused.append((seed, str(exc).split(": ", 1)[-1][:110]))
        else:
            ok.append(seed)
        seed += 1
    return ok, refused


def fly_one(seed: int, work: Path, instances: Queue[int], speedup: float, failsafe_at: str) -> dict[str, Any]:
    path = work / f"land{seed}.yaml"
    out = work / f"land{seed}"
    inst = instances.get()
    t0 = time.monotonic()
    extra = ["--failsafe-at", failsafe_at] if failsafe_at != "none" else []
    try:
        p = subprocess.run([sys.executable, "-m", "gcsplan", "-q", "fly", str(path), "--instance", str(inst),
                            "--speedup", f"{speedup:g}", "-o", str(out), *extra], cwd=REPO, capture_output=True,
                           text=True, timeout=2400)
    finally:
        instances.put(inst)
    row: dict[str, Any] = {"seed": seed, "wall_s": time.monotonic() - t0}
    if p.returncode != 0 or not (out / "sitl_flight.json").exists():
        row["error"] = (p.stderr.strip().splitlines() or ["?"])[-1][:160]
        return row
    flight = json.loads((out / "sitl_flight.json").read_text(encoding="utf-8"))
    traj = json.loads((out / "trajectory.json").read_text(encoding="utf-8"))
    land = flight.get("landing") or {}
    sc = flight["score"]
    row.update(zones=len(traj["mission"]["no_fly_zones"]), length_m=traj["metrics"]["length_m"],
               touched=bool(land.get("touched_down")), distance_m=land.get("distance_m", math.nan),
               along_m=land.get("along_m", math.nan), across_m=land.get("across_m", math.nan),
               heading_deg=land.get("heading_error_deg", math.nan),
               approach_m=land.get("approach_min_clearance_m", math.nan), flown_m=sc["flown"]["min_clearance_m"],
               kept=sc["flown"]["kept_margin"], margin_m=land.get("margin_m", math.nan),
               returns=flight.get("failsafe_returns") or [])
    row["rally"] = max((int(x["rally_stored"]) for x in row["returns"]), default=0)  # read back from the vehicle
    return row


def _returns_cells(r: dict[str, Any]) -> str:
    rets = r["returns"]
    if not rets:
        return "| | | | |"
    kept = sum(bool(x["kept_margin"]) for x in rets)
    worst = min(x["flown_min_clearance_m"] for x in rets if x["flown_min_clearance_m"] is not None)
    dev = max((x["model_max_deviation_m"] or math.nan) for x in rets)
    tds = [x["rest_distance_m"] for x in rets if x.get("rest_distance_m") is not None]
    td = f"{statistics.median(tds):.1f} ({min(tds):.1f}-{max(tds):.1f})" if tds else "-"
    return f"| {kept}/{len(rets)} | {worst:.1f} | {dev:.1f} | {td} |"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    flight_arguments(ap, "1-10")
    ap.add_argument("--count", type=int, default=10, help="scenes to fly (default 10)")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--failsafe-at", default=FAILSAFE_AT, help=f"fractions of the mission (default {FAILSAFE_AT}) "
                                                                "or 'none'")
    ap.set_defaults(speedup=20.0)
    args = ap.parse_args()
    work = work_folder(args.keep, "bench_landing-")
    t0 = time.monotonic()
    seeds, refused = landing_scenes(args.count, args.first_seed, work)
    rows = on_instances(lambda s, q: fly_one(s, work, q, args.speedup, args.failsafe_at), seeds, args.instances)
    print("| scene | zones | length m | touchdown m | along m | across m | heading deg | approach min clr m | "
          "mission flown min clr m | margin | returns kept | worst return clr m | return vs model max m | "
          "rest after return m |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| land{r['seed']} | | | not flown: {r['error']} | | | | | | |")
            continue
        td = (f"{r['distance_m']:.1f}" if r["touched"] else "no touchdown")
        print(f"| land{r['seed']} | {r['zones']} | {r['length_m']:.0f} | {td} | {r['along_m']:+.1f} | "
              f"{r['across_m']:+.1f} | {r['heading_deg']:+.1f} | {r['approach_m']:.1f} | {r['flown_m']:.1f} | "
              f"{'kept' if r['kept'] else 'ENTERED'} {_returns_cells(r)}")
    flown = [r for r in rows if "error" not in r and r["touched"]]
    why = "; ".join(f"{s}: {w}" for s, w in refused)
    print(f"\nlanded {len(flown)} of {len(rows)}; {len(refused)} seed(s) refused at load"
          + (f" ({why})" if why else ""))
    if flown:
        def stats(key: str) -> str:
            v = [r[key] for r in flown]
            return f"median {statistics.median(v):+.1f}, range {min(v):+.1f} to {max(v):+.1f}"

        print(f"touchdown distance {stats('distance_m')} m; along {stats('along_m')} m; across {stats('across_m')} "
              f"m; heading {stats('heading_deg')} deg; approach min clearance {stats('approach_m')} m; the mission "
              f"kept the margin in {sum(r['kept'] for r in flown)} of {len(flown)}")
        rets = [x for r in flown for x in r["returns"]]
        if rets:
            tds = [x["rest_distance_m"] for x in rets if x.get("rest_distance_m") is not None]
            print(f"failsafe returns: {sum(bool(x['kept_margin']) for x in rets)} of {len(rets)} kept the margin "
                  f"(worst flown {min(x['flown_min_clearance_m'] for x in rets):.1f} m); rally points "
                  f"{sum(r['rally'] for r in flown)} in {sum(r['rally'] > 0 for r in flown)} scenes; landed after "
                  f"{len(tds)} returns, came to rest median {statistics.median(tds) if tds else math.nan:.1f} m")
    print(f"wall time {time.monotonic() - t0:.0f} s")
    return 0 if flown and len(flown) == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
