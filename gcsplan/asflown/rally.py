"""Rally points that make every failsafe return keep the margin as flown (issue 19, part 3).

:func:`plan_returns` flies ArduPlane's RTL (:mod:`gcsplan.asflown.returns`) from states every
``spacing_m`` along the simulated mission. When every stock return (to home) keeps the margin, no rally
point is placed. Otherwise rally points are chosen greedily (deterministic) from a hexagonal grid of
candidates, each clear of every zone by the margin plus the loiter radius flown (× EAS2TAS²) plus
:data:`CANDIDATE_SLACK_M`:

1. a return from state *i* to candidate *j* is *safe* when the simulated RTL track (the turn from the
   current heading onto the line, the line, the loiter entry and one turn) keeps the margin; it is only
   simulated when the straight line itself keeps the margin (a pre-filter) and, for the selection scores,
   when *j* is within :data:`LOCAL_REACH_M` of *i*;
2. the vehicle goes to the *nearest* rally point (``AP_Rally``), so a set is scored by assigning each
   state to its nearest selected point (home past ``RALLY_LIMIT_KM``) and counting the safe returns;
3. each round adds the candidate whose pessimistic score (pairs not simulated count as unsafe) is best,
   checks the new set exactly (every assigned pair simulated) and keeps it only when it has more safe
   returns; rounds stop when every return is safe, nothing improves or ``max_points`` are placed;
4. the result is checked again at every state; states still unsafe are named as stretches (from–to
   along the mission, the zone, why).

With a landing (``landing`` given, ``ReturnParams.autoland`` 1) a return goes on from its target's loiter through
the landing sequence (:mod:`gcsplan.asflown.autoland`): a candidate whose onward leg misses the margin is never
safe, and home's onward leg counts in the stock returns.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from gcsplan.asflown.autoland import RTL_RETURN_PATH, RTL_THEN_LAND, LandingSequence, onward_leg

if TYPE_CHECKING:
    from gcsplan.asflown.return_path import ReturnPath
from gcsplan.asflown.returns import (
    MissionState,
    ReturnParams,
    ReturnSample,
    evaluate_returns,
    fast_return_clearance,
)
from gcsplan.flight.model import TrackingModel
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import point_clearances_m
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["ARDUPLANE_RULE", "CANDIDATE_SLACK_M", "LOCAL_REACH_M", "MAX_STATES", "ReturnPlan", "ReturnRule",
           "UnsafeStretch", "path_plan", "plan_returns", "return_spacing_m", "returns_with", "summarise"]


# --- hook (issue 19, PX4): the return model the placement flies; default ArduPlane's RTL ------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class ReturnRule:
    """The vehicle's return: ``evaluate`` has the signature of :func:`gcsplan.asflown.returns.evaluate_returns`,
    ``clearance`` that of :func:`gcsplan.asflown.returns.fast_return_clearance` (a return to a candidate rally
    point). PX4's: :data:`gcsplan.asflown.px4_returns.PX4_RULE`."""

    evaluate: Callable[..., list[ReturnSample]] = evaluate_returns
    clearance: Callable[..., tuple[float, str, tuple[float, float]]] = fast_return_clearance


#: ArduPlane's RTL (:mod:`gcsplan.asflown.returns`)
ARDUPLANE_RULE = ReturnRule()
# --- end of hook ------------------------------------------------------------------------------------------------


def _landing_kw(landing: LandingSequence | None) -> dict[str, LandingSequence]:
    """``landing=`` for a rule's ``evaluate`` when there is a landing (only ArduPlane's RTL flies one on)."""
    return {"landing": landing} if landing is not None else {}

#: extra clearance of a candidate rally point beyond margin + loiter radius (the loiter entry overshoots), at
#: R_min 150 m (every length of the placement scales with R_min / 150 m)
CANDIDATE_SLACK_M = 20.0
#: candidates farther than this from a state are not simulated for the selection scores (at R_min 150 m)
LOCAL_REACH_M = 1500.0
#: at most this many states along a mission (the spacing grows for a long one)
MAX_STATES = 400


def _r_min(model: TrackingModel, min_turn_radius_m: float | None) -> float:
    """The aircraft's R_min (the planning radius; default: the SITL plane's ratio to the model's tightest turn)."""
    return min_turn_radius_m if min_turn_radius_m is not None else model.turn_radius_m * 150.0 / 34.04


