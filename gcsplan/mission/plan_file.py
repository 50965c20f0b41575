"""The one reader of QGroundControl ``.plan`` files: a JSON document checked once into typed records.

:func:`loads_plan_file` (text) and :func:`plan_from_json` (an already-parsed JSON value) check the
document's shape and types and return a :class:`PlanFile`. Every reader of ``.plan`` files in gcsplan
reads through it: a plan to repair (:mod:`gcsplan.mission.qgc_repair`), the geoFence as a zone file
(:mod:`gcsplan.mission.zone_files.qgc_plan`), a plan to upload (:func:`gcsplan.export.qgc_plan.loads_plan`)
and the repaired plan that gets the input's fence and rally points back (:mod:`gcsplan.app.repair`).

What is checked here holds for every use of a plan (formats.md §1):

- ``fileType`` is ``"Plan"``; ``version``, when given, is 1; ``mission.version``, when given, is 2;
- ``mission.items`` is a list of mappings with a string ``type``; a ``SimpleItem`` has an integer
  ``command`` and ``frame``, a boolean ``autoContinue`` and exactly 7 ``params``, each a number or
  ``null`` (read as NaN), as QGroundControl requires; other items (``ComplexItem``: surveys, corridor
  scans, structure scans, landing patterns) are kept as :class:`PlanComplexItem` with their type and,
  for the transect-style ones (``survey``, ``CorridorScan``), the mission items QGroundControl stored
  for them (``TransectStyleComplexItem.Items``, each checked as a ``SimpleItem``);
- ``plannedHomePosition`` is three finite numbers; ``cruiseSpeed``, ``hoverSpeed`` are numbers;
  ``firmwareType``, ``vehicleType`` are integers;
- a geoFence of ``version`` 2 has circles and polygons with a boolean ``inclusion`` and [lat, lon]
  positions of numbers, a circle a number ``radius``; a geoFence of any other version (QGroundControl's
  GeoFenceController "just ignores old version 1 or prior data") is not read, only what it holds is
  counted (:attr:`PlanFence.ignored_entries`, see :func:`ignored_fence_note`);
  ``rallyPoints.points`` are [lat, lon, alt] numbers.

Keys this reader does not know are never an error (QGroundControl and its forks add keys); they stay in
:attr:`PlanFile.document`. What a use needs beyond that is checked by that use, in its own words: that a
section or field is present (a plan to upload needs ``version``, ``firmwareType``,
``plannedHomePosition`` and a ``geoFence``; a plan to repair needs ``mission.items``), radii and
latitudes in range, complex items with stored items (upload). Sections and optional fields that are
absent (or ``null``) are None.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeGuard

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_field_value as _show

__all__ = [
    "GEOFENCE_VERSION",
    "MISSION_VERSION",
    "PLAN_FILE_VERSION",
    "PlanCircle",
    "PlanComplexItem",
    "PlanFence",
    "PlanFile",
    "PlanHome",
    "PlanMission",
    "PlanMissionItem",
    "PlanPolygon",
    "PlanRally",
    "PlanRallyPoint",
    "PlanSimpleItem",
    "ignored_fence_note",
    "loads_plan_file",
    "missing",
    "plan_from_json",
]

#: the ``version`` of a ``.plan`` file, of its ``mission`` and of its ``geoFence`` (QGroundControl 4)
PLAN_FILE_VERSION = 1
MISSION_VERSION = 2
GEOFENCE_VERSION = 2
#: the number of ``params`` of a ``SimpleItem``: param1..param4, then x (lat), y (lon), z (alt)
N_PARAMS = 7


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanSimpleItem:
    """A ``SimpleItem`` of ``mission.items``: one MAVLink mission item as QGroundControl stores it."""

    index: int
    command: int
    frame: int
    auto_continue: bool
    #: param1..param4, param5 (x, latitude in global frames), param6 (y, longitude), param7 (z, altitude);
    #: ``null`` is NaN
    params: tuple[float, ...]
    do_jump_id: int | None = None
    #: the item in messages when it is not ``mission.items[<index>]`` (an item stored in a complex item,
    #: a row of a ``.waypoints`` file)
    label: str | None = None

    @property
    def where(self) -> str:
        """The item in messages: ``mission.items[<index>]`` (or its :attr:`label`)."""
        return self.label or f"mission.items[{self.index}]"


#: complexItemType values whose items QGroundControl stores in ``TransectStyleComplexItem.Items``
TRANSECT_STYLE_TYPES = ("survey", "CorridorScan")


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanComplexItem:
    """An item of ``mission.items`` that is not a ``SimpleItem`` (a survey, a corridor scan ...).

    ``items`` are the mission items QGroundControl stored for it (``TransectStyleComplexItem.Items`` of a
    survey or corridor scan, in order, each named ``mission.items[<index>].TransectStyleComplexItem.Items[<j>]``);
    None when the item stores none (a ``StructureScan`` or a landing pattern, which QGroundControl rebuilds
    from its parameters) or the key is absent. The rest of the item (polygon, camera) is not read.
    """

    index: int
    type: str
    complex_item_type: str | None = None
    items: tuple[PlanSimpleItem, ...] | None = None

    @property
    def kind(self) -> str:
        """The item in words: ``"ComplexItem 'survey'"``."""
        return f"{self.type} {self.complex_item_type!r}" if self.complex_item_type else self.type

    @property
    def where(self) -> str:
        """The item in messages: ``mission.items[<index>]``."""
        return f"mission.items[{self.index}]"


PlanMissionItem = PlanSimpleItem | PlanComplexItem


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanHome:
    """``mission.plannedHomePosition``."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanMission:
    """The ``mission`` section; a field that is absent is None."""

    version: int | None = None
    firmware_type: int | None = None
    vehicle_type: int | None = None
    cruise_speed_m_s: float | None = None
    hover_speed_m_s: float | None = None
    home: PlanHome | None = None
    items: tuple[PlanMissionItem, ...] | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanCircle:
    """``geoFence.circles[<index>]``: an inclusion or exclusion circle."""

    index: int
    inclusion: bool
    lat_deg: float
    lon_deg: float
    radius_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanPolygon:
    """``geoFence.polygons[<index>]``: an inclusion or exclusion polygon, vertices (lat, lon) in file order."""

    index: int
    inclusion: bool
    vertices_deg: tuple[tuple[float, float], ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanFence:
    """The ``geoFence`` section; ``circles``/``polygons`` are None when the key is absent."""

    version: int | None
    circles: tuple[PlanCircle, ...] | None
    polygons: tuple[PlanPolygon, ...] | None
    has_breach_return: bool = False
    #: a geoFence whose version is not 2 (not read): its keys holding a non-empty list (but ``breachReturn``,
    #: a point) and their lengths (``(("polygon", 4),)`` for an old version-1 fence polygon of 4 vertices)
    ignored_entries: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRallyPoint:
    """One of ``rallyPoints.points``."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRally:
    """The ``rallyPoints`` section."""

    points: tuple[PlanRallyPoint, ...] = ()
    version: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanFile:
    """A checked ``.plan`` document; ``source`` names it in messages.

    ``document`` is the JSON as read, for a writer that copies a section unchanged (keys this reader
    does not know included); read the typed fields, not the document.
    """

    source: str
    version: int | None
    mission: PlanMission | None
    geofence: PlanFence | None
    rally: PlanRally | None
    document: Mapping[str, Any] = field(repr=False, compare=False)


def ignored_fence_note(plan: PlanFile) -> str | None:
    """A note for a geoFence that QGroundControl ignores (its ``version`` is not 2), or None.

    QGroundControl's GeoFenceController "just ignores old version 1 or prior data"; so does every use
    here (upload, fly and repair go on without the fence, with this note). A fence that holds shapes
    (a non-empty ``polygon``, ``polygons`` or ``circles`` list) would be expected to be flown: it is refused.

    Raises
    ------
    MissionFileError
        For an ignored geoFence that holds shapes; the message names the file, the field, the value and
        what to do.
    """
    fence = plan.geofence
    if fence is None or fence.version == GEOFENCE_VERSION:
        return None
    version = "missing" if fence.version is None else str(fence.version)
    if fence.ignored_entries:
        held = ", ".join(f"geoFence.{key} with {n} entr{'y' if n == 1 else 'ies'}" for key, n in fence.ignored_entries)
        raise MissionFileError(
            f"{plan.source}: geoFence.version must be {GEOFENCE_VERSION}, got {version}, and the fence holds shapes "
            f"({held}): QGroundControl ignores a geoFence of any other version, so these fences would not be "
            f"flown; draw them again in QGroundControl 4 and save (geoFence version {GEOFENCE_VERSION}), or delete "
            f"them from the file to fly without them")
    return (f"{Path(plan.source).name}: the geoFence of version {version} (an old format) holds no fence and is "
            f"ignored, as QGroundControl ignores it")


def missing(source: str, name: str) -> MissionFileError:
    """The error (to raise) for a section or field a use of the plan needs: ``"<file>: <name> is missing"``."""
    return MissionFileError(f"{source}: {name} is missing")


def loads_plan_file(text: str, source: str) -> PlanFile:
    """Parse and check the text of a ``.plan`` file (see the module docstring); ``source`` names it.

    >>> plan = loads_plan_file('{"fileType": "Plan", "version": 1, "mission": {"items": []}}', "m.plan")
    >>> plan.mission.items, plan.geofence
    ((), None)

    Raises
    ------
    MissionFileError
        When the text is not JSON or the document is not a valid plan; the message names the file, the
        field, the value and what is expected.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{source}: line {exc.lineno} column {exc.colno}: not valid JSON: {exc.msg}"
                               ) from None
    except RecursionError:
        raise MissionFileError(f"{source}: not readable JSON: it is nested too deeply") from None
    except ValueError as exc:  # a number of more than 4300 digits
        raise MissionFileError(f"{source}: not readable JSON: {str(exc).split(';')[0]}") from None
    return plan_from_json(data, source)


