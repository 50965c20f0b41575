"""The process policy (gcsplan.process): only the console changes the process; a library import changes nothing.

The console turns the collector off for a command, freezes the heap at exit, turns it back on for long
commands, and loads numba without its start-up probes; ``import gcsplan`` and library calls leave the
collector, ``sys.modules`` and numba as they found them.

Each case runs in a fresh interpreter, because the policy is about a whole process and pytest's own
collector state must not leak into (or out of) it.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcsplan.process import collection_paused, resume_collection
from tests.helpers import small_mission, write_mission

REPO = Path(__file__).resolve().parent.parent


def _in_fresh_python(code: str) -> dict[str, object]:
    """Run ``code`` in a fresh interpreter; it prints one JSON object as its last line."""
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True,
                          timeout=300)
    out: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def _console(argv: list[str]) -> str:
    """Code that runs the console entry point on ``argv`` and reports the collector's state after it."""
    return ("import gc, json, sys\n"
            f"sys.argv = ['gcsplan', *{argv!r}]\n"
            "from gcsplan.__main__ import console\n"
            "rc = console()\n"
            "print(json.dumps({'rc': rc, 'enabled': gc.isenabled(), 'frozen': gc.get_freeze_count(),\n"
            "                  'pycparser': 'pycparser' in sys.modules}))\n")


def test_a_plan_runs_with_the_collector_off_and_leaves_the_heap_frozen(tmp_path: Path):
    mission = write_mission(tmp_path, small_mission())
    out = _in_fresh_python(_console(["-q", "plan", str(mission), "--no-figures", "-o", str(tmp_path / "o")]))
    assert out["rc"] == 0 and (tmp_path / "o" / "mission.plan").is_file()
    assert out["enabled"] is False, "a single plan never turns the collector back on"
    assert isinstance(out["frozen"], int) and out["frozen"] > 10_000, "what start-up made is frozen before exit"
    assert out["pycparser"] is False, "numba's CFFI support (cffi.FFI(), pycparser) is left out of the command"


def test_cffi_still_imports_after_the_command_left_numbas_support_out(tmp_path: Path):
    pytest.importorskip("cffi")
    code = _console(["missions"]) + "import cffi\nffi = cffi.FFI()\nprint(json.dumps({'cffi': True}))\n"
    assert _in_fresh_python(code) == {"cffi": True}


def test_a_batch_turns_the_collector_back_on(tmp_path: Path):
    a = write_mission(tmp_path, small_mission(name="alpha"), "alpha.yaml")
    b = write_mission(tmp_path, small_mission(name="bravo"), "bravo.yaml")
    out = _in_fresh_python(_console(["-q", "plan", str(a), str(b), "-j", "1", "--no-figures", "-o",
                                     str(tmp_path / "o")]))
    assert out["rc"] == 0 and (tmp_path / "o" / "bravo" / "mission.plan").is_file()
    assert out["enabled"] is True, "a batch runs long: the collector is on for what it makes"


def test_library_use_keeps_the_callers_collector_state():
    code = ("import gc, json\n"
            "states = [gc.isenabled()]\n"
            "import gcsplan\n"
            "states.append(gc.isenabled())\n"
            "gcsplan.plan\n"  # the first use of a public name imports the pipeline
            "states.append(gc.isenabled())\n"
            "from gcsplan.cli import main\n"
            "main(['missions'])\n"
            "states.append(gc.isenabled())\n"
            "gc.disable()\n"
            "import importlib, gcsplan.process\n"
            "with gcsplan.process.collection_paused():\n"
            "    pass\n"
            "states.append(gc.isenabled())\n"
            "print(json.dumps({'states': states, 'frozen': gc.get_freeze_count()}))\n")
    out = _in_fresh_python(code)
    assert out["states"] == [True, True, True, True, False], "import and main() leave the collector as they found it"
    assert out["frozen"] == 0, "nothing is frozen outside the console entry point"


