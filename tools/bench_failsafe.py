"""Failsafe returns in ArduPlane SITL: seeded small-UAV scenes, RTL at 5 points each, stock vs gcsplan's rally points.

The scenes are ``tools/bench_asflown.py``'s (R_min 150 m, 22 m/s, margin 50 m, 8-20 zones across a 5-8 km
route, planned from the climb-out end as ``gcsplan fly`` does). For each scene and each fraction of the
mission's length (default 0.15, 0.35, 0.5, 0.65, 0.85) two flights, each its own SITL: RTL commanded with
the export's rally points uploaded (and read back), and the same without them (stock: to home). Printed
per return: where it went, the flown minimum clearance and whether it kept the margin, and for the flown
return the largest distance from the model's return started from the SITL state; then the totals.

Run: ``python3 tools/bench_failsafe.py [--seeds 1-10] [--instances 17 18] [--speedup 20]`` (~1.5 min a scene).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from queue import Queue
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_asflown import scene_yaml  # noqa: E402


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def main() -> int:
    from gcsplan.app.failsafe import score_return
    from gcsplan.app.fly import _scene_from_yaml
    from gcsplan.asflown.returns import ReturnParams
    from gcsplan.flight.model import default_tracking_model
    from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF
    from gcsplan.sitl.failsafe import fly_failsafe
    from gcsplan.sitl.process import find_binary

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--fractions", default="0.15,0.35,0.5,0.65,0.85")
    ap.add_argument("--instances", type=int, nargs="+", default=[17, 18])
    ap.add_argument("--speedup", type=float, default=20.0)
    args = ap.parse_args()
    fractions = [float(f) for f in args.fractions.split(",")]
    binary = find_binary()
    free: Queue[int] = Queue()
    for n in args.instances:
        free.put(n)
    rows: list[dict[str, Any]] = []
    t_all = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in _seeds(args.seeds):
            path = Path(tmp) / f"bench{seed}.yaml"
            path.write_text(scene_yaml(seed).replace("export: {home_altitude_amsl_m: 400}",
                                                     "export: {home_altitude_amsl_m: 400, rally: auto}"))
            t0 = time.monotonic()
            scene, _ = _scene_from_yaml(path, Path(tmp) / f"out{seed}", lambda _t: None, None)
            plan_s = time.monotonic() - t0
            pkg = scene.package
            frame = scene.frame
            hx, hy = frame.to_local(lat_deg=pkg.home_lat_deg, lon_deg=pkg.home_lon_deg)
            rally = [tuple(float(v) for v in frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg))
                     for it in pkg.rally]
            model = default_tracking_model("ardupilot", min_turn_radius_m=scene.min_turn_radius_m,
                                           cruise_speed_m_s=pkg.cruise_speed_m_s or 22.0)
            params = ReturnParams(loiter_radius_m=model.wp_loiter_radius_m)
            pred = scene.predicted_xy_m[:scene.predicted_goal_index]
            length = float(sum(((pred[1:] - pred[:-1]) ** 2).sum(axis=1) ** 0.5))
            start_seq = next(it.seq for it in pkg.items if it.command == MAV_CMD_NAV_TAKEOFF) + 1
            jobs = [(f, variant) for f in fractions for variant in ("rally", "stock")]

            def one(job: tuple[float, str], seed: int = seed, scene: Any = scene, rally: list[Any] = rally,
                    hx: float = hx, hy: float = hy, length: float = length, start_seq: int = start_seq,
                    model: Any = model, params: Any = params) -> dict[str, Any]:
                f, variant = job
                p = scene.package if variant == "rally" else dataclasses.replace(scene.package, rally=())
                pts = rally if variant == "rally" else []
                inst = free.get()
                try:
                    fl = fly_failsafe(p, binary=binary, instance=inst, trigger_along_m=f * length, kind="rtl",
                                      speedup=args.speedup, home_heading_deg=scene.heading_deg,
                                      return_time_s=(1.25 * 8000.0) / model.speed_m_s if not pts else 160.0,
                                      mission_start_seq=start_seq)
                    r = score_return(fl, f, frame=scene.frame, home_xy_m=(float(hx), float(hy)), rally_xy_m=pts,
                                     model=model, params=params, zones=scene.zones, polygons=scene.polygons,
                                     margin_m=scene.margin_m)
                    return {"seed": seed, "f": f, "variant": variant, "r": r, "error": ""}
                except Exception as exc:  # a bench row, not a crash
                    return {"seed": seed, "f": f, "variant": variant, "r": None, "error": str(exc)[:160]}
                finally:
                    free.put(inst)

            with ThreadPoolExecutor(max_workers=len(args.instances)) as pool:
                got = list(pool.map(one, jobs))
            rows += got
            print(f"bench{seed}: {len(scene.zones)} zones, {length:.0f} m, {len(rally)} rally points, planned in "
                  f"{plan_s:.0f} s, flights {time.monotonic() - t0 - plan_s:.0f} s", flush=True)
            for g in got:
                r = g["r"]
                if r is None:
                    print(f"  {g['f']:.2f} {g['variant']:5s} ERROR {g['error']}", flush=True)
                else:
                    print(f"  {g['f']:.2f} {g['variant']:5s} to {r.target:8s} flown {r.flown_min_clearance_m:8.1f} m "
                          f"({r.flown_zone}) {'kept' if r.kept_margin else 'MISSED'}; model "
                          f"{r.model_min_clearance_m:8.1f} m, dev max {r.model_max_deviation_m:5.1f} m", flush=True)
    print()
    print("| scene | fraction | stock: flown min clr m | stock | rally: target | rally: flown min clr m | rally | "
          "flown vs model max m |")
    print("|---|---|---|---|---|---|---|---|")
    by = {(g["seed"], g["f"], g["variant"]): g for g in rows}
    for seed, f in sorted({(g["seed"], g["f"]) for g in rows}):
        s, r = by[(seed, f, "stock")]["r"], by[(seed, f, "rally")]["r"]
        print(f"| bench{seed} | {f:g} | {'-' if s is None else f'{s.flown_min_clearance_m:.1f} ({s.flown_zone})'} | "
              f"{'-' if s is None else ('kept' if s.kept_margin else 'missed')} | {'-' if r is None else r.target} | "
              f"{'-' if r is None else f'{r.flown_min_clearance_m:.1f} ({r.flown_zone})'} | "
              f"{'-' if r is None else ('kept' if r.kept_margin else 'missed')} | "
              f"{'-' if r is None else f'{r.model_max_deviation_m:.1f}'} |")
    ok = [g["r"] for g in rows if g["r"] is not None]
    for variant in ("stock", "rally"):
        vs = [g["r"] for g in rows if g["r"] is not None and g["variant"] == variant]
        kept = sum(r.kept_margin for r in vs)
        worst = min((r.flown_min_clearance_m for r in vs), default=float("nan"))
        print(f"{variant}: {kept} of {len(vs)} returns kept the margin (worst {worst:.1f} m)")
    devs = [r.model_max_deviation_m for r in ok]
    errs = [r.flown_min_clearance_m - r.model_min_clearance_m for r in ok]
    if devs:
        print(f"flown vs model (from the SITL state): max deviation median {statistics.median(devs):.1f} m, max "
              f"{max(devs):.1f} m; min clearance flown - model {min(errs):+.1f} .. {max(errs):+.1f} m")
    print(f"errors: {sum(1 for g in rows if g['r'] is None)}; wall {time.monotonic() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
