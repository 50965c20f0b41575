"""The vehicle's track noise, and the minimum clearance to expect from a flight that has it.

The flight model is deterministic; a real autopilot is not. PX4 SITL's SIH airplane wanders about the
model's track on every leg (its estimator and roll loop see sensor noise): the flown-minus-simulated
lateral offset has a standard deviation of about 0.85 m and a correlation of ``exp(-(t/4.3 s)^2)``
(measured: ``tools/calibrate_tracking.py --autopilot px4``). ArduPlane SITL's plane follows its model within
0.2-0.4 m RMS, which is left out (no noise).

A planned mission touches margin + buffer at several places (the pre-compensation stops there), so the
flown minimum is the minimum of a noisy process over all of them and lies *below* the simulated one
(by about 2 σ for a small-UAV scene). :func:`noisy_minimum` gives that expectation: the simulated track's
clearance to every zone, every 0.5 s, plus the lateral noise projected on the direction away from the
zone, over :data:`DRAWS` draws of Gaussian-correlated noise (seeded: the same track gives the same numbers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import point_clearances

__all__ = ["CANDIDATE_SHARE", "DRAWS", "NoisyMinimum", "TrackNoise", "noisy_minimum"]

#: draws of the track noise per expected minimum
DRAWS = 256
#: clearance samples every this many seconds of the simulated flight
SAMPLE_S = 0.5
#: an obstacle closest in at least this share of the draws is a candidate for the flown closest
CANDIDATE_SHARE = 0.05


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackNoise:
    """Lateral wander of the flown about the modelled track: standard deviation and correlation time.

    The correlation is ``exp(-(t / correlation_s)^2)`` (white noise through a Gaussian filter).
    """

    sd_m: float
    correlation_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sd_m) and self.sd_m >= 0.0):
            raise ValueError(f"sd_m must be >= 0, got {self.sd_m}")
        if not (math.isfinite(self.correlation_s) and self.correlation_s > 0.0):
            raise ValueError(f"correlation_s must be > 0, got {self.correlation_s}")

    def scaled(self, length_scale: float, time_scale: float) -> TrackNoise:
        """The noise of the dynamically similar aircraft (lengths and times scaled)."""
        return TrackNoise(sd_m=self.sd_m * length_scale, correlation_s=self.correlation_s * time_scale)


@dataclass(frozen=True, slots=True, kw_only=True)
class NoisyMinimum:
    """The flown minimum clearance to expect: mean, 5th and 95th percentile over the draws, the simulated one,
    the obstacle (circles, then polygons) that is closest most often, and every obstacle that is the closest in
    at least :data:`CANDIDATE_SHARE` of the draws (most often first): which of them a flight passes closest is
    chance when the construction left them tied."""

    expected_m: float
    p05_m: float
    simulated_m: float
    closest_obstacle: int
    p95_m: float = math.nan
    candidates: tuple[int, ...] = ()


def noisy_minimum(track_xy_m: FloatArray, yaw_rad: FloatArray, time_step_s: float, zones: FloatArray,
                  polygons: Sequence[FloatArray] = (), *, noise: TrackNoise, draws: int = DRAWS, seed: int = 0
                  ) -> NoisyMinimum:
    """The minimum clearance a flight with ``noise`` about ``track_xy_m`` reaches (module doc).

    ``zones`` (N, 3) east, north, radius; ``polygons`` counter-clockwise vertex arrays; ``yaw_rad`` the ENU
    course at each track point.
    """
    n_obst = zones.shape[0] + len(polygons)
    if n_obst == 0 or track_xy_m.shape[0] == 0:
        return NoisyMinimum(expected_m=math.inf, p05_m=math.inf, simulated_m=math.inf, closest_obstacle=-1,
                            p95_m=math.inf)
    step = max(1, round(SAMPLE_S / time_step_s))
    x, y, h = track_xy_m[::step, 0], track_xy_m[::step, 1], yaw_rad[::step]
    zx, zy, zr = (np.ascontiguousarray(zones[:, i]) for i in range(3))
    clear = point_clearances(x, y, zx, zy, zr, polygons)
    simulated = float(clear.min())
    if noise.sd_m == 0.0:
        k = int(np.argmin(clear.min(axis=0)))
        return NoisyMinimum(expected_m=simulated, p05_m=simulated, simulated_m=simulated, closest_obstacle=k,
                            p95_m=simulated, candidates=(k,))
    # d clearance / d (left offset): by a central difference along the left normal (circles and polygons alike)
    nx, ny = -np.sin(h), np.cos(h)
    e = 0.5
    grad = (point_clearances(x + e * nx, y + e * ny, zx, zy, zr, polygons)
            - point_clearances(x - e * nx, y - e * ny, zx, zy, zr, polygons)) / (2.0 * e)
    near = clear.min(axis=0) < simulated + 8.0 * noise.sd_m
    c, g = clear[:, near], grad[:, near]
    index = np.nonzero(near)[0]
    ks = 0.5 * noise.correlation_s / (step * time_step_s)
    half = int(4.0 * ks) + 1
    kern = np.exp(-0.5 * (np.arange(-half, half + 1) / ks) ** 2)
    kern /= math.sqrt(float((kern * kern).sum()))
    rng = np.random.default_rng(seed)
    n = c.shape[0]
    mins = np.empty(draws)
    counts = np.zeros(index.shape[0], dtype=np.int64)
    for d in range(draws):
        lateral = np.convolve(rng.standard_normal(n + 2 * half), kern, mode="valid")[:n] * noise.sd_m
        flown = c + g * lateral[:, None]
        k = int(np.argmin(flown))
        mins[d] = flown.flat[k]
        counts[k % flown.shape[1]] += 1
    order = np.argsort(-counts, kind="stable")
    cands = tuple(int(index[j]) for j in order if counts[j] >= CANDIDATE_SHARE * draws)
    return NoisyMinimum(expected_m=float(mins.mean()), p05_m=float(np.percentile(mins, 5.0)), simulated_m=simulated,
                        closest_obstacle=int(index[int(order[0])]), p95_m=float(np.percentile(mins, 95.0)),
                        candidates=cands)
