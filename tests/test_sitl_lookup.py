"""The repository stands alone: the SITL is found by ``--sitl``, ``$GCSPLAN_ARDUPLANE`` or ``arduplane`` on PATH.

No path outside the repository is looked at (the package source names none), and the SITL is started
directly with the arguments ArduPilot's ``sim_vehicle.py`` gives it, with ``plane.parm`` found beside the
binary when it is there. None of these tests needs a SITL.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from gcsplan.sitl.process import SitlError, defaults_file, find_binary, sitl_arguments

PACKAGE = Path(__file__).resolve().parents[1] / "gcsplan"


def _executable(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(0o755)
    return path


def test_package_names_no_path_outside_the_repository() -> None:
    hits = [f"{p.relative_to(PACKAGE.parent)}:{n}: {line.strip()}"
            for p in sorted(PACKAGE.rglob("*")) if p.is_file() and p.suffix in (".py", ".yaml", ".txt", ".md")
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
            if re.search(r"\.\./shared|shared/sitl", line)]
    assert not hits, "\n".join(hits)


def test_arduplane_on_path_is_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    binary = _executable(tmp_path / "bin" / "arduplane")
    monkeypatch.delenv("GCSPLAN_ARDUPLANE", raising=False)
    monkeypatch.setenv("PATH", f"{tmp_path / 'empty'}:{binary.parent}")
    assert find_binary() == binary.resolve()
    # the variable wins over PATH, --sitl over both
    other = _executable(tmp_path / "env" / "arduplane")
    monkeypatch.setenv("GCSPLAN_ARDUPLANE", str(other))
    assert find_binary() == other.resolve()
    given = _executable(tmp_path / "given" / "my-arduplane")
    assert find_binary(given) == given.resolve()


def test_no_binary_names_the_three_ways(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("GCSPLAN_ARDUPLANE", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SitlError) as info:
        find_binary()
    assert str(info.value) == ("ArduPlane SITL binary not found: give --sitl PATH, set $GCSPLAN_ARDUPLANE to the "
                               "binary, or put arduplane on PATH")


def test_defaults_are_found_beside_the_binary(tmp_path: Path) -> None:
    packaged = _executable(tmp_path / "sitl" / "bin" / "arduplane")
    assert defaults_file(packaged) is None
    parm = tmp_path / "sitl" / "defaults" / "plane.parm"
    parm.parent.mkdir()
    parm.write_text("NAVL1_PERIOD 15\n")
    assert defaults_file(packaged) == parm.resolve()
    # a binary built in an ArduPilot tree: build/sitl/bin/arduplane and Tools/autotest/models/plane.parm
    built = _executable(tmp_path / "ardupilot" / "build" / "sitl" / "bin" / "arduplane")
    models = tmp_path / "ardupilot" / "Tools" / "autotest" / "models"
    models.mkdir(parents=True)
    (models / "plane.parm").write_text("NAVL1_PERIOD 15\n")
    assert defaults_file(built) == (models / "plane.parm").resolve()


def test_command_line_is_sim_vehicles(tmp_path: Path) -> None:
    binary = _executable(tmp_path / "sitl" / "bin" / "arduplane")
    args = sitl_arguments(binary, home="47.00000000,8.00000000,400.00,90.00", instance=6, speedup=10.0,
                          extra_defaults=["wind.parm"])
    assert args == [str(binary), "--model", "plane", "--speedup", "10", "--home", "47.00000000,8.00000000,400.00,90.00",
                    "-I", "6", "--defaults", "wind.parm", "-w", "--serial0", "tcp:0"]
    parm = tmp_path / "sitl" / "defaults" / "plane.parm"
    parm.parent.mkdir()
    parm.write_text("NAVL1_PERIOD 15\n")
    args = sitl_arguments(binary, home="47,8,400,0", instance=0, speedup=2.5)
    assert args[args.index("--defaults") + 1] == str(parm.resolve())
    assert args[args.index("--speedup") + 1] == "2.5"
