"""Figures of a plan, the way the paper shows them (its Figures 1-5), written as PNG files.

The only module that imports matplotlib. It never touches ``pyplot`` or a display: every figure is
a :class:`matplotlib.figure.Figure` rendered by the Agg canvas, drawn under a fixed style (so a
user's matplotlibrc does not change the output) and saved without the software/version metadata,
which makes the PNG bytes reproducible for the same plan.

=====================================  ===========================================================
``fig1_trajectory_local.png``          trajectory in the local east/north frame (paper Fig. 1a)
``fig2_trajectory_geographic.png``     the same in longitude/latitude (paper Fig. 1b)
``fig3_clearance.png``                 clearance along the track and per zone (paper Fig. 2)
``fig4_heading_curvature.png``         heading and curvature × R_min along the track (paper Fig. 3)
``fig5_search.png``                    expanded nodes over the map, g/h/f and OPEN (paper Figs. 4-5)
=====================================  ===========================================================

A failed plan (no trajectory) still gets figures 1 and 2 with the zones, the start and goal and
the explored nodes, with the failure reason in the title, and figure 5 when the search expanded
anything. Lengths are in km when the minimum turn radius is at least 10 km, else in metres
(:func:`gcsplan.report.length_scale`).
"""

from __future__ import annotations

import contextlib
import io
import math
import textwrap
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib as mpl
import matplotlib.style
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle
from matplotlib.ticker import FuncFormatter, MaxNLocator

from gcsplan import polygon_geometry as _poly
from gcsplan.errors import PlanningError
from gcsplan.export.atomic import write_atomic
from gcsplan.planner.state_space import propagate_array
from gcsplan.report.markdown import LengthScale, format_value, label_for, length_scale
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, yaw_rad_to_heading_deg_array

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = [
    "FIGURE_NAMES",
    "draw_figures",
    "figure_clearance",
    "figure_geographic",
    "figure_heading_curvature",
    "figure_local",
    "figure_search",
    "save_figure",
]

#: file stems, by figure number
FIGURE_NAMES: dict[int, str] = {
    1: "fig1_trajectory_local",
    2: "fig2_trajectory_geographic",
    3: "fig3_clearance",
    4: "fig4_heading_curvature",
    5: "fig5_search",
}

DPI = 110

#: the fixed style every figure is drawn under
_STYLE: dict[RcKeyType, Any] = {
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "axes.labelsize": 10.0,
    "legend.fontsize": 9.0,
    "figure.titlesize": 12.0,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "savefig.dpi": DPI,
    "path.simplify": True,
}

ZONE_FACE = "#e34a33"
ZONE_EDGE = "#b30000"
MARGIN_COLOR = "#fd8d3c"
WAYPOINT_COLOR = "black"
FLOWN_COLOR = "#00a6a6"
#: how each trajectory source is drawn: (legend label, colour, line width)
SOURCE_STYLE: dict[str, tuple[str, str, float]] = {
    "search": ("A* primitive chain", "#2166ac", 2.2),
    "dubins": ("Dubins terminal connection", "#c51b7d", 2.2),
    "shortcut": ("shortcut", "#1a9850", 2.2),
}
_OTHER_COLORS = ("#8c510a", "#762a83", "#636363")
#: heading arrows are this fraction of the map size
ARROW_FRACTION = 0.08


@contextlib.contextmanager
def _style() -> Iterator[None]:
    with matplotlib.style.context("default"), mpl.rc_context(_STYLE):
        yield


def _source_style(source: str, i: int = 0) -> tuple[str, str, float]:
    return SOURCE_STYLE.get(source, (source, _OTHER_COLORS[i % len(_OTHER_COLORS)], 2.0))


def _wrap(text: str, width: int = 95) -> str:
    return "\n".join(textwrap.wrap(text, width)) if text else ""


# --- geometry helpers -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Run:
    """Consecutive segments of one source, sampled: ``xy_m`` (N, 2), arc lengths ``s0_m``..``s1_m``."""

    source: str
    xy_m: FloatArray
    s0_m: float
    s1_m: float


def _runs(traj: Trajectory, step_m: float) -> list[_Run]:
    """The trajectory split into runs of equal ``source``, each sampled at about ``step_m``."""
    runs: list[_Run] = []
    pts: list[FloatArray] = []
    cur = ""
    s0 = s = 0.0
    for seg in traj.segments:
        if seg.source != cur and pts:
            runs.append(_Run(cur, np.vstack(pts), s0, s))
            pts, s0 = [], s
        cur = seg.source
        n = max(2, math.ceil(seg.length_m / step_m) + 1)
        poses = propagate_array(seg.start, seg.curvature_1pm, np.linspace(0.0, seg.length_m, n))
        pts.append(poses[:, :2] if not pts else poses[1:, :2])
        s += seg.length_m
    if pts:
        runs.append(_Run(cur, np.vstack(pts), s0, s))
    return runs


