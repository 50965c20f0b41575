"""The vehicle a mission was built and checked for (``vehicle`` in trajectory.json, ``gcsplan.vehicle`` in .plan).

A :class:`VehicleRecord` holds the autopilot parameters (ArduPilot or PX4 names) the as-flown check used, the
whole simulated vehicle (:class:`~gcsplan.flight.model.TrackingModel` fields), where the simulated flight starts
in the plan's local frame, and the clearance it kept. ``gcsplan upload`` reads the same parameters from the
vehicle and, when they differ by more than :data:`RELATIVE_TOLERANCE`, flies the stored mission again with the
vehicle's values (:mod:`gcsplan.upload.vehicle_check`; docs/export.md "The vehicle the mission was built for").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from gcsplan.errors import MissionFileError, show_value
from gcsplan.flight.model import PX4_PARAMETERS, TrackingModel
from gcsplan.flight.record import SITL_PARAMETERS
from gcsplan.settings import Autopilot

#: a vehicle parameter matches the record when within 2 % of it (float32 storage, rounding in ground stations)
RELATIVE_TOLERANCE = 0.02
#: ... or within this much of it (parameters recorded as 0, e.g. NAVL1_XTRACK_I 0)
ABSOLUTE_TOLERANCE = 1e-6
#: the parameter of the cruise airspeed (the model's speed scales with it)
CRUISE_PARAMETER = {Autopilot.ARDUPILOT: "AIRSPEED_CRUISE", Autopilot.PX4: "FW_AIRSPD_TRIM"}


def parameter_fields(profile: str) -> dict[str, str]:
    """Autopilot parameter name -> TrackingModel field for ``profile`` (empty for ``generic``)."""
    if profile == Autopilot.ARDUPILOT:
        return dict(SITL_PARAMETERS)
    if profile == Autopilot.PX4:
        return dict(PX4_PARAMETERS)
    return {}


def _r(x: float) -> float:
    v = round(float(x), 9)
    return 0.0 if v == 0.0 else v


def within_tolerance(recorded: float, actual: float) -> bool:
    """True when ``actual`` is within :data:`RELATIVE_TOLERANCE` (or :data:`ABSOLUTE_TOLERANCE`) of ``recorded``."""
    return abs(actual - recorded) <= max(RELATIVE_TOLERANCE * abs(recorded), ABSOLUTE_TOLERANCE)


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleRecord:
    """The vehicle parameters a mission was built and checked with."""

    profile: str
    parameters: dict[str, float]
    model: dict[str, Any]
    origin_lat_deg: float
    origin_lon_deg: float
    earth_radius_m: float
    start_xy_yaw: tuple[float, float, float]
    safety_margin_m: float
    asflown_buffer_m: float
    min_clearance_m: float
    loiter_turns: float = 1.0
    source: str = field(default="", compare=False)

    @property
    def required_clearance_m(self) -> float:
        """What the as-flown check keeps: the safety margin plus the as-flown buffer."""
        return self.safety_margin_m + self.asflown_buffer_m

    def tracking_model(self) -> TrackingModel:
        """The simulated vehicle the mission was checked with."""
        return TrackingModel(**self.model)

    def model_with(self, values: Mapping[str, float]) -> TrackingModel:
        """The recorded vehicle with the autopilot parameters ``values`` (names of :attr:`profile`) instead."""
        base = self.tracking_model()
        names = parameter_fields(self.profile)
        changes: dict[str, Any] = {names[k]: float(v) for k, v in values.items() if k in names}
        cruise = CRUISE_PARAMETER.get(Autopilot(self.profile)) if self.profile in CRUISE_PARAMETER else None
        if cruise is not None and cruise in values and self.parameters.get(cruise, 0.0) > 0:
            changes["speed_m_s"] = base.speed_m_s * float(values[cruise]) / self.parameters[cruise]
        return dataclasses.replace(base, **changes)

    def as_json(self) -> dict[str, Any]:
        """The JSON object (sorted, rounded: the same mission gives the same bytes)."""
        model = {k: (_r(v) if isinstance(v, float) else (str(v) if k == "rule" else v))
                 for k, v in sorted(self.model.items())}
        return {
            "profile": self.profile,
            "parameters": {k: _r(v) for k, v in sorted(self.parameters.items())},
            "check": {"safety_margin_m": _r(self.safety_margin_m), "asflown_buffer_m": _r(self.asflown_buffer_m),
                      "min_clearance_m": _r(self.min_clearance_m) if math.isfinite(self.min_clearance_m) else None,
                      "loiter_turns": _r(self.loiter_turns)},
            "frame": {"origin_lat_deg": self.origin_lat_deg, "origin_lon_deg": self.origin_lon_deg,
                      "earth_radius_m": self.earth_radius_m},
            "start": {"x_m": _r(self.start_xy_yaw[0]), "y_m": _r(self.start_xy_yaw[1]),
                      "yaw_rad": _r(self.start_xy_yaw[2])},
            "model": model,
        }


def vehicle_record(*, model: TrackingModel, profile: str, cruise_speed_m_s: float, origin_lat_deg: float,
                   origin_lon_deg: float, earth_radius_m: float, track_xy_m: Any, safety_margin_m: float,
                   asflown_buffer_m: float, min_clearance_m: float) -> VehicleRecord:
    """The record of a mission checked with ``model`` whose simulated flight is ``track_xy_m`` (N × 2)."""
    params = {name: float(getattr(model, f)) for name, f in parameter_fields(profile).items()}
    cruise = CRUISE_PARAMETER.get(Autopilot(profile)) if profile in CRUISE_PARAMETER else None
    if cruise is not None:
        params[cruise] = float(cruise_speed_m_s)
    # the simulated flight starts one step before its first track point (the track holds the positions after
    # each step); the first step is straight, so start and course follow from the first two points
    (xa, ya), (xb, yb) = (float(v) for v in track_xy_m[0]), (float(v) for v in track_xy_m[1])
    x0, y0, yaw = 2.0 * xa - xb, 2.0 * ya - yb, math.atan2(yb - ya, xb - xa)
    fields_ = {f.name: getattr(model, f.name) for f in dataclasses.fields(model)}
    return VehicleRecord(
        profile=str(profile), parameters=params, model=fields_, origin_lat_deg=origin_lat_deg,
        origin_lon_deg=origin_lon_deg, earth_radius_m=earth_radius_m, start_xy_yaw=(x0, y0, yaw),
        safety_margin_m=safety_margin_m, asflown_buffer_m=asflown_buffer_m, min_clearance_m=min_clearance_m,
    )


def _num(obj: Mapping[str, Any], key: str, where: str, source: str) -> float:
    v = obj.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise MissionFileError(f"{source}: {where}.{key} must be a finite number, got {show_value(v)}")
    return float(v)


def _obj(obj: Mapping[str, Any], key: str, where: str, source: str) -> Mapping[str, Any]:
    v = obj.get(key)
    if not isinstance(v, Mapping):
        raise MissionFileError(f"{source}: {where}.{key} must be an object, got {show_value(v)}")
    return v


def parse_vehicle_record(obj: object, source: str, where: str = "vehicle") -> VehicleRecord:
    """Read a record written by :meth:`VehicleRecord.as_json`; :class:`MissionFileError` names the field."""
    if not isinstance(obj, Mapping):
        raise MissionFileError(f"{source}: {where} must be an object, got {show_value(obj)}")
    profile = obj.get("profile")
    if profile not in [a.value for a in Autopilot]:
        raise MissionFileError(f"{source}: {where}.profile must be ardupilot, px4 or generic, "
                               f"got {show_value(profile)}")
    params = _obj(obj, "parameters", where, source)
    check, frame, start = (_obj(obj, k, where, source) for k in ("check", "frame", "start"))
    model = dict(_obj(obj, "model", where, source))
    known = {f.name for f in dataclasses.fields(TrackingModel)}
    unknown = sorted(set(model) - known)
    if unknown:
        raise MissionFileError(f"{source}: {where}.model has unknown field(s) {', '.join(unknown)}; expected "
                               "TrackingModel fields")
    try:
        TrackingModel(**model)
    except (TypeError, ValueError) as exc:
        raise MissionFileError(f"{source}: {where}.model: {exc}") from None
    return VehicleRecord(
        profile=str(profile), parameters={str(k): _num(params, k, f"{where}.parameters", source) for k in params},
        model=model, origin_lat_deg=_num(frame, "origin_lat_deg", f"{where}.frame", source),
        origin_lon_deg=_num(frame, "origin_lon_deg", f"{where}.frame", source),
        earth_radius_m=_num(frame, "earth_radius_m", f"{where}.frame", source),
        start_xy_yaw=(_num(start, "x_m", f"{where}.start", source), _num(start, "y_m", f"{where}.start", source),
                      _num(start, "yaw_rad", f"{where}.start", source)),
        safety_margin_m=_num(check, "safety_margin_m", f"{where}.check", source),
        asflown_buffer_m=_num(check, "asflown_buffer_m", f"{where}.check", source),
        min_clearance_m=(math.inf if check.get("min_clearance_m", 0.0) is None  # null: no zone to clear
                         else _num(check, "min_clearance_m", f"{where}.check", source)),
        loiter_turns=_num(check, "loiter_turns", f"{where}.check", source), source=source,
    )


def built_record(built: Any, result: Any) -> VehicleRecord:
    """The record of a :class:`~gcsplan.asflown.build.BuiltMission` built from the plan ``result``."""
    m, f = result.mission, result.frame
    flight = built.report.flight
    return vehicle_record(
        model=built.model, profile=str(built.profile.name), cruise_speed_m_s=m.aircraft.cruise_speed_m_s,
        origin_lat_deg=f.origin_lat_deg, origin_lon_deg=f.origin_lon_deg, earth_radius_m=f.earth_radius_m,
        track_xy_m=flight.track_xy_m, safety_margin_m=m.safety_margin_m, asflown_buffer_m=built.buffer_m,
        min_clearance_m=flight.min_clearance_m,
    )
