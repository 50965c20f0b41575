"""No-fly zones from files: GeoJSON, KML/KMZ, OpenAir and the geoFence of a QGroundControl ``.plan``.

The readers return the mission's own zone types (:class:`~gcsplan.mission.load.NoFlyZone` for circles,
:class:`~gcsplan.mission.load.NoFlyPolygon` for polygons), the zones they left out and why, and notes
about anything skipped or changed. Nothing here makes a zone smaller than the file says: holes are
filled, arcs are approximated outward, and a zone is left out for its altitude band only when the
mission altitude is certainly outside it. Malformed files raise :class:`~gcsplan.errors.MissionFileError`
naming the file, the feature or line, the value and what is expected.

One module per format (:mod:`.geojson`, :mod:`.kml`, :mod:`.openair`, :mod:`.qgc_plan`); :mod:`.read`
detects the format and dispatches; :mod:`._common` checks each zone; :mod:`.arcs` and :mod:`.altitude`
hold the OpenAir geometry and altitude rules.
"""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcsplan.mission.zone_files._common import LeftOutZone, ZoneFileResult, ZoneFormat
    from gcsplan.mission.zone_files.read import detect_format, read_zone_file, read_zone_files

#: every name is imported on first use: the package (and its altitude rules, which every mission's load
#: uses) costs nothing until a zone file is read (the readers import fastkml and aerofiles; shapely loads with
#: the first polygon)
_LAZY = {"LeftOutZone": "_common", "ZoneFileResult": "_common", "ZoneFormat": "_common",
         "detect_format": "read", "read_zone_file": "read", "read_zone_files": "read"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["LeftOutZone", "ZoneFileResult", "ZoneFormat", "detect_format", "read_zone_file", "read_zone_files"]
