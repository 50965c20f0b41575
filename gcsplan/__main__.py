"""``python -m gcsplan`` and the ``gcsplan`` console script."""

from __future__ import annotations

import sys

from gcsplan.planner._numba_blas import skip_cffi_support
from gcsplan.process import freeze_heap, pause_collection


def console() -> int:
    """Run the ``gcsplan`` command line (``sys.argv``) with the process's garbage-collector policy.

    The collector is off for the command and the heap is frozen before exit (see :mod:`gcsplan.process`;
    long-running commands turn it back on once started). :func:`gcsplan.cli.main` itself, called from
    Python, leaves the collector alone.
    """
    pause_collection()
    skip_cffi_support()  # numba without cffi/pycparser (gcsplan.planner._numba_blas)
    from gcsplan.cli import main

    try:
        return main()
    finally:
        freeze_heap()


if __name__ == "__main__":
    sys.exit(console())
