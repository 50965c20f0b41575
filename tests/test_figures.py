"""Figures: produced for the paper mission and for failed plans, readable on their own, deterministic."""

from __future__ import annotations

import dataclasses
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from gcsplan import load_mission, plan
from gcsplan.planner.problem import PlanStatus
from gcsplan.report.figures import (
    FIGURE_NAMES,
    draw_figures,
    figure_clearance,
    figure_heading_curvature,
    figure_local,
    figure_search,
    save_figure,
)
from gcsplan.report.figures.maps import EXPLORED_CELLS, covered_last
from gcsplan.report.forked import BackgroundFigures
from gcsplan.result import PlanResult
from gcsplan.trajectory import Trajectory
from tests.helpers import small_mission, write_mission

REPO = Path(__file__).resolve().parent.parent


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the PNG header; fails on anything that is not a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def all_text(fig: Figure) -> str:
    """Every piece of text drawn in a figure (titles, labels, legends, annotations)."""
    return "\n".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")))


def by_gid(fig: Figure, gid: str) -> list[object]:
    return list(fig.findobj(lambda a: getattr(a, "get_gid", lambda: None)() == gid))


@pytest.fixture(scope="module")
def paper(paper_mission_path: Path) -> PlanResult:
    r = plan(load_mission(paper_mission_path))
    assert r.solved
    return r


@pytest.fixture(scope="module")
def failed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, PlanResult]:
    d = tmp_path_factory.mktemp("failed-missions")
    start_in = small_mission(name="start-in-zone",
                             no_fly_zones=[{"name": "tower", "lat_deg": 47.0, "lon_deg": 8.0005, "radius_m": 150.0}])
    out = {
        "start_in_zone": plan(load_mission(write_mission(d, start_in, "a.yaml"))),
        "node_limit": plan(load_mission(write_mission(d, small_mission(name="tiny-limit",
                                                                        planner={"node_limit": 40}), "b.yaml"))),
    }
    assert out["start_in_zone"].status is PlanStatus.START_IN_ZONE
    assert out["node_limit"].status is PlanStatus.NODE_LIMIT
    assert out["node_limit"].search.trace.x_m.size > 0
    return out


