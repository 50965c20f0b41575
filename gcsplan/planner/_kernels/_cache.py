"""The ``jit`` decorator of the kernels: numba nopython, with a cache keyed on the whole package.

numba's own ``cache=True`` keys a cached function on the source of the file that defines it (and its
own bytecode). A kernel that calls a kernel of another file inlines that callee's compiled code, so
after an edit of the callee it would keep loading a stale copy. Here every cached kernel of this
package is keyed on a hash of the source of *all* the package's modules: any edit anywhere in
``gcsplan.planner._kernels`` invalidates every cached entry, and nothing else changes. The cache
directory is the one numba would choose (``__pycache__`` next to the file, ``NUMBA_CACHE_DIR``, ...);
numba's global behaviour, and so the caching of the user's own functions, is untouched: only the
dispatchers made by :func:`jit` get the package-keyed cache.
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

try:
    from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator
except ImportError:  # pragma: no cover - a numba without these internals: compile in every process
    _PackageCache: Any = None
else:

    class _PackageStampLocator(_CacheLocator):  # type: ignore[misc]
        """numba's own locator for the function, with the package hash added to its source stamp."""

        def __init__(self, inner: Any) -> None:
            self._inner = inner
            self._py_file = getattr(inner, "_py_file", "")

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
            self._locator = _PackageStampLocator(self._locator)

    class _PackageCache(FunctionCache):  # type: ignore[no-redef,misc]
        _impl_class = _PackageCacheImpl


def jit(fn: F) -> F:
    """``numba.njit(fastmath=False, nogil=True)`` with the package-keyed on-disk cache."""
    dispatcher = numba.njit(fastmath=False, nogil=True)(fn)
    if _PackageCache is not None:
        dispatcher._cache = _PackageCache(dispatcher.py_func)  # type: ignore[attr-defined]
    return cast(F, dispatcher)
