"""``gcsplan fly --failsafe-at F[,F…]``: failsafe returns flown in ArduPlane SITL and scored (issue 19, part 4).

At each fraction F of the mission's as-flown length (the prediction from the climb-out end to the goal) one
flight (:func:`gcsplan.sitl.failsafe.fly_failsafe`, its own SITL) flies AUTO there and then returns: ``rtl``
(RTL commanded by the ground station) at every F, and ``gcs`` (the ground-station heartbeat stopped: the
vehicle's own long failsafe, FS_GCS_ENABL 1, FS_LONG_ACTN 1) at the first F. Flights run on the SITL
instances given, one per instance at a time.

Each return is scored against the zones from the moment the vehicle reported RTL for the simulated length of
the model's return (its turn, the line, the loiter entry and one turn): the minimum clearance, the zone and
where, whether it kept the margin; and against the model (:func:`gcsplan.asflown.returns.simulate_return`
started from the SITL's own state at the RTL: position, course, bank): the largest distance of the flown
return from the modelled one and the modelled minimum clearance.

A mission with a landing is flown with ``RTL_AUTOLAND 1`` (:data:`gcsplan.sitl.landing.LANDING_PARAMS`): the
return is recorded on through the landing sequence to the touchdown and scored whole; the model's part after
the vehicle jumped to the landing sequence is :mod:`gcsplan.asflown.autoland`'s onward leg flown from the SITL's
state at the jump, its clearance the least over the onward legs from round the loiter that planning assumed; the
distance from the landing point of where the aircraft came to rest is reported.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.asflown.autoland import (
    MIRROR_TURN_RADII,
    RTL_RETURN_PATH,
    RTL_THEN_LAND,
    LandingSequence,
    about_turns,
    autoland_of,
    fly_onward,
    landing_sequence_of,
)
from gcsplan.asflown.return_path import ReturnPath
from gcsplan.asflown.returns import (
    MissionState,
    ReturnParams,
    onward_legs,
    return_clearance,
    rtl_target,
    simulate_return,
)
from gcsplan.flight.model import TrackingModel
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.items import MissionPackage
from gcsplan.sitl.failsafe import FailsafeFlight, fly_failsafe
from gcsplan.sitl.score import distance_to_polyline
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone

_SCORING = threading.Lock()

__all__ = ["FailsafeReturn", "failsafe_rows", "fly_failsafes", "scene_failsafes", "scene_return_params",
           "score_return"]


@dataclass(frozen=True, slots=True, kw_only=True)
class FailsafeReturn:
    """One failsafe return flown in SITL, scored (lengths m, local plane)."""

    fraction: float
    kind: str
    trigger_along_m: float
    rtl_delay_s: float
    target: str
    flown_min_clearance_m: float
    flown_zone: str
    flown_at_xy_m: tuple[float, float]
    kept_margin: bool
    model_min_clearance_m: float
    model_max_deviation_m: float
    model_rms_deviation_m: float
    wall_time_s: float
    rally_stored: int
    flown_xy_m: FloatArray = field(repr=False, compare=False)
    model_xy_m: FloatArray = field(repr=False, compare=False)
    #: a mission with a landing: seconds from the RTL to the jump to the landing sequence, and where the aircraft
    #: came to rest after the landing, its distance from the landing point (m); NaN without a landing
    jump_delay_s: float = math.nan
    rest_distance_m: float = math.nan

    def document(self) -> dict[str, Any]:
        """The JSON record (``sitl_flight.json`` ``failsafe_returns``)."""
        def num(v: float) -> float | None:
            return round(v, 3) if math.isfinite(v) else None

        return {"fraction": self.fraction, "kind": self.kind, "trigger_along_m": num(self.trigger_along_m),
                "rtl_delay_s": num(self.rtl_delay_s), "target": self.target,
                "flown_min_clearance_m": num(self.flown_min_clearance_m), "flown_zone": self.flown_zone,
                "flown_at_xy_m": [num(v) for v in self.flown_at_xy_m], "kept_margin": self.kept_margin,
                "model_min_clearance_m": num(self.model_min_clearance_m),
                "model_max_deviation_m": num(self.model_max_deviation_m),
                "model_rms_deviation_m": num(self.model_rms_deviation_m), "rally_stored": self.rally_stored,
                "jump_delay_s": num(self.jump_delay_s), "rest_distance_m": num(self.rest_distance_m),
                "flown_xy_m": np.round(self.flown_xy_m, 2).tolist()}


def _local(frame: LocalFrame, fl: FailsafeFlight) -> FloatArray:
    e, n = frame.to_local(lat_deg=fl.lat_deg, lon_deg=fl.lon_deg)
    return np.column_stack([e, n])


def _target_name(k: int) -> str:
    return "home" if k == -1 else ("mission landing" if k < -1 else f"rally {k + 1}")


def score_return(fl: FailsafeFlight, fraction: float, *, frame: LocalFrame, home_xy_m: tuple[float, float],
                 rally_xy_m: Sequence[tuple[float, float]], model: TrackingModel, params: ReturnParams,
                 zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float,
                 landing: LandingSequence | None = None, land_start_seq: int = -1,
                 mission_xy_m: FloatArray | None = None,
                 path_points: ReturnPath | None = None,
                 target_of: Callable[[float, float], int] | None = None,
                 simulate: Callable[[MissionState, int], FloatArray] | None = None,
                 compare_until_s: float = math.inf,
                 more_targets: Sequence[tuple[int, tuple[float, float]]] = ()) -> FailsafeReturn:
    """The flown return against the zones and against the model started from the SITL state at the RTL (and, with a
    landing, from the SITL state at the jump to the landing sequence: module doc).

    ``target_of(x, y)`` (the rule's target index) and ``simulate(state, target)`` (the modelled return) default
    to ArduPlane's RTL; ``compare_until_s`` after the RTL ends the comparison with the model (PX4: its geofence
    took over), not the clearance of what was flown; ``more_targets`` (index, where) are destinations beside home and
    the rally points the vehicle may have chosen (PX4: the mission landing)."""
    xy = _local(frame, fl)
    i0 = fl.rtl_index
    if i0 < 0:
        raise ValueError(f"failsafe {fl.kind} at {fl.trigger_along_m:.0f} m: the vehicle never reported RTL")
    x0, y0 = float(xy[i0, 0]), float(xy[i0, 1])
    yaw = math.atan2(float(fl.vn_m_s[i0]), float(fl.ve_m_s[i0]))
    st = MissionState(along_m=fl.trigger_along_m, x_m=x0, y_m=y0, yaw_rad=yaw, roll_deg=float(fl.roll_deg[i0]))
    k = rtl_target(x0, y0, home_xy_m, rally_xy_m, params) if target_of is None else target_of(x0, y0)
    # the vehicle's own choice: the target nearest the centre of the last quarter of its return before any jump to
    # the landing sequence (AP_Rally measures distances on its flat map, so a near tie may go the other way)
    lands = landing is not None and params.autoland == RTL_THEN_LAND
    later = np.nonzero(fl.seq[i0:] >= land_start_seq)[0] if lands and land_start_seq >= 0 else np.zeros(0, np.int64)
    jump = i0 + int(later[0]) if later.size else -1
    rtl_end = jump if jump > i0 else xy.shape[0]
    tail = xy[i0:rtl_end][-max(1, (rtl_end - i0) // 4):]
    cx, cy = float(tail[:, 0].mean()), float(tail[:, 1].mean())
    choices = [(-1, home_xy_m), *enumerate(rally_xy_m), *more_targets]
    flown_k = choices[int(np.argmin([math.hypot(p[0] - cx, p[1] - cy) for _, p in choices]))][0]
    note = "" if flown_k == k else f" (the model's rule: {_target_name(k)})"
    k = flown_k
    target_xy = dict(choices)[k]
    modelled = simulate_return(st, target_xy, model, params) if simulate is None else simulate(st, k)
    mc, _, _ = return_clearance(modelled, zones, polygons)
    t = fl.t_s - fl.t_s[i0]
    jump_delay, rest = math.nan, math.nan
    if (landing is not None and params.autoland == RTL_RETURN_PATH and mission_xy_m is not None
            and path_points is not None):
        from gcsplan.asflown.return_path import path_returns

        flown = xy[i0:]
        sample = path_returns([st], mission_xy_m=mission_xy_m, path=path_points, model=model, zones=zones,
                              polygons=polygons, keep_tracks=True, home_xy_m=home_xy_m,
                              loiter_radius_m=params.radius_m)[0]
        modelled = np.vstack([sample.track_xy_m, np.asarray(landing.points_xy_m)])
        mc = sample.min_clearance_m
        dev = distance_to_polyline(flown[:, 0], flown[:, 1], modelled)
        rest = math.dist((float(xy[-1, 0]), float(xy[-1, 1])), landing.points_xy_m[-1])
        jump_delay = 0.0
        note = f" (the mission from item {sample.target + 1} of the return path)"
        k = -1
    elif not lands:
        flown = xy[i0:][t[i0:] <= modelled.shape[0] * model.step_s]
        compared = flown[t[i0:][:flown.shape[0]] <= compare_until_s]
        dev = distance_to_polyline(compared[:, 0], compared[:, 1], modelled)
    else:
        assert landing is not None
        flown = xy[i0:]
        leg = onward_legs([target_xy], landing, model=model, params=params, zones=zones, polygons=polygons)[0]
        mc = min(mc, leg.min_clearance_m if leg is not None else math.inf)
        dev = distance_to_polyline(xy[i0:rtl_end, 0], xy[i0:rtl_end, 1], modelled)
        rest = math.dist((float(xy[-1, 0]), float(xy[-1, 1])), landing.points_xy_m[-1])
        if jump > i0:
            jump_delay = float(fl.t_s[jump] - fl.t_s[i0])
            jyaw = math.atan2(float(fl.vn_m_s[jump]), float(fl.ve_m_s[jump]))
            start = (float(xy[jump, 0]), float(xy[jump, 1]), jyaw)
            onward = fly_onward(start, landing, model=model, start_roll_deg=float(fl.roll_deg[jump]))
            # an about-turn's direction is L1's either way (autoland doc): the nearer of the two is the model's
            variants = [onward, *about_turns(onward, start, landing, MIRROR_TURN_RADII * model.turn_radius_m)]
            near = np.min([distance_to_polyline(xy[jump:, 0], xy[jump:, 1], v) for v in variants if v.shape[0] > 1],
                          axis=0)
            dev = np.concatenate([dev, near])
            modelled = np.vstack([modelled[:max(1, round(jump_delay / model.step_s))], onward])
    c, zone, at = return_clearance(flown, zones, polygons)
    return FailsafeReturn(
        fraction=fraction, kind=fl.kind, trigger_along_m=fl.trigger_along_m,
        rtl_delay_s=float(fl.t_s[i0] - fl.t_s[fl.trigger_index]),
        target=("return path" if params.autoland == RTL_RETURN_PATH else _target_name(k)) + note,
        flown_min_clearance_m=c, flown_zone=zone, flown_at_xy_m=at, kept_margin=c >= margin_m,
        model_min_clearance_m=mc, model_max_deviation_m=float(dev.max()) if dev.size else math.nan,
        model_rms_deviation_m=float(np.sqrt(np.mean(dev ** 2))) if dev.size else math.nan,
        wall_time_s=fl.wall_time_s, rally_stored=len(fl.stored_rally), flown_xy_m=flown, model_xy_m=modelled,
        jump_delay_s=jump_delay, rest_distance_m=rest)


def fly_failsafes(pkg: MissionPackage, fractions: Sequence[float], *, track_xy_m: FloatArray, frame: LocalFrame,
                  home_xy_m: tuple[float, float], rally_xy_m: Sequence[tuple[float, float]], model: TrackingModel,
                  params: ReturnParams, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone], margin_m: float,
                  binary: Path, instances: Sequence[int], speedup: float = 10.0, home_heading_deg: float = 0.0,
                  mission_start_seq: int = 2, kinds: Sequence[str] | None = None,
                  extra_defaults: tuple[str, ...] = (), say: Callable[[str], None] | None = None,
                  landing: LandingSequence | None = None) -> list[FailsafeReturn]:
    """One SITL flight per (fraction, kind) (module doc), scored; in the order of the fractions, rtl before gcs.

    ``track_xy_m`` is the predicted mission (climb-out end to goal): its length is what the fractions are of.
    With ``landing`` (and ``params.autoland`` 1) each return is flown on to the touchdown.
    """
    from gcsplan.asflown.return_path import path_points_of
    from gcsplan.mavlink.landing import MAV_CMD_DO_LAND_START

    land_start = next((it.seq for it in pkg.items if it.command == MAV_CMD_DO_LAND_START), -1)
    path_points = path_points_of(pkg, frame) if params.autoland == RTL_RETURN_PATH else None
    jobs = [(f, "rtl") for f in fractions]
    if kinds is None:
        jobs += [(fractions[0], "gcs")] if fractions else []
    else:
        jobs = [(f, kd) for f in fractions for kd in kinds]
    seg = np.hypot(*np.diff(track_xy_m, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    length_m = float(along[-1])

    def return_time_s(f: float) -> float:
        i = min(int(np.searchsorted(along, f * length_m)), along.shape[0] - 1)
        px, py = float(track_xy_m[i, 0]), float(track_xy_m[i, 1])
        k = rtl_target(px, py, home_xy_m, rally_xy_m, params)
        tx, ty = home_xy_m if k < 0 else rally_xy_m[k]
        r = params.radius_m * model.eas2tas_sq
        d = math.hypot(tx - px, ty - py) + 1.2 * math.pi * model.turn_radius_m + 4.0 * r
        if landing is not None and params.autoland == RTL_RETURN_PATH:  # the rest of the mission and the landing
            d = (1.0 - f) * length_m + landing.length_m + 4.0 * math.pi * model.turn_radius_m
            return 1.5 * d / model.speed_m_s + 90.0
        if landing is not None and params.autoland == RTL_THEN_LAND:  # on to the touchdown (it ends on the disarm)
            first = landing.points_xy_m[0]
            d += math.hypot(first[0] - tx, first[1] - ty) + landing.length_m + 4.0 * math.pi * model.turn_radius_m
            return (1.5 * d + 2.0 * math.pi * r) / model.speed_m_s + 90.0
        return (1.25 * d + 2.0 * math.pi * r) / model.speed_m_s + 30.0

    def one(job: tuple[int, tuple[float, str]]) -> FailsafeReturn:
        n, (f, kd) = job
        fl = fly_failsafe(pkg, binary=binary, instance=instances[n % len(instances)], trigger_along_m=f * length_m,
                          kind=kd, speedup=speedup, home_heading_deg=home_heading_deg, return_time_s=return_time_s(f),
                          mission_start_seq=mission_start_seq, extra_defaults=extra_defaults, progress=say)
        with _SCORING:  # the model's kernels are not entered from two threads at once
            return score_return(fl, f, frame=frame, home_xy_m=home_xy_m, rally_xy_m=rally_xy_m, model=model,
                                params=params, zones=zones, polygons=polygons, margin_m=margin_m, landing=landing,
                                land_start_seq=land_start, mission_xy_m=track_xy_m, path_points=path_points)

    with ThreadPoolExecutor(max_workers=max(1, len(instances))) as pool:
        # each worker takes the jobs of one instance in turn, so two flights never share an instance
        by_instance = [[(n, j) for n, j in enumerate(jobs) if n % len(instances) == k] for k in range(len(instances))]
        futures = [pool.submit(lambda lst: [one(j) for j in lst], lst) for lst in by_instance]
        done = {n: r for fut, lst in zip(futures, by_instance, strict=True)
                for (n, _), r in zip(lst, fut.result(), strict=True)}
    return [done[n] for n in range(len(jobs))]


def failsafe_rows(returns: Sequence[FailsafeReturn], margin_m: float) -> list[tuple[str, str]]:
    """Summary rows for ``gcsplan fly``: one per return."""
    rows = []
    for r in returns:
        kind = "RTL commanded" if r.kind == "rtl" else "GCS link lost"
        rows.append((f"failsafe {r.fraction:g} ({kind})",
                     f"{r.trigger_along_m:.0f} m along, to {r.target} (RTL {r.rtl_delay_s:.1f} s after the trigger): "
                     f"flown min clearance {r.flown_min_clearance_m:.1f} m ({r.flown_zone or '-'}), "
                     f"{'kept' if r.kept_margin else 'MISSED'} the {margin_m:g} m margin; model "
                     f"{r.model_min_clearance_m:.1f} m, flown vs model max {r.model_max_deviation_m:.1f} m "
                     f"(RMS {r.model_rms_deviation_m:.1f} m)"
                     + ("" if math.isnan(r.rest_distance_m) else
                        f"; on through the landing sequence ({r.jump_delay_s:.1f} s after the RTL), came to rest "
                        f"{r.rest_distance_m:.1f} m from the landing point")))
    return rows


def scene_return_params(scene: Any, model: TrackingModel) -> tuple[ReturnParams, LandingSequence | None]:
    """The returns' parameters of a scene and its landing sequence: a mission with a landing returns with
    ``RTL_AUTOLAND 1`` (the flight sets it: :data:`gcsplan.sitl.landing.LANDING_PARAMS`)."""
    landing = landing_sequence_of(scene.package, scene.frame)
    return (ReturnParams(loiter_radius_m=model.wp_loiter_radius_m,
                         autoland=autoland_of(scene.package) if landing is not None else 0), landing)


def _scene_returns(scene: Any) -> tuple[tuple[float, float], list[tuple[float, float]], TrackingModel, FloatArray]:
    """What the returns of a ``gcsplan fly`` scene start from: home and the rally points in the scene's plane, the
    ArduPlane (or PX4) model, and the predicted track up to the goal."""
    from gcsplan.flight.model import default_tracking_model
    from gcsplan.settings import Autopilot

    pkg: MissionPackage = scene.package
    frame: LocalFrame = scene.frame
    hx, hy = frame.to_local(lat_deg=pkg.home_lat_deg, lon_deg=pkg.home_lon_deg)
    rally = []
    for it in pkg.rally:
        rx, ry = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
        rally.append((float(rx), float(ry)))
    px4 = pkg.profile == Autopilot.PX4
    model = default_tracking_model(Autopilot.PX4 if px4 else Autopilot.ARDUPILOT,
                                   min_turn_radius_m=scene.min_turn_radius_m,
                                   cruise_speed_m_s=pkg.cruise_speed_m_s or (14.0 if px4 else 22.0))
    pred = scene.predicted_xy_m
    end = scene.predicted_goal_index if scene.predicted_goal_index >= 0 else pred.shape[0]
    return (float(hx), float(hy)), rally, model, pred[:end]


def scene_failsafes(scene: Any, fractions: Sequence[float], *, binary: Path, instances: Sequence[int],
                    speedup: float = 10.0, extra_defaults: tuple[str, ...] = (), kinds: Sequence[str] | None = None,
                    say: Callable[[str], None] | None = None) -> list[FailsafeReturn]:
    """:func:`fly_failsafes` for a ``gcsplan fly`` scene (:class:`gcsplan.app.fly.FlightScene`)."""
    import tempfile

    from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF
    from gcsplan.sitl.landing import LANDING_PARAMS

    pkg: MissionPackage = scene.package
    home, rally, model, track = _scene_returns(scene)
    params, landing = scene_return_params(scene, model)
    takeoff_seq = next(it.seq for it in pkg.items if it.command == MAV_CMD_NAV_TAKEOFF)
    with tempfile.TemporaryDirectory(prefix="gcsplan-failsafe-") as tmp:
        if landing is not None:  # ArduPlane does not arm with a DO_LAND_START and RTL_AUTOLAND 0
            parm = Path(tmp) / "sitl_landing.parm"
            values = {**LANDING_PARAMS, "RTL_AUTOLAND": float(params.autoland)}
            parm.write_text("".join(f"{k} {v:g}\n" for k, v in values.items()), encoding="utf-8")
            extra_defaults = (*extra_defaults, str(parm))
        return fly_failsafes(pkg, fractions, track_xy_m=track, frame=scene.frame, home_xy_m=home,
                             rally_xy_m=rally, model=model, params=params, zones=scene.zones, polygons=scene.polygons,
                             margin_m=scene.margin_m, binary=binary, instances=instances, speedup=speedup,
                             home_heading_deg=scene.heading_deg, mission_start_seq=takeoff_seq + 1, kinds=kinds,
                             extra_defaults=extra_defaults, say=say, landing=landing)


def fly_and_write(scene: Any, fractions: Sequence[float], binary: Path, instance: int, speedup: float,
                  extra_defaults: tuple[str, ...], out: Path, say: Callable[[str], None], written: list[Path]
                  ) -> tuple[tuple[str, str], ...]:
    """``gcsplan fly --failsafe-at``: the returns flown (:func:`scene_failsafes` on ``instance``), their rows, and
    ``failsafe_returns`` in ``sitl_flight.json`` and the ``## Failsafe returns`` section (with its figure) of
    ``report.md``; nothing without ``fractions``. A PX4 scene flies PX4 SITL (:mod:`gcsplan.app.failsafe_px4`)."""
    import json

    from gcsplan.asflown.rally import returns_with
    from gcsplan.asflown.return_path import path_points_of
    from gcsplan.export.atomic import dumps_json, write_atomic
    from gcsplan.report.returns_section import append_returns_section
    from gcsplan.settings import Autopilot

    px4 = scene.package.profile == Autopilot.PX4
    if not fractions or scene.package.profile not in (Autopilot.ARDUPILOT, Autopilot.PX4):
        return ()
    say(f"failsafe returns at {', '.join(f'{f:g}' for f in fractions)} of the mission: one SITL flight each")
    if px4:  # PX4 SITL (gcsplan.sitl.px4_failsafe), one flight after the other on ``instance``
        returns = px4_scene_failsafes(scene, fractions, binary=binary, instance=instance, speedup=speedup, say=say)
    else:
        returns = scene_failsafes(scene, fractions, binary=binary, instances=[instance], speedup=speedup,
                                  extra_defaults=extra_defaults, say=say)
    path = out / "sitl_flight.json"
    doc = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    doc["failsafe_returns"] = [r.document() for r in returns]
    write_atomic(path, dumps_json(doc))
    home, rally, model, track = _scene_returns(scene)
    params, landing = scene_return_params(scene, model)
    if px4:
        plan = px4_scene_plan(scene, home, rally, model, track)
        landing = None  # PX4's mission landing is a destination of its own (gcsplan.asflown.px4_returns)
    elif params.autoland == RTL_RETURN_PATH:  # the returns of the plan: along the mission
        from gcsplan.asflown.rally import path_plan

        stock = returns_with(track, (), model=model, zones=scene.zones, polygons=scene.polygons,
                             margin_m=scene.margin_m, home_xy_m=home, params=params, landing=landing)
        plan = path_plan(stock, track, path_points_of(scene.package, scene.frame), model=model, zones=scene.zones,
                         polygons=scene.polygons)
    else:
        plan = returns_with(track, rally, model=model, zones=scene.zones, polygons=scene.polygons,
                            margin_m=scene.margin_m, home_xy_m=home, params=params, landing=landing)
    table = [(f"{r.fraction:g}", "RTL commanded" if r.kind == "rtl" else "GCS link lost", f"{r.trigger_along_m:.0f}",
              r.target, f"{r.flown_min_clearance_m:.1f}", r.flown_zone or "-", "kept" if r.kept_margin else "MISSED",
              f"{r.model_min_clearance_m:.1f}", f"{r.model_max_deviation_m:.1f}") for r in returns]
    written += [p for p in append_returns_section(out, plan, frame=scene.frame, model=model, mission_xy_m=track,
                                                  zones=scene.zones, polygons=scene.polygons,
                                                  min_turn_radius_m=scene.min_turn_radius_m, flown=table,
                                                  flown_tracks=[r.flown_xy_m for r in returns], landing=landing,
                                                  path_points=path_points_of(scene.package, scene.frame))
                 if p not in written]
    return tuple(failsafe_rows(returns, scene.margin_m))


# --- PX4 (issue 19, part 4 for PX4): gcsplan.sitl.px4_failsafe flies, gcsplan.asflown.px4_returns models ---------

def _px4_rally_altitude_m(scene: Any) -> float:
    pkg: MissionPackage = scene.package
    return float(pkg.rally[0].z) if pkg.rally else 0.0


def _px4_mission_altitude_m(scene: Any) -> float:
    from gcsplan.mavlink.definitions import MAV_CMD_NAV_WAYPOINT

    pkg: MissionPackage = scene.package
    return next((float(it.z) for it in pkg.items if it.command == MAV_CMD_NAV_WAYPOINT), 100.0)


def px4_scene_plan(scene: Any, home: tuple[float, float], rally: Sequence[tuple[float, float]],
                   model: TrackingModel, track: FloatArray) -> Any:
    """The modelled PX4 returns of a scene with its own rally points (:func:`gcsplan.asflown.rally.returns_with`)."""
    from gcsplan.asflown.px4_returns import px4_return_params, px4_rule
    from gcsplan.asflown.rally import returns_with
    from gcsplan.export.rally import mission_landing_path

    params = px4_return_params(mission_altitude_m=_px4_mission_altitude_m(scene),
                               rally_altitude_m=_px4_rally_altitude_m(scene), model=model)
    return returns_with(track, rally, model=model, zones=scene.zones, polygons=scene.polygons, margin_m=scene.margin_m,
                        home_xy_m=home, params=params, rule=px4_rule(mission_landing_path(scene.package, scene.frame)))


def _geofence_s(fl: FailsafeFlight) -> float:
    """Seconds after the RTL at which PX4's geofence took over (its STATUSTEXT), inf when it did not."""
    t_rtl = float(fl.t_s[fl.rtl_index])
    for text in fl.statustext:
        head, _, body = text.partition(" s: ")
        if "geofence" in body.lower():
            try:
                t = float(head)
            except ValueError:
                continue
            if t >= t_rtl:
                return t - t_rtl
    return math.inf