@pytest.fixture(scope="module")
def paper_pngs(paper: PlanResult, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    out = tmp_path_factory.mktemp("paper-figs")
    smp = paper.trajectory.sample(paper.config.output_step_m * 10) if paper.trajectory else np.zeros((0, 5))
    lat, lon = paper.frame.to_geodetic(smp[:, 1], smp[:, 2])
    return draw_figures(paper, out, waypoints_latlon=np.column_stack([lat, lon]), flown_xy_m=smp[:, 1:3],
                        extra={"mission_items": len(smp)})


def test_paper_gets_all_five_figures(paper_pngs: list[Path]) -> None:
    assert [p.stem for p in paper_pngs] == [FIGURE_NAMES[i] for i in range(1, 6)]
    for p in paper_pngs:
        assert p.parent.name == "figures"
        w, h = png_size(p)
        assert 900 <= w <= 2500 and 350 <= h <= 2000, (p.name, w, h)
        assert p.stat().st_size > 30_000, f"{p.name} is suspiciously small (empty plot?)"
    assert not list(paper_pngs[0].parent.glob(".*.tmp")), "no temporary files are left behind"


def test_local_map_elements(paper: PlanResult) -> None:
    smp = paper.trajectory.sample(20_000.0) if paper.trajectory else np.zeros((0, 5))
    lat, lon = paper.frame.to_geodetic(smp[:, 1], smp[:, 2])
    flown = smp[:, 1:3] + 500.0
    fig = figure_local(paper, waypoints_latlon=np.column_stack([lat, lon]), flown_xy_m=flown)
    ax = fig.axes[0]
    zones = [a for a in by_gid(fig, "zone") if isinstance(a, Circle)]
    rings = [a for a in by_gid(fig, "margin") if isinstance(a, Circle)]
    assert len(zones) == len(rings) == 4
    assert all(r.get_linestyle() == "--" for r in rings)
    # km because R_min = 90 km; radii drawn in km
    assert sorted(round(z.get_radius(), 6) for z in zones) == [15.0, 30.0, 40.0, 50.0]
    assert sorted(round(r.get_radius(), 6) for r in rings) == [20.0, 35.0, 45.0, 55.0]
    assert ax.get_xlabel() == "east of A (km)" and ax.get_ylabel() == "north of A (km)"
    assert ax.get_aspect() == 1.0
    assert by_gid(fig, "path-search") and by_gid(fig, "path-dubins")
    # the waypoint markers are the lat/lon list converted back to the local frame
    (wp,) = by_gid(fig, "waypoints")
    np.testing.assert_allclose(wp.get_xdata(), smp[:, 1] / 1000.0, atol=1e-6)
    np.testing.assert_allclose(wp.get_ydata(), smp[:, 2] / 1000.0, atol=1e-6)
    (fl,) = by_gid(fig, "flown")
    np.testing.assert_allclose(fl.get_xdata(), flown[:, 0] / 1000.0)
    text = all_text(fig)
    for needed in ("A* primitive chain", "Dubins terminal connection", "no-fly zone", "safety margin",
                   "mission waypoints", "as flown", "min clearance 5.", "A start / heading", "B goal / heading"):
        assert needed in text, needed
    assert len(ax.texts) >= 4 + 2, "zone names and the A/B labels are written on the map"


def test_shortcut_segments_are_distinguished(paper: PlanResult) -> None:
    assert paper.trajectory is not None
    segs = list(paper.trajectory.segments)
    segs[3:6] = [dataclasses.replace(s, source="shortcut") for s in segs[3:6]]
    r = dataclasses.replace(paper, trajectory=Trajectory(segs))
    fig = figure_local(r)
    assert by_gid(fig, "path-shortcut")
    assert "shortcut" in all_text(fig)
    assert "shortcut (span)" in all_text(figure_heading_curvature(r))


def test_clearance_figure_marks_the_exact_minimum(paper: PlanResult) -> None:
    fig = figure_clearance(paper)
    m = paper.metrics.as_dict()
    star = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label().startswith("global minimum")]
    assert star, "the global minimum is marked"
    assert star[0].get_xdata()[0] == pytest.approx(m["min_clearance_at_m"] / 1000.0)
    assert star[0].get_ydata()[0] == pytest.approx(m["min_clearance_m"] / 1000.0)
    margin = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label().startswith("safety margin")]
    assert margin and margin[0].get_ydata()[0] == pytest.approx(5.0)
    bars = fig.axes[-1].patches
    heights = sorted(round(b.get_height(), 6) for b in bars)
    assert heights == sorted(round(v / 1000.0, 6) for v in m["zone_min_clearance_m"].values())
    assert "(km)" in fig.axes[0].get_ylabel()


def test_heading_curvature_limits(paper: PlanResult) -> None:
    fig = figure_heading_curvature(paper)
    hx, kx = fig.axes[:2]
    assert "compass" in hx.get_ylabel()
    assert "true north" in all_text(fig) and "grid north" in all_text(fig)
    limits = sorted(ln.get_ydata()[0] for ln in kx.get_lines() if ln.get_linestyle() == "--")
    assert limits == [-1.0, 1.0]
    (stairs,) = [p for p in kx.patches if p.get_label() == "curvature × R_min"]
    assert stairs is not None


def test_search_figure(paper: PlanResult) -> None:
    fig = figure_search(paper)
    (sc,) = [c for c in by_gid(fig, "explored") if isinstance(c, PathCollection)]
    n = paper.metrics.search.expanded_nodes
    kept = np.asarray(sc.get_array()).astype(np.intp)  # coloured by expansion order: the indices of the drawn nodes
    assert kept.shape[0] == sc.get_offsets().shape[0] <= n and kept[-1] == n - 1
    assert np.all(np.diff(kept) > 0), "drawn in expansion order"
    t = paper.search.trace
    xy = np.column_stack([t.x_m, t.y_m])
    cell = float(np.max(np.ptp(xy, axis=0))) / EXPLORED_CELLS
    for i in sorted(set(range(n)) - set(kept.tolist())):  # every node left out is under a later one
        later = xy[kept[kept > i]]
        assert np.min(np.max(np.abs(later - xy[i]), axis=1)) < cell, f"node {i} is neither drawn nor covered"
    text = all_text(fig)
    for needed in ("g (length so far)", "h (Dubins length to B)", "f = g + 1.25 h", "OPEN size (nodes)",
                   "expansion index", "expansion order", "final trajectory"):
        assert needed in text, needed


