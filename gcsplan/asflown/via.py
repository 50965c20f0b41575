"""How the simulated flight passes the via points of a route.

:func:`via_misses`: how close the simulated flight passes each via point; a via point with
``pass_within_m`` must be passed within it, one passed exactly within the tolerance the goal is passed
with (``export.goal_tolerance_m``, default 0.1 R_min): the planned path passes through the point, but
ArduPlane's L1 tracking overshoots the exit of tight turns by up to about 0.1 R_min (the model's
``asflown_max_cross_track_m`` is 18.7 m at R_min 150 m on ``missions/uav-route.yaml``), which the
resampling's cross-track tolerance (1.5 m there) does not cover.
A miss beyond the tolerance is a warning, not a refusal: the clearance to the zones is judged (and
refused) on its own, a re-plan (which only widens zones) cannot bring the flight closer to a point, and
the miss is measured on the calibrated model, whose own error is inside the tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcsplan.asflown.check import FlightReport
from gcsplan.metrics import ViaMiss
from gcsplan.result import PlanResult
from gcsplan.units import format_length_m


def _polyline_distance_m(track: np.ndarray, x: float, y: float) -> float:
    if track.shape[0] == 1:
        return float(math.hypot(track[0, 0] - x, track[0, 1] - y))
    a, b = track[:-1], track[1:]
    d = b - a
    ll = (d * d).sum(axis=1)
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return float(np.hypot(a[:, 0] + t * d[:, 0] - x, a[:, 1] + t * d[:, 1] - y).min())


def via_misses(result: PlanResult, flight: FlightReport, exact_tolerance_m: float) -> tuple[ViaMiss, ...]:
    """The simulated flight's closest pass to each via point (up to the goal) and its tolerance."""
    m = result.mission
    if not m.via or flight.track_xy_m.shape[0] == 0:
        return ()
    end = flight.goal_index if flight.reached_goal and flight.goal_index > 0 else flight.track_xy_m.shape[0]
    track = np.asarray(flight.track_xy_m[:end], dtype=np.float64)
    e, n = result.frame.to_local(lat_deg=np.array([v.lat_deg for v in m.via]),
                                 lon_deg=np.array([v.lon_deg for v in m.via]))
    out = []
    for i, v in enumerate(m.via):
        tol = v.pass_within_m if v.pass_within_m > 0 else exact_tolerance_m
        out.append(ViaMiss(leg=i + 1, label=f"via[{i}]", miss_m=_polyline_distance_m(track, float(e[i]), float(n[i])),
                           tolerance_m=tol))
    return tuple(out)


def via_warnings(misses: Sequence[ViaMiss], scale_m: float) -> list[str]:
    """One warning per via point the simulated flight passes farther from than its tolerance."""
    return [f"simulated flight: passes {m.label} (the end of leg {m.leg}) {format_length_m(m.miss_m, scale_m)} "
            f"away, more than the {format_length_m(m.tolerance_m, scale_m)} allowed" for m in misses if not m.ok]
