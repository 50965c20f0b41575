"""report.md: produced for solved and failed plans; its numbers are the ones in trajectory.json."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcsplan import load_mission, plan
from gcsplan.cli import main
from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.export.trajectory_json import trajectory_document
from gcsplan.planner.problem import PlanStatus
from gcsplan.report.figures import draw_figures
from gcsplan.report.markdown import length_scale, write_report
from gcsplan.result import PlanResult
from tests.helpers import small_mission, write_mission

ROW = re.compile(r"^\| (?P<label>.*?) \| (?P<value>.*?) \| `(?P<key>[^`]+)` \| (?P<json>.*) \|$")


def write_outputs(result: PlanResult, outdir: Path, **kw: Any) -> tuple[Path, Path]:
    """What ``gcsplan plan`` writes: trajectory.json, the figures and the report."""
    doc = trajectory_document(result)
    write_atomic(outdir / "trajectory.json", dumps_json(doc))
    figs = draw_figures(result, outdir)
    return outdir / "trajectory.json", write_report(result, outdir, figures=figs, **kw)


def table_rows(report: str, section: str) -> dict[str, tuple[str, str, Any]]:
    """``key -> (label, shown value, exact value)`` from the table under ``## section``."""
    body = report.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in body.splitlines():
        m = ROW.match(line)
        if m:
            value = m["json"].replace("\\|", "|")
            rows[m["key"]] = (m["label"], m["value"], json.loads(value))
    return rows


def flatten(metrics: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if isinstance(v, dict):
            out.update({f"{k}.{sub}": x for sub, x in v.items()})
        else:
            out[k] = v
    return out


@pytest.fixture(scope="module")
def paper(paper_mission_path: Path) -> PlanResult:
    return plan(load_mission(paper_mission_path))


@pytest.fixture(scope="module")
def paper_out(paper: PlanResult, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    extra = {"mission_items": np.int64(296), "as_flown_min_clearance_m": np.float64(5012.25),
             "as_flown_zone_min_clearance_m": {"NFZ-1": 5700.5, "NFZ-2": 5012.25}}
    return write_outputs(paper, tmp_path_factory.mktemp("paper-report"), extra_metrics=extra,
                         warnings=["ArduPilot stores param3 as whole metres: 3 radii were rounded"])


def test_report_numbers_are_the_trajectory_json_numbers(paper_out: tuple[Path, Path]) -> None:
    tj, rep = paper_out
    metrics = flatten(json.loads(tj.read_text())["metrics"])
    rows = table_rows(rep.read_text(encoding="utf-8"), "Metrics")
    assert set(rows) == set(metrics), "every trajectory.json metric is in the table, and nothing else"
    for key, value in metrics.items():
        assert rows[key][2] == value, key


def test_readable_values_agree_with_the_exact_ones(paper_out: tuple[Path, Path]) -> None:
    tj, rep = paper_out
    metrics = json.loads(tj.read_text())["metrics"]
    rows = table_rows(rep.read_text(encoding="utf-8"), "Metrics")
    for key in ("length_m", "straight_line_m", "min_clearance_m", "min_clearance_at_m"):
        shown = rows[key][1]
        assert shown.endswith(" km")
        assert float(shown[:-3]) == pytest.approx(metrics[key] / 1000.0, abs=5e-4), key
    assert rows["expanded_nodes"][1] == f"{metrics['expanded_nodes']:,}"
    assert rows["min_clearance_zone"][1] == metrics["min_clearance_zone"] == "NFZ-2"
    text = rep.read_text(encoding="utf-8")
    assert f"Length {metrics['length_m'] / 1000.0:.3f} km" in text


def test_report_has_inputs_extras_warnings_and_figures(paper_out: tuple[Path, Path], paper: PlanResult) -> None:
    _, rep = paper_out
    text = rep.read_text(encoding="utf-8")
    assert text.startswith("# gcsplan report: paper-nfz\n")
    assert "**Status: `solved`**" in text
    for z in paper.mission.zones:
        assert f"| {z.name} | {z.lat_deg:.6f} | {z.lon_deg:.6f} | {z.radius_m / 1000.0:.3f} km |" in text
    assert "| `primitive_length_m` | 12000 m | mission file |" in text
    assert "| minimum turn radius R_min | 90.000 km |" in text
    extra = table_rows(text, "Export and as-flown check")
    assert extra["mission_items"][1:] == ("296", 296)
    assert extra["as_flown_min_clearance_m"][1:] == ("5.012 km", 5012.25)
    assert extra["as_flown_zone_min_clearance_m.NFZ-2"][2] == 5012.25
    assert "- ArduPilot stores param3 as whole metres: 3 radii were rounded" in text
    links = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text)
    assert len(links) == 5
    for link in links:
        assert not Path(link).is_absolute() and link.startswith("figures/")
        assert (rep.parent / link).is_file(), link


@pytest.fixture(scope="module")
def failed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[PlanResult, Path, Path]]:
    d = tmp_path_factory.mktemp("failed")
    cases = {
        "start_in_zone": small_mission(name="start-in-zone", no_fly_zones=[
            {"name": "tower", "lat_deg": 47.0, "lon_deg": 8.0005, "radius_m": 150.0}]),
        "node_limit": small_mission(name="tiny-limit", planner={"node_limit": 40}),
    }
    out = {}
    for status, data in cases.items():
        r = plan(load_mission(write_mission(d, data, f"{status}.yaml")))
        assert r.status.value == status
        out[status] = (r, *write_outputs(r, d / status))
    return out