def test_a_disabled_collector_stays_disabled_through_the_import():
    code = ("import gc, json, sys\n"
            "gc.disable()\n"
            "import gcsplan\n"
            "after_import = [gc.isenabled(), 'numba' in sys.modules, 'gcsplan.app.pipeline' in sys.modules]\n"
            "gcsplan.plan_and_export\n"
            "print(json.dumps({'after_import': after_import, 'after_use': gc.isenabled()}))\n")
    out = _in_fresh_python(code)
    assert out["after_import"] == [False, False, False], "import gcsplan loads nothing and leaves the collector off"
    assert out["after_use"] is False


def test_a_library_import_masks_no_module_and_changes_no_numba_probe():
    pytest.importorskip("scipy")
    code = ("import json, sys\n"
            "import gcsplan, gcsplan.mission\n"
            "light = [m for m in ('numba', 'gcsplan.app.pipeline', 'gcsplan.planner') if m in sys.modules]\n"
            "gcsplan.plan, gcsplan.dubins\n"
            "from gcsplan.planner.search import warm_up\n"
            "warm_up()\n"
            "from numba.np import arraymath\n"
            "masked = sorted(name for name, module in sys.modules.items() if module is None)\n"
            "import scipy.linalg\n"
            "print(json.dumps({'light': light, 'masked': masked, 'blas': bool(arraymath._HAVE_BLAS),\n"
            "                  'claimed': __import__('gcsplan.process').process.process_claimed()}))\n")
    out = _in_fresh_python(code)
    # (numba itself still comes with gcsplan.mission's polygon checks, gcsplan.polygon_geometry)
    assert not {"gcsplan.app.pipeline", "gcsplan.planner"} & set(out["light"]), "loading a mission plans nothing"
    assert out["masked"] == [], "nothing is masked in sys.modules"
    assert out["blas"] is True, "numba found SciPy's BLAS, as without gcsplan"
    assert out["claimed"] is False


def test_resume_collection_does_nothing_when_the_collector_is_on():
    assert gc.isenabled()
    before = gc.get_freeze_count()
    resume_collection()
    assert gc.isenabled() and gc.get_freeze_count() == before
    with collection_paused():
        assert not gc.isenabled()
    assert gc.isenabled()


def test_the_console_script_runs_the_policy():
    """``gcsplan`` (the installed script) and ``python -m gcsplan`` both go through ``console``."""
    from importlib.metadata import entry_points

    scripts = [e for e in entry_points(group="console_scripts") if e.name == "gcsplan"]
    if not scripts:
        pytest.skip("gcsplan is not installed (run from a source tree)")
    assert scripts[0].value == "gcsplan.__main__:console"
    assert "console()" in (REPO / "gcsplan" / "__main__.py").read_text(encoding="utf-8")


def _forks_of_plan_and_export(tmp_path: Path, extra: str) -> dict[str, object]:
    tmp_path.mkdir()
    mission = write_mission(tmp_path, small_mission())
    code = ("import json, os\n"
            "forks = []\n"
            "os.register_at_fork(before=lambda: forks.append(1))\n"
            "import gcsplan\n"
            f"out = gcsplan.plan_and_export(gcsplan.load_mission({str(mission)!r}), {str(tmp_path / 'o')!r}{extra})\n"
            "print(json.dumps({'ok': out.ok, 'forks': len(forks),\n"
            "                  'figures': sorted(p.name for p in out.written[-1].iterdir())}))\n")
    return _in_fresh_python(code)


def test_plan_and_export_forks_nothing_unless_asked(tmp_path: Path):
    quiet = _forks_of_plan_and_export(tmp_path / "library", "")
    assert quiet["ok"] is True and quiet["forks"] == 0, "the library default draws the figures in this process"
    asked = _forks_of_plan_and_export(tmp_path / "asked", ", figures_in_background=True")
    assert asked["ok"] is True and asked["figures"] == quiet["figures"]
    from gcsplan.report.forked import figure_processes

    if figure_processes() > 1:  # two cores, Linux: the drawer and its helper are forked
        assert isinstance(asked["forks"], int) and asked["forks"] >= 1
    for name in quiet["figures"]:  # type: ignore[attr-defined]
        a = (tmp_path / "library" / "o" / "figures" / name).read_bytes()
        assert a == (tmp_path / "asked" / "o" / "figures" / name).read_bytes(), f"{name} differs"