def return_spacing_m(track_xy_m: FloatArray, min_turn_radius_m: float) -> float:
    """States every 25 m × R_min/150 m along the mission, at most :data:`MAX_STATES` of them."""
    xy = np.asarray(track_xy_m, dtype=np.float64)
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if xy.shape[0] > 1 else 0.0
    return max(25.0 * min_turn_radius_m / 150.0, length / MAX_STATES)


@dataclass(frozen=True, slots=True, kw_only=True)
class UnsafeStretch:
    """A stretch of the mission (along-track metres) whose returns do not keep the margin, the zone and why."""

    from_m: float
    to_m: float
    zone: str
    min_clearance_m: float
    why: str


@dataclass(frozen=True, slots=True, kw_only=True)
class ReturnPlan:
    """Rally points (local metres) and how every return flies, stock (to home) and with them."""

    rally_xy_m: tuple[tuple[float, float], ...]
    params: ReturnParams
    margin_m: float
    spacing_m: float
    stock: tuple[ReturnSample, ...] = field(repr=False)
    planned: tuple[ReturnSample, ...] = field(repr=False)
    stretches: tuple[UnsafeStretch, ...]
    home_xy_m: tuple[float, float]

    @property
    def stock_clear(self) -> int:
        """Stock returns (no rally point) that keep the margin."""
        return sum(s.min_clearance_m >= self.margin_m for s in self.stock)

    @property
    def planned_clear(self) -> int:
        """Returns with the rally points that keep the margin."""
        return sum(s.min_clearance_m >= self.margin_m for s in self.planned)

    @property
    def needed_params(self) -> dict[str, float]:
        """The vehicle parameters these returns assume (ArduPlane names; PX4's from its parameters' hook)."""
        hook = getattr(self.params, "needed_params_of", None)  # hook (issue 19, PX4): Px4ReturnParams
        if hook is not None:
            return dict(hook(self))
        out = {"RTL_RADIUS": self.params.rtl_radius_m, "WP_LOITER_RAD": self.params.loiter_radius_m,
               "RALLY_INCL_HOME": float(self.params.rally_incl_home), "RTL_AUTOLAND": float(self.params.autoland)}
        if self.rally_xy_m:
            far = max((math.dist((s.state.x_m, s.state.y_m), self.rally_xy_m[s.target])
                       for s in self.planned if s.target >= 0), default=0.0)
            out["RALLY_LIMIT_KM"] = self.params.rally_limit_km
            out["RALLY_TOTAL"] = float(len(self.rally_xy_m))
            out["farthest_rally_km"] = round(far / 1000.0, 3)
        return out


def _hex_grid(x0: float, y0: float, x1: float, y1: float, step_m: float) -> FloatArray:
    pts: list[tuple[float, float]] = []
    dy = step_m * math.sqrt(3.0) / 2.0
    row = 0
    y = y0
    while y <= y1:
        x = x0 + (0.5 * step_m if row % 2 else 0.0)
        while x <= x1:
            pts.append((x, y))
            x += step_m
        y += dy
        row += 1
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


def _line_clear(ax: float, ay: float, bxy: FloatArray, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                margin_m: float, step_m: float = 25.0) -> np.ndarray:
    """For each end point of ``bxy`` (K, 2): does the straight line from (ax, ay) keep ``margin_m``?"""
    if not (zones or polygons) or bxy.shape[0] == 0:
        return np.ones(bxy.shape[0], dtype=bool)
    length = np.hypot(bxy[:, 0] - ax, bxy[:, 1] - ay)
    n = max(2, math.ceil(float(length.max()) / step_m) + 1)
    t = np.linspace(0.0, 1.0, n)
    px = (ax + t[None, :] * (bxy[:, 0:1] - ax)).ravel()
    py = (ay + t[None, :] * (bxy[:, 1:2] - ay)).ravel()
    clr = point_clearances_m(px, py, zones, polygons).min(axis=1).reshape(bxy.shape[0], n)
    return np.asarray(clr.min(axis=1) >= margin_m)