def plan_from_json(data: object, source: str) -> PlanFile:
    """Check an already-parsed ``.plan`` JSON value (see :func:`loads_plan_file`)."""
    if not isinstance(data, Mapping):
        raise _fail(source, "the top level", f"must be a JSON object, got {_show(data)}")
    if data.get("fileType") != "Plan":
        raise _fail(source, "fileType", f"must be 'Plan' (a QGroundControl plan), got {_show(data.get('fileType'))}")
    version = _version(data, "version", PLAN_FILE_VERSION, "", source)
    mission, fence, rally = data.get("mission"), data.get("geoFence"), data.get("rallyPoints")
    return PlanFile(source=source, version=version,
                    mission=None if mission is None else _mission(mission, source),
                    geofence=None if fence is None else _fence(fence, source),
                    rally=None if rally is None else _rally(rally, source), document=data)


# --------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------


def _mission(value: object, source: str) -> PlanMission:
    m = _mapping(value, "mission", source)
    items = m.get("items")
    if "items" in m and not isinstance(items, list):
        raise _fail(source, "mission.items", f"must be a list, got {_show(items)}")
    return PlanMission(
        version=_version(m, "version", MISSION_VERSION, "mission.", source),
        firmware_type=_integer(m, "firmwareType", "a MAV_AUTOPILOT number", source),
        vehicle_type=_integer(m, "vehicleType", "a MAV_TYPE number", source),
        cruise_speed_m_s=_speed(m, "cruiseSpeed", source),
        hover_speed_m_s=_speed(m, "hoverSpeed", source),
        home=_home(m.get("plannedHomePosition"), source),
        items=None if items is None else tuple(_item(it, i, source) for i, it in enumerate(items)),
    )


