"""Upload a :class:`~gcsplan.mavlink.items.MissionPackage` to an autopilot with mavsdk 4.x and prove it.

The only module that talks to mavsdk (the native ``mavsdk.asyncio`` binding). One call,
:func:`upload_package`, does the whole job:

1. connect as a ground station and wait for an autopilot (``timeout_s``);
2. detect ArduPilot / PX4 / generic from its heartbeat and check it against the package's
   profile (a generic vehicle, as every MAVSDK-based one is, gets the package's profile);
3. upload the mission with progress, then the fence items (mission_type FENCE);
4. download both back and compare them item by item with the tolerances the vehicle's
   storage implies (:func:`compare_readback`);
5. return an :class:`UploadReport`, or raise an :class:`~gcsplan.errors.UploadError` whose
   ``vehicle_state`` says what the vehicle's mission is now. Success is never reported unless
   the read-back matched.

Slow links: mavsdk's per-message timeout (0.5 s by default, the usual cause of upload
TIMEOUTs on telemetry radios) is set through the C API's ``mavsdk_set_timeout_s`` on the
instance's native handle (not wrapped by the Python classes of mavsdk 4.1), and a transfer
that still times out is repeated up to ``retries`` times while the vehicle's heartbeat is
still there.

:func:`load_package_file` reads the upload sources that are not mission YAML: a
QGroundControl ``.plan`` and a QGC WPL 110 ``.waypoints`` file.
"""

from __future__ import annotations

import asyncio
import ctypes
import json
import logging
import math
import struct
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.errors import (
    LinkLostError,
    MissionFileError,
    ProfileMismatchError,
    ReadbackMismatchError,
    UploadError,
    VehicleNotFoundError,
    VehicleRejectedError,
)
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, PROFILES, MissionPackage, RawItem

__all__ = [
    "DEFAULT_MESSAGE_TIMEOUT_S",
    "DEFAULT_RETRIES",
    "DEFAULT_TIMEOUT_S",
    "ItemDifference",
    "ReadbackComparison",
    "UploadReport",
    "compare_readback",
    "load_package_file",
    "route_mavsdk_log",
    "upload_package",
    "upload_package_sync",
]

_LOG = logging.getLogger("gcsplan.upload")
_MAVSDK_LOG = logging.getLogger("gcsplan.mavsdk")

#: Seconds to wait for an autopilot's heartbeat.
DEFAULT_TIMEOUT_S = 10.0
#: Per-message timeout of mavsdk's mission transfer. mavsdk gives up a transfer after five
#: of these without an answer. 1.5 s is MAVLink's recommended default protocol timeout; a
#: 57600-baud SiK radio that is also streaming telemetry has round trips of a few hundred
#: milliseconds and ArduPilot re-requests a lost item only every second, so 0.5 s (mavsdk's
#: default) gives up after ~2.5 s, i.e. after two lost packets in a row.
DEFAULT_MESSAGE_TIMEOUT_S = 1.5
#: Whole-transfer repeats after a TIMEOUT (so up to three attempts).
DEFAULT_RETRIES = 2

_STATE_UNCHANGED = "unchanged: no mission was sent; the vehicle's mission is unchanged"
_STATE_REJECTED = (
    "rejected: the vehicle rejected the upload; per the protocol its mission should be "
    "unchanged, but ArduPilot may hold a mix of the old and the new mission — upload again"
)
_STATE_UNDEFINED = "undefined: the vehicle's mission is now undefined and must be uploaded again"
_STATE_MISMATCH = "differs: the vehicle holds a mission that differs from the plan — do not fly it; upload again"
_STATE_UPLOADED_UNVERIFIED = (
    "unverified: the upload was accepted but could not be read back — "
    "treat the vehicle's mission as unknown and upload again"
)

_FRAME_BASE = {
    mavlink2.MAV_FRAME_GLOBAL_INT: mavlink2.MAV_FRAME_GLOBAL,
    mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
_GLOBAL_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)

_WAYPOINT = mavlink2.MAV_CMD_NAV_WAYPOINT
_LOITER_UNLIM = mavlink2.MAV_CMD_NAV_LOITER_UNLIM
_LOITER_TURNS = mavlink2.MAV_CMD_NAV_LOITER_TURNS
_LOITER_TIME = mavlink2.MAV_CMD_NAV_LOITER_TIME
_LOITER_TO_ALT = mavlink2.MAV_CMD_NAV_LOITER_TO_ALT
_DO_JUMP = mavlink2.MAV_CMD_DO_JUMP
_TAKEOFF = mavlink2.MAV_CMD_NAV_TAKEOFF


# --------------------------------------------------------------------------------------
# Read-back comparison
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class ItemDifference:
    """One field of one item that the vehicle holds differently from what was sent."""

    kind: str  # "mission" or "fence"
    seq: int
    field: str
    sent: float
    received: float
    allowed: str

    def describe(self) -> str:
        """Human-readable one-liner, e.g. ``mission item 7 z: sent 120.0, vehicle has 121.0``."""
        return (
            f"{self.kind} item {self.seq} {self.field}: sent {_fmt(self.sent)}, vehicle has "
            f"{_fmt(self.received)} (allowed: {self.allowed})"
        )


def _fmt(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:.7g}"


