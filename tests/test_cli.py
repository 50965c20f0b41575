"""The command line: exit codes, one-line errors, determinism, atomic outputs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from gcsplan.cli import main
from gcsplan.errors import ExportError
from gcsplan.export.atomic import write_atomic
from tests.helpers import small_mission, write_mission

REPO = Path(__file__).resolve().parent.parent


def _strip_times(doc: Any) -> Any:
    if isinstance(doc, dict):
        return {k: _strip_times(v) for k, v in doc.items() if not k.endswith("_time_s")}
    if isinstance(doc, list):
        return [_strip_times(v) for v in doc]
    return doc


def test_validate_ok(capsys: pytest.CaptureFixture[str], paper_mission_path: Path):
    assert main(["validate", str(paper_mission_path)]) == 0
    out = capsys.readouterr().out
    assert "ok: mission 'paper-nfz', 4 no-fly zones" in out


def test_bad_field_is_one_line_and_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    data = small_mission()
    data["no_fly_zones"][0]["radius_m"] = -3
    f = write_mission(tmp_path, data, "x.yaml")
    assert main(["plan", str(f), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err == f"error: {f}: no_fly_zones[0].radius_m must be > 0, got -3\n"
    assert not (tmp_path / "out").exists(), "nothing is written for a bad mission file"


def test_debug_shows_the_traceback(tmp_path: Path):
    f = write_mission(tmp_path, small_mission(altitude_m=-1), "x.yaml")
    plain = subprocess.run([sys.executable, "-m", "gcsplan", "validate", str(f)], capture_output=True, text=True,
                           cwd=REPO)
    assert plain.returncode == 1 and "Traceback" not in plain.stderr
    assert "altitude_m must be > 0, got -1" in plain.stderr
    dbg = subprocess.run([sys.executable, "-m", "gcsplan", "validate", str(f), "--debug"], capture_output=True,
                         text=True, cwd=REPO)
    assert dbg.returncode != 0 and "Traceback" in dbg.stderr


def test_usage_error_is_exit_2(capsys: pytest.CaptureFixture[str]):
    with pytest.raises(SystemExit) as exc:
        main(["plan"])
    assert exc.value.code == 2


def test_plan_prints_a_summary_and_writes_trajectory(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    paper_mission_path: Path):
    out = tmp_path / "paper"
    assert main(["plan", str(paper_mission_path), "-o", str(out), "--no-figures"]) == 0
    text = capsys.readouterr().out
    for word in ("status", "solved (verified)", "length", "ratio", "min clearance", "NFZ-2", "search", "expanded",
                 "time"):
        assert word in text
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["schema"] == "gcsplan.trajectory/2"
    assert doc["status"] == "solved"
    assert doc["frame"] == {"projection": "aeqd", "origin_lat_deg": 36.82, "origin_lon_deg": 93.7,
                            "earth_radius_m": 6371000.0}
    seg = doc["segments"][0]
    assert set(seg) == {"source", "x_m", "y_m", "yaw_rad", "curvature_1pm", "length_m"}
    assert {s["source"] for s in doc["segments"]} == {"search", "dubins"}
    smp = doc["samples"]
    assert {"s_m", "x_m", "y_m", "lat_deg", "lon_deg", "heading_deg", "curvature_1pm", "clearance_m"} <= set(smp[0])
    assert smp[0]["lat_deg"] == pytest.approx(36.82) and smp[-1]["lon_deg"] == pytest.approx(87.71)
    assert smp[0]["heading_deg"] == pytest.approx(290.0)
    assert smp[1]["s_m"] - smp[0]["s_m"] == pytest.approx(2000.0)
    m = doc["metrics"]
    for key in ("length_m", "polyline_length_m", "flight_time_s", "straight_line_m", "min_clearance_m",
                "min_clearance_at_m", "zone_min_clearance_m", "expanded_nodes", "generated_nodes",
                "open_size_at_end", "planning_time_s"):
        assert key in m
    assert m["polyline_length_m"] <= m["length_m"] + 1e-6
    assert m["flight_time_s"] == pytest.approx(m["length_m"] / 1870.0)
    assert min(s["clearance_m"] for s in smp) >= m["min_clearance_m"] - 1e-6
    trace = doc["search"]["expanded"]
    assert set(trace) == {"x_m", "y_m", "yaw_rad", "g_m", "h_m", "f_m", "open_size"}
    assert {len(v) for v in trace.values()} == {m["expanded_nodes"]}, "one column entry per expansion"
    assert trace["f_m"][0] == pytest.approx(trace["g_m"][0] + 1.25 * trace["h_m"][0], abs=2e-3)
    lines = [ln.strip() for ln in (out / "trajectory.json").read_text().splitlines()]
    column = [ln for ln in lines if ln.startswith('"open_size": [')]
    assert len(column) == 1 and column[0].rstrip(",").endswith("]"), "each trace column is written on one line"


def test_outputs_are_deterministic(tmp_path: Path, paper_mission_path: Path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["plan", str(paper_mission_path), "-o", str(a), "-q", "--no-figures"]) == 0
    assert main(["plan", str(paper_mission_path), "-o", str(b), "-q", "--no-figures"]) == 0
    da = json.loads((a / "trajectory.json").read_text())
    db = json.loads((b / "trajectory.json").read_text())
    assert _strip_times(da) == _strip_times(db)
    assert json.dumps(da["segments"]) == json.dumps(db["segments"])
    assert json.dumps(da["samples"]) == json.dumps(db["samples"])


def test_failed_plan_is_reported_and_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    zones = [{"name": "hangar", "lat_deg": 47.0, "lon_deg": 8.0005, "radius_m": 60.0}]
    f = write_mission(tmp_path, small_mission(no_fly_zones=zones))
    out = tmp_path / "o"
    assert main(["plan", str(f), "-o", str(out), "--no-figures"]) == 1
    cap = capsys.readouterr()
    assert "start_in_zone" in cap.out and "hangar" in cap.err
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["status"] == "start_in_zone" and doc["segments"] == [] and "hangar" in doc["failure_reason"]


def test_write_atomic_never_leaves_a_half_written_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    target = tmp_path / "mission.plan"
    target.write_text("old contents")

    def boom(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(ExportError, match=r"mission\.plan: cannot write: No space left on device"):
        write_atomic(target, "new contents")
    assert target.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.plan"], "the temporary file is removed"
    monkeypatch.undo()
    write_atomic(target, "new contents")
    assert target.read_text() == "new contents"


def test_a_trajectory_that_fails_verification_is_not_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]):
    """If the verifier rejects the search's result, no trajectory geometry is written and plan exits 1."""
    import gcsplan.app.solve as solve
    from gcsplan.verify import verify_trajectory

    def strict(traj, **kw):  # a verifier that demands 1 km more margin than the mission asks for
        kw["margin_m"] = kw["margin_m"] + 1000.0
        return verify_trajectory(traj, **kw)

    monkeypatch.setattr(solve, "verify_trajectory", strict)
    f = write_mission(tmp_path, small_mission())
    out = tmp_path / "o"
    assert main(["plan", str(f), "-o", str(out), "--no-figures"]) == 1
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["status"] == "verification_failed"
    assert doc["segments"] == [] and doc["samples"] == []
    assert "independent verifier rejected" in doc["failure_reason"]
    assert "verification_failed" in capsys.readouterr().err


