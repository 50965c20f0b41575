"""The wind on the map figures: an arrow in the upper right corner, with its speed and direction.

The arrow points where the air moves. On figure 1 (local plane, equal axes) it is the grid
direction of the plan's wind (``wind_east_m_s``, ``wind_north_m_s``); on figure 2 (longitude and
latitude, axes scaled so north is up and distances look alike) it is the true direction. A calm
gets the label only. Nothing is drawn for a plan without wind.
"""

from __future__ import annotations

import math

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.transforms import offset_copy

from gcsplan.metrics import WindMeasures

#: colour of the wind arrow and its label
WIND_COLOR = "#225ea8"
#: arrow length (points) and its centre (axes fraction)
_LENGTH_PT = 34.0
_CENTRE = (0.93, 0.87)


def wind_label(wind: WindMeasures) -> str:
    """``'wind 10 m/s\\nfrom 270°'``."""
    return f"wind {wind.wind_speed_m_s:g} m/s\nfrom {wind.wind_from_deg:g}°"


def draw_wind_arrow(ax: Axes, wind: WindMeasures | None, *, geo: bool) -> None:
    """The wind arrow and label on a map axes (module doc); nothing without wind."""
    if wind is None:
        return
    speed = float(wind.wind_speed_m_s)
    if speed > 0.0:
        if geo:
            to = math.radians(float(wind.wind_from_deg) + 180.0)
            dx, dy = math.sin(to), math.cos(to)
        else:
            we, wn = float(wind.wind_east_m_s), float(wind.wind_north_m_s)
            dx, dy = we / math.hypot(we, wn), wn / math.hypot(we, wn)
        half = 0.5 * _LENGTH_PT
        fig = ax.figure if isinstance(ax.figure, Figure) else ax.figure.figure  # a subfigure's root figure
        tip = offset_copy(ax.transAxes, fig=fig, x=half * dx, y=half * dy, units="points")
        ax.annotate("", xy=_CENTRE, xycoords=tip, xytext=(-_LENGTH_PT * dx, -_LENGTH_PT * dy),
                    textcoords="offset points", zorder=11, gid="wind",
                    arrowprops={"arrowstyle": "-|>", "color": WIND_COLOR, "lw": 2.4, "mutation_scale": 18})
    ax.annotate(wind_label(wind) if speed > 0.0 else "calm", xy=_CENTRE, xycoords="axes fraction",
                xytext=(0.0, -0.5 * _LENGTH_PT - 6.0), textcoords="offset points", ha="center", va="top",
                fontsize=8.5, color=WIND_COLOR, fontweight="bold", zorder=11,
                bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
