"""Figures 1 and 2: the map of a plan in the local plane and in longitude/latitude."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon
from numpy.typing import NDArray

from gcsplan import polygon_geometry as _poly
from gcsplan.export.outline import offset_outline
from gcsplan.report.figures.common import (
    DPI,
    FLOWN_COLOR,
    MARGIN_COLOR,
    WAYPOINT_COLOR,
    ZONE_EDGE,
    ZONE_FACE,
    Run,
    draw_step,
    fig_size_for,
    figure_style,
    flown_track,
    has_zones,
    map_extent,
    rejected_runs,
    sampled_runs,
    source_style,
    status_title,
    waypoints_local,
)
from gcsplan.report.figures.layout import Row, arrange
from gcsplan.report.figures.wind_arrow import draw_wind_arrow
from gcsplan.report.markdown import format_value, label_for
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.units import FloatArray, LengthScale, length_scale

#: colour of the route's via points
VIA_COLOR = "#e7298a"


def via_local(result: PlanResult) -> FloatArray:
    """The mission's via points in the local plane, shape (N, 2) (N = 0 without via points)."""
    via = result.mission.via
    if not via:
        return np.zeros((0, 2))
    e, n = result.frame.to_local(lat_deg=np.array([v.lat_deg for v in via]), lon_deg=np.array([v.lon_deg for v in via]))
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n)])

# --- drawing primitives -----------------------------------------------------------------------