def test_plan_writes_every_output_and_a_failed_replan_removes_stale_missions(tmp_path: Path,
                                                                             capsys: pytest.CaptureFixture[str]):
    out = tmp_path / "o"
    good = write_mission(tmp_path, small_mission(), "good.yaml")
    assert main(["plan", str(good), "-o", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"trajectory.json", "mission.plan", "mission.waypoints", "trajectory.geojson", "report.md",
            "figures"} <= names
    doc = json.loads((out / "trajectory.json").read_text())
    m = doc["metrics"]
    assert m["mission_items"] == m["mission_items_by_profile"]["ardupilot"]
    assert m["asflown_leg_min_clearance_m"] > 30.0 and m["asflown_sim_min_clearance_m"] > 30.0
    text = capsys.readouterr().out
    assert "items per profile" in text and "as flown" in text
    # the same folder, now a mission whose start is in a zone: no stale mission file may survive
    zones = [{"name": "hangar", "lat_deg": 47.0, "lon_deg": 8.0005, "radius_m": 60.0}]
    bad = write_mission(tmp_path, small_mission(no_fly_zones=zones), "bad.yaml")
    assert main(["plan", str(bad), "-o", str(out), "--no-figures"]) == 1
    assert not (out / "mission.plan").exists() and not (out / "mission.waypoints").exists()
    assert "removed" in capsys.readouterr().out


def test_mode_flag_overrides_the_mission_file(tmp_path: Path, paper_mission_path: Path):
    out = tmp_path / "opt"
    assert main(["plan", str(paper_mission_path), "-o", str(out), "--no-figures", "-q", "--mode", "optimize"]) == 0
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["planner"]["mode"] == "optimize"
    assert doc["status"] == "solved"
    assert doc["metrics"]["length_m"] <= 552_200.0  # shorter than OMPL BIT*'s best after 60 s
    assert doc["metrics"]["min_clearance_m"] > 5000.0


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_counts_before_or_after_the_command(where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  paper_mission_path: Path):
    cmd = ["plan", str(paper_mission_path), "-o", str(tmp_path / "o"), "--no-figures"]
    assert main(["--quiet", *cmd] if where == "before" else [*cmd, "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert (tmp_path / "o" / "trajectory.json").is_file()


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_counts_before_or_after_the_command(where: str, tmp_path: Path):
    f = write_mission(tmp_path, small_mission(altitude_m=-1), "x.yaml")
    cmd = ["validate", str(f)]
    argv = ["--debug", *cmd] if where == "before" else [*cmd, "--debug"]
    proc = subprocess.run([sys.executable, "-m", "gcsplan", *argv], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode != 0 and "Traceback" in proc.stderr


def test_global_flags_are_defined_on_the_root_parser_only():
    from gcsplan.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, sp in sub.choices.items():  # type: ignore[union-attr]
        flags = {s for a in sp._actions for s in a.option_strings}
        assert not flags & {"-q", "--quiet", "--debug"}, name


@pytest.mark.parametrize(("argv", "flag", "value", "expected"), [
    (["upload", "x.plan", "--connect", "udpout://127.0.0.1:9", "--timeout", "0"], "--timeout", "0", "> 0"),
    (["upload", "x.plan", "--connect", "udpout://127.0.0.1:9", "--message-timeout", "nan"], "--message-timeout",
     "nan", "> 0"),
    (["run", "--timeout", "-1"], "--timeout", "-1", "> 0"),
    (["run", "--retries", "-1"], "--retries", "-1", ">= 0"),
    (["run", "--retries", "1.5"], "--retries", "1.5", ">= 0"),
    (["sim-vehicle", "--connect", "udpin://127.0.0.1:9", "--home-lat-deg", "91"], "--home-lat-deg", "91",
     "[-90, 90]"),
    (["sim-vehicle", "--connect", "udpin://127.0.0.1:9", "--home-lon-deg", "-181"], "--home-lon-deg", "-181",
     "[-180, 180]"),
    (["sim-vehicle", "--connect", "udpin://127.0.0.1:9", "--home-alt-m", "inf"], "--home-alt-m", "inf", "finite"),
])
def test_numeric_flags_are_range_checked(argv: list[str], flag: str, value: str, expected: str,
                                         capsys: pytest.CaptureFixture[str]):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert flag in last and value in last and expected in last, last
    assert "Traceback" not in last


def test_an_unexpected_exception_is_one_line_and_exit_1(monkeypatch: pytest.MonkeyPatch,
                                                        capsys: pytest.CaptureFixture[str], paper_mission_path: Path):
    import gcsplan.cli as cli

    def broken(path: object) -> None:
        raise ZeroDivisionError("float division by zero\nsecond line")

    monkeypatch.setattr(cli, "load_mission", broken)
    assert main(["validate", str(paper_mission_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("error: unexpected ZeroDivisionError: float division by zero second line")
    assert "--debug" in err
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "validate", str(paper_mission_path)])


def test_autopilot_and_mode_choices_are_the_enums():
    from gcsplan.cli import build_parser
    from gcsplan.settings import Autopilot, PlannerMode

    args = build_parser().parse_args(["plan", "m.yaml", "--autopilot", "px4", "--mode", "optimize"])
    assert args.autopilot is Autopilot.PX4 and args.mode is PlannerMode.OPTIMIZE
    with pytest.raises(SystemExit):
        build_parser().parse_args(["plan", "m.yaml", "--autopilot", "betaflight"])


def test_missions_lists_the_packaged_examples(capsys: pytest.CaptureFixture[str]):
    assert main(["missions"]) == 0
    out = capsys.readouterr().out
    for p in sorted((REPO / "missions").glob("*.yaml")):
        assert p.name in out
    n = len(list((REPO / "missions").glob("*.yaml")))
    assert f"{n} example missions" in out and "24 no-fly zones" in out


def test_missions_copy_copies_them_and_never_overwrites_a_changed_file(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]):
    dest = tmp_path / "my-missions"
    assert main(["missions", "--copy", str(dest)]) == 0
    names = sorted(p.name for p in (REPO / "missions").iterdir() if p.suffix in (".yaml", ".geojson", ".txt"))
    assert sorted(p.name for p in dest.iterdir()) == names, "the missions and the zone files they read"
    for name in names:
        assert (dest / name).read_bytes() == (REPO / "missions" / name).read_bytes()
    assert main(["missions", "--copy", str(dest)]) == 0, "copying again over identical files is fine"
    (dest / "paper-nfz.yaml").write_text("# mine\n")
    capsys.readouterr()
    assert main(["missions", "--copy", str(dest)]) == 1
    assert "exists and differs" in capsys.readouterr().err
    assert (dest / "paper-nfz.yaml").read_text() == "# mine\n"


def test_version_flag_prints_the_one_version(capsys: pytest.CaptureFixture[str]):
    import re

    import gcsplan

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"gcsplan {gcsplan.__version__}\n"
    # one source: pyproject reads it from gcsplan/__init__.py's literal line (setuptools attr, no import)
    pyproject = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    assert re.search(r'^dynamic = \["version"\]$', pyproject, re.M)
    assert re.search(r'^version = \{ attr = "gcsplan.__version__" \}$', pyproject, re.M)
    assert not re.search(r'^version = "', pyproject, re.M)
    init = (REPO / "gcsplan" / "__init__.py").read_text(encoding="utf-8")
    assert re.findall(r'^__version__ = "([^"]+)"$', init, re.M) == [gcsplan.__version__]
    p = subprocess.run([sys.executable, "-m", "gcsplan", "--version"], capture_output=True, text=True, cwd=REPO,
                       timeout=120)
    assert (p.returncode, p.stdout, p.stderr) == (0, f"gcsplan {gcsplan.__version__}\n", "")


def _fly_beside(tmp_path: Path, sidecar: str | None) -> tuple[Path, Path, Path]:
    """A .plan with ``sidecar`` as trajectory.json beside it, and a stand-in binary that leaves a mark if run."""
    plan = tmp_path / "mission.plan"
    plan.write_text((REPO / "tests" / "golden" / "export-small.plan").read_text(encoding="utf-8"), encoding="utf-8")
    if sidecar is not None:
        (tmp_path / "trajectory.json").write_text(sidecar, encoding="utf-8")
    mark = tmp_path / "binary-ran"
    binary = tmp_path / "arduplane"
    binary.write_text(f"#!/bin/sh\ntouch '{mark}'\nexit 3\n")
    binary.chmod(0o755)
    return plan, binary, mark


@pytest.mark.parametrize(("sidecar", "why"), [
    ('{"mission": {"safety_margin_m": 50', "not valid JSON (Expecting"),
    ("\xff\xfe", "not valid JSON"),
    ("[1, 2]", "mission must be an object, got missing"),
    ('{"mission": {"min_turn_radius_m": 150}}', "mission.safety_margin_m must be a number >= 0, got missing"),
    ('{"mission": {"safety_margin_m": "50", "min_turn_radius_m": 150}}',
     "mission.safety_margin_m must be a number >= 0, got '50'"),
    ('{"mission": {"safety_margin_m": 50, "min_turn_radius_m": -1}}',
     "mission.min_turn_radius_m must be a number > 0, got -1"),
])
def test_fly_with_a_corrupt_trajectory_json_is_an_error_naming_it(tmp_path: Path, sidecar: str, why: str,
                                                                   capsys: pytest.CaptureFixture[str]):
    plan, binary, mark = _fly_beside(tmp_path, sidecar)
    assert main(["fly", str(plan), "--sitl", str(binary), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith(f"error: {tmp_path / 'trajectory.json'}: {why}"), err
    assert [e for e in err if e.startswith("error")] == err[-1:]
    assert not mark.exists(), "nothing was flown"


def test_fly_reads_a_good_trajectory_json_then_starts_the_sitl(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    good = {"mission": {"safety_margin_m": 50, "min_turn_radius_m": 150}}
    plan, binary, mark = _fly_beside(tmp_path, json.dumps(good))
    assert main(["fly", str(plan), "--sitl", str(binary), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "margin 50 m" in err
    assert "error: arduplane exited during start-up with status 3" in err
    assert mark.exists()


def test_report_of_a_windy_plan_says_what_is_modelled(tmp_path: Path):
    p = write_mission(tmp_path, small_mission())
    out = tmp_path / "o"
    assert main(["--quiet", "plan", str(p), "--wind", "6@90", "-o", str(out)]) == 0
    report = (out / "report.md").read_text(encoding="utf-8")
    wind = report[report.index("## Wind"):]
    wind = wind[:wind.find("\n## ", 1) if "\n## " in wind[1:] else len(wind)]
    assert "**Planned with the conservative ground radius** R_g" in wind  # the wind in the planning
    assert "**Verifier, in this wind**" in wind
    assert ("**As flown, in this wind**: the as-flown simulation of the exported mission (its margin check and the "
            "pre-compensation of the waypoints) flies the calibrated ArduPlane tracking model in this wind") in wind
    assert "`gcsplan fly` flies ArduPlane SITL in it" in wind
    for stale in ("still in still air", "does not model the wind", "Not yet"):
        assert stale not in report
    calm = tmp_path / "calm"
    assert main(["--quiet", "plan", str(p), "-o", str(calm)]) == 0
    assert "## Wind" not in (calm / "report.md").read_text(encoding="utf-8")
