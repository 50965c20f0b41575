#!/usr/bin/env python3
"""Planner benchmark: time, expansions and length over the exact lower bound, against OMPL.

Usage::

    python tools/bench_plan.py                  # paper mission, 32 random scenes, zone scaling, OMPL
    python tools/bench_plan.py --quick          # fewer scenes and repeats, OMPL for 1 s
    python tools/bench_plan.py --no-ompl --modes paper

What it measures (all in one process, after a warm-up run so numba compilation is excluded):

- **paper mission** (``missions/paper-nfz.yaml``): median planning time over ``--repeat`` runs per
  mode, expansions, length and length over the lower bound; the plain numpy implementation of the
  same search (``tools/_numpy_baseline.py``) on the same input, its speed ratio and a check that it
  returns the same path; OMPL's Dubins planners, median over ``--ompl-seeds`` runs.
- **random set**: ``--count`` seeded scenes with 10-60 zones (``tests.scenarios``: paper
  scale, 90 km turn radius, 5 km margin, zones of 10-40 km radius in a 400 km corridor, headings
  within about 25 degrees of the start-goal bearing). Scenes may be infeasible: the table shows the
  proof (``INF:start``, ``INF:goal``, ``INF:sep``) or the failure status and how long it took.
- **zone scaling**: 50, 100, 200 and 500 zones at the zone density of the 40-zone scenes (the corridor
  width and the start-goal distance grow with sqrt(n / 40)); also the cost of one primitive check,
  looping over every zone against the grid index, measured inside compiled code.

The lower bound is the exact Euclidean shortest path between start and goal around the inflated
zones (``gcsplan.planner.lower_bound``), which no curvature-limited path can beat.

OMPL (the optional ``bench`` extra): ``DubinsStateSpace`` with the same turning radius, bounds = the
search region, state validity = strictly outside every inflated zone, motion validation exact (the
Dubins path between two states, checked with the same closed-form segment clearance as the planner,
one Python call per motion), objective = path length, start = the start pose, goal = the goal pose
(SE2, heading included) as a ``GoalState`` with a 1 m tolerance in the Dubins metric; the planners
add the sampled goal state itself to their trees, and any remaining gap is closed with the Dubins
path to the exact goal pose, checked and counted. Each planner runs ``--ompl-time`` seconds (they
are anytime: the time is the budget they use). Their callbacks are Python, so OMPL pays some
interpreter overhead per check; the length ratios, not OMPL's speed, are the point of comparison.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import itertools
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from gcsplan.app.solve import build_problem, run_search, verify  # noqa: E402
from gcsplan.mission import load_mission  # noqa: E402
from gcsplan.planner import _kernels as _k  # noqa: E402
from gcsplan.planner import _kernels as _ko  # noqa: E402
from gcsplan.planner.lower_bound import euclidean_lower_bound_m  # noqa: E402
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchResult  # noqa: E402
from gcsplan.planner.spatial import ZoneGrid  # noqa: E402
from gcsplan.settings import PlannerConfig  # noqa: E402
from gcsplan.trajectory import Trajectory  # noqa: E402
from tests.scenarios import random_problem, scenario_set  # noqa: E402

OMPL_PLANNERS = ("RRTstar", "InformedRRTstar", "BITstar")
SHORT = {"RRTstar": "RRT*", "InformedRRTstar": "IRRT*", "BITstar": "BIT*"}
SCALING_ZONES = (50, 100, 200, 500)


# ----------------------------------------------------------------------------------------------
# our planner


@dataclass
class Run:
    """One planner result as the benchmark sees it."""

    status: str
    length_m: float
    time_s: float
    expanded: int = 0
    verified: bool = False
    reason: str = ""

    @property
    def solved(self) -> bool:
        return self.status == "solved"


def _label(res: SearchResult) -> str:
    if res.status is PlanStatus.INFEASIBLE:
        kind = "sep" if "enclosed" in res.failure_reason else ("start" if "the start" in res.failure_reason else "goal")
        return f"INF:{kind}"
    return {
        PlanStatus.SOLVED: "solved", PlanStatus.OPEN_EXHAUSTED: "OPEN", PlanStatus.NODE_LIMIT: "NODES",
        PlanStatus.TIME_LIMIT: "TIME", PlanStatus.START_IN_ZONE: "START", PlanStatus.GOAL_IN_ZONE: "GOAL",
        PlanStatus.CANCELLED: "STOP",
    }.get(res.status, res.status.value)


def run_ours(problem: PlanningProblem, config: PlannerConfig, repeat: int) -> Run:
    """Median time of ``repeat`` runs (after one warm-up run), the last result verified."""
    run_search(problem, config)
    times = []
    res = None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        res = run_search(problem, config)
        times.append(time.perf_counter() - t0)
    assert res is not None
    if res.status is not PlanStatus.SOLVED:
        return Run(status=_label(res), length_m=math.nan, time_s=statistics.median(times),
                   expanded=res.expanded_nodes, reason=res.failure_reason)
    traj = Trajectory(res.segments)
    ok = verify(problem, config, traj).ok
    return Run(status="solved" if ok else "UNVERIFIED", length_m=traj.length_m, time_s=statistics.median(times),
               expanded=res.expanded_nodes, verified=ok)


def lower_bound(problem: PlanningProblem) -> float:
    """The exact Euclidean lower bound of ``problem`` (metres)."""
    return euclidean_lower_bound_m(
        problem.start[:2], problem.goal[:2], [(z.x_m, z.y_m) for z in problem.zones],
        [z.radius_m + problem.margin_m for z in problem.zones],
    )


# ----------------------------------------------------------------------------------------------
# OMPL


class Ompl:
    """OMPL's Dubins planners on a :class:`PlanningProblem` (see the module docstring)."""

    def __init__(self, seed: int) -> None:
        try:
            from ompl import base as ob
            from ompl import geometric as og
            from ompl import util as ou
        except ImportError:
            self.available = False
            return
        self.available = True
        self.ob, self.og, self.ou = ob, og, ou
        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        # OMPL seeds its generator once per process, before the first sample
        ou.RNG.setSeed(seed)

    def run(self, problem: PlanningProblem, config: PlannerConfig, planner: str, time_s: float) -> Run:
        ob, og = self.ob, self.og
        obstacles = problem.obstacles(config.region_margin_m)
        reg = obstacles.region.as_array()
        grid = ZoneGrid.build(obstacles._zx, obstacles._zy, obstacles.inflated_radii_m,
                              (float(reg[0]), float(reg[1]), float(reg[2]), float(reg[3])))
        zx, zy, zr, gm, gs, gi, stamp = grid.zx, grid.zy, grid.zr, grid.meta, grid.starts, grid.items, grid.stamp
        r = problem.min_turn_radius_m
        space = ob.DubinsStateSpace(r)
        b = ob.RealVectorBounds(2)
        b.setLow(0, float(reg[0]))
        b.setHigh(0, float(reg[1]))
        b.setLow(1, float(reg[2]))
        b.setHigh(1, float(reg[3]))
        space.setBounds(b)
        ss = og.SimpleSetup(space)

        def valid(s: Any) -> bool:
            x, y = s.getX(), s.getY()
            return bool(_ko.point_free_grid(x, y, zx, zy, zr, gm, gs, gi, 0.0, -1)
                        and reg[0] <= x <= reg[1] and reg[2] <= y <= reg[3])

        ss.setStateValidityChecker(valid)
        si = ss.getSpaceInformation()
        work = np.empty((6, 3))

        class ExactDubinsMotion(ob.MotionValidator):  # type: ignore[misc, name-defined]
            def checkMotion(self, a: Any, c: Any) -> bool:  # noqa: N802 (OMPL's name)
                x0, y0, t0 = a.getX(), a.getY(), a.getYaw()
                w, _ = _k.dubins_shortest(x0, y0, t0, c.getX(), c.getY(), c.getYaw(), r, work)
                if w < 0:
                    return False
                return bool(_ko.path_free_grid(x0, y0, t0, w, work[w, 0], work[w, 1], work[w, 2], r,
                                               zx, zy, zr, reg, gm, gs, gi, stamp))

        mv = ExactDubinsMotion(si)
        si.setMotionValidator(mv)
        st = space.allocState()
        st.setX(problem.start.x_m)
        st.setY(problem.start.y_m)
        st.setYaw(problem.start.yaw_rad)
        gl = space.allocState()
        gl.setX(problem.goal.x_m)
        gl.setY(problem.goal.y_m)
        gl.setYaw(problem.goal.yaw_rad)
        ss.setStartAndGoalStates(st, gl, 1.0)
        ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        pl = getattr(og, planner)(si)
        ss.setPlanner(pl)
        t0 = time.perf_counter()
        ss.solve(time_s)
        elapsed = time.perf_counter() - t0
        out = Run(status="none", length_m=math.nan, time_s=elapsed)
        if ss.haveExactSolutionPath():
            path = ss.getSolutionPath()
            states = [(s.getX(), s.getY(), s.getYaw()) for s in path.getStates()]
            length = _ompl_length(states, problem, r, zx, zy, zr, reg, gm, gs, gi, stamp)
            if math.isfinite(length):
                out = Run(status="solved", length_m=length, time_s=elapsed, verified=True)
        del pl, ss, mv, si, space
        gc.collect()
        return out


