"""Fly a mission that ends with NAV_LAND in ArduPlane or PX4 SITL, to touchdown, and score the landing.

:func:`fly_landing_package` is :func:`gcsplan.sitl.run.fly_package` for a landing mission
(:mod:`gcsplan.mavlink.landing`), :func:`fly_px4_landing_package` the PX4 one: the recording ends a while after
NAV_LAND became the active item (the approach from the end of the settling segment, the flare and the roll-out)
instead of after a closing loiter. :func:`score_landing` measures the touchdown (the first sample at most
:data:`TOUCHDOWN_HEIGHT_M` above the altitude where the aircraft came to rest, once NAV_LAND is active): its
distance from the touchdown point, along the runway (+ long) and across it (+ right of the landing direction),
the ground track's heading error there, and the least clearance to the zones from DO_LAND_START to touchdown
(the approach as flown).
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from gcsplan.asflown.autoland import autoland_of
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mavlink.landing import MAV_CMD_DO_LAND_START, MAV_CMD_NAV_LAND
from gcsplan.sitl.process import SitlError
from gcsplan.sitl.run import FlightRun, _fly, has_takeoff, path_length_m
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone

#: a sample this close above the ground's altitude (m, relative altitude, where the aircraft came to rest) is on it
TOUCHDOWN_HEIGHT_M = 0.15
#: ground speed below which the aircraft has stopped (m/s)
STOPPED_M_S = 1.0
#: ground speed for the time budget (the SITL plane at AIRSPEED_CRUISE 22)
_BUDGET_SPEED_M_S = 20.0
#: ArduPlane refuses to arm with a DO_LAND_START while RTL_AUTOLAND is 0 ("PreArm: DO_LAND_START set and RTL_AUTOLAND
#: disabled", measured): the flight sets 1 (RTL to the nearest rally point or home, then the landing sequence:
#: the returns :mod:`gcsplan.asflown.autoland` models)
LANDING_PARAMS: dict[str, float] = {"RTL_AUTOLAND": 1.0}
#: recorded after NAV_LAND became active, beyond the glide at the budget speed: flare and roll-out (simulated s)
ROLLOUT_S = 25.0


def is_landing(pkg: MissionPackage) -> bool:
    """True when the mission ends with NAV_LAND (:func:`gcsplan.mavlink.landing.landing_package`)."""
    return bool(pkg.items) and pkg.items[-1].command == MAV_CMD_NAV_LAND


def mission_end_seq(pkg: MissionPackage) -> int:
    """The first item after the mission part scored against the planned path: DO_LAND_START of a landing (the
    approach after it is scored by :func:`score_landing`), else the closing loiter (the last item)."""
    if is_landing(pkg):
        return next(it.seq for it in pkg.items if it.command == MAV_CMD_DO_LAND_START)
    return len(pkg.items) - 1


def land_seq(pkg: MissionPackage) -> int:
    """The seq of the mission's NAV_LAND (the last one)."""
    for it in reversed(pkg.items):
        if it.command == MAV_CMD_NAV_LAND:
            return it.seq
    raise SitlError(f"{pkg.name!r} has no NAV_LAND")


