"""Fly a mission in ArduPlane SITL over pymavlink: parameters, read-back, arm, AUTO, record the track.

The upload itself goes through the product's path (:mod:`gcsplan.upload.session`, mavsdk); this
module is the ground station that comes after it, on the same TCP port (SITL serves one client at
a time): :func:`connect` waits for the autopilot's heartbeat, :func:`read_params` reads the
navigation parameters, :func:`download_items` reads what the vehicle really stores (an independent
parser of the mission protocol, not mavsdk), :func:`arm_and_auto` arms (retrying while pre-arm
checks fail, keeping the STATUSTEXT reasons) and switches to AUTO, and :func:`record_flight` records
GLOBAL_POSITION_INT, ATTITUDE, MISSION_CURRENT (and CAMERA_FEEDBACK) until the closing loiter has been flown a while.
Times are the autopilot's boot time (simulated seconds).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink import mavutil

from gcsplan.mavlink.items import MISSION_TYPE_MISSION, RawItem
from gcsplan.sitl.process import SitlError
from gcsplan.units import FloatArray, deg_e7_to_deg

__all__ = [
    "PARAM_NAMES",
    "FlightTrack",
    "arm_and_auto",
    "connect",
    "download_items",
    "read_params",
    "record_flight",
    "send_heartbeat",
]

#: the parameters a flight record keeps (what the tracking model and the take-off depend on)
PARAM_NAMES = (
    "NAVL1_PERIOD", "NAVL1_DAMPING", "NAVL1_XTRACK_I", "WP_RADIUS", "WP_LOITER_RAD", "ROLL_LIMIT_DEG",
    "AIRSPEED_CRUISE", "RLL2SRV_TCONST", "RLL2SRV_RMAX", "TKOFF_ALT", "TKOFF_LVL_ALT", "SIM_WIND_SPD",
    "SIM_WIND_DIR", "FENCE_ENABLE", "SIM_SPEEDUP",
)
_GCS_SYSTEM = 255
_GCS_COMPONENT = 190
#: GLOBAL_POSITION_INT, ATTITUDE, MISSION_CURRENT
_STREAMS = (33, 30, 42)


def send_heartbeat(mav: Any) -> None:
    """A ground-station HEARTBEAT (the vehicle answers a link it has heard from)."""
    mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def connect(port: int, *, timeout_s: float = 30.0) -> Any:
    """A pymavlink connection to ``tcp:127.0.0.1:port`` once the autopilot's heartbeat arrived.

    Raises
    ------
    SitlError
        ``no heartbeat …`` when nothing answers within ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    last: Exception | None = None
    while time.monotonic() < deadline:
        try:
            mav = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=_GCS_SYSTEM,
                                             source_component=_GCS_COMPONENT, autoreconnect=False)
            break
        except OSError as exc:
            last = exc
            time.sleep(0.3)
    else:
        raise SitlError(f"no heartbeat: cannot connect to tcp:127.0.0.1:{port} within {timeout_s:g} s ({last})")
    while time.monotonic() < deadline:
        send_heartbeat(mav)
        hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
        if hb is not None and hb.type != mavutil.mavlink.MAV_TYPE_GCS:
            mav.target_system, mav.target_component = hb.get_srcSystem(), hb.get_srcComponent()
            return mav
    mav.close()
    raise SitlError(f"no heartbeat from the autopilot on tcp:127.0.0.1:{port} within {timeout_s:g} s")


def read_params(mav: Any, names: tuple[str, ...] = PARAM_NAMES, *, timeout_s: float = 5.0) -> dict[str, float]:
    """The named parameters (PARAM_REQUEST_READ each, retried); a name the vehicle lacks is left out."""
    got: dict[str, float] = {}
    for name in names:
        for _ in range(3):
            mav.mav.param_request_read_send(mav.target_system, mav.target_component, name.encode(), -1)
            end = time.monotonic() + timeout_s / 3
            while time.monotonic() < end and name not in got:
                m = mav.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.3)
                if m is not None:
                    got[str(m.param_id).rstrip("\x00")] = float(m.param_value)
            if name in got:
                break
    return {n: got[n] for n in names if n in got}


