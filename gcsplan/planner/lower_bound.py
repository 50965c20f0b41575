"""Exact Euclidean shortest paths around circles: the hard lower bound of every planned length.

No curvature-limited path from the start to the goal can be shorter than the Euclidean shortest path
between their positions that stays outside the inflated zones (radius + safety margin). That path
is made of tangent segments and arcs of the circles, so it is found exactly on the *tangent graph*:
nodes are the start, the goal and the tangent points of every free point-circle and circle-circle
tangent; edges are those tangent segments and the free arcs between neighbouring tangent points on
each circle; Dijkstra gives the length. Overlapping circles are handled by dropping tangent points
and arcs that lie inside another circle, and circles swallowed by another one.

The same graph, searched from the goal, gives :class:`GoalDistanceBound`: for any point, a lower
bound on the free Euclidean distance to the goal, used as an obstacle-aware admissible heuristic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gcsplan.planner import _kernels as _k
from gcsplan.planner.spatial import ZoneGrid
from gcsplan.units import FloatArray

IntArray = npt.NDArray[np.int64]

#: relative tolerance of "touching counts as free" (times the scene's length scale)
REL_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class TangentGraph:
    """Nodes (``n_points`` given points first, then tangent points) and undirected weighted edges."""

    n_points: int
    node_x_m: FloatArray
    node_y_m: FloatArray
    node_circle: IntArray
    node_angle_rad: FloatArray
    edge_u: IntArray
    edge_v: IntArray
    edge_m: FloatArray
    circle_starts: IntArray
    circle_nodes: IntArray

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.node_x_m.size)

    def distances_from(self, node: int) -> tuple[FloatArray, IntArray]:
        """Shortest distances (metres, inf where unreachable) and predecessors from ``node``."""
        return _k.dijkstra(self.n_nodes, self.edge_u, self.edge_v, self.edge_m, int(node))


def _tolerance(points: Sequence[tuple[float, float]], grid: ZoneGrid) -> float:
    scale = max([1.0] + [abs(v) for p in points for v in p]
                + [float(np.abs(grid.zx).max() + grid.zr.max()) if grid.n_zones else 0.0,
                   float(np.abs(grid.zy).max()) if grid.n_zones else 0.0])
    return REL_TOL * scale


def build_tangent_graph(points: Sequence[tuple[float, float]], grid: ZoneGrid) -> TangentGraph:
    """The tangent graph of ``points`` (east_m, north_m) among the circles of ``grid``."""
    px = np.array([p[0] for p in points], dtype=np.float64)
    py = np.array([p[1] for p in points], dtype=np.float64)
    tol = _tolerance(points, grid)
    nx, ny, nc, na, eu, ev, ew, cs, cn = _k.tangent_graph(px, py, grid.kernel_scene(), tol)
    return TangentGraph(
        n_points=len(points), node_x_m=nx, node_y_m=ny, node_circle=nc, node_angle_rad=na,
        edge_u=eu, edge_v=ev, edge_m=ew, circle_starts=cs, circle_nodes=cn,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class EuclideanPath:
    """The shortest free Euclidean path: its length and its vertices.

    ``vertices`` are (east_m, north_m, circle) with circle = -1 for the two end points; two
    consecutive vertices on the same circle are joined by an arc of it, any other pair by a segment.
    ``length_m`` is ``inf`` (and ``vertices`` empty) when the goal cannot be reached at all.
    """

    length_m: float
    vertices: tuple[tuple[float, float, int], ...]

    @property
    def reachable(self) -> bool:
        """False when the zones separate the start from the goal."""
        return math.isfinite(self.length_m)


def _grid_for(points: Sequence[tuple[float, float]], zx: FloatArray, zy: FloatArray, zr: FloatArray) -> ZoneGrid:
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    return ZoneGrid.build(zx, zy, zr, (min(xs), max(xs), min(ys), max(ys)))


def shortest_path_around_circles(
    start_xy: tuple[float, float], goal_xy: tuple[float, float],
    centers_m: FloatArray | Sequence[tuple[float, float]], radii_m: FloatArray | Sequence[float],
    grid: ZoneGrid | None = None,
) -> EuclideanPath:
    """Exact shortest path from ``start_xy`` to ``goal_xy`` outside the open discs (centre, radius).

    Parameters
    ----------
    start_xy, goal_xy : (east_m, north_m)
        End points; a point inside a disc makes the goal unreachable (length inf).
    centers_m : (N, 2) array
        Circle centres in metres.
    radii_m : (N,) array
        Radii in metres (pass inflated radii, radius + safety margin, for the planner's bound), > 0.
    grid : ZoneGrid, optional
        A prebuilt index of the same circles.

    Examples
    --------
    >>> p = shortest_path_around_circles((-2.0, 0.0), (2.0, 0.0), [(0.0, 0.0)], [1.0])
    >>> round(p.length_m, 9) == round(2 * math.sqrt(3) + math.pi / 3, 9)
    True
    """
    c = np.asarray(centers_m, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii_m, dtype=np.float64).reshape(-1)
    pts = [(float(start_xy[0]), float(start_xy[1])), (float(goal_xy[0]), float(goal_xy[1]))]
    g = grid if grid is not None else _grid_for(pts, c[:, 0], c[:, 1], r)
    tol = _tolerance(pts, g)
    for p in pts:
        d = np.hypot(c[:, 0] - p[0], c[:, 1] - p[1])
        if (d < r - tol).any():
            return EuclideanPath(length_m=math.inf, vertices=())
    tg = build_tangent_graph(pts, g)
    dist, pred = tg.distances_from(0)
    length = float(dist[1])
    if not math.isfinite(length):
        return EuclideanPath(length_m=math.inf, vertices=())
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    verts = tuple(
        (float(tg.node_x_m[u]), float(tg.node_y_m[u]), int(tg.node_circle[u])) for u in chain
    )
    return EuclideanPath(length_m=length, vertices=verts)


def euclidean_lower_bound_m(
    start_xy: tuple[float, float], goal_xy: tuple[float, float],
    centers_m: FloatArray | Sequence[tuple[float, float]], radii_m: FloatArray | Sequence[float],
) -> float:
    """Length in metres of :func:`shortest_path_around_circles` (inf when unreachable)."""
    return shortest_path_around_circles(start_xy, goal_xy, centers_m, radii_m).length_m


class GoalDistanceBound:
    """For any free point, a lower bound on the free Euclidean distance to ``goal_xy``.

    The tangent graph of the goal is searched once (Dijkstra from the goal); a query then takes the
    direct segment when it is free, else the best tangent to a circle whose segment is free,
    continued along that circle to the next graph node (see ``_kernels.tangent.goal_bound_query``).
    Exact for most points and never above the true distance, so it is an admissible heuristic.
    """

    def __init__(self, goal_xy: tuple[float, float], grid: ZoneGrid) -> None:
        self.goal_xy = (float(goal_xy[0]), float(goal_xy[1]))
        self.grid = grid
        self.graph = build_tangent_graph([self.goal_xy], grid)
        self.dist_m, _ = self.graph.distances_from(0)
        self.tol_m = _tolerance([self.goal_xy], grid)
        n2 = max(1, 2 * grid.n_zones)
        self._vals = np.empty(n2)
        self._tx = np.empty(n2)
        self._ty = np.empty(n2)
        self._tc = np.empty(n2)

    def kernel_bound(self) -> _k.GoalBound:
        """The kernels' :class:`~gcsplan.planner._kernels.scene.GoalBound` (distances and scratch)."""
        g = self.graph
        return _k.GoalBound(self.dist_m, g.node_angle_rad, g.circle_starts, g.circle_nodes, self.tol_m,
                            self._vals, self._tx, self._ty, self._tc, True)

    def distance_m(self, x_m: float, y_m: float) -> float:
        """The lower bound at (x_m, y_m), metres."""
        return float(_k.goal_bound_query(float(x_m), float(y_m), self.goal_xy[0], self.goal_xy[1],
                                         self.kernel_bound(), self.grid.kernel_scene()))
