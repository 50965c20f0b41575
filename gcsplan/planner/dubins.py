"""Dubins paths: the six words, the shortest path and its exact segments.

Poses are ``(x_m, y_m, yaw_rad)`` tuples (or :class:`~gcsplan.planner.state_space.Pose2`); yaw is
ENU (0 = east, counter-clockwise). The word kernels live in :mod:`gcsplan.planner._kernels` in
radius-normalised units; this module scales them by the radius and returns value objects.

>>> p = shortest_path((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), radius_m=10.0)
>>> p.word, round(p.length_m, 6)
('LSL', 100.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.state_space import Pose2, Segment, propagate

WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TURN = {"L": 1.0, "S": 0.0, "R": -1.0}

PoseLike = Pose2 | Sequence[float]


def _pose(p: PoseLike) -> Pose2:
    return p if isinstance(p, Pose2) else Pose2(float(p[0]), float(p[1]), float(p[2]))


@dataclass(frozen=True, slots=True)
class DubinsPath:
    """A Dubins path from ``start``: ``word`` (e.g. ``"LSR"``), the three part lengths in metres."""

    start: Pose2
    word: str
    lengths_m: tuple[float, float, float]
    radius_m: float

    @property
    def length_m(self) -> float:
        """Total length in metres."""
        return float(sum(self.lengths_m))

    def segments(self, source: str = "dubins") -> tuple[Segment, ...]:
        """The exact constant-curvature pieces (zero-length parts are left out)."""
        segs: list[Segment] = []
        pose = self.start
        for letter, length in zip(self.word, self.lengths_m, strict=True):
            if length <= 0.0:
                continue
            k = _TURN[letter] / self.radius_m
            seg = Segment(start=pose, curvature_1pm=k, length_m=length, source=source)
            segs.append(seg)
            pose = seg.end
        return tuple(segs)

    @property
    def end(self) -> Pose2:
        """The pose reached at the end of the path."""
        pose = self.start
        for letter, length in zip(self.word, self.lengths_m, strict=True):
            pose = propagate(pose, _TURN[letter] / self.radius_m, length)
        return pose


def all_paths(start: PoseLike, goal: PoseLike, radius_m: float) -> tuple[DubinsPath, ...]:
    """Every Dubins word that exists between the two poses (up to six), in ``WORDS`` order."""
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be > 0, got {radius_m}")
    s = _pose(start)
    g = _pose(goal)
    d, a, b = _k.dubins_normalise(s.x_m, s.y_m, s.yaw_rad, g.x_m, g.y_m, g.yaw_rad, radius_m)
    work = np.empty((6, 3))
    _k.dubins_words(d, a, b, work)
    out = []
    for i, word in enumerate(WORDS):
        if math.isnan(work[i, 0]):
            continue
        lengths = (work[i, 0] * radius_m, work[i, 1] * radius_m, work[i, 2] * radius_m)
        out.append(DubinsPath(s, word, lengths, radius_m))
    return tuple(out)


def shortest_path(start: PoseLike, goal: PoseLike, radius_m: float) -> DubinsPath:
    """The shortest of the six Dubins words from ``start`` to ``goal`` with turn radius ``radius_m``.

    Parameters
    ----------
    start, goal : (x_m, y_m, yaw_rad)
        Poses in a plane, metres and ENU radians.
    radius_m : float
        Minimum turn radius in metres, > 0.
    """
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be > 0, got {radius_m}")
    s = _pose(start)
    g = _pose(goal)
    work = np.empty((6, 3))
    i, _ = _k.dubins_shortest(s.x_m, s.y_m, s.yaw_rad, g.x_m, g.y_m, g.yaw_rad, radius_m, work)
    lengths = (work[i, 0] * radius_m, work[i, 1] * radius_m, work[i, 2] * radius_m)
    return DubinsPath(s, WORDS[i], lengths, radius_m)


def shortest_length_m(start: PoseLike, goal: PoseLike, radius_m: float) -> float:
    """Length in metres of :func:`shortest_path` (the search heuristic, Eq. 23)."""
    s = _pose(start)
    g = _pose(goal)
    work = np.empty((6, 3))
    _, length = _k.dubins_shortest(s.x_m, s.y_m, s.yaw_rad, g.x_m, g.y_m, g.yaw_rad, radius_m, work)
    return float(length)
