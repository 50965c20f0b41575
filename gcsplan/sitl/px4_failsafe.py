"""A failsafe return flown in PX4 SITL (issue 19, part 4): MISSION to a point of the mission, then Return.

:func:`fly_px4_failsafe` is :func:`gcsplan.sitl.failsafe.fly_failsafe` for PX4: one flight (its own PX4 SITL,
started and stopped by pid, :func:`gcsplan.sitl.px4.px4_running`); the package goes up through the product's path
(mission, fence and rally points by mavsdk, read back: :func:`gcsplan.sitl.px4_run._upload_and_read_back`), the
rally points are read back again with pymavlink, the vehicle is armed in MISSION mode, and when the distance flown
since item ``mission_start_seq`` became active reaches ``trigger_along_m`` the failsafe is triggered:

- ``rtl``: the ground station commands Return (MAV_CMD_NAV_RETURN_TO_LAUNCH, repeated until the vehicle reports
  AUTO.RTL);
- ``gcs``: the ground station stops its HEARTBEAT; with ``NAV_DLL_ACT 2`` (Return; :data:`PX4_GCS_LOSS_PARAMS`)
  PX4's commander switches to Return after ``COM_DL_LOSS_T`` (set to 10 s simulated; the SIH airplane reports
  100). Set once armed in MISSION mode:
  PX4's link-loss time runs in simulated time, so a wall-time gap of the upload would trip it on the ground.

Heartbeats go every 0.05 s wall (0.5 s simulated at speed-up 10). The track (10 Hz requested; relative altitude
too, for the climb PX4's Return may start with) is recorded until the return has run ``return_time_s`` simulated
seconds after the vehicle reported AUTO.RTL. The result is the :class:`~gcsplan.sitl.failsafe.FailsafeFlight` an
ArduPlane flight gives (``params`` holds the RTL parameters read, :data:`PX4_RTL_PARAM_NAMES`).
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

from gcsplan.mavlink.items import MISSION_TYPE_RALLY, MissionPackage
from gcsplan.mavlink.landing import MAV_CMD_NAV_LAND
from gcsplan.sitl.failsafe import FailsafeFlight
from gcsplan.sitl.flight import download_items, send_heartbeat
from gcsplan.sitl.process import SitlError
from gcsplan.sitl.px4 import px4_running
from gcsplan.sitl.px4_flight import arm_in_mission, connect_px4, read_px4_params, set_px4_params
from gcsplan.units import FloatArray

__all__ = ["PX4_GCS_LOSS_PARAMS", "PX4_HOLD_MODE", "PX4_RTL_MODE", "PX4_RTL_PARAM_NAMES", "Px4FailsafeFlight",
           "fly_px4_failsafe"]

#: PX4's custom mode of AUTO.RTL (main mode AUTO 4, sub mode RTL 5)
PX4_RTL_MODE = (4 << 16) | (5 << 24)
#: PX4's custom mode of AUTO.LOITER (Hold: the geofence's GF_ACTION 2, and the failsafe's delay COM_FAIL_ACT_T)
PX4_HOLD_MODE = (4 << 16) | (3 << 24)
#: the parameters a PX4 failsafe flight reads (what the return depends on)
PX4_RTL_PARAM_NAMES = ("RTL_TYPE", "RTL_RETURN_ALT", "RTL_DESCEND_ALT", "RTL_LOITER_RAD", "RTL_LAND_DELAY",
                       "RTL_MIN_DIST", "RTL_CONE_ANG", "NAV_LOITER_RAD", "NAV_ACC_RAD", "NAV_FW_ALT_RAD",
                       "NAV_DLL_ACT", "COM_DL_LOSS_T", "COM_FAIL_ACT_T", "MIS_TKO_LAND_REQ", "FW_T_CLMB_MAX",
                       "FW_AIRSPD_TRIM", "GF_ACTION")
#: the vehicle's own failsafe on a lost ground-station link: Return (NAV_DLL_ACT 2) after COM_DL_LOSS_T
PX4_GCS_LOSS_PARAMS: dict[str, float] = {"NAV_DLL_ACT": 2.0, "COM_DL_LOSS_T": 10.0}
_EARTH_M_PER_DEG = 111_195.0
_MODE_MASK = 0xFFFF0000


@dataclass(frozen=True, slots=True, kw_only=True)
class Px4FailsafeFlight:
    """A PX4 failsafe flight: what an ArduPlane one records, and per sample the relative altitude and PX4's mode."""

    flight: FailsafeFlight
    alt_m: FloatArray = field(repr=False)
    mode: np.ndarray[Any, np.dtype[np.int64]] = field(repr=False)

    def first_after_rtl(self, mode: int) -> float:
        """Simulated seconds from the RTL to the first sample in ``mode`` after it (inf: none)."""
        fl = self.flight
        if fl.rtl_index < 0:
            return math.inf
        hit = np.nonzero(self.mode[fl.rtl_index:] == mode)[0]
        return float(fl.t_s[fl.rtl_index + int(hit[0])] - fl.t_s[fl.rtl_index]) if hit.size else math.inf

    def modes_before_rtl(self) -> tuple[int, ...]:
        """The modes between the trigger and the RTL, in order (PX4 holds COM_FAIL_ACT_T before a failsafe)."""
        fl = self.flight
        if fl.trigger_index < 0 or fl.rtl_index < 0:
            return ()
        return tuple(dict.fromkeys(int(m) for m in self.mode[fl.trigger_index:fl.rtl_index]))


