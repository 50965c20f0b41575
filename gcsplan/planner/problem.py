"""The planner's problem and result types, shared by both modes and the infeasibility proofs.

:class:`PlanningProblem` (start, goal, zones, margin, turn radius), :class:`PlanStatus`,
:class:`SearchResult` with its :class:`SearchTrace`, and :class:`SearchProgress`, the live view of a
running search.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.collision import CircleObstacles, Region
from gcsplan.planner.polygon_pack import PackedPolygons
from gcsplan.planner.state_space import Pose2, Segment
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
    #: a path exists, but no mission keeps the margin as the vehicle flies it (a gap narrower than it needs)
    INFEASIBLE_AS_FLOWN = "infeasible_as_flown"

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
