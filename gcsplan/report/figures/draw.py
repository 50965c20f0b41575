"""Every figure that applies to a plan, written into ``figures/``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from matplotlib.figure import Figure

from gcsplan.report.figures.clearance import figure_clearance
from gcsplan.report.figures.common import (
    FIGURE_NAMES,
    gc_paused,
    has_zones,
    save_figure,
)
from gcsplan.report.figures.heading import figure_heading_curvature
from gcsplan.report.figures.maps import figure_geographic, figure_local
from gcsplan.report.figures.search import figure_search
from gcsplan.result import PlanResult
from gcsplan.units import FloatArray


def draw_figures(
    result: PlanResult,
    outdir: Path,
    *,
    waypoints_latlon: FloatArray | None = None,
    flown_xy_m: FloatArray | None = None,
    extra: Mapping[str, object] | None = None,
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
    out: list[Path] = []

    def emit(num: int, fig: Figure) -> None:
        out.append(save_figure(fig, folder / f"{FIGURE_NAMES[num]}.png"))

    with gc_paused():
        emit(1, figure_local(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m, extra=extra))
        emit(2, figure_geographic(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m))
        if result.trajectory is not None:
            if has_zones(result):  # clearance to nothing is not a figure
                emit(3, figure_clearance(result, flown_xy_m=flown_xy_m))
            emit(4, figure_heading_curvature(result))
        if result.search.trace.x_m.size:
            emit(5, figure_search(result))
    # a figure this plan does not have must not survive from an earlier run into the same folder
    for stem in FIGURE_NAMES.values():
        stale = folder / f"{stem}.png"
        if stale not in out:
            stale.unlink(missing_ok=True)
    return out
