"""A failsafe return flown in ArduPlane SITL (issue 19, part 4): AUTO to a point of the mission, then RTL.

:func:`fly_failsafe` is one flight (its own SITL, started and stopped by pid): the package is uploaded through
the product's path (mission, fence and rally points, read back), the vehicle armed in AUTO, and when the
distance flown since the mission part began (the first planned waypoint active after the take-off) reaches
``trigger_along_m`` the failsafe is triggered:

- ``rtl``: the ground station commands RTL (SET_MODE custom mode 11);
- ``gcs``: the ground station stops its HEARTBEAT; with ``FS_GCS_ENABL 1`` and ``FS_LONG_ACTN 1``
  (:data:`GCS_LOSS_PARAMS`) the vehicle's own long failsafe switches to RTL after ``FS_LONG_TIMEOUT`` (5 s; the
  short failsafe, ``FS_SHORT_ACTN 0``, keeps AUTO). Telemetry keeps streaming. The parameters are set (PARAM_SET,
  read back) once the vehicle is armed in AUTO: set at boot, the gap between the upload's link and this one
  already trips the failsafe on the ground (RTL, which ArduPlane refuses to arm in; measured).

The track is recorded until the return has run ``return_time_s`` of simulated time after the vehicle reported
RTL, or until it disarmed after the RTL (a mission with a landing: ``RTL_AUTOLAND 1`` flies on through the landing
sequence to the touchdown, and ArduPlane disarms once landed). One flight per trigger: a return from one point and
a fresh flight to the next is the only state that is the mission's own at each point (a resumed mission would
start the next leg from the rally point).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.sitl.flight import arm_and_auto, send_heartbeat
from gcsplan.sitl.process import SitlError, sitl_running
from gcsplan.units import FloatArray

__all__ = ["GCS_LOSS_PARAMS", "RTL_JUMP_TEXTS", "RTL_MODE", "FailsafeFlight", "fly_failsafe"]

#: ArduPlane's custom mode number of RTL
RTL_MODE = 11
#: what ArduPlane says when its RTL goes straight on to AUTO (RTL_AUTOLAND 4, the return path: often within one
#: heartbeat, so no heartbeat shows mode 11; measured in 1 of 60 flights of tools/bench_landing.py)
RTL_JUMP_TEXTS = ("Return path started",)
#: the vehicle's own failsafe on a lost ground-station link: RTL after FS_LONG_TIMEOUT in AUTO too
GCS_LOSS_PARAMS: dict[str, float] = {"FS_GCS_ENABL": 1.0, "FS_LONG_ACTN": 1.0, "FS_LONG_TIMEOUT": 5.0}
_STREAMS = (33, 30, 42)
_EARTH_M_PER_DEG = 111_195.0


@dataclass(frozen=True, slots=True, kw_only=True)
class FailsafeFlight:
    """One failsafe flight: the 10 Hz track, where the trigger and the RTL came, the rally points stored."""

    kind: str
    trigger_along_m: float
    t_s: FloatArray = field(repr=False)
    lat_deg: FloatArray = field(repr=False)
    lon_deg: FloatArray = field(repr=False)
    roll_deg: FloatArray = field(repr=False)
    ve_m_s: FloatArray = field(repr=False)
    vn_m_s: FloatArray = field(repr=False)
    seq: np.ndarray[Any, np.dtype[np.int64]] = field(repr=False)
    trigger_index: int
    rtl_index: int
    stored_rally: tuple[RawItem, ...]
    params: dict[str, float]
    statustext: tuple[str, ...]
    wall_time_s: float
    upload_note: str = ""


def fly_failsafe(pkg: MissionPackage, *, binary: Path, instance: int, trigger_along_m: float, kind: str = "rtl",
                 speedup: float = 10.0, home_heading_deg: float = 0.0, return_time_s: float = 150.0,
                 mission_start_seq: int = 2, extra_defaults: tuple[str, ...] = (),
                 progress: Callable[[str], None] | None = None) -> FailsafeFlight:
    """Fly ``pkg`` (home, NAV_TAKEOFF, …) in AUTO and trigger ``kind`` ("rtl" or "gcs") at ``trigger_along_m``.

    ``mission_start_seq`` is the item whose becoming active starts the distance count (the first planned
    waypoint after the take-off). Raises :class:`SitlError` when the trigger is never reached, the vehicle
    never enters RTL, or on the usual SITL failures.
    """
    from gcsplan.sitl.run import _read_back, upload_when_ready

    if kind not in ("rtl", "gcs"):
        raise SitlError(f"failsafe kind {kind!r}: expected 'rtl' (RTL commanded) or 'gcs' (ground-station link lost)")
    say = progress or (lambda _t: None)
    home = (pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m, home_heading_deg)
    sim_budget_s = 3.0 * trigger_along_m / 20.0 + return_time_s + 240.0
    wall_budget_s = 3.0 * sim_budget_s / speedup + 60.0
    with sitl_running(home, binary=binary, instance=instance, speedup=speedup, extra_defaults=extra_defaults
                      ) as proc:
        say(f"failsafe {kind} at {trigger_along_m:.0f} m: SITL instance {instance} pid {proc.pid}; uploading "
            f"{len(pkg.items)} mission, {len(pkg.fence)} fence, {len(pkg.rally)} rally items")
        report = upload_when_ready(pkg, proc.url)
        names = ("WP_LOITER_RAD", "RTL_RADIUS", "RTL_ALTITUDE", "RALLY_LIMIT_KM", "RALLY_INCL_HOME", "RALLY_TOTAL",
                 "RTL_AUTOLAND", *GCS_LOSS_PARAMS)
        _stored, _fence, params, mav = _read_back(proc, False, None, names)
        try:
            from gcsplan.mavlink.items import MISSION_TYPE_RALLY
            from gcsplan.sitl.flight import download_items

            rally = download_items(mav, mission_type=MISSION_TYPE_RALLY) if pkg.rally else ()
            say(f"read back ({len(rally)} rally points stored); arming")
            arm_and_auto(mav)
            say("armed, AUTO: flying to the trigger")
            flight = _record(mav, params, kind=kind, trigger_along_m=trigger_along_m, start_seq=mission_start_seq,
                             return_time_s=return_time_s, sim_budget_s=sim_budget_s, wall_budget_s=wall_budget_s,
                             say=say)
        finally:
            mav.close()
    note = report.rally_readback.summary() if report.rally_readback is not None else ""
    return FailsafeFlight(kind=kind, trigger_along_m=trigger_along_m, stored_rally=tuple(rally), params=params,
                          upload_note=note, **flight)


def _record(mav: Any, params: dict[str, float], *, kind: str, trigger_along_m: float, start_seq: int,
            return_time_s: float, sim_budget_s: float, wall_budget_s: float, say: Callable[[str], None]
            ) -> dict[str, Any]:
    for msg_id in _STREAMS:
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 100_000, 0, 0, 0, 0, 0)
    cols: dict[str, list[float]] = {k: [] for k in ("t", "lat", "lon", "roll", "ve", "vn", "seq")}
    texts: list[str] = []
    roll, seq, mode = 0.0, -1, -1
    along, last = 0.0, None
    trigger_i, rtl_i, t_rtl, t_now = -1, -1, math.nan, 0.0
    w0 = time.monotonic()
    last_hb, last_cmd = 0.0, 0.0
    # the GCS failsafe times out in simulated time: at speed-up 20 a heartbeat a second (wall) would be 20 s apart
    beat_s = 1.0 if kind == "rtl" else 0.05
    if kind == "gcs":  # set now (heartbeats flowing), not at boot: the gap after the upload would trip it on the ground
        send_heartbeat(mav)
        for name, value in GCS_LOSS_PARAMS.items():
            mav.mav.param_set_send(mav.target_system, mav.target_component, name.encode(), float(value),
                                   mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    while True:
        now = time.monotonic()
        if (trigger_i < 0 or kind == "rtl") and now - last_hb > beat_s:
            send_heartbeat(mav)
            last_hb = now
        if trigger_i >= 0 and kind == "rtl" and rtl_i < 0 and now - last_cmd > 0.5:
            mav.mav.set_mode_send(mav.target_system, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, RTL_MODE)
            last_cmd = now
        over = now - w0 > wall_budget_s or (cols["t"] and cols["t"][-1] - cols["t"][0] > sim_budget_s)
        if over and rtl_i >= 0:  # the return is on record: score what was flown (a landing that did not disarm)
            say(f"failsafe flight budget spent {t_now - t_rtl:.0f} s after the RTL (mode {mode}): recording ends")
            break
        if over:
            raise SitlError(f"failsafe flight timeout: {now - w0:.0f} s wall, simulated {t_now:.0f} s, flown "
                            f"{along:.0f} of {trigger_along_m:.0f} m to the trigger, mode {mode}")
        m = mav.recv_match(blocking=True, timeout=1.0)
        if m is None:
            continue
        typ = m.get_type()
        if typ == "ATTITUDE":
            roll = math.degrees(m.roll)
        elif typ == "MISSION_CURRENT":
            seq = int(m.seq)
        elif typ == "PARAM_VALUE":
            params[str(m.param_id).rstrip("\x00")] = float(m.param_value)
        elif typ == "STATUSTEXT":
            texts.append(f"{t_now:.1f} s: {m.text}")
            if trigger_i >= 0 and rtl_i < 0 and any(k in str(m.text) for k in RTL_JUMP_TEXTS):
                # RTL jumped on to AUTO at once: a heartbeat may never have shown mode 11
                rtl_i, t_rtl = len(cols["t"]), t_now
                say(f"RTL at {t_now:.1f} s ({m.text!s}; {t_now - cols['t'][trigger_i]:.1f} s after the trigger)")
        elif typ == "HEARTBEAT" and m.get_srcSystem() == mav.target_system and m.type != mavutil.mavlink.MAV_TYPE_GCS:
            mode = int(m.custom_mode)
            if trigger_i >= 0 and rtl_i < 0 and mode == RTL_MODE:
                rtl_i, t_rtl = len(cols["t"]), t_now
                say(f"RTL at {t_now:.1f} s ({t_now - cols['t'][trigger_i]:.1f} s after the trigger)")
            if rtl_i >= 0 and not m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                say(f"disarmed at {t_now:.1f} s ({t_now - t_rtl:.1f} s after the RTL): landed")
                break
        elif typ == "GLOBAL_POSITION_INT":
            t_now = m.time_boot_ms * 1e-3
            lat, lon = m.lat * 1e-7, m.lon * 1e-7
            if seq >= start_seq and trigger_i < 0:
                if last is not None:
                    along += math.hypot((lat - last[0]) * _EARTH_M_PER_DEG,
                                        (lon - last[1]) * _EARTH_M_PER_DEG * math.cos(math.radians(lat)))
                last = (lat, lon)
            for key, value in (("t", t_now), ("lat", lat), ("lon", lon), ("roll", roll), ("ve", m.vy * 1e-2),
                               ("vn", m.vx * 1e-2), ("seq", seq)):
                cols[key].append(value)
            if trigger_i < 0 and along >= trigger_along_m:
                wrong = {k: params.get(k) for k, v in GCS_LOSS_PARAMS.items() if kind == "gcs" and params.get(k) != v}
                if wrong:
                    raise SitlError(f"the vehicle did not take the link-loss failsafe parameters {GCS_LOSS_PARAMS}: "
                                    f"it holds {wrong}")
                trigger_i = len(cols["t"]) - 1
                say(f"trigger ({kind}) at {t_now:.1f} s, {along:.0f} m along the mission, item {seq}")
            if rtl_i >= 0 and t_now - t_rtl >= return_time_s:
                break
    return {"t_s": np.array(cols["t"]), "lat_deg": np.array(cols["lat"]), "lon_deg": np.array(cols["lon"]),
            "roll_deg": np.array(cols["roll"]), "ve_m_s": np.array(cols["ve"]), "vn_m_s": np.array(cols["vn"]),
            "seq": np.array(cols["seq"], dtype=np.int64), "trigger_index": trigger_i, "rtl_index": rtl_i,
            "statustext": tuple(texts), "wall_time_s": time.monotonic() - w0}
