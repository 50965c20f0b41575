"""The kernels' on-disk cache cannot go stale when a kernel of another file changes, and it holds the kernels
that take named records.

numba's own ``cache=True`` keys a cached function on its defining file only, so a caller would keep
the compiled copy of a callee it inlined after the callee's file changed. ``_kernels._cache.jit``
keys every kernel on the source of the whole package; this test edits a callee in a temporary copy
of the package and checks that its caller, in another file, sees the edit. The flight model's,
pre-compensation's and resampler's kernels take and return :class:`typing.NamedTuple` records: a second
process loads every one of them from the cache (nopython signatures of the records, nothing compiled).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import gcsplan.planner._kernels as kernels_pkg

REPO = Path(__file__).resolve().parents[1]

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



#: numba's private caching API as a numba release might change it, then the PROBE kernel
RENAMED = {
    # the module is gone: `from numba.core.caching import ...` raises ImportError in gcsplan's _cache
    "module": """
import sys, numba, numba.core.caching
real, sys.modules["numba.core.caching"] = sys.modules["numba.core.caching"], None
import gcsplan.planner._kernels._cache
sys.modules["numba.core.caching"] = real  # numba itself keeps its copy
""",
    # a class is renamed
    "class": """
import numba, numba.core.caching
del numba.core.caching.CompileResultCacheImpl
""",
    # the cache implementation keeps its locator under another name
    "attribute": """
import numba.core.caching as caching
init = caching.CacheImpl.__init__
def renamed(self, py_func):
    init(self, py_func)
    self._where = self.__dict__.pop("_locator")
caching.CacheImpl.__init__ = renamed
caching.CacheImpl.locator = property(lambda self: vars(self).get("_where", vars(self).get("_locator")))
""",
}


@pytest.mark.parametrize("change", sorted(RENAMED))
def test_a_renamed_private_numba_api_falls_back_to_numbas_own_cache(tmp_path: Path, change: str) -> None:
    code = ("import warnings\n" + RENAMED[change] + "warnings.simplefilter('error')\n" + PROBE
            + "from gcsplan.planner._kernels import _cache\n"
            + "print(_cache._PackageCache is None, collision.segment_is_free._cache.__class__.__name__)\n")
    env = dict(os.environ, PYTHONPATH=str(Path(kernels_pkg.__file__).parents[3]),
               NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    env.pop("NUMBA_DISABLE_JIT", None)

    def run() -> list[str]:
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == "", "the fallback warns of nothing"
        return proc.stdout.split()

    first = run()
    assert first[:3] == ["True", "0", "1"], "compiled and saved by numba's own cache=True"
    assert first[4] == "FunctionCache", "numba's own cache, not the package-keyed one"
    assert first[3] == ("True" if change in ("module", "class") else "False")
    assert run()[:3] == ["True", "1", "0"], "loaded from numba's own cache"
RECORD_PROBE = """
import numpy as np
from numba.core import types
from gcsplan.asflown import precompensate as pc
from gcsplan.flight import _kernels as fk
from gcsplan.flight.model import FlownWaypoint, TrackingModel, simulate
from gcsplan.polygon_geometry import CheckedShape, PolygonSet, SlackWindow, polygons_clear
from gcsplan.waypoints._kernels import SampledPath, simplify_check

fl = simulate([FlownWaypoint(x_m=500.0, y_m=0.0), FlownWaypoint(x_m=900.0, y_m=300.0)], start_xy_yaw=(0.0, 0.0, 0.0),
              model=TrackingModel(), loiter=None, path_length_m=1000.0)
s = np.arange(0.0, 1000.0, 5.0)
frame = fk.PathFrame(x_m=s.copy(), y_m=np.zeros_like(s), nx=np.zeros_like(s), ny=np.ones_like(s))
proj = fk.project_track(fl.track_xy_m[:, 0].copy(), fl.track_xy_m[:, 1].copy(), frame, 10, 40)
need = fk.violations(proj, np.full(s.size, -20.0), np.full(s.size, 20.0), 0.0)
stations = fk.Stations(station_m=np.array([500.0, 900.0]), movable=np.ones(2, np.bool_))
out = fk.assign(need.left_m, s, stations, 50.0, 50.0)
slack = np.full((s.size, 2), 100.0)
shape = CheckedShape(leg=True, ax_m=0.0, ay_m=0.0, bx_m=995.0, by_m=0.0, px_m=np.zeros(0), py_m=np.zeros(0),
                     leg_fractions=np.linspace(0.0, 1.0, 9))
window = SlackWindow(slack_m=slack, lo=0, hi=s.size, margin_m=50.0, keep=0.5)
dev = simplify_check(shape, window, SampledPath(x_m=frame.x_m, y_m=frame.y_m, tolerance_m=5.0, near_m=7.5),
                     np.array([[400.0, 500.0, 100.0]]))
square = np.array([[400.0, -600.0], [600.0, -600.0], [600.0, -400.0], [400.0, -400.0]])
ok = polygons_clear(PolygonSet(vertices=square, starts=np.array([0, 4]), boxes=np.array([[400.0, 600.0, -600.0, -400.0,
                    np.inf]]), first_column=1), shape, window)
kernels = (fk.fly_kernel, fk.project_track, fk.violations, fk.assign, simplify_check, polygons_clear)
hits = sum(sum(k.stats.cache_hits.values()) for k in kernels)
misses = sum(sum(k.stats.cache_misses.values()) for k in kernels)
# the records each kernel takes (arguments) and returns, as numba typed them
named = [sum(isinstance(t, types.BaseNamedTuple) for t in (*sig.args, sig.return_type))
         for k in kernels for sig in k.nopython_signatures]
print(fl.goal_index > 0, int(need.left_m.max() == 0.0), round(dev, 6), bool(ok), ",".join(map(str, named)), hits,
      misses)
"""


def test_record_kernels_load_from_the_cache(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO), NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    env.pop("NUMBA_DISABLE_JIT", None)

    def run() -> list[str]:
        return subprocess.run([sys.executable, "-c", RECORD_PROBE], cwd=REPO, env=env, capture_output=True, text=True,
                              check=True, timeout=600).stdout.split()

    first = run()
    second = run()
    # the same answers (the leg deviates 0 from the straight samples and passes 100 m from the circle and the
    # square; the flight reaches its goal and stays within +-20 m of the x axis); compiled, then loaded
    assert first[:5] == second[:5] == ["True", "1", "0.0", "True", "4,2,2,1,3,3"]
    assert (int(first[5]), int(first[6])) == (0, 6)
    assert (int(second[5]), int(second[6])) == (6, 0)
