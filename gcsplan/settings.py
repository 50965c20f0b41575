"""Settings shared by several stages: the planner's configuration and the names of modes and profiles.

A leaf module (stdlib only): the mission loader fills these in, the planner and the MAVLink stage
read them, and none of them needs to import the other.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class PlannerMode(enum.StrEnum):
    """How the planner searches: the paper's weighted A*, or the anytime optimising search."""

    PAPER = "paper"
    OPTIMIZE = "optimize"


class Autopilot(enum.StrEnum):
    """The autopilot profile a mission is exported for (its switching rules, storage and limits)."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"
    GENERIC = "generic"


#: the paper's curvature levels, as fractions of 1/R_min, in the order children are pushed (Eq. 17)
PAPER_CURVATURE_FRACTIONS: tuple[float, ...] = (-1.0, -2.0 / 3.0, -1.0 / 3.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0)

#: paper §4.1 proportions of length-like settings to the minimum turn radius (90 km there)
PRIMITIVE_LENGTH_PER_RADIUS = 12.0 / 90.0
CELL_PER_RADIUS = 5.0 / 90.0
OUTPUT_STEP_PER_RADIUS = 2.0 / 90.0
CONNECT_DISTANCE_PER_RADIUS = 180.0 / 90.0
REGION_MARGIN_PER_RADIUS = 120.0 / 90.0
COLLISION_STEP_PER_RADIUS = 0.8 / 90.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerConfig:
    """Search settings (paper §4.1). Use :meth:`for_radius` for defaults scaled to an aircraft."""

    primitive_length_m: float
    cell_m: float
    n_headings: int = 72
    collision_step_m: float
    output_step_m: float
    heuristic_weight: float = 1.25
    connect_distance_m: float
    node_limit: int = 500_000
    region_margin_m: float
    curvature_fractions: tuple[float, ...] = PAPER_CURVATURE_FRACTIONS
    g_tolerance_m: float = 1e-6
    mode: PlannerMode = PlannerMode.PAPER
    time_budget_s: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.mode, PlannerMode) and self.mode in PlannerMode.__members__.values():
            object.__setattr__(self, "mode", PlannerMode(self.mode))

    @classmethod
    def for_radius(cls, min_turn_radius_m: float, **overrides: object) -> PlannerConfig:
        """Paper defaults with every length-like value scaled by ``min_turn_radius_m`` (paper §4.1 proportions)."""
        r = float(min_turn_radius_m)
        base: dict[str, object] = {
            "primitive_length_m": PRIMITIVE_LENGTH_PER_RADIUS * r,
            "cell_m": CELL_PER_RADIUS * r,
            "collision_step_m": COLLISION_STEP_PER_RADIUS * r,
            "output_step_m": OUTPUT_STEP_PER_RADIUS * r,
            "connect_distance_m": CONNECT_DISTANCE_PER_RADIUS * r,
            "region_margin_m": REGION_MARGIN_PER_RADIUS * r,
        }
        base.update(overrides)
        return cls(**base)  # type: ignore[arg-type]

    def problems(self, min_turn_radius_m: float) -> list[tuple[str, object, str]]:
        """Settings that cannot work, as (field, value, reason); empty when the config is usable."""
        out: list[tuple[str, object, str]] = []
        r = min_turn_radius_m
        for name in ("primitive_length_m", "cell_m", "collision_step_m", "output_step_m", "connect_distance_m"):
            v = getattr(self, name)
            if not (isinstance(v, float | int) and math.isfinite(v) and v > 0):
                out.append((name, v, "must be a finite number > 0"))
        if not (math.isfinite(self.region_margin_m) and self.region_margin_m >= 0):
            out.append(("region_margin_m", self.region_margin_m, "must be >= 0"))
        if not (math.isfinite(self.heuristic_weight) and self.heuristic_weight >= 1.0):
            out.append(("heuristic_weight", self.heuristic_weight, "must be >= 1 (1 = plain A*)"))
        if self.n_headings < 4:
            out.append(("n_headings", self.n_headings, "must be >= 4"))
        if self.node_limit < 1:
            out.append(("node_limit", self.node_limit, "must be >= 1"))
        if self.mode not in PlannerMode.__members__.values():
            out.append(("mode", self.mode, f"must be one of {', '.join(repr(m.value) for m in PlannerMode)}"))
        if not (math.isfinite(self.time_budget_s) and self.time_budget_s > 0):
            out.append(("time_budget_s", self.time_budget_s, "must be > 0"))
        fr = self.curvature_fractions
        if not fr or any(not (-1.0 <= f <= 1.0) for f in fr) or len(set(fr)) != len(fr):
            out.append(("curvature_fractions", list(fr), "must be distinct values in [-1, 1]"))
        elif max(abs(f) for f in fr) == 0.0:
            out.append(("curvature_fractions", list(fr), "needs at least one turning level"))
        if out:
            return out
        bin_rad = 2.0 * math.pi / self.n_headings
        max_turn_rad = self.primitive_length_m / r * max(abs(f) for f in fr)
        if max_turn_rad < bin_rad:
            out.append((
                "primitive_length_m", self.primitive_length_m,
                f"its largest heading change ({math.degrees(max_turn_rad):.3g} deg at R_min {r:g} m) is "
                f"smaller than one heading bin ({math.degrees(bin_rad):.3g} deg = 360/n_headings), so every "
                f"turn collapses into the straight child's cell; use primitive_length_m >= "
                f"{bin_rad * r / max(abs(f) for f in fr):.6g} or more n_headings",
            ))
        if self.primitive_length_m < self.cell_m:
            out.append((
                "primitive_length_m", self.primitive_length_m,
                f"shorter than one grid cell (cell_m = {self.cell_m:g}): children land in their parent's "
                f"cell and are pruned as duplicates; use primitive_length_m >= cell_m",
            ))
        if self.connect_distance_m < self.primitive_length_m:
            out.append((
                "connect_distance_m", self.connect_distance_m,
                f"smaller than one primitive ({self.primitive_length_m:g} m): the search can step over the "
                f"connection region without ever entering it",
            ))
        return out