def fly_landing_package(pkg: MissionPackage, *, binary: Path, instance: int, speedup: float = 10.0,
                        home_heading_deg: float = 0.0, run_dir: Path | None = None,
                        extra_defaults: tuple[str, ...] = (),
                        progress: Callable[[str], None] | None = None, signing_key: str | None = None) -> FlightRun:
    """Start SITL at the package's home, upload and read back, fly AUTO to touchdown, record, stop (by pid).

    Raises
    ------
    SitlError
        As :func:`gcsplan.sitl.run.fly_package`; ``flight timeout`` when NAV_LAND never becomes active.
    """
    say = progress or (lambda _text: None)
    if not has_takeoff(pkg):
        raise SitlError(f"{pkg.name!r} has no NAV_TAKEOFF: SITL starts on the ground (use with_takeoff)")
    seq = land_seq(pkg)
    prev = pkg.items[seq - 1]
    land = pkg.items[seq]
    glide_m = math.hypot((land.lat_deg - prev.lat_deg) * 111_195.0,
                         (land.lon_deg - prev.lon_deg) * 111_195.0 * math.cos(math.radians(land.lat_deg)))
    after_s = glide_m / _BUDGET_SPEED_M_S + ROLLOUT_S
    sim_timeout_s = 2.0 * path_length_m(pkg.items) / _BUDGET_SPEED_M_S + after_s + 240.0
    wall_timeout_s = 3.0 * sim_timeout_s / speedup + 60.0
    home = (pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m, home_heading_deg)
    t0 = time.monotonic()
    say(f"starting ArduPlane SITL instance {instance} (speed-up {speedup:g}) to fly to touchdown (NAV_LAND item {seq})")
    with tempfile.TemporaryDirectory(prefix="gcsplan-land-") as tmp:
        parm = Path(tmp) / "sitl_landing.parm"
        values = {**LANDING_PARAMS, "RTL_AUTOLAND": float(autoland_of(pkg))}  # 4 with DO_RETURN_PATH_START
        parm.write_text("".join(f"{k} {v:g}\n" for k, v in values.items()), encoding="utf-8")
        extra_defaults = (*extra_defaults, str(parm))
        say("landing: SITL " + ", ".join(f"{k} {v:g}" for k, v in values.items()))
        track, report, stored, fence, params, texts, setup, note = _fly(
            pkg, binary=binary, instance=instance, speedup=speedup, home=home, run_dir=run_dir,
            extra_defaults=extra_defaults, signing_key=signing_key, say=say, camera=False, loiter_seq=seq,
            loiter_time_s=after_s, sim_timeout_s=sim_timeout_s, wall_timeout_s=wall_timeout_s, t0=t0)
    say(f"flight recorded to touchdown: {track.t_s.shape[0]} samples, {track.wall_time_s:.1f} s wall; SITL stopped")
    return FlightRun(package=pkg, upload=report, stored_mission=stored, stored_fence=fence, params=params,
                     track=track, prearm_text=tuple(texts), instance=instance, speedup=speedup, setup_wall_s=setup,
                     signing_note=note)


def _glide_s(pkg: MissionPackage, seq: int, speed_m_s: float) -> float:
    prev, land = pkg.items[seq - 1], pkg.items[seq]
    glide_m = math.hypot((land.lat_deg - prev.lat_deg) * 111_195.0,
                         (land.lon_deg - prev.lon_deg) * 111_195.0 * math.cos(math.radians(land.lat_deg)))
    return glide_m / speed_m_s + ROLLOUT_S


def fly_px4_landing_package(pkg: MissionPackage, *, binary: Path, instance: int, speedup: float = 10.0,
                            progress: Callable[[str], None] | None = None) -> FlightRun:
    """:func:`gcsplan.sitl.px4_run.fly_px4_package` for a mission ending with NAV_LAND: PX4 SITL flies it to
    touchdown (the recording ends :data:`ROLLOUT_S` after the glide); started and stopped by pid."""
    from gcsplan.settings import Autopilot
    from gcsplan.sitl.flight import record_flight
    from gcsplan.sitl.px4 import px4_running
    from gcsplan.sitl.px4_flight import arm_in_mission, connect_px4, read_px4_params, set_px4_params
    from gcsplan.sitl.px4_run import PX4_FLIGHT_PARAMS, _upload_and_read_back

    say = progress or (lambda _text: None)
    if pkg.profile != Autopilot.PX4:
        raise SitlError(f"PX4 SITL flies px4 missions; {pkg.name!r} is encoded for {pkg.profile}")
    seq = land_seq(pkg)
    after_s = _glide_s(pkg, seq, 12.0)
    sim_timeout_s = 2.0 * path_length_m(pkg.items) / 12.0 + after_s + 240.0
    wall_timeout_s = 3.0 * sim_timeout_s / speedup + 60.0
    t0 = time.monotonic()
    say(f"starting PX4 SITL instance {instance} (SIH fixed wing, speed-up {speedup:g}) to fly to touchdown")
    with px4_running((pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m), binary=binary, instance=instance,
                     speedup=speedup) as proc:
        mav = connect_px4(proc.gcs_url)
        try:
            set_px4_params(mav, dict(PX4_FLIGHT_PARAMS))
            reported = read_px4_params(mav)
            report, stored, fence = _upload_and_read_back(pkg, proc.url, mav, say)
            setup = time.monotonic() - t0
            texts = arm_in_mission(mav)
            say("armed: taking off")
            track = record_flight(mav, loiter_seq=seq, loiter_time_s=after_s, sim_timeout_s=sim_timeout_s,
                                  wall_timeout_s=wall_timeout_s,
                                  progress=lambda t, k: say(f"flying: simulated {t:.0f} s, mission item {k} of {seq}"))
        finally:
            mav.close()
    say(f"flight recorded to touchdown: {track.t_s.shape[0]} samples, {track.wall_time_s:.1f} s wall; PX4 stopped")
    return FlightRun(package=pkg, upload=report, stored_mission=stored, stored_fence=fence, params=reported,
                     track=track, prearm_text=tuple(texts), instance=instance, speedup=speedup, setup_wall_s=setup)


