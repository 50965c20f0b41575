"""``returns.png``: the failsafe returns from along the route (issue 19), over the zones and their margins.

One panel: the mission as flown (simulated), every modelled RTL track from along it (green when it keeps the
margin, red when not), home, the rally points with their loiter circles, and any return flown in SITL
(``gcsplan fly --failsafe-at``) in black.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from gcsplan.report.figures.common import MARGIN_COLOR, ZONE_EDGE, ZONE_FACE, figure_style, save_figure
from gcsplan.report.figures.flown import _zones
from gcsplan.units import FloatArray, length_scale
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["RETURNS_STEM", "figure_returns", "write_returns_figure"]

RETURNS_STEM = "returns"
_OK, _BAD, _MISSION, _RALLY = "#1b9e77", "#d7301f", "#2166ac", "#e6ab02"


def figure_returns(*, mission_xy_m: FloatArray, returns: Sequence[tuple[FloatArray, bool]],
                   flown: Sequence[FloatArray] = (), zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                   margin_m: float, home_xy_m: tuple[float, float], rally_xy_m: Sequence[tuple[float, float]],
                   loiter_radius_m: float, min_turn_radius_m: float, title: str) -> Figure:
    """The figure of the module docstring; ``returns`` are (track, kept the margin) pairs."""
    scale = length_scale(min_turn_radius_m)
    f = scale.factor_m
    fig = Figure(figsize=(9.0, 8.0))
    ax = fig.subplots(1, 1)
    _zones(ax, zones, polygons, margin_m, f)
    for track, ok in returns:
        ax.plot(track[:, 0] / f, track[:, 1] / f, color=_OK if ok else _BAD, lw=0.6, alpha=0.45, zorder=3)
    ax.plot(mission_xy_m[:, 0] / f, mission_xy_m[:, 1] / f, color=_MISSION, lw=2.0, zorder=4)
    for track in flown:
        ax.plot(track[:, 0] / f, track[:, 1] / f, color="black", lw=1.3, zorder=6)
    ax.plot([home_xy_m[0] / f], [home_xy_m[1] / f], marker="s", color="black", ms=8, zorder=7)
    for k, (x, y) in enumerate(rally_xy_m):
        ax.add_patch(Circle((x / f, y / f), loiter_radius_m / f, fill=False, edgecolor=_RALLY, lw=1.5, zorder=5))
        ax.plot([x / f], [y / f], marker="*", color=_RALLY, ms=13, mec="black", zorder=7)
        ax.annotate(f"R{k + 1}", (x / f, y / f), xytext=(6, 6), textcoords="offset points", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel(f"east [{scale.unit}]")
    ax.set_ylabel(f"north [{scale.unit}]")
    handles = [
        Line2D([], [], color=_MISSION, lw=2.0, label="mission as flown (simulated)"),
        Line2D([], [], color=_OK, lw=1.0, label="RTL keeps the margin"),
        Line2D([], [], color=_BAD, lw=1.0, label="RTL misses the margin"),
        Line2D([], [], color="black", lw=1.3, label="RTL flown in SITL"),
        Line2D([], [], color=_RALLY, marker="*", lw=0, ms=11, label="rally point (loiter circle)"),
        Line2D([], [], color="black", marker="s", lw=0, ms=7, label="home"),
        Patch(facecolor=ZONE_FACE, edgecolor=ZONE_EDGE, alpha=0.5, label="no-fly zone"),
        Line2D([], [], color=MARGIN_COLOR, lw=1.2, ls="--", label=f"margin ({scale.fmt(margin_m, 1)})"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(bottom=0.14, top=0.92)
    return fig


def write_returns_figure(outdir: Path, **kwargs: object) -> Path:
    """Draw :func:`figure_returns` into ``outdir/figures/returns.png`` and return the path."""
    with figure_style():
        fig = figure_returns(**kwargs)  # type: ignore[arg-type]
    return save_figure(fig, Path(outdir) / "figures" / f"{RETURNS_STEM}.png")
