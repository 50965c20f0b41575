"""One PX4 SITL flight of a ``px4`` :class:`~gcsplan.mavlink.items.MissionPackage`, start to stop.

:func:`fly_px4_package` starts PX4 (:func:`gcsplan.sitl.px4.px4_running`) with home at the package's home,
connects the pymavlink ground station, allows a mission without a landing (``MIS_TKO_LAND_REQ`` 0: PX4's
fixed-wing default 2 refuses to arm for a mission that does not land; gcsplan missions end in a loiter),
uploads mission and fence through the product's path (:func:`gcsplan.upload.session.upload_package_sync`,
mavsdk on PX4's API port), reads both back with pymavlink, arms in MISSION mode (PX4 takes off as its
NAV_TAKEOFF says: runway take-off along the line to the take-off item), records the track until the closing
LOITER_UNLIM has been flown a while, and stops PX4 by pid whatever happens. The result is the same
:class:`~gcsplan.sitl.run.FlightRun` an ArduPlane flight gives, so scoring and the report are shared.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.settings import Autopilot
from gcsplan.sitl.flight import download_items, record_flight
from gcsplan.sitl.process import SitlError
from gcsplan.sitl.px4 import px4_running
from gcsplan.sitl.px4_flight import arm_in_mission, connect_px4, read_px4_params, set_px4_params
from gcsplan.sitl.run import FlightRun, path_length_m
from gcsplan.upload.report import UploadReport

__all__ = ["PX4_FLIGHT_PARAMS", "fly_px4_package"]

#: parameters every gcsplan flight sets: a mission without a landing may be flown (issue 19 adds landings)
PX4_FLIGHT_PARAMS = {"MIS_TKO_LAND_REQ": 0.0}
#: uploads and read-backs tried before a flight gives up (module doc of :func:`_upload_and_read_back`)
TRANSFER_ATTEMPTS = 3
#: the SIH airplane's ground speed (measured 13.9 m/s at FW_AIRSPD_TRIM 15), for time budgets
_BUDGET_SPEED_M_S = 12.0


def _upload_and_read_back(pkg: MissionPackage, url: str, mav: Any, say: Callable[[str], None]
                          ) -> tuple[UploadReport, tuple[RawItem, ...], tuple[RawItem, ...]]:
    """Upload (mavsdk) and read back (pymavlink), again up to :data:`TRANSFER_ATTEMPTS` times when a transfer
    broke off.

    PX4's mission protocol times out in simulated time: at speed-up 10 its 5 s transfer timeout is 0.5 s of
    wall time, which a loaded machine can miss (mavsdk then reports PROTOCOL_ERROR or a timeout and PX4 keeps
    its previous mission); a refusal (VehicleRejectedError) or a read-back that differs is not retried.
    """
    from gcsplan.errors import LinkLostError, UploadError, VehicleRejectedError
    from gcsplan.upload.session import upload_package_sync

    for attempt in range(1, TRANSFER_ATTEMPTS + 1):
        try:
            report = upload_package_sync(pkg, url, timeout_s=30.0)
            stored = download_items(mav)
            fence = download_items(mav, mission_type=MISSION_TYPE_FENCE) if pkg.fence else ()
            return report, stored, fence
        except VehicleRejectedError:
            raise
        except (LinkLostError, SitlError, UploadError) as exc:
            if attempt == TRANSFER_ATTEMPTS or "differs from what was sent" in str(exc):
                raise
            say(f"transfer attempt {attempt} broke off ({' '.join(str(exc).split())[:160]}); again")
    raise AssertionError("unreachable")


def fly_px4_package(
    pkg: MissionPackage,
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    loiter_time_s: float | None = None,
    run_dir: Path | None = None,
    params: dict[str, float] | None = None,
    progress: Callable[[str], None] | None = None,
) -> FlightRun:
    """Start PX4 at the package's home, upload and read back mission and fence, fly MISSION, record, stop.

    ``pkg`` (profile ``px4``) must start with a NAV_TAKEOFF and end in a LOITER_UNLIM; the recording ends
    ``loiter_time_s`` (default: one loiter turn) after the loiter became the active item. ``params`` are set
    after :data:`PX4_FLIGHT_PARAMS` (PX4 names).

    Raises
    ------
    SitlError
        Binary or port problems, no heartbeat, a parameter PX4 lacks, arming refused (with PX4's reasons),
        flight timeout.
    UploadError
        When the upload or its read-back failed (``vehicle_state`` says what the vehicle holds).
    """
    say = progress or (lambda _text: None)
    if pkg.profile != Autopilot.PX4:
        raise SitlError(f"PX4 SITL flies px4 missions; {pkg.name!r} is encoded for {pkg.profile} (plan it again "
                        "with --autopilot px4)")
    if not pkg.items or pkg.items[0].command != MAV_CMD_NAV_TAKEOFF:
        raise SitlError(f"{pkg.name!r} does not start with a NAV_TAKEOFF: PX4 SITL starts on the ground")
    if pkg.items[-1].command != MAV_CMD_NAV_LOITER_UNLIM:
        raise SitlError(f"{pkg.name!r} has no closing LOITER_UNLIM: after its last item PX4 would return to launch "
                        "across whatever lies between")
    loiter_seq = pkg.items[-1].seq
    if loiter_time_s is None:
        radius = abs(pkg.items[-1].param3) or 80.0
        loiter_time_s = max(20.0, 2.0 * math.pi * radius / _BUDGET_SPEED_M_S)
    sim_timeout_s = 2.0 * path_length_m(pkg.items) / _BUDGET_SPEED_M_S + loiter_time_s + 240.0
    wall_timeout_s = 3.0 * sim_timeout_s / speedup + 60.0
    home = (pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m)
    t0 = time.monotonic()
    say(f"starting PX4 SITL instance {instance} (SIH fixed wing, speed-up {speedup:g}) at {home[0]:.6f}, "
        f"{home[1]:.6f}")
    with px4_running(home, binary=binary, instance=instance, speedup=speedup, run_dir=run_dir) as proc:
        mav = connect_px4(proc.gcs_url)
        try:
            set_px4_params(mav, {**PX4_FLIGHT_PARAMS, **(params or {})})
            reported = read_px4_params(mav)
            say(f"PX4 pid {proc.pid}; uploading {len(pkg.items)} mission and {len(pkg.fence)} fence items to "
                f"{proc.url}")
            report, stored, fence = _upload_and_read_back(pkg, proc.url, mav, say)
            setup = time.monotonic() - t0
            say("read back; arming in MISSION mode")
            texts = arm_in_mission(mav)
            say("armed: taking off")
            track = record_flight(
                mav, loiter_seq=loiter_seq, loiter_time_s=loiter_time_s, sim_timeout_s=sim_timeout_s,
                wall_timeout_s=wall_timeout_s,
                progress=lambda t, seq: say(f"flying: simulated {t:.0f} s, mission item {seq} of {loiter_seq}"))
        finally:
            mav.close()
    say(f"flight recorded: {track.t_s.shape[0]} samples, {track.wall_time_s:.1f} s wall; PX4 stopped")
    return FlightRun(package=pkg, upload=report, stored_mission=stored, stored_fence=fence, params=reported,
                     track=track, prearm_text=tuple(texts), instance=instance, speedup=speedup, setup_wall_s=setup)