def fly_px4_failsafe(pkg: MissionPackage, *, binary: Path, instance: int, trigger_along_m: float,
                     kind: str = "rtl", speedup: float = 10.0, return_time_s: float = 150.0,
                     mission_start_seq: int = 1, params: dict[str, float] | None = None,
                     progress: Callable[[str], None] | None = None) -> Px4FailsafeFlight:
    """Fly ``pkg`` (profile px4, NAV_TAKEOFF first) in MISSION mode and trigger ``kind`` at ``trigger_along_m``.

    ``params`` (PX4 names) are set before the upload (after ``MIS_TKO_LAND_REQ 0`` for a mission without a
    landing). Returns the flight with its relative altitude and mode per sample. Raises :class:`SitlError`
    when the trigger is never reached, the vehicle never reports AUTO.RTL, or on the usual SITL failures.
    """
    from gcsplan.sitl.px4_run import PX4_FLIGHT_PARAMS, _upload_and_read_back

    if kind not in ("rtl", "gcs"):
        raise SitlError(f"failsafe kind {kind!r}: expected 'rtl' (Return commanded) or 'gcs' (ground-station link "
                        "lost)")
    say = progress or (lambda _t: None)
    landing = bool(pkg.items) and pkg.items[-1].command == MAV_CMD_NAV_LAND
    setup = {**({} if landing else PX4_FLIGHT_PARAMS), **(params or {})}
    sim_budget_s = 3.0 * trigger_along_m / 12.0 + return_time_s + 240.0
    wall_budget_s = 3.0 * sim_budget_s / speedup + 90.0
    home = (pkg.home_lat_deg, pkg.home_lon_deg, pkg.home_alt_m)
    with px4_running(home, binary=binary, instance=instance, speedup=speedup) as proc:
        mav = connect_px4(proc.gcs_url)
        try:
            if setup:
                set_px4_params(mav, setup)
            say(f"failsafe {kind} at {trigger_along_m:.0f} m: PX4 instance {instance} pid {proc.pid}; uploading "
                f"{len(pkg.items)} mission, {len(pkg.fence)} fence, {len(pkg.rally)} rally items")
            report, _stored, _fence = _upload_and_read_back(pkg, proc.url, mav, say)
            rally = download_items(mav, mission_type=MISSION_TYPE_RALLY) if pkg.rally else ()
            got = read_px4_params(mav, PX4_RTL_PARAM_NAMES)
            say(f"read back ({len(rally)} rally points stored); RTL parameters "
                f"{', '.join(f'{k} {v:g}' for k, v in got.items())}; arming in MISSION mode")
            arm_in_mission(mav)
            if kind == "gcs":
                got.update(set_px4_params(mav, PX4_GCS_LOSS_PARAMS))
            say("armed, MISSION: flying to the trigger")
            flight = _record(mav, kind=kind, trigger_along_m=trigger_along_m, start_seq=mission_start_seq,
                             return_time_s=return_time_s, sim_budget_s=sim_budget_s, wall_budget_s=wall_budget_s,
                             say=say)
        finally:
            mav.close()
    note = report.rally_readback.summary() if report.rally_readback is not None else ""
    alt, modes = flight.pop("alt_m"), flight.pop("mode")
    return Px4FailsafeFlight(flight=FailsafeFlight(kind=kind, trigger_along_m=trigger_along_m,
                                                   stored_rally=tuple(rally), params=got, upload_note=note, **flight),
                             alt_m=alt, mode=modes)


