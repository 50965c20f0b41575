"""Commands import matplotlib, MAVSDK and pymavlink only when they need them (start-up time)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
HEAVY = ("matplotlib", "mavsdk", "pymavlink", "grpc", "asyncio", "fastkml", "shapely", "scipy.linalg", "numba")


def _imported_after(argv: list[str]) -> set[str]:
    code = (
        "import json, sys\n"
        f"sys.argv = ['gcsplan', *{argv!r}]\n"
        "from gcsplan.__main__ import console\n"  # the command as run: the console owns its process
        "rc = console()\n"
        f"print(json.dumps([rc, sorted(m for m in {HEAVY!r} if m in sys.modules)]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    rc, mods = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rc == 0, proc.stderr
    return set(mods)


def test_import_of_the_cli_is_light():
    proc = subprocess.run([sys.executable, "-c", f"import sys, gcsplan.cli; print([m for m in {HEAVY!r} "
                           "if m in sys.modules])"], cwd=REPO, capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def test_validate_imports_no_figure_or_vehicle_library_and_no_numba():
    assert _imported_after(["validate", str(REPO / "missions" / "paper-nfz.yaml")]) == set()
    assert _imported_after(["validate", str(REPO / "missions" / "uav-polygons.yaml")]) <= {"shapely"}


@pytest.mark.parametrize("figures", [False, True])
def test_plan_imports_matplotlib_only_for_figures(tmp_path: Path, figures: bool):
    argv = ["-q", "plan", str(REPO / "missions" / "paper-nfz.yaml"), "-o", str(tmp_path)]
    mods = _imported_after(argv if figures else [*argv, "--no-figures"])
    assert "mavsdk" not in mods and "grpc" not in mods, "planning never loads the upload library"
    if not figures:
        assert "matplotlib" not in mods
    else:  # figures are drawn by a forked drawer on Linux with two cores (the subprocess runs no thread)
        drawer = sys.platform.startswith("linux") and len(os.sched_getaffinity(0)) >= 2
        assert ("matplotlib" in mods) is not drawer
        assert len(list((tmp_path / "figures").glob("fig*.png"))) == 5
    # MAVLink enum values are plain ints (tests/test_mavlink_definitions.py checks them against pymavlink),
    # the zone-file readers (fastkml, shapely) load only with zone files, and numba's BLAS probe does not
    # import SciPy
    assert {"pymavlink", "fastkml", "shapely", "scipy.linalg"}.isdisjoint(mods)
    assert "numba" in mods  # the planner's kernels (a check that this test sees what a command loads)


def _run(code: str) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    out: list[str] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


_LOADED = "print(json.dumps(sorted(m for m in ('numba', 'shapely', 'pyproj', 'scipy') if m in sys.modules)))\n"


def test_import_of_the_mission_package_loads_no_numba():
    """``import gcsplan.mission`` loads no numba (``gcsplan/__init__`` is lazy; the mission package imports no
    compiled code: its own side is the test below, ``gcsplan validate`` is tested above)."""
    assert "numba" not in _run("import json, sys\nimport gcsplan.mission\n" + _LOADED)


def test_the_mission_package_itself_imports_no_numba():
    """Every module of ``gcsplan.mission`` loads without numba, polygons and zone files included; shapely and
    pyproj load only for the missions that need them. ``gcsplan/__init__`` is bypassed (a bare package)."""
    bare = ("import json, sys, types\n"
            "pkg = types.ModuleType('gcsplan'); pkg.__path__ = ['gcsplan']; sys.modules['gcsplan'] = pkg\n")
    plain = _run(bare + "import gcsplan.mission\n"
                 "gcsplan.mission.load_mission('missions/paper-nfz.yaml')\n" + _LOADED)
    assert plain == []
    polygons = _run(bare + "import gcsplan.mission\n"
                    "m = gcsplan.mission.load_mission('missions/uav-polygons.yaml')\n"
                    "assert m.polygons\n" + _LOADED)
    assert polygons == ["shapely"]
    everything = _run(bare + "import gcsplan.mission, gcsplan.mission.qgc_repair, gcsplan.mission.zone_files.read\n"
                      "from gcsplan.mission.zone_files import arcs\n"
                      "assert arcs.destination(47.0, 8.0, 90.0, 100.0)[0] < 47.0\n"
                      "m = gcsplan.mission.load_mission('missions/uav-route.yaml')\n"
                      "assert m.polygons and m.zone_files\n" + _LOADED)
    assert "numba" not in everything and "pyproj" in everything