def _home(value: object, source: str) -> PlanHome | None:
    if value is None:
        return None
    if not (isinstance(value, list) and len(value) == 3 and all(_is_number(v) and math.isfinite(v) for v in value)):
        raise _fail(source, "mission.plannedHomePosition", f"must be [lat, lon, altitude AMSL], got {_show(value)}")
    return PlanHome(lat_deg=float(value[0]), lon_deg=float(value[1]), alt_amsl_m=float(value[2]))


def _item(value: object, index: int, source: str) -> PlanMissionItem:
    where = f"mission.items[{index}]"
    it = _mapping(value, where, source)
    kind = _required(it, "type", where, source)
    if not isinstance(kind, str):
        raise _fail(source, f"{where}.type", f"must be a string, got {_show(kind)}")
    if kind != "SimpleItem":
        return _complex_item(it, index, kind, source)
    return _simple_item(it, index, where, None, source)


def _complex_item(it: Mapping[str, Any], index: int, kind: str, source: str) -> PlanComplexItem:
    """A ``ComplexItem`` (or any other type): its type and, for a transect-style one, its stored items."""
    where = f"mission.items[{index}]"
    complex_type = it.get("complexItemType")
    if complex_type is not None and not isinstance(complex_type, str):
        raise _fail(source, f"{where}.complexItemType", f"must be a string, got {_show(complex_type)}")
    transect = it.get("TransectStyleComplexItem")
    if transect is None:
        return PlanComplexItem(index=index, type=kind, complex_item_type=complex_type)
    prefix = f"{where}.TransectStyleComplexItem"
    stored = _list(_mapping(transect, prefix, source), "Items", f"{prefix}.", source)
    if stored is None:
        return PlanComplexItem(index=index, type=kind, complex_item_type=complex_type)
    items: list[PlanSimpleItem] = []
    for j, value in enumerate(stored):
        label = f"{prefix}.Items[{j}]"
        sub = _mapping(value, label, source)
        sub_kind = _required(sub, "type", label, source)
        if sub_kind != "SimpleItem":
            raise _fail(source, f"{label}.type", f"must be 'SimpleItem', got {_show(sub_kind)}")
        items.append(_simple_item(sub, index, label, label, source))
    return PlanComplexItem(index=index, type=kind, complex_item_type=complex_type, items=tuple(items))


