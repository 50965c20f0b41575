"""A one-pass layout for the figures: axes placed from the measured size of the text around them.

matplotlib's constrained layout takes every axes' tight bounding box (every artist, every tick) in
two iterations, and ``savefig`` then draws the figure twice, once to lay it out and once to render
it; on the five figures of a plan that was more than half of ``gcsplan plan``. Our figures all
have one shape: rows of axes stacked top to bottom, each axes with a title above, tick labels and
an axis label below and to the left, optionally a colour bar to the right of a row and a legend
below it, and a figure title on top. :func:`arrange` measures only that text (in pixels, with the
Agg renderer the figure is saved with, whose text metrics are cached for the draw), places the
axes, and pins the axis labels where matplotlib's automatic placement would put them, so the one
draw does not measure the tick labels again. Titles are pinned by the style
(``axes.titley = 1.0`` in :data:`~gcsplan.report.figures.common.figure_style`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib as mpl
from matplotlib.axes import Axes
from matplotlib.axis import Axis, YAxis
from matplotlib.backend_bases import RendererBase
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Text
from matplotlib.transforms import Bbox, ScaledTranslation

#: space (points) at the figure's edges, between stacked rows and between axes side by side
EDGE_PT = 5.0
ROW_GAP_PT = 10.0
COLUMN_GAP_PT = 16.0
#: the colour bar: gap to its axes and width (points), and its height as a share of its axes'
COLORBAR_GAP_PT = 8.0
COLORBAR_WIDTH_PT = 14.0
COLORBAR_SHRINK = 0.85
#: height (points) that axes of a fixed aspect ratio may leave empty before the figure is made shorter
TRIM_PT = 6.0


@dataclass(frozen=True, slots=True)
class Row:
    """Axes side by side with equal widths, their share of the free height, and what hangs on them.

    ``legend`` (a figure legend) is centred below the row; ``colorbar`` (the axes of a colour bar)
    stands right of the last axes, :data:`COLORBAR_SHRINK` of its height (of the box it keeps after
    its aspect ratio is applied).
    """

    axes: Sequence[Axes]
    weight: float = 1.0
    legend: Legend | None = None
    colorbar: Axes | None = None


@dataclass(slots=True)
class _Room:
    """Pixels an axes needs around its box for its text, and the offsets of its two axis labels."""

    left: float = 0.0
    right: float = 0.0
    bottom: float = 0.0
    top: float = 0.0
    xlabel_px: float = 0.0
    ylabel_px: float = 0.0


def agg_canvas(fig: Figure) -> FigureCanvasAgg:
    """The figure's Agg canvas (attached when the figure has none), the one it is laid out and saved with."""
    canvas = fig.canvas
    if type(canvas) is FigureCanvasAgg:
        return canvas
    return FigureCanvasAgg(fig)


def _renderer(fig: Figure) -> RendererBase:
    """The Agg renderer of the figure's canvas at its size now (the one the draw reuses, text metrics cached)."""
    renderer: RendererBase = agg_canvas(fig).get_renderer()  # type: ignore[no-untyped-call]
    return renderer


def _label_right(ax: Axes) -> bool:
    """Whether the y axis label (and tick labels) of ``ax`` are on its right, as on a colour bar."""
    return str(ax.yaxis.get_label_position()) == "right"


def _tick_labels(axis: Axis, renderer: RendererBase) -> list[Bbox]:
    """Extents (px) of the visible major tick labels inside the view limits (either side of the axes)."""
    axis.get_majorticklabels()  # updates the ticks for the current limits and axes size
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
    return [label.get_window_extent(renderer) for t in axis.get_major_ticks() if lo - tol <= t.get_loc() <= hi + tol
            for label in (t.label1, t.label2) if label.get_visible() and label.get_text()]


def _text_px(text: Text, renderer: RendererBase) -> tuple[float, float]:
    if not (text.get_visible() and text.get_text()):
        return 0.0, 0.0
    bb = text.get_window_extent(renderer)
    return bb.width, bb.height


