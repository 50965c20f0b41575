#!/usr/bin/env python3
"""Live re-planning benchmark: the in-process chain plan + verify + resample + as-flown construction, per stage.

What ``gcsplan serve`` runs on every edit is :func:`gcsplan.app.pipeline.plan_in_memory`: the search, the
independent verification, then for one autopilot profile the resampling into waypoints and the as-flown
construction (pre-compensation, encoding, simulated flight, judged; re-planning where the flight needs it),
the GeoJSON document and the ``trajectory.json`` document. No files, no figures.

Scenes: ``missions/uav-airfield.yaml`` and ``--seeds`` seeded random small-UAV scenes (the generator of
``tools/bench_asflown.py``: R_min 150 m, 22 m/s, margin 50 m, 8-20 circular zones across a 5-8 km route).
Each stage is timed ``--repeat`` times after one warm-up run (numba compilation excluded) and the median is
printed in milliseconds:

- ``search``: the kinematic A* (:func:`gcsplan.app.solve.run_search`), ``verify``: the independent verifier;
- ``plan``: :func:`gcsplan.app.pipeline.plan` (search, verify, metrics);
- ``resample``/``as-flown``: for the ``ardupilot`` profile, the resampler alone and
  :func:`gcsplan.asflown.build.build_mission` less it (the construction);
- ``chain <profile>``: :func:`gcsplan.app.pipeline.plan_in_memory` for each profile, everything above plus
  re-plans, the GeoJSON and the ``trajectory.json`` document.

``--baseline`` also times the chain with the un-optimised implementations (:data:`BASELINE`: the reference
versions the fast kernels replaced, kept callable) in the same process, and prints the ratio.

Run: ``python tools/bench_live.py [--seeds 1-8] [--repeat 7] [--baseline]`` (about 1 min; with --baseline 2).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_asflown import scene_yaml  # noqa: E402

from gcsplan.app.pipeline import plan, plan_in_memory  # noqa: E402
from gcsplan.app.solve import build_problem, run_search, verify  # noqa: E402
from gcsplan.asflown import build as _build  # noqa: E402
from gcsplan.errors import GcsplanError  # noqa: E402
from gcsplan.mission import Mission, load_mission  # noqa: E402
from gcsplan.planner.search import warm_up  # noqa: E402
from gcsplan.result import PlanResult  # noqa: E402
from gcsplan.settings import Autopilot  # noqa: E402
from gcsplan.trajectory import Trajectory  # noqa: E402
from gcsplan.waypoints.resample import resample  # noqa: E402

PROFILES = tuple(a.value for a in Autopilot)
#: (module, attribute, reference attribute): the fast implementation and the un-optimised one it replaced
BASELINE: tuple[tuple[str, str, str], ...] = (
    ("gcsplan.asflown.check", "distance_to_path", "distance_to_path_reference"),
)
#: the live target of issue 21 (ms, median)
TARGET_MS = 100.0


def median_ms(fn: Callable[[], Any], repeat: int) -> float:
    """Median wall time of ``fn`` in ms over ``repeat`` runs after one warm-up run."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


@contextlib.contextmanager
def baseline_implementations() -> Iterator[None]:
    """Within the block, every fast implementation of :data:`BASELINE` is its reference version."""
    saved = []
    for mod_name, attr, ref in BASELINE:
        mod = importlib.import_module(mod_name)
        saved.append((mod, attr, getattr(mod, attr)))
        setattr(mod, attr, getattr(mod, ref))
    try:
        yield
    finally:
        for mod, attr, fast in saved:
            setattr(mod, attr, fast)


def resample_only(result: PlanResult, profile: str) -> None:
    """The resampling step of :func:`gcsplan.asflown.build.build_mission` alone (same settings)."""
    assert result.trajectory is not None
    opts = _build.export_options_of(result.mission)
    prof = _build.get_profile(profile)
    m = result.mission
    r_min = m.aircraft.min_turn_radius_m
    model = _build.vehicle_model(result, prof, opts)
    tol = opts.tolerance_m(r_min, m.safety_margin_m)
    settings = _build._resample_settings(prof, opts, model, _build._fixed_acceptance(prof, opts), tol,
                                         opts.flat_tolerance_m(tol))
    resample(result.trajectory, result.frame, zones=_build.zones_of(result), margin_m=m.safety_margin_m,
             settings=settings, polygons=_build.polygons_of(result))