def score_px4_return(got: Any, fraction: float, *, scene: Any, home_xy_m: tuple[float, float],
                     rally_xy_m: Sequence[tuple[float, float]], model: TrackingModel) -> FailsafeReturn:
    """:func:`score_return` of a :class:`gcsplan.sitl.px4_failsafe.Px4FailsafeFlight` with PX4's Return: the
    parameters the vehicle reported and its altitude at the RTL; the model is compared until PX4's geofence
    (Hold) took over."""
    from dataclasses import replace

    from gcsplan.asflown.px4_returns import MISSION_LAND, px4_return_params, px4_rtl_target, simulate_px4_return
    from gcsplan.export.rally import mission_landing_path
    from gcsplan.sitl.px4_failsafe import PX4_HOLD_MODE

    fl: FailsafeFlight = got.flight
    alt_m: FloatArray = got.alt_m

    i0 = fl.rtl_index
    if i0 < 0:
        raise ValueError(f"failsafe {fl.kind} at {fl.trigger_along_m:.0f} m: PX4 never reported AUTO.RTL")
    ralt = _px4_rally_altitude_m(scene)
    params = px4_return_params(fl.params, mission_altitude_m=float(alt_m[i0]), rally_altitude_m=ralt, model=model)
    params = replace(params, flown_altitude_m=float(alt_m[i0]))
    path = mission_landing_path(scene.package, scene.frame)
    land = path[-1] if path else None

    def target_of(x: float, y: float) -> int:
        return px4_rtl_target(x, y, home_xy_m, rally_xy_m, params, land)

    def simulate(st: MissionState, k: int) -> FloatArray:
        if k == MISSION_LAND and land is not None:
            return simulate_px4_return(st, land, model, params, landing_path_xy_m=path)
        tgt = rally_xy_m[k] if k >= 0 else home_xy_m
        return simulate_px4_return(st, tgt, model, params, destination_alt_m=ralt if k >= 0 else 0.0)

    gf = min(_geofence_s(fl), got.first_after_rtl(PX4_HOLD_MODE))
    out = score_return(fl, fraction, frame=scene.frame, home_xy_m=home_xy_m, rally_xy_m=rally_xy_m, model=model,
                       params=params, zones=scene.zones, polygons=scene.polygons, margin_m=scene.margin_m,
                       target_of=target_of, simulate=simulate, compare_until_s=gf,
                       more_targets=((MISSION_LAND, land),) if land is not None else ())
    if math.isfinite(gf):
        out = replace(out, target=f"{out.target} (geofence Hold {gf:.0f} s after the RTL; model compared before)")
    return out