def _axis_room(axis: Axis, labels: list[Bbox], px_per_pt: float, renderer: RendererBase) -> tuple[float, float]:
    """Pixels from the spine to the far edge of the tick labels ``labels``, and to that of the axis label."""
    vertical = isinstance(axis, YAxis)
    across = max((bb.width if vertical else bb.height for bb in labels), default=0.0)
    to_labels = axis.get_tick_padding() * px_per_pt
    if across > 0.0:  # the ticks were made under the style the figure is arranged in
        to_labels += float(mpl.rcParams["ytick.major.pad" if vertical else "xtick.major.pad"]) * px_per_pt + across
    lw, lh = _text_px(axis.label, renderer)
    label_across = lw if vertical else lh
    return to_labels, to_labels + (axis.labelpad * px_per_pt + label_across if label_across > 0.0 else 0.0)


def _legend_px(legend: Legend | None, renderer: RendererBase, px_per_pt: float) -> float:
    """Height (px) a legend hung below a row takes, with the pad matplotlib puts above it."""
    if legend is None:
        return 0.0
    pad = legend.borderaxespad * legend.prop.get_size_in_points() * px_per_pt
    return float(legend.get_window_extent(renderer).height) + pad


def _room(ax: Axes, renderer: RendererBase, px_per_pt: float) -> _Room:
    """What ``ax`` needs around its box (x axis at the bottom, y axis left or right), at its position now."""
    room = _Room()
    xlabels, ylabels = _tick_labels(ax.xaxis, renderer), _tick_labels(ax.yaxis, renderer)
    x_to_labels, room.bottom = _axis_room(ax.xaxis, xlabels, px_per_pt, renderer)
    y_to_labels, y_total = _axis_room(ax.yaxis, ylabels, px_per_pt, renderer)
    room.xlabel_px = x_to_labels + ax.xaxis.labelpad * px_per_pt
    room.ylabel_px = y_to_labels + ax.yaxis.labelpad * px_per_pt
    if _label_right(ax):
        room.right = y_total
    else:
        room.left = y_total
    # tick labels at the ends of an axis stand out over the axes box
    box = ax.get_window_extent(renderer)
    room.left = max([room.left] + [box.x0 - bb.x0 for bb in xlabels])
    room.right = max([room.right] + [bb.x1 - box.x1 for bb in xlabels])
    _, th = _text_px(ax.title, renderer)
    room.top = max([th + mpl.rcParams["axes.titlepad"] * px_per_pt] + [bb.y1 - box.y1 for bb in ylabels])
    room.bottom = max([room.bottom] + [box.y0 - bb.y0 for bb in ylabels])
    return room


