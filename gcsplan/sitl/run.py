"""One SITL flight of a :class:`~gcsplan.mavlink.items.MissionPackage`, start to stop.

:func:`with_takeoff` gives a package a NAV_TAKEOFF when it has none (a ground start needs one);
:func:`fly_package` starts SITL with home at the package's home, uploads mission and fence through
the product's upload path (:func:`gcsplan.upload.session.upload_package_sync`, mavsdk over
``tcpout://``), reads both back with pymavlink, arms, flies AUTO, records the track and stops SITL
by pid whatever happens (:func:`gcsplan.sitl.process.sitl_running`).
"""

from __future__ import annotations

import itertools
import math
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.sitl.flight import (
    PARAM_NAMES,
    FlightTrack,
    arm_and_auto,
    connect,
    download_items,
    read_params,
    record_flight,
)
from gcsplan.sitl.process import SitlError, SitlProcess, defaults_file, sitl_running
from gcsplan.upload.report import UploadReport

__all__ = ["CAMERA_PARAMS", "FlightRun", "camera_parm", "fly_package", "has_takeoff", "path_length_m",
           "upload_when_ready", "with_takeoff"]

#: MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
_FRAME_REL_INT = 6
#: ground speed of the SITL plane at AIRSPEED_CRUISE 22 (measured: 23.1 m/s), for time budgets
_BUDGET_SPEED_M_S = 20.0
#: ArduPlane SITL's camera for a mission with camera commands (issue 22): camera 1 a servo-triggered camera
#: (AP_Camera_Servo: its trigger always succeeds, so every DO_SET_CAM_TRIGG_DIST distance trigger takes a
#: picture) on servo output 9 (function 10, camera trigger; unused by the SITL plane); without a feedback pin
#: each picture is reported at once as CAMERA_FEEDBACK (180) with the vehicle's position. The servo function
#: is needed: CAM1_TYPE from a defaults file is not "configured" in storage, and at boot AP_Camera's 4.4
#: parameter conversion (convert_params) then makes camera 1 a servo camera only when a camera-trigger
#: servo function is assigned (without it no camera is created and IMAGE_START_CAPTURE fails; measured).
CAMERA_PARAMS: dict[str, float] = {"CAM1_TYPE": 1.0, "SERVO9_FUNCTION": 10.0}
#: ArduPlane SITL's mission storage, home included (656 items are refused with MAV_MISSION_NO_SPACE)
_CAPACITY = 655


def has_takeoff(pkg: MissionPackage) -> bool:
    """True when the mission has a NAV_TAKEOFF."""
    return any(it.command == MAV_CMD_NAV_TAKEOFF for it in pkg.items)


def with_takeoff(pkg: MissionPackage, *, home_lat_deg: float, home_lon_deg: float, altitude_m: float,
                 pitch_deg: float = 15.0) -> MissionPackage:
    """``pkg`` flown from the ground at ``home``: home item, NAV_TAKEOFF(``altitude_m``), then its items.

    An ArduPilot package's own home item (item 0) is replaced; the items are renumbered.
    """
    if pkg.profile != "ardupilot":
        raise SitlError(f"ArduPlane SITL flies ardupilot missions; {pkg.name!r} is encoded for {pkg.profile}")
    home = RawItem(seq=0, frame=0, command=MAV_CMD_NAV_WAYPOINT, current=1, x=round(home_lat_deg * 1e7),
                   y=round(home_lon_deg * 1e7), z=pkg.home_alt_m)
    takeoff = RawItem(seq=1, frame=_FRAME_REL_INT, command=MAV_CMD_NAV_TAKEOFF, param1=float(pitch_deg),
                      x=home.x, y=home.y, z=float(altitude_m))
    rest = [replace(it, seq=i + 2, current=0) for i, it in enumerate(pkg.items[1:])]
    return replace(pkg, items=(home, takeoff, *rest), home_lat_deg=home_lat_deg, home_lon_deg=home_lon_deg)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightRun:
    """What one SITL flight produced: the upload report, what the vehicle stores, its parameters, the track."""

    package: MissionPackage
    upload: UploadReport
    stored_mission: tuple[RawItem, ...]
    stored_fence: tuple[RawItem, ...]
    params: dict[str, float]
    track: FlightTrack
    prearm_text: tuple[str, ...]
    instance: int
    speedup: float
    setup_wall_s: float
    #: with a signing key: what was signed, where ("" for an unsigned flight)
    signing_note: str = ""


def upload_when_ready(pkg: MissionPackage, url: str, *, ready_timeout_s: float = 40.0,
                      signing_key: str | None = None) -> UploadReport:
    """Upload through the product's path, repeating while a just-booted SITL refuses with NO_SPACE.

    Until its mission storage is initialised (a few seconds after boot, longer on a loaded machine)
    ArduPlane answers every MISSION_COUNT with MAV_MISSION_NO_SPACE and keeps its mission; a
    mission that fits (at most 655 items) is therefore tried again, once a second, for
    ``ready_timeout_s``. With ``signing_key`` (a key file) every frame of the upload is signed.
    """
    from gcsplan.errors import VehicleRejectedError
    from gcsplan.upload.session import upload_package_sync

    if signing_key is not None:
        import functools

        from gcsplan.upload.signed import upload_package_signed
        from gcsplan.upload.signing import load_key

        upload_package_sync = functools.partial(upload_package_signed, key=load_key(signing_key))

    deadline = time.monotonic() + ready_timeout_s
    while True:
        try:
            return upload_package_sync(pkg, url, timeout_s=30.0)
        except VehicleRejectedError as exc:
            if "MAV_MISSION_NO_SPACE" not in str(exc) or len(pkg.items) > _CAPACITY or time.monotonic() > deadline:
                raise
            time.sleep(1.0)


