"""OpenAir airspace files, parsed with ``aerofiles.openair.Reader``.

Each airspace (``AC`` record) is one zone, named by its ``AN`` record (else ``"<file name> line <n>"``):

- ``DC`` (radius in nautical miles) is an exact circle, and so is an airspace whose only shape is one
  ``DA``/``DB`` arc that turns a full circle.
- Otherwise the ``DP`` points and ``DA``/``DB`` arcs (direction from ``V D=``, centre from ``V X=``) make
  one outline; arcs become vertices that never make the zone smaller (:mod:`.arcs`). A ``DB`` whose end
  point is not at the start point's distance from the centre is drawn at whichever of the two radii
  makes the zone larger.
- ``AL``/``AH`` are read by :mod:`.altitude`. With a mission altitude, a zone whose band certainly does
  not include it is left out and listed with the reason. A missing ``AL`` means the ground, a missing
  ``AH`` no ceiling, and a limit that cannot be read keeps the zone (each with a note).
- Terrain (``TO``/``TC``) records and ``DY`` airways are skipped with a note.

Errors name the line. The file may be UTF-8 or Latin-1 (OpenAir files often are).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any

from aerofiles.openair import Reader  # type: ignore[import-untyped]

from gcsplan.mission.outline import plane_view, signed_area
from gcsplan.mission.zone_files import arcs
from gcsplan.mission.zone_files._common import Collector, PendingCircle, PendingRing
from gcsplan.mission.zone_files.altitude import AltitudeLimit, band_excludes, parse_limit

#: a DB end point further than this from the start point's circle gets a note
DB_RADIUS_NOTE_FRACTION = 0.01


@dataclass(slots=True)
class _RecordLines:
    """Where an airspace record and its limits are in the file (1-based line numbers)."""

    start: int
    kind: str
    floor_line: int | None = None
    ceiling_line: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class OpenAirOptions:
    """The mission's altitude band (m AMSL, or None: keep every zone) and the ground range under zones."""

    altitude_m: tuple[float, float] | None
    ground_m: tuple[float, float]


def read_openair(text: str, col: Collector, options: OpenAirOptions) -> None:
    """Read an OpenAir file's text into ``col`` (raises :class:`MissionFileError`)."""
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    records = _scan(lines, col)
    arcs_seen = 0
    for k, (record, error) in enumerate(Reader(io.StringIO(text))):
        if error is not None:
            lineno = getattr(error, "lineno", None)
            where = f"line {lineno}" if lineno else ""
            shown = lines[lineno - 1].strip() if lineno and lineno <= len(lines) else ""
            detail = " ".join(str(error).split()) or "the values do not fit the record"
            raise col.fail(where, f"cannot be read ({detail}): {shown!r}")
        info = records[k] if k < len(records) else _RecordLines(start=0, kind="AC")
        if record["type"] != "airspace":
            col.note(f"line {info.start}: a terrain record ({record.get('name')!r}) is not airspace; skipped")
            continue
        arcs_seen += _airspace(record, info, col, options)
    if arcs_seen:
        col.note(f"{arcs_seen} arc(s) drawn as polygons that contain them (at most "
                 f"{arcs.ARC_TOLERANCE_M + arcs.ARC_PAD_M:g} m outside the true arc, never inside the zone)")
    if not records:
        col.note("no airspace (AC) record found")


def _scan(lines: list[str], col: Collector) -> list[_RecordLines]:
    """The records' start lines and the lines of their AL/AH limits (aerofiles does not keep them)."""
    out: list[_RecordLines] = []
    for n, raw in enumerate(lines, start=1):
        line = raw.split("*", 1)[0].strip()
        if not line:
            continue
        kind, _, value = line.partition(" ")
        if kind in ("AC", "TC", "TO"):
            if kind == "AC" and not value.strip():
                raise col.fail(f"line {n}", "AC needs an airspace class (e.g. 'AC R'), got nothing")
            out.append(_RecordLines(start=n, kind=kind))
        elif out and kind == "AL":
            out[-1].floor_line = n
        elif out and kind == "AH":
            out[-1].ceiling_line = n
    return out