def _record(mav: Any, *, kind: str, trigger_along_m: float, start_seq: int, return_time_s: float,
            sim_budget_s: float, wall_budget_s: float, say: Callable[[str], None]) -> dict[str, Any]:
    for msg_id in (33, 30, 42):
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 100_000, 0, 0, 0, 0, 0)
    cols: dict[str, list[float]] = {k: [] for k in ("t", "lat", "lon", "alt", "roll", "ve", "vn", "seq", "mode")}
    texts: list[str] = []
    roll, t_now, mode = 0.0, 0.0, -1
    current, reached = -1, -1
    along, last = 0.0, None
    trigger_i, rtl_i, t_rtl = -1, -1, math.nan
    w0 = time.monotonic()
    last_hb, last_cmd = 0.0, 0.0
    while True:
        now = time.monotonic()
        if (trigger_i < 0 or kind == "rtl") and now - last_hb > 0.05:
            send_heartbeat(mav)
            last_hb = now
        if trigger_i >= 0 and kind == "rtl" and rtl_i < 0 and now - last_cmd > 0.5:
            mav.mav.command_long_send(mav.target_system, mav.target_component,
                                      mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
            last_cmd = now
        if now - w0 > wall_budget_s or (cols["t"] and cols["t"][-1] - cols["t"][0] > sim_budget_s):
            raise SitlError(f"PX4 failsafe flight timeout: {now - w0:.0f} s wall, simulated {t_now:.0f} s, flown "
                            f"{along:.0f} of {trigger_along_m:.0f} m to the trigger, mode {mode:#x}; STATUSTEXT: "
                            f"{'; '.join(texts[-3:])}")
        m = mav.recv_match(blocking=True, timeout=0.05)
        if m is None:
            continue
        typ = m.get_type()
        if typ == "ATTITUDE":
            roll = math.degrees(m.roll)
        elif typ in ("MISSION_CURRENT", "MISSION_ITEM_REACHED"):
            if typ == "MISSION_CURRENT":
                current = int(m.seq)
            else:
                reached = max(reached, int(m.seq))
        elif typ == "STATUSTEXT":
            texts.append(f"{t_now:.1f} s: {m.text}")
        elif typ == "HEARTBEAT" and m.get_srcSystem() == mav.target_system and m.type != mavutil.mavlink.MAV_TYPE_GCS:
            mode = int(m.custom_mode) & _MODE_MASK
            if trigger_i >= 0 and rtl_i < 0 and mode == PX4_RTL_MODE:
                rtl_i, t_rtl = len(cols["t"]), t_now
                say(f"Return at {t_now:.1f} s ({t_now - cols['t'][trigger_i]:.1f} s after the trigger)")
        elif typ == "GLOBAL_POSITION_INT":
            t_now = m.time_boot_ms * 1e-3
            lat, lon = m.lat * 1e-7, m.lon * 1e-7
            seq = max(current, reached + 1)
            if seq >= start_seq and trigger_i < 0:
                if last is not None:
                    along += math.hypot((lat - last[0]) * _EARTH_M_PER_DEG,
                                        (lon - last[1]) * _EARTH_M_PER_DEG * math.cos(math.radians(lat)))
                last = (lat, lon)
            for key, value in (("t", t_now), ("lat", lat), ("lon", lon), ("alt", m.relative_alt * 1e-3),
                               ("roll", roll), ("ve", m.vy * 1e-2), ("vn", m.vx * 1e-2), ("seq", seq),
                               ("mode", mode)):
                cols[key].append(value)
            if trigger_i < 0 and along >= trigger_along_m:
                trigger_i = len(cols["t"]) - 1
                say(f"trigger ({kind}) at {t_now:.1f} s, {along:.0f} m along the mission, item {seq}")
            if rtl_i >= 0 and t_now - t_rtl >= return_time_s:
                break
    return {"t_s": np.array(cols["t"]), "lat_deg": np.array(cols["lat"]), "lon_deg": np.array(cols["lon"]),
            "roll_deg": np.array(cols["roll"]), "ve_m_s": np.array(cols["ve"]), "vn_m_s": np.array(cols["vn"]),
            "seq": np.array(cols["seq"], dtype=np.int64), "trigger_index": trigger_i, "rtl_index": rtl_i,
            "statustext": tuple(texts), "wall_time_s": time.monotonic() - w0,
            "alt_m": np.array(cols["alt"]), "mode": np.array(cols["mode"], dtype=np.int64)}