class _Pairs:
    """Lazily simulated returns: safe[(state, candidate)], the straight-line pre-filter row by row."""

    def __init__(self, states: Sequence[MissionState], cand: FloatArray, model: TrackingModel, params: ReturnParams,
                 zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float, r_min_m: float,
                 landing: LandingSequence | None = None, rule: ReturnRule = ARDUPLANE_RULE) -> None:
        self.states, self.cand, self.model, self.params, self.rule = states, cand, model, params, rule
        self.landing = landing
        self.onward: dict[int, bool] = {}
        self.zones, self.polygons, self.margin_m = zones, polygons, margin_m
        self.memo: dict[tuple[int, int], bool] = {}
        self.rows: dict[int, np.ndarray] = {}
        self.scale = r_min_m / 150.0
        self.reach = LOCAL_REACH_M * self.scale
        sx = np.array([s.x_m for s in states]).reshape(-1, 1)
        sy = np.array([s.y_m for s in states]).reshape(-1, 1)
        self.dist = np.hypot(sx - cand[None, :, 0], sy - cand[None, :, 1])

    def line_ok(self, i: int) -> np.ndarray:
        """Row ``i`` of the pre-filter: the straight line from state ``i`` to each candidate keeps the margin."""
        if i not in self.rows:
            ok = np.zeros(self.cand.shape[0], dtype=bool)
            near = np.nonzero(self.dist[i] <= self.reach)[0]
            st = self.states[i]
            ok[near] = _line_clear(st.x_m, st.y_m, self.cand[near], self.zones, self.polygons, self.margin_m,
                                   25.0 * self.scale)
            self.rows[i] = ok
        return self.rows[i]

    def onward_ok(self, j: int) -> bool:
        """The onward leg from candidate ``j`` through the landing sequence keeps the margin (True: no landing).

        A candidate whose straight line to the sequence's first point passes deeper into a zone than the onward
        legs can stray from it (the loiter radius and two turn radii) is refused without flying them.
        """
        if j not in self.onward:
            if self.landing is None or self.params.autoland != RTL_THEN_LAND:
                self.onward[j] = True
                return True
            target = (float(self.cand[j, 0]), float(self.cand[j, 1]))
            first = self.landing.points_xy_m[0] if self.landing.spiral is None else (self.landing.spiral.x_m,
                                                                                     self.landing.spiral.y_m)
            stray = self.params.radius_m * self.model.eas2tas_sq + 2.0 * self.model.turn_radius_m
            if not _line_clear(first[0], first[1], self.cand[j:j + 1], self.zones, self.polygons,
                               self.margin_m - stray, 10.0)[0]:
                self.onward[j] = False
                return False
            leg = onward_leg(target, self.landing, model=self.model, loiter_radius_m=self.params.radius_m,
                             ccw=self.params.ccw, zones=self.zones, polygons=self.polygons,
                             stop_below_m=self.margin_m)
            self.onward[j] = leg.min_clearance_m >= self.margin_m
        return self.onward[j]

    def safe(self, i: int, j: int) -> bool:
        key = (i, j)
        if key not in self.memo and not self.onward_ok(j):
            self.memo[key] = False
        if key not in self.memo:
            row = self.line_ok(i)
            if self.dist[i, j] <= self.reach:
                ok = bool(row[j])
            else:
                st = self.states[i]
                ok = bool(_line_clear(st.x_m, st.y_m, self.cand[j:j + 1], self.zones, self.polygons,
                                      self.margin_m, 25.0 * self.scale)[0])
            if ok:
                c = self.rule.clearance(self.states[i], (float(self.cand[j, 0]), float(self.cand[j, 1])),
                                        self.model, self.params, self.zones, self.polygons)
                ok = c[0] >= self.margin_m
            self.memo[key] = ok
        return self.memo[key]

    def local(self, idx: Sequence[int]) -> np.ndarray:
        """(len(idx), K) known-safe matrix over the pairs within :data:`LOCAL_REACH_M` (simulated now)."""
        out = np.zeros((len(idx), self.cand.shape[0]), dtype=bool)
        for r, i in enumerate(idx):
            for j in np.nonzero(self.line_ok(i))[0]:
                out[r, j] = self.safe(i, int(j))
        return out


def _assign(dist: FloatArray, chosen: Sequence[int], params: ReturnParams, home_d: FloatArray) -> np.ndarray:
    """Each state's target column in ``chosen`` order (-1 home), AP_Rally's rule."""
    if not chosen:
        return np.full(dist.shape[0], -1, dtype=np.int64)
    d = dist[:, list(chosen)]
    k = np.argmin(d, axis=1)
    dk = d[np.arange(d.shape[0]), k]
    out: np.ndarray = np.asarray(chosen, dtype=np.int64)[k]
    if params.rally_limit_km > 0.0:
        out[dk > params.rally_limit_km * 1000.0] = -1
    if params.rally_incl_home:
        out[home_d <= dk] = -1
    return out


