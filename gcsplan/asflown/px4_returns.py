"""The failsafe return as PX4 flies it (issue 19, part 3): Return mode (AUTO.RTL) from any point of the mission.

PX4's Return (``src/modules/navigator/rtl.cpp``, ``rtl_direct.cpp``; measured in PX4 SITL, docs/returns.md):

- **destination** (:func:`px4_rtl_target`, ``RTL::findRtlDestination``): ``RTL_TYPE`` 0 (multicopter default)
  the nearest of home and the rally points ("safe points"); ``RTL_TYPE`` 1 (**the fixed-wing default**, as the
  SIH airplane reports) the nearest of the mission landing and the rally points, home only when there is neither;
  3 the nearest of home, mission landing and rally points; 5 rally points only. A rally point must be nearer by
  more than 2 m (``MIN_DIST_THRESHOLD``) than the destination chosen before it (the mission landing first, then the
  points in order) and farther than 10 m from home (``kLandApproachAssociationDistanceM``) for types 0, 1 and 3;
- **climb** (``RTLState::CLIMBING``): the return altitude is ``max(altitude, destination altitude +
  RTL_RETURN_ALT)``; below it the vehicle first climbs on a loiter of ``NAV_LOITER_RAD`` centred where Return
  began, clockwise, until it is within the altitude acceptance (``NAV_FW_ALT_RAD``) of that altitude (the SIH
  airplane climbs at about 2.6 m/s there). A rally point stored at the mission's altitude therefore costs a
  100 m climb circling the failsafe point (measured: 36 s, a full circle of radius 81 m); stored at the ground
  (0 m above home, as gcsplan writes them for PX4) it costs none;
- **the flight to the destination** (``RtlArrival`` Move): the loiter about the destination is the current
  setpoint from the first step and NPFG steers onto that circle (no line from where Return began: measured, the
  course points at the centre until the capture), then circles it clockwise at ``RTL_LOITER_RAD``; with
  ``RTL_LAND_DELAY`` -1 (fixed-wing default) it stays there ("RTL: completed, loitering"), at
  ``min(destination + RTL_DESCEND_ALT, return altitude)``.

:func:`simulate_px4_return` flies that with the PX4 tracking model (:func:`gcsplan.flight.model.simulate`, rule px4:
the climb loiter for the climb's time, then the destination loiter from the state reached, one turn of it);
:func:`evaluate_px4_returns` and :func:`px4_return_clearance` have the signatures of
:func:`gcsplan.asflown.returns.evaluate_returns` and :func:`~gcsplan.asflown.returns.fast_return_clearance`, so
:mod:`gcsplan.asflown.rally` places rally points with them (:data:`PX4_RULE`). PX4's geofence is not modelled: a
return that would cross an uploaded zone is stopped by it in the SITL (``GF_ACTION`` 2: Hold, a loiter where the
breach was predicted), which is scored as flown.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from gcsplan.asflown.rally import ReturnRule
from gcsplan.asflown.returns import MissionState, ReturnParams, ReturnSample, return_clearance
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, TrackingModel, simulate
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone

if TYPE_CHECKING:
    from gcsplan.asflown.rally import ReturnPlan

__all__ = ["MISSION_LAND", "PX4_CLIMB_RATE_M_S", "PX4_RTL_TYPES", "PX4_RULE", "Px4ReturnParams",
           "evaluate_px4_returns", "px4_needed_params", "px4_return_clearance", "px4_return_params", "px4_rtl_target",
           "px4_rule", "simulate_px4_return"]

#: target index of the mission landing (:func:`px4_rtl_target`; -1 is home, k >= 0 rally point k)
MISSION_LAND = -2
#: the SIH airplane's climb rate on the Return's climb loiter (measured 96.5 → 190.4 m in 36 s at full throttle)
PX4_CLIMB_RATE_M_S = 2.6
#: ground speed on the climb loiter / cruise ground speed (measured 12.4 m/s against 14.0 m/s: the climb costs speed)
PX4_CLIMB_SPEED_RATIO = 0.886
#: the SIH airplane flies this far below its altitude set-point (docs/px4.md: thrust-limited)
PX4_ALTITUDE_DEFICIT_M = 2.5
#: RTL_TYPE values whose destination rule is modelled (2 and 4 fly the mission back: not a straight return)
PX4_RTL_TYPES = (0, 1, 3, 5)
#: a rally point must be nearer than the destination before it by more than this (rtl.cpp MIN_DIST_THRESHOLD)
MIN_DIST_THRESHOLD_M = 2.0
#: rally points this close to home are not safe points for RTL_TYPE 0, 1, 3 (kLandApproachAssociationDistanceM)
HOME_ASSOCIATION_M = 10.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Px4ReturnParams(ReturnParams):
    """The PX4 parameters a Return depends on (defaults: what the shared PX4 SITL's SIH airplane reports).

    The inherited fields carry the rule for :mod:`gcsplan.asflown.rally`'s vectorised assignment: no distance
    limit (``rally_limit_km`` 0) and ``rally_incl_home`` True for ``RTL_TYPE`` 0 and 3 (home competes), False for
    1 and 5 (:func:`px4_return_params` sets them).
    """

    rally_limit_km: float = 0.0
    #: RTL_TYPE (1: the fixed-wing default, rally points or the mission landing before home)
    rtl_type: int = 1
    #: RTL_RETURN_ALT m above the destination
    return_alt_m: float = 100.0
    #: RTL_DESCEND_ALT m above the destination (the loiter there; it does not move the circle)
    descend_alt_m: float = 100.0
    #: RTL_LOITER_RAD m (the loiter at the destination; negative: counter-clockwise)
    rtl_loiter_radius_m: float = 80.0
    #: NAV_LOITER_RAD m (the climb loiter where Return began)
    nav_loiter_radius_m: float = 80.0
    #: RTL_LAND_DELAY s (-1: loiter at the destination for ever; the fixed-wing default)
    land_delay_s: float = -1.0
    #: NAV_FW_ALT_RAD m: the climb ends this far below the return altitude
    alt_acceptance_m: float = 10.0
    #: the climb rate on the climb loiter (m/s)
    climb_rate_m_s: float = PX4_CLIMB_RATE_M_S
    #: ground speed on the climb loiter as a fraction of the model's
    climb_speed_ratio: float = PX4_CLIMB_SPEED_RATIO
    #: the altitude flown above home when Return begins (the mission's altitude less the airframe's deficit)
    flown_altitude_m: float = 100.0 - PX4_ALTITUDE_DEFICIT_M
    #: the rally points' altitude above home as stored (gcsplan writes 0 for PX4: the ground, like home)
    rally_altitude_m: float = 0.0

    @property
    def radius_m(self) -> float:
        """The loiter radius flown at the destination (RTL_LOITER_RAD)."""
        return abs(self.rtl_loiter_radius_m)

    @property
    def ccw(self) -> bool:
        """True when the destination is circled counter-clockwise."""
        return self.rtl_loiter_radius_m < 0.0

    def climb_s(self, destination_alt_m: float) -> float:
        """Seconds on the climb loiter before the vehicle heads for a destination at ``destination_alt_m``."""
        rtl_alt = max(self.flown_altitude_m, destination_alt_m + self.return_alt_m)
        return max(0.0, rtl_alt - self.alt_acceptance_m - self.flown_altitude_m) / self.climb_rate_m_s

    def needed_params_of(self, plan: ReturnPlan) -> dict[str, float]:
        """The hook :attr:`gcsplan.asflown.rally.ReturnPlan.needed_params` calls: :func:`px4_needed_params`."""
        return px4_needed_params(plan)


def px4_return_params(vehicle: Mapping[str, float] | None = None, *, mission_altitude_m: float = 100.0,
                      rally_altitude_m: float = 0.0, model: TrackingModel | None = None) -> Px4ReturnParams:
    """:class:`Px4ReturnParams` from PX4 parameter values (``RTL_TYPE``…, missing ones at their defaults).

    ``model`` (a PX4 tracking model) gives NAV_LOITER_RAD (and RTL_LOITER_RAD when ``vehicle`` has none).

    Raises
    ------
    ValueError
        An ``RTL_TYPE`` whose return is not modelled (2 and 4 fly the mission back), naming the value.
    """
    v = dict(vehicle or {})
    rtl_type = int(v.get("RTL_TYPE", 1))
    if rtl_type not in PX4_RTL_TYPES:
        raise ValueError(f"RTL_TYPE {rtl_type}: PX4's Return is modelled for RTL_TYPE {PX4_RTL_TYPES} (2 and 4 "
                         "return along the mission, not in a straight line)")
    nav_r = float(v.get("NAV_LOITER_RAD", model.wp_loiter_radius_m if model is not None else 80.0))
    return Px4ReturnParams(
        rtl_type=rtl_type, rally_incl_home=rtl_type in (0, 3), return_alt_m=float(v.get("RTL_RETURN_ALT", 100.0)),
        descend_alt_m=float(v.get("RTL_DESCEND_ALT", 100.0)), rtl_loiter_radius_m=float(v.get("RTL_LOITER_RAD", nav_r)),
        nav_loiter_radius_m=nav_r, loiter_radius_m=nav_r, land_delay_s=float(v.get("RTL_LAND_DELAY", -1.0)),
        alt_acceptance_m=float(v.get("NAV_FW_ALT_RAD", 10.0)),
        flown_altitude_m=mission_altitude_m - PX4_ALTITUDE_DEFICIT_M, rally_altitude_m=rally_altitude_m,
        rtl_altitude_m=float(v.get("RTL_RETURN_ALT", 100.0)))


def px4_rtl_target(x_m: float, y_m: float, home_xy_m: tuple[float, float],
                   rally_xy_m: Sequence[tuple[float, float]], params: Px4ReturnParams,
                   land_xy_m: tuple[float, float] | None = None) -> int:
    """PX4's Return destination from (x, y): -1 home, :data:`MISSION_LAND`, else the rally point's index.

    ``land_xy_m`` is the mission's landing (NAV_LAND) when it has a DO_LAND_START, else None (module doc).
    """
    t = params.rtl_type
    best, min_d = -1, math.inf
    if t in (0, 3):
        min_d = math.hypot(home_xy_m[0] - x_m, home_xy_m[1] - y_m)
    if land_xy_m is not None and t in (1, 3):
        d = math.hypot(land_xy_m[0] - x_m, land_xy_m[1] - y_m)
        if d + MIN_DIST_THRESHOLD_M < min_d:
            best, min_d = MISSION_LAND, d
    for k, (rx, ry) in enumerate(rally_xy_m):
        far = math.hypot(rx - home_xy_m[0], ry - home_xy_m[1]) > HOME_ASSOCIATION_M
        if not far and t != 5:
            continue
        d = math.hypot(rx - x_m, ry - y_m)
        if d + MIN_DIST_THRESHOLD_M < min_d:
            best, min_d = k, d
    return best


def simulate_px4_return(state: MissionState, target_xy_m: tuple[float, float], model: TrackingModel,
                        params: Px4ReturnParams, *, destination_alt_m: float = 0.0, loiter_turns: float = 1.0,
                        landing_path_xy_m: Sequence[tuple[float, float]] = ()) -> FloatArray:
    """The Return track (N, 2) from ``state``: the climb loiter (if any), the flight onto the destination's loiter
    and ``loiter_turns`` round it (module doc); ``destination_alt_m`` above home (home 0, rally points as stored).

    With ``landing_path_xy_m`` (the mission landing: the positions from DO_LAND_START to NAV_LAND) the vehicle flies
    directly to the first and then the landing's legs (RtlDirectMissionLand; measured: "RTL Mission land", straight
    at the item after DO_LAND_START), instead of a loiter at ``target_xy_m``."""
    climb_s = params.climb_s(destination_alt_m)
    parts: list[FloatArray] = []
    x, y, yaw, roll = state.x_m, state.y_m, state.yaw_rad, state.roll_deg
    if climb_s > model.step_s:
        r = abs(params.nav_loiter_radius_m)
        here = FlownLoiter(x_m=x, y_m=y, radius_m=r, planned_radius_m=r, ccw=params.nav_loiter_radius_m < 0.0)
        slow = replace(model, speed_m_s=model.speed_m_s * params.climb_speed_ratio)
        climb = simulate((), start_xy_yaw=(x, y, yaw), model=slow, loiter=here, path_length_m=0.0,
                         loiter_turns=1e6, crosstrack_first_leg=False, start_roll_deg=roll, duration_s=climb_s)
        parts.append(climb.track_xy_m)
        x, y = float(climb.track_xy_m[-1, 0]), float(climb.track_xy_m[-1, 1])
        yaw, roll = float(climb.yaw_rad[-1]), float(climb.roll_deg[-1])
    if landing_path_xy_m:
        wps = [FlownWaypoint(x_m=float(px), y_m=float(py)) for px, py in landing_path_xy_m]
        pts = [(x, y), *landing_path_xy_m]
        length = sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
        land = simulate(wps, start_xy_yaw=(x, y, yaw), model=model, loiter=None, path_length_m=length,
                        crosstrack_first_leg=False, start_roll_deg=roll)
        parts.append(land.track_xy_m)
        return np.vstack(parts) if len(parts) > 1 else parts[0]
    r = params.radius_m
    loiter = FlownLoiter(x_m=target_xy_m[0], y_m=target_xy_m[1], radius_m=r, planned_radius_m=r, ccw=params.ccw)
    dist = math.hypot(target_xy_m[0] - x, target_xy_m[1] - y)
    duration_s = (1.25 * (dist + 1.2 * math.pi * model.turn_radius_m + 4.0 * r)
                  + 2.0 * math.pi * r * loiter_turns) / model.speed_m_s + 10.0
    go = simulate((), start_xy_yaw=(x, y, yaw), model=model, loiter=loiter, path_length_m=dist,
                  loiter_turns=loiter_turns, crosstrack_first_leg=False, start_roll_deg=roll, duration_s=duration_s)
    parts.append(go.track_xy_m)
    return np.vstack(parts) if len(parts) > 1 else parts[0]


def _destination(k: int, home_xy_m: tuple[float, float], rally_xy_m: Sequence[tuple[float, float]],
                 land_xy_m: tuple[float, float] | None, params: Px4ReturnParams) -> tuple[tuple[float, float], float]:
    if k >= 0:
        return rally_xy_m[k], params.rally_altitude_m
    if k == MISSION_LAND and land_xy_m is not None:
        return land_xy_m, 0.0
    return home_xy_m, 0.0


def px4_return_clearance(state: MissionState, target_xy_m: tuple[float, float], model: TrackingModel,
                         params: ReturnParams, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone]
                         ) -> tuple[float, str, tuple[float, float]]:
    """:func:`~gcsplan.asflown.returns.return_clearance` of the Return to a rally point at ``target_xy_m``
    (the placement's candidates; the signature of :func:`gcsplan.asflown.returns.fast_return_clearance`)."""
    p = _px4(params)
    track = simulate_px4_return(state, target_xy_m, model, p, destination_alt_m=p.rally_altitude_m)
    return return_clearance(track, zones, polygons)


def _px4(params: ReturnParams) -> Px4ReturnParams:
    if not isinstance(params, Px4ReturnParams):
        raise TypeError(f"PX4 returns need Px4ReturnParams, got {type(params).__name__} (ArduPlane's RTL parameters)")
    return params


def evaluate_px4_returns(states: Sequence[MissionState], *, home_xy_m: tuple[float, float],
                         rally_xy_m: Sequence[tuple[float, float]], model: TrackingModel, params: ReturnParams,
                         zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], keep_tracks: bool = False,
                         landing_path_xy_m: Sequence[tuple[float, float]] = ()) -> list[ReturnSample]:
    """Fly PX4's Return from every state to its destination (:func:`px4_rtl_target`) and measure each track
    (the signature of :func:`gcsplan.asflown.returns.evaluate_returns`; ``landing_path_xy_m``: the mission
    landing's positions from DO_LAND_START to NAV_LAND, :func:`simulate_px4_return`)."""
    p = _px4(params)
    land_xy_m = landing_path_xy_m[-1] if landing_path_xy_m else None
    out: list[ReturnSample] = []
    for st in states:
        k = px4_rtl_target(st.x_m, st.y_m, home_xy_m, rally_xy_m, p, land_xy_m)
        target, alt = _destination(k, home_xy_m, rally_xy_m, land_xy_m, p)
        track = simulate_px4_return(st, target, model, p, destination_alt_m=alt,
                                    landing_path_xy_m=landing_path_xy_m if k == MISSION_LAND else ())
        c, name, at = return_clearance(track, zones, polygons)
        out.append(ReturnSample(state=st, target=k, min_clearance_m=c, zone=name, at_xy_m=at,
                                track_xy_m=track if keep_tracks else np.zeros((0, 2))))
    return out


