"""Before an upload: does the vehicle have the parameters the mission was built for, and if not, is it still safe?

:func:`check_vehicle` (the pre-upload hook of :func:`gcsplan.upload.session.upload_package`) reads the
recorded parameters from the vehicle (:mod:`gcsplan.upload.vehicle_params`). When some differ beyond the
tolerance, :func:`recheck` flies the mission as stored (:func:`gcsplan.flight.record.simulate_mission`) with the
recorded vehicle and with the vehicle's values and measures both flights' clearance to the package's fence
(circles and polygons). The vehicle's flight must keep the safety margin plus the as-flown buffer (or, when the
recorded flight measured this way keeps less, no less than it): then the upload goes on with a note, else
:class:`VehicleTuningError` refuses it before anything is sent.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.asflown.vehicle_record import VehicleRecord, parse_vehicle_record
from gcsplan.errors import MissionFileError, UploadError, show_value
from gcsplan.flight.model import TrackingModel
from gcsplan.flight.record import min_clearance, simulate_mission
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
from gcsplan.mavlink.items import MissionPackage
from gcsplan.upload.report import STATE_UNCHANGED
from gcsplan.upload.vehicle_params import ParameterDifference, differences, parameter_names, read_parameters

#: clearances within this of the required one count as kept (the simulation's rounding)
CLEARANCE_SLACK_M = 1e-6


class VehicleTuningError(UploadError):
    """The vehicle's parameters would fly the mission into the margin; nothing was sent."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Recheck:
    """The stored mission flown with the recorded vehicle and with the vehicle's parameters."""

    differences: tuple[ParameterDifference, ...]
    recorded_clearance_m: float
    vehicle_clearance_m: float
    required_clearance_m: float

    @property
    def safe(self) -> bool:
        """True when the vehicle's flight keeps the required clearance."""
        return self.vehicle_clearance_m >= self.required_clearance_m - CLEARANCE_SLACK_M

    def names(self) -> str:
        """``NAVL1_PERIOD 25 on the vehicle, 15 in the mission; ...``."""
        return "; ".join(d.describe() for d in self.differences)


def _fence_zones(pkg: MissionPackage, frame: LocalFrame) -> tuple[np.ndarray[Any, Any], list[np.ndarray[Any, Any]]]:
    circles: list[tuple[float, float, float]] = []
    polygons: list[np.ndarray[Any, Any]] = []
    vertices: list[tuple[float, float]] = []
    for it in pkg.fence:
        x, y = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
        if it.command == MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
            circles.append((float(x), float(y), float(it.param1)))
        elif it.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION:
            vertices.append((float(x), float(y)))
            if len(vertices) == max(3, int(it.param1)):
                polygons.append(np.asarray(vertices, dtype=np.float64))
                vertices = []
    return np.asarray(circles, dtype=np.float64).reshape(-1, 3), polygons


def _polygon_clearance(xy: np.ndarray[Any, Any], poly: np.ndarray[Any, Any]) -> float:
    """Smallest distance of the points to the polygon's boundary, negative inside."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    best = np.full(xy.shape[0], np.inf)
    inside = np.zeros(xy.shape[0], dtype=bool)
    for (ax, ay), (dx, dy) in zip(a, d, strict=True):
        t = np.clip(((xy[:, 0] - ax) * dx + (xy[:, 1] - ay) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.hypot(xy[:, 0] - ax - t * dx, xy[:, 1] - ay - t * dy))
        crosses = (ay > xy[:, 1]) != (ay + dy > xy[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = ax + (xy[:, 1] - ay) * dx / dy
        inside ^= crosses & (xy[:, 0] < x_at)
    return float(np.min(np.where(inside, -best, best)))


def flown_clearance_m(pkg: MissionPackage, record: VehicleRecord, model: TrackingModel) -> float:
    """The minimum clearance to the package's fence of the stored mission flown by ``model`` (inf without fence)."""
    frame = LocalFrame(origin_lat_deg=record.origin_lat_deg, origin_lon_deg=record.origin_lon_deg,
                       earth_radius_m=record.earth_radius_m)
    flight = simulate_mission(pkg, start_xy_yaw=record.start_xy_yaw, vehicle=model, frame=frame,
                              loiter_turns=record.loiter_turns)
    xy = np.asarray(flight.track_xy_m, dtype=np.float64)
    circles, polygons = _fence_zones(pkg, frame)
    values = [min_clearance(xy[:, 0].copy(), xy[:, 1].copy(), circles)] if circles.shape[0] else []
    values += [_polygon_clearance(xy, p) for p in polygons]
    return min(values, default=math.inf)