def _rejected_runs(result: PlanResult) -> list[_Run]:
    """The path the search found but the verifier rejected (status ``verification_failed``), if any."""
    if result.trajectory is not None or not result.search.segments:
        return []
    try:
        traj = Trajectory(result.search.segments)
    except PlanningError:
        return []
    return _runs(traj, result.problem.min_turn_radius_m / 60.0)


def _draw_step(result: PlanResult) -> float:
    """Sampling step for drawing: smooth arcs (R_min / 60) without oversampling long paths."""
    r = result.problem.min_turn_radius_m
    step = r / 60.0
    if result.trajectory is not None:
        step = max(step, result.trajectory.length_m / 20_000.0)
    return step


def _zone_arrays(result: PlanResult) -> tuple[FloatArray, FloatArray, FloatArray]:
    zs = result.problem.zones
    return (np.array([z.x_m for z in zs], dtype=np.float64), np.array([z.y_m for z in zs], dtype=np.float64),
            np.array([z.radius_m for z in zs], dtype=np.float64))


def _polygon_arrays(result: PlanResult) -> list[FloatArray]:
    return [_poly.counter_clockwise(p.array) for p in problem_polygons(result.problem)]


def _has_zones(result: PlanResult) -> bool:
    return bool(result.problem.zones) or bool(problem_polygons(result.problem))


def _clearance(result: PlanResult, xy_m: FloatArray) -> FloatArray:
    """Clearance (m) of each point (N, 2) to the nearest zone boundary; +inf without zones."""
    if not _has_zones(result) or xy_m.shape[0] == 0:
        return np.full(xy_m.shape[0], math.inf)
    return np.asarray(_zone_clearances(result, xy_m).min(axis=1), dtype=np.float64)


def _zone_clearances(result: PlanResult, xy_m: FloatArray) -> FloatArray:
    """Clearance (m) of each point to each zone, circles then polygons (negative inside): (N, Z + P)."""
    zx, zy, zr = _zone_arrays(result)
    cols = [np.hypot(xy_m[:, 0, None] - zx[None, :], xy_m[:, 1, None] - zy[None, :]) - zr[None, :]]
    cols += [_poly.point_signed_distance(v, xy_m[:, 0], xy_m[:, 1])[:, None] for v in _polygon_arrays(result)]
    out: FloatArray = np.concatenate(cols, axis=1)
    return out


def _flown_s(xy_m: FloatArray) -> FloatArray:
    """Cumulative distance along a polyline (N, 2)."""
    d = np.hypot(np.diff(xy_m[:, 0]), np.diff(xy_m[:, 1]))
    return np.concatenate([[0.0], np.cumsum(d)])


def _waypoints_local(result: PlanResult, waypoints_latlon: FloatArray | None) -> FloatArray | None:
    if waypoints_latlon is None:
        return None
    w = np.asarray(waypoints_latlon, dtype=np.float64).reshape(-1, 2)
    e, n = result.frame.to_local(lat_deg=w[:, 0], lon_deg=w[:, 1])
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n)])


def _flown(flown_xy_m: FloatArray | None) -> FloatArray | None:
    if flown_xy_m is None:
        return None
    f = np.asarray(flown_xy_m, dtype=np.float64).reshape(-1, 2)
    return f if f.shape[0] >= 2 else None


def _status_title(result: PlanResult, scale: LengthScale) -> str:
    """A one-line summary (solved) or the failure reason (failed)."""
    m = result.metrics
    if result.solved and "length_m" in m:
        extra = (m["length_m"] / m["straight_line_m"] - 1.0) * 100.0 if m["straight_line_m"] > 0 else 0.0
        clr = scale.fmt_vs(m["min_clearance_m"], result.problem.margin_m)
        return (f"length {scale.fmt(m['length_m'])} (straight line {scale.fmt(m['straight_line_m'])}, "
                f"+{extra:.1f} %), min clearance {clr} to {m['min_clearance_zone']}")
    return _wrap(f"FAILED ({result.status.value}): {result.failure_reason}")


def _extent(points: list[FloatArray], pad: float = 0.06) -> tuple[float, float, float, float]:
    allp = np.vstack([p.reshape(-1, 2) for p in points if p.size])
    x0, y0 = allp.min(axis=0)
    x1, y1 = allp.max(axis=0)
    span = max(x1 - x0, y1 - y0, 1e-9)
    return (float(x0 - pad * span), float(x1 + pad * span), float(y0 - pad * span), float(y1 + pad * span))


