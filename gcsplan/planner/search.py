"""Weighted kinematic A* with a Dubins heuristic and a Dubins terminal connection (paper §3).

The search works in a plane (metres, ENU yaw). :func:`plan_path` takes a :class:`PlanningProblem`
and a :class:`PlannerConfig` and returns a :class:`SearchResult` whose ``status`` is a
:class:`PlanStatus`; expected failures are statuses, never exceptions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner import infeasible
from gcsplan.planner._numba_blas import defer_blas_probe
from gcsplan.planner.collision import CircleObstacles
from gcsplan.planner.dubins import WORDS, DubinsPath
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchProgress, SearchResult, SearchTrace
from gcsplan.planner.spatial import ZoneGrid
from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.settings import PlannerConfig
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone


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


def lattice(problem: PlanningProblem, config: PlannerConfig, curvature_fractions: Sequence[float]) -> _k.Lattice:
    """The kernels' :class:`~gcsplan.planner._kernels.scene.Lattice` of ``problem`` with the primitives
    of curvature ``curvature_fractions / R_min`` in that order (every field of its exact type)."""
    r = float(problem.min_turn_radius_m)
    return _k.Lattice(
        np.array(problem.start, dtype=np.float64), np.array(problem.goal, dtype=np.float64), r,
        float(config.primitive_length_m), np.array(curvature_fractions, dtype=np.float64) / r, float(config.cell_m),
        int(config.n_headings), float(config.connect_distance_m), int(config.node_limit), float(config.g_tolerance_m),
    )


def chain_segments(nx: FloatArray, ny: FloatArray, nyaw: FloatArray, npar: np.ndarray, nprim: np.ndarray,
                   final: int, word: int, params: FloatArray, curv: FloatArray, prim_len: float, radius: float
                   ) -> list[Segment]:
    """The exact segments of a search's path: the primitives (curvatures ``curv``) from the start to
    node ``final`` along the parent chain, then its terminal Dubins word (``params`` normalised by
    ``radius``)."""
    chain = []
    n = int(final)
    while npar[n] >= 0:
        chain.append(n)
        n = int(npar[n])
    chain.reverse()
    segs = [
        Segment(
            start=Pose2(float(nx[int(npar[c])]), float(ny[int(npar[c])]), float(nyaw[int(npar[c])])),
            curvature_1pm=float(curv[nprim[c]]), length_m=prim_len, source="search",
        )
        for c in chain
    ]
    last = Pose2(float(nx[final]), float(ny[final]), float(nyaw[final]))
    dpath = DubinsPath(last, WORDS[int(word)], (params[0] * radius, params[1] * radius, params[2] * radius),
                       radius)
    segs.extend(dpath.segments("dubins"))
    return segs


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the search kernels outside any timing.

    numba caches the compiled kernels next to the package; loading them takes ~0.1 s once per
    process, compiling them ~5-10 s once per installation.
    """
    global _warm
    if _warm:
        return
    defer_blas_probe()  # before numba's first load: no 0.4 s SciPy import
    zx, zy, zr = np.array([150.0]), np.array([200.0]), np.array([10.0])
    grid = ZoneGrid.build(zx, zy, zr, (-500.0, 800.0, -500.0, 500.0))
    lat = _k.Lattice(np.array([0.0, 0.0, 0.0]), np.array([300.0, 0.0, 0.0]), 100.0, 20.0,
                     np.array([-0.01, 0.0, 0.01]), 10.0, 8, 200.0, 1000, 1e-6)
    _k.weighted_astar(lat, grid.kernel_scene(np.array([-500.0, 800.0, -500.0, 500.0])), 1.25, np.zeros(_k.PR_SIZE))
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
    lat = lattice(problem, config, config.curvature_fractions)
    out = _k.weighted_astar(lat, grid.kernel_scene(region), config.heuristic_weight,
                            (progress or SearchProgress()).array)
    (status_code, final, word, params, nx, ny, nyaw, _ng, npar, nprim, trace, generated, open_end) = out
    tr = SearchTrace(
        x_m=trace[:, 1], y_m=trace[:, 2], yaw_rad=trace[:, 3], g_m=trace[:, 4],
        h_m=trace[:, 5], f_m=trace[:, 6], open_size=trace[:, 7],
    )
    common = {
        "expanded_nodes": int(trace.shape[0]),
        "generated_nodes": int(generated),
        "open_size_at_end": int(open_end),
        "planning_time_s": time.perf_counter() - t0,
        "trace": tr,
    }
    if status_code != _k.ST_SOLVED:
        status, reason = _failure(int(status_code), trace.shape[0], int(generated), config)
        return SearchResult(status=status, failure_reason=reason, **common)  # type: ignore[arg-type]
    segments = chain_segments(nx, ny, nyaw, npar, nprim, int(final), int(word), params, lat.curvatures,
                              config.primitive_length_m, problem.min_turn_radius_m)
    return SearchResult(
        status=PlanStatus.SOLVED,
        segments=tuple(segments),
        dubins_word=WORDS[int(word)],
        **common,  # type: ignore[arg-type]
    )


def _failure(status_code: int, expanded: int, generated: int, config: PlannerConfig) -> tuple[PlanStatus, str]:
    """The status and message of a paper search that ended without a path."""
    if status_code == _k.ST_OPEN_EXHAUSTED:
        return PlanStatus.OPEN_EXHAUSTED, (
            f"the search exhausted OPEN after {expanded} expansions: no chain of primitives "
            f"reaches a collision-free Dubins connection inside the search region"
        )
    if status_code == _k.ST_CANCELLED:
        return PlanStatus.CANCELLED, f"the search was stopped after {expanded} expansions"
    return PlanStatus.NODE_LIMIT, (
        f"node limit reached: {generated} nodes generated (planner.node_limit = "
        f"{config.node_limit}) without a collision-free Dubins connection"
    )
