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

from gcsplan.mission.zone_files._common import LeftOutZone, ZoneFileResult, ZoneFormat

if TYPE_CHECKING:
    from gcsplan.mission.zone_files.read import detect_format, read_zone_file, read_zone_files

#: the readers load on first use: :mod:`.read` imports fastkml and lxml (~40 ms), which a mission
#: without zone files (and ``altitude``'s constants, imported by every mission) does not need
_READERS = ("detect_format", "read_zone_file", "read_zone_files")


def __getattr__(name: str) -> Any:
    if name in _READERS:
        from gcsplan.mission.zone_files import read

        return getattr(read, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["LeftOutZone", "ZoneFileResult", "ZoneFormat", "detect_format", "read_zone_file", "read_zone_files"]