def _map_extent(result: PlanResult, runs: list[_Run], extras: list[FloatArray]
                ) -> tuple[tuple[float, float, float, float], float]:
    """Map limits (m) that show zones with margin, A, B, the path, ``extras`` and the heading arrows.

    Returns the limits (x0, x1, y0, y1) and the heading-arrow length in metres.
    """
    pts: list[FloatArray] = []
    grow = result.problem.margin_m
    for z in result.problem.zones:
        r = z.radius_m + grow
        pts.append(np.array([[z.x_m - r, z.y_m - r], [z.x_m + r, z.y_m + r]]))
    for v in _polygon_arrays(result):
        pts.append(np.vstack([v.min(axis=0) - grow, v.max(axis=0) + grow]))
    p = result.problem
    pts.append(np.array([[p.start.x_m, p.start.y_m], [p.goal.x_m, p.goal.y_m]]))
    pts += [r.xy_m for r in runs]
    pts += [e for e in extras if e is not None and e.size]
    x0, x1, y0, y1 = _extent(pts, pad=0.0)
    arrow = ARROW_FRACTION * max(x1 - x0, y1 - y0)
    for pose in (p.start, p.goal):
        pts.append(np.array([[pose.x_m + arrow * math.cos(pose.yaw_rad), pose.y_m + arrow * math.sin(pose.yaw_rad)]]))
    return _extent(pts), arrow


def _fig_size_for(ext: tuple[float, float, float, float], width_in: float, extra_h_in: float) -> tuple[float, float]:
    ratio = (ext[3] - ext[2]) / max(ext[1] - ext[0], 1e-9)
    return width_in, float(np.clip(width_in * ratio, 3.2, 9.0) + extra_h_in)


# --- drawing primitives -----------------------------------------------------------------------