def _ompl_length(states: list[tuple[float, float, float]], problem: PlanningProblem, r: float, *zones: Any) -> float:
    """Length of OMPL's path rebuilt with our Dubins words between its states, closed to the exact
    goal pose and checked exactly (inf when a piece is blocked)."""
    work = np.empty((6, 3))
    pts = list(states)
    gx, gy, gyaw = problem.goal
    if math.hypot(pts[-1][0] - gx, pts[-1][1] - gy) > 1e-6 or abs(_k.wrap_pi(pts[-1][2] - gyaw)) > 1e-9:
        pts.append((gx, gy, gyaw))
    total = 0.0
    zx, zy, zr, reg, gm, gs, gi, stamp = zones
    for (x0, y0, t0), (x1, y1, t1) in itertools.pairwise(pts):
        w, length = _k.dubins_shortest(x0, y0, t0, x1, y1, t1, r, work)
        if w < 0 or not _ko.path_free_grid(x0, y0, t0, w, work[w, 0], work[w, 1], work[w, 2], r,
                                           zx, zy, zr, reg, gm, gs, gi, stamp):
            return math.inf
        total += length
    return total


# ----------------------------------------------------------------------------------------------
# output helpers


def fmt_ratio(run: Run | None, lb: float) -> str:
    if run is None:
        return "-"
    if not run.solved:
        return run.status
    return f"{run.length_m / lb:.4f}" if math.isfinite(lb) and lb > 0 else f"{run.length_m / 1e3:.1f}km"