class MapDraw:
    """Draws the shared map elements in the local plane (``geo=False``) or in lon/lat (``geo=True``)."""

    def __init__(self, result: PlanResult, ax: Axes, scale: LengthScale, *, geo: bool) -> None:
        self.result = result
        self.ax = ax
        self.scale = scale
        self.geo = geo
        self.handles: list[Any] = []
        #: the axes of the colour bar of the explored nodes, when drawn
        self.colorbar_ax: Axes | None = None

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
            ring = self.xy(offset_outline(v, margin))
            ring = np.vstack([ring, ring[:1]])
            self.ax.plot(ring[:, 0], ring[:, 1], ls="--", color=ZONE_EDGE if hot else MARGIN_COLOR,
                         lw=2.2 if hot else 1.3, gid="margin")
            c = self.xy(v.mean(axis=0)[None, :])[0]
            self.ax.text(c[0], c[1], poly.name, ha="center", va="center", fontsize=8.5, color="#3d0000",
                         fontweight="bold", zorder=6)
        if has_zones(self.result):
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

    def path(self, runs: list[Run], *, color: str | None = None, label: str | None = None,
             lw: float | None = None) -> None:
        """The trajectory, one colour per source (or one ``color`` and width ``lw`` for all)."""
        seen: set[str] = set()
        for i, run in enumerate(runs):
            lab, col, style_lw = source_style(run.source, i)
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
            self.ax.plot([j[0]], [j[1]], marker="D", ms=6, color=source_style(run.source)[1], mec="white", zorder=7)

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

    def via_points(self) -> None:
        """The route's via points (``via:``), numbered, with the circle of ``pass_within_m`` when given."""
        via = self.result.mission.via
        if not via:
            return
        xy_m = via_local(self.result)
        xy = self.xy(xy_m)
        for i, v in enumerate(via):
            if v.pass_within_m > 0:
                ring = self.xy(self._circle(float(xy_m[i, 0]), float(xy_m[i, 1]), v.pass_within_m))
                self.ax.plot(ring[:, 0], ring[:, 1], color=VIA_COLOR, lw=0.9, ls=":", zorder=7)
            self.ax.annotate(f"V{i + 1}", xy=(xy[i, 0], xy[i, 1]), xytext=(6, 6), textcoords="offset points",
                             fontsize=10, fontweight="bold", color=VIA_COLOR, zorder=9)
        self.ax.plot(xy[:, 0], xy[:, 1], ls="none", marker="*", ms=12, color=VIA_COLOR, mec="white", mew=0.8,
                     zorder=9, gid="via")
        self.handles.append(Line2D([], [], ls="none", marker="*", ms=11, color=VIA_COLOR,
                                   label=f"via points ({len(via)})"))

    def flown(self, flown_m: FloatArray | None) -> None:
        """The simulated as-flown track."""
        if flown_m is None:
            return
        xy = self.xy(flown_m)
        self.ax.plot(xy[:, 0], xy[:, 1], color=FLOWN_COLOR, lw=1.3, ls=(0, (4, 2)), zorder=6, gid="flown")
        self.handles.append(Line2D([], [], color=FLOWN_COLOR, lw=1.3, ls=(0, (4, 2)),
                                   label="as flown (simulated)"))

    def landing(self) -> None:
        """A landing's final approach (solid), its go-around either way (dotted) and the touchdown (docs/landing.md)."""
        pieces = landing_pieces(self.result)
        if not pieces:
            return
        approach, *go = pieces
        xy = self.xy(approach)
        self.ax.plot(xy[:, 0], xy[:, 1], color=LANDING_COLOR, lw=2.4, zorder=6, gid="landing-approach")
        for g in go:
            gxy = self.xy(g)
            self.ax.plot(gxy[:, 0], gxy[:, 1], color=LANDING_COLOR, lw=1.0, ls=":", zorder=6, gid="landing-go-around")
        self.ax.plot([xy[-1, 0]], [xy[-1, 1]], marker="v", ms=9, color=LANDING_COLOR, mec="white", ls="none", zorder=9)
        self.handles.append(Line2D([], [], color=LANDING_COLOR, lw=2.4, marker="v", label="final approach / touchdown"))
        self.handles.append(Line2D([], [], color=LANDING_COLOR, lw=1.0, ls=":", label="go-around (either way)"))

    def min_clearance(self) -> None:
        """The point of minimum clearance and the gap to the zone boundary."""
        c = self.result.metrics.clearances
        traj = self.result.trajectory
        if traj is None or not has_zones(self.result) or c is None:
            return
        pose = traj.pose_at(float(c.min_clearance_at_m))
        zone = next((z for z in self.result.problem.zones if z.name == c.min_clearance_zone), None)
        if zone is not None:
            d = math.hypot(pose.x_m - zone.x_m, pose.y_m - zone.y_m)
            bx = zone.x_m + (pose.x_m - zone.x_m) * zone.radius_m / d
            by = zone.y_m + (pose.y_m - zone.y_m) * zone.radius_m / d
        else:
            poly = next(p for p in problem_polygons(self.result.problem) if p.name == c.min_clearance_zone)
            _, q = _poly.point_boundary_distance(_poly.counter_clockwise(poly.array), np.array([pose.x_m]),
                                                 np.array([pose.y_m]))
            bx, by = float(q[0, 0]), float(q[0, 1])
        xy = self.xy(np.array([[pose.x_m, pose.y_m], [bx, by]]))
        self.ax.plot(xy[:, 0], xy[:, 1], color="black", lw=1.6, zorder=8)
        self.ax.plot([xy[0, 0]], [xy[0, 1]], marker="*", ms=13, color="gold", mec="black", zorder=9, ls="none")
        clr = self.scale.fmt_vs(float(c.min_clearance_m), self.result.problem.margin_m)
        self.handles.append(Line2D([], [], marker="*", ms=11, color="gold", mec="black", ls="none",
                                   label=f"min clearance {clr}"))

    def explored(self, fig: Figure, *, size: float = 5.0, colorbar: bool = True) -> None:
        """Expanded nodes coloured by expansion order, with a colour bar (placed by :func:`arrange`)."""
        t = self.result.search.trace
        n = int(t.x_m.shape[0])
        if n == 0:
            return
        stride = max(1, math.ceil(n / 150_000))
        idx = np.arange(0, n, stride)
        xy = self.xy(np.column_stack([t.x_m[idx], t.y_m[idx]]))
        keep = covered_last(xy, EXPLORED_CELLS)
        idx, xy = idx[keep], xy[keep]
        sc = self.ax.scatter(xy[:, 0], xy[:, 1], c=idx, cmap="viridis", s=size, lw=0, zorder=4, gid="explored",
                             rasterized=n > 20_000)
        if colorbar:
            self.colorbar_ax = fig.add_axes((0.9, 0.1, 0.02, 0.8))
            cb = fig.colorbar(sc, cax=self.colorbar_ax)
            cb.set_label("expansion order (index)")
        self.handles.append(Line2D([], [], ls="none", marker="o", ms=5, color=mpl.colormaps["viridis"](0.6),
                                   label=f"expanded nodes ({n:,})"))

    def legend(self, fig: Figure, *, ncol: int = 4) -> Legend | None:
        """A figure legend, to hang below the map's row (:class:`~gcsplan.report.figures.layout.Row`)."""
        if not self.handles:
            return None
        return fig.legend(handles=self.handles, loc="upper center", ncol=ncol, frameon=False)

    def row(self, fig: Figure, *, weight: float = 1.0) -> Row:
        """The map's row for :func:`arrange`: its axes, legend and colour bar."""
        return Row((self.ax,), weight=weight, legend=self.legend(fig), colorbar=self.colorbar_ax)