@pytest.mark.parametrize("status", ["start_in_zone", "node_limit"])
def test_failed_plan_report_says_why(failed: dict[str, tuple[PlanResult, Path, Path]], status: str) -> None:
    r, tj, rep = failed[status]
    text = rep.read_text(encoding="utf-8")
    assert f"**Status: `{status}`: no trajectory.**" in text
    why = text.split("## Why it failed\n\n", 1)[1].split("\n", 1)[0]
    assert why == r.failure_reason == json.loads(tj.read_text())["failure_reason"]
    rows = table_rows(text, "Metrics")
    metrics = flatten(json.loads(tj.read_text())["metrics"])
    assert {k: v[2] for k, v in rows.items()} == metrics
    assert "length_m" not in rows
    links = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text)
    assert "figures/fig1_trajectory_local.png" in links
    assert all((rep.parent / link).is_file() for link in links)
    assert "| safety margin | 30.0 m |" in text, "a small UAV's lengths are in metres"


def test_clearance_close_to_the_margin_shows_enough_digits() -> None:
    s = length_scale(150.0)
    assert s.fmt_vs(30.0004, 30.0) == "30.0004 m"
    assert s.fmt_vs(35.26, 30.0) == s.fmt(35.26) == "35.3 m"
    assert length_scale(90_000.0).fmt_vs(5000.4, 5000.0) == "5.0004 km"


@pytest.fixture(scope="module")
def cli_plan_folder(paper_mission_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder ``gcsplan plan`` (figures on) wrote for the paper mission; it must hold report.md."""
    out = tmp_path_factory.mktemp("cli-plan")
    assert main(["plan", str(paper_mission_path), "-o", str(out), "-q"]) == 0
    assert (out / "report.md").is_file(), "gcsplan plan must write report.md next to trajectory.json"
    return out


def test_cli_report_matches_trajectory_json(cli_plan_folder: Path) -> None:
    """End to end through ``gcsplan plan``: the report's metrics are trajectory.json's."""
    tmp_path = cli_plan_folder
    rep = tmp_path / "report.md"
    metrics = flatten(json.loads((tmp_path / "trajectory.json").read_text())["metrics"])
    rows = table_rows(rep.read_text(encoding="utf-8"), "Metrics")
    assert {k: v[2] for k, v in rows.items()} == metrics
    assert (tmp_path / "figures" / "fig1_trajectory_local.png").is_file()
    assert PlanStatus.SOLVED.value in rep.read_text(encoding="utf-8")
