"""Deadlines and cancellation of the improvement mode's concurrent kernel calls."""

from __future__ import annotations

import threading
import time

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.problem import SearchProgress


class Channel:
    """Stop flags and counters of one kernel call: ``progress`` (the layout of
    :class:`SearchProgress`, its cancel slot doubling as the stop flag of the paper's kernel) and
    ``control`` (the stop flag of the improvement mode's kernels), raised at ``end``."""

    def __init__(self, end: float) -> None:
        self.end = end
        self.progress = np.zeros(_k.PR_SIZE)
        self.control = np.zeros(_k.CT_SIZE)

    def stop(self) -> None:
        self.progress[_k.PR_CANCEL] = 1.0
        self.control[_k.CT_STOP] = 1.0

    def stopped(self) -> bool:
        """True once the deadline passed or the caller cancelled."""
        if time.perf_counter() >= self.end:
            self.stop()
        return bool(self.control[_k.CT_STOP] != 0.0)


class Budget:
    """Deadlines and cancellation for concurrent kernel calls, mirrored to the caller's progress.

    A helper thread (the kernels release the GIL) raises each channel's stop flags at its deadline
    or when the caller cancels, and copies the summed counters to the caller's progress array.
    """

    def __init__(self, user: SearchProgress | None, t0: float, total_s: float) -> None:
        self.user = user
        self.t0 = t0
        self.total_s = total_s
        self.channels: list[Channel] = []
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name="gcsplan-budget", daemon=True)

    def __enter__(self) -> Budget:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._done.set()
        self._thread.join()
        self._mirror()

    @property
    def cancelled(self) -> bool:
        """True when the caller asked to stop."""
        return self.user is not None and self.user.array[_k.PR_CANCEL] != 0.0

    def channel(self, share: float) -> Channel:
        """A new channel whose deadline is ``share`` of the budget after the start."""
        ch = Channel(self.t0 + share * self.total_s)
        with self._lock:
            self.channels.append(ch)
        if self.cancelled:
            ch.stop()
        return ch

    def _mirror(self) -> None:
        if self.user is None:
            return
        a = self.user.array
        with self._lock:
            chans = list(self.channels)
        a[_k.PR_EXPANDED] = sum(c.progress[_k.PR_EXPANDED] for c in chans)
        a[_k.PR_GENERATED] = sum(c.progress[_k.PR_GENERATED] for c in chans)
        if chans:
            a[_k.PR_OPEN] = chans[-1].progress[_k.PR_OPEN]
            a[_k.PR_BEST_F] = chans[-1].progress[_k.PR_BEST_F]

    def _run(self) -> None:
        while not self._done.wait(0.001):
            now = time.perf_counter()
            cancel = self.cancelled
            with self._lock:
                chans = list(self.channels)
            for c in chans:
                if cancel or now >= c.end:
                    c.stop()
            self._mirror()