def _loiter_seq(pkg: MissionPackage) -> int:
    for it in reversed(pkg.items):
        if it.command == MAV_CMD_NAV_LOITER_UNLIM:
            return it.seq
    raise SitlError(f"{pkg.name!r} has no closing LOITER_UNLIM: after its last item ArduPlane would return to "
                    "launch across whatever lies between")


def path_length_m(items: Sequence[RawItem]) -> float:
    """Length of the polyline of the NAV_WAYPOINT / LOITER_UNLIM items after item 0 (a time budget's length)."""
    pts = [(it.lat_deg, it.lon_deg) for it in items[1:] if it.command in (MAV_CMD_NAV_WAYPOINT,
                                                                            MAV_CMD_NAV_LOITER_UNLIM)]
    total = 0.0
    for (a0, o0), (a1, o1) in itertools.pairwise(pts):
        total += math.hypot((a1 - a0) * 111_195.0, (o1 - o0) * 111_195.0 * math.cos(math.radians(a0)))
    return total


def camera_parm(folder: Path) -> Path:
    """Write :data:`CAMERA_PARAMS` as ``sitl_camera.parm`` in ``folder``; its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "sitl_camera.parm"
    path.write_text("".join(f"{k} {v:g}\n" for k, v in CAMERA_PARAMS.items()), encoding="utf-8")
    return path


def fly_package(
    pkg: MissionPackage,
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    home_heading_deg: float = 0.0,
    loiter_time_s: float | None = None,
    run_dir: Path | None = None,
    extra_defaults: tuple[str, ...] = (),
    progress: Callable[[str], None] | None = None,
    signing_key: str | None = None,
) -> FlightRun:
    """Start SITL at the package's home, upload and read back mission and fence, fly AUTO, record, stop.

    ``pkg`` must start with a home item and a NAV_TAKEOFF (:func:`with_takeoff`) and end in a
    LOITER_UNLIM; the recording ends ``loiter_time_s`` (default: one loiter turn at cruise speed)
    after the loiter became the active item. ``extra_defaults`` are extra ``.parm`` files (wind).

    Raises
    ------
    SitlError
        Binary or port problems, no heartbeat, arming refused (with the vehicle's reasons), flight timeout.
    UploadError
        When the upload or its read-back failed (``vehicle_state`` says what the vehicle holds).
    """
    from gcsplan.flight.camera_lines import has_camera_commands

    say = progress or (lambda _text: None)
    camera = has_camera_commands(pkg.items)
    if not has_takeoff(pkg):
        raise SitlError(f"{pkg.name!r} has no NAV_TAKEOFF: SITL starts on the ground (use with_takeoff)")
    loiter_seq = _loiter_seq(pkg)
    if loiter_time_s is None:
        radius = abs(pkg.items[loiter_seq].param3) or 80.0
        loiter_time_s = max(20.0, 2.0 * math.pi * radius / _BUDGET_SPEED_M_S)
    sim_timeout_s = 2.0 * path_length_m(pkg.items) / _BUDGET_SPEED_M_S + loiter_time_s + 240.0
    wall_timeout_s = 3.0 * sim_timeout_s / speedup + 60.0
    home = (pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m, home_heading_deg)
    t0 = time.monotonic()
    say(f"starting ArduPlane SITL instance {instance} (speed-up {speedup:g}) at {home[0]:.6f}, {home[1]:.6f}")
    found = defaults_file(binary)
    say(f"defaults {found}" if found is not None else
        f"no plane.parm beside {binary} (looked for ../defaults/plane.parm and ../../../Tools/autotest/models/"
        "plane.parm): the binary's built-in parameter defaults apply, which the tracking model was not calibrated "
        "for")
    with tempfile.TemporaryDirectory(prefix="gcsplan-cam-") as tmp:
        if camera:
            extra_defaults = (*extra_defaults, str(camera_parm(Path(tmp))))
            say("camera commands in the mission: SITL camera " + ", ".join(f"{k} {v:g}" for k, v in
                                                                         CAMERA_PARAMS.items()))
        track, report, stored, fence, params, texts, setup, note = _fly(
            pkg, binary=binary, instance=instance, speedup=speedup, home=home, run_dir=run_dir,
            extra_defaults=extra_defaults, signing_key=signing_key, say=say, camera=camera, loiter_seq=loiter_seq,
            loiter_time_s=loiter_time_s, sim_timeout_s=sim_timeout_s, wall_timeout_s=wall_timeout_s, t0=t0)
    say(f"flight recorded: {track.t_s.shape[0]} samples, {track.wall_time_s:.1f} s wall; SITL stopped")
    return FlightRun(package=pkg, upload=report, stored_mission=stored, stored_fence=fence, params=params,
                     track=track, prearm_text=tuple(texts), instance=instance, speedup=speedup, setup_wall_s=setup,
                     signing_note=note)


def _fly(pkg: MissionPackage, *, binary: Path, instance: int, speedup: float, home: tuple[float, float, float, float],
         run_dir: Path | None, extra_defaults: tuple[str, ...], signing_key: str | None, say: Callable[[str], None],
         camera: bool, loiter_seq: int, loiter_time_s: float, sim_timeout_s: float, wall_timeout_s: float, t0: float
         ) -> tuple[FlightTrack, UploadReport, tuple[RawItem, ...], tuple[RawItem, ...], dict[str, float], list[str],
                    float, str]:
    """The SITL part of :func:`fly_package` (started and stopped by pid here)."""
    with sitl_running(home, binary=binary, instance=instance, speedup=speedup, run_dir=run_dir,
                      extra_defaults=extra_defaults) as proc:
        url, note = proc.url, ""
        if signing_key is not None:
            url, note = _set_key(proc, signing_key, say)
        say(f"SITL pid {proc.pid} on {url}; uploading {len(pkg.items)} mission and {len(pkg.fence)} fence items")
        report = upload_when_ready(pkg, url, signing_key=signing_key)
        stored, fence, params, mav = _read_back(proc, bool(pkg.fence), signing_key,
                                                (*PARAM_NAMES, *CAMERA_PARAMS) if camera else PARAM_NAMES)
        try:
            setup = time.monotonic() - t0
            say("read back; arming")
            texts = arm_and_auto(mav)
            say("armed, AUTO: flying")
            track = record_flight(
                mav, loiter_seq=loiter_seq, loiter_time_s=loiter_time_s, sim_timeout_s=sim_timeout_s,
                wall_timeout_s=wall_timeout_s,
                progress=lambda t, seq: say(f"flying: simulated {t:.0f} s, mission item {seq} of {loiter_seq}"))
        finally:
            _close(mav, signing_key)
    return track, report, stored, fence, params, texts, setup, note


def _set_key(proc: SitlProcess, key_file: str, say: Callable[[str], None]) -> tuple[str, str]:
    """Give the fresh SITL the key over serial0 (SETUP_SIGNING); the signed link is serial1: (its URL, a note).

    ArduPilot takes unsigned messages on serial0 whatever the key; on serial1 it then refuses them, so the
    upload, the read-back and every command of the flight (arm, mode) must be signed to be obeyed.
    """
    from gcsplan.upload.signed import setup_signing
    from gcsplan.upload.signing import load_key

    key = load_key(key_file)
    setup = setup_signing(proc.url, key, timeout_s=30.0)
    say(f"SETUP_SIGNING on serial0: the vehicle signs with the key of {key.path} after {setup.confirm_time_s:.1f} s; "
        "flying signed on serial1")
    url = f"tcpout://127.0.0.1:{proc.port + 2}"
    return url, (f"key of {key.path} set on serial0 (SETUP_SIGNING, confirmed by signed heartbeats); upload, read-back "
                 "and commands (arm, AUTO) signed on serial1, which then refuses unsigned messages")


def _close(mav: Any, key_file: str | None) -> None:
    """Close the flight's link; with a key, store the last signing timestamp used beside it."""
    signing = getattr(mav.mav, "signing", None)
    if key_file is not None and signing is not None and signing.sign_outgoing:
        from gcsplan.upload.signing import TimestampStore, load_key

        TimestampStore.beside(load_key(key_file)).save(int(signing.timestamp))
    mav.close()


def _read_back(proc: SitlProcess, fence: bool, key_file: str | None = None,
               names: tuple[str, ...] = PARAM_NAMES
               ) -> tuple[tuple[RawItem, ...], tuple[RawItem, ...], dict[str, float], Any]:
    """Connect with pymavlink after the upload: what the vehicle stores, and its parameters.

    With ``key_file`` the link is serial1, signed: every message sent is signed, only signed ones are read.
    """
    mav = connect(proc.port if key_file is None else proc.port + 2)
    try:
        if key_file is not None:
            from gcsplan.upload.signing import TimestampStore, load_key

            key = load_key(key_file)
            mav.setup_signing(key.secret, sign_outgoing=True, initial_timestamp=TimestampStore.beside(key).next_start())
            # the vehicle's signed heartbeat moves pymavlink's timestamp up to the vehicle's clock (SITL's GPS time
            # runs ahead at speed-up > 1; ArduPilot refuses a new stream more than a minute behind it)
            if mav.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0) is None:
                raise SitlError(f"no signed heartbeat on serial1 (TCP {proc.port + 2}) with the key of {key.path}")
        params = read_params(mav, names)
        stored = download_items(mav)
        stored_fence = download_items(mav, mission_type=MISSION_TYPE_FENCE) if fence else ()
    except BaseException:
        mav.close()
        raise
    return stored, stored_fence, params, mav
