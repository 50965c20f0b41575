"""The kernels' on-disk cache cannot go stale when a kernel of another file changes.

numba's own ``cache=True`` keys a cached function on its defining file only, so a caller would keep
the compiled copy of a callee it inlined after the callee's file changed. ``_kernels._cache.jit``
keys every kernel on the source of the whole package; this test edits a callee in a temporary copy
of the package and checks that its caller, in another file, sees the edit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import gcsplan.planner._kernels as kernels_pkg

# segment_is_free (collision.py) inlines segment_point_distance (geometry.py)
PROBE = """
import numpy as np
from gcsplan.planner._kernels import collision
# a diagonal line 4.2 m from a 1 m zone that lies inside the line's bounding box
free = collision.segment_is_free(-10.0, -10.0, np.pi / 4, 0.0, 20.0, np.array([3.0]), np.array([-3.0]), np.ones(1),
                                 np.array([-100.0, 100.0, -100.0, 100.0]))
st = collision.segment_is_free.stats
print(bool(free), sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def _run(root: Path) -> tuple[str, int, int]:
    env = dict(os.environ, PYTHONPATH=str(root), NUMBA_CACHE_DIR=str(root / "numba-cache"))
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=root, env=env, capture_output=True, text=True,
                         check=True, timeout=300).stdout.split()
    return out[0], int(out[1]), int(out[2])


def test_editing_a_callee_in_another_file_invalidates_the_cached_caller(tmp_path: Path) -> None:
    pkg = tmp_path / "gcsplan" / "planner"
    pkg.mkdir(parents=True)
    (tmp_path / "gcsplan" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    shutil.copytree(Path(kernels_pkg.__file__).parent, pkg / "_kernels", ignore=shutil.ignore_patterns("__pycache__"))

    assert _run(tmp_path) == ("True", 0, 1)  # compiled and saved
    assert _run(tmp_path) == ("True", 1, 0)  # loaded from the cache

    geometry = pkg / "_kernels" / "geometry.py"
    src = geometry.read_text()
    line = "        return math.sqrt(ex * ex + ey * ey)\n"
    assert src.count(line) == 1
    geometry.write_text(src.replace(line, "        return 0.0 * math.sqrt(ex * ex + ey * ey)\n"))
    # the line now "touches" the zone: a stale cached caller would still say free
    assert _run(tmp_path) == ("False", 0, 1)
