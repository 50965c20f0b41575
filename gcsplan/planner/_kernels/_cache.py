"""The ``jit`` decorator of the kernels: numba nopython, with a cache keyed on the whole package.

numba's own ``cache=True`` keys a cached function on the source of the file that defines it (and its
own bytecode). A kernel that calls a kernel of another file inlines that callee's compiled code, so
after an edit of the callee it would keep loading a stale copy. Here every cached kernel of this
package is keyed on a hash of the source of *all* the package's modules: any edit anywhere in
``gcsplan.planner._kernels`` invalidates every cached entry, and nothing else changes. The cache
directory is the one numba would choose (``__pycache__`` next to the file, ``NUMBA_CACHE_DIR``, ...);
numba's global behaviour, and so the caching of the user's own functions, is untouched: only the
dispatchers made by :func:`jit` get the package-keyed cache.

That cache is built on numba's private ``numba.core.caching``. Every use of it is guarded: a numba that
renamed or changed it gives the kernels numba's own ``cache=True`` (no warning, no error), so a numba
release can cost a stale-cache guarantee but never a command.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])

PACKAGE_DIR = Path(__file__).resolve().parent


def package_source_hash(directory: Path = PACKAGE_DIR) -> str:
    """SHA-256 of the names and contents of every ``.py`` file of the package, in name order."""
    h = hashlib.sha256()
    for path in sorted(directory.glob("*.py")):
        h.update(path.name.encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


#: the stamp of every cached kernel of this package
SOURCE_HASH = package_source_hash()


def _package_cache_class() -> Any:
    """numba's ``FunctionCache`` with the package hash in its source stamp; None when numba's private caching
    API (``numba.core.caching``: ``CompileResultCacheImpl``, ``FunctionCache``, the ``_locator`` of an
    implementation) is not the one this was written for. numba has no public API for a cache key, and a
    numba release may rename these: the kernels then use numba's own ``cache=True`` (see :func:`jit`).
    """
    try:
        from numba.core.caching import CompileResultCacheImpl, FunctionCache
    except ImportError:  # numba moved or renamed its caching module or classes
        return None

    class _PackageStampLocator:
        """numba's own locator for the function, with the package hash added to its source stamp."""

        def __init__(self, inner: Any) -> None:
            self._inner = inner
            self._py_file = getattr(inner, "_py_file", "")

        def __getattr__(self, name: str) -> Any:  # whatever else a numba release asks of a locator
            if name == "_inner":
                raise AttributeError(name)
            return getattr(self._inner, name)

        def ensure_cache_path(self) -> None:
            self._inner.ensure_cache_path()

        def get_cache_path(self) -> str:
            return str(self._inner.get_cache_path())

        def get_source_stamp(self) -> object:
            return (self._inner.get_source_stamp(), SOURCE_HASH)

        def get_disambiguator(self) -> str:
            return str(self._inner.get_disambiguator())

    class _PackageCacheImpl(CompileResultCacheImpl):  # type: ignore[misc]
        def __init__(self, py_func: Callable[..., Any]) -> None:
            super().__init__(py_func)  # type: ignore[no-untyped-call]
            if "_locator" not in vars(self):  # numba keeps the locator elsewhere now: not this numba
                raise TypeError("numba's cache implementation has no _locator")
            self._locator = _PackageStampLocator(self._locator)

    class _PackageCache(FunctionCache):  # type: ignore[misc]
        _impl_class = _PackageCacheImpl

    return _PackageCache


#: the package-keyed cache class, or None when this numba's private caching API is not the known one
_PackageCache: Any = _package_cache_class()


def _package_cached(dispatcher: Any) -> bool:
    """Give ``dispatcher`` the package-keyed cache; False when this numba does not take it."""
    if _PackageCache is None or not hasattr(dispatcher, "_cache"):
        return False
    try:
        cache = _PackageCache(dispatcher.py_func)
    except Exception:  # a numba whose cache internals changed (signature, attributes): its own cache instead
        return False
    dispatcher._cache = cache
    return True


def jit(fn: F) -> F:
    """``numba.njit(fastmath=False, nogil=True)`` with the package-keyed on-disk cache.

    Where numba's private caching API is not the known one (:func:`_package_cache_class`), numba's own
    ``cache=True``: keyed on the kernel's file only, but every kernel still compiles, caches and runs.
    """
    dispatcher = numba.njit(fastmath=False, nogil=True)(fn)
    if _package_cached(dispatcher):
        return cast(F, dispatcher)
    return cast(F, numba.njit(fastmath=False, nogil=True, cache=True)(fn))
