"""The garbage-collector policy (gcsplan.process): off for a command, frozen at exit, back on for long ones.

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
    assert out["states"] == [True, True, True, False], "import and main() leave the collector as they found it"
    assert out["frozen"] == 0, "nothing is frozen outside the console entry point"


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