def build_or_fail(result: PlanResult, profile: str) -> None:
    with contextlib.suppress(GcsplanError):
        _build.build_mission(result, profile)


def bench_scene(name: str, mission: Mission, repeat: int, baseline: bool) -> dict[str, Any]:
    """Every stage's median ms for one mission (see the module docstring)."""
    _, problem = build_problem(mission)
    config = mission.planner
    search = run_search(problem, config, None)
    row: dict[str, Any] = {"scene": name, "zones": len(mission.zones)}
    row["search"] = median_ms(lambda: run_search(problem, config, None), repeat)
    if search.segments:
        traj = Trajectory(search.segments)
        row["verify"] = median_ms(lambda: verify(problem, config, traj), repeat)
    row["plan"] = median_ms(lambda: plan(mission), repeat)
    result = plan(mission)
    mem = plan_in_memory(mission, "ardupilot")
    row["status"] = mem.result.status.value
    row["replans"] = mem.export.replans.replans if mem.export is not None and mem.export.replans else 0
    if result.solved:
        row["resample"] = median_ms(lambda: resample_only(result, "ardupilot"), repeat)
        row["asflown"] = median_ms(lambda: build_or_fail(result, "ardupilot"), repeat) - row["resample"]
    for prof in PROFILES:
        row[f"chain {prof}"] = median_ms(lambda p=prof: plan_in_memory(mission, p), repeat)  # type: ignore[misc]
    if baseline:
        with baseline_implementations():
            row["baseline"] = median_ms(lambda: plan_in_memory(mission, "ardupilot"), repeat)
    return row


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b) + 1)) if b else [int(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-8", help="random small-UAV scenes: a range a-b or a comma list (default 1-8)")
    ap.add_argument("--repeat", type=int, default=7, help="timed runs per stage after one warm-up (default 7)")
    ap.add_argument("--baseline", action="store_true", help="also time the chain with the un-optimised implementations")
    args = ap.parse_args(argv)
    warm_up()
    t0 = time.perf_counter()
    missions: list[tuple[str, Mission]] = [("uav-airfield", load_mission(REPO / "missions" / "uav-airfield.yaml"))]
    with tempfile.TemporaryDirectory(prefix="bench_live-") as tmp:
        for seed in _seeds(args.seeds):
            path = Path(tmp) / f"bench{seed}.yaml"
            path.write_text(scene_yaml(seed))
            missions.append((f"bench{seed}", load_mission(path)))
        rows = []
        for name, mission in missions:
            rows.append(bench_scene(name, mission, args.repeat, args.baseline))
            print(f"  ... {name} done", end="\r", file=sys.stderr, flush=True)
    cols = ["search", "verify", "plan", "resample", "asflown", *(f"chain {p}" for p in PROFILES)]
    if args.baseline:
        cols.append("baseline")
    print(f"gcsplan live chain, median ms over {args.repeat} runs after a warm-up (stages: ardupilot profile)")
    print("| scene | zones | status | " + " | ".join(cols) + (" | speed-up |" if args.baseline else " |"))
    print("|---|---|---|" + "---|" * len(cols) + ("---|" if args.baseline else ""))
    for r in rows:
        status = r["status"] + (f" ({r['replans']} re-plan)" if r["replans"] else "")
        cells = [f"{r[c]:.1f}" if c in r else "" for c in cols]
        extra = f" {r['baseline'] / r['chain ardupilot']:.2f}x |" if args.baseline else ""
        print(f"| {r['scene']} | {r['zones']} | {status} | " + " | ".join(cells) + " |" + extra)
    for prof in PROFILES:
        vals = [r[f"chain {prof}"] for r in rows]
        rnd = vals[1:]
        print(f"chain {prof}: median over scenes {statistics.median(vals):.1f} ms (random scenes "
              f"{statistics.median(rnd) if rnd else float('nan'):.1f} ms, max {max(vals):.1f} ms); "
              f"<= {TARGET_MS:g} ms: {sum(v <= TARGET_MS for v in vals)}/{len(vals)}")
    if args.baseline:
        ratios = [r["baseline"] / r["chain ardupilot"] for r in rows]
        print(f"baseline / fast (ardupilot chain): median {statistics.median(ratios):.2f}x, "
              f"min {min(ratios):.2f}x, max {max(ratios):.2f}x")
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