def download_items(mav: Any, *, mission_type: int = MISSION_TYPE_MISSION, timeout_s: float = 20.0
                   ) -> tuple[RawItem, ...]:
    """What the vehicle stores (MISSION_REQUEST_LIST / MISSION_REQUEST_INT), as :class:`RawItem`.

    A transfer the vehicle stops answering (PX4 refuses a new one while the upload's read-back is still open
    on another link) is started again from MISSION_REQUEST_LIST after three unanswered requests.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        mav.mav.mission_request_list_send(mav.target_system, mav.target_component, mission_type)
        m = mav.recv_match(type="MISSION_COUNT", blocking=True, timeout=1.0)
        if m is None or getattr(m, "mission_type", 0) != mission_type:
            continue
        count = int(m.count)
        out: list[RawItem] = []
        misses = 0
        while len(out) < count and misses < 3 and time.monotonic() < deadline:
            mav.mav.mission_request_int_send(mav.target_system, mav.target_component, len(out), mission_type)
            r = mav.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=1.0)
            if r is None or r.seq != len(out) or getattr(r, "mission_type", 0) != mission_type:
                misses += 1
                continue
            misses = 0
            out.append(RawItem(seq=r.seq, frame=r.frame, command=r.command, current=r.current,
                               autocontinue=r.autocontinue, param1=float(r.param1), param2=float(r.param2),
                               param3=float(r.param3), param4=float(r.param4), x=int(r.x), y=int(r.y),
                               z=float(r.z), mission_type=mission_type))
        if len(out) == count:
            mav.mav.mission_ack_send(mav.target_system, mav.target_component, 0, mission_type)
            return tuple(out)
    raise SitlError(f"read-back (mission_type {mission_type}): the vehicle did not send its items within "
                    f"{timeout_s:g} s")


def wait_for_home(mav: Any, *, timeout_s: float = 60.0) -> tuple[float, float]:
    """Wait until the vehicle has a home position (GPS fix and EKF origin); its (lat_deg, lon_deg).

    Until then ArduPlane's mission item 0 reads back as 0, 0. Raises :class:`SitlError` after
    ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                  mavutil.mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
        m = mav.recv_match(type="HOME_POSITION", blocking=True, timeout=1.0)
        if m is not None and (m.latitude != 0 or m.longitude != 0):
            return deg_e7_to_deg(m.latitude), deg_e7_to_deg(m.longitude)
    raise SitlError(f"the vehicle reported no home position within {timeout_s:g} s (no GPS fix / EKF origin)")


def _is_vehicle_heartbeat(mav: Any, m: Any) -> bool:
    return bool(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == mav.target_system
                and m.type != mavutil.mavlink.MAV_TYPE_GCS)


def arm_and_auto(mav: Any, *, timeout_s: float = 60.0) -> list[str]:
    """Arm (repeating the command while pre-arm checks refuse), then switch to AUTO.

    Returns the STATUSTEXTs seen. Raises :class:`SitlError` ``arming refused …`` with the vehicle's
    last STATUSTEXT reasons when it is not armed within ``timeout_s`` (wall seconds).
    """
    texts: list[str] = []
    deadline = time.monotonic() + timeout_s
    armed = False
    while not armed and time.monotonic() < deadline:
        send_heartbeat(mav)
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            m = mav.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.3)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                texts.append(str(m.text))
            elif _is_vehicle_heartbeat(mav, m) and m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                armed = True
                break
    if not armed:
        reasons = "; ".join(dict.fromkeys(t for t in texts if t)) or "no STATUSTEXT from the vehicle"
        raise SitlError(f"arming refused within {timeout_s:g} s: {reasons[-600:]}")
    auto = mav.mode_mapping()["AUTO"]
    end = time.monotonic() + 15.0
    while time.monotonic() < end:
        mav.mav.set_mode_send(mav.target_system, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, auto)
        m = mav.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.5)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            texts.append(str(m.text))
        elif _is_vehicle_heartbeat(mav, m) and m.custom_mode == auto:
            return texts
    raise SitlError(f"the vehicle did not enter AUTO; STATUSTEXT: {'; '.join(texts[-5:])}")


@dataclass(slots=True)
class FlightTrack:
    """A recorded flight, one row per GLOBAL_POSITION_INT (simulated time ``t_s``).

    ``roll_deg`` is the latest ATTITUDE, ``seq`` the latest MISSION_CURRENT at that time; ``ve_m_s`` and
    ``vn_m_s`` the ground velocity east and north (GLOBAL_POSITION_INT ``vy``, ``vx``); ``statustext``
    holds (time, text) pairs; ``loiter_reached_s`` when the last item became active; ``camera_feedback`` one
    (time, lat_deg, lon_deg, image index) row per CAMERA_FEEDBACK (180, a picture the camera took: issue 22).
    """

    t_s: FloatArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    alt_m: FloatArray
    roll_deg: FloatArray
    seq: np.ndarray[Any, np.dtype[np.int64]]
    ve_m_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    vn_m_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    statustext: list[tuple[float, str]] = field(default_factory=list)
    loiter_reached_s: float = math.nan
    wall_time_s: float = 0.0
    camera_feedback: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))


