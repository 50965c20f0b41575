"""The ``geoFence`` of a QGroundControl ``.plan``: its exclusion circles and polygons.

Circles are ``{"circle": {"center": [lat, lon], "radius": m}, "inclusion": false, ...}`` and polygons
``{"polygon": [[lat, lon], ...], "inclusion": false, ...}``. Inclusion fences (the area to stay inside)
are not no-fly zones: they are skipped with a note. QGC ignores a fence whose ``version`` is missing
or 1; here that is an error, so a fence the user asked for is never dropped silently. Names are
``"<file name> circle <i>"`` and ``"<file name> polygon <i>"`` (QGC fences have no names).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gcsplan.mission.zone_files._common import Collector, PendingCircle, PendingRing, is_number, show


def read_qgc_plan(data: object, col: Collector) -> None:
    """Read an already-parsed ``.plan`` JSON object's geoFence into ``col``."""
    if not isinstance(data, Mapping):
        raise col.fail("the top level", f"must be a JSON object, got {show(data)}")
    if data.get("fileType") != "Plan":
        raise col.fail("fileType", f"must be 'Plan' (a QGroundControl plan), got {show(data.get('fileType'))}")
    fence = data.get("geoFence")
    if fence is None:
        col.note("the plan has no geoFence; no zones")
        return
    if not isinstance(fence, Mapping):
        raise col.fail("geoFence", f"must be a mapping, got {show(fence)}")
    if fence.get("version") != 2:
        raise col.fail("geoFence.version", f"must be 2 (QGC ignores fences of other versions), "
                                           f"got {show(fence.get('version'))}")
    circles = _items(fence, "circles", col)
    polygons = _items(fence, "polygons", col)
    for i, item in enumerate(circles):
        where = f"geoFence.circles[{i}]"
        if _inclusion(item, where, col):
            continue
        circle = item.get("circle")
        if not isinstance(circle, Mapping):
            raise col.fail(f"{where}.circle", f"must be a mapping with center and radius, got {show(circle)}")
        lat, lon = _lat_lon(circle.get("center"), f"{where}.circle.center", col)
        radius = circle.get("radius")
        if not is_number(radius):
            raise col.fail(f"{where}.circle.radius", f"must be a number (metres), got {show(radius)}")
        col.add([PendingCircle(where=f"{where}.circle", name=f"{col.file_name} circle {i}",
                               lat_deg=lat, lon_deg=lon, radius_m=float(radius))])
    for i, item in enumerate(polygons):
        where = f"geoFence.polygons[{i}]"
        if _inclusion(item, where, col):
            continue
        verts = item.get("polygon")
        if not isinstance(verts, list):
            raise col.fail(f"{where}.polygon", f"must be a list of [lat, lon] pairs, got {show(verts)}")
        ring = tuple(_lat_lon(v, f"{where}.polygon[{j}]", col) for j, v in enumerate(verts))
        col.add([PendingRing(where=f"{where}.polygon", name=f"{col.file_name} polygon {i}", vertices_deg=ring)])
    if not circles and not polygons:
        col.note("the geoFence has no circles or polygons; no zones")


def _items(fence: Mapping[str, Any], key: str, col: Collector) -> list[Any]:
    items = fence.get(key, [])
    if not isinstance(items, list):
        raise col.fail(f"geoFence.{key}", f"must be a list, got {show(items)}")
    return items


def _inclusion(item: object, where: str, col: Collector) -> bool:
    """True (with a note) for an inclusion fence; raises unless ``inclusion`` is a boolean."""
    if not isinstance(item, Mapping):
        raise col.fail(where, f"must be a mapping, got {show(item)}")
    inclusion = item.get("inclusion")
    if not isinstance(inclusion, bool):
        raise col.fail(f"{where}.inclusion", f"must be true or false, got {show(inclusion)}")
    if inclusion:
        col.note(f"{where} is an inclusion fence (the area to stay inside), not a no-fly zone; skipped")
    return inclusion


def _lat_lon(value: object, where: str, col: Collector) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) not in (2, 3) or not all(is_number(v) for v in value):
        raise col.fail(where, f"must be a [lat_deg, lon_deg] pair of numbers, got {show(value)}")
    return float(value[0]), float(value[1])
