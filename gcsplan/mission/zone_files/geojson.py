"""GeoJSON zones (RFC 7946): Polygon and MultiPolygon outlines, and Point features with ``radius_m``.

A FeatureCollection, a single Feature or a bare geometry is read. Positions are ``[lon_deg, lat_deg]``
(a third number, the elevation, is ignored). Each polygon of a MultiPolygon or GeometryCollection is a
zone of its own, named ``"<name> part <k>"``. Names come from the ``name`` property, else
``"<file name> #<feature index>"``.

Holes are not kept: a hole is airspace outside the zone, so keeping only the outer ring makes the
zone larger, which is safe; a note says so. Lines, and points without ``radius_m``, enclose no area:
they are skipped with a note. Malformed coordinates are refused.

The geometry walker (:func:`pending_zones`) also reads the ``__geo_interface__`` of the KML reader's
geometries.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from gcsplan.errors import show_field_value as show
from gcsplan.mission.zone_files._common import Collector, PendingCircle, PendingRing, is_number

GEOMETRY_TYPES = ("Point", "MultiPoint", "LineString", "MultiLineString", "Polygon", "MultiPolygon",
                  "GeometryCollection")
GEOJSON_TYPES = ("FeatureCollection", "Feature", *GEOMETRY_TYPES)

#: the ``crs`` names (GeoJSON 2008) that mean lon/lat on WGS 84
_LON_LAT_CRS = ("urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:OGC::CRS84", "urn:ogc:def:crs:EPSG::4326",
                "EPSG:4326", "CRS84", "OGC:CRS84")


def read_geojson(data: object, col: Collector) -> None:
    """Read already-parsed GeoJSON ``data`` into ``col`` (raises :class:`MissionFileError`)."""
    if not isinstance(data, Mapping) or data.get("type") not in GEOJSON_TYPES:
        got = show(data.get("type")) if isinstance(data, Mapping) else show(data)
        raise col.fail("type", f"must be one of {', '.join(GEOJSON_TYPES)}, got {got}")
    _check_crs(data, col)
    kind = data["type"]
    if kind == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise col.fail("features", f"must be a list of Feature objects, got {show(features)}")
        for i, feature in enumerate(features):
            _read_feature(feature, i, f"features[{i}]", col)
    elif kind == "Feature":
        _read_feature(data, 0, "the Feature", col)
    else:
        name = f"{col.file_name} #0"
        col.add_parts(pending_zones(data, "the geometry", name, None, col), name)
    if not col.circles and not col.polygons and not col.left_out:
        col.note("no zones found")


def parse_json(text: str, col: Collector) -> Any:
    """``json.loads`` with an error naming the line and column."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise col.fail("", f"is not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise col.fail("", "is not readable JSON: it is nested too deeply") from None
    except ValueError as exc:  # a number of more than 4300 digits
        raise col.fail("", f"is not readable JSON: {str(exc).split(';')[0]}") from None


def _check_crs(data: Mapping[str, Any], col: Collector) -> None:
    crs = data.get("crs")
    if crs is None:
        return
    name = crs.get("properties", {}).get("name") if isinstance(crs, Mapping) else None
    if not isinstance(name, str) or name.strip() not in _LON_LAT_CRS:
        raise col.fail("crs", f"must be lon/lat on WGS 84 (CRS84 or EPSG:4326, as RFC 7946 requires), "
                              f"got {show(name if name is not None else crs)}")


def feature_name(props: Mapping[str, Any], index: int, col: Collector) -> str:
    """The ``name`` (or ``Name``, ``NAME``) property, else ``"<file name> #<index>"``."""
    for key in ("name", "Name", "NAME"):
        value = props.get(key)
        if value is not None and str(value).strip():
            return str(value).strip()
    return f"{col.file_name} #{index}"