def _simple_item(it: Mapping[str, Any], index: int, where: str, label: str | None, source: str) -> PlanSimpleItem:
    command = _required(it, "command", where, source)
    frame = _required(it, "frame", where, source)
    auto = _required(it, "autoContinue", where, source)
    params = _required(it, "params", where, source)
    if not _is_int(command):
        raise _fail(source, f"{where}.command", f"must be an integer (MAV_CMD), got {_show(command)}")
    if not _is_int(frame):
        raise _fail(source, f"{where}.frame", f"must be an integer (MAV_FRAME), got {_show(frame)}")
    if not isinstance(auto, bool):
        raise _fail(source, f"{where}.autoContinue", f"must be true or false, got {_show(auto)}")
    if not isinstance(params, list):
        raise _fail(source, f"{where}.params", f"must be a list of {N_PARAMS} numbers or nulls, got {_show(params)}")
    if len(params) != N_PARAMS:
        raise _fail(source, f"{where}.params", f"must have {N_PARAMS} entries, got {len(params)}")
    for i, p in enumerate(params):
        if p is not None and not _is_number(p):
            raise _fail(source, f"{where}.params[{i}]", f"must be a number or null, got {_show(p)}")
    jump = it.get("doJumpId")
    if jump is not None and not _is_int(jump):
        raise _fail(source, f"{where}.doJumpId", f"must be an integer, got {_show(jump)}")
    return PlanSimpleItem(index=index, command=command, frame=frame, auto_continue=auto,
                          params=tuple(math.nan if p is None else float(p) for p in params), do_jump_id=jump,
                          label=label)


def _fence(value: object, source: str) -> PlanFence:
    fence = _mapping(value, "geoFence", source)
    version = fence.get("version")
    if version is not None and not _is_int(version):
        raise _fail(source, "geoFence.version", f"must be an integer, got {_show(version)}")
    if version != GEOFENCE_VERSION:
        # QGroundControl ignores the fence (an old format): not read, what it holds counted
        held = tuple((str(k), len(v)) for k, v in fence.items() if isinstance(v, list) and v and k != "breachReturn")
        return PlanFence(version=version, circles=None, polygons=None, has_breach_return="breachReturn" in fence,
                         ignored_entries=held)
    circles = _list(fence, "circles", "geoFence.", source)
    polygons = _list(fence, "polygons", "geoFence.", source)
    return PlanFence(version=version,
                     circles=None if circles is None else tuple(_circle(c, i, source) for i, c in enumerate(circles)),
                     polygons=None if polygons is None else tuple(
                         _polygon(p, i, source) for i, p in enumerate(polygons)),
                     has_breach_return="breachReturn" in fence)


def _circle(value: object, index: int, source: str) -> PlanCircle:
    where = f"geoFence.circles[{index}]"
    item = _mapping(value, where, source)
    inclusion = _inclusion(item, where, source)
    circle = item.get("circle")
    if not isinstance(circle, Mapping):
        raise _fail(source, f"{where}.circle", f"must be a mapping with center and radius, got {_show(circle)}")
    lat, lon = _lat_lon(circle.get("center"), f"{where}.circle.center", source)
    radius = circle.get("radius")
    if not _is_number(radius):
        raise _fail(source, f"{where}.circle.radius", f"must be a number (metres), got {_show(radius)}")
    return PlanCircle(index=index, inclusion=inclusion, lat_deg=lat, lon_deg=lon, radius_m=float(radius))