def recheck(pkg: MissionPackage, record: VehicleRecord, vehicle: Mapping[str, float]) -> Recheck:
    """Fly the stored mission with the recorded vehicle and with the vehicle's parameter values."""
    diffs = differences(record.parameters, vehicle)
    recorded = flown_clearance_m(pkg, record, record.tracking_model())
    actual = flown_clearance_m(pkg, record, record.model_with({d.name: d.vehicle for d in diffs}))
    return Recheck(differences=diffs, recorded_clearance_m=recorded, vehicle_clearance_m=actual,
                   required_clearance_m=min(record.required_clearance_m, recorded))


def replan_command(url: str) -> str:
    """The command that re-plans the mission for the vehicle on ``url``."""
    return f"gcsplan plan MISSION.yaml --vehicle-from {url}"


def verdict(check: Recheck, url: str) -> str:
    """The note of a safe re-check; raises :class:`VehicleTuningError` (one line) for an unsafe one."""
    text = (f"the vehicle's parameters differ from the mission's ({check.names()}): simulated clearance "
            f"{check.vehicle_clearance_m:.2f} m with the vehicle's, {check.recorded_clearance_m:.2f} m with the "
            f"mission's (required {check.required_clearance_m:.2f} m)")
    if check.safe:
        return text + "; still safe, uploaded"
    raise VehicleTuningError(f"{text}; refused (nothing was sent); re-plan for this vehicle: {replan_command(url)}",
                             STATE_UNCHANGED)


async def check_vehicle(system: Any, pkg: MissionPackage, record: VehicleRecord, url: str) -> list[str]:
    """The pre-upload hook: notes for the upload report; raises :class:`VehicleTuningError` when unsafe."""
    if record.profile != pkg.profile:
        return [f"the mission's vehicle record is for {record.profile}, the package for {pkg.profile}; "
                "vehicle parameters not compared"]
    names = parameter_names(record.profile)
    if not names:
        return []
    return vehicle_notes(pkg, record, names, await read_parameters(system, names), url)


def vehicle_notes(pkg: MissionPackage, record: VehicleRecord, names: Sequence[str], values: Mapping[str, float],
                  url: str) -> list[str]:
    """The notes of the pre-upload check for the parameter ``values`` read from the vehicle (any link).

    Raises :class:`VehicleTuningError` when the vehicle's values would fly the mission into the margin.
    """
    if not values:
        return [f"the vehicle reported none of {', '.join(names)}; vehicle parameters not compared"]
    check = recheck(pkg, record, values)
    if not check.differences:
        missing = sorted(set(names) - set(values))
        return [f"vehicle parameters not reported: {', '.join(missing)}"] if missing else []
    return [verdict(check, url)]


def record_of_file(path: str | Path) -> VehicleRecord | None:
    """The vehicle record of a ``mission.plan`` (``gcsplan.vehicle``) or, for a ``.waypoints``, of the
    ``trajectory.json`` beside it (``vehicle``); None when there is none."""
    p = Path(path)
    where = "gcsplan.vehicle" if p.suffix.lower() == ".plan" else "vehicle"
    src = p if p.suffix.lower() == ".plan" else p.with_name("trajectory.json")
    try:
        doc = json.loads(src.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict):
        return None
    if where == "gcsplan.vehicle":
        extra = doc.get("gcsplan")
        if extra is not None and not isinstance(extra, dict):
            raise MissionFileError(f"{src}: gcsplan must be an object, got {show_value(extra)}")
        obj = (extra or {}).get("vehicle")
    else:
        obj = doc.get("vehicle")
    if obj is None:
        return None
    return parse_vehicle_record(obj, str(src), where)

