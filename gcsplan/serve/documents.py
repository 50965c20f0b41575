"""The page's mission document: the mission YAML schema as a JSON object, and what turns files into it.

The page edits one document (start, goal, via, zones, ...: the keys of a mission YAML file) and sends it
whole with every request. :func:`mission_of_document` validates it with the YAML loader's own
:func:`~gcsplan.mission.parse_mission`, so the errors are worded as for a file. Files read from disk
(``gcsplan serve MISSION``) or dropped on the page become documents here: a mission YAML
(:func:`document_of_yaml`), a QGC ``.plan`` or ``.waypoints`` read as a route to repair
(:func:`document_of_plan`), and zone files (:func:`zones_of_file`, gcsplan's zone-file readers).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from gcsplan.errors import MissionFileError
from gcsplan.mission import Mission, load_mission, parse_mission
from gcsplan.mission.load import NoFlyPolygon, NoFlyZone

#: the largest file the page may drop (bytes)
MAX_FILE_BYTES = 20_000_000


def mission_of_document(document: object, source: str) -> Mission:
    """Validate a mission document as :func:`~gcsplan.mission.load_mission` validates a file named ``source``.

    ``zones_from`` is refused: a request must not make the server read its files (drop them on the page).

    Raises
    ------
    MissionFileError
        The loader's message, naming ``source``, the field, the value and what is expected.
    """
    if isinstance(document, Mapping) and document.get("zones_from") is not None:
        raise MissionFileError(f"{source}: zones_from is not read over the API (the server reads no files for a "
                               f"request); drop the zone files on the page or send them to POST /api/zones")
    return parse_mission(document, source)


def _round(value: float, digits: int = 7) -> float:
    return round(float(value), digits)


def _zone_entries(zones: Sequence[NoFlyZone], polygons: Sequence[NoFlyPolygon]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [
        {"name": z.name, "lat_deg": _round(z.lat_deg), "lon_deg": _round(z.lon_deg), "radius_m": _round(z.radius_m, 3)}
        for z in zones]
    out += [{"name": p.name, "vertices": [[_round(a), _round(o)] for a, o in p.vertices_deg]} for p in polygons]
    return out


@contextmanager
def _as_file(data: bytes, name: str) -> Iterator[Path]:
    """``data`` in a temporary file called ``name`` (its base name), removed afterwards."""
    base = os.path.basename(name.replace("\\", "/")) or "upload"
    if len(data) > MAX_FILE_BYTES:
        raise MissionFileError(f"{base}: the file is {len(data)} bytes; at most {MAX_FILE_BYTES} are read")
    with tempfile.TemporaryDirectory(prefix="gcsplan-serve-") as tmp:
        path = Path(tmp) / base
        path.write_bytes(data)
        yield path


def _named(exc: MissionFileError, path: Path, name: str) -> MissionFileError:
    """The error with the temporary path replaced by the name the user gave the file."""
    return MissionFileError(str(exc).replace(str(path), os.path.basename(name) or name))


def document_of_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The document of a mission YAML on disk (``gcsplan serve MISSION``): its zone files read into ``no_fly_zones``.

    Raises
    ------
    MissionFileError
        As :func:`~gcsplan.mission.load_mission`.
    """
    import yaml

    mission = load_mission(path)  # every check, with the file's own name in the message
    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    doc = dict(data)
    doc.setdefault("name", mission.name)
    if doc.pop("zones_from", None) is not None:
        read = [z for r in mission.zone_files for z in r.circles], [p for r in mission.zone_files for p in r.polygons]
        doc["no_fly_zones"] = list(doc.get("no_fly_zones") or []) + _zone_entries(*read)
    return doc


def document_of_yaml(data: bytes, name: str) -> dict[str, Any]:
    """The document of a dropped mission YAML (validated: the loader's message names ``name``).

    Raises
    ------
    MissionFileError
        When it is not a valid mission (``zones_from`` included: its files are not on the server).
    """
    with _as_file(data, name) as path:
        try:
            doc = document_of_file(path)
        except MissionFileError as exc:
            raise _named(exc, path, name) from None
    return doc


