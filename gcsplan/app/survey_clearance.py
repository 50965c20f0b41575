"""Clearance tests of a survey's turns and line ends, sampled (:mod:`gcsplan.app.survey` orders the lines with them).

- :func:`clear_turn_length_m`: the shortest Dubins path between two poses that keeps the margin;
- :func:`escapes`: whether the aircraft at a pose can turn round clear of the zones (a lead-out end facing a
  zone with less than R to turn in cannot), polygons included;
- :func:`segment_clearance_m`: a straight's distance to the nearest zone.

They decide which turns the order may use; the route's search and the verifier then keep the margin exactly.
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.planner.dubins import shortest_length_m
from gcsplan.planner.problem import PlanningProblem
from gcsplan.planner.state_space import Pose2

__all__ = ["BLOCKED_TURN_PENALTY_R", "ESCAPE_STRAIGHTS", "clear_turn_length_m", "escapes", "samples_clear",
           "segment_clearance_m", "shortest_clear"]


#: a turn between lines whose every Dubins path comes within the margin of a zone costs this many R more (the
#: search must go round the zone, and may not find a way inside its region): orders avoid such turns
BLOCKED_TURN_PENALTY_R = 8.0


#: the sampling step of a turn's clearance check, per metre of margin
TURN_STEP_PER_MARGIN = 0.25


def clear_turn_length_m(problem: PlanningProblem | None, a: Pose2, b: Pose2, r: float) -> tuple[float, bool]:
    """(length, clear): the shortest Dubins path from ``a`` to ``b`` that keeps the margin from every zone
    (sampled), or the shortest one plus :data:`BLOCKED_TURN_PENALTY_R` R and False when none does (no
    ``problem``: the shortest)."""
    if problem is None or (not problem.zones and not problem.polygons):
        return shortest_length_m(a, b, r), True
    from gcsplan.planner.dubins import all_paths
    from gcsplan.trajectory import Trajectory

    paths = sorted(all_paths(a, b, r), key=lambda p: p.length_m)
    step = max(1.0, TURN_STEP_PER_MARGIN * problem.margin_m)
    for path in paths:
        segs = path.segments()
        if not segs or samples_clear(problem, Trajectory(segs).sample(step)[:, 1:3]):
            return path.length_m, True
    return paths[0].length_m + BLOCKED_TURN_PENALTY_R * r, False


def samples_clear(problem: PlanningProblem, xy: np.ndarray) -> bool:
    """Every point of ``xy`` (n, 2) farther than the margin from every zone."""
    for z in problem.zones:
        if not bool((np.hypot(xy[:, 0] - z.x_m, xy[:, 1] - z.y_m) - z.radius_m > problem.margin_m).all()):
            return False
    return all(bool((_poly.point_signed_distance(_poly.counter_clockwise(p.array), xy[:, 0], xy[:, 1])
                     > problem.margin_m).all()) for p in problem.polygons)


#: the straights (per pi R) that :func:`escapes` tries before turning for the rest of pi R
ESCAPE_STRAIGHTS = (0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0)


def escapes(problem: PlanningProblem, pose: Pose2, r: float) -> bool:
    """False when the aircraft at ``pose`` is trapped: every path of length pi R that is a straight (of one of
    :data:`ESCAPE_STRAIGHTS` pi R) then a turn at R (either way) comes within the margin of a zone, sampled.

    A lead-out whose end is trapped (it ends facing a zone with less than R to turn in) leaves no leg out of
    it that the search could find, and a lead-in whose start is trapped backwards no leg into it. The
    route's own trap test (:func:`gcsplan.planner.infeasible.trap_length`, over the same paths) sees circular
    zones only.
    """
    if not problem.zones and not problem.polygons:
        return True
    step = max(1.0, TURN_STEP_PER_MARGIN * problem.margin_m)
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    total = math.pi * r
    for share in ESCAPE_STRAIGHTS:
        length = share * total
        u = np.arange(0.0, length + step, step)
        if not samples_clear(problem, np.column_stack([pose.x_m + u * c, pose.y_m + u * s])):
            return False  # a longer straight only goes deeper
        x0, y0 = pose.x_m + length * c, pose.y_m + length * s
        phi = np.arange(0.0, (total - length) / r + step / r, step / r)
        for side in (1.0, -1.0):  # left, right: the centre is R to that side, the heading turns by side * phi
            cx, cy = x0 - side * r * s, y0 + side * r * c
            turn = np.column_stack([cx + side * r * np.sin(pose.yaw_rad + side * phi),
                                    cy - side * r * np.cos(pose.yaw_rad + side * phi)])
            if samples_clear(problem, turn):
                return True
    return False


def segment_clearance_m(problem: PlanningProblem, a: tuple[float, float], b: tuple[float, float]
                         ) -> tuple[float, str]:
    """Smallest distance from the segment a-b to a zone boundary (negative inside) and that zone's name."""
    best, name = math.inf, ""
    dx, dy = b[0] - a[0], b[1] - a[1]
    ll = dx * dx + dy * dy
    for z in problem.zones:
        t = 0.0 if ll == 0 else min(1.0, max(0.0, ((z.x_m - a[0]) * dx + (z.y_m - a[1]) * dy) / ll))
        d = math.hypot(a[0] + t * dx - z.x_m, a[1] + t * dy - z.y_m) - z.radius_m
        if d < best:
            best, name = d, z.name
    if problem.polygons:
        n = max(2, math.ceil(math.sqrt(ll) / max(problem.margin_m / 4.0, 1.0)) + 1)
        u = np.linspace(0.0, 1.0, n)
        for p in problem.polygons:
            d = float(_poly.point_signed_distance(_poly.counter_clockwise(p.array), a[0] + u * dx, a[1] + u * dy).min())
            if d < best:
                best, name = d, p.name
    return best, name


def shortest_clear(problem: PlanningProblem, a: Pose2, b: Pose2, r: float) -> bool:
    from gcsplan.planner.dubins import shortest_path
    from gcsplan.trajectory import Trajectory

    segs = shortest_path(a, b, r).segments()
    step = max(1.0, TURN_STEP_PER_MARGIN * problem.margin_m)
    return not segs or samples_clear(problem, Trajectory(segs).sample(step)[:, 1:3])
