#!/usr/bin/env python3
"""End-to-end benchmark of ``gcsplan plan``: every stage and the whole command against the import floor.

Usage::

    python tools/bench_cli.py                 # 4 example missions, 8 random small-UAV scenes, batch of 100
    python tools/bench_cli.py --quick         # fewer repeats, 4 random scenes, batch of 20
    python tools/bench_cli.py --batch 0       # no batch throughput

The **floor** is the wall time of ``python -c "import gcsplan.cli, gcsplan.app.pipeline"`` in a fresh
interpreter (median of ``--repeat`` runs), measured in the same run; every other time is printed as a ratio
to it. It is what a planning command cannot avoid loading (numpy, numba and the planner, pyproj, yaml): the
set ``import gcsplan.cli`` loaded until the command line began to import the pipeline only when it plans
(``gcsplan validate`` now loads no numba), so ratios compare with earlier runs.

- **stages** (in one process, after a warm-up run, so the numba cache is loaded): load (``load_mission``),
  search and verify (the plan's own ``planning_time_s`` and ``verify_time_s``), the rest of
  ``gcsplan.plan()`` (projection, metrics), resample, as-flown (simulation and repair), each writer
  (``trajectory.json``, ``.plan``, ``.waypoints``, GeoJSON), figures and the report, and one upload to the
  built-in simulated vehicle (vehicle start, upload, read-back). The stage times are collected by
  wrapping the functions ``gcsplan.app.pipeline.plan_and_export`` calls, so they add up to its wall time
  (``other`` is what no wrapper covered).
- **whole command**: wall time of ``gcsplan plan MISSION`` in a fresh interpreter (``python -m gcsplan``),
  with ``--no-figures`` and with figures, median of ``--repeat`` runs (warm numba cache). Targets:
  <= 1.8x the floor without figures, <= 4x with figures.
- **batch**: ``gcsplan plan DIR -j 1`` and ``-j N`` (N = the cores) on ``--batch`` random small-UAV
  missions without figures; missions per second and the speed-up against N.

The random small-UAV scenes (``--seed``): 150 m turn radius, 22 m/s, 50 m margin, start and goal 3-6 km
apart near 47.47 N 8.42 E, 2-6 circular zones of 80-300 m radius near the straight line, headings
within 40 degrees of the start-goal bearing; scenes with the start or goal inside an inflated zone
are drawn again.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: (stage, module, function) wrapped to time the stages of plan_and_export; missing ones are skipped
WRAPPED: tuple[tuple[str, str, str], ...] = (
    ("plan", "gcsplan.app.pipeline", "plan"),
    ("resample", "gcsplan.asflown.build", "resample"),
    ("as-flown", "gcsplan.asflown.build", "fly_and_repair"),
    ("as-flown", "gcsplan.asflown.build", "construct"),
    ("write trajectory.json", "gcsplan.export.trajectory_json", "trajectory_document"),
    ("write trajectory.json", "gcsplan.export.trajectory_json", "dumps_trajectory_document"),
    ("write mission.plan", "gcsplan.export.files", "dumps_plan"),
    ("write mission.waypoints", "gcsplan.export.files", "dumps_wpl"),
    ("write trajectory.geojson", "gcsplan.export.files", "geojson_document"),
    ("write trajectory.geojson", "gcsplan.export.files", "dumps_geojson"),
    ("write (atomic file writes)", "gcsplan.export.files", "write_atomic"),
    ("write (atomic file writes)", "gcsplan.export.atomic", "write_atomic"),
    ("figures", "gcsplan.report.figures", "draw_figures"),
    ("figures", "gcsplan.report.forked", "BackgroundFigures.draw"),  # the wait for the drawer process
    ("report.md", "gcsplan.report.markdown", "write_report"),
)
ORDER = ("load", "search", "verify", "plan (rest)", "resample", "as-flown", "build (rest)",
         "write trajectory.json", "write mission.plan", "write mission.waypoints", "write trajectory.geojson",
         "write (atomic file writes)", "figures", "report.md", "other", "upload (built-in vehicle)")


#: the floor: what a planning command loads before it plans (module docstring)
FLOOR_IMPORT = "import gcsplan.cli, gcsplan.app.pipeline"

def small_uav_scene(rng: np.random.Generator, index: int) -> dict[str, Any]:
    """One random small-UAV mission (see the module docstring)."""
    lat0, lon0 = 47.47, 8.42
    m_per_deg_lat = 111_195.0
    m_per_deg_lon = m_per_deg_lat * math.cos(math.radians(lat0))
    margin, radius = 50.0, 150.0
    while True:
        dist = rng.uniform(3000.0, 6000.0)
        bearing = rng.uniform(0.0, 360.0)
        gx, gy = dist * math.sin(math.radians(bearing)), dist * math.cos(math.radians(bearing))
        zones = []
        for k in range(int(rng.integers(2, 7))):
            t = rng.uniform(0.15, 0.85)
            off = rng.normal(0.0, 350.0)
            zr = rng.uniform(80.0, 300.0)
            zx = t * gx + off * math.cos(math.radians(bearing))
            zy = t * gy - off * math.sin(math.radians(bearing))
            zones.append((f"z{k}", zx, zy, zr))
        clear = all(math.hypot(px - zx, py - zy) > zr + margin + 2.5 * radius
                    for _, zx, zy, zr in zones for px, py in ((0.0, 0.0), (gx, gy)))
        if clear:
            break
    h0 = (bearing + rng.uniform(-40.0, 40.0)) % 360.0
    h1 = (bearing + rng.uniform(-40.0, 40.0)) % 360.0
    return {
        "name": f"uav-{index:03d}",
        "description": "random small-UAV scene (tools/bench_cli.py)",
        "start": {"lat_deg": lat0, "lon_deg": lon0, "heading_deg": round(h0, 3)},
        "goal": {"lat_deg": round(lat0 + gy / m_per_deg_lat, 7), "lon_deg": round(lon0 + gx / m_per_deg_lon, 7),
                 "heading_deg": round(h1, 3)},
        "altitude_m": 120.0,
        "aircraft": {"min_turn_radius_m": radius, "cruise_speed_m_s": 22.0},
        "safety_margin_m": margin,
        "no_fly_zones": [{"name": n, "lat_deg": round(lat0 + zy / m_per_deg_lat, 7),
                          "lon_deg": round(lon0 + zx / m_per_deg_lon, 7), "radius_m": round(zr, 1)}
                         for n, zx, zy, zr in zones],
    }


def write_scenes(folder: Path, count: int, seed: int) -> list[Path]:
    """``count`` random small-UAV mission files in ``folder``."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        p = folder / f"uav-{i:03d}.yaml"
        p.write_text(yaml.safe_dump(small_uav_scene(rng, i), sort_keys=False), encoding="utf-8")
        paths.append(p)
    return paths


