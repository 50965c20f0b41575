"""Progress on stderr for long work: a running search, and an upload.

Both draw a single line that is rewritten in place with ``\\r`` and cut to the terminal width, and
both are silent unless :func:`progress_enabled` says so (stderr is a terminal and ``--quiet`` was
not given), so logs and pipes never see control characters.

- :func:`search_progress` yields the :class:`~gcsplan.planner.search.SearchProgress` to hand to
  :func:`gcsplan.app.pipeline.plan`. A background thread shows expansions, generated nodes, OPEN size
  and the current best f, but only once the search has run for ``delay_s`` (1 s), so quick plans
  print nothing. The compiled search releases the GIL, so the thread keeps drawing while it runs.
- :func:`run_with_search_progress` also runs the work in a worker thread so that Ctrl-C reaches
  the main thread at once: it cancels the search, which then returns a ``cancelled`` result
  (with its trace) instead of the process hanging until the search ends.
- :class:`UploadProgress` is a callback ``(items_sent, items_total)`` drawing a bar.

Examples
--------
>>> import io
>>> bar = UploadProgress(enabled=True, stream=io.StringIO())
>>> bar(3, 12)
>>> bar.stream.getvalue().strip()
'upload [#####---------------]    3/12 items  25%'
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import TextIO, TypeVar

from gcsplan.planner.problem import SearchProgress
from gcsplan.units import LengthScale

__all__ = [
    "ProgressLine",
    "UploadProgress",
    "format_search_line",
    "progress_enabled",
    "run_with_search_progress",
    "search_progress",
]

T = TypeVar("T")

#: a search shows progress only after running this long (seconds)
DEFAULT_DELAY_S = 1.0
#: redraw interval of the search line (seconds)
DEFAULT_INTERVAL_S = 0.2


def _stderr() -> TextIO:
    return sys.stderr


def progress_enabled(quiet: bool, stream: TextIO | None = None) -> bool:
    """True when progress should be drawn: not ``quiet`` and ``stream`` (default stderr) is a terminal.

    Parameters
    ----------
    quiet : bool
        The ``--quiet`` flag.
    stream : TextIO, optional
        Where progress would go; default :data:`sys.stderr`.
    """
    if quiet:
        return False
    s = stream if stream is not None else _stderr()
    try:
        return bool(s.isatty())
    except (AttributeError, ValueError):  # closed or not a real stream
        return False


class ProgressLine:
    """One status line rewritten in place (``\\r``), cut to the terminal width; thread-safe.

    Parameters
    ----------
    stream : TextIO
        Where to draw (a terminal).
    """

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self._shown = 0
        self._lock = threading.Lock()

    @staticmethod
    def _width() -> int:
        return max(20, shutil.get_terminal_size((100, 24)).columns - 1)

    def show(self, text: str) -> None:
        """Replace the line with ``text``."""
        text = text[: self._width()]
        with self._lock:
            pad = " " * max(0, self._shown - len(text))
            self.stream.write("\r" + text + pad)
            self.stream.flush()
            self._shown = len(text)

    def clear(self) -> None:
        """Erase the line (the cursor returns to its start)."""
        with self._lock:
            if self._shown:
                self.stream.write("\r" + " " * self._shown + "\r")
                self.stream.flush()
                self._shown = 0

    def finish(self, text: str | None = None) -> None:
        """Leave ``text`` (or the current line) on screen and move to the next line."""
        if text is not None:
            self.show(text)
        with self._lock:
            if self._shown:
                self.stream.write("\n")
                self.stream.flush()
                self._shown = 0


def format_search_line(progress: SearchProgress, elapsed_s: float, *, scale: LengthScale | None = None,
                       node_limit: int | None = None) -> str:
    """The text of the search line.

    Examples
    --------
    >>> p = SearchProgress()
    >>> format_search_line(p, 2.0, node_limit=500_000)
    'searching: 0 expanded, 0 / 500,000 generated, OPEN 0, best f -, 2.0 s (Ctrl-C stops)'
    """
    f = progress.best_f_m
    f_text = "-" if f <= 0.0 else (scale.fmt(f) if scale is not None else f"{f:.1f} m")
    limit = f" / {node_limit:,}" if node_limit else ""
    return (f"searching: {progress.expanded:,} expanded, {progress.generated:,}{limit} generated, "
            f"OPEN {progress.open_size:,}, best f {f_text}, {elapsed_s:.1f} s (Ctrl-C stops)")


@contextlib.contextmanager
def search_progress(
    enabled: bool,
    *,
    stream: TextIO | None = None,
    scale: LengthScale | None = None,
    node_limit: int | None = None,
    delay_s: float = DEFAULT_DELAY_S,
    interval_s: float = DEFAULT_INTERVAL_S,
) -> Iterator[SearchProgress]:
    """A :class:`SearchProgress` for a search, displayed on ``stream`` while the block runs.

    Nothing is drawn when ``enabled`` is False or the block ends within ``delay_s``. The line is
    erased when the block ends, so a summary printed afterwards starts on a clean line.

    Parameters
    ----------
    enabled : bool
        Usually :func:`progress_enabled` of the ``--quiet`` flag.
    stream : TextIO, optional
        Where to draw; default :data:`sys.stderr`.
    scale : LengthScale, optional
        Display unit of f (:func:`gcsplan.report.length_scale`); default metres.
    node_limit : int, optional
        Shown next to the generated count.
    delay_s, interval_s : float
        Seconds before the first draw and between redraws, > 0.

    Examples
    --------
    >>> with search_progress(False) as p:
    ...     p.expanded
    0
    """
    progress = SearchProgress()
    if not enabled:
        yield progress
        return
    line = ProgressLine(stream if stream is not None else _stderr())
    stop = threading.Event()
    t0 = time.perf_counter()

    def draw() -> None:
        if stop.wait(delay_s):
            return
        while True:
            line.show(format_search_line(progress, time.perf_counter() - t0, scale=scale, node_limit=node_limit))
            if stop.wait(interval_s):
                return

    thread = threading.Thread(target=draw, name="gcsplan-search-progress", daemon=True)
    thread.start()
    try:
        yield progress
    finally:
        stop.set()
        thread.join()
        line.clear()


def run_with_search_progress(
    work: Callable[[SearchProgress], T],
    *,
    enabled: bool,
    stream: TextIO | None = None,
    scale: LengthScale | None = None,
    node_limit: int | None = None,
    delay_s: float = DEFAULT_DELAY_S,
    interval_s: float = DEFAULT_INTERVAL_S,
) -> T:
    """Run ``work(progress)`` (e.g. ``lambda p: plan(mission, p)``) with progress and Ctrl-C handling.

    The work runs in a worker thread while the calling thread waits, so a first Ctrl-C (SIGINT) is
    seen immediately: it cancels the search through :meth:`SearchProgress.cancel`, and the work's
    own result (a plan with status ``cancelled``) is returned. A second Ctrl-C raises
    :class:`KeyboardInterrupt` without waiting further. Exceptions raised by ``work`` are re-raised.

    Parameters
    ----------
    work : callable
        Called once with the shared :class:`SearchProgress`.
    enabled, stream, scale, node_limit, delay_s, interval_s
        As for :func:`search_progress`.
    """
    box: dict[str, object] = {}
    done = threading.Event()

    with search_progress(enabled, stream=stream, scale=scale, node_limit=node_limit, delay_s=delay_s,
                         interval_s=interval_s) as progress:

        def target() -> None:
            try:
                box["result"] = work(progress)
            except BaseException as exc:  # handed to the caller's thread
                box["error"] = exc
            finally:
                done.set()

        worker = threading.Thread(target=target, name="gcsplan-search", daemon=True)
        worker.start()
        cancelled = False
        while True:
            try:
                if done.wait(0.1):
                    break
            except KeyboardInterrupt:
                if cancelled:
                    raise
                cancelled = True
                progress.cancel()
        worker.join()
    if "error" in box:
        raise box["error"]  # type: ignore[misc]
    return box["result"]  # type: ignore[return-value]


class UploadProgress:
    """An upload progress bar: call it with ``(items_sent, items_total)``; silent when not ``enabled``.

    Use it as the uploader's progress callback, and call :meth:`close` (or use it as a context
    manager) when the upload ends, which moves to a new line.

    Parameters
    ----------
    enabled : bool
        Usually :func:`progress_enabled` of the ``--quiet`` flag.
    stream : TextIO, optional
        Where to draw; default :data:`sys.stderr`.
    label : str
        Text before the bar.
    width : int
        Bar width in characters, >= 5.
    """

    def __init__(self, enabled: bool, *, stream: TextIO | None = None, label: str = "upload", width: int = 20
                 ) -> None:
        self.enabled = enabled
        self.stream = stream if stream is not None else _stderr()
        self.label = label
        self.width = max(5, width)
        self._line = ProgressLine(self.stream)
        self._last: tuple[int, int] | None = None

    def __call__(self, items_sent: int, items_total: int) -> None:
        """Draw the bar for ``items_sent`` of ``items_total`` (redrawn only when they change)."""
        if not self.enabled or (items_sent, items_total) == self._last:
            return
        self._last = (items_sent, items_total)
        total = max(items_total, 0)
        sent = min(max(items_sent, 0), total) if total else max(items_sent, 0)
        frac = sent / total if total else 0.0
        filled = round(frac * self.width)
        digits = len(str(total)) if total else 1
        self._line.show(f"{self.label} [{'#' * filled}{'-' * (self.width - filled)}] "
                        f"{sent:>{max(digits, 4)}}/{total} items {frac * 100:3.0f}%")

    def close(self) -> None:
        """End the bar's line (no-op when nothing was drawn)."""
        if self.enabled:
            self._line.finish()

    def __enter__(self) -> UploadProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