def fmt_ms(t: float) -> str:
    return f"{t * 1e3:.1f}" if t < 10 else f"{t:.1f}s"


def median(xs: Sequence[float]) -> float:
    return statistics.median(xs) if xs else math.nan


def table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    print("  " + "  ".join(h.rjust(w) for h, w in zip(headers, widths, strict=True)))
    print("  " + "  ".join("-" * w for w in widths))
    for r in rows:
        print("  " + "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


# ----------------------------------------------------------------------------------------------
# sections


def bench_paper(args: argparse.Namespace, modes: Sequence[str], ompl: Ompl) -> dict[str, Any]:
    mission = load_mission(ROOT / "missions" / "paper-nfz.yaml")
    _, problem = build_problem(mission)
    base = mission.planner
    lb = lower_bound(problem)
    print(f"\n== paper mission (missions/paper-nfz.yaml): lower bound {lb / 1e3:.3f} km ==")
    rows = []
    out: dict[str, Any] = {"lb": lb}
    for mode in modes:
        cfg = dataclasses.replace(base, mode=mode, time_budget_s=args.budget)
        run = run_ours(problem, cfg, args.repeat)
        out[mode] = run
        rows.append([mode, run.status, f"{run.length_m / 1e3:.3f}", f"{run.length_m / lb:.4f}",
                     fmt_ms(run.time_s), str(run.expanded), "yes" if run.verified else "no"])
    if not args.no_baseline:
        from _numpy_baseline import plan_numpy

        plan_numpy(problem, base)
        times = []
        for _ in range(max(3, args.repeat // 4)):
            t0 = time.perf_counter()
            nb = plan_numpy(problem, base)
            times.append(time.perf_counter() - t0)
        nb_t = median(times)
        out["numpy_s"] = nb_t
        same = "paper" in out and abs(nb[1] - out["paper"].length_m) < 1e-6 and nb[2] == out["paper"].expanded
        rows.append(["numpy baseline", nb[0], f"{nb[1] / 1e3:.3f}", f"{nb[1] / lb:.4f}", fmt_ms(nb_t), str(nb[2]),
                     "same path" if same else "DIFFERENT"])
    if ompl.available and not args.no_ompl:
        for name in OMPL_PLANNERS:
            runs = [ompl.run(problem, base, name, args.ompl_time) for _ in range(args.ompl_seeds)]
            lens = [r.length_m for r in runs if r.solved]
            out[name] = lens
            med = median(lens)
            rows.append([f"OMPL {SHORT[name]}", f"{len(lens)}/{len(runs)} solved",
                         f"{med / 1e3:.3f}" if lens else "-", f"{med / lb:.4f}" if lens else "-",
                         f"{args.ompl_time:g} s", "-", f"median of {len(runs)}"])
    table(["planner", "status", "length km", "L/LB", "time ms", "expanded", "verified"], rows)
    if "paper" in out and "numpy_s" in out:
        p = out["paper"]
        print(f"  speed: numba kernel {fmt_ms(p.time_s)} ms median vs plain numpy {fmt_ms(out['numpy_s'])} ms "
              f"-> {out['numpy_s'] / p.time_s:.1f}x faster (target: paper scenario <= 5 ms)")
    if "optimize" in out and out.get("BITstar"):
        o = out["optimize"]
        bit = out["BITstar"]
        print(f"  optimize {o.length_m / 1e3:.3f} km in {fmt_ms(o.time_s)} ms vs BIT* median "
              f"{median(bit) / 1e3:.3f} km "
              f"after {args.ompl_time:g} s: length ratio {o.length_m / median(bit):.4f}, time ratio "
              f"{o.time_s / args.ompl_time:.4f}")
    return out


def bench_random(args: argparse.Namespace, modes: Sequence[str], ompl: Ompl) -> None:
    problems = scenario_set(args.count, seed=args.seed)
    print(f"\n== random set: {len(problems)} scenes, seed {args.seed}, 10-60 zones "
          f"(L/LB = length over the exact lower bound; failures show status and time) ==")
    use_ompl = ompl.available and not args.no_ompl
    headers = ["scene", "zones", "LB km"]
    for m in modes:
        headers += [f"{m} L/LB", f"{m} ms"]
    if use_ompl:
        headers += [SHORT[n] for n in OMPL_PLANNERS]
        if "optimize" in modes:
            headers += ["opt/BIT*"]
    rows = []
    results: list[dict[str, Any]] = []
    for i, p in enumerate(problems):
        cfg0 = PlannerConfig.for_radius(p.min_turn_radius_m)
        lb = lower_bound(p)
        rec: dict[str, Any] = {"lb": lb}
        row = [str(args.seed + i), str(len(p.zones)), f"{lb / 1e3:.1f}" if math.isfinite(lb) else "inf"]
        for m in modes:
            cfg = dataclasses.replace(cfg0, mode=m, time_budget_s=args.budget)
            run = run_ours(p, cfg, args.repeat_random)
            rec[m] = run
            row += [fmt_ratio(run, lb), fmt_ms(run.time_s)]
        if use_ompl:
            for n in OMPL_PLANNERS:
                run = ompl.run(p, cfg0, n, args.ompl_time)
                rec[n] = run
                row.append(fmt_ratio(run, lb))
            if "optimize" in modes:
                o, b = rec["optimize"], rec["BITstar"]
                row.append(f"{o.length_m / b.length_m:.5f}" if o.solved and b.solved else "-")
        rows.append(row)
        results.append(rec)
        print(f"  ... scene {i + 1}/{len(problems)} done", end="\r", file=sys.stderr, flush=True)
    print(" " * 40, end="\r", file=sys.stderr)
    table(headers, rows)

    methods = list(modes) + (list(OMPL_PLANNERS) if use_ompl else [])
    print("  summary:")
    for m in methods:
        solved = [r for r in results if r[m].solved]
        ratios = [r[m].length_m / r["lb"] for r in solved]
        name = SHORT.get(m, m)
        extra = ""
        if m in modes:
            fails = [r[m].time_s for r in results if not r[m].solved]
            extra = (f", slowest failure {fmt_ms(max(fails))} ms" if fails else "") + \
                    f", median time {fmt_ms(median([r[m].time_s for r in solved]))} ms"
        print(f"    {name:>9}: solved {len(solved)}/{len(results)}, median L/LB {median(ratios):.4f}{extra}")
    for m in modes:
        proofs = [r for r in results if r[m].status.startswith("INF")]
        if proofs and use_ompl:
            contradicted = [r for r in proofs if any(r[n].solved for n in OMPL_PLANNERS)]
            print(f"    {m}: {len(proofs)} scenes proven infeasible; solved by an OMPL planner anyway: "
                  f"{len(contradicted)} (must be 0)")
    if use_ompl:
        best_ompl = max(sum(r[n].solved for r in results) for n in OMPL_PLANNERS)
        for m in modes:
            ns = sum(r[m].solved for r in results)
            print(f"    {m}: solved {ns} vs best OMPL planner {best_ompl} "
                  f"({'at least as often' if ns >= best_ompl else 'LESS often'})")
        if "optimize" in modes:
            both = [r for r in results if r["optimize"].solved and r["BITstar"].solved]
            rel = [r["optimize"].length_m / r["BITstar"].length_m for r in both]
            shorter = sum(x < 1.0 - 1e-9 for x in rel)
            equal = sum(abs(x - 1.0) <= 1e-9 for x in rel)
            print(f"    optimize vs BIT* on {len(both)} scenes both solve: shorter on {shorter}, equal on {equal} "
                  f"(the obstacle-free Dubins path), longer on {len(rel) - shorter - equal}; median length "
                  f"ratio {median(rel):.4f}, time ratio "
                  f"{median([r['optimize'].time_s for r in both]) / args.ompl_time:.4f}")


def scaled_problem(seed: int, n: int) -> PlanningProblem:
    """A random scene with ``n`` zones at the zone density of the 40-zone scenes: the corridor width
    and the start-goal distance grow with sqrt(n / 40), the zones keep their 10-40 km radii."""
    s = math.sqrt(n / 40.0)
    return random_problem(seed, n, corridor_width_m=400_000.0 * s, distance_m=(450_000.0 * s, 600_000.0 * s))


@numba.njit(cache=False)
def _loop_checks(xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray, ks: np.ndarray, lp: float, zx: np.ndarray,
                 zy: np.ndarray, zr: np.ndarray, reg: np.ndarray) -> int:
    free = 0
    for i in range(xs.shape[0]):
        free += _k.segment_is_free(xs[i], ys[i], yaws[i], ks[i], lp, zx, zy, zr, reg)
    return free


@numba.njit(cache=False)
def _grid_checks(xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray, ks: np.ndarray, lp: float, zx: np.ndarray,
                 zy: np.ndarray, zr: np.ndarray, reg: np.ndarray, gm: np.ndarray, gs: np.ndarray, gi: np.ndarray,
                 stamp: np.ndarray) -> int:
    free = 0
    for i in range(xs.shape[0]):
        free += _k.seg_free_grid(xs[i], ys[i], yaws[i], ks[i], lp, zx, zy, zr, reg, gm, gs, gi, stamp)
    return free


def check_costs(p: PlanningProblem) -> tuple[float, float]:
    """Mean time (s) of one primitive check at random poses: loop over all zones, grid index."""
    cfg = PlannerConfig.for_radius(p.min_turn_radius_m)
    obs = p.obstacles(cfg.region_margin_m)
    reg = obs.region.as_array()
    g = ZoneGrid.build(obs._zx, obs._zy, obs.inflated_radii_m,
                       (float(reg[0]), float(reg[1]), float(reg[2]), float(reg[3])))
    rng = np.random.default_rng(0)
    m = 200_000
    xs = rng.uniform(reg[0] + 2e4, reg[1] - 2e4, m)
    ys = rng.uniform(reg[2] + 2e4, reg[3] - 2e4, m)
    yaws = rng.uniform(-math.pi, math.pi, m)
    ks = rng.choice(np.array(cfg.curvature_fractions) / p.min_turn_radius_m, m)
    lp = cfg.primitive_length_m
    args = (xs, ys, yaws, ks, lp, g.zx, g.zy, g.zr, reg)
    out = []
    for fn, extra in ((_loop_checks, ()), (_grid_checks, g.kernel_index())):
        fn(*args, *extra)
        t0 = time.perf_counter()
        fn(*args, *extra)
        out.append((time.perf_counter() - t0) / m)
    return out[0], out[1]


def bench_scaling(args: argparse.Namespace, modes: Sequence[str]) -> None:
    n_seeds = 3 if args.quick else 6
    print(f"\n== zone scaling: n zones at the density of the 40-zone scenes (corridor and distance grow "
          f"with sqrt(n/40)); {n_seeds} seeds each; time = median over the solved scenes (max over all) ==")
    headers = ["zones", "LB km"]
    for m in modes:
        headers += [f"{m} solved", f"{m} ms", f"{m} L/LB"]
    headers += ["check: loop ns", "grid ns"]
    rows = []
    seeds = range(args.seed, args.seed + n_seeds)
    for n in SCALING_ZONES:
        probs = [scaled_problem(s, n) for s in seeds]
        lbs = [lower_bound(p) for p in probs]
        row = [str(n), f"{median([lb for lb in lbs if math.isfinite(lb)]) / 1e3:.0f}"]
        for m in modes:
            runs = []
            ratios = []
            for p, lb in zip(probs, lbs, strict=True):
                cfg = dataclasses.replace(PlannerConfig.for_radius(p.min_turn_radius_m), mode=m,
                                          time_budget_s=args.budget)
                run = run_ours(p, cfg, 1 if args.quick else 3)
                runs.append(run)
                if run.solved:
                    ratios.append(run.length_m / lb)
            solved = [r for r in runs if r.solved]
            slow = max(r.time_s for r in runs)
            row += [f"{len(solved)}/{len(runs)}",
                    f"{fmt_ms(median([r.time_s for r in solved]))} (max {fmt_ms(slow)})",
                    f"{median(ratios):.4f}" if ratios else "-"]
        loop_s, grid_s = check_costs(probs[0])
        row += [f"{loop_s * 1e9:.0f}", f"{grid_s * 1e9:.0f}"]
        rows.append(row)
    table(headers, rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="12 scenes, fewer repeats, OMPL 1 s, 3 OMPL seeds")
    ap.add_argument("--seed", type=int, default=2024, help="seed of the first random scene (default 2024)")
    ap.add_argument("--count", type=int, default=None, help="number of random scenes (default 32, quick 12)")
    ap.add_argument("--ompl-time", type=float, default=None, help="seconds per OMPL planner run (default 2, quick 1)")
    ap.add_argument("--ompl-seeds", type=int, default=None, help="OMPL runs on the paper mission (default 5, quick 3)")
    ap.add_argument("--no-ompl", action="store_true", help="skip OMPL")
    ap.add_argument("--no-baseline", action="store_true", help="skip the numpy baseline")
    ap.add_argument("--modes", default="paper,optimize", help="comma-separated planner modes (paper,optimize)")
    ap.add_argument("--budget", type=float, default=0.5, help="planner.time_budget_s of optimize mode (default 0.5)")
    ap.add_argument("--repeat", type=int, default=None, help="timed runs on the paper mission (default 21, quick 7)")
    ap.add_argument("--sections", default="paper,random,scaling", help="which sections to run")
    args = ap.parse_args(argv)
    args.count = args.count if args.count is not None else (12 if args.quick else 32)
    args.ompl_time = args.ompl_time if args.ompl_time is not None else (1.0 if args.quick else 2.0)
    args.ompl_seeds = args.ompl_seeds if args.ompl_seeds is not None else (3 if args.quick else 5)
    args.repeat = args.repeat if args.repeat is not None else (7 if args.quick else 21)
    args.repeat_random = 1 if args.quick else 3
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    for m in modes:
        if m not in ("paper", "optimize"):
            ap.error(f"--modes: unknown mode {m!r} (expected paper, optimize)")
    sections = {s.strip() for s in args.sections.split(",")}
    ompl = Ompl(args.seed)
    print(f"gcsplan planner benchmark: modes {', '.join(modes)}; optimize budget {args.budget:g} s; "
          f"OMPL {f'{args.ompl_time:g} s per planner' if ompl.available and not args.no_ompl else 'off'}")
    t0 = time.perf_counter()
    if "paper" in sections:
        bench_paper(args, modes, ompl)
    if "random" in sections:
        bench_random(args, modes, ompl)
    if "scaling" in sections:
        bench_scaling(args, modes)
    print(f"\nbenchmark done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
