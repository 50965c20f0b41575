"""mavsdk plumbing of the uploader: log routing, the per-message timeout, item conversion,
retries and the translation of mavsdk's results into gcsplan errors.

mavsdk is imported inside the functions: only an actual upload (or the generic simulated vehicle)
needs its native library.

Slow links: mavsdk's per-message timeout (0.5 s by default, the usual cause of upload
TIMEOUTs on telemetry radios) is set through the C API's ``mavsdk_set_timeout_s`` on the
instance's native handle (not wrapped by the Python classes of mavsdk 4.1), and a transfer
that still times out is repeated while the vehicle's heartbeat is still there (:func:`retrying`).
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Callable, Iterable
from typing import Any

from gcsplan.errors import LinkLostError, UploadError, VehicleRejectedError
from gcsplan.mavlink.items import RawItem
from gcsplan.settings import Autopilot
from gcsplan.upload.report import STATE_REJECTED, STATE_UNDEFINED, STATE_UPLOADED_UNVERIFIED
from gcsplan.upload.storage import mission_capacity

__all__ = [
    "from_mavsdk",
    "raw_item_of",
    "retrying",
    "route_mavsdk_log",
    "set_message_timeout",
    "to_mavsdk",
    "transfer_error",
]

_LOG = logging.getLogger("gcsplan.upload")
_MAVSDK_LOG = logging.getLogger("gcsplan.mavsdk")

_mavsdk_log_routed = False


def route_mavsdk_log() -> None:
    """Send mavsdk's C++ log lines to the ``gcsplan.mavsdk`` logger instead of stdout.

    mavsdk's log subscription is process-wide; calling this more than once is harmless.
    """
    global _mavsdk_log_routed
    if _mavsdk_log_routed:
        return
    from mavsdk.logging import LogLevel, log_subscribe

    # gcsplan reports every failure itself, so mavsdk's own lines are debugging detail.
    levels = {
        LogLevel.DEBUG: logging.DEBUG,
        LogLevel.INFO: logging.DEBUG,
        LogLevel.WARN: logging.INFO,
        LogLevel.ERROR: logging.INFO,
    }

    def on_log(level: Any, message: str, _file: str | None, _line: int) -> bool:
        _MAVSDK_LOG.log(levels.get(level, logging.INFO), "%s", message)
        return True  # suppress mavsdk's own printing

    log_subscribe(on_log)
    _mavsdk_log_routed = True


def set_message_timeout(instance: Any, timeout_s: float) -> bool:
    """Call ``mavsdk_set_timeout_s`` on the native handle behind an asyncio ``Mavsdk``.

    ``mavsdk.asyncio.Mavsdk`` wraps the synchronous ``mavsdk.Mavsdk`` as ``_mavsdk``, whose
    ``_handle`` is the ``mavsdk_t`` of the C API. mavsdk reads the timeout when a transfer
    starts, so setting it before each upload/download is enough. Returns False if this
    mavsdk build does not expose what is needed (the default 0.5 s then applies).
    """
    from mavsdk.cmavsdk_loader import _cmavsdk_lib

    inner = getattr(instance, "_mavsdk", instance)
    handle = getattr(inner, "_handle", None)
    func = getattr(_cmavsdk_lib, "mavsdk_set_timeout_s", None)
    if not handle or func is None:
        return False
    func.argtypes = [ctypes.c_void_p, ctypes.c_double]
    func.restype = None
    func(handle, float(timeout_s))
    return True


def to_mavsdk(items: Iterable[RawItem]) -> list[Any]:
    """RawItems as mavsdk ``mission_raw.MissionItem`` objects."""
    from mavsdk.plugins.mission_raw import MissionItem

    return [
        MissionItem(
            it.seq,
            it.frame,
            it.command,
            it.current,
            it.autocontinue,
            float(it.param1),
            float(it.param2),
            float(it.param3),
            float(it.param4),
            int(it.x),
            int(it.y),
            float(it.z),
            it.mission_type,
        )
        for it in items
    ]


def raw_item_of(item: Any) -> RawItem:
    """A RawItem from any object with the MISSION_ITEM_INT fields as attributes.

    A mavsdk ``mission_raw.MissionItem`` or a pymavlink ``MISSION_ITEM_INT`` message.
    """
    return RawItem(
        seq=int(item.seq),
        frame=int(item.frame),
        command=int(item.command),
        current=int(item.current),
        autocontinue=int(item.autocontinue),
        param1=float(item.param1),
        param2=float(item.param2),
        param3=float(item.param3),
        param4=float(item.param4),
        x=int(item.x),
        y=int(item.y),
        z=float(item.z),
        mission_type=int(item.mission_type),
    )


def from_mavsdk(items: Iterable[Any]) -> tuple[RawItem, ...]:
    """mavsdk ``mission_raw.MissionItem`` objects as RawItems."""
    return tuple(raw_item_of(it) for it in items)


async def retrying(
    what: str,
    operation: Callable[[], Any],
    *,
    system: Any,
    retries: int,
    on_retry: Callable[[str, int, str], None],
) -> tuple[Any, int]:
    """Run ``operation`` (a coroutine factory); repeat it on TIMEOUT while the vehicle is there.

    Returns the operation's result and the number of attempts it took.
    """
    from mavsdk.plugins.mission_raw import MissionRawError

    attempt = 0
    while True:
        attempt += 1
        try:
            return await operation(), attempt
        except MissionRawError as exc:
            result = getattr(exc.result, "name", str(exc.result))
            if result != "TIMEOUT" or attempt > retries:
                raise
            connected = await system.is_connected()
            if not connected:
                raise
            on_retry(what, attempt, result)
            _LOG.warning("%s timed out (attempt %d of %d); trying again", what, attempt, retries + 1)


_REJECT_REASONS = {
    "TOO_MANY_MISSION_ITEMS": "too many items for the vehicle's storage (MAV_MISSION_NO_SPACE)",
    "UNSUPPORTED": "an item uses a command or frame the vehicle does not support",
    "INVALID_ARGUMENT": (
        "an item has a parameter the vehicle considers invalid (ArduPilot refuses NaN except in param4 "
        "of NAV_WAYPOINT/TAKEOFF/LAND, and out-of-range latitude, longitude or altitude)"
    ),
    "DENIED": "the vehicle denied the upload (another transfer may be in progress)",
    "INVALID_SEQUENCE": (
        "the vehicle reported an invalid sequence (on a link with a round trip above about a second ArduPilot's "
        "re-requests cross the items; --transfer adaptive handles that and keeps the previous mission)"
    ),
    "INT_MESSAGES_NOT_SUPPORTED": "the vehicle does not support MISSION_ITEM_INT",
}
_LINK_RESULTS = frozenset({"TIMEOUT", "NO_SYSTEM", "TRANSFER_CANCELLED", "PROTOCOL_ERROR", "ERROR", "UNKNOWN"})


def _capacity_text(autopilot: str) -> str:
    if autopilot == Autopilot.ARDUPILOT:
        return f"ArduPilot's default storage holds {mission_capacity(autopilot)} items including home"
    if autopilot == Autopilot.PX4:
        return f"PX4 boards hold {mission_capacity(autopilot)} items"
    return "check the vehicle limit"


def transfer_error(
    exc: Any,
    *,
    what: str,
    url: str,
    attempts: int,
    message_timeout_s: float,
    autopilot: str,
    n_items: int,
    connected: bool,
    upload: bool,
) -> UploadError:
    """Translate a MissionRawError into the gcsplan error a user can act on."""
    result = getattr(exc.result, "name", str(exc.result))
    if result in _REJECT_REASONS and upload:
        extra = ""
        if result == "TOO_MANY_MISSION_ITEMS" and what.startswith("fence"):
            extra = f" ({n_items} fence items sent; the vehicle's fence storage is smaller)"
        elif result == "TOO_MANY_MISSION_ITEMS":
            extra = f" ({n_items} items sent; {_capacity_text(autopilot)})"
        return VehicleRejectedError(
            f"the vehicle on {url} rejected the {what}: {_REJECT_REASONS[result]}{extra} [mavsdk {result}]",
            STATE_REJECTED,
            result=result,
        )
    if result in _LINK_RESULTS or result in _REJECT_REASONS:
        if not connected:
            cause = "the link to the vehicle was lost (no heartbeat)"
        elif result == "TIMEOUT":
            cause = (
                f"the vehicle stopped answering: {attempts} attempt(s) timed out with a per-message "
                f"timeout of {message_timeout_s:g} s; on a slow or lossy link use --transfer adaptive, or raise "
                "--message-timeout or --retries"
            )
        else:
            cause = f"the transfer failed ({result})"
        state = STATE_UNDEFINED if upload else STATE_UPLOADED_UNVERIFIED
        return LinkLostError(f"{what} on {url} failed: {cause} [mavsdk {result}]", state)
    return UploadError(f"{what} on {url} failed: mavsdk {result}", STATE_UNDEFINED if upload else "unknown")
