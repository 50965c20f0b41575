"""Seeded random planning problems at the paper's scale, for the benchmark and the tests.

A scene is built in the local plane (metres): the start at the origin, the goal 450-600 km away on a
random bearing, ``n_zones`` circular zones with true radii of 10-40 km and centres uniform in a
corridor 400 km wide around the start-goal line (from 50 km behind the start to 50 km beyond the
goal), a 5 km safety margin and the paper's 90 km turn radius. Start and goal headings are the
bearing of the goal plus a normal error of 25 degrees, so some starts face a nearby zone. Zones
whose inflated disc would contain the start or the goal are drawn again. Everything follows from
``seed``; the same seed gives the same scene on every machine (numpy's PCG64).
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner.problem import PlanningProblem
from gcsplan.planner.state_space import Pose2
from gcsplan.units import wrap_to_pi
from gcsplan.zones import CircleZone

PAPER_RADIUS_M = 90_000.0
PAPER_MARGIN_M = 5_000.0


def random_problem(
    seed: int, n_zones: int, *, min_turn_radius_m: float = PAPER_RADIUS_M, margin_m: float = PAPER_MARGIN_M,
    zone_radius_m: tuple[float, float] = (10_000.0, 40_000.0), corridor_width_m: float = 400_000.0,
    distance_m: tuple[float, float] = (450_000.0, 600_000.0), heading_sigma_deg: float = 25.0,
    keep_out_m: float = 20_000.0,
) -> PlanningProblem:
    """A random scene (see the module docstring); zones are named ``Z01``, ``Z02``, ...

    >>> p = random_problem(1, 20)
    >>> len(p.zones), p.zones[0].name, p.start.x_m
    (20, 'Z01', 0.0)
    """
    rng = np.random.default_rng(seed)
    dist = float(rng.uniform(*distance_m))
    bearing = float(rng.uniform(-math.pi, math.pi))
    ux, uy = math.cos(bearing), math.sin(bearing)
    gx, gy = dist * ux, dist * uy
    sig = math.radians(heading_sigma_deg)
    start = Pose2(0.0, 0.0, wrap_to_pi(bearing + float(rng.normal(0.0, sig))))
    goal = Pose2(gx, gy, wrap_to_pi(bearing + float(rng.normal(0.0, sig))))
    zones: list[CircleZone] = []
    while len(zones) < n_zones:
        a = float(rng.uniform(-50_000.0, dist + 50_000.0))
        c = float(rng.uniform(-0.5 * corridor_width_m, 0.5 * corridor_width_m))
        r = float(rng.uniform(*zone_radius_m))
        x = a * ux - c * uy
        y = a * uy + c * ux
        reff = r + margin_m + keep_out_m
        if math.hypot(x, y) <= reff * 1.001 or math.hypot(x - gx, y - gy) <= reff * 1.001:
            continue
        zones.append(CircleZone(name=f"Z{len(zones) + 1:02d}", x_m=x, y_m=y, radius_m=r))
    return PlanningProblem(start=start, goal=goal, zones=tuple(zones), margin_m=margin_m,
                           min_turn_radius_m=min_turn_radius_m)


def scenario_set(count: int = 32, seed: int = 2024, zones: tuple[int, int] = (10, 60)) -> list[PlanningProblem]:
    """``count`` scenes with zone counts spread evenly over ``zones`` (inclusive), seeds seed, seed+1, ..."""
    lo, hi = zones
    out = []
    for i in range(count):
        n = lo + round(i * (hi - lo) / max(1, count - 1))
        out.append(random_problem(seed + i, n))
    return out
