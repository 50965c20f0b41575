"""Reading zone files: format detection and the entry points :func:`read_zone_file`, :func:`read_zone_files`."""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Sequence
from dataclasses import replace
from pathlib import Path

from gcsplan.errors import MissionFileError
from gcsplan.mission.zone_files._common import Collector, ZoneFileResult, ZoneFormat, unique_name
from gcsplan.mission.zone_files.altitude import GROUND_MAX_M, GROUND_MIN_M
from gcsplan.mission.zone_files.geojson import GEOJSON_TYPES, parse_json, read_geojson
from gcsplan.mission.zone_files.kml import KMZ_MAGIC, read_kml
from gcsplan.mission.zone_files.openair import OpenAirOptions, read_openair
from gcsplan.mission.zone_files.qgc_plan import read_qgc_plan

EXTENSIONS: dict[str, ZoneFormat] = {
    ".geojson": ZoneFormat.GEOJSON, ".json": ZoneFormat.GEOJSON,
    ".kml": ZoneFormat.KML, ".kmz": ZoneFormat.KML,
    ".txt": ZoneFormat.OPENAIR, ".air": ZoneFormat.OPENAIR, ".openair": ZoneFormat.OPENAIR,
    ".plan": ZoneFormat.QGC_PLAN,
}
_OPENAIR_RECORDS = ("AC", "AN", "AL", "AH", "AT", "AY", "AF", "AG", "AI", "AA", "TO", "TC", "SP", "SB", "V",
                    "DP", "DA", "DB", "DC", "DY")
_LABELS = {ZoneFormat.GEOJSON: "GeoJSON", ZoneFormat.KML: "KML", ZoneFormat.OPENAIR: "OpenAir",
           ZoneFormat.QGC_PLAN: "a QGC plan"}

Altitude = float | tuple[float, float] | None


def detect_format(data: bytes, suffix: str = "") -> ZoneFormat | None:
    """The format of a zone file from its content, else from its extension ``suffix``; None if neither tells.

    >>> detect_format(b'{"type": "FeatureCollection", "features": []}', ".kml")
    <ZoneFormat.GEOJSON: 'geojson'>
    >>> detect_format(b"* airspace\\nAC R\\n", "")
    <ZoneFormat.OPENAIR: 'openair'>
    """
    by_content = _sniff(data)
    return by_content if by_content is not None else EXTENSIONS.get(suffix.lower())


def _sniff(data: bytes) -> ZoneFormat | None:
    if data.startswith(KMZ_MAGIC):
        return ZoneFormat.KML
    head = data[:4096].decode("utf-8", errors="replace").lstrip("\ufeff \t\r\n")
    if head.startswith("{"):
        try:
            obj = json.loads(data.decode("utf-8-sig"))
        except (ValueError, RecursionError):  # not UTF-8, not JSON, a 5000-digit number, nested too deeply
            return None
        if isinstance(obj, dict) and (obj.get("fileType") == "Plan" or "geoFence" in obj):
            return ZoneFormat.QGC_PLAN
        if isinstance(obj, dict) and obj.get("type") in GEOJSON_TYPES:
            return ZoneFormat.GEOJSON
        return None
    if head.startswith("<"):
        return ZoneFormat.KML if "<kml" in head.lower() else None
    for raw in head.splitlines():
        line = raw.split("*", 1)[0].strip()
        if line:
            return ZoneFormat.OPENAIR if line.split(" ", 1)[0] in _OPENAIR_RECORDS else None
    return None


