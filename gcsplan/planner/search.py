"""Weighted kinematic A* with a Dubins heuristic and a Dubins terminal connection (paper §3).

The search works in a plane (metres, ENU yaw). :func:`plan_path` takes a :class:`PlanningProblem`
and a :class:`PlannerConfig` and returns a :class:`SearchResult` whose ``status`` is a
:class:`PlanStatus`; expected failures are statuses, never exceptions.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.collision import CircleObstacles, Region
from gcsplan.planner.dubins import WORDS, DubinsPath
from gcsplan.planner.polygon_pack import PackedPolygons
from gcsplan.planner.spatial import ZoneGrid
from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.settings import PlannerConfig
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone


class PlanStatus(enum.StrEnum):
    """Outcome of a search; the value is the status string of trajectory.json."""

    SOLVED = "solved"
    START_IN_ZONE = "start_in_zone"
    GOAL_IN_ZONE = "goal_in_zone"
    OPEN_EXHAUSTED = "open_exhausted"
    NODE_LIMIT = "node_limit"
    TIME_LIMIT = "time_limit"
    INFEASIBLE = "infeasible"
    VERIFICATION_FAILED = "verification_failed"
    CANCELLED = "cancelled"





@dataclass(frozen=True, slots=True, kw_only=True)
class PlanningProblem:
    """Start and goal poses, zones, safety margin and the minimum turn radius, all in the local plane."""

    start: Pose2
    goal: Pose2
    zones: tuple[CircleZone, ...]
    margin_m: float
    min_turn_radius_m: float
    polygons: tuple[PolygonZone, ...] = ()

    def region(self, region_margin_m: float) -> Region:
        """The rectangular search region of Eq. 11 (zones and polygons grown by the margin)."""
        xs = [self.start.x_m, self.goal.x_m]
        ys = [self.start.y_m, self.goal.y_m]
        for z in self.zones:
            r = z.radius_m + self.margin_m
            xs += [z.x_m - r, z.x_m + r]
            ys += [z.y_m - r, z.y_m + r]
        for p in self.polygons:
            x0, x1, y0, y1 = p.bounds()
            xs += [x0 - self.margin_m, x1 + self.margin_m]
            ys += [y0 - self.margin_m, y1 + self.margin_m]
        b = region_margin_m
        return Region(min(xs) - b, max(xs) + b, min(ys) - b, max(ys) + b)

    def packed_polygons(self, extra_margin_m: float = 0.0) -> PackedPolygons:
        """The polygons packed for the kernels, with the margin (plus ``extra_margin_m``)."""
        return PackedPolygons.build(self.polygons, self.margin_m + extra_margin_m)

    def obstacles(self, region_margin_m: float) -> CircleObstacles:
        """The collision model for this problem."""
        centers = np.array([[z.x_m, z.y_m] for z in self.zones], dtype=np.float64).reshape(-1, 2)
        radii = np.array([z.radius_m for z in self.zones], dtype=np.float64)
        return CircleObstacles(centers, radii, self.margin_m, self.region(region_margin_m))


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchTrace:
    """Per expanded node: pose, g, h, f and the OPEN size when it was popped. Arrays of shape (E,)."""

    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    g_m: FloatArray
    h_m: FloatArray
    f_m: FloatArray
    open_size: FloatArray

    @classmethod
    def empty(cls) -> SearchTrace:
        """A trace with no expansions."""
        z = np.zeros(0)
        return cls(x_m=z, y_m=z, yaw_rad=z, g_m=z, h_m=z, f_m=z, open_size=z)


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchResult:
    """What :func:`plan_path` found: status, the exact segments (search part then Dubins) and counters."""

    status: PlanStatus
    failure_reason: str = ""
    segments: tuple[Segment, ...] = ()
    dubins_word: str = ""
    expanded_nodes: int = 0
    generated_nodes: int = 0
    open_size_at_end: int = 0
    planning_time_s: float = 0.0
    trace: SearchTrace = field(default_factory=SearchTrace.empty)
    zones_involved: tuple[str, ...] = ()


def _zone_containing(obstacles: CircleObstacles, zones: tuple[CircleZone, ...], pose: Pose2) -> str | None:
    for z, r_eff in zip(zones, obstacles.inflated_radii_m, strict=True):
        d = math.hypot(pose.x_m - z.x_m, pose.y_m - z.y_m)
        if d <= r_eff:
            return (
                f"'{z.name}' ({d:.1f} m from its centre; radius_m {z.radius_m:g} + safety margin "
                f"{obstacles.margin_m:g} = {r_eff:g} m)"
            )
    return None


def initial_failure(problem: PlanningProblem, config: PlannerConfig) -> SearchResult | None:
    """The failure found at initialisation, or None.

    Start or goal inside an inflated zone (Eq. 12) gives START_IN_ZONE / GOAL_IN_ZONE; a proof that
    no curvature-bounded path exists (start or goal boxed in at the minimum turn radius, or the goal
    separated from the start by a ring of zones, :mod:`gcsplan.planner.infeasible`) gives INFEASIBLE
    with the zones of the proof in ``zones_involved``.
    """
    from gcsplan.planner import infeasible

    obstacles = problem.obstacles(config.region_margin_m)
    for status, pose, what in (
        (PlanStatus.START_IN_ZONE, problem.start, "start"),
        (PlanStatus.GOAL_IN_ZONE, problem.goal, "goal"),
    ):
        inside = _zone_containing(obstacles, problem.zones, pose)
        if inside is None and problem.polygons:
            packed = problem.packed_polygons()
            j = packed.containing(pose.x_m, pose.y_m)
            if j >= 0:
                d = packed.boundary_distance(j, pose.x_m, pose.y_m)
                inside = (f"'{problem.polygons[j].name}' (a polygon; {d:.1f} m from its boundary, safety "
                          f"margin {problem.margin_m:g} m)")
        if inside is not None:
            name = inside.split("'")[1]
            return SearchResult(
                status=status,
                failure_reason=f"{what} is inside no-fly zone {inside}; move the {what} or shrink the zone",
                zones_involved=(name,),
            )
    proof = infeasible.prove_infeasible(problem, config.region_margin_m)
    if proof is not None:
        return SearchResult(status=PlanStatus.INFEASIBLE, failure_reason=proof.message, zones_involved=proof.zones)
    return None


class SearchProgress:
    """A view of a running search, shared with the compiled kernel (which releases the GIL).

    Another thread may read :attr:`expanded`, :attr:`generated`, :attr:`open_size` and
    :attr:`best_f_m` while the search runs, and call :meth:`cancel` to stop it.
    """

    def __init__(self) -> None:
        self.array = np.zeros(_k.PR_SIZE)

    @property
    def expanded(self) -> int:
        """Nodes expanded so far."""
        return int(self.array[_k.PR_EXPANDED])

    @property
    def generated(self) -> int:
        """Nodes generated so far."""
        return int(self.array[_k.PR_GENERATED])

    @property
    def open_size(self) -> int:
        """Current size of OPEN."""
        return int(self.array[_k.PR_OPEN])

    @property
    def best_f_m(self) -> float:
        """f of the node expanded last."""
        return float(self.array[_k.PR_BEST_F])

    def cancel(self) -> None:
        """Ask the search to stop at its next progress update."""
        self.array[_k.PR_CANCEL] = 1.0


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the search kernels outside any timing.

    numba caches the compiled kernels next to the package; loading them takes ~0.1 s once per
    process, compiling them ~5-10 s once per installation.
    """
    global _warm
    if _warm:
        return
    zx, zy, zr = np.array([150.0]), np.array([200.0]), np.array([10.0])
    grid = ZoneGrid.build(zx, zy, zr, (-500.0, 800.0, -500.0, 500.0))
    _k.weighted_astar(
        np.array([0.0, 0.0, 0.0]), np.array([300.0, 0.0, 0.0]), 100.0, 20.0, np.array([-0.01, 0.0, 0.01]),
        10.0, 8, np.array([-500.0, 800.0, -500.0, 500.0]), zx, zy, zr, *grid.kernel_index(),
        1.25, 200.0, 1000, 1e-6, np.zeros(_k.PR_SIZE),
    )
    from gcsplan.planner import infeasible

    infeasible.warm_up()
    _warm = True


