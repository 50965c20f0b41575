"""``python -m gcsplan`` and the ``gcsplan`` console script."""

from __future__ import annotations

import sys

from gcsplan.process import freeze_heap, pause_collection


def without_numba_cffi_support() -> None:
    """Import numba's CFFI typing support with ``cffi`` masked, so it is off for this process.

    numba's first compile or cache load installs its typing registries, among them CFFI support,
    which builds a ``cffi.FFI()`` and so imports cffi and pycparser (about 30 ms) when cffi is
    installed (often, for ``cryptography``). No kernel of gcsplan calls a CFFI function, and the
    console process runs nothing else, so the command does without it; ``cffi`` itself still imports
    normally afterwards. Library use of gcsplan never does this.
    """
    if "numba.core.typing.cffi_utils" in sys.modules or "cffi" in sys.modules:
        return
    sys.modules["cffi"] = None  # type: ignore[assignment]  # an import of it raises ImportError
    try:
        import numba.core.typing.cffi_utils  # noqa: F401
    finally:
        del sys.modules["cffi"]


def console() -> int:
    """Run the ``gcsplan`` command line (``sys.argv``) with the process's garbage-collector policy.

    The collector is off for the command and the heap is frozen before exit (see :mod:`gcsplan.process`;
    long-running commands turn it back on once started). :func:`gcsplan.cli.main` itself, called from
    Python, leaves the collector alone.
    """
    pause_collection()
    without_numba_cffi_support()
    from gcsplan.cli import main

    try:
        return main()
    finally:
        freeze_heap()


if __name__ == "__main__":
    sys.exit(console())