def read_zone_file(path: str | os.PathLike[str], *, altitude_m: Altitude = None,
                   ground_elevation_m: float | tuple[float, float] | None = None) -> ZoneFileResult:
    """Read the no-fly zones of one GeoJSON, KML/KMZ, OpenAir or QGC ``.plan`` file.

    Parameters
    ----------
    path : str or PathLike
        The file; its format is found from its content, else from its extension.
    altitude_m : float or (float, float) or None
        The altitude (or the lowest and highest altitude) the mission flies at, in metres above mean sea
        level. OpenAir zones whose floor/ceiling band certainly does not include it are left out (listed
        in ``left_out``). None keeps every zone. The other formats have no altitude bands.
    ground_elevation_m : float or (float, float) or None
        The ground elevation (m AMSL) under the zones, for limits given above ground (``SFC``, ``AGL``).
        None means unknown: anything from -430 m to 8849 m, so that no zone is left out by mistake.

    Returns
    -------
    ZoneFileResult
        Circles and polygons as the mission's ``NoFlyZone`` and ``NoFlyPolygon``, left-out zones, notes.

    Raises
    ------
    MissionFileError
        When the file cannot be read, its format is unknown, or a zone in it is malformed; the message
        names the file, the feature or line, the value and what is expected.
    """
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise MissionFileError(f"{source}: no such file") from None
    except OSError as exc:
        raise MissionFileError(f"{source}: cannot read: {exc}") from None
    if not data.strip():
        raise MissionFileError(f"{source}: the file is empty; expected GeoJSON, KML, OpenAir or a QGC plan")
    suffix = Path(source).suffix.lower()
    fmt = detect_format(data, suffix)
    if fmt is None:
        raise MissionFileError(f"{source}: cannot tell the zone format from the content or the extension "
                               f"{suffix or '(none)'}; expected GeoJSON (.geojson), KML (.kml, .kmz), "
                               f"OpenAir (.txt, .air) or a QGC plan (.plan)")
    col = Collector(source=source, format=fmt)
    by_extension = EXTENSIONS.get(suffix)
    if by_extension is not None and by_extension != fmt:
        col.note(f"read as {_LABELS[fmt]} by its content (the extension {suffix} suggests {_LABELS[by_extension]})")
    _read(data, col, _altitude(altitude_m), _ground(ground_elevation_m))
    return ZoneFileResult(source=source, format=fmt, circles=tuple(col.circles), polygons=tuple(col.polygons),
                          left_out=tuple(col.left_out), notes=tuple(col.notes))


def _read(data: bytes, col: Collector, altitude: tuple[float, float] | None, ground: tuple[float, float]) -> None:
    if col.format is ZoneFormat.KML:
        read_kml(data, col)
        return
    text = _text(data, col)
    if col.format is ZoneFormat.OPENAIR:
        read_openair(text, col, OpenAirOptions(altitude_m=altitude, ground_m=ground))
    elif col.format is ZoneFormat.QGC_PLAN:
        read_qgc_plan(parse_json(text, col), col)
    else:
        read_geojson(parse_json(text, col), col)


def _text(data: bytes, col: Collector) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        if col.format is not ZoneFormat.OPENAIR:
            raise col.fail("", "is not UTF-8 text") from None
        col.note("not UTF-8; read as Latin-1")
        return data.decode("latin-1")


def _altitude(altitude_m: Altitude) -> tuple[float, float] | None:
    if altitude_m is None:
        return None
    lo, hi = (altitude_m, altitude_m) if isinstance(altitude_m, int | float) else altitude_m
    return float(min(lo, hi)), float(max(lo, hi))


def _ground(ground_m: float | tuple[float, float] | None) -> tuple[float, float]:
    if ground_m is None:
        return GROUND_MIN_M, GROUND_MAX_M
    lo, hi = (ground_m, ground_m) if isinstance(ground_m, int | float) else ground_m
    return float(min(lo, hi)), float(max(lo, hi))


def read_zone_files(paths: Sequence[str | os.PathLike[str]], base_dir: str | os.PathLike[str] | None = None,
                    altitude_m: Altitude = None, *, ground_elevation_m: float | tuple[float, float] | None = None,
                    taken_names: Collection[str] = ()) -> tuple[ZoneFileResult, ...]:
    """Read several zone files (see :func:`read_zone_file`), with zone names unique across all of them.

    Parameters
    ----------
    paths : sequence of str or PathLike
        The files; relative paths are taken relative to ``base_dir`` (the mission file's folder).
    base_dir : str or PathLike or None
        The folder of relative paths; None means the current folder.
    altitude_m, ground_elevation_m
        As in :func:`read_zone_file`.
    taken_names : collection of str
        Names already used (the mission's own zones). A zone whose name is taken, or used by an
        earlier file, is renamed ``"<name> (2)"`` (``(3)``, ...) with a note.

    Returns
    -------
    tuple of ZoneFileResult
        One per file, in order.
    """
    base = Path(base_dir) if base_dir is not None else None
    used = set(taken_names)
    results: list[ZoneFileResult] = []
    for p in paths:
        path = Path(p)
        if base is not None and not path.is_absolute():
            path = base / path
        result = read_zone_file(path, altitude_m=altitude_m, ground_elevation_m=ground_elevation_m)
        results.append(_rename(result, used))
    return tuple(results)


def _rename(result: ZoneFileResult, used: set[str]) -> ZoneFileResult:
    """``result`` with names that clash with ``used`` renamed (and added to ``used``)."""
    notes = list(result.notes)

    def fresh(name: str) -> str:
        out = unique_name(name, used)
        if out != name:
            notes.append(f"{result.source}: the zone name {name!r} is already used; this zone is named {out!r}")
        return out

    circles = tuple(replace(z, name=fresh(z.name)) for z in result.circles)
    polygons = tuple(replace(z, name=fresh(z.name)) for z in result.polygons)
    return replace(result, circles=circles, polygons=polygons, notes=tuple(notes))
