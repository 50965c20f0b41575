"""What the simulated vehicle emulates of an autopilot: limits, timing and which items it accepts.

How an accepted item is *stored* is :mod:`gcsplan.upload.storage` (the model the read-back
tolerances use too); this module holds the rest of the behaviour: the heartbeat identity, the item
limit (:func:`gcsplan.upload.storage.mission_capacity`), whether item 0 is home, which request
message it uses, whether an upload is atomic, its retry timing, and :func:`check_item`, the
MAV_MISSION_RESULT it refuses an item with.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.errors import GcsplanError
from gcsplan.mavlink.items import RawItem
from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg
from gcsplan.upload.storage import fence_rally_capacity, home_in_item0, mission_capacity

__all__ = [
    "AUTOPILOTS",
    "DEFAULT_HOME_ALT_M",
    "DEFAULT_HOME_LAT_DEG",
    "DEFAULT_HOME_LON_DEG",
    "MISSION_TYPE_NAMES",
    "SimVehicleError",
    "VehicleModel",
    "check_autopilot",
    "check_item",
    "log_item",
    "vehicle_model",
]

#: ``--autopilot`` choices: ``ardupilot``/``px4`` are the pymavlink vehicle, ``generic`` MissionRawServer.
AUTOPILOTS: tuple[str, ...] = tuple(a.value for a in Autopilot)

#: Default home (PX4/ArduPilot SITL default location near Zürich), metres AMSL.
DEFAULT_HOME_LAT_DEG = 47.3977419
DEFAULT_HOME_LON_DEG = 8.5455938
DEFAULT_HOME_ALT_M = 488.0

MISSION_TYPE_NAMES = {
    mavlink2.MAV_MISSION_TYPE_MISSION: "mission",
    mavlink2.MAV_MISSION_TYPE_FENCE: "fence",
    mavlink2.MAV_MISSION_TYPE_RALLY: "rally",
}

_ARDUPILOT_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_MISSION,
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
_PX4_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_MISSION,
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)
_M = mavlink2
#: commands PX4 accepts in a global frame (MavlinkMissionManager::parse_mavlink_mission_item); any other,
#: e.g. NAV_LOITER_TURNS or DO_CHANGE_SPEED in frame 6, is refused MAV_MISSION_UNSUPPORTED (observed)
_PX4_GLOBAL_COMMANDS = frozenset(
    {
        _M.MAV_CMD_NAV_WAYPOINT, _M.MAV_CMD_NAV_LOITER_UNLIM, _M.MAV_CMD_NAV_LOITER_TIME, _M.MAV_CMD_NAV_LAND,
        _M.MAV_CMD_NAV_TAKEOFF, _M.MAV_CMD_NAV_LOITER_TO_ALT, _M.MAV_CMD_NAV_ROI, _M.MAV_CMD_DO_SET_ROI,
        _M.MAV_CMD_DO_SET_ROI_LOCATION, _M.MAV_CMD_NAV_VTOL_TAKEOFF, _M.MAV_CMD_NAV_VTOL_LAND,
        _M.MAV_CMD_CONDITION_GATE, _M.MAV_CMD_NAV_FENCE_RETURN_POINT,
        _M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, _M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        _M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, _M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, _M.MAV_CMD_NAV_RALLY_POINT,
    }
)
#: commands PX4 accepts in MAV_FRAME_MISSION (any other, e.g. NAV_WAYPOINT in frame 2: UNSUPPORTED, observed)
_PX4_MISSION_FRAME_COMMANDS = frozenset(
    {
        _M.MAV_CMD_DO_JUMP, _M.MAV_CMD_NAV_ROI, _M.MAV_CMD_DO_SET_ROI, _M.MAV_CMD_DO_WINCH, _M.MAV_CMD_DO_GRIPPER,
        _M.MAV_CMD_DO_CHANGE_SPEED, _M.MAV_CMD_DO_SET_HOME, _M.MAV_CMD_DO_LAND_START, _M.MAV_CMD_DO_TRIGGER_CONTROL,
        _M.MAV_CMD_DO_DIGICAM_CONTROL, _M.MAV_CMD_DO_MOUNT_CONFIGURE, _M.MAV_CMD_DO_MOUNT_CONTROL,
        _M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, _M.MAV_CMD_SET_CAMERA_FOCUS, _M.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
        _M.MAV_CMD_IMAGE_START_CAPTURE, _M.MAV_CMD_IMAGE_STOP_CAPTURE, _M.MAV_CMD_VIDEO_START_CAPTURE,
        _M.MAV_CMD_VIDEO_STOP_CAPTURE, _M.MAV_CMD_DO_CONTROL_VIDEO, _M.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
        _M.MAV_CMD_OBLIQUE_SURVEY, _M.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL, _M.MAV_CMD_SET_CAMERA_MODE,
        _M.MAV_CMD_DO_VTOL_TRANSITION, _M.MAV_CMD_NAV_DELAY, _M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        _M.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET, _M.MAV_CMD_DO_SET_ROI_NONE, _M.MAV_CMD_CONDITION_DELAY,
        _M.MAV_CMD_CONDITION_DISTANCE, _M.MAV_CMD_DO_SET_ACTUATOR,
    }
)
# ArduPilot accepts NaN only in param4 of these (AP_Mission sanity_check_params).
_NAN_P4_OK = frozenset(
    {
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LAND,
        mavlink2.MAV_CMD_NAV_TAKEOFF,
        mavlink2.MAV_CMD_NAV_VTOL_TAKEOFF,
    }
)
_INVALID_PARAM = (
    mavlink2.MAV_MISSION_INVALID_PARAM1,
    mavlink2.MAV_MISSION_INVALID_PARAM2,
    mavlink2.MAV_MISSION_INVALID_PARAM3,
    mavlink2.MAV_MISSION_INVALID_PARAM4,
)
_FENCE_CIRCLES = frozenset({mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION})


class SimVehicleError(GcsplanError, RuntimeError):
    """The simulated vehicle could not start (bad URL, port in use, ...)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleModel:
    """What the pymavlink vehicle emulates of one autopilot.

    ``mission_limit`` counts every stored mission item (ArduPilot: home included); ``fence_limit`` and
    ``rally_limit`` the fence and rally items (None: not limited).
    ``request_interval_s`` is how long the vehicle waits for a requested item before it
    asks again; ``upload_timeout_s`` is how long it waits without progress before it
    cancels an upload.
    """

    autopilot: Autopilot
    mav_autopilot: int
    mission_limit: int | None
    fence_limit: int | None
    rally_limit: int | None
    home_in_item0: bool
    legacy_request: bool
    atomic_upload: bool
    request_interval_s: float
    upload_timeout_s: float
    flight_sw_version: int


