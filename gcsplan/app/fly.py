"""``gcsplan fly``: fly a mission in ArduPlane or PX4 SITL, score the flight and write it beside the plan.

:func:`fly_source` takes a mission YAML (planned and exported first, with :func:`plan_and_export`)
or a ``.plan`` / ``.waypoints`` file, and:

1. takes off as a real aircraft must. A YAML mission is planned from where the climb-out ends
   (:func:`climbout_mission`: the start moved ``altitude / tan(takeoff_climb_angle_deg)`` along the
   start heading), so the straight climb-out is part of the path and the aircraft joins the first
   leg on heading, without looping back; home and the NAV_TAKEOFF are at the original start. A file
   without a NAV_TAKEOFF gets one at its home (:func:`gcsplan.sitl.run.with_takeoff`);
2. flies it (:func:`gcsplan.sitl.run.fly_package`: SITL with home at the mission start, upload and
   read-back of mission and fence through :mod:`gcsplan.upload`, AUTO, the track recorded until the
   closing loiter has been flown a while; SITL stopped by pid on every exit path);
3. scores it (:mod:`gcsplan.sitl.score`) beside the predicted flight, and writes ``sitl_flight.json``
   (items sent and stored, parameters, the 5 Hz track, the score), the flown track as a feature of
   ``trajectory.geojson``, ``figures/sitl_flight.png`` and a section of ``report.md``.

PX4 (``FlyOptions.autopilot`` px4, or a ``px4`` file; issue 18): the mission is planned with ``export.takeoff``
(NAV_TAKEOFF at the plan's start, item 0), flown in PX4 SITL by :func:`gcsplan.sitl.px4_run.fly_px4_package`
and scored the same way, with the minimum clearance expected with the vehicle's track noise beside the
deterministic prediction (docs/px4.md).

Progress goes to stderr. Wind (issue 13): ``FlyOptions.wind`` (``--wind SPEED@FROM``, else a YAML mission's
own ``wind:``) sets SITL's steady wind through an extra ``.parm`` file in the output folder
(:mod:`gcsplan.sitl.wind`); a YAML mission is planned and exported in that wind (it overrides the file's),
and the predicted flight is the tracking model in that wind.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.app.failsafe import fly_and_write  # issue 19: --failsafe-at, each return its own flight
from gcsplan.app.fly_inputs import fence_zones, sidecar_margin
from gcsplan.app.pipeline import plan_and_export
from gcsplan.app.solve import heading_to_yaw_rad, local_frame
from gcsplan.errors import GcsplanError
from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.flight.camera_lines import CameraLinesScore, score_flight_lines
from gcsplan.flight.model import PX4_NOISE_CORRELATION_S, PX4_NOISE_SD_M, PX4_REFERENCE_GROUND_SPEED_M_S
from gcsplan.flight.noise import TrackNoise
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mission import GeoPose, Mission, load_mission
from gcsplan.settings import Autopilot
from gcsplan.sitl import landing as sitl_landing
from gcsplan.sitl.process import find_binary, free_instance
from gcsplan.sitl.run import FlightRun, fly_package, has_takeoff, with_takeoff
from gcsplan.sitl.score import FlightScore, score_flight
from gcsplan.units import FloatArray, format_length_m
from gcsplan.wind import Wind
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["FlyOptions", "FlyOutcome", "climbout_mission", "fly_source"]

FLIGHT_FILE = "sitl_flight.json"


@dataclass(frozen=True, slots=True, kw_only=True)
class FlyOptions:
    """How to fly: the autopilot (None: ardupilot, or the profile of a ``.plan`` file), the binary (None:
    :func:`find_binary` / :func:`~gcsplan.sitl.px4.find_px4`), speed-up, instance (None: the first free)."""

    autopilot: Autopilot | None = None
    px4: str | None = None
    sitl: str | None = None
    speedup: float = 10.0
    instance: int | None = None
    extra_defaults: tuple[str, ...] = ()
    progress: bool = True
    wind: Wind | None = None
    signing_key: str | None = None  # a MAVLink 2 key file: the upload is signed (gcsplan.upload.signed)
    failsafe_at: tuple[float, ...] = ()  # issue 19: failsafe returns at these fractions (gcsplan.app.failsafe)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightScene:
    """What the flight is scored against, in one local plane."""

    frame: LocalFrame
    package: MissionPackage
    zones: tuple[CircleZone, ...]
    polygons: tuple[PolygonZone, ...]
    margin_m: float
    min_turn_radius_m: float
    planned_xy_m: FloatArray
    goal_xy_yaw: tuple[float, float, float] | None
    predicted_xy_m: FloatArray | None
    predicted_dt_s: float
    predicted_goal_index: int
    heading_deg: float
    notes: tuple[str, ...] = ()
    wind: Wind | None = None
    start_xy_m: tuple[float, float] = (0.0, 0.0)
    #: the vehicle model's track noise (PX4): the score adds the minimum clearance to expect with it
    noise: TrackNoise | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class FlyOutcome:
    """A flight, its score and the files written."""

    scene: FlightScene
    run: FlightRun
    score: FlightScore
    written: tuple[Path, ...]
    #: the camera lines scored (a mission with DO_SET_CAM_TRIGG_DIST lines; issue 22), else None
    camera: CameraLinesScore | None = None
    landing: sitl_landing.LandingScore | None = None  # a mission ending with NAV_LAND: its touchdown
    failsafe_rows: tuple[tuple[str, str], ...] = ()  # the failsafe returns flown (gcsplan.app.failsafe)

    def rows(self) -> list[tuple[str, str]]:
        """Summary rows: the run, then quantity: predicted | flown."""
        r = self.run
        out = [("vehicle", f"{_vehicle_name(r)} instance {r.instance}, speed-up {r.speedup:g}, "
                           f"{r.track.t_s.shape[0]} samples over {self.score.duration_s:.0f} s simulated "
                           f"({r.track.wall_time_s:.0f} s wall)"),
               ("upload", f"{len(r.package.items)} mission + {len(r.package.fence)} fence items, read back: "
                          f"{len(r.stored_mission)} + {len(r.stored_fence)} stored "
                          f"({r.upload.mission_readback.summary()})"),
               *([("signing", r.signing_note)] if r.signing_note else []),
               ("wind", self.scene.wind.label() + " (SITL SIM_WIND_SPD/DIR, no turbulence)"
                if self.scene.wind is not None else "none"),
               ("", "predicted | flown")]
        out += [(q, f"{p} | {f}") for q, p, f in self.score.rows()]
        if math.isfinite(self.score.rms_from_predicted_m):
            out.append(("flown vs predicted", f"RMS {self.score.rms_from_predicted_m:.2f} m, "
                                              f"max {self.score.max_from_predicted_m:.2f} m"))
        out += [*(self.camera.rows() if self.camera else ()), *(self.landing.rows() if self.landing else ()),
                *self.failsafe_rows]
        out.append(("wrote", ", ".join(str(p) for p in self.written)))
        return out


def _vehicle_name(run: FlightRun) -> str:
    return "PX4 SITL (SIH fixed wing)" if run.package.profile == Autopilot.PX4 else "ArduPlane SITL"


def _say(enabled: bool) -> Callable[[str], None]:
    def say(text: str) -> None:
        if enabled:
            print(f"gcsplan fly: {text}", file=sys.stderr, flush=True)
    return say


def climbout_mission(mission: Mission) -> tuple[Mission, float]:
    """The mission planned from where its straight climb-out along the start heading ends, and that length.

    The start pose keeps its local yaw (a true heading is converted at the new point); the export
    sends no take-off of its own (``gcsplan fly`` adds it at the original start).
    """
    from gcsplan.asflown.build import export_options_of

    opts = export_options_of(mission)
    climb_m = mission.altitude_m / math.tan(math.radians(opts.takeoff_climb_angle_deg))
    frame = local_frame(mission)
    s = mission.start
    yaw = heading_to_yaw_rad(mission, frame, lat_deg=s.lat_deg, lon_deg=s.lon_deg, heading_deg=s.heading_deg)
    lat, lon = (float(v) for v in frame.to_geodetic(climb_m * math.cos(yaw), climb_m * math.sin(yaw)))
    hdg = s.heading_deg
    if mission.heading_reference != "grid":
        for _ in range(3):
            hdg += math.degrees(yaw - frame.true_heading_to_grid_yaw_rad(lat_deg=lat, lon_deg=lon, heading_deg=hdg))
    moved = replace(mission, start=GeoPose(lat_deg=lat, lon_deg=lon, heading_deg=hdg % 360.0),
                    export=replace(opts, takeoff=False))
    return moved, climb_m


def _scene_from_yaml(path: Path, outdir: Path | None, say: Callable[[str], None], wind: Wind | None,
                     autopilot: Autopilot = Autopilot.ARDUPILOT) -> tuple[FlightScene, Path]:
    mission = load_mission(path)
    if wind is not None:
        from gcsplan.mission.wind import with_wind

        mission = with_wind(mission, wind)
    if autopilot == Autopilot.PX4:
        return _px4_scene_from_yaml(mission, outdir, say)
    moved, climb_m = climbout_mission(mission)
    out = outdir if outdir is not None else Path("out") / mission.name
    say(f"planning {mission.name} from the climb-out end ({climb_m:.0f} m along the start heading) into {out}")
    outcome = plan_and_export(moved, out, autopilot=Autopilot.ARDUPILOT, figures=True, progress=True)
    if not outcome.result.solved:
        raise GcsplanError(f"{mission.name}: {outcome.result.status.value}: {outcome.result.failure_reason}; "
                           "nothing was flown")
    if outcome.export is None:
        raise GcsplanError(f"{mission.name}: the mission was not exported: {outcome.error}; nothing was flown")
    result, built = outcome.result, outcome.export.built
    opts = moved.export
    pkg = with_takeoff(built.package, home_lat_deg=mission.start.lat_deg, home_lon_deg=mission.start.lon_deg,
                       altitude_m=mission.altitude_m, pitch_deg=opts.takeoff_pitch_deg)
    frame = result.frame
    home = np.array(frame.to_local(lat_deg=mission.start.lat_deg, lon_deg=mission.start.lon_deg), dtype=float)
    assert result.trajectory is not None
    samples = result.trajectory.sample(mission.aircraft.min_turn_radius_m / 100.0)[:, 1:3]
    goal = result.problem.goal
    flight = built.report.flight
    pred_xy, pred_dt, pred_goal = flight.track_xy_m, flight.time_step_s, flight.goal_index
    if built.model.wind_speed_m_s > 0.0:
        pred_xy, pred_dt, pred_goal = _predicted_after_drift(result, built, pkg, climb_m)
    scene = FlightScene(
        frame=frame, package=pkg, zones=tuple(result.problem.zones), polygons=_polygons(result),
        margin_m=mission.safety_margin_m, min_turn_radius_m=mission.aircraft.min_turn_radius_m,
        planned_xy_m=np.vstack([home[None, :], samples]), goal_xy_yaw=(goal.x_m, goal.y_m, goal.yaw_rad),
        predicted_xy_m=pred_xy, predicted_dt_s=pred_dt, predicted_goal_index=pred_goal,
        heading_deg=mission.start.heading_deg, wind=mission.wind,
        start_xy_m=(float(samples[0, 0]), float(samples[0, 1])),
        notes=(f"planned from the climb-out end, {climb_m:.0f} m along the start heading; the climb-out is part "
               "of the planned path",
               *((f"wind {mission.wind.label()}: planned at R_g {mission.planning_radius_m:.1f} m, exported with the "
                  "tracking model in that wind; the prediction starts where the climb-out ends after its drift "
                  "with the wind (NAV_TAKEOFF holds the heading; drift measured in SITL)",)
                 if mission.wind is not None else ())),
    )
    return scene, out


def _px4_scene_from_yaml(mission: Mission, outdir: Path | None, say: Callable[[str], None]
                         ) -> tuple[FlightScene, Path]:
    """A YAML mission for PX4: planned with ``export.takeoff`` (from the climb-out end, NAV_TAKEOFF at the plan's
    start: PX4's runway take-off holds the line to it and ends at the altitude, then flies to the first waypoint,
    the plan's start on the same line)."""
    from gcsplan.asflown.build import export_options_of

    if mission.wind is not None:
        raise GcsplanError(f"{mission.source}: wind: the mission has a wind, but gcsplan fly --autopilot px4 flies in "
                           "still air (the PX4 SITL's SIH simulator has no wind parameters); remove wind: to fly it")
    opts = export_options_of(mission)
    take = replace(mission, export=replace(opts, takeoff=True))
    out = outdir if outdir is not None else Path("out") / mission.name
    say(f"planning {mission.name} for PX4 (NAV_TAKEOFF, planned from the climb-out end) into {out}")
    outcome = plan_and_export(take, out, autopilot=Autopilot.PX4, figures=True, progress=True)
    if not outcome.result.solved:
        raise GcsplanError(f"{mission.name}: {outcome.result.status.value}: {outcome.result.failure_reason}; "
                           "nothing was flown")
    if outcome.export is None:
        raise GcsplanError(f"{mission.name}: the mission was not exported: {outcome.error}; nothing was flown")
    result, built = outcome.result, outcome.export.built
    pkg = replace(built.package, home_lat_deg=mission.start.lat_deg, home_lon_deg=mission.start.lon_deg)
    frame = result.frame
    home = np.array(frame.to_local(lat_deg=mission.start.lat_deg, lon_deg=mission.start.lon_deg), dtype=float)
    assert result.trajectory is not None
    samples = result.trajectory.sample(mission.aircraft.min_turn_radius_m / 100.0)[:, 1:3]
    goal = result.problem.goal
    flight = built.report.flight
    climb_m = float(np.hypot(*(samples[0] - home)))
    speed_note: tuple[str, ...] = ()
    v = mission.aircraft.cruise_speed_m_s
    if abs(v - PX4_REFERENCE_GROUND_SPEED_M_S) > 1.5 and not built.model.scaled_from_reference:
        speed_note = (f"the aircraft's cruise speed is {v:g} m/s, but PX4 SITL's SIH airplane flies "
                      f"{PX4_REFERENCE_GROUND_SPEED_M_S:g} m/s (FW_AIRSPD_TRIM 15, thrust-limited): the prediction "
                      "assumes the mission's speed, so expect the flight to differ (size the mission for it: R_min "
                      "100 m at 14 m/s)",)
        say(speed_note[0])
    scene = FlightScene(
        frame=frame, package=pkg, zones=tuple(result.problem.zones), polygons=_polygons(result),
        margin_m=mission.safety_margin_m, min_turn_radius_m=mission.aircraft.min_turn_radius_m,
        planned_xy_m=np.vstack([home[None, :], samples]), goal_xy_yaw=(goal.x_m, goal.y_m, goal.yaw_rad),
        predicted_xy_m=flight.track_xy_m, predicted_dt_s=flight.time_step_s, predicted_goal_index=flight.goal_index,
        heading_deg=mission.start.heading_deg, wind=mission.wind,
        start_xy_m=(float(samples[0, 0]), float(samples[0, 1])), noise=built.model.track_noise,
        notes=(f"planned from the climb-out end, {climb_m:.0f} m along the start heading; PX4's runway take-off "
               "climbs on that line and ends at the mission altitude, then flies to the plan's start",
               "PX4 parameter MIS_TKO_LAND_REQ set to 0 for the flight: the mission ends in a loiter, without the "
               "landing PX4's fixed-wing default requires", *speed_note),
    )
    return scene, out


def _predicted_after_drift(result: Any, built: Any, pkg: MissionPackage, climb_m: float
                           ) -> tuple[FloatArray, float, int]:
    """The mission (NAV_TAKEOFF included) flown by the export's model from the climb-out end drifted by the wind."""
    from gcsplan.asflown.build import drifted_climb_end
    from gcsplan.flight.record import simulate_mission

    s = result.problem.start
    start = drifted_climb_end(built.model, (s.x_m, s.y_m), s.yaw_rad, climb_m)
    fl = simulate_mission(pkg, start_xy_yaw=start, vehicle=built.model, frame=result.frame)
    return fl.track_xy_m, fl.time_step_s, fl.goal_index


def _polygons(result: Any) -> tuple[PolygonZone, ...]:
    from gcsplan.asflown.build import polygons_of

    return tuple(polygons_of(result))


def _scene_from_file(path: Path, outdir: Path | None, say: Callable[[str], None], wind: Wind | None
                     ) -> tuple[FlightScene, Path]:
    from gcsplan.export.readers import load_package_file
    from gcsplan.sitl.predict import predict_track

    pkg = load_package_file(path)
    if pkg.profile != Autopilot.ARDUPILOT:
        raise GcsplanError(f"{path}: encoded for {pkg.profile}; ArduPlane SITL flies ardupilot missions "
                           "(plan it again with --autopilot ardupilot)")
    out = outdir if outdir is not None else path.parent
    frame = LocalFrame(pkg.home_lat_deg, pkg.home_lon_deg)
    wps = [it for it in pkg.items[1:] if it.command == MAV_CMD_NAV_WAYPOINT]
    if not wps:
        raise GcsplanError(f"{path}: no NAV_WAYPOINT to fly")
    xy = np.array([frame.to_local(lat_deg=w.lat_deg, lon_deg=w.lon_deg) for w in wps], dtype=float)
    yaw = math.atan2(xy[0, 1], xy[0, 0]) if np.hypot(*xy[0]) > 1.0 else 0.0
    heading = (90.0 - math.degrees(yaw)) % 360.0
    notes = [f"flown from {path}"]
    margin, radius = sidecar_margin(path, notes)
    if not has_takeoff(pkg):
        alt = wps[0].z
        pkg = with_takeoff(pkg, home_lat_deg=pkg.home_lat_deg, home_lon_deg=pkg.home_lon_deg, altitude_m=alt)
        notes.append(f"the file has no NAV_TAKEOFF: one to {alt:g} m was inserted at home")
    zones, polys = fence_zones(pkg, frame)
    radius = radius or next((abs(it.param3) for it in reversed(pkg.items) if it.command == 17 and it.param3), 150.0)
    climb = np.array([[0.0, 0.0]]) if np.hypot(*xy[0]) > 1.0 else np.zeros((0, 2))
    last = math.atan2(xy[-1, 1] - xy[-2, 1], xy[-1, 0] - xy[-2, 0]) if len(xy) > 1 else yaw
    pred, dt, goal_index = predict_track(pkg.items, frame, start_xy_yaw=(0.0, 0.0, yaw), min_turn_radius_m=radius,
                                         cruise_speed_m_s=pkg.cruise_speed_m_s or 22.0, wind=wind)
    if wind is not None:
        notes.append(f"wind {wind.label()}: predicted with the tracking model in that wind")
    scene = FlightScene(frame=frame, package=pkg, zones=zones, polygons=polys, margin_m=margin,
                        min_turn_radius_m=radius, planned_xy_m=np.vstack([climb, xy]),
                        goal_xy_yaw=(float(xy[-1, 0]), float(xy[-1, 1]), last),
                        predicted_xy_m=pred, predicted_dt_s=dt, predicted_goal_index=goal_index,
                        heading_deg=heading, notes=tuple(notes), wind=wind)
    say(f"{path}: {len(pkg.items)} mission items, {len(pkg.fence)} fence items, margin {margin:g} m")
    return scene, out


def _px4_scene_from_file(path: Path, outdir: Path | None, say: Callable[[str], None]) -> tuple[FlightScene, Path]:
    """A ``px4`` ``.plan`` / ``.waypoints`` file: flown as stored, a NAV_TAKEOFF towards its first waypoint added
    when it has none."""
    from gcsplan.export.readers import load_package_file
    from gcsplan.mavlink.definitions import MAV_CMD_NAV_TAKEOFF
    from gcsplan.mavlink.items import RawItem
    from gcsplan.sitl.predict import predict_track

    pkg = load_package_file(path)
    if pkg.profile != Autopilot.PX4:
        raise GcsplanError(f"{path}: encoded for {pkg.profile}; PX4 SITL flies px4 missions (plan it again with "
                           "--autopilot px4)")
    out = outdir if outdir is not None else path.parent
    frame = LocalFrame(pkg.home_lat_deg, pkg.home_lon_deg)
    wps = [it for it in pkg.items if it.command == MAV_CMD_NAV_WAYPOINT]
    if not wps:
        raise GcsplanError(f"{path}: no NAV_WAYPOINT to fly")
    notes = [f"flown from {path}", *(f"PX4 parameter {k} set to {v:g} for the flight" for k, v in
                                     {"MIS_TKO_LAND_REQ": 0.0}.items())]
    if not pkg.items or pkg.items[0].command != MAV_CMD_NAV_TAKEOFF:
        first = wps[0]
        takeoff = RawItem(seq=0, frame=first.frame, command=MAV_CMD_NAV_TAKEOFF, current=1, x=first.x, y=first.y,
                          z=first.z)
        rest = [replace(it, seq=i + 1, current=0) for i, it in enumerate(pkg.items)]
        pkg = replace(pkg, items=(takeoff, *rest))
        notes.append(f"the file has no NAV_TAKEOFF: one to {first.z:g} m towards the first waypoint was inserted")
    xy = np.array([frame.to_local(lat_deg=w.lat_deg, lon_deg=w.lon_deg) for w in wps], dtype=float)
    margin, radius = sidecar_margin(path, notes)
    zones, polys = fence_zones(pkg, frame)
    radius = radius or next((abs(it.param3) for it in reversed(pkg.items) if it.command == 17 and it.param3), 100.0)
    yaw = math.atan2(xy[0, 1], xy[0, 0]) if np.hypot(*xy[0]) > 1.0 else 0.0
    last = math.atan2(xy[-1, 1] - xy[-2, 1], xy[-1, 0] - xy[-2, 0]) if len(xy) > 1 else yaw
    pred, dt, goal_index = predict_track(pkg.items, frame, start_xy_yaw=(0.0, 0.0, yaw), min_turn_radius_m=radius,
                                         cruise_speed_m_s=pkg.cruise_speed_m_s or 14.0, autopilot=Autopilot.PX4)
    scene = FlightScene(frame=frame, package=pkg, zones=zones, polygons=polys, margin_m=margin,
                        min_turn_radius_m=radius, planned_xy_m=np.vstack([np.zeros((1, 2)), xy]),
                        goal_xy_yaw=(float(xy[-1, 0]), float(xy[-1, 1]), last), predicted_xy_m=pred,
                        predicted_dt_s=dt, predicted_goal_index=goal_index,
                        noise=TrackNoise(sd_m=PX4_NOISE_SD_M, correlation_s=PX4_NOISE_CORRELATION_S),
                        heading_deg=(90.0 - math.degrees(yaw)) % 360.0, notes=tuple(notes))
    say(f"{path}: {len(pkg.items)} mission items, {len(pkg.fence)} fence items, margin {margin:g} m")
    return scene, out


def _track_local(scene: FlightScene, run: FlightRun) -> FloatArray:
    e, n = scene.frame.to_local(lat_deg=run.track.lat_deg, lon_deg=run.track.lon_deg)
    return np.column_stack([e, n])


def fly_source(path: str | Path, *, outdir: str | Path | None = None, options: FlyOptions = FlyOptions()
               ) -> FlyOutcome:
    """Plan (YAML) or read (``.plan`` / ``.waypoints``) a mission, fly it in SITL, score it and write the results.

    Raises
    ------
    GcsplanError
        Bad input, a plan without a mission, or any SITL failure (:class:`~gcsplan.sitl.process.SitlError`,
        :class:`~gcsplan.errors.UploadError`), as one line.
    """
    say = _say(options.progress)
    src = Path(path)
    out = Path(outdir) if outdir is not None else None
    yaml_file = src.suffix.lower() in (".yaml", ".yml")
    autopilot = options.autopilot
    if autopilot is None and not yaml_file:
        from gcsplan.export.readers import load_package_file

        autopilot = Autopilot(load_package_file(src).profile)
    autopilot = autopilot or Autopilot.ARDUPILOT
    if autopilot == Autopilot.GENERIC:
        raise GcsplanError("gcsplan fly flies ardupilot (ArduPlane SITL) or px4 (PX4 SITL) missions, not generic ones")
    if autopilot == Autopilot.PX4:
        return _fly_px4(src, out, options, say)
    binary = find_binary(options.sitl)
    if yaml_file:
        scene, out = _scene_from_yaml(src, out, say, options.wind)
    else:
        scene, out = _scene_from_file(src, out, say, options.wind)
    extra = options.extra_defaults
    if scene.wind is not None:
        from gcsplan.sitl.wind import write_wind_parm

        extra = (*extra, str(write_wind_parm(out, scene.wind)))
        say(f"SITL wind {scene.wind.label()}")
    instance = options.instance if options.instance is not None else free_instance()
    fly = sitl_landing.fly_landing_package if sitl_landing.is_landing(scene.package) else fly_package
    run = fly(scene.package, binary=binary, instance=instance, speedup=options.speedup,
              home_heading_deg=scene.heading_deg, extra_defaults=extra, progress=say, signing_key=options.signing_key)
    xy = _track_local(scene, run)
    takeoff_seq = next(it.seq for it in scene.package.items if it.command == MAV_CMD_NAV_TAKEOFF)
    # the mission part: from the first planned waypoint reached (the climb-out joined) to the closing loiter
    mask = (run.track.seq > takeoff_seq + 1) & (run.track.seq < sitl_landing.mission_end_seq(scene.package))
    score = _score(scene, run, xy, mask)
    camera = score_flight_lines(scene.package.items, scene.frame, xy, run.track.seq, run.track.camera_feedback)
    written = _write_outputs(out, scene, run, score, xy, camera)
    landing = sitl_landing.landed_outputs(out, scene, xy, run.track)
    rows = fly_and_write(scene, options.failsafe_at, binary, instance, options.speedup, extra, out, say, written)
    return FlyOutcome(scene=scene, run=run, score=score, written=tuple(written), camera=camera, landing=landing,
                      failsafe_rows=rows)


def _fly_px4(src: Path, out: Path | None, options: FlyOptions, say: Callable[[str], None]) -> FlyOutcome:
    """``fly_source`` for PX4: the scene, the flight in PX4 SITL, the score and the same outputs."""
    from gcsplan.sitl.px4 import find_px4, free_px4_instance
    from gcsplan.sitl.px4_run import fly_px4_package

    if options.wind is not None:
        raise GcsplanError("gcsplan fly --autopilot px4 flies in still air: the PX4 SITL's SIH simulator has no wind "
                           "parameters (no SIH_WIND_*); fly without --wind")
    if options.signing_key is not None:
        raise GcsplanError("gcsplan fly --autopilot px4 --signing-key: the PX4 SITL build has no MAVLink signing (no "
                           "MAV_SIGN_CFG parameter, SETUP_SIGNING not handled); fly without --signing-key")
    binary = find_px4(options.px4)
    if src.suffix.lower() in (".yaml", ".yml"):
        scene, folder = _scene_from_yaml(src, out, say, None, Autopilot.PX4)
    else:
        scene, folder = _px4_scene_from_file(src, out, say)
    instance = options.instance if options.instance is not None else free_px4_instance()
    if options.speedup > 10.0:
        say(f"speed-up {options.speedup:g} capped at 10 for PX4 (beyond it a Python ground station falls behind the "
            "SIH lockstep's message rate)")
    run = (sitl_landing.fly_px4_landing_package if sitl_landing.is_landing(scene.package) else fly_px4_package)(
        scene.package, binary=binary, instance=instance, speedup=min(options.speedup, 10.0), progress=say)
    xy = _track_local(scene, run)
    # the mission part: after the take-off (item 0) and the first waypoint, up to the closing loiter
    mask = (run.track.seq > 1) & (run.track.seq < sitl_landing.mission_end_seq(scene.package))
    score = _score(scene, run, xy, mask)
    camera = score_flight_lines(scene.package.items, scene.frame, xy, run.track.seq, run.track.camera_feedback)
    written = _write_outputs(folder, scene, run, score, xy, camera)
    landing = sitl_landing.landed_outputs(folder, scene, xy, run.track)
    rows = fly_and_write(scene, options.failsafe_at, binary, instance, min(options.speedup, 10.0), (), folder, say,
                         written)  # issue 19: PX4 failsafe returns (gcsplan.app.failsafe)
    return FlyOutcome(scene=scene, run=run, score=score, written=tuple(written), camera=camera, landing=landing,
                      failsafe_rows=rows)


def _score(scene: FlightScene, run: FlightRun, xy: FloatArray, mask: Any) -> FlightScore:
    return score_flight(xy, run.track.t_s, zones=scene.zones, polygons=scene.polygons, margin_m=scene.margin_m,
                        planned_xy_m=scene.planned_xy_m, mission_mask=mask if mask.any() else None,
                        goal_xy_yaw=scene.goal_xy_yaw, predicted_xy_m=scene.predicted_xy_m,
                        predicted_dt_s=scene.predicted_dt_s, predicted_goal_index=scene.predicted_goal_index,
                        scale_m=scene.min_turn_radius_m, noise=scene.noise)


def _closest(scene: FlightScene, xy: FloatArray) -> tuple[float, float] | None:
    from gcsplan.waypoints.legs import point_clearances_m

    if not (scene.zones or scene.polygons) or not xy.shape[0]:
        return None
    k = int(np.argmin(point_clearances_m(xy[:, 0], xy[:, 1], scene.zones, scene.polygons).min(axis=1)))
    return float(xy[k, 0]), float(xy[k, 1])


def _wind_document(scene: FlightScene, run: FlightRun, xy: FloatArray) -> dict[str, Any]:
    """The wind flown and the flight time from the climb-out end to the goal, predicted and flown."""
    from gcsplan.sitl.wind import goal_pass_time_s

    if scene.goal_xy_yaw is None:
        return {"wind": None}
    goal = scene.goal_xy_yaw[:2]
    out: dict[str, Any] = {"wind": None if scene.wind is None else
                           {"speed_m_s": scene.wind.speed_m_s, "from_deg": scene.wind.from_deg}}
    out["flown_goal_time_s"] = goal_pass_time_s(xy, run.track.t_s, scene.start_xy_m, goal)
    if scene.predicted_xy_m is not None and scene.predicted_xy_m.shape[0]:
        n = scene.predicted_xy_m.shape[0]
        t = np.arange(1, n + 1, dtype=np.float64) * scene.predicted_dt_s
        out["predicted_goal_time_s"] = goal_pass_time_s(scene.predicted_xy_m, t, scene.start_xy_m, goal)
    return out


def _write_outputs(out: Path, scene: FlightScene, run: FlightRun, score: FlightScore, xy: FloatArray,
                   camera: CameraLinesScore | None = None) -> list[Path]:
    from gcsplan.report.figures.flown import write_flown_figure
    from gcsplan.report.flight import append_flight_section, flight_section
    from gcsplan.sitl.record import flight_document, flown_feature, merge_feature

    out.mkdir(parents=True, exist_ok=True)
    written = [out / FLIGHT_FILE]
    doc = {**flight_document(run, score), **_wind_document(scene, run, xy)}
    if camera is not None:
        doc["camera_lines"] = camera.document(run.track.camera_feedback)
    write_atomic(written[0], dumps_json(doc))
    geo = out / "trajectory.geojson"
    write_atomic(geo, merge_feature(geo, flown_feature(run, score)))
    written.append(geo)
    fmt = format_length_m
    fig = write_flown_figure(
        out, planned_xy_m=scene.planned_xy_m, predicted_xy_m=scene.predicted_xy_m, flown_xy_m=xy,
        zones=scene.zones, polygons=scene.polygons, margin_m=scene.margin_m, min_turn_radius_m=scene.min_turn_radius_m,
        closest_xy_m=_closest(scene, xy),
        title=(f"{scene.package.name}: flown min clearance {fmt(score.flown.min_clearance_m, scene.min_turn_radius_m)}"
               f" ({score.flown.min_clearance_zone}), margin {fmt(scene.margin_m, scene.min_turn_radius_m)}"),
        vehicle="PX4 SITL" if run.package.profile == Autopilot.PX4 else "ArduPlane SITL",
    )
    written.append(fig)
    facts = [("autopilot", f"{_vehicle_name(run)} (instance {run.instance}, speed-up {run.speedup:g})"),
             ("parameters", ", ".join(f"{k} {v:g}" for k, v in run.params.items())),
             ("mission", f"{len(run.package.items)} items sent, {len(run.stored_mission)} stored; fence "
                         f"{len(run.package.fence)} sent, {len(run.stored_fence)} stored"),
             ("flight", f"{score.duration_s:.0f} s simulated, {run.track.wall_time_s:.0f} s wall")]
    lines = flight_section(score, facts=facts, figure=fig, outdir=out, notes=scene.notes,
                           extra=camera.markdown() if camera is not None else (),
                           vehicle="PX4 SITL" if run.package.profile == Autopilot.PX4 else "ArduPlane SITL")
    written.append(append_flight_section(out / "report.md", lines, title=scene.package.name))
    return written