def _place(fig: Figure, rows: Sequence[Row], title: Text | None, renderer: RendererBase,
           heights_px: Sequence[float] | None = None) -> tuple[dict[Axes, _Room], list[float], list[float]]:
    """One pass: measure at the current positions, then set new ones.

    The rows share the free height by weight, or are ``heights_px`` tall. Returns what was
    measured, the height (px) each row got, and the height its axes keep after their aspect
    ratio is applied.
    """
    width, height = fig.bbox.width, fig.bbox.height
    px_per_pt = fig.dpi / 72.0
    edge = EDGE_PT * px_per_pt
    rooms = {ax: _room(ax, renderer, px_per_pt) for row in rows for ax in row.axes}
    bars = {row.colorbar: _room(row.colorbar, renderer, px_per_pt) for row in rows if row.colorbar is not None}
    rooms.update(bars)
    top = edge
    if title is not None and title.get_text():
        title.set_y(1.0 - edge / height)
        top += _text_px(title, renderer)[1] + edge
    legend_px = [_legend_px(row.legend, renderer, px_per_pt) for row in rows]
    above = [max(rooms[ax].top for ax in row.axes) for row in rows]
    below = [max(rooms[ax].bottom for ax in row.axes) + lg for row, lg in zip(rows, legend_px, strict=True)]
    free = height - top - edge - sum(above) - sum(below) - ROW_GAP_PT * px_per_pt * (len(rows) - 1)
    total_weight = sum(row.weight for row in rows)
    left = max(rooms[row.axes[0]].left for row in rows)
    y = height - top
    got: list[float] = []
    used: list[float] = []
    for i, (row, up, down, lg) in enumerate(zip(rows, above, below, legend_px, strict=True)):
        y -= up
        h = max(free * row.weight / total_weight if heights_px is None else heights_px[i], 1.0)
        right = rooms[row.axes[-1]].right
        if row.colorbar is not None:
            right = max(right, (COLORBAR_GAP_PT + COLORBAR_WIDTH_PT) * px_per_pt + bars[row.colorbar].right)
        gaps = [rooms[a].right + COLUMN_GAP_PT * px_per_pt + rooms[b].left
                for a, b in zip(row.axes[:-1], row.axes[1:], strict=True)]
        w = max((width - 2.0 * edge - left - right - sum(gaps)) / len(row.axes), 1.0)
        x = edge + left
        for j, ax in enumerate(row.axes):
            ax.set_position((x / width, (y - h) / height, w / width, h / height))
            ax.apply_aspect()
            x += w + (gaps[j] if j < len(gaps) else 0.0)
        got.append(h)
        used.append(max(ax.get_position(original=False).height for ax in row.axes) * height)
        if row.colorbar is not None:
            box = row.axes[-1].get_position(original=False)
            row.colorbar.set_position((box.x1 + COLORBAR_GAP_PT * px_per_pt / width,
                                       box.y0 + 0.5 * (1.0 - COLORBAR_SHRINK) * box.height,
                                       COLORBAR_WIDTH_PT * px_per_pt / width, COLORBAR_SHRINK * box.height))
        y -= h + down
        if row.legend is not None:
            row.legend.set_bbox_to_anchor((0.5, (y + lg) / height), transform=fig.transFigure)  # its top
        y -= ROW_GAP_PT * px_per_pt
    return rooms, got, used


def arrange(fig: Figure, rows: Sequence[Row], *, title: Text | None = None) -> None:
    """Place the axes of ``rows`` (top to bottom) in ``fig`` around their measured text; see the module doc.

    Call it last, when every artist, limit and label is set, under the style the figure is drawn
    with. When axes of a fixed aspect ratio (maps) cannot use the height of their row, the figure
    is made shorter by what they leave empty. It attaches an Agg canvas to ``fig`` (:func:`agg_canvas`)
    and switches off any layout engine. Figure legends of the rows must use ``loc="upper center"``:
    their anchor is set here.

    Parameters
    ----------
    fig : Figure
        The figure, at its final size and dpi.
    rows : sequence of Row
        The rows of axes, top to bottom.
    title : Text, optional
        The figure title (``fig.suptitle(...)``), kept at the top edge.
    """
    fig.set_layout_engine("none")
    renderer = _renderer(fig)
    _place(fig, rows, title, renderer)
    rooms, got, used = _place(fig, rows, title, renderer)  # again: tick labels follow the axes sizes of pass 1
    dpi = fig.dpi
    slack = sum(got) - sum(used)
    if slack > TRIM_PT * dpi / 72.0:  # axes of a fixed aspect ratio left empty rows: the figure loses them
        w_in, h_in = fig.get_size_inches()
        fig.set_size_inches(w_in, h_in - slack / dpi)
        rooms, _, _ = _place(fig, rows, title, _renderer(fig), heights_px=used)
    for ax, room in rooms.items():
        ax.xaxis.set_label_coords(0.5, 0.0, transform=ax.transAxes
                                  + ScaledTranslation(0.0, -room.xlabel_px / dpi, fig.dpi_scale_trans))
        side = 1.0 if _label_right(ax) else -1.0
        ax.yaxis.set_label_coords(0.5 + 0.5 * side, 0.5, transform=ax.transAxes
                                  + ScaledTranslation(side * room.ylabel_px / dpi, 0.0, fig.dpi_scale_trans))
