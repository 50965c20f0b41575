"""The small structures the kernels take instead of long lists of arrays (numba NamedTuples).

- :class:`Scene`: the inflated circles, the search region and the grid index of the circles (with the
  polygons packed after the grid meta, see :mod:`gcsplan.planner._kernels.polygon`);
- :class:`GoalBound`: the obstacle-aware goal-distance bound (tangent-graph distances and scratch);
- :class:`Lattice`: start, goal and the search lattice of the paper (primitives, keys, limits).

numba compiles one specialisation per field type, so the constructors in the planner modules give
every field its exact type (float64 and int64 arrays, Python floats and ints).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Scene(NamedTuple):
    """Zones (inflated circles ``zx, zy, zr``), ``region`` = [xmin, xmax, ymin, ymax] and the grid index.

    The grid: ``gm`` float (5,): x0, y0, cell, nx, ny of a uniform grid of square cells (polygons
    follow, see :func:`gcsplan.planner._kernels.polygon.grid_poly_free`); ``gs`` int64 (nx*ny + 1,) and
    ``gi`` int64: CSR lists of the zones whose (slightly padded) bounding box overlaps each cell, cell
    (ix, iy) at row ix * ny + iy; ``stamp`` int64 (n + 1,): scratch to test each zone once per query
    (last slot: query counter). A zone that can touch a segment is listed in a cell the segment passes
    through, so testing the zones listed in those cells gives exactly the answer of the loop over all
    zones, at a cost that does not grow with the number of zones far from the segment.
    """

    zx: np.ndarray
    zy: np.ndarray
    zr: np.ndarray
    region: np.ndarray
    gm: np.ndarray
    gs: np.ndarray
    gi: np.ndarray
    stamp: np.ndarray


class GoalBound(NamedTuple):
    """The tangent graph's distances to the goal and scratch for
    :func:`gcsplan.planner._kernels.tangent.goal_bound_query`; ``use`` False: no bound (dummies)."""

    dist: np.ndarray
    node_a: np.ndarray
    circ_start: np.ndarray
    circ_nodes: np.ndarray
    tol: float
    vals: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    tc: np.ndarray
    use: bool


class Lattice(NamedTuple):
    """Start and goal poses (3,), the turn radius and the paper's lattice: primitive length, the
    curvatures in the order children are pushed, key cell and heading bins, the terminal connection
    distance, the node limit and the tolerance of the pruning rule (Eq. 16)."""

    start: np.ndarray
    goal: np.ndarray
    radius: float
    prim_len: float
    curvatures: np.ndarray
    cell: float
    n_headings: int
    connect_dist: float
    node_limit: int
    eps: float
