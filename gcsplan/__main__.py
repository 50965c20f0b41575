"""``python -m gcsplan`` and the ``gcsplan`` console script."""

from __future__ import annotations

import sys

from gcsplan.process import claim_process, freeze_heap, pause_collection


def console() -> int:
    """Run the ``gcsplan`` command line (``sys.argv``) with the process's garbage-collector policy.

    The console owns its process, so it may change what a library import must not
    (:func:`gcsplan.process.claim_process`): the collector is off for the command and the heap is frozen
    before exit (see :mod:`gcsplan.process`; long-running commands turn it back on once started), and
    numba loads without its SciPy BLAS and CFFI probes (:mod:`gcsplan.planner._numba_blas`).
    :func:`gcsplan.cli.main` itself, called from Python, changes none of this.
    """
    claim_process()
    pause_collection()
    from gcsplan.cli import main

    try:
        return main()
    finally:
        freeze_heap()


if __name__ == "__main__":
    sys.exit(console())