class _MapDraw:
    """Draws the shared map elements in the local plane (``geo=False``) or in lon/lat (``geo=True``)."""

    def __init__(self, result: PlanResult, ax: Axes, scale: LengthScale, *, geo: bool) -> None:
        self.result = result
        self.ax = ax
        self.scale = scale
        self.geo = geo
        self.handles: list[Any] = []

    def xy(self, xy_m: FloatArray) -> FloatArray:
        """Plot coordinates of local points (N, 2): display units, or (lon, lat) degrees."""
        xy_m = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        if self.geo:
            lat, lon = self.result.frame.to_geodetic(xy_m[:, 0], xy_m[:, 1])
            return np.column_stack([np.atleast_1d(lon), np.atleast_1d(lat)])
        return xy_m / self.scale.factor_m

    def _circle(self, x_m: float, y_m: float, r_m: float) -> FloatArray:
        t = np.linspace(0.0, 2.0 * math.pi, 361)
        return self.xy(np.column_stack([x_m + r_m * np.cos(t), y_m + r_m * np.sin(t)]))

    def zones(self) -> None:
        """Zones filled, safety-margin rings dashed, names at the centres."""
        involved = set(self.result.search.zones_involved) if not self.result.solved else set()
        margin = self.result.problem.margin_m
        for z in self.result.problem.zones:
            hot = z.name in involved
            if self.geo:
                self.ax.add_patch(Polygon(self._circle(z.x_m, z.y_m, z.radius_m), closed=True, facecolor=ZONE_FACE,
                                          edgecolor=ZONE_EDGE, alpha=0.55, lw=1.0, gid="zone"))
                ring = self._circle(z.x_m, z.y_m, z.radius_m + margin)
                self.ax.plot(ring[:, 0], ring[:, 1], ls="--", color=ZONE_EDGE if hot else MARGIN_COLOR,
                             lw=2.2 if hot else 1.3, gid="margin")
                c = self.xy(np.array([[z.x_m, z.y_m]]))[0]
            else:
                c = self.xy(np.array([[z.x_m, z.y_m]]))[0]
                self.ax.add_patch(Circle((c[0], c[1]), z.radius_m / self.scale.factor_m, facecolor=ZONE_FACE,
                                         edgecolor=ZONE_EDGE, alpha=0.55, lw=1.0, gid="zone"))
                self.ax.add_patch(Circle((c[0], c[1]), (z.radius_m + margin) / self.scale.factor_m, fill=False,
                                         ls="--", edgecolor=ZONE_EDGE if hot else MARGIN_COLOR,
                                         lw=2.2 if hot else 1.3, gid="margin"))
            self.ax.text(c[0], c[1], z.name, ha="center", va="center", fontsize=8.5, color="#3d0000",
                         fontweight="bold", zorder=6)
        for poly in problem_polygons(self.result.problem):
            hot = poly.name in involved
            v = _poly.counter_clockwise(poly.array)
            self.ax.add_patch(Polygon(self.xy(v), closed=True, facecolor=ZONE_FACE, edgecolor=ZONE_EDGE, alpha=0.55,
                                      lw=1.0, gid="zone"))
            ring = self.xy(_poly.offset_outline(v, margin))
            ring = np.vstack([ring, ring[:1]])
            self.ax.plot(ring[:, 0], ring[:, 1], ls="--", color=ZONE_EDGE if hot else MARGIN_COLOR,
                         lw=2.2 if hot else 1.3, gid="margin")
            c = self.xy(v.mean(axis=0)[None, :])[0]
            self.ax.text(c[0], c[1], poly.name, ha="center", va="center", fontsize=8.5, color="#3d0000",
                         fontweight="bold", zorder=6)
        if _has_zones(self.result):
            self.handles.append(Patch(facecolor=ZONE_FACE, edgecolor=ZONE_EDGE, alpha=0.55, label="no-fly zone"))
            self.handles.append(Line2D([], [], ls="--", color=MARGIN_COLOR, lw=1.3,
                                       label=f"safety margin ({self.scale.fmt(margin, 1)})"))

    def endpoints(self, arrow_len_m: float) -> None:
        """Start A and goal B with heading arrows."""
        p = self.result.problem
        for pose, name, color in ((p.start, "A (start)", "#1b7837"), (p.goal, "B (goal)", "#2d004b")):
            base = self.xy(np.array([[pose.x_m, pose.y_m]]))[0]
            tip = self.xy(np.array([[pose.x_m + arrow_len_m * math.cos(pose.yaw_rad),
                                     pose.y_m + arrow_len_m * math.sin(pose.yaw_rad)]]))[0]
            self.ax.annotate("", xy=(tip[0], tip[1]), xytext=(base[0], base[1]),
                             arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2.0, "mutation_scale": 16},
                             zorder=8)
            self.ax.plot([base[0]], [base[1]], marker="o", ms=8, color=color, mec="white", mew=1.2, ls="none",
                         zorder=9)
            self.ax.annotate(name.split()[0], xy=(base[0], base[1]), xytext=(-6, 7), textcoords="offset points",
                             ha="right", fontsize=11, fontweight="bold", color=color, zorder=9)
        self.handles.append(Line2D([], [], marker="o", color="#1b7837", ls="-", lw=2.0, ms=7,
                                   label="A start / heading"))
        self.handles.append(Line2D([], [], marker="o", color="#2d004b", ls="-", lw=2.0, ms=7,
                                   label="B goal / heading"))

    def path(self, runs: list[_Run], *, color: str | None = None, label: str | None = None,
             lw: float | None = None) -> None:
        """The trajectory, one colour per source (or one ``color`` and width ``lw`` for all)."""
        seen: set[str] = set()
        for i, run in enumerate(runs):
            lab, col, style_lw = _source_style(run.source, i)
            lw = style_lw if lw is None else lw
            xy = self.xy(run.xy_m)
            self.ax.plot(xy[:, 0], xy[:, 1], color=color or col, lw=lw, solid_capstyle="round", zorder=5,
                         gid=f"path-{run.source}")
            if color is None and run.source not in seen:
                seen.add(run.source)
                self.handles.append(Line2D([], [], color=col, lw=lw, label=lab))
        if color is not None and label and runs:
            self.handles.append(Line2D([], [], color=color, lw=lw or 2.0, label=label))
        for run in runs[1:]:
            j = self.xy(run.xy_m[:1])[0]
            self.ax.plot([j[0]], [j[1]], marker="D", ms=6, color=_source_style(run.source)[1], mec="white", zorder=7)

    def waypoints(self, wp_m: FloatArray | None) -> None:
        """Mission waypoints as markers."""
        if wp_m is None or not wp_m.size:
            return
        xy = self.xy(wp_m)
        ms = 2.5 if xy.shape[0] > 150 else 3.0 if xy.shape[0] > 60 else 4.0
        self.ax.plot(xy[:, 0], xy[:, 1], ls="none", marker="o", ms=ms, mfc="white", mec=WAYPOINT_COLOR, mew=0.9,
                     zorder=6, gid="waypoints")
        self.handles.append(Line2D([], [], ls="none", marker="o", mfc="white", mec=WAYPOINT_COLOR,
                                   label=f"mission waypoints ({xy.shape[0]})"))

    def flown(self, flown_m: FloatArray | None) -> None:
        """The simulated as-flown track."""
        if flown_m is None:
            return
        xy = self.xy(flown_m)
        self.ax.plot(xy[:, 0], xy[:, 1], color=FLOWN_COLOR, lw=1.3, ls=(0, (4, 2)), zorder=6, gid="flown")
        self.handles.append(Line2D([], [], color=FLOWN_COLOR, lw=1.3, ls=(0, (4, 2)),
                                   label="as flown (simulated)"))

    def min_clearance(self) -> None:
        """The point of minimum clearance and the gap to the zone boundary."""
        m = self.result.metrics
        traj = self.result.trajectory
        if traj is None or not _has_zones(self.result) or "min_clearance_at_m" not in m:
            return
        pose = traj.pose_at(float(m["min_clearance_at_m"]))
        zone = next((z for z in self.result.problem.zones if z.name == m["min_clearance_zone"]), None)
        if zone is not None:
            d = math.hypot(pose.x_m - zone.x_m, pose.y_m - zone.y_m)
            bx = zone.x_m + (pose.x_m - zone.x_m) * zone.radius_m / d
            by = zone.y_m + (pose.y_m - zone.y_m) * zone.radius_m / d
        else:
            poly = next(p for p in problem_polygons(self.result.problem) if p.name == m["min_clearance_zone"])
            _, q = _poly.point_boundary_distance(_poly.counter_clockwise(poly.array), np.array([pose.x_m]),
                                                 np.array([pose.y_m]))
            bx, by = float(q[0, 0]), float(q[0, 1])
        xy = self.xy(np.array([[pose.x_m, pose.y_m], [bx, by]]))
        self.ax.plot(xy[:, 0], xy[:, 1], color="black", lw=1.6, zorder=8)
        self.ax.plot([xy[0, 0]], [xy[0, 1]], marker="*", ms=13, color="gold", mec="black", zorder=9, ls="none")
        clr = self.scale.fmt_vs(float(m["min_clearance_m"]), self.result.problem.margin_m)
        self.handles.append(Line2D([], [], marker="*", ms=11, color="gold", mec="black", ls="none",
                                   label=f"min clearance {clr}"))

    def explored(self, fig: Figure | SubFigure, *, size: float = 5.0, colorbar: bool = True) -> None:
        """Expanded nodes coloured by expansion order."""
        t = self.result.search.trace
        n = int(t.x_m.shape[0])
        if n == 0:
            return
        stride = max(1, math.ceil(n / 150_000))
        idx = np.arange(0, n, stride)
        xy = self.xy(np.column_stack([t.x_m[idx], t.y_m[idx]]))
        sc = self.ax.scatter(xy[:, 0], xy[:, 1], c=idx, cmap="viridis", s=size, lw=0, zorder=4, gid="explored",
                             rasterized=n > 20_000)
        if colorbar:
            cb = fig.colorbar(sc, ax=self.ax, shrink=0.85, pad=0.01)
            cb.set_label("expansion order (index)")
        self.handles.append(Line2D([], [], ls="none", marker="o", ms=5, color=mpl.colormaps["viridis"](0.6),
                                   label=f"expanded nodes ({n:,})"))

    def legend(self, container: Figure | SubFigure, *, ncol: int = 4) -> None:
        """A legend below everything in ``container`` (a figure or subfigure)."""
        if self.handles:
            container.legend(handles=self.handles, loc="outside lower center", ncol=ncol, frameon=False)