def _read_feature(feature: object, index: int, where: str, col: Collector) -> None:
    if not isinstance(feature, Mapping) or feature.get("type") != "Feature":
        got = show(feature.get("type")) if isinstance(feature, Mapping) else show(feature)
        raise col.fail(f"{where}.type", f"must be 'Feature', got {got}")
    props = feature.get("properties") or {}
    if not isinstance(props, Mapping):
        raise col.fail(f"{where}.properties", f"must be a mapping or null, got {show(props)}")
    name = feature_name(props, index, col)
    label = f"{where} ({name!r})"
    radius = props.get("radius_m")
    if radius is not None and not (is_number(radius) and radius > 0):
        raise col.fail(f"{label}.properties.radius_m", f"must be a number > 0 (metres), got {show(radius)}")
    geometry = feature.get("geometry")
    if geometry is None:
        col.note(f"{label} has no geometry; skipped")
        return
    col.add_parts(pending_zones(geometry, f"{label}.geometry", name, radius, col), name)


def pending_zones(geometry: object, where: str, name: str, radius_m: float | None, col: Collector,
                  *, points_hint: str = "it has no radius_m property") -> list[PendingCircle | PendingRing]:
    """The zones of one GeoJSON geometry mapping (recursing into collections); notes for skipped parts."""
    if not isinstance(geometry, Mapping) or geometry.get("type") not in GEOMETRY_TYPES:
        got = show(geometry.get("type")) if isinstance(geometry, Mapping) else show(geometry)
        raise col.fail(f"{where}.type", f"must be one of {', '.join(GEOMETRY_TYPES)}, got {got}")
    kind = geometry["type"]
    if kind == "GeometryCollection":
        parts = _list(geometry.get("geometries"), f"{where}.geometries", col)
        out: list[PendingCircle | PendingRing] = []
        for k, g in enumerate(parts):
            out += pending_zones(g, f"{where}.geometries[{k}]", name, radius_m, col, points_hint=points_hint)
        return out
    coords = geometry.get("coordinates")
    if kind in ("LineString", "MultiLineString"):
        col.note(f"{where}: a {kind} encloses no area; skipped")
        return []
    if kind in ("Point", "MultiPoint"):
        points = [coords] if kind == "Point" else _list(coords, f"{where}.coordinates", col)
        if radius_m is None:
            col.note(f"{where}: a {kind} is not a zone because {points_hint}; skipped")
            return []
        circles: list[PendingCircle | PendingRing] = []
        for k, p in enumerate(points):
            at = f"{where}.coordinates" + ("" if kind == "Point" else f"[{k}]")
            lat, lon = _position(p, at, col)
            circles.append(PendingCircle(where=at, name=name, lat_deg=lat, lon_deg=lon, radius_m=float(radius_m)))
        return circles
    polygons = [coords] if kind == "Polygon" else _list(coords, f"{where}.coordinates", col)
    rings: list[PendingCircle | PendingRing] = []
    for k, rings_k in enumerate(polygons):
        at = f"{where}.coordinates" + ("" if kind == "Polygon" else f"[{k}]")
        rs = _list(rings_k, at, col)
        if not rs:
            raise col.fail(at, "must hold at least the outer ring, got an empty list")
        outer = _list(rs[0], f"{at}[0]", col)
        verts = tuple(_position(p, f"{at}[0][{j}]", col) for j, p in enumerate(outer))
        if len(rs) > 1:
            col.note(f"{at}: {len(rs) - 1} hole(s) ignored; the zone is its whole outer ring, which is larger (safe)")
        rings.append(PendingRing(where=at, name=name, vertices_deg=verts))
    return rings


def _list(value: object, where: str, col: Collector) -> list[Any]:
    if not isinstance(value, list | tuple):
        raise col.fail(where, f"must be a list, got {show(value)}")
    return list(value)


def _position(value: object, where: str, col: Collector) -> tuple[float, float]:
    """A GeoJSON position ``[lon, lat(, elevation)]`` as (lat_deg, lon_deg)."""
    if (not isinstance(value, list | tuple) or not 2 <= len(value) <= 4
            or not all(is_number(v) for v in value)):
        raise col.fail(where, f"must be a [lon_deg, lat_deg] position of numbers, got {show(value)}")
    return float(value[1]), float(value[0])