#: the environment of every timed command: bytecode is written and read, as for an installed package (pip
#: compiles it at install); with PYTHONDONTWRITEBYTECODE set, every module would be compiled from source on
#: every start, which inflates the floor and the command alike
BENCH_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall(cmd: list[str], repeat: int) -> float:
    """Median wall time of a command in a fresh process (its output discarded)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
                       env=BENCH_ENV)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


class StageTimer:
    """Accumulates the wall time of wrapped functions per stage (outermost call only per stage)."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self._active: set[str] = set()

    def wrap(self, stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            if stage in self._active:
                return fn(*args, **kwargs)
            self._active.add(stage)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.totals[stage] = self.totals.get(stage, 0.0) + time.perf_counter() - t0
                self._active.discard(stage)

        return timed


@contextlib.contextmanager
def wrapped(timer: StageTimer) -> Iterator[list[str]]:
    """Install the stage wrappers; yields the names that could not be wrapped."""
    saved: list[tuple[Any, str, Any]] = []
    missing = []
    for stage, mod_name, attr in WRAPPED:
        try:
            mod = importlib.import_module(mod_name)
        except ImportError:
            missing.append(f"{mod_name}.{attr}")
            continue
        *owner_path, name = attr.split(".")  # "Class.method" wraps a method
        owner: Any = mod
        for part in owner_path:
            owner = getattr(owner, part, None)
        if owner is None or not hasattr(owner, name):
            missing.append(f"{mod_name}.{attr}")
            continue
        saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, timer.wrap(stage, getattr(owner, name)))
    try:
        yield missing
    finally:
        for mod, attr, fn in reversed(saved):
            setattr(mod, attr, fn)