def _unknown(autopilot: str) -> SimVehicleError:
    return SimVehicleError(f"unknown sim-vehicle autopilot {autopilot!r}; expected one of {', '.join(AUTOPILOTS)}")


def check_autopilot(autopilot: str) -> None:
    """Raise SimVehicleError unless ``autopilot`` is one of :data:`AUTOPILOTS`."""
    if autopilot not in AUTOPILOTS:
        raise _unknown(autopilot)


_MODELS: dict[str, VehicleModel] = {
    # ArduPilot MissionItemProtocol: resend MISSION_REQUEST every 1 s, give up after 8 s.
    Autopilot.ARDUPILOT: VehicleModel(
        autopilot=Autopilot.ARDUPILOT,
        mav_autopilot=mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
        mission_limit=mission_capacity(Autopilot.ARDUPILOT),
        fence_limit=fence_rally_capacity(Autopilot.ARDUPILOT, mavlink2.MAV_MISSION_TYPE_FENCE),
        rally_limit=fence_rally_capacity(Autopilot.ARDUPILOT, mavlink2.MAV_MISSION_TYPE_RALLY),
        home_in_item0=home_in_item0(Autopilot.ARDUPILOT),
        legacy_request=True,
        atomic_upload=False,
        request_interval_s=1.0,
        upload_timeout_s=8.0,
        flight_sw_version=(4 << 24) | (7 << 16) | (0 << 8),
    ),
    # PX4 MavlinkMissionManager: retry 250 ms, protocol timeout 5 s, 500 items on NuttX (the profile's limit;
    # PX4 SITL holds 10000), 64 fence and 32 rally items (observed on PX4 SITL).
    Autopilot.PX4: VehicleModel(
        autopilot=Autopilot.PX4,
        mav_autopilot=mavlink2.MAV_AUTOPILOT_PX4,
        mission_limit=mission_capacity(Autopilot.PX4),
        fence_limit=fence_rally_capacity(Autopilot.PX4, mavlink2.MAV_MISSION_TYPE_FENCE),
        rally_limit=fence_rally_capacity(Autopilot.PX4, mavlink2.MAV_MISSION_TYPE_RALLY),
        home_in_item0=home_in_item0(Autopilot.PX4),
        legacy_request=False,
        atomic_upload=True,
        request_interval_s=0.25,
        upload_timeout_s=5.0,
        flight_sw_version=(1 << 24) | (16 << 16) | (0 << 8),
    ),
}


