"""Every figure that applies to a plan, written into ``figures/``, on two cores when two are there.

The five figures take about 1 s of CPU together, most of it matplotlib's text layout and Agg
rendering, and none of them needs another. With two or more cores (and ``fork``), the process forks
once: the child draws figures 3 and 5 (the two heaviest) and exits, the parent draws 1, 2 and 4 and
waits for it. The bytes are the same either way (the child runs the same code on the same objects).
A child that fails or is killed costs nothing but time: the parent draws its figures itself, so an
error (a full disk, say) is raised by the parent as usual. Processes that already share the machine's
cores (the workers of a ``gcsplan plan DIR -j N`` batch, any ``multiprocessing`` child) draw in one
process.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from matplotlib.figure import Figure

from gcsplan.process import collection_paused
from gcsplan.report.figures.clearance import figure_clearance
from gcsplan.report.figures.common import (
    FIGURE_NAMES,
    has_zones,
    save_figure,
)
from gcsplan.report.figures.heading import figure_heading_curvature
from gcsplan.report.figures.maps import figure_geographic, figure_local
from gcsplan.report.figures.search import figure_search
from gcsplan.report.forked import child_succeeded, figure_processes, fork_child, remove_partial
from gcsplan.result import PlanResult
from gcsplan.units import FloatArray


def draw_figures(
    result: PlanResult,
    outdir: Path,
    *,
    waypoints_latlon: FloatArray | None = None,
    flown_xy_m: FloatArray | None = None,
    extra: Mapping[str, object] | None = None,
    processes: int | None = 1,
) -> list[Path]:
    """Draw every figure that applies to ``result`` into ``outdir/figures/`` and return the paths.

    A solved plan gets figures 1-5 (3 only when there are zones); a failed plan gets 1, 2 and
    (when the search expanded a node) 5. Figures of an earlier run in the same folder that this
    plan does not have are removed.

    Parameters
    ----------
    result : PlanResult
        The plan, solved or failed.
    outdir : Path
        The output folder; PNGs go to its ``figures/`` subfolder (created when missing).
    waypoints_latlon : FloatArray, optional
        Mission waypoints, shape (N, 2): (lat_deg, lon_deg), drawn as markers on figures 1 and 2.
    flown_xy_m : FloatArray, optional
        The simulated as-flown track in the local frame, shape (N, 2): (east_m, north_m), drawn on
        figures 1-3.
    extra : mapping, optional
        Facts (e.g. item count, as-flown minimum clearance) shown in a box on figure 1, formatted by
        their key's unit suffix.
    processes : int, optional
        1 (the default: a library call forks nothing) draws every figure in this process, 2 forks a child
        for figures 3 and 5; None lets :func:`gcsplan.report.forked.figure_processes` decide (2 on Linux
        with two or more cores, no other thread, outside worker processes), as the command line does.

    Returns
    -------
    list of Path
        The PNG files written, in figure order.

    Raises
    ------
    ExportError
        When a file cannot be written.
    """
    folder = Path(outdir) / "figures"
    jobs: dict[int, Callable[[], Figure]] = {
        1: lambda: figure_local(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m, extra=extra),
        2: lambda: figure_geographic(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m),
    }
    if result.trajectory is not None:
        if has_zones(result):  # clearance to nothing is not a figure
            jobs[3] = lambda: figure_clearance(result, flown_xy_m=flown_xy_m)
        jobs[4] = lambda: figure_heading_curvature(result)
    if result.search.trace.x_m.size:
        jobs[5] = lambda: figure_search(result)
    paths = {num: folder / f"{FIGURE_NAMES[num]}.png" for num in jobs}

    def draw(nums: list[int]) -> None:
        for num in nums:
            save_figure(jobs[num](), paths[num])

    with collection_paused():  # tens of thousands of short-lived artists: walking the heap for them finds little
        theirs = [n for n in CHILD_FIGURES if n in jobs] if figure_processes(processes) > 1 else []
        mine = [n for n in jobs if n not in theirs]
        if len(mine) == 0 or len(theirs) == 0:
            draw(list(jobs))
        else:
            pid = fork_child(lambda: draw(theirs))
            try:
                draw(mine)
            finally:
                ok = pid is not None and child_succeeded(pid)
            if not ok:  # the child failed or could not start: its figures are drawn here (errors raise here)
                remove_partial(folder, [paths[n].name for n in theirs])
                draw(theirs)
    out = [paths[num] for num in sorted(jobs)]
    # a figure this plan does not have must not survive from an earlier run into the same folder
    for stem in FIGURE_NAMES.values():
        stale = folder / f"{stem}.png"
        if stale not in out:
            stale.unlink(missing_ok=True)
    return out


#: the figures a forked child draws: the clearance profile and the search (about half of the drawing time)
CHILD_FIGURES = (3, 5)
