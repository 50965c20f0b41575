"""How a vehicle whose corners are not fillets flies an arc's vertex polygon: simulated (PX4's NPFG).

ArduPlane turns at each vertex on the fillet its anticipation distance sets (the resampler's corner model,
:mod:`gcsplan.waypoints.corners`). PX4 switches at a fixed distance (``max(NAV_ACC_RAD, NPFG_SW_DST_MLT ·
track-error bound)``, about 31 m for the SIH airplane) and NPFG then tracks the next leg with a look-ahead
of its own, so a dense polygon is flown as a smooth curve inside its vertices, not as fillets.
:func:`simulated_arc_deviation` gives the resampler the flown deviation of one arc polygon from the
vehicle model itself: the arc (left turn, radius R, sweep θ) is entered from a settled straight and left on
the exit tangent; the deviation is measured around the arc and from both straights (inward positive).

What is returned is what the *placement* adds: the deviation minus that of the same arc flown by a dense
polygon (vertices :data:`DENSE_SPACING_M` apart), which is the vehicle's own lag at the curvature steps
(about 0.7 m for the SIH airplane at R_min 100 m) and is left to the as-flown checks and the
pre-compensation, as ArduPlane's L1 lag is.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from gcsplan.flight.model import FlownWaypoint, TrackingModel, simulate
from gcsplan.waypoints.corners import ArcDeviation, CornerModel

__all__ = ["simulated_arc_deviation", "simulated_corner"]

#: straights before and after the arc, in guidance lengths (ζ·P·V/π): long enough to settle
LEAD_IN = 3.0
LEAD_OUT = 6.0
#: vertex spacing of the dense reference polygon (a share of R_min under the similarity law: × R / 100 m)
DENSE_SPACING_M = 10.0
#: differences below 1 cm per 100 m of radius are the simulation's resolution, not the placement's
RESOLUTION_PER_RADIUS = 1e-4


@lru_cache(maxsize=65536)
def _flown(model: TrackingModel, radius_key: float, sweep_key: float, n: int, alpha_key: float) -> tuple[float, float]:
    """(inward, outward) deviation of the arc polygon (n vertices, first at ``alpha_key``) flown by ``model``.

    Memoised per vehicle across missions (the model is a frozen, hashable record: an equal model flies the same):
    a live editor re-plans the same aircraft on every edit.
    """
    lead = model.guidance_length_m
    r, th, a1 = radius_key, sweep_key, alpha_key
    if n == 1:
        angles = [0.5 * th]
    else:
        delta = (th - 2.0 * a1) / (n - 1)
        angles = [a1 + j * delta for j in range(n)]
    rw = r / math.cos(a1)
    wps = [FlownWaypoint(x_m=rw * math.sin(t), y_m=r - rw * math.cos(t)) for t in angles]
    ex, ey = r * math.sin(th), r - r * math.cos(th)
    tx, ty = math.cos(th), math.sin(th)
    out_len = LEAD_OUT * lead + r
    wps.append(FlownWaypoint(x_m=ex + out_len * tx, y_m=ey + out_len * ty))
    start = -LEAD_IN * lead
    fl = simulate(wps, start_xy_yaw=(start, 0.0, 0.0), model=model, loiter=None,
                  path_length_m=-start + r * th + out_len, prev_xy_m=(2.0 * start, 0.0))
    x, y = fl.track_xy_m[::2, 0], fl.track_xy_m[::2, 1]
    phi = np.unwrap(np.arctan2(x, r - y))
    d = np.where(phi < 0.0, y, r - np.hypot(x, y - r))
    after = phi > th
    d = np.where(after, -(x - ex) * ty + (y - ey) * tx, d)
    return float(max(d.max(), 0.0)), float(max(-d.min(), 0.0))


@lru_cache(maxsize=8192)
def _dense(model: TrackingModel, radius_key: float, sweep_key: float) -> tuple[float, float]:
    """:func:`_flown` of the dense reference polygon (vertices :data:`DENSE_SPACING_M` apart)."""
    spacing = DENSE_SPACING_M * (model.turn_radius_m / 16.8 if model.scaled_from_reference else 1.0)
    n = max(2, math.ceil(radius_key * sweep_key / spacing) + 1)
    return _flown(model, radius_key, sweep_key, n, round(0.5 * sweep_key / n, 5))


def simulated_arc_deviation(model: TrackingModel) -> ArcDeviation:
    """(inward, outward) deviation of the arc polygon flown by ``model`` (module doc), memoised per placement
    and vehicle (:func:`_flown`)."""

    def arc_deviation(radius_m: float, sweep_rad: float, n: int, alpha1_rad: float) -> tuple[float, float]:
        r, th = round(radius_m, 3), round(sweep_rad, 5)
        d_in, d_out = _flown(model, r, th, n, round(alpha1_rad, 5))
        b_in, b_out = _dense(model, r, th)
        eps = RESOLUTION_PER_RADIUS * r
        return max(0.0, d_in - b_in - eps), max(0.0, d_out - b_out - eps)

    return arc_deviation


#: turn angles of the corner table (rad); between them the cut and overshoot are interpolated
CORNER_TURNS_RAD = np.radians([0.0, 1.0, 2.0, 4.0, 7.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 120.0, 150.0,
                               179.0])


def simulated_corner(model: TrackingModel) -> CornerModel:
    """(cut, overshoot) of one vertex between long straight legs flown by ``model``: the distance of the track
    from the vertex (it passes inside) and how far it goes beyond the next leg, tabulated at
    :data:`CORNER_TURNS_RAD` (simulated once per vehicle, :func:`_corner_table`) and interpolated."""
    cuts, overs = _corner_table(model)
    cut_t, over_t = np.array(cuts), np.array(overs)

    def corner(turn_rad: float) -> tuple[float, float]:
        t = min(abs(turn_rad), float(CORNER_TURNS_RAD[-1]))
        return float(np.interp(t, CORNER_TURNS_RAD, cut_t)), float(np.interp(t, CORNER_TURNS_RAD, over_t))

    return corner


@lru_cache(maxsize=256)
def _corner_table(model: TrackingModel) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The cut and overshoot of :func:`simulated_corner` at each of :data:`CORNER_TURNS_RAD` (memoised per vehicle)."""
    lead = model.guidance_length_m
    leg = 12.0 * lead + 4.0 * model.turn_radius_m
    cuts, overs = [0.0], [0.0]
    for dv in CORNER_TURNS_RAD[1:]:
        c, s = math.cos(dv), math.sin(dv)
        wps = [FlownWaypoint(x_m=0.0, y_m=0.0), FlownWaypoint(x_m=leg * c, y_m=leg * s)]
        fl = simulate(wps, start_xy_yaw=(-6.0 * lead, 0.0, 0.0), model=model, loiter=None, path_length_m=2.0 * leg,
                      prev_xy_m=(-12.0 * lead, 0.0))
        xy = fl.track_xy_m
        cuts.append(float(np.hypot(xy[:, 0], xy[:, 1]).min()))
        after = xy[xy @ np.array([c, s]) > 0.0]
        overs.append(float(max(0.0, -(after @ np.array([-s, c])).min())) if after.size else 0.0)
    return tuple(cuts), tuple(overs)