def vehicle_model(autopilot: str) -> VehicleModel:
    """Return the behaviour the pymavlink vehicle emulates for ``ardupilot`` or ``px4``.

    Raises
    ------
    SimVehicleError
        For any other name (``generic`` is MissionRawServer, not a pymavlink model).
    """
    model = _MODELS.get(autopilot)
    if model is None:
        raise _unknown(autopilot)
    return model


def check_item(model: VehicleModel, item: RawItem) -> int:
    """Return MAV_MISSION_ACCEPTED or the MAV_MISSION_RESULT the vehicle refuses ``item`` with."""
    if item.mission_type != mavlink2.MAV_MISSION_TYPE_MISSION:
        if item.command in _FENCE_CIRCLES and not item.param1 > 0:
            return int(mavlink2.MAV_MISSION_INVALID_PARAM1)  # radius 0 is refused
        return int(mavlink2.MAV_MISSION_ACCEPTED)
    if model.autopilot == Autopilot.PX4:
        return _check_px4_item(item)
    if item.frame not in _ARDUPILOT_FRAMES:
        return int(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
    params = (item.param1, item.param2, item.param3, item.param4)
    for index, value in enumerate(params):
        if math.isfinite(value):
            continue
        if index == 3 and math.isnan(value) and item.command in _NAN_P4_OK:
            continue
        return int(_INVALID_PARAM[index])
    if item.frame != mavlink2.MAV_FRAME_MISSION:
        if not -900_000_000 <= item.x <= 900_000_000:
            return int(mavlink2.MAV_MISSION_INVALID_PARAM5_X)
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return int(mavlink2.MAV_MISSION_INVALID_PARAM6_Y)
        if not math.isfinite(item.z):
            return int(mavlink2.MAV_MISSION_INVALID_PARAM7)
    return int(mavlink2.MAV_MISSION_ACCEPTED)


def _check_px4_item(item: RawItem) -> int:
    """PX4 checks frame and command only: NaN parameters or altitude and an out-of-range latitude are
    accepted and stored (observed on PX4 SITL, tests/fixtures/px4_storage/edge.json ``probes``)."""
    if item.frame not in _PX4_FRAMES:
        return int(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
    commands = _PX4_MISSION_FRAME_COMMANDS if item.frame == mavlink2.MAV_FRAME_MISSION else _PX4_GLOBAL_COMMANDS
    if item.command not in commands:
        return int(mavlink2.MAV_MISSION_UNSUPPORTED)
    return int(mavlink2.MAV_MISSION_ACCEPTED)


def log_item(log: logging.Logger, kind: str, item: Any) -> None:
    """Log one received item (a RawItem or a mavsdk MissionItem) on one line at INFO."""
    log.info(
        "  %s %d: cmd %d frame %d p=(%g, %g, %g, %g) %.7f, %.7f, %.2f m",
        kind,
        item.seq,
        item.command,
        item.frame,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        deg_e7_to_deg(item.x),
        deg_e7_to_deg(item.y),
        item.z,
    )
