"""Recorded ArduPlane SITL flights (``gcsplan.sitlflight/1`` files) and their comparison with the model.

A record holds the mission items as sent and as read back from the vehicle, the firmware parameters it
reported, home, and the flown track (time, position, velocity, roll, MISSION_CURRENT). :func:`load_record`
reads one into the local plane (AEQD at ``origin_lat_lon_deg``); :func:`replay` flies the read-back items
with a :class:`~gcsplan.flight.model.TrackingModel` from the recorded state at the *join* (the first
planned waypoint reached, i.e. after take-off and climb), and :func:`compare` gives the flown-vs-simulated
track distance and both minimum clearances. ``tests/test_tracking_model.py`` and
``tools/calibrate_tracking.py`` use it. :func:`simulate_mission` predicts the flight of an exported
mission (a :class:`~gcsplan.mavlink.items.MissionPackage`) or of local waypoints.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.errors import MissionFileError, show_value
from gcsplan.flight.model import (
    PX4_PARAMETERS,
    FlownLoiter,
    FlownWaypoint,
    SimulatedFlight,
    TrackingModel,
    px4_model,
    simulate,
)
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import MissionPackage
from gcsplan.settings import Autopilot
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import clearances

FORMAT = "gcsplan.sitlflight/1"
#: firmware parameter name -> TrackingModel field
SITL_PARAMETERS = {
    "NAVL1_PERIOD": "l1_period_s", "NAVL1_DAMPING": "l1_damping", "NAVL1_XTRACK_I": "l1_xtrack_i",
    "WP_RADIUS": "wp_radius_m", "WP_LOITER_RAD": "wp_loiter_radius_m", "ROLL_LIMIT_DEG": "roll_limit_deg",
    "RLL2SRV_TCONST": "roll_time_constant_s", "RLL2SRV_RMAX": "roll_rate_max_deg_s",
}
#: the simulated track is compared every this many steps (0.1 s: chord error < 5 mm on a 150 m turn)
SIM_DECIMATION = 5
#: items before the mission proper: home, NAV_TAKEOFF (PX4: NAV_TAKEOFF only)
FIRST_MISSION_ITEM = 2
PX4_FIRST_MISSION_ITEM = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightRecord:
    """One recorded flight in the local plane (east/north metres)."""

    name: str
    frame: LocalFrame
    params: dict[str, float]
    waypoints: tuple[FlownWaypoint, ...]
    loiter: FlownLoiter | None
    t_s: FloatArray = field(repr=False)
    x_m: FloatArray = field(repr=False)
    y_m: FloatArray = field(repr=False)
    vx_m_s: FloatArray = field(repr=False)
    vy_m_s: FloatArray = field(repr=False)
    roll_deg: FloatArray = field(repr=False)
    mission_current: FloatArray = field(repr=False)
    zones: FloatArray = field(repr=False)  # (N, 3) east, north, radius
    margin_m: float
    raw: dict[str, Any] = field(repr=False, compare=False)
    autopilot: Autopilot = Autopilot.ARDUPILOT

    @property
    def first_mission_item(self) -> int:
        """The mission item of the first planned waypoint (after home and NAV_TAKEOFF; PX4: NAV_TAKEOFF)."""
        return PX4_FIRST_MISSION_ITEM if self.autopilot == Autopilot.PX4 else FIRST_MISSION_ITEM

    @property
    def join_index(self) -> int:
        """The first sample flying to the second planned waypoint (the first one has been reached)."""
        k = np.nonzero(self.mission_current >= self.first_mission_item + 1)[0]
        return int(k[0]) if k.size else 0

    def model(self, base: TrackingModel | None = None) -> TrackingModel:
        """``base`` (default: the calibrated defaults of the record's autopilot) with the firmware parameters the
        vehicle reported."""
        px4 = self.autopilot == Autopilot.PX4
        default = px4_model() if px4 else TrackingModel()
        b = base if base is not None else default
        names = PX4_PARAMETERS if px4 else SITL_PARAMETERS
        vals: dict[str, Any] = {f: float(self.params[p]) for p, f in names.items() if p in self.params}
        return replace(b, **vals)


def _field(obj: object, key: str, where: str, kind: type | tuple[type, ...], expected: str, source: str) -> Any:
    """``obj[key]``, which must be a ``kind``; :class:`MissionFileError` ``"FILE: where.key must be ..., got ..."``."""
    value = obj.get(key) if isinstance(obj, dict) else None
    if not isinstance(value, kind) or isinstance(value, bool):
        raise MissionFileError(f"{source}: {where}{key} must be {expected}, got {show_value(value)}")
    return value


def _numbers(obj: object, key: str, where: str, source: str, length: int | None = None) -> list[float]:
    """``obj[key]``: a list of numbers (of ``length`` when given)."""
    values = _field(obj, key, where, list, "a list of numbers", source)
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in values) or (
            length is not None and len(values) != length):
        size = f"{length} " if length is not None else ""
        raise MissionFileError(f"{source}: {where}{key} must be a list of {size}numbers, got "
                               f"{values if len(values) <= 4 else show_value(values)}")
    return [float(v) for v in values]


def load_record(path: Path | str) -> FlightRecord:
    """Read a ``gcsplan.sitlflight/1`` file.

    Raises
    ------
    MissionFileError
        When the file cannot be read or a field is missing or of the wrong type (naming the file and the field).
    """
    source = str(path)
    try:
        raw = json.loads(Path(path).read_text(encoding="utf-8"))
    except RecursionError:
        raise MissionFileError(f"{source}: not a readable {FORMAT} file: it is nested too deeply") from None
    except (OSError, ValueError) as exc:
        raise MissionFileError(f"{source}: not a readable {FORMAT} file: {' '.join(str(exc).split())}") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise MissionFileError(f"{source}: format must be {FORMAT!r}, got "
                               f"{show_value(raw.get('format') if isinstance(raw, dict) else raw)}")
    lat0, lon0 = _numbers(raw, "origin_lat_lon_deg", "", source, 2)
    frame = LocalFrame(lat0, lon0)
    autopilot = raw.get("autopilot", "ardupilot")
    if autopilot not in (Autopilot.ARDUPILOT, Autopilot.PX4):
        raise MissionFileError(f"{source}: autopilot must be 'ardupilot' or 'px4', got {show_value(autopilot)}")
    first = PX4_FIRST_MISSION_ITEM if autopilot == Autopilot.PX4 else FIRST_MISSION_ITEM
    wps: list[FlownWaypoint] = []
    loiter: FlownLoiter | None = None
    for i, it in enumerate(_field(raw, "items_readback", "", list, "a list", source)):
        if i < first:
            continue
        where = f"items_readback[{i}]."
        cmd = _field(it, "command", where, int, "a MAV_CMD number", source)
        vals = {k: float(_field(it, k, where, (int, float), "a number", source)) for k in ("lat", "lon", "param2",
                                                                                          "param3")}
        x, y = frame.to_local(lat_deg=vals["lat"], lon_deg=vals["lon"])
        if cmd == MAV_CMD_NAV_WAYPOINT:
            wps.append(FlownWaypoint(x_m=float(x), y_m=float(y), acceptance_m=vals["param2"]))
        elif cmd == MAV_CMD_NAV_LOITER_UNLIM:
            r = abs(vals["param3"])
            loiter = FlownLoiter(x_m=float(x), y_m=float(y), radius_m=r, planned_radius_m=r, ccw=vals["param3"] < 0)
    tr = _field(raw, "track", "", dict, "a mapping", source)
    cols = {k: np.array(_numbers(tr, k, "track.", source), dtype=np.float64)
            for k in ("t", "lat", "lon", "ve", "vn", "roll_deg", "mc")}
    if len({c.size for c in cols.values()}) != 1:
        raise MissionFileError(f"{source}: track.t, lat, lon, ve, vn, roll_deg and mc must have one length, got "
                               + ", ".join(str(c.size) for c in cols.values()))
    tx, ty = frame.to_local(lat_deg=cols["lat"], lon_deg=cols["lon"])
    zones: list[tuple[float, float, float]] = []
    margin = 0.0
    meta = raw.get("meta", {})
    mission = meta.get("mission_yaml") if isinstance(meta, dict) else None
    if mission:
        if not isinstance(mission, dict):
            raise MissionFileError(f"{source}: meta.mission_yaml must be a mapping, got {show_value(mission)}")
        zs = mission.get("no_fly_zones", [])
        if not isinstance(zs, list):
            raise MissionFileError(f"{source}: meta.mission_yaml.no_fly_zones must be a list, got {show_value(zs)}")
        for j, z in enumerate(zs):
            where = f"meta.mission_yaml.no_fly_zones[{j}]."
            zlat, zlon, zr = (float(_field(z, k, where, (int, float), "a number", source))
                              for k in ("lat_deg", "lon_deg", "radius_m"))
            zx, zy = frame.to_local(lat_deg=zlat, lon_deg=zlon)
            zones.append((float(zx), float(zy), zr))
        margin = float(_field(mission, "safety_margin_m", "meta.mission_yaml.", (int, float), "a number", source)
                       if "safety_margin_m" in mission else 0.0)
    params = _field(raw, "params", "", dict, "a mapping of numbers", source)
    return FlightRecord(
        name=str(_field(raw, "name", "", str, "a string", source)), frame=frame,
        params={str(k): float(_field(params, k, "params.", (int, float), "a number", source)) for k in params},
        waypoints=tuple(wps), loiter=loiter, t_s=cols["t"], x_m=tx, y_m=ty, vx_m_s=cols["ve"], vy_m_s=cols["vn"],
        roll_deg=cols["roll_deg"], mission_current=cols["mc"],
        zones=np.array(zones, dtype=np.float64).reshape(-1, 3), margin_m=margin, raw=raw,
        autopilot=Autopilot(autopilot),
    )


def replay(rec: FlightRecord, model: TrackingModel) -> SimulatedFlight:
    """Fly the read-back items with ``model`` from the recorded state at the join, as long as the record."""
    k = rec.join_index
    active = int(rec.mission_current[k]) - rec.first_mission_item
    prev = rec.waypoints[active - 1]
    yaw = math.atan2(float(rec.vy_m_s[k]), float(rec.vx_m_s[k]))
    return simulate(list(rec.waypoints[active:]), start_xy_yaw=(float(rec.x_m[k]), float(rec.y_m[k]), yaw),
                    model=model, loiter=rec.loiter, path_length_m=0.0, loiter_turns=1e9,
                    duration_s=float(rec.t_s[-1] - rec.t_s[k]), prev_xy_m=(prev.x_m, prev.y_m),
                    start_roll_deg=float(rec.roll_deg[k]))


def distance_to_polyline(px: FloatArray, py: FloatArray, line: FloatArray, chunk: int = 256) -> FloatArray:
    """Distance of each point to the polyline ``line`` (M, 2) (exact, over all its segments)."""
    ax, ay = line[:-1, 0], line[:-1, 1]
    ux, uy = line[1:, 0] - ax, line[1:, 1] - ay
    ll = np.maximum(ux * ux + uy * uy, 1e-12)
    out = np.empty(px.shape[0])
    for i in range(0, px.shape[0], chunk):
        x = px[i:i + chunk, None]
        y = py[i:i + chunk, None]
        t = np.clip(((x - ax) * ux + (y - ay) * uy) / ll, 0.0, 1.0)
        out[i:i + chunk] = np.hypot(x - ax - t * ux, y - ay - t * uy).min(axis=1)
    return out


def min_clearance(x: FloatArray, y: FloatArray, zones: FloatArray) -> float:
    """Smallest distance of the points to a zone boundary (negative inside); inf without zones."""
    return clearances(x, y, zones)[0]


@dataclass(frozen=True, slots=True, kw_only=True)
class Comparison:
    """Flown vs simulated after the join: track distance (RMS, max) and the minimum clearances."""

    rms_m: float
    max_m: float
    flown_min_clearance_m: float
    simulated_min_clearance_m: float

    @property
    def clearance_error_m(self) -> float:
        """Simulated minus flown minimum clearance."""
        return self.simulated_min_clearance_m - self.flown_min_clearance_m


def compare(rec: FlightRecord, model: TrackingModel) -> Comparison:
    """Replay the record with ``model`` and compare (distance of each flown point to the simulated track)."""
    sim = replay(rec, model)
    k = rec.join_index
    fx, fy = rec.x_m[k:], rec.y_m[k:]
    d = distance_to_polyline(fx, fy, sim.track_xy_m[::SIM_DECIMATION])
    return Comparison(
        rms_m=float(np.sqrt(np.mean(d * d))), max_m=float(d.max()),
        flown_min_clearance_m=min_clearance(fx, fy, rec.zones),
        simulated_min_clearance_m=min_clearance(sim.track_xy_m[:, 0], sim.track_xy_m[:, 1], rec.zones),
    )


def simulate_mission(
    mission: MissionPackage | Sequence[FlownWaypoint],
    *,
    start_xy_yaw: tuple[float, float, float],
    vehicle: TrackingModel,
    frame: LocalFrame | None = None,
    loiter: FlownLoiter | None = None,
    loiter_turns: float = 1.0,
) -> SimulatedFlight:
    """Predict the flight of a mission with the calibrated vehicle; the track in local east/north metres.

    ``mission`` is a :class:`~gcsplan.mavlink.items.MissionPackage` (``frame`` required: the plan's local
    frame; home and NAV_TAKEOFF are skipped, a NAV_TAKEOFF makes the first leg the un-cross-tracked one
    after take-off, param2 is ignored for PX4, the LOITER_UNLIM is the loiter) or waypoints already in the
    local plane (with ``loiter``). ``start_xy_yaw`` is where the prediction starts (e.g. the climb-out end).
    """
    after_takeoff = False
    if isinstance(mission, MissionPackage):
        if frame is None:
            raise ValueError("simulate_mission: a MissionPackage needs the local frame")
        wps: list[FlownWaypoint] = []
        items = mission.items[1:] if mission.profile == "ardupilot" else mission.items
        for it in items:
            x, y = frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg)
            if it.command == MAV_CMD_NAV_TAKEOFF:
                after_takeoff = True
            elif it.command == MAV_CMD_NAV_WAYPOINT:
                acc = 0.0 if mission.profile == "px4" else float(it.param2)
                wps.append(FlownWaypoint(x_m=float(x), y_m=float(y), acceptance_m=acc))
            elif it.command == MAV_CMD_NAV_LOITER_UNLIM:
                r = abs(float(it.param3))
                loiter = FlownLoiter(x_m=float(x), y_m=float(y), radius_m=r, planned_radius_m=r, ccw=it.param3 < 0)
    else:
        wps = list(mission)
    pts = [start_xy_yaw[:2], *((w.x_m, w.y_m) for w in wps)]
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
    return simulate(wps, start_xy_yaw=start_xy_yaw, model=vehicle, loiter=loiter, path_length_m=length,
                    loiter_turns=loiter_turns, crosstrack_first_leg=not after_takeoff)
