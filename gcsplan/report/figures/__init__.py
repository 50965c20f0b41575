"""Figures of a plan, the way the paper shows them (its Figures 1-5), written as PNG files.

The only package that imports matplotlib. It never touches ``pyplot`` or a display: every figure is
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
(:func:`gcsplan.report.markdown.length_scale`).

The package: :mod:`~gcsplan.report.figures.common` (style, colours, sampled runs, clearances, map
extents, :func:`save_figure`), :mod:`~gcsplan.report.figures.maps` (figures 1 and 2),
:mod:`~gcsplan.report.figures.clearance` (3), :mod:`~gcsplan.report.figures.heading` (4),
:mod:`~gcsplan.report.figures.search` (5) and :mod:`~gcsplan.report.figures.draw` (all of them into
``figures/``).
"""

from gcsplan.report.figures.clearance import figure_clearance
from gcsplan.report.figures.common import FIGURE_NAMES, save_figure
from gcsplan.report.figures.draw import draw_figures
from gcsplan.report.figures.heading import figure_heading_curvature
from gcsplan.report.figures.maps import figure_geographic, figure_local
from gcsplan.report.figures.search import figure_search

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
