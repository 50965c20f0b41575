"""gcsplan.planner._numba_blas: numba loads without importing scipy.linalg, and BLAS still works after."""

from __future__ import annotations

import json
import subprocess
import sys

CODE = """
import json, sys
from gcsplan.planner._numba_blas import defer_blas_probe
defer_blas_probe()
probe_imported_scipy_linalg = "scipy.linalg" in sys.modules
import numba, numpy as np
from numba.np import arraymath
@numba.njit
def dot(a, b):
    return np.dot(a, b)
value = float(dot(np.array([1.0, 2.0]), np.array([3.0, 4.0])))
import scipy.linalg
print(json.dumps([probe_imported_scipy_linalg, bool(arraymath._HAVE_BLAS), value,
                  "scipy.linalg.cython_blas" in sys.modules]))
"""


def test_probe_skips_scipy_and_leaves_blas_usable() -> None:
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    skipped, have_blas, value, blas_loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert skipped is False, "the probe imported scipy.linalg"
    assert have_blas is False  # numba's own answer, used only by np.correlate/np.convolve
    assert value == 11.0  # np.dot in a kernel still compiles: numba imports BLAS on use
    assert blas_loaded is True