def _local_axes_labels(ax: Axes, scale: LengthScale) -> None:
    ax.set_xlabel(f"east of A ({scale.unit})")
    ax.set_ylabel(f"north of A ({scale.unit})")
    ax.set_aspect("equal", adjustable="box")


def _info_box(ax: Axes, extra: Mapping[str, object] | None, scale: LengthScale) -> None:
    if not extra:
        return
    lines = [f"{label_for(k)}: {format_value(k, v, scale)}" for k, v in extra.items()]
    ax.text(0.01, 0.99, "\n".join(lines), transform=ax.transAxes, va="top", ha="left", fontsize=8,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85, "edgecolor": "#999999"}, zorder=10)


# --- figures ----------------------------------------------------------------------------------


def figure_local(
    result: PlanResult,
    *,
    waypoints_latlon: FloatArray | None = None,
    flown_xy_m: FloatArray | None = None,
    extra: Mapping[str, object] | None = None,
) -> Figure:
    """Figure 1: the trajectory in the local east/north frame (paper Fig. 1a).

    Zones filled, margin rings dashed, A and B with heading arrows, the A* chain and the Dubins
    connection (and any other segment source) in their own colours, the minimum-clearance point,
    the waypoints and the as-flown track when given. A failed plan shows the explored nodes and
    its failure reason instead of a path.

    Parameters
    ----------
    result : PlanResult
        The plan, solved or failed.
    waypoints_latlon : FloatArray, optional
        Mission waypoints, shape (N, 2): (lat_deg, lon_deg).
    flown_xy_m : FloatArray, optional
        Simulated as-flown track in the local frame, shape (N, 2): (east_m, north_m).
    extra : mapping, optional
        Facts shown in a box in the corner (formatted by key suffix, like the report).
    """
    with _style():
        scale = length_scale(result.problem.min_turn_radius_m)
        traj = result.trajectory
        runs = _runs(traj, _draw_step(result)) if traj is not None else []
        rejected = _rejected_runs(result)
        wp = _waypoints_local(result, waypoints_latlon)
        fl = _flown(flown_xy_m)
        extras = [e for e in (wp, fl) if e is not None] + [r.xy_m for r in rejected]
        if traj is None and result.search.trace.x_m.size:
            t = result.search.trace
            extras.append(np.column_stack([t.x_m, t.y_m]))
        ext, arrow_m = _map_extent(result, runs, extras)
        fig = Figure(figsize=_fig_size_for(ext, 10.0, 1.6), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
        md = _MapDraw(result, ax, scale, geo=False)
        md.zones()
        if traj is None:
            md.explored(fig)
        md.path(runs)
        md.path(rejected, color=ZONE_EDGE, label="trajectory rejected by the verifier", lw=1.6)
        md.flown(fl)
        md.waypoints(wp)
        md.min_clearance()
        md.endpoints(arrow_m)
        ax.set_xlim(ext[0] / scale.factor_m, ext[1] / scale.factor_m)
        ax.set_ylim(ext[2] / scale.factor_m, ext[3] / scale.factor_m)
        _local_axes_labels(ax, scale)
        ax.set_title(f"{result.mission.name}: trajectory in the local frame (azimuthal equidistant at A)\n"
                     + _status_title(result, scale))
        _info_box(ax, extra, scale)
        md.legend(fig)
    return fig


def figure_geographic(
    result: PlanResult,
    *,
    waypoints_latlon: FloatArray | None = None,
    flown_xy_m: FloatArray | None = None,
) -> Figure:
    """Figure 2: the same map in longitude/latitude (paper Fig. 1b).

    Zones are the planner's circles in the local plane projected back point by point, so they are
    exactly the areas the planner avoided. The aspect ratio is 1/cos(latitude), so distances look
    the same east-west and north-south.

    Parameters
    ----------
    result : PlanResult
        The plan, solved or failed.
    waypoints_latlon : FloatArray, optional
        Mission waypoints, shape (N, 2): (lat_deg, lon_deg).
    flown_xy_m : FloatArray, optional
        Simulated as-flown track in the local frame, shape (N, 2): (east_m, north_m).
    """
    with _style():
        scale = length_scale(result.problem.min_turn_radius_m)
        traj = result.trajectory
        runs = _runs(traj, _draw_step(result)) if traj is not None else []
        rejected = _rejected_runs(result)
        wp = _waypoints_local(result, waypoints_latlon)
        fl = _flown(flown_xy_m)
        extras = [e for e in (wp, fl) if e is not None] + [r.xy_m for r in rejected]
        if traj is None and result.search.trace.x_m.size:
            t = result.search.trace
            extras.append(np.column_stack([t.x_m, t.y_m]))
        ext_m, arrow_m = _map_extent(result, runs, extras)
        corners = np.array([[ext_m[0], ext_m[2]], [ext_m[1], ext_m[2]], [ext_m[0], ext_m[3]], [ext_m[1], ext_m[3]],
                            [0.5 * (ext_m[0] + ext_m[1]), ext_m[2]], [0.5 * (ext_m[0] + ext_m[1]), ext_m[3]]])
        fig = Figure(figsize=(10.0, 5.0), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
        md = _MapDraw(result, ax, scale, geo=True)
        cxy = md.xy(corners)
        lon0, lon1 = float(cxy[:, 0].min()), float(cxy[:, 0].max())
        lat0, lat1 = float(cxy[:, 1].min()), float(cxy[:, 1].max())
        aspect = 1.0 / max(math.cos(math.radians(0.5 * (lat0 + lat1))), 0.05)
        fig.set_size_inches(*_fig_size_for((lon0, lon1, lat0 * aspect, lat1 * aspect), 10.0, 1.6))
        md.zones()
        if traj is None:
            md.explored(fig)
        md.path(runs)
        md.path(rejected, color=ZONE_EDGE, label="trajectory rejected by the verifier", lw=1.6)
        md.flown(fl)
        md.waypoints(wp)
        md.min_clearance()
        md.endpoints(arrow_m)
        ax.set_xlim(lon0, lon1)
        ax.set_ylim(lat0, lat1)
        ax.set_aspect(aspect, adjustable="box")
        ax.set_xlabel("longitude (deg, east positive)")
        ax.set_ylabel("latitude (deg, north positive)")
        ax.set_title(f"{result.mission.name}: trajectory in geographic coordinates "
                     f"(sphere R = {result.frame.earth_radius_m / 1000.0:g} km)\n" + _status_title(result, scale))
        md.legend(fig)
    return fig


def _source_spans(ax: Axes, runs: list[_Run], scale: LengthScale) -> list[Any]:
    """Shade the along-track spans of every source other than the A* chain; legend handles."""
    handles: list[Any] = []
    seen: set[str] = set()
    for i, run in enumerate(runs):
        if run.source == "search":
            continue
        lab, col, _ = _source_style(run.source, i)
        ax.axvspan(run.s0_m / scale.factor_m, run.s1_m / scale.factor_m, color=col, alpha=0.10, lw=0)
        if run.source not in seen:
            seen.add(run.source)
            handles.append(Patch(facecolor=col, alpha=0.25, label=f"{lab} (span)"))
    return handles


_LABEL_BOX: dict[str, Any] = {"boxstyle": "round,pad=0.15", "facecolor": "white", "alpha": 0.75, "edgecolor": "none"}


def _clearance_panel(ax: Axes, result: PlanResult, scale: LengthScale, smp: FloatArray, clr: FloatArray,
                     fl: FloatArray | None, runs: list[_Run], *, ymax: float, label_zones: bool,
                     legend: bool = True) -> None:
    """One clearance-along-track panel up to ``ymax`` (display units)."""
    f = scale.factor_m
    m = result.metrics
    margin = result.problem.margin_m
    handles = _source_spans(ax, runs, scale)
    ax.plot(smp[:, 0] / f, clr / f, color="#2166ac", lw=1.8, label="planned path (nearest zone)")
    if fl is not None:
        ax.plot(_flown_s(fl) / f, _clearance(result, fl) / f, color=FLOWN_COLOR, lw=1.2, ls=(0, (4, 2)),
                label="as flown (simulated), along its own track")
    ax.axhline(margin / f, color=ZONE_EDGE, ls="--", lw=1.3, label=f"safety margin {scale.fmt(margin, 1)}")
    ax.axhspan(0.0, margin / f, color=ZONE_FACE, alpha=0.12, lw=0)
    zat = m.get("zone_min_clearance_at_m", {})
    zmin = m.get("zone_min_clearance_m", {})
    first = True
    for name, v in zmin.items():
        if name == m.get("min_clearance_zone") or v / f > ymax:
            continue
        ax.plot([zat[name] / f], [v / f], marker="v", color="#555555", ms=6, ls="none",
                label="minimum per zone" if first else None)
        first = False
        if label_zones:
            ax.annotate(f"{name}\n{scale.fmt_vs(v, margin)}", (zat[name] / f, v / f), xytext=(0, 9),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8, color="#333333",
                        bbox=_LABEL_BOX)
    if "min_clearance_m" in m and math.isfinite(m["min_clearance_m"]):
        x, y = m["min_clearance_at_m"] / f, m["min_clearance_m"] / f
        gmin = scale.fmt_vs(m["min_clearance_m"], margin)
        ax.plot([x], [y], marker="*", ms=14, color="gold", mec="black", ls="none", zorder=6,
                label=f"global minimum {gmin} ({m['min_clearance_zone']}) "
                      f"at s = {scale.fmt(m['min_clearance_at_m'], 1)}")
        if label_zones:
            ax.annotate(f"{m['min_clearance_zone']}\n{gmin}", (x, y), xytext=(0, 9),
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
    with _style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        m = result.metrics
        margin = result.problem.margin_m
        step = min(result.config.output_step_m, traj.length_m / 4000.0)
        smp = traj.sample(step)
        clr = _clearance(result, smp[:, 1:3])
        fl = _flown(flown_xy_m)
        runs = _runs(traj, _draw_step(result))
        finite = clr[np.isfinite(clr)]
        full_top = max(float(finite.max()) if finite.size else 0.0, 2.0 * margin, 1e-9) / f * 1.32
        zmin = m.get("zone_min_clearance_m", {})
        zoom_top = max(4.0 * margin, 1.6 * float(m.get("min_clearance_m", margin) or margin), 1e-9) / f
        if zmin:
            near = [v for v in zmin.values() if v < 3.0 * margin]
            zoom_top = max(zoom_top, 1.5 * max(near, default=0.0) / f)
        zoom = full_top > 3.0 * zoom_top
        panels = 3 if zoom else 2
        fig = Figure(figsize=(10.5, 11.0 if zoom else 8.0), dpi=DPI, layout="constrained")
        axes = fig.subplots(panels, 1, height_ratios=[1.3, 1.3, 1.0] if zoom else [1.5, 1.0])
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
            fz = _zone_clearances(result, fl).min(axis=0) / f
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
        fig.suptitle(f"{result.mission.name}: safety-clearance verification")
    return fig


def _thousands(v: float, _pos: int) -> str:
    return f"{v:,.0f}"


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
    with _style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        r = result.problem.min_turn_radius_m
        step = min(result.config.output_step_m, traj.length_m / 3000.0)
        smp = traj.sample(step)
        grid = np.degrees(np.unwrap(np.radians(yaw_rad_to_heading_deg_array(smp[:, 3]))))
        grid -= 360.0 * math.floor(grid[0] / 360.0)
        true = result.frame.grid_yaw_to_true_heading_deg_array(smp[:, 1], smp[:, 2], smp[:, 3])
        true = grid + (np.mod(true - grid + 180.0, 360.0) - 180.0)
        runs = _runs(traj, _draw_step(result))
        fig = Figure(figsize=(10.5, 7.5), dpi=DPI, layout="constrained")
        ax, kx = fig.subplots(2, 1, sharex=True)
        handles = _source_spans(ax, runs, scale)
        _source_spans(kx, runs, scale)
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
        fig.suptitle(f"{result.mission.name}: kinematic-constraint verification")
    return fig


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
    with _style():
        scale = length_scale(result.problem.min_turn_radius_m)
        f = scale.factor_m
        traj = result.trajectory
        runs = _runs(traj, _draw_step(result)) if traj is not None else []
        nodes = np.column_stack([t.x_m, t.y_m])
        reg = result.problem.region(result.config.region_margin_m)
        corners = np.array([[reg.x_min_m, reg.y_min_m], [reg.x_max_m, reg.y_max_m]])
        # the search region is shown when it matters: a failed search, or nodes reaching its edge
        near = 0.05 * max(reg.x_max_m - reg.x_min_m, reg.y_max_m - reg.y_min_m)
        show_region = not result.solved or bool(
            (t.x_m.min() < reg.x_min_m + near) or (t.x_m.max() > reg.x_max_m - near)
            or (t.y_m.min() < reg.y_min_m + near) or (t.y_m.max() > reg.y_max_m - near))
        ext, arrow_m = _map_extent(result, runs, [nodes, corners] if show_region else [nodes])
        map_h = _fig_size_for(ext, 11.0, 1.4)[1]
        fig = Figure(figsize=(12.0, map_h + 4.4), dpi=DPI, layout="constrained")
        sub = fig.subfigures(2, 1, squeeze=False, height_ratios=[map_h, 4.2])
        top: SubFigure = sub[0, 0]
        bottom: SubFigure = sub[1, 0]
        ax = top.add_subplot()
        cx, ox = bottom.subplots(1, 2)
        md = _MapDraw(result, ax, scale, geo=False)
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
        md.explored(top, size=10.0)
        md.path(runs, color="black", label="final trajectory", lw=1.5)
        md.endpoints(arrow_m)
        ax.set_xlim(ext[0] / f, ext[1] / f)
        ax.set_ylim(ext[2] / f, ext[3] / f)
        _local_axes_labels(ax, scale)
        ax.set_title("(a) expanded nodes coloured by expansion order, and the final trajectory")
        md.legend(top)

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
        m = result.metrics
        fig.suptitle(f"{result.mission.name}: weighted kinematic A*: {m['expanded_nodes']:,} expanded, "
                     f"{m['generated_nodes']:,} generated, OPEN {m['open_size_at_end']:,} at the end"
                     + ("" if result.solved else "\n" + _wrap(f"FAILED ({result.status.value}): "
                                                              f"{result.failure_reason}", 120)))
    return fig


# --- writing ----------------------------------------------------------------------------------


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` to PNG at ``path`` atomically, without time or version metadata.

    Raises
    ------
    ExportError
        When the file cannot be written.
    """
    buf = io.BytesIO()
    with _style():
        fig.savefig(buf, format="png", dpi=DPI, facecolor="white",
                    metadata={"Software": None})
    write_atomic(path, buf.getvalue())
    return Path(path)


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

    emit(1, figure_local(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m, extra=extra))
    emit(2, figure_geographic(result, waypoints_latlon=waypoints_latlon, flown_xy_m=flown_xy_m))
    if result.trajectory is not None:
        if _has_zones(result):  # clearance to nothing is not a figure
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