#: the landing's approach and go-around (figures 1 and 2)
LANDING_COLOR = "#1b7837"


def landing_pieces(result: PlanResult) -> list[FloatArray]:
    """The final approach, then the go-around either way, sampled (local m); empty without a landing."""
    if result.mission.landing is None or result.trajectory is None:
        return []
    from gcsplan.asflown.build import export_options_of
    from gcsplan.mavlink.landing import landing_plan

    lp = landing_plan(result, export_options_of(result.mission))
    if lp is None:
        return []
    step = draw_step(result)
    trajs = [lp.paths.approach, *(t for _, t in lp.paths.go_around)]
    return [t.sample(step)[:, 1:3] for t in trajs]


#: the expanded nodes are thinned on a grid of this many cells across the larger side of their box
#: (a cell is well under a pixel of the map, a marker several pixels wide)
EXPLORED_CELLS = 1500


def covered_last(xy: FloatArray, cells: int) -> NDArray[np.intp]:
    """Indices (ascending) of the points of ``xy`` that are the last one in their grid cell.

    A scatter drawn in order paints a later marker over an earlier one; markers in the same cell of a
    ``cells``-wide grid (a fraction of a pixel) cover each other, so only the last is drawn: uav-airfield's
    32 191 expanded nodes become about 6 700 markers that look the same, and the map draws in half the time.
    """
    if xy.shape[0] < 2:
        return np.arange(xy.shape[0])
    lo = xy.min(axis=0)
    span = float(np.max(xy.max(axis=0) - lo))
    if not span > 0.0:
        return np.array([xy.shape[0] - 1])
    ij = np.floor((xy - lo) * (cells / span)).astype(np.int64)
    key = ij[:, 0] * (cells + 1) + ij[:, 1]
    _, first_from_end = np.unique(key[::-1], return_index=True)
    return np.sort(xy.shape[0] - 1 - first_from_end)


def local_axes_labels(ax: Axes, scale: LengthScale) -> None:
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


