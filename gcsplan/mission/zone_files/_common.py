"""What every zone-file reader shares: the result types, the collector and the checks of one zone.

A reader turns its format into *pending zones* (:class:`PendingCircle`, :class:`PendingRing`) and hands
them to a :class:`Collector`, which checks each one (coordinates, radius, a simple outline with an area:
:mod:`gcsplan.mission.outline`), names it uniquely within the file and builds the mission's own zone types
(:class:`~gcsplan.mission.load.NoFlyZone`, :class:`~gcsplan.mission.load.NoFlyPolygon`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import TypeGuard

import numpy as np

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_field_value as show
from gcsplan.mission.load import NoFlyPolygon, NoFlyZone
from gcsplan.mission.outline import OutlineProblem, from_plane, has_area, outline_problem, plane_view


class ZoneFormat(StrEnum):
    """The zone-file formats read by :func:`~gcsplan.mission.zone_files.read_zone_file`."""

    GEOJSON = "geojson"
    KML = "kml"
    OPENAIR = "openair"
    QGC_PLAN = "qgc_plan"


@dataclass(frozen=True, slots=True, kw_only=True)
class LeftOutZone:
    """A zone of a file that was read but is not a no-fly zone for this mission, and why."""

    name: str
    source: str
    reason: str


@dataclass(frozen=True, slots=True, kw_only=True)
class ZoneFileResult:
    """The no-fly zones read from one file.

    ``circles`` and ``polygons`` are in the file's order; ``left_out`` lists zones the file has but the
    mission does not get (for example an altitude band that does not include the mission altitude);
    ``notes`` are one-line messages, each starting with the file name, about what was skipped or changed.
    """

    source: str
    format: ZoneFormat
    circles: tuple[NoFlyZone, ...] = ()
    polygons: tuple[NoFlyPolygon, ...] = ()
    left_out: tuple[LeftOutZone, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the zones kept (circles first)."""
        return tuple(z.name for z in self.circles) + tuple(p.name for p in self.polygons)


@dataclass(frozen=True, slots=True, kw_only=True)
class PendingCircle:
    """A circle as a reader found it, not yet checked. ``where`` locates it in the file."""

    where: str
    name: str
    lat_deg: float
    lon_deg: float
    radius_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PendingRing:
    """A polygon outline as (lat_deg, lon_deg) vertices, closed or not, not yet checked."""

    where: str
    name: str
    vertices_deg: tuple[tuple[float, float], ...]


