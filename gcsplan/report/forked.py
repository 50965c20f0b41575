"""Figures drawn by forked processes on the cores the planning leaves free (without importing matplotlib here).

Drawing a plan's five figures costs about 0.3 s to import matplotlib and about 1 s of CPU to draw, and
the planning and exporting before it use one core. With two or more cores and ``fork``:

- :class:`BackgroundFigures` forks a *drawer* before the planning: it imports matplotlib while this
  process plans and exports, then receives the plan (pickled through a pipe), draws the figures and
  reports the paths it wrote. This process never imports matplotlib.
- :func:`gcsplan.report.figures.draw_figures` forks once more inside the drawer (or wherever it runs),
  so figures 3 and 5 are drawn beside 1, 2 and 4.

The PNG bytes are the same either way: the same code draws the same objects. A drawer that fails, is
killed or cannot start costs only time: :meth:`BackgroundFigures.draw` then draws in this process, so a
real error (a full disk, say) is raised here as usual. Where a fork is not safe or would only compete
for the cores (:func:`figure_processes`) everything is drawn in the calling process.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcsplan.result import PlanResult
    from gcsplan.units import FloatArray


#: how long the drawer may take to take the plan, and then to draw the figures (they take about 1 s)
DRAWER_TIMEOUT_S = 300.0
#: bytes written to a pipe at a time (at most what a pipe takes, so a write never blocks after select)
PIPE_CHUNK = 4096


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


def fork_child(work: Callable[[], None]) -> int | None:
    """Run ``work`` in a forked child that exits 0 when it returned; the child's pid (None: no fork).

    The child never returns into the caller's code and never runs the parent's exit handlers; Ctrl-C
    ends it at once (the parent sees the interrupt itself).
    """
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        pid = os.fork()
    except OSError:
        return None
    if pid == 0:
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            work()
            code = 0
        finally:
            os._exit(code)
    return pid


def child_succeeded(pid: int) -> bool:
    """Wait for a child of :func:`fork_child`; True when it exited 0. An interrupted wait kills it first."""
    try:
        _, status = os.waitpid(pid, 0)
    except BaseException:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    return os.waitstatus_to_exitcode(status) == 0


def remove_partial(folder: Path, names: list[str]) -> None:
    """Temporary files a killed child may have left beside ``names`` in ``folder`` (atomic writes never
    leave a PNG half-written, but may leave their temporary file)."""
    for name in names:
        for tmp in folder.glob(f".{name}.*.tmp"):
            tmp.unlink(missing_ok=True)


def _read_all(fd: int, timeout_s: float | None = None) -> bytes | None:
    """Everything up to end of file on ``fd``; None when ``timeout_s`` passes first."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    chunks: list[bytes] = []
    while True:
        if deadline is not None:
            ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                return None
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _write_all(fd: int, data: bytes, timeout_s: float | None = None) -> bool:
    """Write all of ``data`` to ``fd``; False when ``timeout_s`` passes first (the reader stopped reading)."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    view = memoryview(data)
    while view:
        if deadline is not None:
            _, ready, _ = select.select([], [fd], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                return False
        view = view[os.write(fd, view[:PIPE_CHUNK]):]
    return True


class BackgroundFigures:
    """A drawer process forked before the planning (see the module docstring); a context manager.

    Use :meth:`start` (None when figures are better drawn here), then :meth:`draw` once the plan is
    ready; leaving the ``with`` block without :meth:`draw` (an error, Ctrl-C) ends the drawer.
    """

    def __init__(self, pid: int, job_fd: int, reply_fd: int) -> None:
        self._pid: int | None = pid
        self._job_fd: int | None = job_fd
        self._reply_fd: int | None = reply_fd

    @classmethod
    def start(cls, processes: int | None = None) -> BackgroundFigures | None:
        """Fork the drawer when :func:`figure_processes` says 2; None otherwise (or when fork fails)."""
        if figure_processes(processes) < 2:
            return None
        job_r, job_w = os.pipe()
        reply_r, reply_w = os.pipe()

        def drawer() -> None:
            os.close(job_w)
            os.close(reply_r)
            from gcsplan.report.figures import draw_figures  # matplotlib, while the parent plans

            data = _read_all(job_r)
            if not data:  # the parent gave up (error, Ctrl-C): nothing to draw
                return
            job: dict[str, Any] = pickle.loads(data)
            paths = draw_figures(job.pop("result"), job.pop("outdir"), **job)
            _write_all(reply_w, json.dumps([str(p) for p in paths]).encode())

        pid = fork_child(drawer)
        os.close(job_r)
        os.close(reply_w)
        if pid is None:
            os.close(job_w)
            os.close(reply_r)
            return None
        return cls(pid, job_w, reply_r)

    def draw(self, result: PlanResult, outdir: Path, *, waypoints_latlon: FloatArray | None = None,
             flown_xy_m: FloatArray | None = None) -> list[Path]:
        """The figures of ``result`` in ``outdir/figures/``, drawn by the drawer (or here, if it failed).

        Same arguments and result as :func:`gcsplan.report.figures.draw_figures`.
        """
        job = {"result": result, "outdir": Path(outdir), "waypoints_latlon": waypoints_latlon,
               "flown_xy_m": flown_xy_m}
        paths: list[Path] | None = None
        if self._job_fd is not None and self._reply_fd is not None and self._pid is not None:
            sent = False
            with contextlib.suppress(OSError):  # the drawer is gone: it is reaped below, then we draw here
                sent = _write_all(self._job_fd, pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL),
                                  DRAWER_TIMEOUT_S)
            os.close(self._job_fd)
            self._job_fd = None
            reply = _read_all(self._reply_fd, DRAWER_TIMEOUT_S) if sent else None
            os.close(self._reply_fd)
            self._reply_fd = None
            pid, self._pid = self._pid, None
            if reply is None:  # a drawer that hangs is stopped; its figures are drawn here
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            if child_succeeded(pid) and reply:
                paths = [Path(p) for p in json.loads(reply)]
        if paths is None:
            from gcsplan.report.figures import FIGURE_NAMES, draw_figures

            folder = Path(outdir) / "figures"
            remove_partial(folder, [f"{stem}.png" for stem in FIGURE_NAMES.values()])
            paths = draw_figures(result, outdir, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m)
        return paths

    def close(self) -> None:
        """End the drawer if it is still waiting for a plan (it exits on the closed pipe) and reap it."""
        if self._job_fd is not None:
            os.close(self._job_fd)
            self._job_fd = None
        if self._pid is not None:
            pid, self._pid = self._pid, None
            child_succeeded(pid)
        if self._reply_fd is not None:
            os.close(self._reply_fd)
            self._reply_fd = None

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