def stage_times(mission_path: Path, outdir: Path, repeat: int, upload: bool) -> dict[str, float]:
    """Median time of each stage of ``gcsplan plan`` (with figures) for one mission, in one process."""
    import gcsplan.app.pipeline as pipeline
    from gcsplan.mission import load_mission

    pipeline.plan_and_export(load_mission(mission_path), outdir, figures=True, figures_in_background=True)  # warm-up
    runs: list[dict[str, float]] = []
    pkg = None
    for _ in range(repeat):
        timer = StageTimer()
        t0 = time.perf_counter()
        mission = load_mission(mission_path)
        t1 = time.perf_counter()
        with wrapped(timer):
            outcome = pipeline.plan_and_export(mission, outdir, figures=True, figures_in_background=True)
        t2 = time.perf_counter()
        tot = dict(timer.totals)
        m = outcome.result.metrics.as_dict()
        st: dict[str, float] = {"load": t1 - t0, "search": m["planning_time_s"], "verify": m.get("verify_time_s", 0.0)}
        st["plan (rest)"] = tot.pop("plan", 0.0) - st["search"] - st["verify"]
        covered = sum(tot.values()) + st["search"] + st["verify"] + st["plan (rest)"]
        st.update(tot)
        st["other"] = (t2 - t1) - covered
        runs.append(st)
        if outcome.export is not None:
            pkg = outcome.export.package
    out = {k: statistics.median(r.get(k, 0.0) for r in runs) for k in {k for r in runs for k in r}}
    if upload and pkg is not None:
        out["upload (built-in vehicle)"] = upload_time(pkg)
    return out


def upload_time(pkg: Any) -> float:
    """Wall time of one upload and read-back to the built-in simulated vehicle (vehicle start included)."""
    from gcsplan.testvehicle import start_sim_vehicle_in_thread
    from gcsplan.upload.session import upload_package_sync

    t0 = time.perf_counter()
    with start_sim_vehicle_in_thread(pkg.profile, home_lat_deg=pkg.home_lat_deg, home_lon_deg=pkg.home_lon_deg,
                                     home_alt_m=pkg.home_alt_m) as url:
        upload_package_sync(pkg, url)
    return time.perf_counter() - t0