def px4_scene_failsafes(scene: Any, fractions: Sequence[float], *, binary: Path, instance: int,
                        speedup: float = 10.0, kinds: Sequence[str] | None = None,
                        say: Callable[[str], None] | None = None) -> list[FailsafeReturn]:
    """:func:`scene_failsafes` for a PX4 scene: one PX4 SITL flight per (fraction, kind), one after the other
    (two mavsdk uploads in one process at once crash its binding), scored by :func:`score_px4_return`."""
    from gcsplan.errors import UploadError, VehicleRejectedError
    from gcsplan.sitl.process import SitlError
    from gcsplan.sitl.px4_failsafe import fly_px4_failsafe

    home, rally, model, track = _scene_returns(scene)
    jobs = [(f, "rtl") for f in fractions] + ([(fractions[0], "gcs")] if fractions and kinds is None else [])
    if kinds is not None:
        jobs = [(f, kd) for f in fractions for kd in kinds]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
    out = []
    for f, kd in jobs:
        i = min(int(np.searchsorted(along, f * along[-1])), along.shape[0] - 1)
        far = max(math.dist(track[i], p) for p in [home, *rally])
        return_time_s = (1.25 * far + 2.0 * math.pi * 2.0 * model.wp_loiter_radius_m) / model.speed_m_s + 90.0
        for attempt in (1, 2):  # a transfer that broke off on a loaded machine (PX4 times out in simulated time)
            try:
                got = fly_px4_failsafe(scene.package, binary=binary, instance=instance, trigger_along_m=f * along[-1],
                                       kind=kd, speedup=min(speedup, 10.0), return_time_s=return_time_s,
                                       mission_start_seq=1, progress=say)
                break
            except (UploadError, SitlError) as exc:
                if attempt == 2 or isinstance(exc, VehicleRejectedError):
                    raise
                (say or (lambda _t: None))(f"failsafe {kd} at {f:g}: the flight broke off ({str(exc)[:160]}); "
                                           "flying it again")
        out.append(score_px4_return(got, f, scene=scene, home_xy_m=home, rally_xy_m=rally, model=model))
    return out
