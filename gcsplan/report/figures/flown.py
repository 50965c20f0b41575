"""``sitl_flight.png``: the planned path, the predicted (simulated) and the SITL-flown track over the zones.

Two panels: the whole flight in the local east/north plane, and a close-up around the point where
the flown track came closest to a zone (its clearance against the margin in the title).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

from gcsplan import polygon_geometry as _poly
from gcsplan.export.outline import offset_outline
from gcsplan.report.figures.common import FLOWN_COLOR, MARGIN_COLOR, ZONE_EDGE, ZONE_FACE, figure_style, save_figure
from gcsplan.units import FloatArray, length_scale
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["FIGURE_STEM", "figure_flown", "write_flown_figure"]

FIGURE_STEM = "sitl_flight"
_PLANNED = "#2166ac"
_PREDICTED = "#762a83"


def _zones(ax: Axes, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float, f: float
           ) -> None:
    for z in zones:
        ax.add_patch(Circle((z.x_m / f, z.y_m / f), z.radius_m / f, facecolor=ZONE_FACE, edgecolor=ZONE_EDGE,
                            alpha=0.5, lw=1.0))
        if margin_m > 0:
            ax.add_patch(Circle((z.x_m / f, z.y_m / f), (z.radius_m + margin_m) / f, fill=False, ls="--",
                                edgecolor=MARGIN_COLOR, lw=1.2))
    for p in polygons:
        v = _poly.counter_clockwise(np.asarray(p.vertices_m, dtype=float))
        ax.add_patch(Polygon(v / f, closed=True, facecolor=ZONE_FACE, edgecolor=ZONE_EDGE, alpha=0.5, lw=1.0))
        if margin_m > 0:
            ring = offset_outline(v, margin_m) / f
            ax.plot(np.r_[ring[:, 0], ring[:1, 0]], np.r_[ring[:, 1], ring[:1, 1]], ls="--", color=MARGIN_COLOR, lw=1.2)


def _tracks(ax: Axes, planned: FloatArray, predicted: FloatArray | None, flown: FloatArray, f: float) -> None:
    ax.plot(planned[:, 0] / f, planned[:, 1] / f, color=_PLANNED, lw=2.0, zorder=4)
    if predicted is not None and predicted.shape[0]:
        ax.plot(predicted[:, 0] / f, predicted[:, 1] / f, color=_PREDICTED, lw=1.2, ls=(0, (4, 2)), zorder=5)
    ax.plot(flown[:, 0] / f, flown[:, 1] / f, color=FLOWN_COLOR, lw=1.4, zorder=6)


def figure_flown(
    *,
    planned_xy_m: FloatArray,
    predicted_xy_m: FloatArray | None,
    flown_xy_m: FloatArray,
    zones: Sequence[CircleZone],
    polygons: Sequence[PolygonZone],
    margin_m: float,
    min_turn_radius_m: float,
    closest_xy_m: tuple[float, float] | None,
    title: str,
    vehicle: str = "ArduPlane SITL",
) -> Figure:
    """The overlay figure (see the module docstring); ``closest_xy_m`` centres the close-up."""
    scale = length_scale(min_turn_radius_m)
    f = scale.factor_m
    fig = Figure(figsize=(13.0, 6.2))
    axes = fig.subplots(1, 2)
    for ax in axes:
        _zones(ax, zones, polygons, margin_m, f)
        _tracks(ax, planned_xy_m, predicted_xy_m, flown_xy_m, f)
        ax.set_xlabel(f"east [{scale.unit}]")
        ax.set_ylabel(f"north [{scale.unit}]")
    axes[0].set_title("whole flight")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].autoscale_view()
    axes[1].set_aspect("equal", adjustable="box")
    if closest_xy_m is not None:
        cx, cy = closest_xy_m[0] / f, closest_xy_m[1] / f
        half = 2.0 * min_turn_radius_m / f
        axes[1].set_xlim(cx - half, cx + half)
        axes[1].set_ylim(cy - half, cy + half)
        axes[1].plot([cx], [cy], marker="x", color="black", ms=9, zorder=7)
    axes[1].set_title("close-up: flown minimum clearance (x)")
    handles = [
        Line2D([], [], color=_PLANNED, lw=2.0, label="planned (climb-out included)"),
        Line2D([], [], color=_PREDICTED, lw=1.2, ls=(0, (4, 2)), label="predicted (simulated as flown)"),
        Line2D([], [], color=FLOWN_COLOR, lw=1.4, label=f"flown in {vehicle}"),
        Patch(facecolor=ZONE_FACE, edgecolor=ZONE_EDGE, alpha=0.5, label="no-fly zone"),
        Line2D([], [], color=MARGIN_COLOR, lw=1.2, ls="--", label=f"safety margin ({scale.fmt(margin_m, 1)})"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=5)
    fig.suptitle(title)
    fig.subplots_adjust(bottom=0.16, top=0.88, wspace=0.2)
    return fig


def write_flown_figure(outdir: Path, **kwargs: object) -> Path:
    """Draw :func:`figure_flown` into ``outdir/figures/sitl_flight.png`` and return the path."""
    with figure_style():
        fig = figure_flown(**kwargs)  # type: ignore[arg-type]
    return save_figure(fig, Path(outdir) / "figures" / f"{FIGURE_STEM}.png")