def stage_table(columns: dict[str, dict[str, float]], floor_s: float) -> None:
    """Stages as rows, missions as columns: milliseconds and the ratio to the floor."""
    names = list(columns)
    keys = [k for k in ORDER if any(k in c for c in columns.values())]
    keys += sorted({k for c in columns.values() for k in c} - set(keys))
    width = max(len(k) for k in keys)
    print(f"{'stage (ms, x floor)'.ljust(width)}  " + "  ".join(n.rjust(19) for n in names))
    for k in keys:
        cells = []
        for n in names:
            v = columns[n].get(k)
            cells.append("-".rjust(19) if v is None else f"{v * 1e3:9.1f} {v / floor_s:7.3f}x".rjust(19))
        print(f"{k.ljust(width)}  " + "  ".join(cells))
    total = {n: sum(v for k, v in c.items() if not k.startswith("upload")) for n, c in columns.items()}
    print(f"{'total (no upload)'.ljust(width)}  "
          + "  ".join(f"{total[n] * 1e3:9.1f} {total[n] / floor_s:7.3f}x".rjust(19) for n in names))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (median)")
    ap.add_argument("--scenes", type=int, default=8, help="random small-UAV scenes for the stage and command table")
    ap.add_argument("--batch", type=int, default=100, help="random small-UAV missions for the batch throughput")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--quick", action="store_true", help="--repeat 1 --scenes 4 --batch 20")
    ap.add_argument("--no-upload", action="store_true", help="skip the upload stage")
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.scenes, args.batch = 1, 4, min(args.batch, 20)
    py = sys.executable
    env_note = f"{os.cpu_count()} cores, python {sys.version.split()[0]}"
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as tmp_s:
        tmp = Path(tmp_s)
        scenes = write_scenes(tmp / "scenes", args.scenes, args.seed)
        missions = {"paper-nfz": ROOT / "missions/paper-nfz.yaml", "uav-airfield": ROOT / "missions/uav-airfield.yaml",
                     "corridor-24": ROOT / "missions/corridor-24.yaml"}
        # fills the numba cache when cold and writes the bytecode of every module a plan with figures imports
        subprocess.run([py, "-m", "gcsplan", "-q", "plan", str(missions["paper-nfz"]), "-o", str(tmp / "warm")],
                       cwd=ROOT, check=False, env=BENCH_ENV)
        interp = wall([py, "-c", "pass"], args.repeat + 2)
        floor = wall([py, "-c", FLOOR_IMPORT], args.repeat + 2)
        print(f"== floor: python -c '{FLOOR_IMPORT}' {floor * 1e3:.0f} ms (interpreter alone {interp * 1e3:.0f} ms;"
              f" {env_note}) ==")

        # stages, in this process
        columns: dict[str, dict[str, float]] = {}
        for name, path in missions.items():
            columns[name] = stage_times(path, tmp / "stages" / name, args.repeat, upload=not args.no_upload)
        scene_cols = [stage_times(p, tmp / "stages" / p.stem, 1, upload=False) for p in scenes]
        columns[f"random x{len(scenes)} (median)"] = {
            k: statistics.median(c.get(k, 0.0) for c in scene_cols) for k in {k for c in scene_cols for k in c}}
        print("\n== stages of gcsplan plan (in process, warm; ms and ratio to the floor) ==")
        stage_table(columns, floor)

        # the whole command
        print("\n== whole command: gcsplan plan (fresh interpreter, warm numba cache), ratio to the floor ==")
        print(f"{'mission':<24} {'--no-figures':>20} {'with figures':>20}")
        cmd_ratios: dict[str, tuple[float, float]] = {}
        targets = list(missions.items()) + [(p.stem, p) for p in scenes]
        for name, path in targets:
            base = [py, "-m", "gcsplan", "-q", "plan", str(path), "-o", str(tmp / "cmd" / name)]
            t_nf = wall([*base, "--no-figures"], args.repeat)
            t_f = wall(base, args.repeat)
            cmd_ratios[name] = (t_nf / floor, t_f / floor)
            if not name.startswith("uav-") or name == "uav-airfield":
                print(f"{name:<24} {t_nf:9.2f} s {t_nf / floor:6.2f}x {t_f:9.2f} s {t_f / floor:6.2f}x")
        rnd = [v for k, v in cmd_ratios.items() if k.startswith("uav-") and k != "uav-airfield"]
        if rnd:
            med_nf = statistics.median(v[0] for v in rnd)
            med_f = statistics.median(v[1] for v in rnd)
            print(f"{f'random x{len(rnd)} (median)':<24} {'':>9}   {med_nf:6.2f}x {'':>9}   {med_f:6.2f}x")
        print("targets: <= 1.8x without figures, <= 4x with figures")

        if args.batch > 0:
            folder = tmp / "batch"
            write_scenes(folder, args.batch, args.seed + 1)
            n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
            rates = {}
            for j in sorted({1, n}):
                t = wall([py, "-m", "gcsplan", "-q", "plan", str(folder), "--no-figures", "-j", str(j), "-o",
                          str(tmp / f"batch-out-{j}")], 1)
                rates[j] = args.batch / t
                print(f"\n== batch: {args.batch} random small-UAV missions, -j {j}: {t:.2f} s, "
                      f"{rates[j]:.2f} missions/s ==" if j == 1 else
                      f"== batch: -j {j}: {t:.2f} s, {rates[j]:.2f} missions/s, {rates[j] / rates[1]:.2f}x the "
                      f"single-process rate (ideal {j}x) ==")
    return 0


if __name__ == "__main__":
    sys.exit(main())