def test_failed_start_in_zone_gets_a_map_with_the_reason(failed: dict[str, PlanResult], tmp_path: Path) -> None:
    r = failed["start_in_zone"]
    pngs = draw_figures(r, tmp_path)
    assert [p.stem for p in pngs] == [FIGURE_NAMES[1], FIGURE_NAMES[2]]
    fig = figure_local(r)
    title = fig.axes[0].get_title().replace("\n", " ")
    assert "FAILED (start_in_zone)" in title and "start is inside no-fly zone 'tower'" in title
    assert len([a for a in by_gid(fig, "zone") if isinstance(a, Circle)]) == 1
    assert fig.axes[0].get_xlabel() == "east of A (m)", "a 150 m turn radius is shown in metres"
    for p in pngs:
        assert png_size(p)[0] >= 900


def test_failed_search_shows_zones_and_explored_nodes(failed: dict[str, PlanResult], tmp_path: Path) -> None:
    r = failed["node_limit"]
    pngs = draw_figures(r, tmp_path)
    assert [p.stem for p in pngs] == [FIGURE_NAMES[1], FIGURE_NAMES[2], FIGURE_NAMES[5]]
    fig = figure_local(r)
    (sc,) = [c for c in by_gid(fig, "explored") if isinstance(c, PathCollection)]
    assert 0 < sc.get_offsets().shape[0] <= r.metrics.search.expanded_nodes
    assert [a for a in by_gid(fig, "zone") if isinstance(a, Circle)]
    assert "node limit reached" in fig.axes[0].get_title()
    assert "node limit reached" in all_text(figure_search(r))
    assert by_gid(figure_search(r), "region"), "a failed search shows the search region it was confined to"
    with pytest.raises(ValueError, match="trajectory"):
        figure_clearance(r)


def test_stale_figures_are_removed(paper: PlanResult, failed: dict[str, PlanResult], tmp_path: Path) -> None:
    save_figure(figure_local(paper), tmp_path / "figures" / f"{FIGURE_NAMES[3]}.png")
    draw_figures(failed["start_in_zone"], tmp_path)
    assert not (tmp_path / "figures" / f"{FIGURE_NAMES[3]}.png").exists()


def test_png_bytes_are_reproducible(failed: dict[str, PlanResult], tmp_path: Path) -> None:
    r = failed["node_limit"]
    a = save_figure(figure_local(r), tmp_path / "a.png").read_bytes()
    b = save_figure(figure_local(r), tmp_path / "b.png").read_bytes()
    assert a == b
    assert b"Software" not in a and b"matplotlib" not in a.lower()


