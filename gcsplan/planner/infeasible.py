"""Proofs that a problem has no solution, found before any search (issue 6, "fast, explained failure").

Each test is *sound*: it reports a problem infeasible only when no curvature-bounded path can solve
it; otherwise it says nothing and the search runs as usual.

- **Start or goal trapped** (:func:`trap_length`): for an arc length u <= pi R, the point at u of
  every path with curvature <= 1/R from a pose lies in a thin annular sector ahead of it
  (2R sin(u/2R) <= distance <= u by Schur's comparison theorem, plus bounds on the along-track and
  cross-track progress from the heading error <= s/R). If the inflated zones cover that sector, every
  path longer than u enters a zone; if also u <= the Dubins distance from start to goal (which every
  path is at least as long as), no path exists. For the goal the same holds for the reversed path,
  which starts at the goal with the heading turned by pi.
- **Separated** (:func:`separating_zones`): the start and the goal are in different connected parts
  of the plane minus the inflated zones, so even a path without turn limit cannot join them. Only
  components of overlapping zones whose overlap graph has a cycle can enclose a point (the union of
  a tree of discs is simply connected); for those the exact tangent graph of that component alone
  decides, and the component that separates is named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.lower_bound import shortest_path_around_circles
from gcsplan.planner.problem import PlanningProblem
from gcsplan.planner.state_space import Pose2
from gcsplan.units import FloatArray, wrap_to_pi

#: arc-length step of the trap scan, as a fraction of R_min
TRAP_STEP_PER_RADIUS = 1.0 / 32.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Infeasibility:
    """Why a problem cannot be solved: ``kind`` is ``"start_trapped"``, ``"goal_trapped"`` or
    ``"separated"``; ``zones`` names the zones of the proof; ``message`` is for the user."""

    kind: str
    zones: tuple[str, ...]
    message: str


def trap_length(pose: Pose2, radius_m: float, zx: FloatArray, zy: FloatArray, zr: FloatArray,
                max_length_m: float) -> tuple[float, FloatArray]:
    """Smallest arc length <= ``max_length_m`` after which every path from ``pose`` (curvature at
    most 1/``radius_m``) is inside one of the discs (zx, zy, zr), and the discs used; (-1, []) if
    there is none (scanned every R/32 up to pi R)."""
    used = np.zeros(zx.size, dtype=np.bool_)
    u = _k.trap_length(float(pose.x_m), float(pose.y_m), float(pose.yaw_rad), float(radius_m),
                       np.ascontiguousarray(zx, dtype=np.float64), np.ascontiguousarray(zy, dtype=np.float64),
                       np.ascontiguousarray(zr, dtype=np.float64), float(max_length_m),
                       TRAP_STEP_PER_RADIUS * radius_m, used)
    return float(u), np.flatnonzero(used).astype(np.float64)


def _components(zx: FloatArray, zy: FloatArray, zr: FloatArray) -> tuple[np.ndarray, np.ndarray]:
    """Connected components of the overlap graph (discs touching or overlapping) and, per
    component, whether its overlap graph has a cycle."""
    n = zx.size
    parent = np.arange(n)

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = int(parent[a])
        return a

    edges = np.zeros(n, dtype=np.int64)
    if n:
        d = np.hypot(zx[:, None] - zx[None, :], zy[:, None] - zy[None, :])
        touch = d <= (zr[:, None] + zr[None, :])
        iu, ju = np.nonzero(np.triu(touch, 1))
        for a, b in zip(iu.tolist(), ju.tolist(), strict=True):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[ra] = rb
        roots = np.array([find(a) for a in range(n)])
        np.add.at(edges, roots[iu], 1)
    else:
        roots = np.zeros(0, dtype=np.int64)
    sizes = np.bincount(roots, minlength=n) if n else np.zeros(0, dtype=np.int64)
    cyclic = edges >= sizes  # a connected graph with as many edges as nodes has a cycle
    return roots, cyclic


def separating_zones(start_xy: tuple[float, float], goal_xy: tuple[float, float], zx: FloatArray, zy: FloatArray,
                     zr: FloatArray) -> tuple[np.ndarray, str] | None:
    """Indices of a component of overlapping discs that separates start from goal, and which of the
    two it encloses (``"start"``, ``"goal"``); None when no component separates them."""
    roots, cyclic = _components(zx, zy, zr)
    for root in np.unique(roots):
        if not cyclic[root]:
            continue
        members = np.flatnonzero(roots == root)
        if members.size < 3:
            continue
        c = np.c_[zx[members], zy[members]]
        path = shortest_path_around_circles(start_xy, goal_xy, c, zr[members])
        if path.reachable:
            continue
        # which end is enclosed: the one that cannot reach a point outside the component's box
        far = (float(c[:, 0].max() + zr[members].max() * 3.0 + 1.0), float(c[:, 1].max() + zr[members].max() * 3.0))
        out = shortest_path_around_circles(start_xy, far, c, zr[members])
        return members, ("goal" if out.reachable else "start")
    return None


def prove_infeasible(problem: PlanningProblem, region_margin_m: float) -> Infeasibility | None:
    """Run the tests of this module on ``problem`` (start and goal already outside the zones)."""
    return _trap_and_separation(problem, region_margin_m)


def _trap_and_separation(problem: PlanningProblem, region_margin_m: float) -> Infeasibility | None:
    if not problem.zones:
        return None
    names = [z.name for z in problem.zones]
    zx = np.array([z.x_m for z in problem.zones], dtype=np.float64)
    zy = np.array([z.y_m for z in problem.zones], dtype=np.float64)
    zr = np.array([z.radius_m + problem.margin_m for z in problem.zones], dtype=np.float64)
    r = problem.min_turn_radius_m
    s, g = problem.start, problem.goal
    work = np.empty((6, 3))
    _, dmin = _k.dubins_shortest(s.x_m, s.y_m, s.yaw_rad, g.x_m, g.y_m, g.yaw_rad, r, work)

    sep = separating_zones((s.x_m, s.y_m), (g.x_m, g.y_m), zx, zy, zr)
    if sep is not None:
        members, which = sep
        zn = tuple(names[int(i)] for i in members)
        return Infeasibility(
            kind="separated", zones=zn,
            message=(f"the {which} is enclosed by a ring of {len(zn)} overlapping no-fly zones "
                     f"({', '.join(zn)}; radius + safety margin {problem.margin_m:g} m): no path can reach "
                     f"the goal; remove or shrink one of them or move the {which}"),
        )
    for kind, pose, what in (
        ("start_trapped", s, "start"),
        ("goal_trapped", Pose2(g.x_m, g.y_m, wrap_to_pi(g.yaw_rad + math.pi)), "goal"),
    ):
        u, used = trap_length(pose, r, zx, zy, zr, dmin)
        if u > 0:
            zn = tuple(names[int(i)] for i in used)
            verb = "leaving the start" if what == "start" else "before reaching the goal pose"
            return Infeasibility(
                kind=kind, zones=zn,
                message=(f"the {what} is boxed in: with the minimum turn radius {r:g} m every path enters "
                         f"no-fly zone{'s' if len(zn) > 1 else ''} {', '.join(zn)} within {u:.0f} m {verb} "
                         f"(zone radius + safety margin {problem.margin_m:g} m); change the {what} heading, "
                         f"move the {what} away from the zone{'s' if len(zn) > 1 else ''} or reduce the turn "
                         f"radius"),
            )
    return None


def warm_up() -> None:
    """Load (or compile) the kernels of these tests once, outside any timing."""
    zx, zy, zr = np.array([60.0, 0.0, -60.0]), np.array([0.0, 60.0, 0.0]), np.array([40.0, 40.0, 40.0])
    _k.dubins_shortest(0.0, 0.0, 0.0, 500.0, 0.0, 0.0, 100.0, np.empty((6, 3)))
    trap_length(Pose2(0.0, 0.0, 0.0), 100.0, zx, zy, zr, 1000.0)
    separating_zones((0.0, 0.0), (500.0, 0.0), zx, zy, zr)
