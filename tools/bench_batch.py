#!/usr/bin/env python3
"""Batch throughput: the same missions planned with ``-j N`` (a process pool) and on a dask.distributed cluster.

The batch is ``--seeds`` random small-UAV scenes (the generator of ``tools/bench_asflown.py``) and the packaged
``missions/*.yaml``, each planned and written (``gcsplan plan --no-figures``: ``trajectory.json`` and the
mission files) by :func:`gcsplan.app.batch.run_job`. The process pool is :func:`gcsplan.app.batch.run_batch`
with ``--workers`` processes; the dask side is :func:`gcsplan.app.batch.run_batch_dask` against a
``LocalCluster(n_workers=--workers, threads_per_worker=1, processes=True)`` started here (its start-up, workers
warming the kernels and freezing their start-up heap as the ``-j`` workers forked from ``gcsplan plan`` have it,
is timed apart). Each side runs ``--repeat`` times after one warm-up batch, the two alternating (the machine's
load changes); printed: the median wall time, missions per second, the ratio, the sum of the jobs' own wall
times, and whether both wrote byte-identical files (``trajectory.json`` without its measured times).

Run: ``python tools/bench_batch.py [--seeds 1-16] [--workers 2] [--repeat 3]`` (needs the ``dask`` extra).
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_asflown import scene_yaml  # noqa: E402

from gcsplan.app.batch import BatchJob, JobResult, run_batch, run_batch_dask  # noqa: E402
from gcsplan.planner.search import warm_up  # noqa: E402


def _without_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if not k.endswith("_time_s")}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def fingerprints(out: Path) -> dict[str, str]:
    """SHA-256 of every file written under ``out`` (``trajectory.json`` without its measured times)."""
    fp = {}
    for p in sorted(out.rglob("*")):
        if p.is_file():
            data = p.read_bytes()
            if p.name == "trajectory.json":
                data = json.dumps(_without_times(json.loads(data)), sort_keys=True).encode()
            fp[str(p.relative_to(out))] = hashlib.sha256(data).hexdigest()
    return fp


def run_once(run: Callable[[list[BatchJob]], list[JobResult]], missions: list[Path], out: Path
             ) -> tuple[float, dict[str, str], list[JobResult]]:
    """One batch into ``out``: its wall time, its files and its results (``out`` removed after)."""
    jobs = [BatchJob(mission=str(m), output_root=str(out), figures=False) for m in missions]
    t0 = time.perf_counter()
    results = run(jobs)
    wall = time.perf_counter() - t0
    fp = fingerprints(out)
    shutil.rmtree(out, ignore_errors=True)
    return wall, fp, results


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b) + 1)) if b else [int(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-16", help="random small-UAV scenes: a range a-b or a list (default 1-16)")
    ap.add_argument("--workers", type=int, default=2, help="processes of the pool and dask workers (default 2)")
    ap.add_argument("--repeat", type=int, default=3, help="timed batches per side after a warm-up (default 3)")
    args = ap.parse_args(argv)
    try:
        from distributed import LocalCluster
    except ImportError:
        print("error: dask.distributed is not installed (pip install 'gcsplan[dask]')", file=sys.stderr)
        return 1
    warm_up()
    gc.freeze()  # as `gcsplan plan` does before a batch (gcsplan.process.resume_collection): -j workers fork from here
    with tempfile.TemporaryDirectory(prefix="bench_batch-") as tmp:
        work = Path(tmp)
        missions = sorted((REPO / "missions").glob("*.yaml"))
        for seed in _seeds(args.seeds):
            path = work / f"bench{seed}.yaml"
            path.write_text(scene_yaml(seed))
            missions.append(path)
        t0 = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=40) as cluster:
            start_s = time.perf_counter() - t0
            engines: dict[str, Callable[[list[BatchJob]], list[JobResult]]] = {
                "pool": lambda jobs: run_batch(jobs, args.workers),
                "dask": lambda jobs: run_batch_dask(jobs, cluster.scheduler_address)}
            walls: dict[str, list[float]] = {"pool": [], "dask": []}
            last: dict[str, tuple[dict[str, str], list[JobResult]]] = {}
            for i in range(args.repeat + 1):  # alternating, so that a change of the machine's load hits both
                for name, run in engines.items():
                    wall, fp, res = run_once(run, missions, work / f"{name}-{i}")
                    if i:
                        walls[name].append(wall)
                    last[name] = (fp, res)
    pool_t, dask_t = walls["pool"], walls["dask"]
    (pool_fp, pool_res), (dask_fp, dask_res) = last["pool"], last["dask"]
    n = len(missions)
    ok = sum(r.ok for r in dask_res)
    same = dask_fp == pool_fp and [(r.name, r.status, r.ok) for r in dask_res] == [
        (r.name, r.status, r.ok) for r in pool_res]
    print(f"gcsplan batch throughput: {n} missions ({len(_seeds(args.seeds))} random small-UAV scenes + "
          f"{n - len(_seeds(args.seeds))} packaged), --no-figures, {args.workers} workers; median of "
          f"{args.repeat} batches after a warm-up")
    print("| engine | wall s (median) | missions/s | vs -j | sum of the jobs' own wall times s |")
    print("|---|---|---|---|---|")
    mp, md = statistics.median(pool_t), statistics.median(dask_t)
    sp, sd = sum(r.wall_time_s for r in pool_res), sum(r.wall_time_s for r in dask_res)
    print(f"| -j {args.workers} (process pool) | {mp:.2f} | {n / mp:.2f} | 1.00 | {sp:.2f} |")
    print(f"| --dask (LocalCluster, {args.workers} worker processes) | {md:.2f} | {n / md:.2f} | {mp / md:.2f} | "
          f"{sd:.2f} |")
    print(f"dask cluster start-up (workers started, kernels warmed on first batch): {start_s:.2f} s; "
          f"{ok}/{n} missions written; outputs and statuses identical to -j: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
