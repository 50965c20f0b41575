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
"""

from __future__ import annotations

import sys

_BLAS = "scipy.linalg.cython_blas"


def defer_blas_probe() -> None:
    """Import ``numba.np.arraymath`` without importing SciPy (see the module docstring)."""
    if "numba.np.arraymath" in sys.modules or _BLAS in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules[_BLAS] = None  # type: ignore[assignment]  # an import of it raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules[_BLAS]