@dataclass(frozen=True, slots=True)
class _MapLayers:
    """What figures 1 and 2 draw over the zones: the path, a rejected path, the flown track, waypoints."""

    result: PlanResult
    runs: list[Run]
    rejected: list[Run]
    waypoints_m: FloatArray | None
    flown_m: FloatArray | None

    @classmethod
    def of(cls, result: PlanResult, waypoints_latlon: FloatArray | None, flown_xy_m: FloatArray | None
           ) -> _MapLayers:
        traj = result.trajectory
        return cls(result=result, runs=sampled_runs(traj, draw_step(result)) if traj is not None else [],
                   rejected=rejected_runs(result), waypoints_m=waypoints_local(result, waypoints_latlon),
                   flown_m=flown_track(flown_xy_m))

    def extent(self) -> tuple[tuple[float, float, float, float], float]:
        """Map limits (m) and heading-arrow length, as :func:`map_extent`; a failed plan adds its nodes."""
        extras = [e for e in (self.waypoints_m, self.flown_m) if e is not None] + [r.xy_m for r in self.rejected]
        extras.append(via_local(self.result))
        extras += landing_pieces(self.result)
        if self.result.trajectory is None and self.result.search.trace.x_m.size:
            t = self.result.search.trace
            extras.append(np.column_stack([t.x_m, t.y_m]))
        return map_extent(self.result, self.runs, extras)

    def draw(self, md: MapDraw, fig: Figure, arrow_m: float) -> None:
        """Zones, then (failed plan) explored nodes, the path, the flown track, waypoints, minimum, A and B."""
        md.zones()
        if self.result.trajectory is None:
            md.explored(fig)
        md.path(self.runs)
        md.path(self.rejected, color=ZONE_EDGE, label="trajectory rejected by the verifier", lw=1.6)
        md.flown(self.flown_m)
        md.landing()
        md.waypoints(self.waypoints_m)
        md.via_points()
        md.min_clearance()
        md.endpoints(arrow_m)
        draw_wind_arrow(md.ax, self.result.metrics.wind, geo=md.geo)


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
    with figure_style():
        scale = length_scale(result.problem.min_turn_radius_m)
        layers = _MapLayers.of(result, waypoints_latlon, flown_xy_m)
        ext, arrow_m = layers.extent()
        fig = Figure(figsize=fig_size_for(ext, 10.0, 1.6), dpi=DPI)
        ax = fig.add_subplot()
        md = MapDraw(result, ax, scale, geo=False)
        layers.draw(md, fig, arrow_m)
        ax.set_xlim(ext[0] / scale.factor_m, ext[1] / scale.factor_m)
        ax.set_ylim(ext[2] / scale.factor_m, ext[3] / scale.factor_m)
        local_axes_labels(ax, scale)
        ax.set_title(f"{result.mission.name}: trajectory in the local frame (azimuthal equidistant at A)\n"
                     + status_title(result, scale))
        _info_box(ax, extra, scale)
        arrange(fig, [md.row(fig)])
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
    with figure_style():
        scale = length_scale(result.problem.min_turn_radius_m)
        layers = _MapLayers.of(result, waypoints_latlon, flown_xy_m)
        ext_m, arrow_m = layers.extent()
        corners = np.array([[ext_m[0], ext_m[2]], [ext_m[1], ext_m[2]], [ext_m[0], ext_m[3]], [ext_m[1], ext_m[3]],
                            [0.5 * (ext_m[0] + ext_m[1]), ext_m[2]], [0.5 * (ext_m[0] + ext_m[1]), ext_m[3]]])
        fig = Figure(figsize=(10.0, 5.0), dpi=DPI)
        ax = fig.add_subplot()
        md = MapDraw(result, ax, scale, geo=True)
        cxy = md.xy(corners)
        lon0, lon1 = float(cxy[:, 0].min()), float(cxy[:, 0].max())
        lat0, lat1 = float(cxy[:, 1].min()), float(cxy[:, 1].max())
        aspect = 1.0 / max(math.cos(math.radians(0.5 * (lat0 + lat1))), 0.05)
        fig.set_size_inches(*fig_size_for((lon0, lon1, lat0 * aspect, lat1 * aspect), 10.0, 1.6))
        layers.draw(md, fig, arrow_m)
        ax.set_xlim(lon0, lon1)
        ax.set_ylim(lat0, lat1)
        ax.set_aspect(aspect, adjustable="box")
        ax.set_xlabel("longitude (deg, east positive)")
        ax.set_ylabel("latitude (deg, north positive)")
        ax.set_title(f"{result.mission.name}: trajectory in geographic coordinates "
                     f"(sphere R = {result.frame.earth_radius_m / 1000.0:g} km)\n" + status_title(result, scale))
        arrange(fig, [md.row(fig)])
    return fig

