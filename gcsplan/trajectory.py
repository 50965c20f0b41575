"""An immutable trajectory: a chain of exact constant-curvature segments you can query."""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gcsplan.errors import PlanningError
from gcsplan.planner.state_space import STRAIGHT_EPS_1PM, Pose2, Segment
from gcsplan.units import FloatArray, wrap_to_pi

_SegmentTables = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]
"""Per segment of a trajectory: start x, y, yaw, curvature, cos and sin of the start yaw, straight."""

#: continuity tolerances between consecutive segments
POSITION_TOL_M = 1e-6
YAW_TOL_RAD = 1e-9


@dataclass(frozen=True, slots=True, init=False)
class Trajectory:
    """A continuous path of :class:`Segment` objects.

    Construction checks that each segment starts where the previous one ends (position within
    ``POSITION_TOL_M`` scaled by the path size, yaw within ``YAW_TOL_RAD``).
    """

    segments: tuple[Segment, ...]
    _cum_m: tuple[float, ...]
    _tables_cache: _SegmentTables | None = field(default=None, compare=False, repr=False)

    def __init__(self, segments: Iterable[Segment]) -> None:
        segs = tuple(segments)
        if not segs:
            raise PlanningError("a trajectory needs at least one segment")
        cum = [0.0]
        for i, seg in enumerate(segs):
            if not seg.length_m > 0.0:
                raise PlanningError(f"segment {i} has length_m {seg.length_m}, expected > 0")
            if i:
                prev = segs[i - 1].end
                scale = max(1.0, abs(prev.x_m), abs(prev.y_m))
                dpos = math.hypot(prev.x_m - seg.start.x_m, prev.y_m - seg.start.y_m)
                dyaw = abs(wrap_to_pi(prev.yaw_rad - seg.start.yaw_rad))
                if dpos > POSITION_TOL_M * scale or dyaw > YAW_TOL_RAD * max(1.0, scale * 1e-6):
                    raise PlanningError(
                        f"segment {i} does not continue segment {i - 1}: gap {dpos:.3g} m, {dyaw:.3g} rad"
                    )
            cum.append(cum[-1] + seg.length_m)
        object.__setattr__(self, "segments", segs)
        object.__setattr__(self, "_cum_m", tuple(cum))
        object.__setattr__(self, "_tables_cache", None)

    @property
    def length_m(self) -> float:
        """Total arc length in metres."""
        return self._cum_m[-1]

    @property
    def start(self) -> Pose2:
        """First pose."""
        return self.segments[0].start

    @property
    def end(self) -> Pose2:
        """Last pose."""
        return self.segments[-1].end

    @property
    def segment_starts_m(self) -> tuple[float, ...]:
        """Arc length at the start of each segment (and the total length last)."""
        return self._cum_m

    def _locate(self, s_m: float) -> tuple[int, float]:
        s = min(max(s_m, 0.0), self.length_m)
        i = min(bisect.bisect_right(self._cum_m, s) - 1, len(self.segments) - 1)
        return i, s - self._cum_m[i]

    def pose_at(self, s_m: float) -> Pose2:
        """Pose at arc length ``s_m`` (clamped to [0, length_m])."""
        i, ds = self._locate(s_m)
        return self.segments[i].pose_at(ds)

    def curvature_at(self, s_m: float) -> float:
        """Curvature (1/m) of the segment that contains ``s_m``."""
        return self.segments[self._locate(s_m)[0]].curvature_1pm

    def sample(self, step_m: float) -> FloatArray:
        """Points every ``step_m`` plus the end: array (N, 5) of (s_m, x_m, y_m, yaw_rad, curvature_1pm).

        Yaw is wrapped to [-pi, pi). Every point is computed from its own segment exactly.
        """
        if not step_m > 0.0:
            raise ValueError(f"step_m must be > 0, got {step_m}")
        n = math.floor(self.length_m / step_m + 1e-9)
        s = np.arange(n + 1, dtype=np.float64) * step_m
        if self.length_m - s[-1] > 1e-9 * max(1.0, self.length_m):
            s = np.append(s, self.length_m)
        else:
            s[-1] = min(s[-1], self.length_m)
        return self.sample_at(s)

    def sample_at(self, s_m: FloatArray) -> FloatArray:
        """Poses at the given arc lengths: (N, 5) of (s_m, x_m, y_m, yaw_rad, curvature_1pm).

        All segments at once, with the same operations per point as
        :func:`~gcsplan.planner.state_space.propagate_array` (so the same bits).
        """
        s = np.clip(np.asarray(s_m, dtype=np.float64), 0.0, self.length_m)
        x0, y0, yaw0, k, cos0, sin0, straight = self._tables()
        cum = np.asarray(self._cum_m)
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(self.segments) - 1)
        ds = s - cum[idx]
        ki = k[idx]
        yaw_s = yaw0[idx] + ki * ds
        line = straight[idx]
        out = np.empty((s.shape[0], 5))
        out[:, 0] = s
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, 1] = np.where(line, x0[idx] + ds * cos0[idx], x0[idx] + (np.sin(yaw_s) - sin0[idx]) / ki)
            out[:, 2] = np.where(line, y0[idx] + ds * sin0[idx], y0[idx] + (cos0[idx] - np.cos(yaw_s)) / ki)
        out[:, 3] = np.where(line, yaw0[idx], yaw_s)
        out[:, 4] = ki
        out[:, 3] = np.mod(out[:, 3] + math.pi, 2 * math.pi) - math.pi
        return out

    def _tables(self) -> _SegmentTables:
        """Per segment: start x, y, yaw, curvature, cos and sin of the start yaw (``math``), straight."""
        tables = self._tables_cache
        if tables is None:
            segs = self.segments
            yaw = [g.start.yaw_rad for g in segs]
            k = np.array([g.curvature_1pm for g in segs], dtype=np.float64)
            tables = (
                np.array([g.start.x_m for g in segs], dtype=np.float64),
                np.array([g.start.y_m for g in segs], dtype=np.float64),
                np.array(yaw, dtype=np.float64), k,
                np.array([math.cos(a) for a in yaw], dtype=np.float64),
                np.array([math.sin(a) for a in yaw], dtype=np.float64),
                np.abs(k) < STRAIGHT_EPS_1PM,
            )
            object.__setattr__(self, "_tables_cache", tables)
        return tables