def _place(idx: Sequence[int], home_safe: np.ndarray, pairs: _Pairs, params: ReturnParams,
           home_d: FloatArray, max_points: int, start: Sequence[int] = ()) -> list[int]:
    chosen = list(start)
    known = pairs.local(idx)
    dist = pairs.dist[list(idx)]

    def exact(ch: Sequence[int]) -> int:
        tgt = _assign(dist, ch, params, home_d)
        return sum(bool(home_safe[r]) if t < 0 else pairs.safe(i, int(t)) for r, (i, t) in enumerate(zip(idx, tgt,
                                                                                                       strict=True)))

    best = exact(chosen)
    n = len(idx)
    while best < n and len(chosen) < max_points:
        scores = []
        for j in range(pairs.cand.shape[0]):
            if j in chosen or not known[:, j].any():
                scores.append(-1)
                continue
            tgt = _assign(dist, [*chosen, j], params, home_d)
            rows = np.arange(n)
            ok = np.where(tgt < 0, home_safe, known[rows, np.maximum(tgt, 0)])
            scores.append(int(ok.sum()))
        order = sorted(range(len(scores)), key=lambda j: (-scores[j], j))
        improved = False
        for j in order[:8]:
            if scores[j] < 0:
                break
            value = exact([*chosen, j])
            if value > best:
                chosen.append(j)
                best = value
                improved = True
                break
        if not improved:
            break
    return chosen


def _why(sample: ReturnSample, target_xy: tuple[float, float], zones: Sequence[CircleZone],
         polygons: Sequence[PolygonZone], margin_m: float, any_candidate: bool) -> str:
    st = sample.state
    if sample.target < -1:  # PX4's Return to the mission landing (gcsplan.asflown.px4_returns.MISSION_LAND)
        return ("the Return to the mission landing (straight to the item after DO_LAND_START, then the approach) "
                "passes the zone")
    line = bool(_line_clear(st.x_m, st.y_m, np.array([target_xy]), zones, polygons, margin_m)[0])
    where = "home" if sample.target < 0 else f"rally point {sample.target + 1}"
    if sample.onward_clearance_m <= sample.min_clearance_m:
        return (f"the landing sequence flown on from the loiter at {where} (RTL_AUTOLAND 1) passes the zone"
                + ("" if any_candidate else "; no rally point clear of the zones has a clear return and landing"))
    if not any_candidate:
        return (f"no rally point clear of the zones by the margin and the loiter radius has a clear return from here "
                f"(returns to {where})")
    if line:
        return f"the turn from the mission heading onto the straight line to {where} passes the zone"
    return f"the straight line to {where} passes within the margin of the zone"


def _stretches(samples: Sequence[ReturnSample], plan_xy: Sequence[tuple[float, float]], home_xy: tuple[float, float],
               zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float, spacing_m: float,
               any_safe: Sequence[bool], why: str | None = None) -> list[UnsafeStretch]:
    """The runs of consecutive returns that miss the margin, each named by its worst (``why``: the reason of all)."""
    out: list[UnsafeStretch] = []
    run: list[int] = []
    for k, s in enumerate([*samples, None]):
        if s is not None and s.min_clearance_m < margin_m:
            run.append(k)
            continue
        if run:
            worst = min(run, key=lambda i: samples[i].min_clearance_m)
            w = samples[worst]
            tgt = home_xy if w.target < 0 or why is not None else plan_xy[w.target]
            out.append(UnsafeStretch(from_m=samples[run[0]].state.along_m, to_m=samples[run[-1]].state.along_m,
                                     zone=w.zone, min_clearance_m=w.min_clearance_m,
                                     why=why if why is not None else
                                     _why(w, tgt, zones, polygons, margin_m, any(any_safe[i] for i in run))))
            run = []
    return out


