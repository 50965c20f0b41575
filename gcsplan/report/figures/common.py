"""What every figure shares: the fixed style, colours, sampled trajectory runs, clearances, map extents."""

from __future__ import annotations

import contextlib
import io
import math
import textwrap
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib as mpl
import matplotlib.image
import matplotlib.style
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from gcsplan import polygon_geometry as _poly
from gcsplan.errors import PlanningError
from gcsplan.export.atomic import write_atomic
from gcsplan.planner.state_space import propagate_array
from gcsplan.report.figures.layout import agg_canvas
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, LengthScale

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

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
    # titles at the top of their axes: no search for decorations above it at every draw (layout.py)
    "axes.titley": 1.0,
    # tick labels in full (47.4725, not an offset text that would sit in the title's place)
    "axes.formatter.useoffset": False,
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
def figure_style() -> Iterator[None]:
    with matplotlib.style.context("default"), mpl.rc_context(_STYLE):
        yield


def source_style(source: str, i: int = 0) -> tuple[str, str, float]:
    return SOURCE_STYLE.get(source, (source, _OTHER_COLORS[i % len(_OTHER_COLORS)], 2.0))


def wrap(text: str, width: int = 95) -> str:
    return "\n".join(textwrap.wrap(text, width)) if text else ""


# --- geometry helpers -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Run:
    """Consecutive segments of one source, sampled: ``xy_m`` (N, 2), arc lengths ``s0_m``..``s1_m``."""

    source: str
    xy_m: FloatArray
    s0_m: float
    s1_m: float


def sampled_runs(traj: Trajectory, step_m: float) -> list[Run]:
    """The trajectory split into runs of equal ``source``, each sampled at about ``step_m``."""
    runs: list[Run] = []
    pts: list[FloatArray] = []
    cur = ""
    s0 = s = 0.0
    for seg in traj.segments:
        if seg.source != cur and pts:
            runs.append(Run(cur, np.vstack(pts), s0, s))
            pts, s0 = [], s
        cur = seg.source
        n = max(2, math.ceil(seg.length_m / step_m) + 1)
        poses = propagate_array(seg.start, seg.curvature_1pm, np.linspace(0.0, seg.length_m, n))
        pts.append(poses[:, :2] if not pts else poses[1:, :2])
        s += seg.length_m
    if pts:
        runs.append(Run(cur, np.vstack(pts), s0, s))
    return runs


def rejected_runs(result: PlanResult) -> list[Run]:
    """The path the search found but the verifier rejected (status ``verification_failed``), if any."""
    if result.trajectory is not None or not result.search.segments:
        return []
    try:
        traj = Trajectory(result.search.segments)
    except PlanningError:
        return []
    return sampled_runs(traj, result.problem.min_turn_radius_m / 60.0)


def draw_step(result: PlanResult) -> float:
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


def polygon_arrays(result: PlanResult) -> list[FloatArray]:
    return [_poly.counter_clockwise(p.array) for p in problem_polygons(result.problem)]


def has_zones(result: PlanResult) -> bool:
    return bool(result.problem.zones) or bool(problem_polygons(result.problem))


def nearest_clearance(result: PlanResult, xy_m: FloatArray) -> FloatArray:
    """Clearance (m) of each point (N, 2) to the nearest zone boundary; +inf without zones."""
    if not has_zones(result) or xy_m.shape[0] == 0:
        return np.full(xy_m.shape[0], math.inf)
    return np.asarray(zone_clearances(result, xy_m).min(axis=1), dtype=np.float64)


def zone_clearances(result: PlanResult, xy_m: FloatArray) -> FloatArray:
    """Clearance (m) of each point to each zone, circles then polygons (negative inside): (N, Z + P)."""
    zx, zy, zr = _zone_arrays(result)
    cols = [np.hypot(xy_m[:, 0, None] - zx[None, :], xy_m[:, 1, None] - zy[None, :]) - zr[None, :]]
    cols += [_poly.point_signed_distance(v, xy_m[:, 0], xy_m[:, 1])[:, None] for v in polygon_arrays(result)]
    out: FloatArray = np.concatenate(cols, axis=1)
    return out


def track_distance(xy_m: FloatArray) -> FloatArray:
    """Cumulative distance along a polyline (N, 2)."""
    d = np.hypot(np.diff(xy_m[:, 0]), np.diff(xy_m[:, 1]))
    return np.concatenate([[0.0], np.cumsum(d)])


