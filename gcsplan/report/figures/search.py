"""Figure 5: the search: expanded nodes over the map, g/h/f and the OPEN size per expansion."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.ticker import FuncFormatter, MaxNLocator

from gcsplan.report.figures.common import (
    DPI,
    draw_step,
    fig_size_for,
    figure_style,
    map_extent,
    sampled_runs,
    wrap,
)
from gcsplan.report.figures.layout import Row, arrange
from gcsplan.report.figures.maps import MapDraw, local_axes_labels
from gcsplan.result import PlanResult
from gcsplan.units import length_scale


def _thousands(v: float, _pos: int) -> str:
    return f"{v:,.0f}"



def figure_search(result: PlanResult) -> Figure:
    """Figure 5: the search (paper Figs. 4 and 5).

    (a) Expanded nodes over the map coloured by expansion order, with the final path, the zones,
    the search region and the terminal-connection distance around B. (b) g, h, f per expansion.
    (c) OPEN size per expansion.

    Parameters
    ----------
    result : PlanResult
        The plan, solved or failed, whose search expanded at least one node.

    Raises
    ------
    ValueError
        When the search expanded no node (e.g. the start is inside a zone).
    """
    t = result.search.trace
    n = int(t.x_m.shape[0])
    if n == 0:
        raise ValueError("figure 5 needs at least one expanded node")
    with figure_style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        traj = result.trajectory
        runs = sampled_runs(traj, draw_step(result)) if traj is not None else []
        nodes = np.column_stack([t.x_m, t.y_m])
        reg = result.problem.region(result.config.region_margin_m)
        corners = np.array([[reg.x_min_m, reg.y_min_m], [reg.x_max_m, reg.y_max_m]])
        # the search region is shown when it matters: a failed search, or nodes reaching its edge
        near = 0.05 * max(reg.x_max_m - reg.x_min_m, reg.y_max_m - reg.y_min_m)
        show_region = not result.solved or bool(
            (t.x_m.min() < reg.x_min_m + near) or (t.x_m.max() > reg.x_max_m - near)
            or (t.y_m.min() < reg.y_min_m + near) or (t.y_m.max() > reg.y_max_m - near))
        ext, arrow_m = map_extent(result, runs, [nodes, corners] if show_region else [nodes])
        map_h = fig_size_for(ext, 11.0, 1.4)[1]
        fig = Figure(figsize=(12.0, map_h + 4.4), dpi=DPI)
        ax = fig.add_subplot(2, 1, 1)
        cx = fig.add_subplot(2, 2, 3)
        ox = fig.add_subplot(2, 2, 4)
        md = MapDraw(result, ax, scale, geo=False)
        md.zones()
        if show_region:
            ax.add_patch(Rectangle((reg.x_min_m / f, reg.y_min_m / f), (reg.x_max_m - reg.x_min_m) / f,
                                   (reg.y_max_m - reg.y_min_m) / f, fill=False, ls="-.", lw=1.0, edgecolor="#666666",
                                   gid="region"))
            md.handles.append(Line2D([], [], ls="-.", lw=1.0, color="#666666", label="search region"))
        g = result.problem.goal
        ax.add_patch(Circle((g.x_m / f, g.y_m / f), result.config.connect_distance_m / f, fill=False, ls=":",
                            lw=1.2, edgecolor="#2d004b"))
        dc = scale.fmt(result.config.connect_distance_m, 0)
        md.handles.append(Line2D([], [], ls=":", lw=1.2, color="#2d004b",
                                 label=f"Dubins connection distance D_c ({dc})"))
        md.explored(fig, size=10.0)
        md.path(runs, color="black", label="final trajectory", lw=1.5)
        md.endpoints(arrow_m)
        ax.set_xlim(ext[0] / f, ext[1] / f)
        ax.set_ylim(ext[2] / f, ext[3] / f)
        local_axes_labels(ax, scale)
        ax.set_title("(a) expanded nodes coloured by expansion order, and the final trajectory")

        stride = max(1, math.ceil(n / 200_000))
        i = np.arange(0, n, stride)
        cx.plot(i, t.g_m[i] / f, color="#1b9e77", lw=1.3, label="g (length so far)")
        cx.plot(i, t.h_m[i] / f, color="#d95f02", lw=1.3, label="h (Dubins length to B)")
        cx.plot(i, t.f_m[i] / f, color="#7570b3", lw=1.5, label=f"f = g + {result.config.heuristic_weight:g} h")
        top_c = float(np.nanmax(np.concatenate([t.g_m, t.h_m, t.f_m]))) / f
        cx.set_ylim(0.0, top_c * 1.28 + 1e-9)
        cx.set_xlabel("expansion index")
        cx.set_ylabel(f"cost ({scale.unit})")
        cx.set_title("(b) g, h and f of each expanded node")
        cx.legend(loc="upper center", ncol=3, fontsize=8.5)
        ox.plot(i, t.open_size[i], color="#444444", lw=1.3)
        ox.set_xlabel("expansion index")
        ox.set_ylabel("OPEN size (nodes)")
        ox.set_title("(c) size of OPEN when each node was expanded")
        ox.set_ylim(bottom=0.0)
        for axis in (cx, ox):
            axis.xaxis.set_major_locator(MaxNLocator(nbins=6, integer=True, steps=[1, 2, 5, 10]))
            axis.xaxis.set_major_formatter(FuncFormatter(_thousands))
            axis.set_xlim(0, max(n - 1, 1))
        s = result.metrics.search
        title = fig.suptitle(f"{result.mission.name}: weighted kinematic A*: {s.expanded_nodes:,} expanded, "
                             f"{s.generated_nodes:,} generated, OPEN {s.open_size_at_end:,} at the end"
                             + ("" if result.solved else "\n" + wrap(f"FAILED ({result.status.value}): "
                                                                      f"{result.failure_reason}", 120)))
        # the map gets its height from the map's extent (as the figure does), the plots below ~3 in
        arrange(fig, [md.row(fig, weight=map_h - 1.4), Row((cx, ox), weight=3.0)], title=title)
    return fig

