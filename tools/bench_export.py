"""Benchmark the as-flown construction on seeded random missions, three profiles each.

usage: python3 tools/bench_export.py [--uav N] [--paper N] [--px4-uav N] [--seed0 S]

Sets: small UAV (R_min 150 m, 22 m/s, margin 50 m, 8-20 circular zones alternating along the route, so
S-turns are common) and paper scale (``tests/scenarios.random_problem`` geometry around the paper's start,
10-30 zones, true headings, R_min 90 km, 1870 m/s, margin 5 km). Each scene is planned once; every profile
is then exported as ``gcsplan plan`` does it (:func:`gcsplan.asflown.replan.export_with_replans` around
:func:`gcsplan.asflown.build.build_mission`). Printed per set and profile: missions exported, re-planned,
infeasible as flown (a planning outcome), refused (any other export error; target 0), the predicted minimum
clearance minus the margin (min / median), the exported and the simulated as-flown length over the planned
one (median / max), and the export time per mission with its ratio to the plan time of the same scene,
both measured in this process.

``--px4-uav N``: the small-UAV scenes sized for PX4 SITL's SIH airplane (R_min 100 m, 14 m/s, margin 30 m,
11-20 zones), exported for px4 and ardupilot; the table adds the mission items (median / max) and the PX4 rows
the largest ratio of PX4 to ArduPilot items for the same plan and the allowance warnings.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcsplan.app.pipeline import plan  # noqa: E402
from gcsplan.asflown.build import build_mission  # noqa: E402
from gcsplan.asflown.replan import AsFlownInfeasibleError, export_with_replans  # noqa: E402
from gcsplan.errors import GcsplanError  # noqa: E402
from gcsplan.geo import LocalFrame  # noqa: E402
from gcsplan.mission import Mission, parse_mission  # noqa: E402
from gcsplan.planner.search import warm_up  # noqa: E402
from tests.scenarios import random_problem  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_asflown import scene_yaml  # noqa: E402

PROFILES = ("ardupilot", "px4", "generic")


def uav_mission(seed: int, autopilot: str = "ardupilot") -> Mission:
    """The random small-UAV scene of ``tools/bench_asflown.py`` for ``seed`` (the scenes flown in SITL)."""
    return parse_mission(yaml.safe_load(scene_yaml(seed, autopilot)), f"bench{seed}.yaml")


def paper_mission(seed: int) -> Mission:
    """A paper-scale scene around the paper's start with true headings."""
    n = 10 + (seed * 7) % 21
    p = random_problem(1000 + seed, n)
    fr = LocalFrame(36.82, 93.70, 6_371_000.0)

    def geo(x: float, y: float) -> dict[str, float]:
        la, lo = fr.to_geodetic(x, y)
        return {"lat_deg": float(la), "lon_deg": float(lo)}

    return parse_mission({
        "name": f"paper{seed}",
        "start": {**geo(0.0, 0.0), "heading_deg": (90 - math.degrees(p.start.yaw_rad)) % 360},
        "goal": {**geo(p.goal.x_m, p.goal.y_m), "heading_deg": (90 - math.degrees(p.goal.yaw_rad)) % 360},
        "altitude_m": 10000, "aircraft": {"min_turn_radius_m": 90000, "cruise_speed_m_s": 1870},
        "safety_margin_m": 5000, "earth_radius_m": 6371000,
        "no_fly_zones": [{**geo(z.x_m, z.y_m), "name": z.name, "radius_m": z.radius_m} for z in p.zones],
    }, f"paper{seed}")