def _polygon(value: object, index: int, source: str) -> PlanPolygon:
    where = f"geoFence.polygons[{index}]"
    item = _mapping(value, where, source)
    inclusion = _inclusion(item, where, source)
    verts = item.get("polygon")
    if not isinstance(verts, list):
        raise _fail(source, f"{where}.polygon", f"must be a list of [lat, lon] pairs, got {_show(verts)}")
    return PlanPolygon(index=index, inclusion=inclusion,
                       vertices_deg=tuple(_lat_lon(v, f"{where}.polygon[{j}]", source) for j, v in enumerate(verts)))


def _rally(value: object, source: str) -> PlanRally:
    rally = _mapping(value, "rallyPoints", source)
    version = rally.get("version")
    if version is not None and not _is_int(version):
        raise _fail(source, "rallyPoints.version", f"must be an integer, got {_show(version)}")
    points = _list(rally, "points", "rallyPoints.", source) or []
    out: list[PlanRallyPoint] = []
    for i, p in enumerate(points):
        if not (isinstance(p, list) and len(p) == 3 and all(_is_number(v) for v in p)):
            raise _fail(source, f"rallyPoints.points[{i}]",
                        f"must be [lat_deg, lon_deg, alt_m] (numbers), got {_show(p)}")
        out.append(PlanRallyPoint(lat_deg=float(p[0]), lon_deg=float(p[1]), alt_m=float(p[2])))
    return PlanRally(points=tuple(out), version=version)


# --------------------------------------------------------------------------------------
# fields
# --------------------------------------------------------------------------------------


def _fail(source: str, where: str, message: str) -> MissionFileError:
    return MissionFileError(f"{source}: {where} {message}")


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_int(value: object) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool)


def _mapping(value: object, where: str, source: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _fail(source, where, f"must be a mapping, got {_show(value)}")
    return value


def _required(obj: Mapping[str, Any], key: str, where: str, source: str) -> object:
    if key not in obj:
        raise missing(source, f"{where}.{key}")
    return obj[key]


def _list(obj: Mapping[str, Any], key: str, prefix: str, source: str) -> Sequence[Any] | None:
    """``obj[key]``, a list; None when the key is absent (``null`` is not a list)."""
    if key not in obj:
        return None
    value = obj[key]
    if not isinstance(value, list):
        raise _fail(source, f"{prefix}{key}", f"must be a list, got {_show(value)}")
    return value


def _version(obj: Mapping[str, Any], key: str, expected: int, prefix: str, source: str) -> int | None:
    if key not in obj:
        return None
    value = obj[key]
    if not (_is_int(value) and value == expected):
        raise _fail(source, f"{prefix}{key}", f"must be {expected}, got {_show(value)}")
    return value


def _integer(obj: Mapping[str, Any], key: str, what: str, source: str) -> int | None:
    """An integer field; an integral float (``3.0``) is taken as that integer."""
    value = obj.get(key)
    if value is None:
        return None
    if not (_is_number(value) and float(value).is_integer()):
        raise _fail(source, f"mission.{key}", f"must be {what}, got {_show(value)}")
    return int(value)


def _speed(obj: Mapping[str, Any], key: str, source: str) -> float | None:
    value = obj.get(key)
    if value is None:
        return None
    if not _is_number(value):
        raise _fail(source, f"mission.{key}", f"must be a number (m/s), got {_show(value)}")
    return float(value)


def _inclusion(item: Mapping[str, Any], where: str, source: str) -> bool:
    inclusion = item.get("inclusion")
    if not isinstance(inclusion, bool):
        raise _fail(source, f"{where}.inclusion", f"must be true or false, got {_show(inclusion)}")
    return inclusion


def _lat_lon(value: object, where: str, source: str) -> tuple[float, float]:
    """A [lat, lon] or [lat, lon, alt] list of numbers, as (lat, lon)."""
    if not isinstance(value, list) or len(value) not in (2, 3) or not all(_is_number(v) for v in value):
        raise _fail(source, where, f"must be a [lat_deg, lon_deg] pair of numbers, got {_show(value)}")
    return float(value[0]), float(value[1])
