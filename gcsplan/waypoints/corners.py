"""The vertex model the resampler designs against, and how many vertices one arc gets.

The model of one vertex
-----------------------
A vertex with turn angle ``δ_v`` is left ``d`` metres before it (the profile's switching rule, or
the anticipation hint ``R tan(δ_v/2)`` a profile can encode per item). The corner is modelled as
a fillet tangent to both legs: radius ``ρ = d / tan(δ_v/2)``, apex ``ρ (sec(δ_v/2) - 1)`` inside
the vertex. If ``ρ`` is smaller than the vehicle's own turn radius, the turn starts too late and the
vehicle overshoots the next leg outwards by ``ρ_v (1 - cos δ_v) - d sin δ_v``; that is added to the
outward deviation.

:func:`place_arc` then finds the fewest vertices of an arc (all at one radius ``R_w >= R``, see
:mod:`gcsplan.waypoints.resample`) whose modelled deviation fits both allowances.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gcsplan.waypoints.legs import FlatMap

#: the most vertices one arc may get
MAX_VERTICES_PER_ARC = 4000

SwitchModel = Callable[[float], float]
"""Anticipation distance (m) before a vertex as a function of its absolute turn angle (rad)."""

CornerModel = Callable[[float], tuple[float, float]]
"""(cut, overshoot) of the flown corner at a vertex of absolute turn angle (rad), when it is not a fillet."""

ArcDeviation = Callable[[float, float, int, float], tuple[float, float]]
"""(inward, outward) flown deviation (m) from an arc of (radius m, sweep rad) flown by ``n`` vertices placed as
:meth:`ArcModel.vertex_angles` places them with first-vertex angle ``alpha1`` (rad)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ResampleSettings:
    """Tolerances and the vehicle model the resampler designs against.

    Parameters
    ----------
    tolerance_m : float
        Cross-track tolerance of the polygon (legs and modelled corner cuts) from a free arc, > 0.
    flat_map_tolerance_m : float
        Largest allowed distance of the autopilot's flat-map straight leg from the planned line, > 0.
    slack_fraction : float
        Share of an arc's clearance beyond the margin that may be spent on deviating towards a
        zone, in (0, 1].
    vehicle_turn_radius_m : float
        The tightest turn the vehicle flies (bank limit), > 0; used for the overshoot model.
    switch_model : callable, optional
        Anticipation distance the vehicle uses before a vertex when no per-waypoint hint applies,
        from the vertex's turn angle. When None the vehicle is assumed to honour every hint.
    hint_limit_m : float
        Largest per-waypoint anticipation hint ``R tan(δ_v/2)`` the profile can encode (ArduPilot:
        255 m of NAV_WAYPOINT param2; PX4 fixed wing ignores it: 0); larger hints fall back to
        ``switch_model``.
    min_leg_m : float
        Legs shorter than this are avoided (a vehicle that switches at a fixed acceptance radius
        skips shorter legs), >= 0.
    simplify : bool
        Remove vertices greedily while the flown-path model (legs and modelled corners) stays
        within ``tolerance_m`` of the planned path and keeps its share of every zone's slack.
    flat_map : str
        ``"ardupilot"`` (legs on ArduPilot's flat-earth N/E map) or ``"plane"`` (legs straight in
        the local azimuthal-equidistant plane, as PX4's map projection centred at home).
    arc_deviation : callable, optional
        The arc's flown deviation for a vertex placement, when the vehicle's corners are not the fillets of
        its switching distance (PX4: NPFG tracking the legs, simulated; see
        :func:`gcsplan.asflown.arcs.simulated_arc_deviation`); None = the fillet model of this module.
    alpha_candidates : int
        First-vertex angles tried per vertex count (fewer when ``arc_deviation`` simulates).
    corner : callable, optional
        The flown corner at a vertex (cut inside the vertex, overshoot beyond the next leg) from its turn
        angle, when it is not the fillet of the switching distance (PX4: simulated, see
        :func:`gcsplan.asflown.arcs.simulated_corner`); None = the fillet model.
    """

    tolerance_m: float
    flat_map_tolerance_m: float
    slack_fraction: float = 0.5
    vehicle_turn_radius_m: float
    switch_model: SwitchModel | None = None
    hint_limit_m: float = math.inf
    min_leg_m: float = 0.0
    simplify: bool = True
    flat_map: FlatMap = FlatMap.ARDUPILOT
    arc_deviation: ArcDeviation | None = None
    alpha_candidates: int = 49
    corner: CornerModel | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0):
            raise ValueError(f"tolerance_m must be > 0, got {self.tolerance_m}")
        if not (math.isfinite(self.flat_map_tolerance_m) and self.flat_map_tolerance_m > 0):
            raise ValueError(f"flat_map_tolerance_m must be > 0, got {self.flat_map_tolerance_m}")
        if not 0.0 < self.slack_fraction <= 1.0:
            raise ValueError(f"slack_fraction must be in (0, 1], got {self.slack_fraction}")
        if not self.vehicle_turn_radius_m > 0:
            raise ValueError(f"vehicle_turn_radius_m must be > 0, got {self.vehicle_turn_radius_m}")
        if self.flat_map not in FlatMap.__members__.values():
            raise ValueError(f"flat_map must be 'ardupilot' or 'plane', got {self.flat_map!r}")
        if self.switch_model is None and self.hint_limit_m < math.inf:
            raise ValueError("a switch_model is required when hints are limited")

    def anticipation_m(self, turn_rad: float, radius_m: float) -> float:
        """Distance before a vertex at which the vehicle turns: the hint if encodable, else its rule."""
        hint = radius_m * math.tan(min(0.5 * abs(turn_rad), 1.5))
        if hint <= self.hint_limit_m or self.switch_model is None:
            return hint
        return self.switch_model(abs(turn_rad))



