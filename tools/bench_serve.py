"""Benchmark ``gcsplan serve``: drag-to-plan in a real browser, and the server under load.

    python tools/bench_serve.py                 # drag the goal of uav-airfield N times in headless Chromium
    python tools/bench_serve.py --load          # 50 concurrent POST /api/plan of different missions
    python tools/bench_serve.py --load --check  # exit 1 when an answer is wrong or a target is missed

- **drag** (default): ``gcsplan serve`` as a subprocess, the page in headless Chromium (Playwright, the system's
  ``chromium``: ``$GCSPLAN_CHROMIUM`` or PATH), the goal marker dragged ``--drags`` times with the mouse; the page
  measures the time from the drag's end (``dragend``) to the new plan drawn (the frame after the layers
  changed). Prints the median and the largest; the target is 250 ms (``--check`` fails above it).
- **load** (``--load``): ``--count`` seeded random small-UAV scenes (``tools/bench_cli.py``'s generator) sent at
  once, each on its own connection; while they run, a cheap ``GET /api/health`` every 50 ms. Each answer must
  be its own mission's: the same MAVLink items and length as an in-process :func:`gcsplan.app.live.live_plan`
  of that mission. Prints requests/s, p50/p95 latency and the health check's largest latency
  (``--health-ms`` is the target).

The helpers here (:func:`serve_process`, :func:`chromium_path`, :func:`drag_goal`, :func:`run_load`) are
also used by ``tests/test_serve_browser.py`` and ``tests/test_serve_api.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: how the system's chromium is started (no GPU, no sandbox in containers, nothing fetched in the background)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: the page's drag-to-plan target (ms)
DRAG_TARGET_MS = 250.0


def chromium_path() -> str | None:
    """``$GCSPLAN_CHROMIUM``, else ``chromium`` or ``chromium-browser`` on PATH, else None."""
    env = os.environ.get("GCSPLAN_CHROMIUM")
    if env:
        return env if Path(env).is_file() else None
    return shutil.which("chromium") or shutil.which("chromium-browser")


@contextlib.contextmanager
def serve_process(*args: str, timeout_s: float = 60.0) -> Iterator[str]:
    """``gcsplan serve --port 0 ARGS`` as a subprocess (on a free port the OS picks); yields its URL."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    cmd = [sys.executable, "-m", "gcsplan", "--quiet", "serve", "--port", "0", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()
        if not line.startswith("http://"):
            proc.kill()
            _, err = proc.communicate(timeout=10)
            raise RuntimeError(f"gcsplan serve did not start: {line} {err.strip()}")
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                with urllib.request.urlopen(line + "api/health", timeout=5) as r:
                    if r.status == 200:
                        break
            except OSError:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise
                time.sleep(0.05)
        yield line
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def post_json(url: str, body: Any, timeout_s: float = 120.0) -> tuple[int, Any]:
    """POST ``body`` as JSON; (status, decoded JSON answer)."""
    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


# --- the browser ------------------------------------------------------------------------------------------


def open_page(browser: Any, url: str, timeout_ms: float = 30_000, live: bool = True) -> Any:
    """A 1280x800 page of ``url`` once its first plan is drawn (``live``: it also plans during a drag)."""
    page = browser.new_page(viewport={"width": 1280, "height": 800}, accept_downloads=True)
    page.goto(url + ("" if live else "?live=0"))
    page.wait_for_function("window.gcsplan && window.gcsplan.planCount > 0", timeout=timeout_ms)
    return page


def drag_goal(page: Any, dx_px: float, dy_px: float, timeout_ms: float = 30_000) -> float:
    """Drag the goal marker by (dx, dy) pixels with the mouse; the page's drag-end-to-drawn time (ms)."""
    page.evaluate("window.gcsplan.lastDragToDrawMs = null")
    box = page.locator(".pose-goal").bounding_box()
    assert box is not None, "the goal marker is not on the page"
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + dx_px / 2, y + dy_px / 2, steps=4)
    page.mouse.move(x + dx_px, y + dy_px, steps=4)
    page.mouse.up()
    page.wait_for_function("window.gcsplan.lastDragToDrawMs !== null", timeout=timeout_ms)
    return float(page.evaluate("window.gcsplan.lastDragToDrawMs"))


def bench_drag(drags: int, mission: str | None, live: bool = True) -> tuple[list[float], list[float]]:
    """Drag the goal ``drags`` times (back and forth); the drag-to-drawn times and the server's plan times (ms),
    the first drag's dropped."""
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise SystemExit("bench_serve: no chromium (set GCSPLAN_CHROMIUM or put chromium on PATH)")
    times = []
    with serve_process(*([mission] if mission else []), "--tiles-url", "none") as url, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            page = open_page(browser, url, live=live)
            for i in range(drags + 1):  # each drag to a new place (a repeated mission would be a cached plan)
                sign = 1 if i % 2 == 0 else -1
                times.append(drag_goal(page, sign * (30 + 3 * i), sign * -(20 + 2 * i)))
            server = [float(v) for v in page.evaluate("window.gcsplan.serverMs")]
            trip = [float(v) for v in page.evaluate("window.gcsplan.roundTripMs")]
            print(f"round trip (request sent to answer parsed) median {statistics.median(trip[-drags:]):.0f} ms")
        finally:
            browser.close()
    return times[1:], server[-drags:]  # the first drag warms the kernels of the new scene shapes


# --- load -----------------------------------------------------------------------------------------------


def scenes(count: int, seed: int) -> list[dict[str, Any]]:
    """``count`` seeded random small-UAV mission documents (``tools/bench_cli.py``)."""
    import numpy as np

    sys.path.insert(0, str(ROOT / "tools"))
    from bench_cli import small_uav_scene

    rng = np.random.default_rng(seed)
    return [small_uav_scene(rng, i) for i in range(count)]


