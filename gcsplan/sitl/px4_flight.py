"""Fly a mission in PX4 SITL over pymavlink: connect, parameters, arm in MISSION mode (the recording is shared).

The upload goes through the product's path (:mod:`gcsplan.upload.session`, mavsdk on PX4's API port);
this module is the ground station on PX4's GCS port (UDP ``18570 + N``, :attr:`Px4Process.gcs_url`):
:func:`connect_px4` waits for the autopilot's heartbeat, :func:`read_px4_params` / :func:`set_px4_params`
read and set parameters (PX4's 32-bit integers travel bytewise in PARAM_VALUE's float, as PX4 and
QGroundControl encode them), :func:`arm_in_mission` switches to AUTO.MISSION and arms (repeating while the
pre-flight checks refuse, keeping their STATUSTEXT reasons). :func:`gcsplan.sitl.flight.record_flight` and
:func:`gcsplan.sitl.flight.download_items` serve both autopilots.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Mapping
from typing import Any

from pymavlink import mavutil

from gcsplan.sitl.flight import send_heartbeat
from gcsplan.sitl.process import SitlError
from gcsplan.upload.vehicle_params import decode_param_value

__all__ = ["PX4_PARAM_NAMES", "arm_in_mission", "connect_px4", "read_px4_params", "set_px4_params"]

#: the parameters a PX4 flight record keeps (what the PX4 tracking model and the take-off depend on)
PX4_PARAM_NAMES = (
    "NPFG_PERIOD", "NPFG_DAMPING", "NPFG_ROLL_TC", "NPFG_SW_DST_MLT", "NPFG_LB_PERIOD", "NPFG_UB_PERIOD",
    "NPFG_PERIOD_SF", "FW_R_LIM", "FW_PN_R_SLEW_MAX", "FW_R_TC", "NAV_ACC_RAD", "NAV_LOITER_RAD",
    "NAV_FW_ALT_RAD", "FW_AIRSPD_TRIM", "FW_AIRSPD_MIN", "FW_AIRSPD_MAX", "FW_T_CLMB_MAX", "FW_T_SINK_MAX",
    "RWTO_TKOFF", "MIS_TAKEOFF_ALT", "MIS_TKO_LAND_REQ", "MIS_DIST_1WP", "GF_ACTION", "SIM_SPEED_FACTOR",
)
_GCS_SYSTEM = 255
_GCS_COMPONENT = 190
#: MAV_PARAM_TYPE_UINT8 .. MAV_PARAM_TYPE_INT32: integers that PX4 sends bytewise
_INT_TYPES = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
_MAIN_AUTO, _SUB_MISSION = 4, 4


def connect_px4(url: str, *, timeout_s: float = 30.0) -> Any:
    """A pymavlink connection to ``url`` (``udpout:127.0.0.1:18570+N``) once PX4's heartbeat arrived.

    Raises
    ------
    SitlError
        ``no heartbeat …`` when nothing answers within ``timeout_s``.
    """
    mav = mavutil.mavlink_connection(url, source_system=_GCS_SYSTEM, source_component=_GCS_COMPONENT)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        send_heartbeat(mav)
        hb = mav.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None and hb.type != mavutil.mavlink.MAV_TYPE_GCS and hb.autopilot == 12:
            mav.target_system, mav.target_component = hb.get_srcSystem(), hb.get_srcComponent()
            return mav
    mav.close()
    raise SitlError(f"no heartbeat from PX4 on {url} within {timeout_s:g} s")


def _decode(m: Any) -> float:
    return decode_param_value(m.param_value, m.param_type, bytewise=True)


def _read_one(mav: Any, name: str, timeout_s: float) -> Any:
    for _ in range(3):
        mav.mav.param_request_read_send(mav.target_system, mav.target_component, name.encode(), -1)
        end = time.monotonic() + timeout_s / 3
        while time.monotonic() < end:
            m = mav.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.3)
            if m is not None and str(m.param_id).rstrip("\x00") == name:
                return m
    return None


def read_px4_params(mav: Any, names: tuple[str, ...] = PX4_PARAM_NAMES, *, timeout_s: float = 6.0
                    ) -> dict[str, float]:
    """The named parameters (decoded); a name the vehicle lacks is left out."""
    got: dict[str, float] = {}
    for name in names:
        m = _read_one(mav, name, timeout_s)
        if m is not None:
            got[name] = _decode(m)
    return got


def set_px4_params(mav: Any, values: Mapping[str, float], *, timeout_s: float = 10.0) -> dict[str, float]:
    """Set each parameter (integers bytewise, in the type the vehicle reports) and confirm it; the values set.

    Raises
    ------
    SitlError
        A parameter the vehicle does not have, or one it did not confirm with the value sent.
    """
    done: dict[str, float] = {}
    for name, value in values.items():
        cur = _read_one(mav, name, timeout_s)
        if cur is None:
            raise SitlError(f"PX4 has no parameter {name}")
        ptype = int(cur.param_type)
        fmt = _INT_TYPES.get(ptype)
        wire = struct.unpack("<f", struct.pack("<i", round(value)))[0] if fmt else float(value)
        for _ in range(5):
            mav.mav.param_set_send(mav.target_system, mav.target_component, name.encode(), wire, ptype)
            end = time.monotonic() + timeout_s / 5
            m = None
            while time.monotonic() < end:
                m = mav.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.3)
                if m is not None and str(m.param_id).rstrip("\x00") == name:
                    break
                m = None
            if m is not None and math.isclose(_decode(m), float(value), rel_tol=1e-6, abs_tol=1e-6):
                done[name] = _decode(m)
                break
        else:
            raise SitlError(f"PX4 did not confirm {name} = {value:g}")
    return done


def _is_vehicle(mav: Any, m: Any) -> bool:
    return bool(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == mav.target_system
                and m.type != mavutil.mavlink.MAV_TYPE_GCS)


def arm_in_mission(mav: Any, *, timeout_s: float = 60.0) -> list[str]:
    """Switch to AUTO.MISSION, then arm (repeating while the checks refuse): PX4 starts the mission at once.

    Returns the STATUSTEXTs seen. Raises :class:`SitlError` with PX4's last reasons when it is not armed in
    MISSION mode within ``timeout_s`` (wall seconds).
    """
    texts: list[str] = []
    deadline = time.monotonic() + timeout_s
    custom = (_MAIN_AUTO << 16) | (_SUB_MISSION << 24)
    while time.monotonic() < deadline:
        send_heartbeat(mav)
        mav.mav.command_long_send(mav.target_system, mav.target_component, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                  mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, _MAIN_AUTO, _SUB_MISSION,
                                  0, 0, 0, 0)
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            m = mav.recv_match(type=["HEARTBEAT", "STATUSTEXT"], blocking=True, timeout=0.3)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                texts.append(str(m.text))
            elif (_is_vehicle(mav, m) and m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
                  and (m.custom_mode & 0xFFFF0000) == custom):
                return texts
    reasons = "; ".join(dict.fromkeys(t for t in texts if t)) or "no STATUSTEXT from the vehicle"
    raise SitlError(f"PX4 did not arm in MISSION mode within {timeout_s:g} s: {reasons[-600:]}")