def _request_streams(mav: Any, hz: float) -> None:
    for msg_id in _STREAMS:
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, int(1e6 / hz),
                                  0, 0, 0, 0, 0)


def record_flight(
    mav: Any,
    *,
    loiter_seq: int,
    loiter_time_s: float,
    sim_timeout_s: float,
    wall_timeout_s: float,
    hz: float = 10.0,
    progress: Any = None,
) -> FlightTrack:
    """Record until item ``loiter_seq`` (the closing loiter) has been active for ``loiter_time_s``.

    ``progress(t_s, seq)`` is called about once per simulated 10 s. Raises :class:`SitlError`
    ``flight timeout …`` after ``sim_timeout_s`` of simulated or ``wall_timeout_s`` of wall time.
    """
    _request_streams(mav, hz)
    cols: dict[str, list[float]] = {k: [] for k in ("t", "lat", "lon", "alt", "roll", "seq", "ve", "vn")}
    texts: list[tuple[float, str]] = []
    shots: list[tuple[float, float, float, float]] = []
    roll, seq, t_now, t_loiter = 0.0, -1, 0.0, math.nan
    current, reached = -1, -1
    t_first: float | None = None
    w0 = time.monotonic()
    last_hb = 0.0
    next_report = 0.0
    while True:
        now = time.monotonic()
        if now - last_hb > 1.0:
            send_heartbeat(mav)
            last_hb = now
        if now - w0 > wall_timeout_s:
            raise SitlError(f"flight timeout: {wall_timeout_s:.0f} s of wall time (simulated {t_now:.0f} s, "
                            f"at mission item {seq}, loiter is item {loiter_seq})")
        m = mav.recv_match(blocking=True, timeout=1.0)
        if m is None:
            continue
        kind = m.get_type()
        if kind == "ATTITUDE":
            roll = math.degrees(m.roll)
        elif kind in ("MISSION_CURRENT", "MISSION_ITEM_REACHED"):
            # PX4 streams MISSION_CURRENT at about 1 Hz whatever interval is asked for, but sends
            # MISSION_ITEM_REACHED the moment an item is reached (and repeats it): the active item is the later
            if kind == "MISSION_CURRENT":
                current = int(m.seq)
                if current <= 1 < reached:  # the mission was restarted: forget what was reached
                    reached = -1
            else:
                reached = max(reached, int(m.seq))
            seq = max(current, reached + 1)
            if seq == loiter_seq and math.isnan(t_loiter):
                t_loiter = t_now
        elif kind == "STATUSTEXT":
            texts.append((t_now, str(m.text)))
        elif kind == "CAMERA_FEEDBACK":
            shots.append((t_now, m.lat * 1e-7, m.lng * 1e-7, float(m.img_idx)))
        elif kind == "GLOBAL_POSITION_INT":
            t_now = m.time_boot_ms * 1e-3
            t_first = t_now if t_first is None else t_first
            for key, value in (("t", t_now), ("lat", m.lat * 1e-7), ("lon", m.lon * 1e-7),
                               ("alt", m.relative_alt * 1e-3), ("roll", roll), ("seq", seq), ("ve", m.vy * 1e-2),
                               ("vn", m.vx * 1e-2)):
                cols[key].append(value)
            if progress is not None and t_now >= next_report:
                progress(t_now, seq)
                next_report = t_now + 10.0
            if not math.isnan(t_loiter) and t_now - t_loiter >= loiter_time_s:
                break
            if t_now - t_first > sim_timeout_s:
                raise SitlError(f"flight timeout: {sim_timeout_s:.0f} s of simulated time at mission item {seq} "
                                f"(loiter is item {loiter_seq}); STATUSTEXT: "
                                f"{'; '.join(t for _, t in texts[-3:])}")
    return FlightTrack(
        t_s=np.array(cols["t"]), lat_deg=np.array(cols["lat"]), lon_deg=np.array(cols["lon"]),
        alt_m=np.array(cols["alt"]), roll_deg=np.array(cols["roll"]), seq=np.array(cols["seq"], dtype=np.int64),
        ve_m_s=np.array(cols["ve"]), vn_m_s=np.array(cols["vn"]), statustext=texts, loiter_reached_s=t_loiter,
        wall_time_s=time.monotonic() - w0, camera_feedback=np.array(shots, dtype=float).reshape(-1, 4),
    )
