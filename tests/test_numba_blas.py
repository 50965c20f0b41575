"""gcsplan.planner._numba_blas: the console loads numba without scipy.linalg; a library import masks nothing."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: after the probe (console or library), numba's BLAS answer, np.dot in a kernel, and what is in sys.modules
CODE = """
import json, sys
{claim}
from gcsplan.planner._numba_blas import defer_blas_probe
import gcsplan.planner.search
defer_blas_probe()
probe_imported_scipy_linalg = "scipy.linalg" in sys.modules
masked = sorted(name for name, module in sys.modules.items() if module is None)
import numba, numpy as np
from numba.np import arraymath
@numba.njit
def dot(a, b):
    return np.dot(a, b)
value = float(dot(np.array([1.0, 2.0]), np.array([3.0, 4.0])))
import scipy.linalg
print(json.dumps([probe_imported_scipy_linalg, bool(arraymath._HAVE_BLAS), value,
                  "scipy.linalg.cython_blas" in sys.modules, masked]))
"""


def _run(claim: str) -> list[object]:
    pytest.importorskip("scipy")
    out = subprocess.run([sys.executable, "-c", CODE.format(claim=claim)], capture_output=True, text=True,
                         check=True, timeout=300)
    result: list[object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def test_the_console_skips_scipy_and_leaves_blas_usable() -> None:
    skipped, have_blas, value, blas_loaded, masked = _run("import gcsplan.process; gcsplan.process.claim_process()")
    assert skipped is False, "the probe imported scipy.linalg"
    assert have_blas is False  # numba's own answer, used only by np.correlate/np.convolve
    assert value == 11.0  # np.dot in a kernel still compiles: numba imports BLAS on use
    assert blas_loaded is True
    assert masked == [], "no mask is left in sys.modules"


def test_a_library_import_leaves_numbas_blas_probe_alone() -> None:
    _, have_blas, value, blas_loaded, masked = _run("")
    assert have_blas is True, "numba found SciPy's BLAS as it does without gcsplan"
    assert value == 11.0 and blas_loaded is True
    assert masked == [], "a library import masks no module"


def test_a_renamed_numba_module_skips_nothing_and_breaks_nothing() -> None:
    from gcsplan.planner._numba_blas import import_masking

    masked = "gcsplan_test_masked_module"
    import_masking("numba.np.module_a_numba_release_renamed", masked)  # no ImportError
    assert masked not in sys.modules, "the mask is removed"
