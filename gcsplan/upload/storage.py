"""How autopilots store mission items: the one storage model of gcsplan.

A vehicle does not keep every field of a MISSION_ITEM_INT as it was sent. ArduPilot packs items
into a few bytes (AP_Mission), PX4 into its navigator ``mission_item``; both read back something
else than what was uploaded. This module says what, field by field, and is used twice:

* the read-back comparison (:mod:`gcsplan.upload.readback`) asks :func:`field_rule` whether a
  difference is one the vehicle's storage explains (:attr:`FieldRule.tolerates`);
* the simulated vehicle (:mod:`gcsplan.testvehicle`) stores items through :func:`stored_item`,
  which applies :attr:`FieldRule.store` to every field.

Each :class:`FieldRule` keeps both halves side by side: ``store`` is the exact model (what the
simulated vehicle returns), ``tolerates`` the read-back check, which accepts every value ``store``
produces and, where the firmware may differ in detail, a little more (e.g. any value within the
last whole metre, not only the floor).

The ArduPilot rules follow what ArduPlane SITL was observed to store (tests/fixtures/sitl_storage/) and
AP_Mission's source; the PX4 rules what PX4 SITL was observed to store (tests/fixtures/px4_storage/, recorded
by tools/record_px4_storage.py) and its MavlinkMissionManager: in a global frame PX4 keeps only the fields
its ``mission_item`` has (the others come back 0), yaw as float32 radians wrapped to [0, 2π), lat/lon as
double degrees; items in MAV_FRAME_MISSION keep their parameters but x/y as float32. Frames come back
with ``_INT`` (3 → 6, 0 → 5) when read with MISSION_REQUEST_INT, and the first item of each list is
reported ``current``. :func:`model_differences` checks the model against recorded (sent, stored) pairs
of a real vehicle.

Storage names are the profile names (:class:`gcsplan.settings.Autopilot`): ``generic`` stores
every field bit-exactly (after the wire's float32).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from types import MappingProxyType

from pymavlink.dialects.v20 import common as _mavlink

from gcsplan.mavlink.frames import frame_without_int
from gcsplan.mavlink.items import RawItem
from gcsplan.mavlink.profiles import get_profile
from gcsplan.settings import Autopilot

__all__ = [
    "ALTITUDE_TOLERANCE_M",
    "FIELD_RULES",
    "PX4_FENCE_CAPACITY",
    "PX4_RALLY_CAPACITY",
    "FieldRule",
    "altitude_cm",
    "altitude_cm_tolerates",
    "f32",
    "fence_rally_capacity",
    "field_rule",
    "home_in_item0",
    "latlon_tolerance_deg_e7",
    "mission_capacity",
    "model_differences",
    "position_tolerates",
    "px4_yaw_deg",
    "reports_frame_with_int",
    "reports_frame_without_int",
    "same_f32",
    "stored_item",
    "stores_altitude_cm",
]

_WAYPOINT = _mavlink.MAV_CMD_NAV_WAYPOINT
_LOITER_UNLIM = _mavlink.MAV_CMD_NAV_LOITER_UNLIM
_LOITER_TURNS = _mavlink.MAV_CMD_NAV_LOITER_TURNS
_LOITER_TIME = _mavlink.MAV_CMD_NAV_LOITER_TIME
_LOITER_TO_ALT = _mavlink.MAV_CMD_NAV_LOITER_TO_ALT
_TAKEOFF = _mavlink.MAV_CMD_NAV_TAKEOFF
_LAND = _mavlink.MAV_CMD_NAV_LAND
_FENCE_POLYGON = (
    _mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    _mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
)
_FENCE_CIRCLE = (_mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, _mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
_RALLY_POINT = _mavlink.MAV_CMD_NAV_RALLY_POINT
_MISSION_TYPE_MISSION = _mavlink.MAV_MISSION_TYPE_MISSION
_MISSION_TYPE_FENCE = _mavlink.MAV_MISSION_TYPE_FENCE
#: frame → its ``_INT`` synonym (PX4 reports these when read with MISSION_REQUEST_INT)
_FRAME_WITH_INT = {
    _mavlink.MAV_FRAME_GLOBAL: _mavlink.MAV_FRAME_GLOBAL_INT,
    _mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: _mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    _mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: _mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}

#: ArduPilot keeps altitudes in whole centimetres (Location.alt is int32 cm); the read-back
#: allows one centimetre and a little float32 slack.
ALTITUDE_TOLERANCE_M = 0.0101


# --------------------------------------------------------------------------------------
# The wire's float32
# --------------------------------------------------------------------------------------


def f32(value: float) -> float:
    """Round a float to the float32 the MAVLink wire carries.

    >>> f32(0.1)
    0.10000000149011612
    """
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def same_f32(sent: float, received: float) -> bool:
    """True when both are the same float32 (two NaNs count as the same)."""
    a, b = f32(sent), f32(received)
    return (math.isnan(a) and math.isnan(b)) or a == b


# --------------------------------------------------------------------------------------
# What the vehicle keeps of one value (the exact model)
# --------------------------------------------------------------------------------------


def _zero(_value: float) -> float:
    return 0.0


def _kept(value: float) -> float:
    return value


def _store_whole_m_0_255(value: float) -> float:
    """ArduPlane NAV_WAYPOINT p2/p3: float → uint16 (negative wraps, read back 255), ≤ 255."""
    if value < 0:
        return 255.0
    return float(min(255, int(value)))


def _store_signed_whole_m(value: float) -> float:
    """Loiter radii: sign kept, whole metres (uint16 magnitude)."""
    return math.copysign(float(min(65535, int(abs(value)))), value)


def _store_loiter_turns_radius(value: float) -> float:
    """LOITER_TURNS radius: sign kept, whole metres ≤ 255, above that multiples of 10 ≤ 2550."""
    magnitude = abs(value)
    stored = float(int(magnitude)) if magnitude <= 255 else float(min(2550, int(magnitude / 10) * 10))
    return math.copysign(stored, value) if stored else 0.0


def _store_loiter_turns(value: float) -> float:
    """LOITER_TURNS turns: a fraction below one is kept, otherwise whole turns ≤ 255."""
    return value if value < 1 else float(min(255, int(value)))


def _store_direction(value: float) -> float:
    """LOITER_TIME radius: only its sign is kept, read back as ±1 (0 stays 0)."""
    return math.copysign(1.0, value) if value else 0.0


def _store_takeoff_pitch(value: float) -> float:
    """NAV_TAKEOFF minimum pitch: uint16 whole degrees."""
    return float(min(65535, int(value))) if value >= 0 else 0.0


def _px4_flag(value: float) -> float:
    """PX4 keeps a bool ``value > 0`` (LOITER_TIME heading / exit cross-track): read back 1 or 0."""
    return 1.0 if value > 0 else 0.0


def _px4_vertex_count(value: float) -> float:
    """PX4 fence polygon vertex count: ``(uint16_t)(param1 + 0.5f)``."""
    if not math.isfinite(value) or value + 0.5 < 0:
        return 0.0
    return float(int(f32(f32(value) + 0.5)) & 0xFFFF)


def px4_yaw_deg(value: float) -> float:
    """A yaw as PX4 reads it back: float32 ``degrees(wrap_2pi(radians(param4)))``.

    PX4 keeps ``mission_item.yaw`` in radians in [0, 2π) (MavlinkMissionManager); every step is float32.
    Recorded on PX4 SITL (tests/fixtures/px4_storage/edge.json): -170 → 190, 359.9 → 359.89996337890625,
    -45.3 → 314.6999816894531, -720.5 → 359.5; NaN stays NaN.

    >>> px4_yaw_deg(-170.0), px4_yaw_deg(359.9), px4_yaw_deg(45.0)
    (190.0, 359.89996337890625, 45.0)
    """
    if not math.isfinite(value):
        return value if math.isnan(value) else math.nan
    pi = f32(math.pi)
    two_pi = f32(2.0 * math.pi)
    rad = f32(f32(value) * f32(pi / f32(180.0)))
    if not 0.0 <= rad < two_pi:
        wraps = math.floor(f32(rad * f32(1.0 / two_pi)))
        rad = f32(rad - f32(two_pi * wraps))
    return f32(rad * f32(f32(180.0) / pi))


def altitude_cm(z: float) -> float:
    """An altitude as ArduPilot keeps it and sends it back: ``int(z * 100.0f)`` cm, read back as ``alt * 0.01f``.

    Both products are float32 (AP_Mission keeps ``Location.alt`` as int32 cm). Recorded on ArduPlane
    SITL (tests/fixtures/sitl_storage/): 100.377 comes back as 100.3699951171875 and 120.74 as
    120.73999786376953 (the float32 product 12074.0, not the truncated 12073.99...).

    >>> altitude_cm(120.377), altitude_cm(120.74)
    (120.3699951171875, 120.73999786376953)
    """
    return f32(f32(float(int(f32(f32(z) * 100.0)))) * f32(0.01))


# --------------------------------------------------------------------------------------
# What the read-back accepts (sent, received) → bool
# --------------------------------------------------------------------------------------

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
        return same_f32(sent, received)
    return 0.0 <= min(sent, 255.0) - received < 1.0


def _whole_unsigned(sent: float, received: float) -> bool:
    return math.isfinite(sent) and sent >= 0 and 0.0 <= sent - received < 1.0


def _same_sign(sent: float, received: float) -> bool:
    return received == 0.0 or math.copysign(1.0, received) == math.copysign(1.0, sent)


def _ignored(_sent: float, _received: float) -> bool:
    return True


def _same_heading(sent: float, received: float) -> bool:
    """Yaw read back as PX4 keeps it: the same heading (mod 360°) within 1e-3°, or NaN for NaN."""
    if math.isnan(sent) or math.isnan(received):
        return math.isnan(sent) and math.isnan(received)
    return abs((received - sent + 180.0) % 360.0 - 180.0) <= 1e-3


def _flag_of(sent: float, received: float) -> bool:
    return received == _px4_flag(sent)


def _vertex_count_of(sent: float, received: float) -> bool:
    return received == _px4_vertex_count(sent)


def altitude_cm_tolerates(sent: float, received: float) -> bool:
    """Read-back check of an ArduPilot altitude (:func:`altitude_cm`)."""
    return abs(f32(sent) - received) <= ALTITUDE_TOLERANCE_M


# --------------------------------------------------------------------------------------
# The rules
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class FieldRule:
    """How one autopilot stores one parameter of one command.

    ``store(sent)`` is what the vehicle reads back; ``tolerates(sent, received)`` is the
    read-back check (``None``: the field must come back exactly, although the vehicle changes
    it; a read-back then reports the difference). ``description`` is the note a read-back
    prints when it tolerated a difference.
    """

    description: str
    store: Callable[[float], float]
    tolerates: _Check | None


_AP = Autopilot.ARDUPILOT
_PX4 = Autopilot.PX4
_PX4_YAW = "PX4 stores yaw as float32 radians in [0, 2π) (read back in degrees, e.g. -170 → 190)"

#: (storage, command, "param1".."param4") → rule; a field without a rule is stored as sent.
FIELD_RULES: Mapping[tuple[Autopilot, int, str], FieldRule] = MappingProxyType(
    {
        # observed on ArduPlane SITL (tests/fixtures/sitl_storage/) and AP_Mission's storage.
        (_AP, _WAYPOINT, "param1"): FieldRule("ArduPilot does not store NAV_WAYPOINT param1 (hold)", _zero, _ignored),
        (_AP, _WAYPOINT, "param2"): FieldRule(
            "ArduPilot stores NAV_WAYPOINT param2 as whole metres 0–255", _store_whole_m_0_255, _whole_m_0_255
        ),
        (_AP, _WAYPOINT, "param3"): FieldRule(
            "ArduPilot stores NAV_WAYPOINT param3 as whole metres 0–255 (negative → 255)",
            _store_whole_m_0_255,
            _whole_m_0_255,
        ),
        (_AP, _WAYPOINT, "param4"): FieldRule("ArduPilot does not store NAV_WAYPOINT param4 (yaw)", _zero, _ignored),
        (_AP, _LOITER_TURNS, "param1"): FieldRule(
            "ArduPilot stores LOITER_TURNS turns as a whole number ≤ 255", _store_loiter_turns, _loiter_turns
        ),
        (_AP, _LOITER_TURNS, "param3"): FieldRule(
            "ArduPilot stores LOITER_TURNS radius in whole metres ≤ 255 m, above that in 10 m steps",
            _store_loiter_turns_radius,
            _loiter_turns_radius,
        ),
        (_AP, _LOITER_UNLIM, "param3"): FieldRule(
            "ArduPilot stores loiter radii in whole metres", _store_signed_whole_m, _signed_whole_m
        ),
        (_AP, _LOITER_UNLIM, "param4"): FieldRule(
            "ArduPilot does not store LOITER_UNLIM param4 (yaw; QGroundControl writes null, NaN)", _zero, _ignored
        ),
        (_AP, _LOITER_TO_ALT, "param2"): FieldRule(
            "ArduPilot stores loiter radii in whole metres", _store_signed_whole_m, _signed_whole_m
        ),
        (_AP, _LOITER_TIME, "param3"): FieldRule(
            "ArduPilot stores only the direction of a LOITER_TIME radius (it flies WP_LOITER_RAD)", _store_direction,
            _same_sign,
        ),
        (_AP, _LOITER_TO_ALT, "param1"): FieldRule(
            "ArduPilot does not store LOITER_TO_ALT param1 (heading required)", _zero, _ignored
        ),
        (_AP, _TAKEOFF, "param1"): FieldRule(
            "ArduPilot stores NAV_TAKEOFF pitch in whole degrees", _store_takeoff_pitch, _whole_unsigned
        ),
        (_AP, _TAKEOFF, "param2"): FieldRule("ArduPilot does not store NAV_TAKEOFF param2", _zero, None),
        (_AP, _TAKEOFF, "param3"): FieldRule("ArduPilot does not store NAV_TAKEOFF param3", _zero, None),
        (_AP, _TAKEOFF, "param4"): FieldRule("ArduPilot does not store NAV_TAKEOFF param4 (yaw)", _zero, _ignored),
        # PX4 mission_item: observed on PX4 SITL (tests/fixtures/px4_storage/) and MavlinkMissionManager's
        # parse/format of global-frame items (a field mission_item does not keep comes back 0; all of them are
        # parameters MAVLink leaves empty or PX4 does not fly, so the read-back tolerates their loss).
        (_PX4, _WAYPOINT, "param3"): FieldRule("PX4 does not store NAV_WAYPOINT param3", _zero, _ignored),
        (_PX4, _WAYPOINT, "param4"): FieldRule(_PX4_YAW, px4_yaw_deg, _same_heading),
        (_PX4, _TAKEOFF, "param1"): FieldRule(
            "PX4 does not store NAV_TAKEOFF param1 (pitch: fixed-wing PX4 climbs at FW_TKO_PITCH_MIN)", _zero, _ignored
        ),
        (_PX4, _TAKEOFF, "param2"): FieldRule("PX4 does not store NAV_TAKEOFF param2", _zero, _ignored),
        (_PX4, _TAKEOFF, "param3"): FieldRule("PX4 does not store NAV_TAKEOFF param3", _zero, _ignored),
        (_PX4, _TAKEOFF, "param4"): FieldRule(_PX4_YAW, px4_yaw_deg, _same_heading),
        (_PX4, _LOITER_UNLIM, "param1"): FieldRule("PX4 does not store LOITER_UNLIM param1", _zero, _ignored),
        (_PX4, _LOITER_UNLIM, "param2"): FieldRule("PX4 does not store LOITER_UNLIM param2", _zero, _ignored),
        (_PX4, _LOITER_UNLIM, "param4"): FieldRule(_PX4_YAW, px4_yaw_deg, _same_heading),
        (_PX4, _LOITER_TIME, "param2"): FieldRule(
            "PX4 stores LOITER_TIME param2 (heading required) as a flag: > 0 reads back 1", _px4_flag, _flag_of
        ),
        (_PX4, _LOITER_TIME, "param4"): FieldRule(
            "PX4 stores LOITER_TIME param4 (exit cross-track) as a flag: > 0 reads back 1", _px4_flag, _flag_of
        ),
        (_PX4, _LOITER_TO_ALT, "param1"): FieldRule(
            "PX4 stores LOITER_TO_ALT param1 (heading required) as a flag: > 0 reads back 1", _px4_flag, _flag_of
        ),
        (_PX4, _LOITER_TO_ALT, "param3"): FieldRule("PX4 does not store LOITER_TO_ALT param3", _zero, _ignored),
        (_PX4, _LOITER_TO_ALT, "param4"): FieldRule(
            "PX4 stores LOITER_TO_ALT param4 (exit cross-track) as a flag: > 0 reads back 1", _px4_flag, _flag_of
        ),
        (_PX4, _LAND, "param1"): FieldRule("PX4 does not store NAV_LAND param1 (abort altitude)", _zero, _ignored),
        (_PX4, _LAND, "param3"): FieldRule("PX4 does not store NAV_LAND param3", _zero, _ignored),
        (_PX4, _LAND, "param4"): FieldRule(_PX4_YAW, px4_yaw_deg, _same_heading),
    }
)

#: PX4 fence and rally items (mission_type 1 and 2): (command, "param1".."param4") → stored value.
#: Observed: circle radii kept (float32), a rally point's param1 comes back 0, a fence item's autocontinue 0
#: (a rally point's is kept);
#: the source: every other parameter of these comes back 0, a polygon's vertex count is
#: ``(uint16_t)(param1 + 0.5f)``.
_PX4_FENCE_RALLY_STORE: Mapping[tuple[int, str], Callable[[float], float]] = MappingProxyType(
    {
        **{(c, "param1"): _px4_vertex_count for c in _FENCE_POLYGON},
        **{(c, "param1"): _kept for c in _FENCE_CIRCLE},
    }
)

_PARAMS = ("param1", "param2", "param3", "param4")


def field_rule(storage: str, command: int, name: str) -> FieldRule | None:
    """The storage rule of parameter ``name`` of ``command``, or None (stored as sent)."""
    return FIELD_RULES.get((Autopilot(storage), command, name))


def home_in_item0(storage: str) -> bool:
    """True when the vehicle replaces mission item 0 by its home (ArduPilot)."""
    return storage == Autopilot.ARDUPILOT


def stores_altitude_cm(storage: str) -> bool:
    """True when the vehicle keeps altitudes in whole centimetres (ArduPilot)."""
    return storage == Autopilot.ARDUPILOT


def reports_frame_without_int(storage: str) -> bool:
    """True when the vehicle reports ``MAV_FRAME_*_INT`` frames without ``_INT`` (ArduPilot).

    A read-back tolerates that for every storage: common.xml makes them synonyms.
    """
    return storage == Autopilot.ARDUPILOT


def reports_frame_with_int(storage: str) -> bool:
    """True when the vehicle reports global frames as their ``_INT`` synonym (PX4: 3 → 6, 0 → 5)."""
    return storage == Autopilot.PX4


def position_tolerates(storage: str, frame: int, sent: int, received: int) -> bool:
    """Read-back check of x or y of an item in a frame without position (MAV_FRAME_MISSION).

    PX4 keeps those in a float32 parameter: 473987319 comes back as 473987328 (recorded). The other
    storages keep the integer exactly.
    """
    if storage == Autopilot.PX4 and frame == _mavlink.MAV_FRAME_MISSION:
        return received == round(f32(float(sent)))
    return sent == received


def latlon_tolerance_deg_e7(storage: str) -> int:
    """How far latitude/longitude may come back, in degE7 (PX4 stores double degrees: ±1)."""
    return 1 if storage == Autopilot.PX4 else 0


def mission_capacity(storage: str) -> int | None:
    """Mission items the vehicle holds (ArduPilot: home included); None when unlimited.

    The profile's limit: ArduPlane SITL's 655, PX4's 500 of NuttX boards. (PX4 SITL announces 10000:
    it answers a MISSION_COUNT of 10001 with MAV_MISSION_NO_SPACE, tests/fixtures/px4_storage/refusal.json.)
    """
    return get_profile(storage).max_items or None


#: fence and rally items PX4 holds (observed on PX4 SITL: a MISSION_COUNT of 65 fence or 33 rally items
#: is answered MAV_MISSION_NO_SPACE; dataman's fence and safe-point slots)
PX4_FENCE_CAPACITY = 64
PX4_RALLY_CAPACITY = 32


def fence_rally_capacity(storage: str, mission_type: int) -> int | None:
    """Fence (1) or rally (2) items the vehicle holds; None when not known (ArduPilot, generic)."""
    if storage != Autopilot.PX4:
        return None
    return {1: PX4_FENCE_CAPACITY, 2: PX4_RALLY_CAPACITY}.get(mission_type)


def stored_item(storage: str, item: RawItem) -> RawItem:
    """What the vehicle reads back for an accepted mission item (not item 0 of ArduPilot).

    ArduPilot: frames without ``_INT``, altitudes in centimetres (except in MAV_FRAME_MISSION)
    and the parameter rules of :data:`FIELD_RULES`; PX4: frames with ``_INT``, its parameter rules,
    x/y of MAV_FRAME_MISSION items as float32, ``current`` on the first item, and fence / rally items
    (mission_type 1, 2) as PX4 keeps them; generic: as sent. The caller has checked that the vehicle
    accepts the item (finite parameters where needed).

    >>> wp = RawItem(seq=1, frame=6, command=16, param2=12.7, param3=-3.0, z=50.004)
    >>> back = stored_item("ardupilot", wp)
    >>> back.frame, back.param2, back.param3, back.z
    (3, 12.0, 255.0, 50.0)
    >>> back = stored_item("px4", RawItem(seq=1, frame=3, command=16, param3=-3.0, param4=-170.0, z=50.004))
    >>> back.frame, back.param3, back.param4
    (6, 0.0, 190.0)
    """
    autopilot = Autopilot(storage)
    if autopilot == Autopilot.PX4:
        return _px4_stored_item(item)
    frame = frame_without_int(item.frame) if reports_frame_without_int(autopilot) else item.frame
    if autopilot == Autopilot.ARDUPILOT and item.frame == _mavlink.MAV_FRAME_MISSION:
        frame = _mavlink.MAV_FRAME_GLOBAL  # a command without a position reads back in AP_Mission's default frame
    z = item.z
    if stores_altitude_cm(autopilot) and item.frame != _mavlink.MAV_FRAME_MISSION:
        z = altitude_cm(item.z)
    p1, p2, p3, p4 = (_stored_param(autopilot, item.command, name, getattr(item, name)) for name in _PARAMS)
    return replace(item, frame=frame, z=z, param1=p1, param2=p2, param3=p3, param4=p4)


def _px4_stored_item(item: RawItem) -> RawItem:
    frame = _FRAME_WITH_INT.get(item.frame, item.frame)
    current = 1 if item.seq == 0 else 0
    if item.mission_type != _MISSION_TYPE_MISSION:
        p1, p2, p3, p4 = (_PX4_FENCE_RALLY_STORE.get((item.command, name), _zero)(getattr(item, name))
                          for name in _PARAMS)
        autocontinue = 0 if item.mission_type == _MISSION_TYPE_FENCE else item.autocontinue
        return replace(item, frame=frame, current=current, autocontinue=autocontinue, param1=p1, param2=p2,
                       param3=p3, param4=p4)
    if item.frame == _mavlink.MAV_FRAME_MISSION:
        return replace(item, current=current, x=round(f32(float(item.x))), y=round(f32(float(item.y))))
    p1, p2, p3, p4 = (_stored_param(Autopilot.PX4, item.command, name, getattr(item, name)) for name in _PARAMS)
    return replace(item, frame=frame, current=current, param1=p1, param2=p2, param3=p3, param4=p4)


def _stored_param(storage: Autopilot, command: int, name: str, value: float) -> float:
    rule = FIELD_RULES.get((storage, command, name))
    return value if rule is None else rule.store(value)


def model_differences(storage: str, sent: RawItem, stored: RawItem) -> list[str]:
    """Where :func:`stored_item` disagrees with what a real vehicle stored for ``sent``.

    For tests that feed recorded (sent, read back) pairs; an empty list means the model
    predicts the recorded item field by field (floats compared as float32).
    """
    model = stored_item(storage, sent)
    out: list[str] = []
    for f in fields(RawItem):
        want, got = getattr(model, f.name), getattr(stored, f.name)
        same = same_f32(want, got) if isinstance(want, float) else want == got
        if not same:
            out.append(f"{f.name}: sent {getattr(sent, f.name)!r}, model {want!r}, vehicle {got!r}")
    return out