@dataclass(frozen=True, slots=True, kw_only=True)
class LandingScore:
    """The touchdown as flown against the planned one (module docstring); lengths in m, angles in deg."""

    touched_down: bool
    touchdown_time_s: float
    distance_m: float
    along_m: float
    across_m: float
    heading_error_deg: float
    approach_min_clearance_m: float
    approach_min_clearance_zone: str
    margin_m: float
    stop_along_m: float

    def rows(self) -> list[tuple[str, str]]:
        """Rows for ``gcsplan fly``'s summary."""
        if not self.touched_down:
            return [("landing", "no touchdown recorded")]
        kept = "kept" if self.approach_min_clearance_m > self.margin_m else "NOT kept"
        return [
            ("touchdown", f"{self.distance_m:.1f} m from the point: {self.along_m:+.1f} m along the runway "
                          f"(+ long), {self.across_m:+.1f} m across (+ right); heading error "
                          f"{self.heading_error_deg:+.1f} deg; stopped {self.stop_along_m:+.1f} m along"),
            ("approach", f"min clearance {self.approach_min_clearance_m:.1f} m ({self.approach_min_clearance_zone}), "
                         f"margin {self.margin_m:g} m: {kept}"),
        ]

    def as_json(self) -> dict[str, Any]:
        """The ``landing`` block of ``sitl_flight.json``."""
        return {"touched_down": self.touched_down, "touchdown_time_s": self.touchdown_time_s,
                "distance_m": self.distance_m, "along_m": self.along_m, "across_m": self.across_m,
                "heading_error_deg": self.heading_error_deg, "stop_along_m": self.stop_along_m,
                "approach_min_clearance_m": self.approach_min_clearance_m,
                "approach_min_clearance_zone": self.approach_min_clearance_zone, "margin_m": self.margin_m}

    def markdown(self) -> list[str]:
        """The report's landing lines."""
        return ["", "### Landing (flown to touchdown)", "", "| quantity | flown |", "|---|---|",
                *(f"| {q} | {v} |" for q, v in self.rows())]


