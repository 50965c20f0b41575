#!/usr/bin/env python3
"""Live re-planning benchmark: the in-process chain plan + verify + resample + as-flown construction, per stage.

What ``gcsplan serve`` runs on every edit is :func:`gcsplan.app.pipeline.plan_in_memory`: the search, the
independent verification, then for one autopilot profile the resampling into waypoints and the as-flown
construction (pre-compensation, encoding, simulated flight, judged; re-planning where the flight needs it).
No files, no figures.

Scenes: ``missions/uav-airfield.yaml`` and ``--seeds`` seeded random small-UAV scenes (the generator of
``tools/bench_asflown.py``: R_min 150 m, 22 m/s, margin 50 m, 8-20 circular zones across a 5-8 km route).
Each stage is timed ``--repeat`` times after one warm-up run (numba compilation excluded) and the median is
printed in milliseconds:

- ``search``: the kinematic A* (:func:`gcsplan.app.solve.run_search`), ``verify``: the independent verifier;
- ``plan``: :func:`gcsplan.app.pipeline.plan` (search, verify, metrics);
- ``resample``/``as-flown``: for the ``ardupilot`` profile, the resampler alone and
  :func:`gcsplan.asflown.build.build_mission` less it (the construction);
- ``chain <profile>``: plan, then :func:`gcsplan.asflown.build.build_mission` for the profile with the
  re-plans the construction asks for (:func:`gcsplan.asflown.replan.export_with_replans`): the chain of the
  issue, the same code on every tree;
- ``live``: :func:`gcsplan.app.pipeline.plan_in_memory` (ardupilot): the chain and the export's summary rows,
  metrics and vehicle record (trees that have it).

``--against REV`` runs the same benchmark on the git revision ``REV`` of this repository (``git archive`` into a
temporary folder, in a subprocess, before this tree's run) and adds its chain and the ratio: e.g. ``--against
7c421fd``, the tree before issue 21's speed work.

Run: ``python tools/bench_live.py [--seeds 1-8] [--repeat 7] [--against REV]`` (about 1 min; 2 with --against).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
#: the tree whose gcsplan is measured (``--root``, given by ``--against`` to the run on another revision)
ROOT = Path(sys.argv[sys.argv.index("--root") + 1]).resolve() if "--root" in sys.argv else REPO
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(REPO / "tools"))

from gcsplan.app.pipeline import plan  # noqa: E402
from gcsplan.app.solve import build_problem, run_search, verify  # noqa: E402
from gcsplan.asflown import build as _build  # noqa: E402
from gcsplan.asflown.replan import export_with_replans  # noqa: E402
from gcsplan.errors import GcsplanError  # noqa: E402
from gcsplan.mission import Mission, load_mission  # noqa: E402
from gcsplan.planner.search import warm_up  # noqa: E402
from gcsplan.result import PlanResult  # noqa: E402
from gcsplan.settings import Autopilot  # noqa: E402
from gcsplan.trajectory import Trajectory  # noqa: E402
from gcsplan.waypoints.resample import resample  # noqa: E402

# after gcsplan (from ROOT): bench_asflown puts this repository first on the path for its own import
scene_yaml = importlib.import_module("bench_asflown").scene_yaml

PROFILES = tuple(a.value for a in Autopilot)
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


def chain(mission: Mission, profile: str) -> None:
    """Plan, then build the mission for ``profile`` as flown, re-planning where the flight needs it."""
    result = plan(mission)
    if result.solved:
        with contextlib.suppress(GcsplanError):
            export_with_replans(result, lambda r: _build.build_mission(r, profile), plan)


def bench_scene(name: str, mission: Mission, repeat: int) -> dict[str, Any]:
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
    row["status"] = result.status.value
    row["replans"] = 0
    if result.solved:
        try:
            _, how = export_with_replans(result, lambda r: _build.build_mission(r, "ardupilot"), plan)
            row["replans"] = how.replans
        except GcsplanError:
            row["status"] = "infeasible_as_flown"
        row["resample"] = median_ms(lambda: resample_only(result, "ardupilot"), repeat)
        row["asflown"] = median_ms(lambda: build_or_fail(result, "ardupilot"), repeat) - row["resample"]
    for prof in PROFILES:
        row[f"chain {prof}"] = median_ms(lambda p=prof: chain(mission, p), repeat)  # type: ignore[misc]
    try:
        from gcsplan.app.pipeline import plan_in_memory
    except ImportError:  # a tree before issue 21
        return row
    row["live"] = median_ms(lambda: plan_in_memory(mission, "ardupilot"), repeat)
    return row


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b) + 1)) if b else [int(x) for x in text.split(",")]


def against(rev: str, seeds: str, repeat: int) -> dict[str, dict[str, Any]]:
    """This benchmark's rows on git revision ``rev`` (``git archive`` into a temporary folder, a subprocess)."""
    with tempfile.TemporaryDirectory(prefix="bench_live-rev-") as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        out = Path(tmp) / "rows.json"
        subprocess.run([sys.executable, __file__, "--root", tmp, "--seeds", seeds, "--repeat", str(repeat),
                        "--json", str(out)], check=True, cwd=tmp, stdout=subprocess.DEVNULL)
        return {r["scene"]: r for r in json.loads(out.read_text())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-8", help="random small-UAV scenes: a range a-b or a comma list (default 1-8)")
    ap.add_argument("--repeat", type=int, default=7, help="timed runs per stage after one warm-up (default 7)")
    ap.add_argument("--against", metavar="REV", help="also run on git revision REV and print the ratio")
    ap.add_argument("--root", type=Path, help=argparse.SUPPRESS)  # the tree measured (set by --against)
    ap.add_argument("--json", type=Path, help="also write the rows as JSON to this file")
    args = ap.parse_args(argv)
    old = against(args.against, args.seeds, args.repeat) if args.against else {}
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
            rows.append(bench_scene(name, mission, args.repeat))
            print(f"  ... {name} done", end="\r", file=sys.stderr, flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows))
    cols = ["search", "verify", "plan", "resample", "asflown", *(f"chain {p}" for p in PROFILES), "live"]
    extra = [f"{args.against} chain ardupilot", "speed-up"] if old else []
    print(f"gcsplan live chain, median ms over {args.repeat} runs after a warm-up (stages: ardupilot profile)")
    print("| scene | zones | status | " + " | ".join(cols + extra) + " |")
    print("|---|---|---|" + "---|" * len(cols + extra))
    for r in rows:
        status = r["status"] + (f" ({r['replans']} re-plan)" if r["replans"] else "")
        cells = [f"{r[c]:.1f}" if c in r else "" for c in cols]
        if old:
            base = old[r["scene"]]["chain ardupilot"]
            cells += [f"{base:.1f}", f"{base / r['chain ardupilot']:.2f}x"]
        print(f"| {r['scene']} | {r['zones']} | {status} | " + " | ".join(cells) + " |")
    for prof in PROFILES:
        vals = [r[f"chain {prof}"] for r in rows]
        rnd = vals[1:]
        med = statistics.median(rnd) if rnd else math.nan
        print(f"chain {prof}: uav-airfield {vals[0]:.1f} ms; random scenes median {med:.1f} ms (max "
              f"{max(rnd) if rnd else math.nan:.1f}); <= {TARGET_MS:g} ms: {sum(v <= TARGET_MS for v in vals)}/"
              f"{len(vals)}")
    if old:
        ratios = [old[r["scene"]]["chain ardupilot"] / r["chain ardupilot"] for r in rows]
        print(f"{args.against} / this tree (chain ardupilot): median {statistics.median(ratios):.2f}x, "
              f"min {min(ratios):.2f}x, max {max(ratios):.2f}x")
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
