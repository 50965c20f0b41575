"""Figures drawn by forked processes on the cores the planning leaves free (without importing matplotlib here).

Drawing a plan's five figures costs about 0.3 s to import matplotlib and about 1 s of CPU to draw, and
the planning and exporting before it use one core. Only when the caller asks (``gcsplan plan`` does,
:func:`gcsplan.app.pipeline.plan_and_export` with ``figures_in_background``), with two or more cores and
``fork``:

- :class:`BackgroundFigures` starts a *drawer* (a ``multiprocessing`` process of the ``fork`` context)
  before the planning: it imports matplotlib while this process plans and exports, then receives the
  plan (pickled through a :func:`multiprocessing.Pipe`), draws the figures and reports the paths it
  wrote. This process never imports matplotlib.
- :func:`gcsplan.report.figures.draw_figures` forks once more (:func:`fork_child`) inside the drawer (or
  wherever it runs), so figures 3 and 5 are drawn beside 1, 2 and 4.

The PNG bytes are the same either way: the same code draws the same objects. A drawer that fails, is
killed, cannot start, or does not take the plan or answer within :data:`DRAWER_TIMEOUT_S` costs only
time: it is killed and :meth:`BackgroundFigures.draw` draws in this process, so a real error (a full
disk, say) is raised here as usual. Where a fork is not safe or would only compete for the cores
(:func:`figure_processes`) everything is drawn in the calling process.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcsplan.result import PlanResult
    from gcsplan.units import FloatArray


#: how long the drawer may take to take the plan, and then to draw the figures (they take about 1 s)
DRAWER_TIMEOUT_S = 300.0


def figure_processes(requested: int | None = None) -> int:
    """How many processes draw figures: ``requested`` (1 or more), else 2 when that helps and is safe.

    Automatic is 2 only where ``os.fork`` is safe and cheap (Linux, no other thread running: a fork
    copies only the calling thread, and a lock another thread holds would stay held in the child), this
    process may use two or more cores, and it is not itself a ``multiprocessing`` worker (a batch's
    workers already use every core).
    """
    if requested is not None:
        return 1 if requested <= 1 or not hasattr(os, "fork") else 2
    if (not sys.platform.startswith("linux") or multiprocessing.parent_process() is not None
            or threading.active_count() > 1):
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return 2 if cores >= 2 else 1


def _child_main(work: Callable[[], None]) -> None:
    """The body of a child of :func:`fork_child`: Ctrl-C ends it at once, a failure is its exit code 1."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        work()
    except Exception:  # the parent redoes the work and raises the real error there
        raise SystemExit(1) from None


def fork_child(work: Callable[[], None], *, name: str = "gcsplan-figures") -> BaseProcess | None:
    """Run ``work`` in a forked ``multiprocessing`` child that exits 0 when it returned (None: no fork).

    The child never returns into the caller's code and never runs the parent's exit handlers; Ctrl-C
    ends it at once (the parent sees the interrupt itself). Wait for it with :func:`child_succeeded`.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    child = multiprocessing.get_context("fork").Process(target=_child_main, args=(work,), name=name)
    try:
        child.start()
    except OSError:
        return None
    return child


def child_succeeded(child: BaseProcess, timeout_s: float | None = None) -> bool:
    """Wait for a child of :func:`fork_child`; True when it exited 0.

    A child still running after ``timeout_s`` (None: no limit) is killed (False); an interrupted wait
    kills it first and re-raises.
    """
    try:
        child.join(timeout_s)
    except BaseException:
        child.kill()
        child.join()
        raise
    if child.exitcode is None:  # still running after the timeout
        child.kill()
        child.join()
    return child.exitcode == 0


def remove_partial(folder: Path, names: list[str]) -> None:
    """Temporary files a killed child may have left beside ``names`` in ``folder`` (atomic writes never
    leave a PNG half-written, but may leave their temporary file)."""
    for name in names:
        for tmp in folder.glob(f".{name}.*.tmp"):
            tmp.unlink(missing_ok=True)


def _drawer(jobs: Connection, replies: Connection, processes: int) -> None:
    """The drawer's body: import matplotlib, wait for the plan, draw, answer with the paths."""
    from gcsplan.report.figures import draw_figures  # matplotlib, while the parent plans

    try:
        data = jobs.recv_bytes()
    except EOFError:  # the parent gave up (error, Ctrl-C): nothing to draw
        return
    job: dict[str, Any] = pickle.loads(data)
    paths = draw_figures(job.pop("result"), job.pop("outdir"), processes=processes, **job)
    replies.send_bytes(json.dumps([str(p) for p in paths]).encode())


