"""The planner's state space: planar poses, constant-curvature segments and their propagation.

All lengths in metres, yaw in radians (0 = east, counter-clockwise), curvature in 1/m
(positive = left turn). Nothing here knows about latitude, longitude or files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gcsplan.units import FloatArray, wrap_to_pi

#: Below this |curvature| (1/m) a segment is propagated as a straight line (Eq. 18's epsilon_kappa).
STRAIGHT_EPS_1PM = 1e-12


class Pose2(NamedTuple):
    """A planar pose: east ``x_m``, north ``y_m`` and ENU ``yaw_rad``."""

    x_m: float
    y_m: float
    yaw_rad: float


def propagate(pose: Pose2, curvature_1pm: float, length_m: float) -> Pose2:
    """End pose after flying ``length_m`` at constant ``curvature_1pm`` from ``pose`` (Eq. 18).

    The yaw is wrapped to [-pi, pi).

    >>> p = propagate(Pose2(0.0, 0.0, 0.0), 0.0, 10.0)
    >>> (round(p.x_m, 9), round(p.y_m, 9), p.yaw_rad)
    (10.0, 0.0, 0.0)
    """
    x, y, yaw = pose
    if abs(curvature_1pm) < STRAIGHT_EPS_1PM:
        return Pose2(x + length_m * math.cos(yaw), y + length_m * math.sin(yaw), wrap_to_pi(yaw))
    k = curvature_1pm
    yaw_end = yaw + k * length_m
    return Pose2(
        x + (math.sin(yaw_end) - math.sin(yaw)) / k,
        y + (math.cos(yaw) - math.cos(yaw_end)) / k,
        wrap_to_pi(yaw_end),
    )


def propagate_array(pose: Pose2, curvature_1pm: float, s_m: FloatArray) -> FloatArray:
    """Poses at arc lengths ``s_m`` (shape (N,)) along a constant-curvature segment; returns (N, 3).

    Yaw is continuous (not wrapped) along the segment.
    """
    x, y, yaw = pose
    s = np.asarray(s_m, dtype=np.float64)
    out = np.empty((s.shape[0], 3))
    if abs(curvature_1pm) < STRAIGHT_EPS_1PM:
        out[:, 0] = x + s * math.cos(yaw)
        out[:, 1] = y + s * math.sin(yaw)
        out[:, 2] = yaw
        return out
    k = curvature_1pm
    yaw_s = yaw + k * s
    out[:, 0] = x + (np.sin(yaw_s) - math.sin(yaw)) / k
    out[:, 1] = y + (math.cos(yaw) - np.cos(yaw_s)) / k
    out[:, 2] = yaw_s
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Segment:
    """A constant-curvature piece of a trajectory.

    ``start`` is the segment's start pose, ``curvature_1pm`` is signed (positive = left),
    ``length_m`` > 0, and ``source`` says which part of the planner made it
    (``"search"``, ``"dubins"``, ``"shortcut"``).
    """

    start: Pose2
    curvature_1pm: float
    length_m: float
    source: str = "search"

    @property
    def end(self) -> Pose2:
        """The pose at the end of the segment (yaw wrapped to [-pi, pi))."""
        return propagate(self.start, self.curvature_1pm, self.length_m)

    @property
    def is_straight(self) -> bool:
        """True when the segment is a straight line."""
        return abs(self.curvature_1pm) < STRAIGHT_EPS_1PM

    def pose_at(self, s_m: float) -> Pose2:
        """Pose at arc length ``s_m`` from the segment's start (0 <= s_m <= length_m)."""
        return propagate(self.start, self.curvature_1pm, s_m)

    def turn_center(self) -> tuple[float, float]:
        """Centre of the turning circle (only for arcs)."""
        if self.is_straight:
            raise ValueError("a straight segment has no turn centre")
        r = 1.0 / self.curvature_1pm  # signed: positive = centre to the left
        x, y, yaw = self.start
        return (x - r * math.sin(yaw), y + r * math.cos(yaw))


@dataclass(frozen=True, slots=True, kw_only=True)
class LatticeSpec:
    """The duplicate-detection grid of Eq. 15: cells of ``cell_m`` from the region corner, ``n_headings`` bins."""

    x_min_m: float
    y_min_m: float
    cell_m: float
    n_headings: int

    def key(self, pose: Pose2) -> tuple[int, int, int]:
        """The discrete key K(q) = (i_x, i_y, i_psi) of Eq. 15."""
        ix = max(0, math.floor((pose.x_m - self.x_min_m) / self.cell_m))
        iy = max(0, math.floor((pose.y_m - self.y_min_m) / self.cell_m))
        m = pose.yaw_rad - 2.0 * math.pi * math.floor(pose.yaw_rad / (2.0 * math.pi))
        ipsi = min(self.n_headings - 1, math.floor(m / (2.0 * math.pi) * self.n_headings))
        return (ix, iy, ipsi)
