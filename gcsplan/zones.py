"""The no-fly zone types in the local plane, shared by every stage (one definition each).

A zone is kept at its true size; the safety margin is always a separate number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcsplan.units import FloatArray


@dataclass(frozen=True, slots=True, kw_only=True)
class CircleZone:
    """A circular no-fly zone in the local plane: name, centre (east_m, north_m) and true radius."""

    name: str
    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PolygonZone:
    """A polygonal no-fly zone: name and vertices (east_m, north_m), counter-clockwise, not closed.

    Edges are straight lines in the local plane; the safety margin is added by whoever checks it.
    """

    name: str
    vertices_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.vertices_m) < 3:
            raise ValueError(f"polygon {self.name!r} needs >= 3 vertices, got {len(self.vertices_m)}")

    @property
    def array(self) -> FloatArray:
        """The vertices as an (n, 2) array."""
        return np.array(self.vertices_m, dtype=np.float64).reshape(-1, 2)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the vertices."""
        v = self.array
        return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())