def test_no_display_and_no_pyplot_needed(tmp_path: Path) -> None:
    """Drawing works with an interactive backend configured and no display, and never imports pyplot."""
    m = write_mission(tmp_path, small_mission(name="headless", planner={"node_limit": 40}))
    code = (
        "import sys; from pathlib import Path; import gcsplan; from gcsplan.report.figures import draw_figures; "
        f"r = gcsplan.plan(gcsplan.load_mission({str(m)!r})); "
        f"print(len(draw_figures(r, Path({str(tmp_path)!r})))); print('matplotlib.pyplot' in sys.modules)"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "TkAgg"
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=REPO,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["3", "False"]


def test_figures_drawn_on_two_processes_are_the_same_bytes(paper: PlanResult, tmp_path: Path) -> None:
    one = draw_figures(paper, tmp_path / "one", processes=1)
    two = draw_figures(paper, tmp_path / "two", processes=2)
    assert [p.name for p in one] == [p.name for p in two] == [f"{FIGURE_NAMES[n]}.png" for n in range(1, 6)]
    for a, b in zip(one, two, strict=True):
        assert a.read_bytes() == b.read_bytes(), f"{a.name} differs when drawn by the forked child"
    assert sorted(p.name for p in (tmp_path / "two" / "figures").iterdir()) == sorted(p.name for p in two)


def test_a_failing_drawing_child_costs_only_time(paper: PlanResult, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """The child's figures (3 and 5) fail in the child only: the parent draws them itself, same bytes."""
    import gcsplan.report.figures.draw as draw_module

    parent = os.getpid()
    real_clearance = draw_module.figure_clearance
    drawn_here: list[int] = []

    def clearance_failing_in_child(*args: object, **kwargs: object) -> Figure:
        if os.getpid() != parent:
            raise RuntimeError("the child cannot draw")
        drawn_here.append(1)
        return real_clearance(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(draw_module, "figure_clearance", clearance_failing_in_child)
    two = draw_figures(paper, tmp_path / "two", processes=2)
    assert drawn_here == [1], "the parent drew the failed child's clearance figure"
    one = draw_figures(paper, tmp_path / "one", processes=1)
    assert [p.read_bytes() for p in two] == [p.read_bytes() for p in one]
    assert not list((tmp_path / "two" / "figures").glob(".*.tmp")), "no temporary file is left behind"


def test_figures_are_drawn_in_one_process_where_a_fork_is_not_safe() -> None:
    import threading

    from gcsplan.report.forked import figure_processes

    assert figure_processes(1) == 1
    assert figure_processes(2) == 2
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        assert figure_processes() == 1, "another thread is running: no fork"
    finally:
        stop.set()
        other.join()


def _drawer_or_skip(processes: int = 2) -> BackgroundFigures:
    drawer = BackgroundFigures.start(processes)
    if drawer is None:
        pytest.skip("no fork on this platform")
    return drawer


def test_the_background_drawer_writes_the_same_figures(paper: PlanResult, tmp_path: Path) -> None:
    here = draw_figures(paper, tmp_path / "here", processes=1)
    with _drawer_or_skip() as drawer:
        there = drawer.draw(paper, tmp_path / "there")
    assert [p.relative_to(tmp_path / "there") for p in there] == [p.relative_to(tmp_path / "here") for p in here]
    assert [p.read_bytes() for p in there] == [p.read_bytes() for p in here]


def test_a_killed_background_drawer_costs_only_time(paper: PlanResult, tmp_path: Path) -> None:
    import signal

    here = draw_figures(paper, tmp_path / "here", processes=1)
    with _drawer_or_skip() as drawer:
        assert drawer._pid is not None
        os.kill(drawer._pid, signal.SIGKILL)
        there = drawer.draw(paper, tmp_path / "there")  # drawn in this process instead
    assert [p.read_bytes() for p in there] == [p.read_bytes() for p in here]


def test_a_background_drawer_given_no_plan_writes_nothing_and_exits(tmp_path: Path) -> None:
    drawer = _drawer_or_skip()
    pid = drawer._pid
    drawer.close()  # e.g. the planning raised: the drawer sees the closed pipe and exits
    assert pid is not None
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # already reaped
    assert not (tmp_path / "figures").exists()


def test_covered_last_keeps_the_last_point_of_each_cell() -> None:
    xy = np.array([[0.0, 0.0], [10.0, 10.0], [0.001, 0.0], [5.0, 5.0], [10.0, 10.0], [0.0, 10.0]])
    np.testing.assert_array_equal(covered_last(xy, 1000), [2, 3, 4, 5])
    np.testing.assert_array_equal(covered_last(xy[:1], 1000), [0])
    np.testing.assert_array_equal(covered_last(np.zeros((3, 2)), 1000), [2])
    spread = np.column_stack([np.arange(50.0), np.zeros(50)])
    np.testing.assert_array_equal(covered_last(spread, 1000), np.arange(50)), "distinct cells: all kept"


def test_a_hanging_background_drawer_is_stopped_and_the_figures_drawn_here(
        paper: PlanResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import signal
    import time

    import gcsplan.report.forked as forked

    monkeypatch.setattr(forked, "DRAWER_TIMEOUT_S", 0.5)
    assert paper.trajectory is not None
    xy = paper.trajectory.sample(paper.config.output_step_m)[:, 1:3]
    flown = np.repeat(xy, max(1, 200_000 // xy.shape[0]), axis=0)  # megabytes: more than a pipe holds
    here = draw_figures(paper, tmp_path / "here", flown_xy_m=flown, processes=1)
    with _drawer_or_skip() as drawer:
        assert drawer._pid is not None
        os.kill(drawer._pid, signal.SIGSTOP)  # it never reads the plan, never answers
        t0 = time.monotonic()
        there = drawer.draw(paper, tmp_path / "there", flown_xy_m=flown)
    assert time.monotonic() - t0 < 60.0
    assert [p.read_bytes() for p in there] == [p.read_bytes() for p in here]
