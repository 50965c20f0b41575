"""Figure 3: clearance to the nearest zone along the track, and the minimum per zone."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from gcsplan.report.figures.common import (
    DPI,
    FLOWN_COLOR,
    ZONE_EDGE,
    ZONE_FACE,
    Run,
    draw_step,
    figure_style,
    flown_track,
    nearest_clearance,
    sampled_runs,
    source_spans,
    track_distance,
    zone_clearances,
)
from gcsplan.report.figures.layout import Row, arrange
from gcsplan.result import PlanResult
from gcsplan.units import FloatArray, LengthScale, length_scale

_LABEL_BOX: dict[str, Any] = {"boxstyle": "round,pad=0.15", "facecolor": "white", "alpha": 0.75, "edgecolor": "none"}


def _clearance_panel(ax: Axes, result: PlanResult, scale: LengthScale, smp: FloatArray, clr: FloatArray,
                     fl: FloatArray | None, runs: list[Run], *, ymax: float, label_zones: bool,
                     legend: bool = True) -> None:
    """One clearance-along-track panel up to ``ymax`` (display units)."""
    f = scale.factor_m
    m = result.metrics
    margin = result.problem.margin_m
    handles = source_spans(ax, runs, scale)
    ax.plot(smp[:, 0] / f, clr / f, color="#2166ac", lw=1.8, label="planned path (nearest zone)")
    if fl is not None:
        ax.plot(track_distance(fl) / f, nearest_clearance(result, fl) / f, color=FLOWN_COLOR, lw=1.2, ls=(0, (4, 2)),
                label="as flown (simulated), along its own track")
    ax.axhline(margin / f, color=ZONE_EDGE, ls="--", lw=1.3, label=f"safety margin {scale.fmt(margin, 1)}")
    ax.axhspan(0.0, margin / f, color=ZONE_FACE, alpha=0.12, lw=0)
    c = m.clearances
    zat = c.zone_min_clearance_at_m if c is not None else {}
    zmin = c.zone_min_clearance_m if c is not None else {}
    first = True
    for name, v in zmin.items():
        if (c is not None and name == c.min_clearance_zone) or v / f > ymax:
            continue
        ax.plot([zat[name] / f], [v / f], marker="v", color="#555555", ms=6, ls="none",
                label="minimum per zone" if first else None)
        first = False
        if label_zones:
            ax.annotate(f"{name}\n{scale.fmt_vs(v, margin)}", (zat[name] / f, v / f), xytext=(0, 9),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8, color="#333333",
                        bbox=_LABEL_BOX)
    if c is not None and math.isfinite(c.min_clearance_m):
        x, y = c.min_clearance_at_m / f, c.min_clearance_m / f
        gmin = scale.fmt_vs(c.min_clearance_m, margin)
        ax.plot([x], [y], marker="*", ms=14, color="gold", mec="black", ls="none", zorder=6,
                label=f"global minimum {gmin} ({c.min_clearance_zone}) "
                      f"at s = {scale.fmt(c.min_clearance_at_m, 1)}")
        if label_zones:
            ax.annotate(f"{c.min_clearance_zone}\n{gmin}", (x, y), xytext=(0, 9),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8, fontweight="bold",
                        bbox=_LABEL_BOX)
    ax.set_ylim(0.0, ymax)
    ax.set_xlim(0.0, float(smp[-1, 0]) / f)
    ax.set_xlabel(f"distance along track s ({scale.unit})")
    ax.set_ylabel(f"clearance to nearest zone edge ({scale.unit})")
    if legend:
        h, _ = ax.get_legend_handles_labels()
        ax.legend(handles=h + handles, loc="upper center", fontsize=8.5, ncol=2, framealpha=0.9)


def figure_clearance(result: PlanResult, *, flown_xy_m: FloatArray | None = None) -> Figure:
    """Figure 3: clearance to the nearest zone along the track, and the minimum per zone (paper Fig. 2).

    (a) The clearance of the planned path (dense samples) with the safety margin line, the global
    minimum (the exact closed-form value from the verifier) and each zone's minimum marked, and the
    as-flown track's clearance when given; (b) the same zoomed onto the margin, when the full range
    would squash it; (c) the minimum clearance per zone as bars.

    Parameters
    ----------
    result : PlanResult
        A solved plan (``result.trajectory`` is not None).
    flown_xy_m : FloatArray, optional
        Simulated as-flown track in the local frame, shape (N, 2).

    Raises
    ------
    ValueError
        When the plan has no trajectory.
    """
    traj = result.trajectory
    if traj is None:
        raise ValueError("figure 3 needs a trajectory; the plan failed")
    with figure_style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        m = result.metrics
        margin = result.problem.margin_m
        step = min(result.config.output_step_m, traj.length_m / 4000.0)
        smp = traj.sample(step)
        clr = nearest_clearance(result, smp[:, 1:3])
        fl = flown_track(flown_xy_m)
        runs = sampled_runs(traj, draw_step(result))
        finite = clr[np.isfinite(clr)]
        full_top = max(float(finite.max()) if finite.size else 0.0, 2.0 * margin, 1e-9) / f * 1.32
        c = m.clearances
        zmin = c.zone_min_clearance_m if c is not None else {}
        zoom_top = max(4.0 * margin, 1.6 * float((c.min_clearance_m if c is not None else margin) or margin), 1e-9) / f
        if zmin:
            near = [v for v in zmin.values() if v < 3.0 * margin]
            zoom_top = max(zoom_top, 1.5 * max(near, default=0.0) / f)
        zoom = full_top > 3.0 * zoom_top
        panels = 3 if zoom else 2
        fig = Figure(figsize=(10.5, 11.0 if zoom else 8.0), dpi=DPI)
        ratios = [1.3, 1.3, 1.0] if zoom else [1.5, 1.0]
        axes = fig.subplots(panels, 1, height_ratios=ratios)
        _clearance_panel(axes[0], result, scale, smp, clr, fl, runs, ymax=full_top, label_zones=not zoom)
        axes[0].set_title("(a) clearance along the track (curve: dense samples; minima: exact closed form)")
        if zoom:
            zoom_top = float(MaxNLocator(nbins=5).tick_values(0.0, zoom_top * 1.2)[-1])
            _clearance_panel(axes[1], result, scale, smp, clr, fl, runs, ymax=zoom_top, label_zones=True,
                             legend=False)
            axes[1].set_title(f"(b) the same, zoomed to 0-{zoom_top:g} {scale.unit} around the safety margin")
        bx = axes[-1]
        names = list(zmin)
        vals = np.array([zmin[n] for n in names], dtype=np.float64) / f
        xs = np.arange(len(names), dtype=np.float64)
        width = 0.38 if fl is not None else 0.6
        colors = ["#2166ac" if v * f > margin else ZONE_EDGE for v in vals]
        bars = bx.bar(xs - (width / 2 if fl is not None else 0.0), vals, width=width, color=colors,
                      label="planned (exact)")
        if len(names) <= 16:
            bx.bar_label(bars, labels=[f"{v:.{scale.digits}f}" for v in vals], fontsize=8, padding=2)
        if fl is not None and names:
            fz = zone_clearances(result, fl).min(axis=0) / f
            fb = bx.bar(xs + width / 2, fz, width=width, color=FLOWN_COLOR,
                        edgecolor=[ZONE_EDGE if v * f <= margin else FLOWN_COLOR for v in fz], linewidth=1.5,
                        label="as flown (simulated, sampled)")
            if len(names) <= 16:
                bx.bar_label(fb, labels=[f"{v:.{scale.digits}f}" for v in fz], fontsize=8, padding=2)
            vals = np.concatenate([vals, fz])
        bx.axhline(margin / f, color=ZONE_EDGE, ls="--", lw=1.3, label=f"safety margin {scale.fmt(margin, 1)}")
        bx.set_xticks(xs, names)
        if len(names) > 10:
            bx.tick_params(axis="x", labelrotation=60)
        bx.set_ylabel(f"minimum clearance ({scale.unit})")
        bx.set_xlabel("no-fly zone")
        bx.set_title("(c) minimum clearance per zone" if zoom else "(b) minimum clearance per zone")
        bx.set_ylim(0.0, max(float(vals.max()) if vals.size else 0.0, margin / f) * 1.35 + 1e-9)
        bx.legend(loc="upper center", ncol=3, fontsize=8.5)
        title = fig.suptitle(f"{result.mission.name}: safety-clearance verification")
        arrange(fig, [Row((a,), weight=w) for a, w in zip(axes, ratios, strict=True)], title=title)
    return fig