def waypoints_local(result: PlanResult, waypoints_latlon: FloatArray | None) -> FloatArray | None:
    if waypoints_latlon is None:
        return None
    w = np.asarray(waypoints_latlon, dtype=np.float64).reshape(-1, 2)
    e, n = result.frame.to_local(lat_deg=w[:, 0], lon_deg=w[:, 1])
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n)])


def flown_track(flown_xy_m: FloatArray | None) -> FloatArray | None:
    if flown_xy_m is None:
        return None
    f = np.asarray(flown_xy_m, dtype=np.float64).reshape(-1, 2)
    return f if f.shape[0] >= 2 else None


def status_title(result: PlanResult, scale: LengthScale) -> str:
    """A one-line summary (solved) or the failure reason (failed)."""
    m = result.metrics
    if result.solved and m.path is not None and m.clearances is not None:
        straight = m.search.straight_line_m
        extra = (m.path.length_m / straight - 1.0) * 100.0 if straight > 0 else 0.0
        clr = scale.fmt_vs(m.clearances.min_clearance_m, result.problem.margin_m)
        return (f"length {scale.fmt(m.path.length_m)} (straight line {scale.fmt(straight)}, "
                f"+{extra:.1f} %), min clearance {clr} to {m.clearances.min_clearance_zone}")
    return wrap(f"FAILED ({result.status.value}): {result.failure_reason}")


def _extent(points: list[FloatArray], pad: float = 0.06) -> tuple[float, float, float, float]:
    allp = np.vstack([p.reshape(-1, 2) for p in points if p.size])
    x0, y0 = allp.min(axis=0)
    x1, y1 = allp.max(axis=0)
    span = max(x1 - x0, y1 - y0, 1e-9)
    return (float(x0 - pad * span), float(x1 + pad * span), float(y0 - pad * span), float(y1 + pad * span))


def map_extent(result: PlanResult, runs: list[Run], extras: list[FloatArray]
                ) -> tuple[tuple[float, float, float, float], float]:
    """Map limits (m) that show zones with margin, A, B, the path, ``extras`` and the heading arrows.

    Returns the limits (x0, x1, y0, y1) and the heading-arrow length in metres.
    """
    pts: list[FloatArray] = []
    grow = result.problem.margin_m
    for z in result.problem.zones:
        r = z.radius_m + grow
        pts.append(np.array([[z.x_m - r, z.y_m - r], [z.x_m + r, z.y_m + r]]))
    for v in polygon_arrays(result):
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


def fig_size_for(ext: tuple[float, float, float, float], width_in: float, extra_h_in: float) -> tuple[float, float]:
    ratio = (ext[3] - ext[2]) / max(ext[1] - ext[0], 1e-9)
    return width_in, float(np.clip(width_in * ratio, 3.2, 9.0) + extra_h_in)



def source_spans(ax: Axes, runs: list[Run], scale: LengthScale) -> list[Any]:
    """Shade the along-track spans of every source other than the A* chain; legend handles."""
    handles: list[Any] = []
    seen: set[str] = set()
    for i, run in enumerate(runs):
        if run.source == "search":
            continue
        lab, col, _ = source_style(run.source, i)
        ax.axvspan(run.s0_m / scale.factor_m, run.s1_m / scale.factor_m, color=col, alpha=0.10, lw=0)
        if run.source not in seen:
            seen.add(run.source)
            handles.append(Patch(facecolor=col, alpha=0.25, label=f"{lab} (span)"))
    return handles



# --- writing ----------------------------------------------------------------------------------


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` to PNG at ``path`` atomically, without time or version metadata.

    One draw on the figure's Agg canvas, at :data:`DPI` on white (``savefig`` draws a figure with
    a layout engine twice, and this one's are laid out by :func:`~gcsplan.report.figures.layout.arrange`;
    a figure that still has an engine gets it run once, in the draw). zlib level 1 (Pillow's
    default is 6): the same pixels and deterministic bytes; on uav-airfield's five figures it saves
    about 0.1 s of 1.3 s of rendering for files about 10 % larger.

    Raises
    ------
    ExportError
        When the file cannot be written.
    """
    buf = io.BytesIO()
    with figure_style():
        if fig.dpi != DPI:
            fig.set_dpi(DPI)
        fig.patch.set_facecolor("white")
        canvas = agg_canvas(fig)
        canvas.draw()  # type: ignore[no-untyped-call]
        rgba = canvas.buffer_rgba()  # type: ignore[no-untyped-call]
        matplotlib.image.imsave(buf, rgba, format="png", dpi=DPI, metadata={"Software": None},  # type: ignore[dict-item]
                                pil_kwargs={"compress_level": 1})
    write_atomic(path, buf.getvalue())
    return Path(path)