def plan_returns(track_xy_m: FloatArray, *, model: TrackingModel, zones: Sequence[CircleZone],
                 polygons: Sequence[PolygonZone], margin_m: float, home_xy_m: tuple[float, float],
                 params: ReturnParams | None = None, spacing_m: float | None = None, max_points: int = 10,
                 place: bool = True, min_turn_radius_m: float | None = None,
                 landing: LandingSequence | None = None, rule: ReturnRule = ARDUPLANE_RULE) -> ReturnPlan:
    """Stock returns, rally points (when a stock return misses the margin and ``place``), the returns with them.

    ``rule`` (hook): the vehicle's return model (default ArduPlane's RTL).

    ``spacing_m`` (default :func:`return_spacing_m`) between the states; the placement scores every third state
    first; candidates on a grid of 2 R_min (R_min: the model's turn radius).
    """
    from gcsplan.asflown.returns import mission_states

    params = params if params is not None else ReturnParams()
    r_min = _r_min(model, min_turn_radius_m)
    scale = r_min / 150.0
    spacing_m = spacing_m if spacing_m is not None else return_spacing_m(track_xy_m, r_min)
    placement_spacing_m, grid_m, reach = 3.0 * spacing_m, 2.0 * r_min, LOCAL_REACH_M * scale

    states = mission_states(track_xy_m, model, spacing_m=spacing_m)
    extra = _landing_kw(landing)
    stock = rule.evaluate(states, home_xy_m=home_xy_m, rally_xy_m=(), model=model, params=params, zones=zones,
                          polygons=polygons, **extra)
    bad = [s for s in stock if s.min_clearance_m < margin_m]
    if not bad or not place or not (zones or polygons):
        st = tuple(stock)
        return ReturnPlan(rally_xy_m=(), params=params, margin_m=margin_m, spacing_m=spacing_m, stock=st, planned=st,
                          stretches=tuple(_stretches(stock, (), home_xy_m, zones, polygons, margin_m, spacing_m,
                                                     [False] * len(stock))),
                          home_xy_m=home_xy_m)
    step = max(1, round(placement_spacing_m / spacing_m))
    idx = list(range(0, len(states), step))
    xy = np.array([[s.state.x_m, s.state.y_m] for s in stock])
    pad = reach * 0.6
    grid = _hex_grid(float(xy[:, 0].min()) - pad, float(xy[:, 1].min()) - pad, float(xy[:, 0].max()) + pad,
                     float(xy[:, 1].max()) + pad, grid_m)
    need = margin_m + params.radius_m * model.eas2tas_sq + CANDIDATE_SLACK_M * scale
    clr = point_clearances_m(grid[:, 0], grid[:, 1], zones, polygons).min(axis=1)
    near = np.hypot(grid[:, 0:1] - xy[None, :, 0], grid[:, 1:2] - xy[None, :, 1]).min(axis=1) <= reach
    cand = grid[(clr >= need) & near]
    chosen: list[int] = []
    planned = stock
    pairs = _Pairs(states, cand, model, params, zones, polygons, margin_m, r_min, landing, rule)
    home_all = np.array([s.min_clearance_m >= margin_m for s in stock])
    home_d_all = np.array([math.hypot(s.x_m - home_xy_m[0], s.y_m - home_xy_m[1]) for s in states])
    for _round in range(4):
        chosen = _place(idx, home_all[idx], pairs, params, home_d_all[idx], max_points, chosen)
        rally = [(float(cand[j, 0]), float(cand[j, 1])) for j in chosen]
        planned = rule.evaluate(states, home_xy_m=home_xy_m, rally_xy_m=rally, model=model, params=params,
                                zones=zones, polygons=polygons, **extra)
        missed = [k for k, s in enumerate(planned) if s.min_clearance_m < margin_m and k not in idx]
        if not missed or len(chosen) >= max_points:
            break
        idx = sorted({*idx, *missed})
    rally_xy = tuple((float(cand[j, 0]), float(cand[j, 1])) for j in chosen)
    bad_rows = [k for k, s in enumerate(planned) if s.min_clearance_m < margin_m]
    known = pairs.local(bad_rows)
    any_safe = [True] * len(planned)
    for r, k in enumerate(bad_rows):
        any_safe[k] = bool(known[r].any())
    return ReturnPlan(rally_xy_m=rally_xy, params=params, margin_m=margin_m, spacing_m=spacing_m,
                      stock=tuple(stock), planned=tuple(planned),
                      stretches=tuple(_stretches(planned, rally_xy, home_xy_m, zones, polygons, margin_m, spacing_m,
                                                 any_safe)),
                      home_xy_m=home_xy_m)