def _airspace(record: dict[str, Any], info: _RecordLines, col: Collector, options: OpenAirOptions) -> int:
    """Keep or leave out one airspace record; returns how many arcs it drew as polygon vertices."""
    name = str(record.get("name") or "").strip() or f"{col.file_name} line {info.start}"
    label = f"line {info.start} ({name!r})"
    floor = _limit(record.get("floor"), "AL", info.floor_line, label, col, options.ground_m)
    ceiling = _limit(record.get("ceiling"), "AH", info.ceiling_line, label, col, options.ground_m)
    pending, n_arcs = _shape(record.get("elements") or [], label, name, col)
    if not pending:
        return 0
    if options.altitude_m is not None and band_excludes(floor, ceiling, options.altitude_m):
        lo, hi = options.altitude_m
        alt = f"{lo:.0f} m AMSL" if lo == hi else f"{lo:.0f}..{hi:.0f} m AMSL"
        col.leave_out(name, f"{label}: its band {floor.describe()} to {ceiling.describe()} does not include "
                            f"the mission altitude {alt}")
        return 0
    col.add(pending)
    return n_arcs


def _limit(text: object, record: str, lineno: int | None, label: str, col: Collector,
           ground_m: tuple[float, float]) -> AltitudeLimit:
    at = f"line {lineno}" if lineno else label
    if not isinstance(text, str) or not text.strip():
        if record == "AL":
            col.note(f"{label}: no AL record; the floor is taken as the ground")
            return AltitudeLimit(text="SFC", nominal_m=ground_m[0], low_m=ground_m[0], high_m=ground_m[1])
        col.note(f"{label}: no AH record; the zone is taken as unlimited upwards")
        return AltitudeLimit(text="UNL", nominal_m=math.inf, low_m=math.inf, high_m=math.inf)
    limit = parse_limit(text, ground_m=ground_m)
    if limit is None:
        col.note(f"{at}: {record} {text.strip()!r} is not an altitude this reader knows "
                 f"(SFC, GND, FL nnn, nnn ft|m MSL|AMSL|ALT|AGL, UNL); the zone is kept at every altitude")
        return AltitudeLimit(text=text.strip(), nominal_m=math.nan, low_m=-math.inf, high_m=math.inf)
    return limit


def _shape(elements: list[dict[str, Any]], label: str, name: str, col: Collector
           ) -> tuple[list[PendingCircle | PendingRing], int]:
    """The zone of an airspace's shape records (a circle or one outline) and its number of arcs."""
    if not elements:
        raise col.fail(label, "has no DP, DC, DA or DB record; an airspace needs a shape")
    if any(e["type"] == "airway" for e in elements):
        col.note(f"{label}: DY airways are not supported; skipped")
        return [], 0
    circles = [e for e in elements if e["type"] == "circle"]
    if circles:
        c = circles[0]
        if len(elements) > 1:
            raise col.fail(f"line {c['lineno']}", "DC must be the only shape of its airspace (a DC is a whole "
                                                  "circle), but the airspace also has DP/DA/DB records")
        return [_circle(c["center"], float(c["radius"]) * arcs.NM_M, c["lineno"], name, col)], 0
    if len(elements) == 1 and elements[0]["type"] == "arc":
        full = _full_circle(elements[0], name, col)
        if full is not None:
            return [full], 0
    for e in elements:
        _check_element(e, col)
    exact = _outline(elements, col, ring_clockwise=None)
    clockwise = signed_area(plane_view(exact)[0]) < 0.0
    verts = _outline(elements, col, ring_clockwise=clockwise)
    where = f"{label} outline (lines {elements[0]['lineno']}-{elements[-1]['lineno']})"
    n_arcs = sum(1 for e in elements if e["type"] == "arc")
    return [PendingRing(where=where, name=name, vertices_deg=tuple(verts))], n_arcs


def _circle(center: list[float], radius_m: float, lineno: int, name: str, col: Collector) -> PendingCircle:
    where = f"line {lineno}"
    if not radius_m > 0.0:
        raise col.fail(where, f"radius must be > 0 NM, got {radius_m / arcs.NM_M:g}")
    return PendingCircle(where=where, name=name, lat_deg=float(center[0]), lon_deg=float(center[1]),
                         radius_m=radius_m)


