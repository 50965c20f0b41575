"""Routes and zone files in a mission: the ``via:`` list and ``zones_from:`` / ``--zones``.

- :class:`ViaPoint` and :func:`parse_via` validate ``via: [{lat_deg, lon_deg, heading_deg?, pass_within_m?, alt_m?}]``
  (points between start and goal, in order; without a heading the planner chooses it, without
  ``pass_within_m`` the point is passed exactly).
- :func:`zone_altitude_band_m` is the band of altitudes (m AMSL) the mission flies through, from home to
  cruise, used to leave out OpenAir zones whose floor/ceiling certainly do not include it.
- :func:`read_mission_zone_files` (``zones_from:``, relative to the mission file) and
  :func:`add_zone_files` (``--zones`` on the command line) read zone files
  (:mod:`gcsplan.mission.zone_files`) and add their circles and polygons to the mission.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from gcsplan.errors import show_value as _show

if TYPE_CHECKING:
    from gcsplan.mission.load import Mission, _Reader
    from gcsplan.mission.zone_files import ZoneFileResult

VIA_KEYS = {"lat_deg", "lon_deg", "heading_deg", "pass_within_m", "alt_m"}
#: the range of a route point's own altitude (m relative to home), as the mission's ``altitude_m``
ALT_RANGE_M = (0.0, 100_000.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class ViaPoint:
    """A point of the route between start and goal.

    ``heading_deg`` (compass, in the mission's heading reference) is None when the planner chooses it;
    ``pass_within_m`` is 0 when the point is passed exactly, else the leg may end anywhere within that
    distance of it.
    """

    lat_deg: float
    lon_deg: float
    heading_deg: float | None = None
    pass_within_m: float = 0.0
    #: the point's own altitude (m relative to home); None: the mission's ``altitude_m``
    alt_m: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class CarriedItem:
    """A non-navigation mission item carried into the exported mission after a route point.

    ``point`` indexes the route (0 the start, 1.. the via points, the last the goal); the item goes in
    just after the mission waypoint nearest (along the path) to that point. ``x``/``y`` are the item's
    MISSION_ITEM_INT x/y (param5/param6 as integers in its non-global frame), ``where`` names it in the input.
    """

    point: int
    where: str
    command: int
    frame: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float
    autocontinue: int = 1


def parse_via(rd: _Reader, raw: object) -> tuple[ViaPoint, ...]:
    """The ``via`` list of a mission file (absent or null: no via points)."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise rd.fail("via", f"must be a list of {{lat_deg, lon_deg, heading_deg?, pass_within_m?}}, got {_show(raw)}")
    out: list[ViaPoint] = []
    for i, v in enumerate(raw):
        p = f"via[{i}]"
        m = rd.mapping(v, p, VIA_KEYS, {"lat_deg", "lon_deg"})
        heading = m.get("heading_deg")
        out.append(ViaPoint(
            lat_deg=rd.number(m["lat_deg"], f"{p}.lat_deg", ge=-90.0, le=90.0),
            lon_deg=rd.number(m["lon_deg"], f"{p}.lon_deg", ge=-180.0, le=180.0),
            heading_deg=None if heading is None else rd.number(heading, f"{p}.heading_deg", ge=0.0, lt=360.0),
            pass_within_m=rd.number(m.get("pass_within_m", 0.0), f"{p}.pass_within_m", ge=0.0),
            alt_m=None if m.get("alt_m") is None else rd.number(m["alt_m"], f"{p}.alt_m", ge=ALT_RANGE_M[0],
                                                                 le=ALT_RANGE_M[1]),
        ))
    return tuple(out)


def zone_altitude_band_m(altitude_m: float, home_altitude_amsl_m: float | None,
                         point_altitudes_m: Sequence[float] = ()) -> tuple[float, float]:
    """The altitudes (m AMSL) the mission flies through: from home up to cruise (climb and descent included).

    ``altitude_m`` is relative to home. With route points' own altitudes (``point_altitudes_m``, relative to
    home: every point's, the mission's ``altitude_m`` standing in for those without) the band is the one the
    route flies, from the lowest to the highest of them. Without a known home elevation (``export.home_altitude_amsl_m``
    not given) home may be anywhere on Earth's surface (-430 m to 8849 m), so only zones entirely
    above 8849 m plus the cruise altitude, or below -430 m, can be left out.

    >>> zone_altitude_band_m(120.0, 400.0), zone_altitude_band_m(120.0, 400.0, (60.0, 120.0, 90.0))
    ((400.0, 520.0), (460.0, 520.0))
    """
    from gcsplan.mission.zone_files.altitude import GROUND_MAX_M, GROUND_MIN_M

    lo, hi = (min(point_altitudes_m), max(point_altitudes_m)) if point_altitudes_m else (0.0, altitude_m)
    if home_altitude_amsl_m is None:
        return GROUND_MIN_M + lo, GROUND_MAX_M + hi
    return home_altitude_amsl_m + lo, home_altitude_amsl_m + hi


def read_mission_zone_files(rd: _Reader, raw: object, *, base_dir: Path, band_m: tuple[float, float],
                            taken_names: Sequence[str]) -> tuple[ZoneFileResult, ...]:
    """The ``zones_from`` list: zone files relative to the mission file's folder, read in order."""
    if raw is None:
        return ()
    from gcsplan.mission.zone_files import read_zone_files  # fastkml and lxml: only with zone files

    if not isinstance(raw, list) or not all(isinstance(x, str) and x.strip() for x in raw):
        raise rd.fail("zones_from", f"must be a list of file names, got {_show(raw)}")
    for i, name in enumerate(raw):
        path = Path(name) if Path(name).is_absolute() else base_dir / name
        if not path.is_file():
            raise rd.fail(f"zones_from[{i}]", f"names {name!r}, but there is no such file ({path}); expected a zone "
                                              "file (GeoJSON, KML, OpenAir or QGC .plan) relative to the mission file")
    return read_zone_files(raw, base_dir, band_m, taken_names=taken_names)


def add_zone_files(mission: Mission, paths: Sequence[str | os.PathLike[str]]) -> Mission:
    """``mission`` with the zones of ``paths`` (``--zones``, relative to the current folder) added.

    Zone names already used by the mission are renamed ``"<name> (2)"`` with a note.

    Raises
    ------
    MissionFileError
        When a file cannot be read or a zone in it is malformed.
    """
    if not paths:
        return mission
    from gcsplan.mission.zone_files import read_zone_files  # fastkml and lxml: only with zone files

    taken = [z.name for z in mission.zones] + [p.name for p in mission.polygons]
    results = read_zone_files(list(paths), None, mission.zone_band_m, taken_names=taken)
    return with_zone_files(mission, results)


def with_zone_files(mission: Mission, results: Sequence[ZoneFileResult]) -> Mission:
    """``mission`` with the circles and polygons of already-read zone files added (and the files recorded)."""
    return dataclasses.replace(
        mission,
        zones=mission.zones + tuple(z for r in results for z in r.circles),
        polygons=mission.polygons + tuple(p for r in results for p in r.polygons),
        zone_files=mission.zone_files + tuple(results),
    )
