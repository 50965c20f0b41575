"""Score a flown track against the zones, the margin, the planned path and the predicted flight.

Everything is measured in the plan's local plane (east/north metres): clearance is the distance to
the true zone boundary (negative inside), cross-track the distance to the planned path (a dense
polyline of it, the climb-out included), and the goal pass the closest approach to the goal point
with the track's heading there. The same measures are taken of the predicted track, so the two can
be printed side by side (:attr:`FlightScore.rows`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcsplan.flight.noise import NoisyMinimum, TrackNoise, noisy_minimum
from gcsplan.units import FloatArray, format_length_m
from gcsplan.waypoints.legs import point_clearances_m
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["FlightScore", "TrackMeasures", "distance_to_polyline", "measure_track", "score_flight"]

_CHUNK = 512


def distance_to_polyline(px: FloatArray, py: FloatArray, line_xy: FloatArray) -> FloatArray:
    """Exact distance from each point to a polyline (M, 2), in chunks of points."""
    out = np.full(px.shape[0], math.inf)
    if line_xy.shape[0] == 0 or px.shape[0] == 0:
        return out
    if line_xy.shape[0] == 1:
        return np.asarray(np.hypot(px - line_xy[0, 0], py - line_xy[0, 1]))
    ax, ay = line_xy[:-1, 0], line_xy[:-1, 1]
    dx, dy = line_xy[1:, 0] - ax, line_xy[1:, 1] - ay
    len2 = np.maximum(dx * dx + dy * dy, 1e-18)
    for i in range(0, px.shape[0], _CHUNK):
        qx, qy = px[i:i + _CHUNK, None], py[i:i + _CHUNK, None]
        t = np.clip(((qx - ax) * dx + (qy - ay) * dy) / len2, 0.0, 1.0)
        out[i:i + _CHUNK] = np.hypot(qx - ax - t * dx, qy - ay - t * dy).min(axis=1)
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackMeasures:
    """The measures of one track (flown or predicted)."""

    min_clearance_m: float
    min_clearance_zone: str
    zone_min_clearance_m: dict[str, float]
    time_inside_margin_s: float
    max_cross_track_m: float
    goal_miss_m: float
    goal_heading_error_deg: float

    @property
    def kept_margin(self) -> bool:
        """True when no point of the track came inside the margin."""
        return self.time_inside_margin_s == 0.0


def _goal_pass(xy: FloatArray, goal_xy_yaw: tuple[float, float, float] | None) -> tuple[float, float]:
    if goal_xy_yaw is None or xy.shape[0] < 2:
        return math.nan, math.nan
    gx, gy, gyaw = goal_xy_yaw
    d = np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)
    k = int(np.argmin(d))
    k0, k1 = max(0, k - 1), min(xy.shape[0] - 1, k + 1)
    hdg = math.atan2(xy[k1, 1] - xy[k0, 1], xy[k1, 0] - xy[k0, 0])
    return float(d[k]), abs(math.degrees((hdg - gyaw + math.pi) % (2.0 * math.pi) - math.pi))


def measure_track(
    xy_m: FloatArray,
    dt_s: FloatArray,
    *,
    zones: Sequence[CircleZone],
    polygons: Sequence[PolygonZone] = (),
    margin_m: float,
    planned_xy_m: FloatArray,
    mission_mask: np.ndarray | None = None,
    goal_xy_yaw: tuple[float, float, float] | None = None,
) -> TrackMeasures:
    """Clearance (whole track), time inside the margin, cross-track and goal pass (``mission_mask`` part).

    ``dt_s[i]`` is the time point ``i`` stands for; ``mission_mask`` selects the points flown after
    the climb-out and before the closing loiter (default: all).
    """
    names = [z.name for z in zones] + [p.name for p in polygons]
    mask = np.ones(xy_m.shape[0], dtype=bool) if mission_mask is None else mission_mask
    part = xy_m[mask]
    per_zone: dict[str, float] = {}
    min_clr, min_zone, inside = math.inf, "", 0.0
    if names and xy_m.shape[0]:
        clr = point_clearances_m(xy_m[:, 0], xy_m[:, 1], zones, polygons)
        per_zone = {n: float(clr[:, j].min()) for j, n in enumerate(names)}
        min_zone = min(per_zone, key=lambda n: per_zone[n])
        min_clr = per_zone[min_zone]
        inside = float(dt_s[clr.min(axis=1) < margin_m].sum())
    dev = distance_to_polyline(part[:, 0], part[:, 1], planned_xy_m) if part.shape[0] else np.zeros(1)
    miss, herr = _goal_pass(part, goal_xy_yaw)
    return TrackMeasures(min_clearance_m=min_clr, min_clearance_zone=min_zone, zone_min_clearance_m=per_zone,
                         time_inside_margin_s=inside, max_cross_track_m=float(dev.max()), goal_miss_m=miss,
                         goal_heading_error_deg=herr)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightScore:
    """The flown measures beside the predicted ones, and how far the flown track lay from the predicted."""

    margin_m: float
    flown: TrackMeasures
    predicted: TrackMeasures | None
    rms_from_predicted_m: float
    max_from_predicted_m: float
    duration_s: float
    scale_m: float = field(default=150.0)
    #: the minimum clearance to expect with the vehicle's track noise (PX4), and the zones that may be the closest
    expected: NoisyMinimum | None = None
    expected_zone: str = ""

    @property
    def clearance_error_m(self) -> float:
        """Flown minus predicted minimum clearance (NaN without a prediction)."""
        return self.flown.min_clearance_m - self.predicted.min_clearance_m if self.predicted else math.nan

    @property
    def expected_clearance_error_m(self) -> float:
        """Flown minus the expected minimum clearance with track noise (the deterministic one without noise)."""
        if self.expected is None:
            return self.clearance_error_m
        return self.flown.min_clearance_m - self.expected.expected_m

    def rows(self) -> list[tuple[str, str, str]]:
        """(quantity, predicted, flown) rows for printing."""

        def fmt(v: float) -> str:
            return format_length_m(v, self.scale_m) if math.isfinite(v) else "-"

        p, f = self.predicted, self.flown
        out = [
            ("min clearance", f"{fmt(p.min_clearance_m)} ({p.min_clearance_zone})" if p else "-",
             f"{fmt(f.min_clearance_m)} ({f.min_clearance_zone})"),
            ("time inside margin", f"{p.time_inside_margin_s:.1f} s" if p else "-", f"{f.time_inside_margin_s:.1f} s"),
            ("margin", "kept" if p and p.kept_margin else ("entered" if p else "-"),
             "kept" if f.kept_margin else "entered"),
            ("max cross-track", fmt(p.max_cross_track_m) if p else "-", fmt(f.max_cross_track_m)),
            ("goal pass", f"{fmt(p.goal_miss_m)} / {p.goal_heading_error_deg:.1f} deg" if p else "-",
             f"{fmt(f.goal_miss_m)} / {f.goal_heading_error_deg:.1f} deg"),
        ]
        if self.expected is not None:
            e = self.expected
            out.insert(1, ("with track noise", f"{fmt(e.expected_m)} expected, {fmt(e.p05_m)} at 5 % (closest: "
                                               f"{self.expected_zone})", f"{fmt(f.min_clearance_m)}"))
        for name, v in sorted(f.zone_min_clearance_m.items(), key=lambda kv: kv[1])[:8]:
            pv = p.zone_min_clearance_m.get(name, math.nan) if p else math.nan
            out.append((f"zone {name}", fmt(pv), fmt(v)))
        return out


def _dt(t_s: FloatArray) -> FloatArray:
    if t_s.shape[0] < 2:
        return np.zeros(t_s.shape[0])
    d = np.diff(t_s)
    return np.asarray(np.concatenate([d, d[-1:]]))


def score_flight(
    flown_xy_m: FloatArray,
    flown_t_s: FloatArray,
    *,
    zones: Sequence[CircleZone],
    polygons: Sequence[PolygonZone] = (),
    margin_m: float,
    planned_xy_m: FloatArray,
    mission_mask: np.ndarray | None = None,
    goal_xy_yaw: tuple[float, float, float] | None = None,
    predicted_xy_m: FloatArray | None = None,
    predicted_dt_s: float = 0.1,
    predicted_goal_index: int = -1,
    scale_m: float = 150.0,
    noise: TrackNoise | None = None,
) -> FlightScore:
    """Score the flight; with ``predicted_xy_m`` (evenly spaced by ``predicted_dt_s``) measure the prediction too.

    The prediction's cross-track and goal pass are taken up to ``predicted_goal_index`` (its loiter
    starts there; -1: the whole track).

    The flown-vs-predicted distance is taken over the ``mission_mask`` part (the prediction starts
    where the climb-out ends). With ``noise`` (the vehicle's track noise) the score also holds the minimum
    clearance to expect (:func:`gcsplan.flight.noise.noisy_minimum` on the prediction's mission part).
    """
    kw = {"zones": zones, "polygons": polygons, "margin_m": margin_m, "planned_xy_m": planned_xy_m,
          "goal_xy_yaw": goal_xy_yaw}
    flown = measure_track(flown_xy_m, _dt(flown_t_s), mission_mask=mission_mask, **kw)  # type: ignore[arg-type]
    predicted = None
    rms = mx = math.nan
    if predicted_xy_m is not None and predicted_xy_m.shape[0]:
        pmask = None
        if predicted_goal_index > 0:
            pmask = np.arange(predicted_xy_m.shape[0]) <= predicted_goal_index
        predicted = measure_track(predicted_xy_m, np.full(predicted_xy_m.shape[0], predicted_dt_s),
                                  mission_mask=pmask, **kw)  # type: ignore[arg-type]
        part = flown_xy_m if mission_mask is None else flown_xy_m[mission_mask]
        if part.shape[0]:
            d = distance_to_polyline(part[:, 0], part[:, 1], predicted_xy_m)
            rms, mx = float(np.sqrt(np.mean(d * d))), float(d.max())
    duration = float(flown_t_s[-1] - flown_t_s[0]) if flown_t_s.shape[0] else 0.0
    expected, ezone = None, ""
    if noise is not None and predicted_xy_m is not None and predicted_xy_m.shape[0] > 1:
        end = predicted_goal_index + 1 if predicted_goal_index > 0 else predicted_xy_m.shape[0]
        part = predicted_xy_m[:end]
        step = np.diff(part, axis=0)
        yaw = np.arctan2(step[:, 1], step[:, 0])
        obstacles = [z.name for z in zones] + [p.name for p in polygons]
        zarr = np.array([[z.x_m, z.y_m, z.radius_m] for z in zones], dtype=np.float64).reshape(-1, 3)
        expected = noisy_minimum(part[1:], yaw, predicted_dt_s, zarr,
                                 [np.asarray(p.vertices_m, dtype=np.float64) for p in polygons], noise=noise)
        ezone = ", ".join(obstacles[k] for k in expected.candidates)
    return FlightScore(margin_m=margin_m, flown=flown, predicted=predicted, rms_from_predicted_m=rms,
                       max_from_predicted_m=mx, duration_s=duration, scale_m=scale_m, expected=expected,
                       expected_zone=ezone)