def summarise(plan: ReturnPlan) -> list[tuple[str, str]]:
    """Summary rows: returns clear stock and with the rally points, the points, the stretches, the parameters."""
    n = len(plan.stock)
    worst_stock = min((s.min_clearance_m for s in plan.stock), default=math.inf)
    worst = min((s.min_clearance_m for s in plan.planned), default=math.inf)
    rows = [("RTL returns", f"every {plan.spacing_m:.0f} m: stock (home) {plan.stock_clear}/{n} keep the "
                                 f"{plan.margin_m:g} m margin (worst {worst_stock:.1f} m)")]
    if plan.params.autoland == RTL_RETURN_PATH:
        rows.append(("return path", f"DO_RETURN_PATH_START: RTL rejoins the mission at its nearest leg and lands; "
                                    f"{plan.planned_clear}/{n} returns keep the margin (worst {worst:.1f} m)"))
    if plan.rally_xy_m:
        rows.append(("rally points", f"{len(plan.rally_xy_m)}: {plan.planned_clear}/{n} returns keep the margin "
                                     f"(worst {worst:.1f} m)"))
    for s in plan.stretches:
        rows.append(("unsafe return", f"{s.from_m:.0f}-{s.to_m:.0f} m along the mission: {s.zone} "
                                      f"{s.min_clearance_m:.1f} m: {s.why}"))
    if plan.rally_xy_m or plan.stretches or plan.params.autoland == RTL_RETURN_PATH:
        rows.append(("RTL params", ", ".join(f"{k} {v:g}" for k, v in plan.needed_params.items())))
    return rows


def returns_with(track_xy_m: FloatArray, rally_xy_m: Sequence[tuple[float, float]], *, model: TrackingModel,
                 zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float,
                 home_xy_m: tuple[float, float], params: ReturnParams | None = None, spacing_m: float | None = None,
                 landing: LandingSequence | None = None, rule: ReturnRule = ARDUPLANE_RULE) -> ReturnPlan:
    """The returns with given rally points (a flown mission's own), stock beside them; no placement (``rule``:
    the hook of :func:`plan_returns`)."""
    from gcsplan.asflown.returns import mission_states

    params = params if params is not None else ReturnParams()
    spacing_m = spacing_m if spacing_m is not None else return_spacing_m(track_xy_m, _r_min(model, None))
    states = mission_states(track_xy_m, model, spacing_m=spacing_m)
    extra = _landing_kw(landing)
    stock = rule.evaluate(states, home_xy_m=home_xy_m, rally_xy_m=(), model=model, params=params, zones=zones,
                          polygons=polygons, **extra)
    planned = stock if not rally_xy_m else rule.evaluate(states, home_xy_m=home_xy_m, rally_xy_m=rally_xy_m,
                                                         model=model, params=params, zones=zones, polygons=polygons,
                                                         **extra)
    rally = tuple((float(x), float(y)) for x, y in rally_xy_m)
    return ReturnPlan(rally_xy_m=rally, params=params, margin_m=margin_m, spacing_m=spacing_m, stock=tuple(stock),
                      planned=tuple(planned), home_xy_m=home_xy_m,
                      stretches=tuple(_stretches(planned, rally, home_xy_m, zones, polygons, margin_m, spacing_m,
                                                 [True] * len(planned))))


def path_plan(plan: ReturnPlan, track_xy_m: FloatArray, path: ReturnPath, *,
              model: TrackingModel, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone]) -> ReturnPlan:
    """``plan`` (its stock returns, states and margin) with every return along the mission instead of to a rally point
    (:mod:`gcsplan.asflown.return_path`: ``RTL_AUTOLAND 4``, no rally point)."""
    from gcsplan.asflown.return_path import path_returns

    states = [s.state for s in plan.stock]
    planned = path_returns(states, mission_xy_m=track_xy_m, path=path, model=model, zones=zones,
                           polygons=polygons, home_xy_m=plan.home_xy_m, loiter_radius_m=plan.params.radius_m)
    why = "rejoining the mission at its nearest leg (RTL_AUTOLAND 4) passes the zone"
    return ReturnPlan(rally_xy_m=(), params=replace(plan.params, autoland=RTL_RETURN_PATH), margin_m=plan.margin_m,
                      spacing_m=plan.spacing_m, stock=plan.stock, planned=tuple(planned), home_xy_m=plan.home_xy_m,
                      stretches=tuple(_stretches(planned, (), plan.home_xy_m, zones, polygons, plan.margin_m,
                                                 plan.spacing_m, [True] * len(planned), why=why)))
