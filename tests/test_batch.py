"""Batches: ``gcsplan plan A.yaml B.yaml DIR -j N``: one folder each, one summary, failures isolated."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import gcsplan.report.figures
from gcsplan.app.batch import BatchJob, mission_paths, run_batch, run_job
from gcsplan.cli import main
from tests.helpers import small_mission, write_mission

MISSION_FILES = {"mission.plan", "mission.waypoints", "trajectory.geojson", "trajectory.json"}


def _missions(tmp_path: Path, names: list[str]) -> list[Path]:
    folder = tmp_path / "missions"
    folder.mkdir(exist_ok=True)
    return [write_mission(folder, small_mission(name=n), f"{n}.yaml") for n in names]


def _entries(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} if folder.exists() else set()


def test_batch_writes_one_folder_each_and_one_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    a, b = _missions(tmp_path, ["alpha", "bravo"])
    out = tmp_path / "out"
    assert main(["plan", str(a), str(b), "-j", "2", "--no-figures", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 missions, 2 written, 0 failed (2 processes" in text
    for name in ("alpha", "bravo"):
        assert _entries(out / name) == MISSION_FILES
        doc = json.loads((out / name / "trajectory.json").read_text())
        assert doc["mission"]["name"] == name and doc["status"] == "solved"
        assert any(line.split()[:2] == [name, "solved"] for line in text.splitlines())
    assert _entries(out) == {"alpha", "bravo"}, "no staging folder is left behind"


def test_batch_output_equals_single_runs(tmp_path: Path):
    (a,) = _missions(tmp_path, ["alpha"])
    assert main(["-q", "plan", str(a), "--no-figures", "-o", str(tmp_path / "single")]) == 0
    assert main(["-q", "plan", str(a), str(a.parent), "--no-figures", "-o", str(tmp_path / "batch")]) == 1  # twice
    assert main(["-q", "plan", str(a.parent), "-j", "1", "--no-figures", "-o", str(tmp_path / "batch")]) == 0
    for f in ("mission.plan", "mission.waypoints", "trajectory.geojson"):
        assert (tmp_path / "single" / f).read_bytes() == (tmp_path / "batch" / "alpha" / f).read_bytes(), f


def test_one_failure_never_stops_the_others(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    _missions(tmp_path, ["alpha", "bravo"])
    broken = tmp_path / "missions" / "broken.yaml"
    broken.write_text("name: broken\nstart: {lat_deg: 95}\n", encoding="utf-8")
    inside = write_mission(tmp_path / "missions", small_mission(
        name="inside", start={"lat_deg": 47.0003, "lon_deg": 8.01, "heading_deg": 90.0}), "inside.yaml")
    out = tmp_path / "out"
    rc = main(["plan", str(tmp_path / "missions"), "-j", "2", "--no-figures", "-o", str(out)])
    captured = capsys.readouterr()
    assert rc == 1
    assert "2 of 4 missions failed" in captured.err
    assert f"broken ({broken}: error)" in captured.err and f"inside ({inside}: start_in_zone)" in captured.err
    assert "alpha" not in captured.err and "bravo" not in captured.err
    assert _entries(out / "alpha") == MISSION_FILES and _entries(out / "bravo") == MISSION_FILES
    assert not (out / "broken").exists(), "a mission that cannot be read writes nothing"
    assert _entries(out / "inside") == {"trajectory.json"}, "an infeasible plan is a reported outcome, as alone"
    assert "start_in_zone" in captured.out and "aircraft is required" in captured.out


def test_failure_midway_leaves_no_partial_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    (a,) = _missions(tmp_path, ["alpha"])
    out = tmp_path / "out"
    first = run_job(BatchJob(mission=str(a), output_root=str(out), figures=False))
    assert first.ok
    before = {p.name: p.read_bytes() for p in (out / "alpha").iterdir()}

    def broken_figures(*args: object, **kwargs: object) -> None:
        raise OSError("disk full while drawing")

    # the figures come after trajectory.json and the mission files were written
    monkeypatch.setattr(gcsplan.report.figures, "draw_figures", broken_figures)
    res = run_job(BatchJob(mission=str(a), output_root=str(out), figures=True))
    assert not res.ok and res.status == "error" and "disk full while drawing" in res.message
    assert {p.name: p.read_bytes() for p in (out / "alpha").iterdir()} == before, "the earlier run is untouched"
    assert _entries(out) == {"alpha"}, "the staging folder is removed"
    fresh = run_job(BatchJob(mission=str(a), output_root=str(tmp_path / "fresh"), figures=True))
    assert not fresh.ok and not (tmp_path / "fresh" / "alpha").exists()


def test_run_batch_keeps_job_order_and_reports_each(tmp_path: Path):
    paths = _missions(tmp_path, ["c", "a", "b"])
    seen: list[str] = []
    results = run_batch([BatchJob(mission=str(p), output_root=str(tmp_path / "out"), figures=False) for p in paths],
                        2, on_result=lambda r: seen.append(r.name))
    assert [r.name for r in results] == ["c", "a", "b"] == seen
    assert all(r.ok and r.length_m is not None and r.length_m > 0 for r in results)


def test_same_name_twice_is_refused_before_anything_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    (a,) = _missions(tmp_path, ["alpha"])
    other = tmp_path / "other"
    other.mkdir()
    b = write_mission(other, small_mission(name="alpha"), "copy.yaml")
    assert main(["plan", str(a), str(b), "-o", str(tmp_path / "out")]) == 1
    assert "mission name 'alpha' twice" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_mission_paths_errors(tmp_path: Path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(Exception, match="holds no mission file"):
        mission_paths([empty])
    with pytest.raises(Exception, match="no such file or folder"):
        mission_paths([tmp_path / "missing.yaml"])