@dataclass(frozen=True, slots=True, kw_only=True)
class ReadbackComparison:
    """Result of comparing what was sent with what the vehicle reports back.

    ``n_exact`` items came back bit-identical (after the float32 of the wire),
    ``n_within_tolerance`` differ only as the vehicle's storage implies (``notes`` says how),
    ``n_skipped`` were not compared (ArduPilot's item 0, which the vehicle replaces by home).
    """

    kind: str
    storage: str
    n_sent: int
    n_received: int
    n_exact: int
    n_within_tolerance: int
    n_skipped: int
    differences: tuple[ItemDifference, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the counts agree and no field differs beyond its tolerance."""
        return self.n_sent == self.n_received and not self.differences

    def summary(self) -> str:
        """One line: counts and verdict."""
        if self.n_sent != self.n_received:
            return f"{self.kind}: MISMATCH — sent {self.n_sent} items, vehicle holds {self.n_received}"
        n_bad = len({d.seq for d in self.differences})
        verdict = "match" if self.ok else f"MISMATCH in {n_bad} item{'s' if n_bad != 1 else ''}"
        parts = [f"{self.n_exact} exact"]
        if self.n_within_tolerance:
            parts.append(f"{self.n_within_tolerance} within storage tolerance")
        if self.n_skipped:
            parts.append(f"{self.n_skipped} skipped (home)")
        return f"{self.kind}: {verdict} — {self.n_sent} items ({', '.join(parts)})"


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _same_f32(sent: float, received: float) -> bool:
    a, b = _f32(sent), _f32(received)
    return (math.isnan(a) and math.isnan(b)) or a == b


def _frame_base(frame: int) -> int:
    return int(_FRAME_BASE.get(frame, frame))


# Storage rules: (storage autopilot, command, field) → (description, check(sent, received)).
_Check = Callable[[float, float], bool]


def _whole_m_0_255(sent: float, received: float) -> bool:
    if not math.isfinite(sent):
        return False
    if sent < 0:
        return received == 255.0
    return 0.0 <= min(sent, 255.0) - received < 1.0


def _signed_whole_m(sent: float, received: float) -> bool:
    if not math.isfinite(sent):
        return False
    if abs(sent) < 1.0:
        return received == 0.0 or math.copysign(1.0, received) == math.copysign(1.0, sent)
    return math.copysign(1.0, received) == math.copysign(1.0, sent) and 0.0 <= abs(sent) - abs(received) < 1.0


def _loiter_turns_radius(sent: float, received: float) -> bool:
    magnitude = abs(sent)
    if magnitude <= 255.0:
        return _signed_whole_m(sent, received)
    if math.copysign(1.0, received) != math.copysign(1.0, sent):
        return False
    return 0.0 <= min(magnitude, 2559.0) - abs(received) < 10.0


def _loiter_turns(sent: float, received: float) -> bool:
    if sent < 1.0:
        return _same_f32(sent, received)
    return 0.0 <= min(sent, 255.0) - received < 1.0


def _whole_unsigned(sent: float, received: float) -> bool:
    return math.isfinite(sent) and sent >= 0 and 0.0 <= sent - received < 1.0


def _same_sign(sent: float, received: float) -> bool:
    return received == 0.0 or math.copysign(1.0, received) == math.copysign(1.0, sent)


def _ignored(_sent: float, _received: float) -> bool:
    return True


def _within_1e3(sent: float, received: float) -> bool:
    return (math.isnan(sent) and math.isnan(received)) or abs(sent - received) <= 1e-3


_RULES: dict[tuple[str, int, str], tuple[str, _Check]] = {
    # formats.md §0 (observed on ArduPlane SITL) and §4.2 (AP_Mission storage).
    ("ardupilot", _WAYPOINT, "param1"): ("ArduPilot does not store NAV_WAYPOINT param1 (hold)", _ignored),
    ("ardupilot", _WAYPOINT, "param2"): (
        "ArduPilot stores NAV_WAYPOINT param2 as whole metres 0–255",
        _whole_m_0_255,
    ),
    ("ardupilot", _WAYPOINT, "param3"): (
        "ArduPilot stores NAV_WAYPOINT param3 as whole metres 0–255 (negative → 255)",
        _whole_m_0_255,
    ),
    ("ardupilot", _WAYPOINT, "param4"): ("ArduPilot does not store NAV_WAYPOINT param4 (yaw)", _ignored),
    ("ardupilot", _LOITER_TURNS, "param1"): (
        "ArduPilot stores LOITER_TURNS turns as a whole number ≤ 255",
        _loiter_turns,
    ),
    ("ardupilot", _LOITER_TURNS, "param3"): (
        "ArduPilot stores LOITER_TURNS radius in whole metres ≤ 255 m, above that in 10 m steps",
        _loiter_turns_radius,
    ),
    ("ardupilot", _LOITER_UNLIM, "param3"): ("ArduPilot stores loiter radii in whole metres", _signed_whole_m),
    ("ardupilot", _LOITER_TO_ALT, "param2"): ("ArduPilot stores loiter radii in whole metres", _signed_whole_m),
    ("ardupilot", _LOITER_TIME, "param3"): (
        "ArduPilot stores only the direction of a LOITER_TIME radius (it flies WP_LOITER_RAD)",
        _same_sign,
    ),
    ("ardupilot", _TAKEOFF, "param1"): ("ArduPilot stores NAV_TAKEOFF pitch in whole degrees", _whole_unsigned),
    ("ardupilot", _TAKEOFF, "param4"): ("ArduPilot does not store NAV_TAKEOFF param4 (yaw)", _ignored),
    # PX4 navigator mission_item (formats.md §4.3; inferred from source, not observed).
    ("px4", _WAYPOINT, "param3"): ("PX4 does not store NAV_WAYPOINT param3", _ignored),
    ("px4", _WAYPOINT, "param4"): ("PX4 stores yaw in radians (degree round trip)", _within_1e3),
    ("px4", _TAKEOFF, "param4"): ("PX4 stores yaw in radians (degree round trip)", _within_1e3),
}


def _compare_item(
    kind: str, storage: str, sent: RawItem, received: RawItem, tolerated: dict[str, int]
) -> tuple[list[ItemDifference], bool]:
    """Compare one item; return (differences, exact)."""
    diffs: list[ItemDifference] = []
    exact = True

    def diff(name: str, s: float, r: float, allowed: str) -> None:
        diffs.append(ItemDifference(kind=kind, seq=sent.seq, field=name, sent=s, received=r, allowed=allowed))

    # autocontinue means nothing for fence items, and ArduPilot's fence storage does not keep it.
    for name in ("command", "mission_type") if kind == "fence" else ("command", "autocontinue", "mission_type"):
        s_val, r_val = getattr(sent, name), getattr(received, name)
        if s_val != r_val:
            diff(name, s_val, r_val, "exact")
    if _frame_base(sent.frame) != _frame_base(received.frame):
        diff("frame", sent.frame, received.frame, "exact (a *_INT frame may come back without _INT)")
    elif sent.frame != received.frame:
        exact = False
        tolerated["frames come back without the _INT suffix"] = (
            tolerated.get("frames come back without the _INT suffix", 0) + 1
        )
    for name in ("x", "y"):
        s_int, r_int = getattr(sent, name), getattr(received, name)
        allowed_int = 1 if storage == "px4" else 0
        if abs(s_int - r_int) > allowed_int:
            diff(name, s_int, r_int, "exact degE7" if not allowed_int else "±1 degE7 (PX4 stores double degrees)")
        elif s_int != r_int:
            exact = False
            tolerated["PX4 latitude/longitude ±1e-7°"] = tolerated.get("PX4 latitude/longitude ±1e-7°", 0) + 1
    positional = sent.frame in _GLOBAL_FRAMES
    if storage == "ardupilot" and positional and kind == "mission":
        if not abs(_f32(sent.z) - received.z) <= 0.0101:
            diff("z", sent.z, received.z, "±0.01 m (ArduPilot stores altitude in centimetres)")
        elif not _same_f32(sent.z, received.z):
            exact = False
            key = "ArduPilot stores altitudes in centimetres"
            tolerated[key] = tolerated.get(key, 0) + 1
    elif not _same_f32(sent.z, received.z):
        diff("z", sent.z, received.z, "exact float32")
    for name in ("param1", "param2", "param3", "param4"):
        s_f, r_f = getattr(sent, name), getattr(received, name)
        if _same_f32(s_f, r_f):
            continue
        rule = _RULES.get((storage, sent.command, name)) if kind == "mission" else None
        if rule is not None and rule[1](s_f, r_f):
            exact = False
            tolerated[rule[0]] = tolerated.get(rule[0], 0) + 1
            continue
        diff(name, s_f, r_f, rule[0] if rule is not None else "exact float32")
    return diffs, exact and not diffs


def compare_readback(
    sent: Sequence[RawItem],
    received: Sequence[RawItem],
    storage: str,
    *,
    kind: str = "mission",
) -> ReadbackComparison:
    """Compare items sent to a vehicle with the items it reports back.

    Parameters
    ----------
    sent, received : sequence of RawItem
        What was uploaded and what was downloaded, in sequence order.
    storage : str
        How the vehicle stores items: ``"ardupilot"`` (item 0 replaced by home, NAV_WAYPOINT
        param2/param3 in whole metres 0–255, loiter radii rounded, altitude in centimetres),
        ``"px4"`` (NAV_WAYPOINT param3 not stored, yaw via radians, lat/lon ±1e-7°) or
        ``"generic"`` (bit-exact after the wire's float32). For every storage: ``current`` is
        vehicle state and is not compared, and a ``*_INT`` frame may come back as its
        non-INT synonym (common.xml).
    kind : str
        ``"mission"`` or ``"fence"`` (fence items are compared exactly, except ``autocontinue``,
        which means nothing for a fence).

    Returns
    -------
    ReadbackComparison
        ``.ok`` is True only if the counts agree and every field is within tolerance.

    Examples
    --------
    >>> wp = RawItem(seq=1, frame=6, command=16, param3=12.7, x=473977000, y=85456000, z=50.0)
    >>> home = RawItem(seq=0, frame=0, command=16, current=1)
    >>> back = [RawItem(seq=0, frame=0, command=16, x=1, y=2, z=400.0),
    ...         RawItem(seq=1, frame=3, command=16, param3=12.0, x=473977000, y=85456000, z=50.0)]
    >>> compare_readback([home, wp], back, "ardupilot").ok
    True
    >>> compare_readback([home, wp], back, "generic").ok
    False
    """
    if storage not in PROFILES:
        raise ValueError(f"storage must be one of {PROFILES}, got {storage!r}")
    tolerated: dict[str, int] = {}
    differences: list[ItemDifference] = []
    n_exact = n_tol = n_skipped = 0
    notes: list[str] = []
    for index, (s_item, r_item) in enumerate(zip(sent, received, strict=False)):
        if kind == "mission" and storage == "ardupilot" and index == 0:
            n_skipped += 1
            notes.append(
                f"item 0 is the vehicle's home: {r_item.x / 1e7:.7f}, {r_item.y / 1e7:.7f}, "
                f"{r_item.z:.2f} m (ArduPilot replaces whatever is sent at seq 0)"
            )
            continue
        if r_item.seq != s_item.seq:
            differences.append(
                ItemDifference(
                    kind=kind, seq=s_item.seq, field="seq", sent=s_item.seq, received=r_item.seq, allowed="exact"
                )
            )
            continue
        item_diffs, exact = _compare_item(kind, storage, s_item, r_item, tolerated)
        differences.extend(item_diffs)
        if item_diffs:
            continue
        if exact:
            n_exact += 1
        else:
            n_tol += 1
    for text, count in sorted(tolerated.items()):
        notes.append(f"{text} ({count}×)")
    return ReadbackComparison(
        kind=kind,
        storage=storage,
        n_sent=len(sent),
        n_received=len(received),
        n_exact=n_exact,
        n_within_tolerance=n_tol,
        n_skipped=n_skipped,
        differences=tuple(differences),
        notes=tuple(notes),
    )


# --------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class UploadReport:
    """What :func:`upload_package` did; only ever returned when the read-back matched."""

    url: str
    vehicle_autopilot: str  # "ardupilot", "px4", "generic" or "unknown" (from the heartbeat)
    vehicle_type: str  # e.g. "FIXED_WING"
    system_id: int
    profile: str  # the profile the mission was encoded for and checked against
    note: str  # e.g. why a generic vehicle got the package's profile
    n_mission_items: int
    n_fence_items: int  # fence items uploaded (0 when skipped or none)
    fence_note: str
    mission_attempts: int
    message_timeout_s: float
    upload_time_s: float
    readback_time_s: float
    mission_readback: ReadbackComparison
    fence_readback: ReadbackComparison | None = None
    warnings: tuple[str, ...] = field(default=())

    @property
    def readback_ok(self) -> bool:
        """True: the vehicle holds what was planned (always True in a returned report)."""
        return self.mission_readback.ok and (self.fence_readback is None or self.fence_readback.ok)

    def summary_lines(self) -> tuple[str, ...]:
        """Lines for the command line summary."""
        lines = [
            f"vehicle: {self.vehicle_autopilot} {self.vehicle_type.lower()} (system {self.system_id}) on {self.url}",
            f"profile: {self.profile}" + (f" — {self.note}" if self.note else ""),
            f"mission: {self.n_mission_items} items uploaded in {self.mission_attempts} attempt(s)",
            f"fence: {self.n_fence_items} items" + (f" — {self.fence_note}" if self.fence_note else ""),
            f"time: upload {self.upload_time_s:.2f} s, read-back {self.readback_time_s:.2f} s "
            f"(per-message timeout {self.message_timeout_s:g} s)",
            "read-back " + self.mission_readback.summary(),
        ]
        if self.fence_readback is not None:
            lines.append("read-back " + self.fence_readback.summary())
        for comparison in (self.mission_readback, self.fence_readback):
            if comparison is not None:
                lines.extend(f"  note: {note}" for note in comparison.notes)
        lines.extend(f"  warning: {w}" for w in self.warnings)
        return tuple(lines)


# --------------------------------------------------------------------------------------
# mavsdk plumbing
# --------------------------------------------------------------------------------------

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


def _set_message_timeout(instance: Any, timeout_s: float) -> bool:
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


def _to_mavsdk(items: Iterable[RawItem]) -> list[Any]:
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


def _from_mavsdk(items: Iterable[Any]) -> tuple[RawItem, ...]:
    return tuple(
        RawItem(
            seq=int(it.seq),
            frame=int(it.frame),
            command=int(it.command),
            current=int(it.current),
            autocontinue=int(it.autocontinue),
            param1=float(it.param1),
            param2=float(it.param2),
            param3=float(it.param3),
            param4=float(it.param4),
            x=int(it.x),
            y=int(it.y),
            z=float(it.z),
            mission_type=int(it.mission_type),
        )
        for it in items
    )


def _check_package(pkg: MissionPackage) -> None:
    """Reject a package mavsdk would refuse before sending anything, with a clear message."""

    def fail(why: str) -> None:
        raise UploadError(f"mission package {pkg.name!r} cannot be uploaded: {why}", _STATE_UNCHANGED)

    if pkg.profile not in PROFILES:
        fail(f"profile must be one of {', '.join(PROFILES)}, got {pkg.profile!r}")
    if not pkg.items:
        fail("it has no mission items")
    for kind, items, mtype in (("mission", pkg.items, MISSION_TYPE_MISSION), ("fence", pkg.fence, MISSION_TYPE_FENCE)):
        for index, item in enumerate(items):
            if item.seq != index:
                fail(f"{kind} item {index} has seq {item.seq}; seq must run 0..{len(items) - 1}")
            if item.mission_type != mtype:
                fail(f"{kind} item {index} has mission_type {item.mission_type}, expected {mtype}")
            if not isinstance(item.x, int) or not isinstance(item.y, int):
                fail(f"{kind} item {index}: x/y must be integers (degrees × 1e7)")
    currents = sum(1 for item in pkg.items if item.current)
    if currents != 1:
        fail(f"exactly one mission item must have current=1, found {currents}")


def _autopilot_name(value: Any) -> str:
    name = str(getattr(value, "name", value)).lower()
    return name if name in ("ardupilot", "px4", "generic") else "unknown"


_REJECT_REASONS = {
    "TOO_MANY_MISSION_ITEMS": "too many items for the vehicle's storage (MAV_MISSION_NO_SPACE)",
    "UNSUPPORTED": "an item uses a command or frame the vehicle does not support",
    "INVALID_ARGUMENT": (
        "an item has a parameter the vehicle considers invalid (ArduPilot refuses NaN except in param4 "
        "of NAV_WAYPOINT/TAKEOFF/LAND, and out-of-range latitude, longitude or altitude)"
    ),
    "DENIED": "the vehicle denied the upload (another transfer may be in progress)",
    "INVALID_SEQUENCE": "the vehicle reported an invalid sequence",
    "INT_MESSAGES_NOT_SUPPORTED": "the vehicle does not support MISSION_ITEM_INT",
}
_LINK_RESULTS = frozenset({"TIMEOUT", "NO_SYSTEM", "TRANSFER_CANCELLED", "PROTOCOL_ERROR", "ERROR", "UNKNOWN"})


# --------------------------------------------------------------------------------------
# Upload
# --------------------------------------------------------------------------------------


async def _retrying(
    what: str,
    operation: Callable[[], Any],
    *,
    system: Any,
    retries: int,
    on_retry: Callable[[str, int, str], None],
) -> tuple[Any, int]:
    """Run ``operation`` (a coroutine factory); repeat it on TIMEOUT while the vehicle is there."""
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


def _transfer_error(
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
            limits = {
                "ardupilot": "ArduPilot's default storage holds 655 items including home",
                "px4": "PX4 boards hold 500 items",
            }
            extra = f" ({n_items} items sent; {limits.get(autopilot, 'check the vehicle limit')})"
        return VehicleRejectedError(
            f"the vehicle on {url} rejected the {what}: {_REJECT_REASONS[result]}{extra} [mavsdk {result}]",
            _STATE_REJECTED,
            result=result,
        )
    if result in _LINK_RESULTS or result in _REJECT_REASONS:
        if not connected:
            cause = "the link to the vehicle was lost (no heartbeat)"
        elif result == "TIMEOUT":
            cause = (
                f"the vehicle stopped answering: {attempts} attempt(s) timed out with a per-message "
                f"timeout of {message_timeout_s:g} s; on a slow or lossy link raise --message-timeout "
                "or --retries"
            )
        else:
            cause = f"the transfer failed ({result})"
        state = _STATE_UNDEFINED if upload else _STATE_UPLOADED_UNVERIFIED
        return LinkLostError(f"{what} on {url} failed: {cause} [mavsdk {result}]", state)
    return UploadError(f"{what} on {url} failed: mavsdk {result}", _STATE_UNDEFINED if upload else "unknown")


async def upload_package(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    progress: Callable[[int, int], None] | None = None,
) -> UploadReport:
    """Upload a mission (and its fence), read both back and verify them.

    Parameters
    ----------
    pkg : MissionPackage
        Mission and fence items encoded for one profile (``ardupilot``: item 0 is home).
    url : str
        mavsdk connection URL of the ground station end: ``udpin://0.0.0.0:14550``,
        ``udpout://127.0.0.1:14540``, ``tcpout://127.0.0.1:5760``, ``serial:///dev/ttyACM0:57600``.
    timeout_s : float
        Seconds to wait for an autopilot heartbeat, > 0.
    fence : bool
        Upload ``pkg.fence`` as mission_type FENCE; False leaves the vehicle's fence alone.
    message_timeout_s : float
        mavsdk's per-message transfer timeout in seconds, > 0 (mavsdk's own default is 0.5).
    retries : int
        How often a transfer that timed out is repeated while the vehicle is still there, ≥ 0.
    progress : callable, optional
        ``progress(items_done, items_total)`` during the mission upload.

    Returns
    -------
    UploadReport
        Only when the read-back matched.

    Raises
    ------
    VehicleNotFoundError
        No autopilot within ``timeout_s`` (the vehicle's mission is unchanged).
    ProfileMismatchError
        The package was encoded for another autopilot (nothing was sent).
    VehicleRejectedError
        The vehicle refused the upload (too many items, unsupported frame or command, ...).
    LinkLostError
        The link dropped or timed out during a transfer (the mission is undefined).
    ReadbackMismatchError
        The vehicle holds something else than what was sent.
    UploadError
        Any other failure; ``vehicle_state`` always says what the vehicle holds now.
    """
    if not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
    if not message_timeout_s > 0:
        raise ValueError(f"message_timeout_s must be > 0, got {message_timeout_s}")
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    _check_package(pkg)
    route_mavsdk_log()

    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.exceptions import MavsdkConnectionError
    from mavsdk.asyncio.plugins.mission_raw import (
        MissionPlan,
        MissionRawAsync,
        MissionRawError,
        MissionRawResult,
    )

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    instance = Mavsdk(config)
    warnings: list[str] = list(pkg.warnings)
    try:
        if not _set_message_timeout(instance, message_timeout_s):
            warnings.append("could not set mavsdk's per-message timeout; its 0.5 s default applies")
        try:
            await instance.add_any_connection(url)
        except MavsdkConnectionError as exc:
            raise UploadError(f"cannot open connection {url!r}: {exc}", _STATE_UNCHANGED) from exc
        started = time.monotonic()
        system = await instance.first_autopilot(timeout_s=timeout_s)
        if system is None:
            raise VehicleNotFoundError(
                f"no autopilot answered on {url} within {timeout_s:g} s; check the URL, the link "
                "and that the vehicle is powered",
                _STATE_UNCHANGED,
            )
        _LOG.info("autopilot found after %.2f s", time.monotonic() - started)
        autopilot = _autopilot_name(await system.autopilot_type())
        vehicle_type = str(getattr(await system.vehicle_type(), "name", "unknown"))
        system_id = int(await system.get_system_id())

        note = ""
        if autopilot in ("ardupilot", "px4"):
            if pkg.profile != autopilot:
                raise ProfileMismatchError(
                    f"{pkg.name!r} was encoded for the {pkg.profile} profile but the vehicle on {url} is "
                    f"{'an ArduPilot' if autopilot == 'ardupilot' else 'a PX4'} autopilot; plan it again "
                    f"with --autopilot {autopilot}",
                    "unchanged: nothing was sent; the vehicle's mission is unchanged",
                )
            profile = autopilot
            storage = autopilot
        else:
            profile = pkg.profile
            storage = "generic"
            note = (
                f"vehicle announces a {autopilot} autopilot (as MAVSDK-based vehicles do); "
                f"using the file's profile '{pkg.profile}' and comparing exactly"
            )

        mission_raw = MissionRawAsync(system)
        n_items = len(pkg.items)
        mission_items = _to_mavsdk(pkg.items)
        last_done = -1

        async def do_upload() -> None:
            nonlocal last_done
            _set_message_timeout(instance, message_timeout_s)
            last_done = -1
            async for result, data in mission_raw.upload_mission_with_progress(MissionPlan(mission_items)):
                value = getattr(data, "progress", None)
                if result == MissionRawResult.SUCCESS:
                    done = n_items
                elif value is not None and math.isfinite(value):
                    done = min(n_items, max(0, round(value * (n_items + 1))))
                else:
                    continue
                if progress is not None and done != last_done:
                    progress(done, n_items)
                last_done = done

        def note_retry(what: str, attempt: int, result: str) -> None:
            warnings.append(f"{what} attempt {attempt} ended with {result}; repeated")

        async def link_connected() -> bool:
            try:
                return bool(await system.is_connected())
            except Exception:  # only used to word the message
                return False

        t0 = time.monotonic()
        try:
            _, mission_attempts = await _retrying(
                "mission upload", do_upload, system=system, retries=retries, on_retry=note_retry
            )
        except MissionRawError as exc:
            raise _transfer_error(
                exc,
                what="mission upload",
                url=url,
                attempts=retries + 1,
                message_timeout_s=message_timeout_s,
                autopilot=autopilot,
                n_items=n_items,
                connected=await link_connected(),
                upload=True,
            ) from exc

        fence_items = pkg.fence if fence else ()
        fence_note = ""
        if not fence:
            fence_note = "skipped (--no-fence); the vehicle's fence was not changed"
        elif not fence_items:
            fence_note = "the package has no fence items; the vehicle's fence was not changed"
        if fence_items:
            fence_mavsdk = _to_mavsdk(fence_items)

            async def do_fence() -> None:
                _set_message_timeout(instance, message_timeout_s)
                await mission_raw.upload_geofence(fence_mavsdk)

            try:
                await _retrying("fence upload", do_fence, system=system, retries=retries, on_retry=note_retry)
            except MissionRawError as exc:
                err = _transfer_error(
                    exc,
                    what="fence upload",
                    url=url,
                    attempts=retries + 1,
                    message_timeout_s=message_timeout_s,
                    autopilot=autopilot,
                    n_items=len(fence_items),
                    connected=await link_connected(),
                    upload=True,
                )
                err.vehicle_state = (
                    "mission uploaded but the fence upload failed: the vehicle's fence is undefined — "
                    "upload again before flight"
                )
                raise err from exc
        upload_time_s = time.monotonic() - t0

        t1 = time.monotonic()

        async def download_mission() -> Any:
            _set_message_timeout(instance, message_timeout_s)
            return await mission_raw.download_mission()

        async def download_fence() -> Any:
            _set_message_timeout(instance, message_timeout_s)
            return await mission_raw.download_geofence()

        try:
            downloaded, _ = await _retrying(
                "mission download", download_mission, system=system, retries=retries, on_retry=note_retry
            )
            got_mission = _from_mavsdk(downloaded)
            got_fence: tuple[RawItem, ...] = ()
            if fence_items:
                downloaded_fence, _ = await _retrying(
                    "fence download", download_fence, system=system, retries=retries, on_retry=note_retry
                )
                got_fence = _from_mavsdk(downloaded_fence)
        except MissionRawError as exc:
            raise _transfer_error(
                exc,
                what="read-back",
                url=url,
                attempts=retries + 1,
                message_timeout_s=message_timeout_s,
                autopilot=autopilot,
                n_items=n_items,
                connected=await link_connected(),
                upload=False,
            ) from exc
        readback_time_s = time.monotonic() - t1

        mission_cmp = compare_readback(pkg.items, got_mission, storage, kind="mission")
        fence_cmp = compare_readback(fence_items, got_fence, storage, kind="fence") if fence_items else None
        bad = [c for c in (mission_cmp, fence_cmp) if c is not None and not c.ok]
        if bad:
            details = []
            for comparison in bad:
                details.append(comparison.summary())
                details.extend(d.describe() for d in comparison.differences[:5])
                if len(comparison.differences) > 5:
                    details.append(f"... and {len(comparison.differences) - 5} more differences")
            raise ReadbackMismatchError(
                f"read-back from {url} differs from what was sent:\n  " + "\n  ".join(details),
                _STATE_MISMATCH,
            )
        return UploadReport(
            url=url,
            vehicle_autopilot=autopilot,
            vehicle_type=vehicle_type,
            system_id=system_id,
            profile=profile,
            note=note,
            n_mission_items=n_items,
            n_fence_items=len(fence_items),
            fence_note=fence_note,
            mission_attempts=mission_attempts,
            message_timeout_s=message_timeout_s,
            upload_time_s=upload_time_s,
            readback_time_s=readback_time_s,
            mission_readback=mission_cmp,
            fence_readback=fence_cmp,
            warnings=tuple(warnings),
        )
    finally:
        instance.destroy()


def upload_package_sync(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    progress: Callable[[int, int], None] | None = None,
) -> UploadReport:
    """Blocking wrapper around :func:`upload_package` (runs its own event loop).

    Must not be called from a running event loop; ``await upload_package(...)`` there.
    """
    return asyncio.run(
        upload_package(
            pkg,
            url,
            timeout_s=timeout_s,
            fence=fence,
            message_timeout_s=message_timeout_s,
            retries=retries,
            progress=progress,
        )
    )


# --------------------------------------------------------------------------------------
# Upload sources: QGroundControl .plan and QGC WPL 110 .waypoints
# --------------------------------------------------------------------------------------

_PLAN_FIRMWARE = {
    mavlink2.MAV_AUTOPILOT_GENERIC: "generic",
    mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot",
    mavlink2.MAV_AUTOPILOT_PX4: "px4",
}


def _deg_e7(value: float) -> int:
    return round(value * 1e7)


def _xy(frame: int, lat: float, lon: float) -> tuple[int, int]:
    """Latitude/longitude → MISSION_ITEM_INT x/y: degE7 for global frames, raw otherwise."""
    if frame in _GLOBAL_FRAMES:
        return _deg_e7(lat), _deg_e7(lon)
    return (int(lat) if math.isfinite(lat) else 0), (int(lon) if math.isfinite(lon) else 0)


def _home_item(lat_deg: float, lon_deg: float, alt_m: float) -> RawItem:
    return RawItem(
        seq=0,
        frame=mavlink2.MAV_FRAME_GLOBAL,
        command=mavlink2.MAV_CMD_NAV_WAYPOINT,
        current=1,
        x=_deg_e7(lat_deg),
        y=_deg_e7(lon_deg),
        z=alt_m,
    )


def load_package_file(path: str | Path) -> MissionPackage:
    """Read a QGroundControl ``.plan`` or a QGC WPL 110 ``.waypoints`` file.

    ``.plan``: the profile comes from ``mission.firmwareType`` (3 ArduPilot, 12 PX4,
    0 generic); for ArduPilot a home item built from ``plannedHomePosition`` becomes seq 0;
    DO_JUMP targets (``doJumpId``) are renumbered to sequence numbers; fence circles and
    polygons become mission_type FENCE items; rally points are not uploaded (warning).
    ``.waypoints``: ArduPilot style, row 0 is home and stays item 0. In both, item 0 is
    made the single ``current`` item.

    Raises
    ------
    MissionFileError
        Naming the file, the line or field and the offending value.
    """
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{file}: cannot read: {exc}") from exc
    suffix = file.suffix.lower()
    if suffix == ".plan":
        return _parse_plan(text, file)
    if suffix in (".waypoints", ".txt"):
        return _parse_wpl(text, file)
    raise MissionFileError(
        f"{file}: unsupported upload source {suffix or '(no extension)'!r}; expected .plan, .waypoints "
        "or a mission YAML (which is planned first)"
    )


def _need(obj: Any, key: str, kind: type | tuple[type, ...], where: str, file: Path) -> Any:
    if not isinstance(obj, dict) or key not in obj:
        raise MissionFileError(f"{file}: {where}{key} is missing")
    value = obj[key]
    if isinstance(value, bool) and kind is not bool and (kind is int or kind is float or kind == (int, float)):
        raise MissionFileError(f"{file}: {where}{key} must be a number, got {value!r}")
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
        raise MissionFileError(f"{file}: {where}{key} must be {names}, got {value!r}")
    return value


def _number(value: Any, where: str, file: Path, *, allow_null: bool) -> float:
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionFileError(f"{file}: {where} must be a number{' or null' if allow_null else ''}, got {value!r}")
    return float(value)


def _parse_plan(text: str, file: Path) -> MissionPackage:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{file}: line {exc.lineno} column {exc.colno}: not valid JSON: {exc.msg}") from exc
    if not isinstance(doc, dict):
        raise MissionFileError(f"{file}: top level must be a JSON object")
    if doc.get("fileType") != "Plan":
        raise MissionFileError(f"{file}: fileType must be 'Plan', got {doc.get('fileType')!r}")
    version = _need(doc, "version", int, "", file)
    if version != 1:
        raise MissionFileError(f"{file}: version must be 1, got {version!r}")
    mission = _need(doc, "mission", dict, "", file)
    mversion = _need(mission, "version", int, "mission.", file)
    if mversion != 2:
        raise MissionFileError(f"{file}: mission.version must be 2, got {mversion!r}")
    firmware = _need(mission, "firmwareType", (int, float), "mission.", file)
    profile = _PLAN_FIRMWARE.get(int(firmware)) if float(firmware).is_integer() else None
    if profile is None:
        raise MissionFileError(
            f"{file}: mission.firmwareType must be 0 (generic), 3 (ArduPilot) or 12 (PX4), got {firmware!r}"
        )
    home = _need(mission, "plannedHomePosition", list, "mission.", file)
    if len(home) != 3:
        raise MissionFileError(f"{file}: mission.plannedHomePosition must be [lat, lon, alt], got {home!r}")
    home_lat, home_lon, home_alt = (
        _number(v, f"mission.plannedHomePosition[{i}]", file, allow_null=False) for i, v in enumerate(home)
    )
    raw_items = _need(mission, "items", list, "mission.", file)
    cruise = mission.get("cruiseSpeed", 0.0)
    cruise_m_s = float(cruise) if isinstance(cruise, int | float) and not isinstance(cruise, bool) else 0.0

    offset = 1 if profile == "ardupilot" else 0
    parsed: list[RawItem] = [_home_item(home_lat, home_lon, home_alt)] if offset else []
    jump_ids: dict[int, int] = {}
    for index, entry in enumerate(raw_items):
        where = f"mission.items[{index}]."
        kind = _need(entry, "type", str, where, file)
        if kind != "SimpleItem":
            detail = entry.get("complexItemType", kind) if isinstance(entry, dict) else kind
            raise MissionFileError(
                f"{file}: {where}type {detail!r} is not supported; only SimpleItem items can be uploaded "
                "(convert complex items to waypoints in QGroundControl first)"
            )
        command = _need(entry, "command", int, where, file)
        frame = _need(entry, "frame", int, where, file)
        auto = _need(entry, "autoContinue", bool, where, file)
        params = _need(entry, "params", list, where, file)
        if len(params) != 7:
            raise MissionFileError(f"{file}: {where}params must have 7 entries, got {len(params)}")
        p = [_number(v, f"{where}params[{i}]", file, allow_null=True) for i, v in enumerate(params)]
        if frame in _GLOBAL_FRAMES:
            for i, name in ((4, "latitude"), (5, "longitude"), (6, "altitude")):
                if not math.isfinite(p[i]):
                    raise MissionFileError(f"{file}: {where}params[{i}] ({name}) must be a number, got null")
            if not -90.0 <= p[4] <= 90.0:
                raise MissionFileError(f"{file}: {where}params[4] (latitude) must be in -90..90, got {p[4]}")
            if not -180.0 <= p[5] <= 180.0:
                raise MissionFileError(f"{file}: {where}params[5] (longitude) must be in -180..180, got {p[5]}")
        jump_id = entry.get("doJumpId")
        if isinstance(jump_id, int) and not isinstance(jump_id, bool):
            jump_ids[jump_id] = len(parsed)
        x, y = _xy(frame, p[4], p[5])
        parsed.append(
            RawItem(
                seq=len(parsed),
                frame=frame,
                command=command,
                current=0,
                autocontinue=int(auto),
                param1=p[0],
                param2=p[1],
                param3=p[2],
                param4=p[3],
                x=x,
                y=y,
                z=p[6] if math.isfinite(p[6]) else 0.0,
            )
        )
    if not parsed:
        raise MissionFileError(f"{file}: mission.items is empty; nothing to upload")
    for index, item in enumerate(parsed):
        if item.command == _DO_JUMP:
            target = jump_ids.get(int(item.param1))
            if target is None:
                raise MissionFileError(
                    f"{file}: mission.items[{index - offset}]: DO_JUMP target doJumpId {item.param1:g} not found"
                )
            parsed[index] = _replace_item(item, param1=float(target))
    parsed[0] = _replace_item(parsed[0], current=1)

    fence_items, warnings = _parse_plan_fence(doc, file)
    rally = doc.get("rallyPoints")
    if isinstance(rally, dict) and rally.get("points"):
        warnings.append(f"{len(rally['points'])} rally points in {file.name} are not uploaded")
    return MissionPackage(
        profile=profile,
        items=tuple(parsed),
        fence=tuple(fence_items),
        home_lat_deg=home_lat,
        home_lon_deg=home_lon,
        home_alt_m=home_alt,
        cruise_speed_m_s=cruise_m_s,
        name=file.stem,
        warnings=tuple(warnings),
    )


def _replace_item(item: RawItem, **changes: Any) -> RawItem:
    return replace(item, **changes)


def _parse_plan_fence(doc: dict[str, Any], file: Path) -> tuple[list[RawItem], list[str]]:
    geofence = _need(doc, "geoFence", dict, "", file)
    version = geofence.get("version")
    if version != 2:
        raise MissionFileError(
            f"{file}: geoFence.version must be 2, got {version!r} (QGroundControl silently ignores other "
            "versions, so these fences would not be flown)"
        )
    items: list[RawItem] = []
    warnings: list[str] = []
    circles = _need(geofence, "circles", list, "geoFence.", file)
    for index, entry in enumerate(circles):
        where = f"geoFence.circles[{index}]."
        inclusion = _need(entry, "inclusion", bool, where, file)
        circle = _need(entry, "circle", dict, where, file)
        center = _need(circle, "center", list, where + "circle.", file)
        if len(center) < 2:
            raise MissionFileError(f"{file}: {where}circle.center must be [lat, lon], got {center!r}")
        lat = _number(center[0], f"{where}circle.center[0]", file, allow_null=False)
        lon = _number(center[1], f"{where}circle.center[1]", file, allow_null=False)
        radius = _number(
            _need(circle, "radius", (int, float), where + "circle.", file),
            where + "circle.radius",
            file,
            allow_null=False,
        )
        if not radius > 0:
            raise MissionFileError(f"{file}: {where}circle.radius must be > 0, got {radius}")
        command = (
            mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        )
        items.append(
            RawItem(
                seq=len(items),
                frame=mavlink2.MAV_FRAME_GLOBAL,
                command=command,
                param1=radius,
                x=_deg_e7(lat),
                y=_deg_e7(lon),
                mission_type=MISSION_TYPE_FENCE,
            )
        )
    polygons = _need(geofence, "polygons", list, "geoFence.", file)
    for index, entry in enumerate(polygons):
        where = f"geoFence.polygons[{index}]."
        inclusion = _need(entry, "inclusion", bool, where, file)
        vertices = _need(entry, "polygon", list, where, file)
        if len(vertices) < 3:
            raise MissionFileError(f"{file}: {where}polygon needs at least 3 vertices, got {len(vertices)}")
        command = (
            mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            if inclusion
            else mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for v_index, vertex in enumerate(vertices):
            if not isinstance(vertex, list) or len(vertex) < 2:
                raise MissionFileError(f"{file}: {where}polygon[{v_index}] must be [lat, lon], got {vertex!r}")
            lat = _number(vertex[0], f"{where}polygon[{v_index}][0]", file, allow_null=False)
            lon = _number(vertex[1], f"{where}polygon[{v_index}][1]", file, allow_null=False)
            items.append(
                RawItem(
                    seq=len(items),
                    frame=mavlink2.MAV_FRAME_GLOBAL,
                    command=command,
                    param1=float(len(vertices)),
                    x=_deg_e7(lat),
                    y=_deg_e7(lon),
                    mission_type=MISSION_TYPE_FENCE,
                )
            )
    if "breachReturn" in geofence:
        warnings.append("geoFence.breachReturn is not uploaded")
    return items, warnings


_WPL_FIELDS = (
    "index",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "latitude",
    "longitude",
    "altitude",
    "autocontinue",
)


def _parse_wpl(text: str, file: Path) -> MissionPackage:
    lines = text.splitlines()
    if not lines or lines[0].strip() != "QGC WPL 110":
        got = lines[0].strip() if lines else ""
        raise MissionFileError(f"{file}: line 1: expected the header 'QGC WPL 110', got {got!r}")
    items: list[RawItem] = []
    warnings: list[str] = []
    currents = 0
    first_is_current = False
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.rstrip("\r\n").split("\t")
        if len(fields) != 12:
            fields = line.split()
        if len(fields) != 12:
            raise MissionFileError(f"{file}: line {number}: expected 12 tab-separated fields, got {len(fields)}")
        values: list[float] = []
        for column, (name, token) in enumerate(zip(_WPL_FIELDS, fields, strict=True), start=1):
            try:
                value = float(token)
            except ValueError:
                raise MissionFileError(
                    f"{file}: line {number}, field {column} ({name}): {token!r} is not a number"
                ) from None
            if name in ("index", "current", "frame", "command", "autocontinue") and not value.is_integer():
                raise MissionFileError(f"{file}: line {number}, field {column} ({name}): {token!r} is not an integer")
            values.append(value)
        index, current, frame, command = (int(v) for v in values[:4])
        if index != len(items):
            raise MissionFileError(f"{file}: line {number}, field 1 (index): got {index}, expected {len(items)}")
        lat, lon, alt = values[8:11]
        if frame in _GLOBAL_FRAMES:
            if not -90.0 <= lat <= 90.0:
                raise MissionFileError(f"{file}: line {number}, field 9 (latitude): {lat} is outside -90..90")
            if not -180.0 <= lon <= 180.0:
                raise MissionFileError(f"{file}: line {number}, field 10 (longitude): {lon} is outside -180..180")
            if not math.isfinite(alt):
                raise MissionFileError(f"{file}: line {number}, field 11 (altitude): {alt} is not finite")
        if index == 0 and command == 0:
            command = mavlink2.MAV_CMD_NAV_WAYPOINT  # Mission Planner writes home as command 0
        currents += int(current != 0)
        first_is_current = first_is_current or (index == 0 and current != 0)
        x, y = _xy(frame, lat, lon)
        items.append(
            RawItem(
                seq=index,
                frame=frame,
                command=command,
                current=0,
                autocontinue=int(values[11]),
                param1=values[4],
                param2=values[5],
                param3=values[6],
                param4=values[7],
                x=x,
                y=y,
                z=alt if math.isfinite(alt) else 0.0,
            )
        )
    if not items:
        raise MissionFileError(f"{file}: no items after the header (row 0 must be home)")
    if currents != 1 or not first_is_current:
        warnings.append(f"{file.name}: the 'current' column was normalised to item 0")
    items[0] = _replace_item(items[0], current=1)
    home = items[0]
    return MissionPackage(
        profile="ardupilot",
        items=tuple(items),
        fence=(),
        home_lat_deg=home.x / 1e7,
        home_lon_deg=home.y / 1e7,
        home_alt_m=home.z,
        name=file.stem,
        warnings=tuple(warnings),
    )