def _full_circle(e: dict[str, Any], name: str, col: Collector) -> PendingCircle | None:
    """The exact circle of a lone DA/DB arc that turns all the way round, else None."""
    _check_element(e, col)
    c = e["center"]
    if "radius" in e:
        if e["start"] != e["end"] and (e["end"] - e["start"]) % 360.0 == 0.0:
            return _circle(c, float(e["radius"]) * arcs.NM_M, e["lineno"], name, col)
        return None
    if list(e["start"]) == list(e["end"]):
        r, _ = arcs.distance_bearing(c[0], c[1], e["start"][0], e["start"][1])
        return _circle(c, r, e["lineno"], name, col)
    return None


def _check_element(e: dict[str, Any], col: Collector) -> None:
    where = f"line {e['lineno']}"
    if e["type"] == "arc" and e["center"] is None:
        raise col.fail(where, "DB needs a centre: set it with a 'V X=' record before the arc")
    points = [e["location"]] if e["type"] == "point" else [e["center"], *([] if "radius" in e else
                                                                            [e["start"], e["end"]])]
    for p in points:
        col.lat_lon(float(p[0]), float(p[1]), where)
    if "radius" in e and not float(e["radius"]) > 0.0:
        raise col.fail(where, f"DA radius must be > 0 NM, got {e['radius']:g}")


def _outline(elements: list[dict[str, Any]], col: Collector, *, ring_clockwise: bool | None
             ) -> list[tuple[float, float]]:
    """The outline's (lat, lon) vertices; arcs on the arc (``ring_clockwise`` None) or pushed outward."""
    out: list[tuple[float, float]] = []
    for e in elements:
        if e["type"] == "point":
            out.append((float(e["location"][0]), float(e["location"][1])))
            continue
        c_lat, c_lon = float(e["center"][0]), float(e["center"][1])
        cw = bool(e["clockwise"])
        if ring_clockwise is None:
            side = arcs.ArcSide.EXACT
        else:
            side = arcs.ArcSide.OUTSIDE if cw == ring_clockwise else arcs.ArcSide.INSIDE
        if "radius" in e:  # DA radius, start bearing, end bearing
            s = arcs.sweep(float(e["start"]), float(e["end"]), cw, full_if_equal=e["start"] != e["end"])
            out += arcs.arc_vertices(c_lat, c_lon, float(e["radius"]) * arcs.NM_M, float(e["start"]), s, side)
            continue
        p0 = (float(e["start"][0]), float(e["start"][1]))
        p1 = (float(e["end"][0]), float(e["end"][1]))
        r0, b0 = arcs.distance_bearing(c_lat, c_lon, *p0)
        r1, b1 = arcs.distance_bearing(c_lat, c_lon, *p1)
        if not min(r0, r1) > 0.0:
            raise col.fail(f"line {e['lineno']}", "DB start and end points must not be the arc's centre")
        if side is not arcs.ArcSide.EXACT and abs(r1 - r0) > DB_RADIUS_NOTE_FRACTION * max(r0, r1):
            col.note(f"line {e['lineno']}: DB end point is {abs(r1 - r0):.0f} m off the start point's circle; "
                     f"the arc is drawn at the radius that makes the zone larger")
        r = r0 if side is arcs.ArcSide.EXACT else max(r0, r1) if side is arcs.ArcSide.OUTSIDE else min(r0, r1)
        verts = arcs.arc_vertices(c_lat, c_lon, r, b0, arcs.sweep(b0, b1, cw, full_if_equal=p0 == p1), side)
        out += [p0, *_drop_near(verts, p0, p1), p1]
    return out


def _drop_near(verts: list[tuple[float, float]], p0: tuple[float, float], p1: tuple[float, float]
               ) -> list[tuple[float, float]]:
    """``verts`` without its first/last vertex where they fall (within 1 cm) on ``p0``/``p1``."""
    if verts and arcs.distance_bearing(*verts[0], *p0)[0] < 0.01:
        verts = verts[1:]
    if verts and arcs.distance_bearing(*verts[-1], *p1)[0] < 0.01:
        verts = verts[:-1]
    return verts
