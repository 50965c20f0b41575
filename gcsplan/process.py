"""The garbage-collector policy of a ``gcsplan`` process: start-up makes objects that live to the end.

Importing gcsplan and loading its numba kernels makes about 120 000 objects that live as long as the
process (numba's type registries and dispatchers, numpy, pyproj). CPython's cyclic collector walks them
again and again while they are made, and once more at exit, and finds nothing to free: one plan leaves
about 70 objects of cyclic garbage, everything else is freed by reference counting. That walking is about
a quarter of the CPU time of a whole ``gcsplan plan`` of the paper mission.

- A library import changes nothing here: ``import gcsplan`` is lazy and leaves the collector alone.
  :func:`collection_paused` keeps the collector off while a block runs (the figures use it), then puts
  it back as it was: library use sees no difference.
- The console entry point (:func:`gcsplan.__main__.console`), which owns its process, says so
  (:func:`claim_process`), turns the collector off for the whole command and :func:`freeze_heap` at the
  end, so the interpreter's last collections at exit skip what is there. Only in such a process does
  :mod:`gcsplan.planner._numba_blas` leave numba's start-up probes out.
- A command that runs long (a batch, an upload, a flight, the simulated vehicle) calls
  :func:`resume_collection` once it has started: what start-up made is frozen (never walked again) and
  the collector is back on for what the command makes. It does nothing when the collector is on, so
  library calls of those commands are not affected.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

_claimed = False


def claim_process() -> None:
    """Say that the ``gcsplan`` console entry point owns this process (it may then change process-wide state)."""
    global _claimed
    _claimed = True


def process_claimed() -> bool:
    """True in a process run by the console entry point (:func:`claim_process`); False for library use."""
    return _claimed


@contextlib.contextmanager
def collection_paused() -> Iterator[None]:
    """Keep the cyclic garbage collector off inside the block; afterwards, as it was before."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


def pause_collection() -> None:
    """Turn the cyclic garbage collector off (the console entry point, for a whole command)."""
    gc.disable()


def resume_collection() -> None:
    """Freeze what is alive now and turn the collector back on, when something turned it off.

    For commands that run long: start-up's objects are never walked again, what the command makes is
    collected as usual. Does nothing when the collector is on (library use).
    """
    if gc.isenabled():
        return
    gc.freeze()
    gc.enable()


def freeze_heap() -> None:
    """Move every object alive now out of the collector's reach (at the end of a command, before exit)."""
    gc.freeze()
