"""numba without the 0.4 s SciPy import it does only to find out whether BLAS is there.

The first time numba loads or compiles any function in a process, it imports ``numba.np.arraymath``,
which calls ``numba.np.linalg.ensure_blas()`` once at import: that imports ``scipy.linalg.cython_blas``
and so all of ``scipy.linalg`` (about 0.4 s, as long as ``import gcsplan.cli`` itself). Its answer is
kept in ``arraymath._HAVE_BLAS`` and used for one thing only: whether ``np.dot``-style inner products
inside ``np.correlate``/``np.convolve`` call BLAS or a plain loop. No kernel of gcsplan uses those (or
any BLAS call: no ``np.dot``, ``@`` or ``np.linalg``).

:func:`defer_blas_probe` imports ``numba.np.arraymath`` with ``scipy.linalg.cython_blas`` masked, so the
probe says "no BLAS" without importing SciPy; the mask is removed right after, so SciPy (and numba's
real linear algebra, which calls ``ensure_blas`` again when a function uses it) works normally in
the rest of the process. If SciPy or numba's arraymath is already imported, it does nothing.
:func:`skip_cffi_support` uses the same mask (:func:`import_masking`) for numba's CFFI support.

Both change numba for the whole process (``np.correlate`` without BLAS, no CFFI typing), so they act
only in a process the console entry point owns (:func:`gcsplan.process.claim_process`): a library
import of gcsplan masks nothing, and numba probes BLAS and CFFI as it always does.
"""

from __future__ import annotations

import importlib
import sys

from gcsplan.process import process_claimed

_BLAS = "scipy.linalg.cython_blas"


def import_masking(module: str, masked: str) -> None:
    """Import ``module`` while an import of ``masked`` raises ImportError; afterwards ``masked`` imports normally.

    Does nothing when either is imported already (the answer ``module`` keeps is then the real one), nor
    when ``module`` (a private module of numba) cannot be imported so: numba then probes as usual.
    """
    if module in sys.modules or masked in sys.modules:
        return
    sys.modules[masked] = None  # type: ignore[assignment]  # an import of it raises ImportError
    try:
        importlib.import_module(module)
    except ImportError:  # a numba that renamed the module, or needs what is masked: nothing is skipped
        pass
    finally:
        del sys.modules[masked]


def defer_blas_probe() -> None:
    """In the console's process, load numba without its SciPy and CFFI probes (see the module docstring).

    Called before numba's first load (``gcsplan.planner``'s import, the search's warm-up). Does nothing
    for library use (:func:`gcsplan.process.process_claimed` is False) or once numba has loaded.
    """
    if not process_claimed():
        return
    if "scipy.linalg" not in sys.modules:
        import_masking("numba.np.arraymath", _BLAS)
    skip_cffi_support()


def skip_cffi_support() -> None:
    """Import numba's CFFI typing support with ``cffi`` masked, so it is off for this process.

    numba's first compile or cache load installs its typing registries, among them CFFI support,
    which builds a ``cffi.FFI()`` and so imports cffi and pycparser (about 30 ms) when cffi is
    installed (often, for ``cryptography``). No kernel of gcsplan calls a CFFI function. Only
    :func:`defer_blas_probe` calls this, in a process the console entry point owns;
    ``cffi`` itself still imports normally afterwards.
    """
    import_masking("numba.core.typing.cffi_utils", "cffi")