def run_set(kind: str, count: int, seed0: int) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    seed = seed0
    profiles = ("px4", "ardupilot") if kind == "px4-uav" else PROFILES
    while sum(1 for r in rows if r["profile"] == profiles[0]) < count and seed < seed0 + 3 * count:
        mission = (uav_mission(seed) if kind == "uav" else uav_mission(seed, "px4") if kind == "px4-uav"
                   else paper_mission(seed))
        seed += 1
        t0 = time.perf_counter()
        res = plan(mission)
        t_plan = time.perf_counter() - t0
        if not res.solved:
            continue
        for prof in profiles:
            row: dict[str, Any] = {"scene": mission.name, "profile": prof, "plan_s": t_plan,
                                   "planned_m": res.metrics.path.length_m, "margin_m": mission.safety_margin_m}
            t1 = time.perf_counter()
            try:
                built, how = export_with_replans(res, lambda r, p=prof: build_mission(r, p), plan)
                row.update(outcome="exported", replans=how.replans,
                           clr_m=built.report.flight.min_clearance_m, exported_m=built.exported_length_m,
                           asflown_m=built.asflown_length_m, items=built.item_count,
                           allowance=sum("no vertex placement" in w for w in built.warnings))
            except AsFlownInfeasibleError as exc:
                row.update(outcome="infeasible", reason=str(exc))
            except GcsplanError as exc:
                row.update(outcome="refused", reason=str(exc))
            row["export_s"] = time.perf_counter() - t1
            rows.append(row)
            if row["outcome"] != "exported":
                print(f"  {mission.name} {prof}: {row['outcome']}: {row['reason'][:200]}", file=sys.stderr)
    return rows


def table(kind: str, rows: list[dict[str, Any]]) -> str:
    unit, scale = ("km", 1000.0) if kind == "paper" else ("m", 1.0)
    out = [f"| set | profile | scenes | exported | re-planned | infeasible as flown | refused | "
           f"sim clr − margin min / median ({unit}) | exported / planned median / max | as flown / planned median | "
           f"export s median / max | export / plan time median | items median / max | allowance warnings |",
           "|---" * 14 + "|"]
    for prof in PROFILES:
        rs = [r for r in rows if r["profile"] == prof]
        ok = [r for r in rs if r["outcome"] == "exported"]
        if not ok:
            continue
        clr = [(r["clr_m"] - r["margin_m"]) / scale for r in ok]
        ex = [r["exported_m"] / r["planned_m"] for r in ok]
        af = [r["asflown_m"] / r["planned_m"] for r in ok]
        ts = [r["export_s"] for r in rs]
        ratio = [r["export_s"] / r["plan_s"] for r in rs]
        out.append(
            f"| {kind} | {prof} | {len(rs)} | {len(ok)} | {sum(1 for r in ok if r['replans'])} | "
            f"{sum(1 for r in rs if r['outcome'] == 'infeasible')} | {sum(1 for r in rs if r['outcome'] == 'refused')}"
            f" | {min(clr):.3f} / {statistics.median(clr):.3f} | {statistics.median(ex):.4f} / {max(ex):.4f} | "
            f"{statistics.median(af):.4f} | {statistics.median(ts):.2f} / {max(ts):.2f} | "
            f"{statistics.median(ratio):.2f} | {statistics.median(r['items'] for r in ok):g} / "
            f"{max(r['items'] for r in ok)} | {sum(r['allowance'] for r in ok)} |")
    px4 = {r["scene"]: r for r in rows if r["profile"] == "px4" and r["outcome"] == "exported"}
    ap = {r["scene"]: r for r in rows if r["profile"] == "ardupilot" and r["outcome"] == "exported"}
    both = sorted(set(px4) & set(ap))
    if both:
        ratios = [px4[s]["items"] / ap[s]["items"] for s in both]
        out.append(f"\nPX4 / ArduPilot items for the same plan ({kind}, {len(both)} scenes): median "
                   f"{statistics.median(ratios):.2f}, max {max(ratios):.2f}")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uav", type=int, default=30)
    ap.add_argument("--paper", type=int, default=30)
    ap.add_argument("--px4-uav", type=int, default=0)
    ap.add_argument("--seed0", type=int, default=1)
    args = ap.parse_args()
    warm_up()
    t0 = time.perf_counter()
    tables = []
    for kind, n in (("uav", args.uav), ("paper", args.paper), ("px4-uav", args.px4_uav)):
        if n:
            tables.append(table(kind, run_set(kind, n, args.seed0)))
    print("\n\n".join(tables))
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
