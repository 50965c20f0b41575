"""Figure 4: heading and curvature × R_min along the track."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MaxNLocator

from gcsplan.report.figures.common import (
    DPI,
    ZONE_EDGE,
    draw_step,
    figure_style,
    sampled_runs,
    source_spans,
)
from gcsplan.report.figures.layout import Row, arrange
from gcsplan.result import PlanResult
from gcsplan.units import length_scale, yaw_rad_to_heading_deg_array


def _heading_axis_formatter(v: float, _pos: int) -> str:
    return f"{v % 360.0:.0f}°"


def figure_heading_curvature(result: PlanResult) -> Figure:
    """Figure 4: heading (compass degrees) and curvature × R_min along the track (paper Fig. 3).

    (a) True heading (clockwise from true north, as ``heading_deg`` in trajectory.json) and grid
    heading (clockwise from grid north of the local plane, ``grid_heading_deg``), with the required
    start and goal headings in the mission's reference. (b) Curvature × R_min with the ±1 limits and
    the primitive levels.

    Parameters
    ----------
    result : PlanResult
        A solved plan.

    Raises
    ------
    ValueError
        When the plan has no trajectory.
    """
    traj = result.trajectory
    if traj is None:
        raise ValueError("figure 4 needs a trajectory; the plan failed")
    with figure_style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        r = result.problem.min_turn_radius_m
        step = min(result.config.output_step_m, traj.length_m / 3000.0)
        smp = traj.sample(step)
        grid = np.degrees(np.unwrap(np.radians(yaw_rad_to_heading_deg_array(smp[:, 3]))))
        grid -= 360.0 * math.floor(grid[0] / 360.0)
        true = result.frame.grid_yaw_to_true_heading_deg_array(smp[:, 1], smp[:, 2], smp[:, 3])
        true = grid + (np.mod(true - grid + 180.0, 360.0) - 180.0)
        runs = sampled_runs(traj, draw_step(result))
        fig = Figure(figsize=(10.5, 7.5), dpi=DPI)
        ax, kx = fig.subplots(2, 1, sharex=True)
        handles = source_spans(ax, runs, scale)
        source_spans(kx, runs, scale)
        s = smp[:, 0] / f
        ax.plot(s, true, color="#2166ac", lw=1.8, label="true heading (from true north)")
        if float(np.abs(true - grid).max()) > 0.05:
            ax.plot(s, grid, color="#4d4d4d", lw=1.2, ls="--", label="grid heading (from grid north of the plane)")
        ref = result.mission.heading_reference
        req = true if ref == "true" else grid
        for at, h, name in ((0.0, result.mission.start.heading_deg, "start"),
                            (traj.length_m, result.mission.goal.heading_deg, "goal")):
            near = req[0] if at == 0.0 else req[-1]
            shown = near + (((h - near) + 180.0) % 360.0 - 180.0)
            ax.plot([at / f], [shown], marker="o", ms=8, mfc="none", mec="black", mew=1.5, ls="none")
            ax.annotate(f"required {name} {h:g}° ({ref})", (at / f, shown), xytext=(8 if at == 0.0 else -8, 10),
                        textcoords="offset points", ha="left" if at == 0.0 else "right", fontsize=8.5)
        ax.yaxis.set_major_formatter(FuncFormatter(_heading_axis_formatter))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]))
        lo, hi = float(min(true.min(), grid.min())), float(max(true.max(), grid.max()))
        padh = max(5.0, 0.12 * (hi - lo))
        ax.set_ylim(lo - padh, hi + padh)
        ax.set_ylabel("heading (compass deg, clockwise)")
        ax.set_title("(a) heading along the track")
        h, _ = ax.get_legend_handles_labels()
        ax.legend(handles=h + handles, loc="best", fontsize=8.5)

        edges = np.asarray(traj.segment_starts_m, dtype=np.float64)
        kr = np.array([sg.curvature_1pm * r for sg in traj.segments], dtype=np.float64)
        kx.stairs(kr, edges / f, color="#2166ac", lw=1.8, baseline=None, label="curvature × R_min")
        for lvl in result.config.curvature_fractions:
            if abs(abs(lvl) - 1.0) > 1e-12 and lvl != 0.0:
                kx.axhline(lvl, color="#999999", lw=0.6, ls=":")
        kx.axhline(1.0, color=ZONE_EDGE, ls="--", lw=1.3, label="limits ±1 (R = R_min)")
        kx.axhline(-1.0, color=ZONE_EDGE, ls="--", lw=1.3)
        kx.set_ylim(-1.3, 1.8)
        kx.set_xlim(0.0, traj.length_m / f)
        kx.set_xlabel(f"distance along track s ({scale.unit})")
        kx.set_ylabel("curvature × R_min (+ = left)")
        kx.set_title(f"(b) normalised curvature (R_min = {scale.fmt(r, 1)}; dotted: primitive levels)")
        kx.legend(loc="upper center", ncol=2, fontsize=8.5)
        title = fig.suptitle(f"{result.mission.name}: kinematic-constraint verification")
        arrange(fig, [Row((ax,)), Row((kx,))], title=title)
    return fig