def plan_path(problem: PlanningProblem, config: PlannerConfig, progress: SearchProgress | None = None
              ) -> SearchResult:
    """Run the paper's weighted kinematic A* (Eq. 15-26) on ``problem``.

    Children are generated with the curvatures ``config.curvature_fractions / R_min`` in that order,
    checked exactly against the inflated zones and the region, pruned on the (cell, heading) key
    of Eq. 15 with the strict rule of Eq. 16, and pushed with f = g + w·h (Eq. 24). A popped node
    whose g exceeds its key's best is discarded; an expanded node within ``connect_distance_m`` of
    the goal tries the shortest Dubins path to the goal pose and the search ends when it is free.
    """
    warm_up()
    t0 = time.perf_counter()
    early = initial_failure(problem, config)
    if early is not None:
        return early
    obstacles = problem.obstacles(config.region_margin_m)
    region = obstacles.region.as_array()
    grid = ZoneGrid.build(obstacles._zx, obstacles._zy, obstacles.inflated_radii_m,
                          (float(region[0]), float(region[1]), float(region[2]), float(region[3])),
                          polygons=problem.packed_polygons())
    r = problem.min_turn_radius_m
    curv = np.array(config.curvature_fractions, dtype=np.float64) / r
    out = _k.weighted_astar(
        np.array(problem.start, dtype=np.float64),
        np.array(problem.goal, dtype=np.float64),
        r,
        config.primitive_length_m,
        curv,
        config.cell_m,
        config.n_headings,
        obstacles.region.as_array(),
        obstacles._zx,
        obstacles._zy,
        obstacles.inflated_radii_m,
        *grid.kernel_index(),
        config.heuristic_weight,
        config.connect_distance_m,
        config.node_limit,
        config.g_tolerance_m,
        (progress or SearchProgress()).array,
    )
    (status_code, final, word, params, nx, ny, nyaw, _ng, npar, nprim, trace, generated, open_end) = out
    elapsed = time.perf_counter() - t0
    tr = SearchTrace(
        x_m=trace[:, 1], y_m=trace[:, 2], yaw_rad=trace[:, 3], g_m=trace[:, 4],
        h_m=trace[:, 5], f_m=trace[:, 6], open_size=trace[:, 7],
    )
    common = {
        "expanded_nodes": int(trace.shape[0]),
        "generated_nodes": int(generated),
        "open_size_at_end": int(open_end),
        "planning_time_s": elapsed,
        "trace": tr,
    }
    if status_code == _k.ST_OPEN_EXHAUSTED:
        return SearchResult(
            status=PlanStatus.OPEN_EXHAUSTED,
            failure_reason=(
                f"the search exhausted OPEN after {trace.shape[0]} expansions: no chain of primitives "
                f"reaches a collision-free Dubins connection inside the search region"
            ),
            **common,  # type: ignore[arg-type]
        )
    if status_code == _k.ST_CANCELLED:
        return SearchResult(
            status=PlanStatus.CANCELLED,
            failure_reason=f"the search was stopped after {trace.shape[0]} expansions",
            **common,  # type: ignore[arg-type]
        )
    if status_code == _k.ST_NODE_LIMIT:
        return SearchResult(
            status=PlanStatus.NODE_LIMIT,
            failure_reason=(
                f"node limit reached: {generated} nodes generated (planner.node_limit = "
                f"{config.node_limit}) without a collision-free Dubins connection"
            ),
            **common,  # type: ignore[arg-type]
        )
    # backtrack the parent chain
    chain = []
    n = int(final)
    while npar[n] >= 0:
        chain.append(n)
        n = int(npar[n])
    chain.reverse()
    segments: list[Segment] = []
    for node in chain:
        p = int(npar[node])
        segments.append(
            Segment(
                start=Pose2(float(nx[p]), float(ny[p]), float(nyaw[p])),
                curvature_1pm=float(curv[nprim[node]]),
                length_m=config.primitive_length_m,
                source="search",
            )
        )
    last = Pose2(float(nx[final]), float(ny[final]), float(nyaw[final]))
    dpath = DubinsPath(last, WORDS[int(word)], (params[0] * r, params[1] * r, params[2] * r), r)
    segments.extend(dpath.segments("dubins"))
    return SearchResult(
        status=PlanStatus.SOLVED,
        segments=tuple(segments),
        dubins_word=dpath.word,
        **common,  # type: ignore[arg-type]
    )