def _send_within(conn: Connection, data: bytes, timeout_s: float) -> threading.Thread | None:
    """Start sending ``data`` on ``conn`` in a thread; the thread when still sending after ``timeout_s``.

    None means the whole message was written. A drawer that stops reading leaves the thread blocked
    until the drawer is killed (the write then fails at once).
    """
    failed: list[BaseException] = []

    def send() -> None:
        try:
            conn.send_bytes(data)
        except OSError as exc:  # the drawer is gone
            failed.append(exc)

    sender = threading.Thread(target=send, name="gcsplan-figures-send", daemon=True)
    sender.start()
    sender.join(timeout_s)
    if sender.is_alive() or failed:
        return sender
    return None


class BackgroundFigures:
    """A drawer process started before the planning (see the module docstring); a context manager.

    Use :meth:`start` (None when figures are better drawn here), then :meth:`draw` once the plan is
    ready; leaving the ``with`` block without :meth:`draw` (an error, Ctrl-C) ends the drawer.
    """

    def __init__(self, process: BaseProcess, jobs: Connection, replies: Connection) -> None:
        self._process: BaseProcess | None = process
        self._pid: int | None = process.pid
        self._jobs: Connection | None = jobs
        self._replies: Connection | None = replies

    @classmethod
    def start(cls, processes: int | None = None) -> BackgroundFigures | None:
        """Start the drawer when :func:`figure_processes` says 2; None otherwise (or when fork fails)."""
        if figure_processes(processes) < 2:
            return None
        inner = figure_processes()  # what the drawer's own draw_figures uses, decided here as a raw fork did
        ctx = multiprocessing.get_context("fork")
        job_r, job_w = ctx.Pipe(duplex=False)
        reply_r, reply_w = ctx.Pipe(duplex=False)

        def drawer() -> None:
            job_w.close()
            reply_r.close()
            _drawer(job_r, reply_w, inner)

        process = fork_child(drawer, name="gcsplan-figure-drawer")
        job_r.close()
        reply_w.close()
        if process is None:
            job_w.close()
            reply_r.close()
            return None
        return cls(process, job_w, reply_r)

    def draw(self, result: PlanResult, outdir: Path, *, waypoints_latlon: FloatArray | None = None,
             flown_xy_m: FloatArray | None = None) -> list[Path]:
        """The figures of ``result`` in ``outdir/figures/``, drawn by the drawer (or here, if it failed).

        Same arguments and result as :func:`gcsplan.report.figures.draw_figures`.
        """
        job = {"result": result, "outdir": Path(outdir), "waypoints_latlon": waypoints_latlon,
               "flown_xy_m": flown_xy_m}
        paths: list[Path] | None = None
        if self._jobs is not None and self._replies is not None and self._process is not None:
            process, self._process, self._pid = self._process, None, None
            stuck = _send_within(self._jobs, pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL),
                                 DRAWER_TIMEOUT_S)
            reply: bytes | None = None
            if stuck is None:
                with contextlib.suppress(EOFError, OSError):  # EOF: the drawer ended without answering
                    if self._replies.poll(DRAWER_TIMEOUT_S):
                        reply = self._replies.recv_bytes()
            if reply is None:  # a drawer that hangs is stopped; its figures are drawn here
                process.kill()
            if stuck is not None:
                stuck.join()  # the drawer is gone: the blocked write fails at once
            self._close_pipes()
            if child_succeeded(process) and reply:
                paths = [Path(p) for p in json.loads(reply)]
        if paths is None:
            from gcsplan.report.figures import FIGURE_NAMES, draw_figures

            folder = Path(outdir) / "figures"
            remove_partial(folder, [f"{stem}.png" for stem in FIGURE_NAMES.values()])
            paths = draw_figures(result, outdir, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m,
                                 processes=None)
        return paths

    def _close_pipes(self) -> None:
        for conn in (self._jobs, self._replies):
            if conn is not None:
                conn.close()
        self._jobs = self._replies = None

    def close(self) -> None:
        """End the drawer if it is still waiting for a plan (it exits on the closed pipe) and reap it."""
        if self._jobs is not None:
            self._jobs.close()
            self._jobs = None
        if self._process is not None:
            process, self._process, self._pid = self._process, None, None
            child_succeeded(process, DRAWER_TIMEOUT_S)
        self._close_pipes()

    def __enter__(self) -> BackgroundFigures:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


@contextlib.contextmanager
def background_figures(enabled: bool, processes: int | None = None) -> Iterator[BackgroundFigures | None]:
    """``with background_figures(figures) as bg:`` a drawer when ``enabled`` and worth it, else None."""
    bg = BackgroundFigures.start(processes) if enabled else None
    try:
        yield bg
    finally:
        if bg is not None:
            bg.close()