def score_landing(pkg: MissionPackage, xy_m: FloatArray, track: Any, *, to_local: Callable[[float, float],
                  tuple[float, float]], zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                  margin_m: float) -> LandingScore:
    """Score the flown track ``xy_m`` (local plane; ``track`` the :class:`~gcsplan.sitl.flight.FlightTrack`)."""
    from gcsplan.waypoints.legs import point_clearances_m

    seq = land_seq(pkg)
    land, prev = pkg.items[seq], pkg.items[seq - 1]
    tx, ty = to_local(land.lat_deg, land.lon_deg)
    px, py = to_local(prev.lat_deg, prev.lon_deg)
    yaw = math.atan2(ty - py, tx - px)
    ux, uy = math.cos(yaw), math.sin(yaw)
    start = next((it.seq for it in pkg.items if it.command == MAV_CMD_DO_LAND_START), seq)
    approach = np.asarray(track.seq) >= start
    landing = np.asarray(track.seq) >= seq
    alt = np.asarray(track.alt_m)
    speed = np.hypot(np.asarray(track.ve_m_s), np.asarray(track.vn_m_s))
    # the ground's altitude: where the aircraft stopped (PX4's SIH plane rests 0.7 m up, ArduPlane's at 0.1 m)
    stop = np.flatnonzero(landing & (speed < STOPPED_M_S) & (alt < land.z + 3.0))
    ground = float(alt[stop[0]]) if stop.size else land.z
    low = np.flatnonzero(landing & (alt <= ground + TOUCHDOWN_HEIGHT_M))
    nan = math.nan
    if not low.size:
        return LandingScore(touched_down=False, touchdown_time_s=nan, distance_m=nan, along_m=nan, across_m=nan,
                            heading_error_deg=nan, approach_min_clearance_m=nan, approach_min_clearance_zone="",
                            margin_m=margin_m, stop_along_m=nan)
    k = int(low[0])
    dx, dy = float(xy_m[k, 0] - tx), float(xy_m[k, 1] - ty)
    along, across = dx * ux + dy * uy, dx * uy - dy * ux  # + right of the landing direction
    ve, vn = float(np.asarray(track.ve_m_s)[k]), float(np.asarray(track.vn_m_s)[k])
    err = math.degrees(math.remainder(math.atan2(vn, ve) - yaw, 2.0 * math.pi))
    ex, ey = float(xy_m[-1, 0] - tx), float(xy_m[-1, 1] - ty)
    part = approach.copy()
    part[k + 1:] = False
    clr, zone = math.inf, ""
    if (zones or polygons) and part.any():
        c = point_clearances_m(xy_m[part, 0], xy_m[part, 1], zones, polygons)
        j = np.unravel_index(int(np.argmin(c)), c.shape)
        clr = float(c[j])
        zone = ([z.name for z in zones] + [p.name for p in polygons])[int(j[1])]
    return LandingScore(touched_down=True, touchdown_time_s=float(np.asarray(track.t_s)[k]),
                        distance_m=math.hypot(dx, dy), along_m=along, across_m=across,
                        heading_error_deg=err, approach_min_clearance_m=clr, approach_min_clearance_zone=zone,
                        margin_m=margin_m, stop_along_m=ex * ux + ey * uy)


def add_landing_outputs(out: Path, score: LandingScore, flight_file: str = "sitl_flight.json") -> None:
    """Add the landing to ``sitl_flight.json`` (a ``landing`` block) and ``report.md`` (a table) in ``out``."""
    import json

    from gcsplan.export.atomic import dumps_json, write_atomic

    doc_path = out / flight_file
    doc = json.loads(doc_path.read_text(encoding="utf-8"))
    doc["landing"] = score.as_json()
    write_atomic(doc_path, dumps_json(doc))
    report = out / "report.md"
    if report.exists():
        text = report.read_text(encoding="utf-8").rstrip("\n")
        write_atomic(report, text + "\n" + "\n".join(score.markdown()) + "\n")


class FlightSceneLike(Protocol):
    """What :func:`landed_outputs` reads of ``gcsplan fly``'s flight scene."""

    @property
    def package(self) -> MissionPackage: ...
    @property
    def frame(self) -> Any: ...
    @property
    def zones(self) -> tuple[CircleZone, ...]: ...
    @property
    def polygons(self) -> tuple[PolygonZone, ...]: ...
    @property
    def margin_m(self) -> float: ...


def landed_outputs(out: Path, scene: FlightSceneLike, xy_m: FloatArray, track: Any) -> LandingScore | None:
    """For a mission ending with NAV_LAND: :func:`score_landing` written by :func:`add_landing_outputs` (else None).

    ``scene`` is ``gcsplan fly``'s flight scene (its package, local frame, zones and margin).
    """
    pkg, frame = scene.package, scene.frame
    if not is_landing(pkg):
        return None

    def to_local(lat: float, lon: float) -> tuple[float, float]:
        e, n = frame.to_local(lat_deg=lat, lon_deg=lon)
        return float(e), float(n)

    score = score_landing(pkg, xy_m, track, to_local=to_local, zones=scene.zones, polygons=scene.polygons,
                          margin_m=scene.margin_m)
    add_landing_outputs(out, score)
    return score


__all__ = ["LandingScore", "add_landing_outputs", "fly_landing_package", "fly_px4_landing_package", "is_landing",
           "land_seq", "landed_outputs", "mission_end_seq", "score_landing"]