def corner_model(turn_rad: float, radius_m: float, settings: ResampleSettings) -> tuple[float, float]:
    """(cut, overshoot) at a vertex: how far inside the vertex the flown corner passes, and how far
    outside the next leg a late turn carries the vehicle (0 when the turn starts early enough)."""
    dv = abs(turn_rad)
    if dv <= 0.0:
        return 0.0, 0.0
    if settings.corner is not None:
        return settings.corner(dv)
    half = min(0.5 * dv, 1.5)
    tan_half = math.tan(half)
    d = settings.anticipation_m(dv, radius_m)
    rho = d / tan_half
    cut = rho * (1.0 / math.cos(half) - 1.0)
    over = 0.0
    rho_v = settings.vehicle_turn_radius_m
    if rho < rho_v:
        over = max(0.0, rho_v * (1.0 - math.cos(min(dv, math.pi))) - d * math.sin(min(dv, math.pi)))
    return cut, over


@dataclass(frozen=True, slots=True)
class ArcModel:
    """One arc (radius, sweep) and the vertex polygons it can get."""

    radius_m: float
    sweep_rad: float
    settings: ResampleSettings

    def vertex_angles(self, n: int, alpha1: float) -> tuple[list[float], float]:
        """Travel angles of the vertices and the interior spacing."""
        th = self.sweep_rad
        if n == 1:
            return [0.5 * th], 0.0
        delta = (th - 2.0 * alpha1) / (n - 1)
        return [alpha1 + j * delta for j in range(n)], delta

    def turns(self, n: int, alpha1: float) -> list[float]:
        """Absolute turn angle of the polygon at each vertex."""
        if n == 1:
            return [self.sweep_rad]
        _, delta = self.vertex_angles(n, alpha1)
        end = alpha1 + 0.5 * delta
        return [end] + [delta] * (n - 2) + [end]

    def distinct_turns(self, n: int, alpha1: float) -> list[float]:
        """The distinct turn angles of :meth:`turns` (the end vertices and one interior vertex)."""
        if n == 1:
            return [self.sweep_rad]
        _, delta = self.vertex_angles(n, alpha1)
        end = alpha1 + 0.5 * delta
        return [end] if n == 2 else [end, delta]

    def deviations(self, n: int, alpha1: float) -> tuple[float, float]:
        """(inward, outward) modelled deviation from the arc for ``n`` vertices at ``R/cos(alpha1)``."""
        r = self.radius_m
        if n == 1:
            alpha1 = 0.5 * self.sweep_rad
        if self.settings.arc_deviation is not None:
            return self.settings.arc_deviation(r, self.sweep_rad, n, alpha1)
        rw = r / math.cos(alpha1)
        _, delta = self.vertex_angles(n, alpha1)
        out = rw - r
        inward = (r - rw * math.cos(0.5 * delta)) if n >= 2 else -out
        for dv in self.distinct_turns(n, alpha1):
            cut, over = corner_model(dv, r, self.settings)
            inward = max(inward, r - (rw - cut))
            out = max(out, rw - r + over)
        return inward, out


def place_arc(
    model: ArcModel, allow_in: float, allow_out: float, min_leg_m: float
) -> tuple[int, float, float, float, bool]:
    """Fewest vertices (and their radius) meeting both allowances: (n, alpha1, dev_in, dev_out, ok)."""
    th = model.sweep_rad
    r = model.radius_m
    best: tuple[float, int, float, float, float] | None = None
    n_max = MAX_VERTICES_PER_ARC
    if min_leg_m > 0:
        n_max = max(1, min(n_max, int(th * r / min_leg_m) + 1))
    for n in range(1, n_max + 1):
        if n == 1:
            if th >= 0.5 * math.pi:
                continue
            candidates = [0.5 * th]
        else:
            hi = min(th / n, 0.5 * th, 1.2)
            candidates = list(np.linspace(0.0, hi, model.settings.alpha_candidates))
        for a1 in candidates:
            dev_in, dev_out = model.deviations(n, float(a1))
            excess = max(dev_in - allow_in, dev_out - allow_out)
            if excess <= 0.0:
                # feasible: among feasible alpha1 keep the most balanced one
                score = min(allow_in - dev_in, allow_out - dev_out)
                if best is None or best[1] != n or score > best[0]:
                    best = (score, n, float(a1), dev_in, dev_out)
        if best is not None and best[1] == n:
            return n, best[2], best[3], best[4], True
    # infeasible: least excess over all n tried (coarse)
    least: tuple[float, int, float, float, float] | None = None
    for n in range(1, n_max + 1, max(1, n_max // 200)):
        hi = 0.5 * th if n == 1 else min(th / n, 0.5 * th, 1.2)
        for a1 in ([hi] if n == 1 else np.linspace(0.0, hi, min(25, model.settings.alpha_candidates))):
            dev_in, dev_out = model.deviations(n, float(a1))
            excess = max(dev_in - allow_in, dev_out - allow_out)
            if least is None or excess < least[0]:
                least = (excess, n, float(a1), dev_in, dev_out)
    assert least is not None
    return least[1], least[2], least[3], least[4], False

