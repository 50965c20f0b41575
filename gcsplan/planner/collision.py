"""Exact clearance to circular no-fly zones (validity checker and motion validator).

The checks are closed-form: distance from a zone centre to a line segment or a circular arc, so
no part of a segment can enter the inflated zone between sample points (the paper's 0.8 km
sampled check can miss an entry between samples; docs/method.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.state_space import Segment
from gcsplan.units import BoolArray, FloatArray


class CollisionChecker(Protocol):
    """What the search needs from an obstacle model."""

    def is_free(self, xy_m: FloatArray) -> BoolArray:
        """Per point (N, 2) -> (N,): strictly outside every inflated zone."""
        ...

    def segment_is_free(self, segment: Segment) -> bool:
        """The whole segment stays strictly outside every inflated zone and inside the region."""
        ...


@dataclass(frozen=True, slots=True)
class Region:
    """The rectangular search region B of Eq. 11-12, metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def as_array(self) -> FloatArray:
        """[x_min, x_max, y_min, y_max]."""
        return np.array([self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m])


class CircleObstacles:
    """Circles with centres ``centers_m`` (N, 2) and true radii ``radii_m`` inflated by ``margin_m``."""

    def __init__(self, centers_m: FloatArray, radii_m: FloatArray, margin_m: float, region: Region) -> None:
        self.centers_m = np.asarray(centers_m, dtype=np.float64).reshape(-1, 2)
        self.radii_m = np.asarray(radii_m, dtype=np.float64).reshape(-1)
        self.margin_m = float(margin_m)
        self.region = region
        self._zx = np.ascontiguousarray(self.centers_m[:, 0])
        self._zy = np.ascontiguousarray(self.centers_m[:, 1])
        self._zr = self.radii_m + self.margin_m
        self._region = region.as_array()

    @property
    def inflated_radii_m(self) -> FloatArray:
        """True radius plus the safety margin, per zone."""
        return self._zr

    def is_free(self, xy_m: FloatArray) -> BoolArray:
        """(N, 2) points -> (N,) True where strictly outside every inflated zone."""
        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        d2 = ((xy[:, None, :] - self.centers_m[None, :, :]) ** 2).sum(-1)
        free: BoolArray = (d2 > self._zr[None, :] ** 2).all(-1)
        return free

    def segment_is_free(self, segment: Segment) -> bool:
        """Exact continuous check of one segment against all zones and the region."""
        x, y, yaw = segment.start
        return bool(
            _k.segment_is_free(
                x, y, yaw, segment.curvature_1pm, segment.length_m,
                self._zx, self._zy, self._zr, self._region,
            )
        )

    def segment_distances_m(self, segment: Segment) -> FloatArray:
        """Exact minimum distance from each zone centre to the segment, (N,)."""
        x, y, yaw = segment.start
        return np.array(
            [
                _k.segment_point_distance(x, y, yaw, segment.curvature_1pm, segment.length_m, cx, cy)
                for cx, cy in self.centers_m
            ]
        )