def document_of_mission(mission: Mission) -> dict[str, Any]:
    """A document of a loaded mission: its route, aircraft, margin, zones and wind (what the page edits)."""
    def pose(p: Any, heading: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {"lat_deg": _round(p.lat_deg), "lon_deg": _round(p.lon_deg)}
        if heading and p.heading_deg is not None:
            out["heading_deg"] = _round(p.heading_deg, 3)
        if p.alt_m is not None:
            out["alt_m"] = p.alt_m
        return out

    doc: dict[str, Any] = {
        "name": mission.name, "heading_reference": mission.heading_reference,
        "start": pose(mission.start), "goal": pose(mission.goal), "altitude_m": mission.altitude_m,
        "aircraft": {"min_turn_radius_m": mission.aircraft.min_turn_radius_m,
                     "cruise_speed_m_s": mission.aircraft.cruise_speed_m_s},
        "safety_margin_m": mission.safety_margin_m,
        "no_fly_zones": _zone_entries(mission.zones, mission.polygons),
    }
    if mission.via:
        doc["via"] = [{**pose(v), **({"pass_within_m": v.pass_within_m} if v.pass_within_m else {})}
                      for v in mission.via]
    if mission.wind is not None:
        doc["wind"] = {"speed_m_s": mission.wind.speed_m_s, "from_deg": mission.wind.from_deg}
    return doc


def document_of_plan(data: bytes, name: str, current: Mapping[str, Any]) -> dict[str, Any]:
    """A dropped QGC ``.plan`` (or ``.waypoints``) read as a route to repair (:mod:`gcsplan.app.repair`).

    The values a plan lacks (turn radius, margin, cruise speed) come from the page's ``current`` document.
    Carried items and a survey are not kept on the page (it edits the route and the zones).

    Raises
    ------
    MissionFileError
        As ``gcsplan plan their.plan``.
    """
    from gcsplan.app.repair import load_mission_input
    from gcsplan.mission.qgc_repair import RepairOptions

    raw = current.get("aircraft")
    ac: Mapping[str, Any] = raw if isinstance(raw, Mapping) else {}

    def num(value: object) -> float | None:
        return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None

    options = RepairOptions(min_turn_radius_m=num(ac.get("min_turn_radius_m")),
                            safety_margin_m=num(current.get("safety_margin_m")),
                            cruise_speed_m_s=num(ac.get("cruise_speed_m_s")))
    with _as_file(data, name) as path:
        try:
            mission = load_mission_input(path, options=options).mission
        except MissionFileError as exc:
            raise _named(exc, path, name) from None
    return document_of_mission(mission)  # a survey's lines are via points by now: the page shows that route


def zones_of_file(data: bytes, name: str, taken: Sequence[str] = ()) -> tuple[list[dict[str, Any]], list[str]]:
    """The zones of a dropped GeoJSON, KML/KMZ, OpenAir or QGC ``.plan`` file, as ``no_fly_zones`` entries.

    Names already in ``taken`` are renamed as ``--zones`` renames them; returns the entries and the reader's
    notes (what was left out or changed).

    Raises
    ------
    MissionFileError
        The reader's message, naming the file as it was dropped.
    """
    from gcsplan.mission.zone_files import read_zone_files

    with _as_file(data, name) as path:
        try:
            results = read_zone_files([path], None, None, taken_names=list(taken))
        except MissionFileError as exc:
            raise _named(exc, path, name) from None
    base = os.path.basename(name)
    entries = _zone_entries([z for r in results for z in r.circles], [p for r in results for p in r.polygons])
    notes = [n.replace(str(path), base) for r in results for n in r.notes]
    return entries, notes


def yaml_of_document(document: Mapping[str, Any]) -> str:
    """The document as a mission YAML file (keys in the page's order)."""
    import yaml

    return str(yaml.safe_dump(dict(document), sort_keys=False, allow_unicode=True))


__all__ = ["MAX_FILE_BYTES", "document_of_file", "document_of_mission", "document_of_plan", "document_of_yaml",
           "mission_of_document", "yaml_of_document", "zones_of_file"]
