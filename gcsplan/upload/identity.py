"""What identifies the mission and fence a vehicle holds: its MAVLink opaque ids, else a read-back hash.

MAVLink 2 (common.xml) lets a vehicle name its on-board plans: ``MISSION_ACK.opaque_id`` (after an
upload), ``MISSION_COUNT.opaque_id`` (answering a download) and ``MISSION_CURRENT.mission_id``,
``fence_id`` and ``rally_points_id`` (streamed). The id must change whenever the plan changes; 0
means "not supported". Measured on the shared SITLs: PX4 fills them (a CRC of the plan: the same
mission uploaded again keeps its id), ArduPlane 4.7-dev sends 0 everywhere.

The read-back hash works on every vehicle: SHA-256 of the items as the vehicle reports them
(:func:`readback_hash`), so a later download of the same vehicle recomputes it. It leaves out what
is vehicle state rather than plan: ``current``, and ArduPilot's item 0 (its home, which the vehicle
rewrites).

:class:`OpaqueIdWatch` collects the ids from the messages a mavsdk ``System`` receives while a
transfer runs (mavsdk's ``mavlink_direct`` plugin, whose message set has the extension fields).
"""

from __future__ import annotations

import hashlib
import json
import math
import struct
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, RawItem
from gcsplan.upload.storage import home_in_item0

__all__ = ["MissionIdentity", "OpaqueIdWatch", "readback_hash"]

#: MAV_MISSION_TYPE_RALLY
_MISSION_TYPE_RALLY = 2
#: characters of the hash shown in summaries (64 bits)
SHORT_HASH_CHARS = 16


def _f32_hex(value: float) -> str:
    """The float32 the wire carries, as 8 hex digits (every NaN the same)."""
    if math.isnan(value):
        return "7fc00000"
    return struct.pack(">f", value).hex()


def readback_hash(items: Sequence[RawItem], storage: str, *, kind: str = "mission") -> str:
    """SHA-256 (hex) of mission or fence items as a vehicle reports them.

    Each item is one line of seq, frame, command, autocontinue, mission_type, param1..4 and z as
    float32 bits, and x, y as integers; ``current`` is left out (vehicle state), and so is item 0
    of an ArduPilot mission (the vehicle's home). The count and ``kind`` are hashed too.

    Examples
    --------
    >>> a = [RawItem(seq=0, frame=0, command=16, current=1), RawItem(seq=1, frame=3, command=16, z=50.0)]
    >>> b = [RawItem(seq=0, frame=0, command=16, x=5), RawItem(seq=1, frame=3, command=16, z=50.0)]
    >>> readback_hash(a, "ardupilot") == readback_hash(b, "ardupilot")
    True
    >>> readback_hash(a, "generic") == readback_hash(b, "generic")
    False
    """
    skip_home = kind == "mission" and home_in_item0(storage)
    lines = [f"gcsplan-readback-hash 1 {kind} {len(items)}"]
    for index, item in enumerate(items):
        if skip_home and index == 0:
            continue
        floats = (item.param1, item.param2, item.param3, item.param4, item.z)
        lines.append(
            f"{item.seq} {item.frame} {item.command} {int(item.autocontinue)} {item.mission_type} "
            + " ".join(_f32_hex(v) for v in floats)
            + f" {item.x} {item.y}"
        )
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionIdentity:
    """What identifies the plans a vehicle holds; an opaque id is None where the vehicle sends 0 or nothing."""

    mission_opaque_id: int | None
    fence_opaque_id: int | None
    rally_opaque_id: int | None
    mission_hash: str  # readback_hash of the mission as read back
    fence_hash: str | None  # None: the fence was not read back

    @property
    def has_opaque_ids(self) -> bool:
        """True when the vehicle names its mission with a MAVLink opaque id."""
        return self.mission_opaque_id is not None

    def describe(self) -> str:
        """One line, e.g. ``mission opaque_id 102267469, fence opaque_id 2116297110; read-back hash ...``."""
        if self.has_opaque_ids:
            ids = f"mission opaque_id {self.mission_opaque_id}"
            if self.fence_opaque_id is not None:
                ids += f", fence opaque_id {self.fence_opaque_id}"
            if self.rally_opaque_id is not None:
                ids += f", rally opaque_id {self.rally_opaque_id}"
        else:
            ids = "no MAVLink opaque ids (the vehicle sends 0)"
        hashes = f"mission {self.mission_hash[:SHORT_HASH_CHARS]}"
        if self.fence_hash is not None:
            hashes += f", fence {self.fence_hash[:SHORT_HASH_CHARS]}"
        return f"{ids}; read-back hash {hashes}"


def _nonzero(value: Any) -> int | None:
    try:
        number = int(value)
    except (TypeError, ValueError):
        return None
    return number or None


class OpaqueIdWatch:
    """Records the opaque ids a vehicle sends while open (``MISSION_ACK``, ``MISSION_COUNT``, ``MISSION_CURRENT``).

    ``system`` is a ``mavsdk.asyncio.System``. The latest non-zero id per mission type wins: an
    accepted upload's ACK, then the MISSION_COUNT answering the read-back.
    """

    def __init__(self, system: Any) -> None:
        from mavsdk.plugins.mavlink_direct import MavlinkDirect

        self._lock = threading.Lock()
        self._ids: dict[int, int] = {}
        self._current: dict[int, int] = {}
        self._plugin: Any = MavlinkDirect(system._system)
        for name in ("MISSION_ACK", "MISSION_COUNT", "MISSION_CURRENT"):
            self._plugin.subscribe_message(name, self._on_message)

    def _on_message(self, message: Any, _user_data: Any) -> None:
        """mavsdk's thread: keep the ids of one message."""
        try:
            fields = json.loads(message.fields_json)
        except (TypeError, ValueError):
            return
        name = fields.get("message_name")
        with self._lock:
            if name == "MISSION_CURRENT":
                for mtype, key in ((MISSION_TYPE_MISSION, "mission_id"), (MISSION_TYPE_FENCE, "fence_id"),
                                   (_MISSION_TYPE_RALLY, "rally_points_id")):
                    value = _nonzero(fields.get(key))
                    if value is not None:
                        self._current[mtype] = value
                return
            if name == "MISSION_ACK" and fields.get("type") != 0:  # only an accepted upload names a plan
                return
            value = _nonzero(fields.get("opaque_id"))
            mtype = _nonzero(fields.get("mission_type")) or MISSION_TYPE_MISSION
            if value is not None:
                self._ids[mtype] = value

    def close(self) -> None:
        """Stop listening (idempotent)."""
        self._plugin.destroy()

    def opaque_id(self, mission_type: int) -> int | None:
        """The id seen for ``mission_type`` (transfer messages first, then MISSION_CURRENT), or None."""
        with self._lock:
            return self._ids.get(mission_type, self._current.get(mission_type))

    def identity(self, mission: Sequence[RawItem], fence: Sequence[RawItem] | None, storage: str) -> MissionIdentity:
        """Stop listening and return the identity of the read-back ``mission`` and ``fence`` (None: not read)."""
        self.close()
        return MissionIdentity(
            mission_opaque_id=self.opaque_id(MISSION_TYPE_MISSION),
            fence_opaque_id=self.opaque_id(MISSION_TYPE_FENCE),
            rally_opaque_id=self.opaque_id(_MISSION_TYPE_RALLY),
            mission_hash=readback_hash(mission, storage, kind="mission"),
            fence_hash=None if fence is None else readback_hash(fence, storage, kind="fence"),
        )