@dataclass
class LoadResult:
    """What :func:`run_load` measured."""

    wall_s: float
    latencies_s: list[float]
    answers: list[tuple[int, Any]]
    health_s: list[float] = field(default_factory=list)

    @property
    def requests_per_s(self) -> float:
        return len(self.answers) / self.wall_s

    def percentile_s(self, q: float) -> float:
        xs = sorted(self.latencies_s)
        return xs[min(len(xs) - 1, round(q / 100.0 * (len(xs) - 1)))]


def run_load(url: str, documents: Sequence[dict[str, Any]], health_every_s: float = 0.05) -> LoadResult:
    """POST every document to ``/api/plan`` at once (one thread each) while polling ``/api/health``."""
    answers: list[tuple[int, Any]] = [(0, None)] * len(documents)
    latencies = [0.0] * len(documents)
    health: list[float] = []
    done = threading.Event()
    barrier = threading.Barrier(len(documents) + 1)

    def one(i: int) -> None:
        barrier.wait()
        t = time.perf_counter()
        answers[i] = post_json(url + "api/plan", documents[i])
        latencies[i] = time.perf_counter() - t

    def poll() -> None:
        while not done.is_set():
            t = time.perf_counter()
            with urllib.request.urlopen(url + "api/health", timeout=30) as r:
                r.read()
            health.append(time.perf_counter() - t)
            done.wait(health_every_s)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(len(documents))]
    for th in threads:
        th.start()
    poller = threading.Thread(target=poll)
    barrier.wait()
    t0 = time.perf_counter()
    poller.start()
    for th in threads:
        th.join()
    wall = time.perf_counter() - t0
    done.set()
    poller.join()
    return LoadResult(wall_s=wall, latencies_s=latencies, answers=answers, health_s=health)


def wrong_answers(documents: Sequence[dict[str, Any]], answers: Sequence[tuple[int, Any]],
                  autopilot: str = "ardupilot") -> list[str]:
    """Where an answer is not its own mission's (compared with an in-process plan of the same document)."""
    from gcsplan.app.live import live_plan
    from gcsplan.mission import parse_mission

    problems = []
    for doc, (status, body) in zip(documents, answers, strict=True):
        expected = live_plan(parse_mission(doc, "mission.json"), autopilot).as_json()
        if status != 200:
            problems.append(f"{doc['name']}: HTTP {status}: {body}")
        elif body["name"] != doc["name"] or body["status"] != expected["status"]:
            problems.append(f"{doc['name']}: answered {body['name']} {body['status']}, expected {expected['status']}")
        elif body["items"] != expected["items"] or body["metrics"] != expected["metrics"]:
            problems.append(f"{doc['name']}: items or metrics differ from the in-process plan")
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--load", action="store_true", help="the load benchmark instead of the browser drags")
    ap.add_argument("--count", type=int, default=50, help="concurrent requests of --load (default 50)")
    ap.add_argument("--seed", type=int, default=2026, help="seed of the random scenes")
    ap.add_argument("--drags", type=int, default=8, help="goal drags timed in the browser (default 8)")
    ap.add_argument("--no-live", action="store_true", help="the page plans at the drag's end only (?live=0)")
    ap.add_argument("--mission", help="mission YAML for the drags (default: the packaged uav-airfield.yaml)")
    ap.add_argument("--health-ms", type=float, default=500.0, help="the health check's target under load (ms)")
    ap.add_argument("--workers", type=int, default=2, help="the server's planning threads (default 2)")
    ap.add_argument("--check", action="store_true", help="exit 1 when an answer is wrong or a target is missed")
    args = ap.parse_args(argv)
    if not args.load:
        times, server = bench_drag(args.drags, args.mission, live=not args.no_live)
        med, worst = statistics.median(times), max(times)
        print(f"drag-to-plan in headless Chromium ({args.mission or 'uav-airfield'}, {len(times)} drags, "
              f"{'no plans' if args.no_live else 'plans'} during the drag): "
              f"median {med:.0f} ms, max {worst:.0f} ms, all {[round(t) for t in times]}; of which the "
              f"in-process plan median {statistics.median(server):.0f} ms "
              f"(target {DRAG_TARGET_MS:.0f} ms: {'met' if med <= DRAG_TARGET_MS else 'MISSED'})")
        return 1 if args.check and med > DRAG_TARGET_MS else 0
    docs = scenes(args.count, args.seed)
    with serve_process("--tiles-url", "none", "--workers", str(args.workers)) as url:
        post_json(url + "api/plan", scenes(1, args.seed + 1)[0])  # warm the kernels
        res = run_load(url, docs)
    wrong = wrong_answers(docs, res.answers)
    h = sorted(res.health_s)
    print(f"load: {len(docs)} concurrent POST /api/plan (random small-UAV scenes, seed {args.seed}, "
          f"{args.workers} planning threads): {res.wall_s:.2f} s, {res.requests_per_s:.2f} requests/s, "
          f"latency p50 {res.percentile_s(50) * 1e3:.0f} ms, p95 {res.percentile_s(95) * 1e3:.0f} ms; "
          f"GET /api/health during the load: {len(h)} checks, median {statistics.median(h) * 1e3:.1f} ms, "
          f"max {h[-1] * 1e3:.1f} ms (target {args.health_ms:.0f} ms); "
          f"{len(docs) - len(wrong)}/{len(docs)} answers are their own mission's")
    for w in wrong:
        print("WRONG", w)
    return 1 if args.check and (wrong or h[-1] * 1e3 > args.health_ms) else 0


if __name__ == "__main__":
    sys.exit(main())