def is_number(value: object) -> TypeGuard[int | float]:
    """True for an int or float that is not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass
class Collector:
    """Gathers the zones, left-out zones and notes of one file and raises its errors."""

    source: str
    format: ZoneFormat
    circles: list[NoFlyZone] = field(default_factory=list)
    polygons: list[NoFlyPolygon] = field(default_factory=list)
    left_out: list[LeftOutZone] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    _names: set[str] = field(default_factory=set)

    def fail(self, where: str, message: str) -> MissionFileError:
        """A :class:`MissionFileError` ``"<file>: <where> <message>"`` (to raise)."""
        return MissionFileError(f"{self.source}: {where} {message}" if where else f"{self.source}: {message}")

    def note(self, text: str) -> None:
        """Add a note ``"<file>: <text>"``."""
        self.notes.append(f"{self.source}: {text}")

    def leave_out(self, name: str, reason: str) -> None:
        """List a zone that is not kept, with the reason."""
        self.left_out.append(LeftOutZone(name=name, source=self.source, reason=reason))

    def unique(self, name: str, where: str) -> str:
        """``name``, or ``name (2)``, ``name (3)``, ... when the file already has it (with a note)."""
        out = unique_name(name, self._names)
        if out != name:
            self.note(f"{where}: the name {name!r} is used twice; this zone is named {out!r}")
        return out

    @property
    def file_name(self) -> str:
        """The file's name without its folder (for default zone names)."""
        return Path(self.source).name

    def add_parts(self, pending: Sequence[PendingCircle | PendingRing], name: str) -> None:
        """Keep the zones of one feature, named ``"<name> part <k>"`` when there are several."""
        if len(pending) > 1:
            pending = [replace(z, name=f"{name} part {k + 1}") for k, z in enumerate(pending)]
        self.add(pending)

    def add(self, pending: Sequence[PendingCircle | PendingRing]) -> None:
        """Check and keep each pending zone (raises :class:`MissionFileError` on the first bad one)."""
        for z in pending:
            if isinstance(z, PendingCircle):
                self.circles.append(self.circle(z))
            else:
                self.polygons.append(self.ring(z))

    def circle(self, z: PendingCircle) -> NoFlyZone:
        """A checked circle."""
        self.lat_lon(z.lat_deg, z.lon_deg, z.where)
        if not (math.isfinite(z.radius_m) and z.radius_m > 0.0):
            raise self.fail(z.where, f"radius must be a number > 0 m, got {show(z.radius_m)}")
        return NoFlyZone(name=self.unique(z.name, z.where), lat_deg=z.lat_deg, lon_deg=z.lon_deg, radius_m=z.radius_m)

    def lat_lon(self, lat_deg: float, lon_deg: float, where: str) -> None:
        """Raise unless (lat_deg, lon_deg) is a finite point on the globe."""
        if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
            raise self.fail(where, f"latitude must be within [-90, 90] deg, got {show(lat_deg)}")
        if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
            raise self.fail(where, f"longitude must be within [-180, 180] deg, got {show(lon_deg)}")

    def ring(self, z: PendingRing) -> NoFlyPolygon:
        """A checked polygon: >= 3 distinct vertices, an area, and edges that do not cross.

        A closing vertex and repeated consecutive vertices are dropped (the latter with a note); the
        vertex order is kept (the planner orients polygons itself).
        """
        for j, (lat, lon) in enumerate(z.vertices_deg):
            self.lat_lon(lat, lon, f"{z.where} vertex {j}")
        verts: list[tuple[float, float]] = []
        for v in z.vertices_deg:
            if not verts or v != verts[-1]:
                verts.append(v)
        while len(verts) >= 2 and verts[-1] == verts[0]:
            verts.pop()
        closing = 1 if len(z.vertices_deg) >= 2 and z.vertices_deg[-1] == z.vertices_deg[0] else 0
        dropped = len(z.vertices_deg) - closing - len(verts)
        if len(verts) < 3:
            raise self.fail(z.where, f"needs at least 3 distinct vertices, got {len(verts)}")
        if dropped > 0:
            self.note(f"{z.where}: {dropped} repeated vertex(es) dropped")
        xy, lat0 = plane_view(verts)
        if not has_area(xy):
            raise self.fail(z.where, "has zero area (all vertices on one line); a zone must enclose an area")
        problem = outline_problem(xy)
        if problem is not None:
            raise self.fail(z.where + ":", self._crossing_message(xy, lat0, verts[0][1], problem))
        return NoFlyPolygon(name=self.unique(z.name, z.where), vertices_deg=tuple(verts))

    @staticmethod
    def _crossing_message(xy: np.ndarray, lat0: float, lon_ref: float, problem: OutlineProblem) -> str:
        """Where a polygon crosses itself: the first crossing pair of edges and shapely's reason."""
        from shapely.geometry import LineString

        where = ""
        m = re.search(r"\[([-+0-9.eE]+) ([-+0-9.eE]+)", problem.reason)
        if m:
            lat, lon = from_plane(float(m.group(1)), float(m.group(2)), lat0, lon_ref)
            where = f" near ({lat:.6f}, {lon:.6f}) lat/lon"
        if problem.edges is not None:
            i, j = problem.edges
            n = len(xy)
            hit = LineString([xy[i], xy[(i + 1) % n]]).intersection(LineString([xy[j], xy[(j + 1) % n]]))
            if not hit.is_empty:
                p = hit.representative_point()
                lat, lon = from_plane(p.x, p.y, lat0, lon_ref)
                where = f" at ({lat:.6f}, {lon:.6f}) lat/lon"
            return (f"edges {i} and {j} cross{where}; a self-intersecting outline is refused "
                    f"(edge i runs from vertex i to vertex i+1)")
        kind = problem.reason.split("[", 1)[0].strip().lower() or "invalid outline"
        return f"{kind}{where}; the outline must be simple, so it is refused"


def unique_name(name: str, used: set[str]) -> str:
    """``name``, or ``name (2)``, ``name (3)``, ... whichever is not in ``used``; it is added to ``used``."""
    out, k = name, 1
    while out in used:
        k += 1
        out = f"{name} ({k})"
    used.add(out)
    return out