def px4_needed_params(plan: ReturnPlan) -> dict[str, float]:
    """The PX4 parameters the plan's returns assume (PX4 names), and for a lost link to return."""
    p = _px4(plan.params)
    out = {"RTL_TYPE": float(p.rtl_type), "RTL_RETURN_ALT": p.return_alt_m, "RTL_DESCEND_ALT": p.descend_alt_m,
           "RTL_LOITER_RAD": p.rtl_loiter_radius_m, "NAV_LOITER_RAD": p.nav_loiter_radius_m,
           "RTL_LAND_DELAY": p.land_delay_s}
    if plan.rally_xy_m:
        out["rally_altitude_m"] = p.rally_altitude_m
        out["rally_points"] = float(len(plan.rally_xy_m))
    out["NAV_DLL_ACT"] = 2.0  # link loss: Return (PX4's default 0 does nothing)
    return out


def px4_rule(landing_path_xy_m: Sequence[tuple[float, float]] = ()) -> ReturnRule:
    """PX4's Return for :mod:`gcsplan.asflown.rally` (``landing_path_xy_m``: the mission landing's positions from
    DO_LAND_START to NAV_LAND, when it has one: with RTL_TYPE 1 or 3 a destination too)."""
    if not landing_path_xy_m:
        return PX4_RULE
    path = tuple(landing_path_xy_m)

    def evaluate(states: Sequence[MissionState], **kw: object) -> list[ReturnSample]:
        return evaluate_px4_returns(states, landing_path_xy_m=path, **kw)  # type: ignore[arg-type]

    return ReturnRule(evaluate=evaluate, clearance=px4_return_clearance)


#: PX4's Return for a mission without a landing
PX4_RULE = ReturnRule(evaluate=evaluate_px4_returns, clearance=px4_return_clearance)
