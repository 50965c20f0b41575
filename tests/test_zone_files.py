"""Zones from files (issue 12, part 2): GeoJSON, KML/KMZ, OpenAir and QGC .plan geoFence.

Each format is read into the mission's own zone types with exact values; bad files give messages that
name the file, the feature or line, the value and what is expected; OpenAir arcs are approximated so
that the zone is never smaller (checked in a mission plane centred far from the arcs).
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pyproj
import pytest

from gcsplan import polygon_geometry
from gcsplan.errors import MissionFileError
from gcsplan.geo import LocalFrame
from gcsplan.mission import NoFlyPolygon, NoFlyZone
from gcsplan.mission.zone_files import ZoneFormat, detect_format, read_zone_file, read_zone_files
from gcsplan.mission.zone_files.altitude import FT_M, parse_limit
from gcsplan.mission.zone_files.arcs import ARC_PAD_M, ARC_TOLERANCE_M, NM_M

ZONES = Path(__file__).resolve().parent / "fixtures" / "zones"
GEOD = pyproj.Geod(a=6_371_000.0, b=6_371_000.0)


def dm(deg: int, minutes: float, sec: float = 0.0) -> float:
    """Degrees from degrees, minutes, seconds (as aerofiles computes them)."""
    return deg + minutes / 60.0 + sec / 3600.0


def fails(path: Path, *parts: str, **kw: object) -> str:
    """The MissionFileError message of reading ``path``, checked to start with the path and hold ``parts``."""
    with pytest.raises(MissionFileError) as info:
        read_zone_file(path, **kw)  # type: ignore[arg-type]
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message, message
    for p in parts:
        assert p in message, message
    return message


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# --------------------------------------------------------------------------------------------
# GeoJSON
# --------------------------------------------------------------------------------------------


def test_geojson_fixture_reads_every_zone_kind() -> None:
    r = read_zone_file(ZONES / "zones.geojson")
    assert r.format is ZoneFormat.GEOJSON
    assert r.circles == (NoFlyZone(name="Tower", lat_deg=47.45, lon_deg=8.55, radius_m=300.0),)
    assert r.polygons == (
        NoFlyPolygon(name="Lake", vertices_deg=((47.40, 8.50), (47.40, 8.52), (47.42, 8.52), (47.42, 8.50))),
        NoFlyPolygon(name="Twins part 1", vertices_deg=((47.40, 8.60), (47.40, 8.61), (47.41, 8.61))),
        NoFlyPolygon(name="Twins part 2", vertices_deg=((47.40, 8.62), (47.40, 8.63), (47.41, 8.63))),
        NoFlyPolygon(name="zones.geojson #5", vertices_deg=((47.40, 8.70), (47.40, 8.71), (47.41, 8.705))),
    )
    notes = "\n".join(r.notes)
    assert "features[0] ('Lake').geometry.coordinates: 1 hole(s) ignored; the zone is its whole outer ring" in notes
    assert "features[3] ('Marker').geometry: a Point is not a zone because it has no radius_m property" in notes
    assert "features[4] ('Road').geometry: a LineString encloses no area; skipped" in notes
    assert "features[6] ('Nothing') has no geometry; skipped" in notes
    assert all(n.startswith(f"{ZONES / 'zones.geojson'}: ") for n in r.notes)
    assert r.left_out == ()


@pytest.mark.parametrize(("name", "parts"), [
    ("bad_coordinates.geojson", ("features[1] ('Broken').geometry.coordinates[0][1] must be a [lon_deg, lat_deg] "
                                 "position of numbers, got [8.52, '47.40']",)),
    ("bad_radius.geojson", ("the Feature ('Mast').properties.radius_m must be a number > 0 (metres), got -5",)),
    ("bowtie.geojson", ("features[0] ('Bowtie').geometry.coordinates: edges 0 and 2 cross at (47.410000, "
                        "8.510000) lat/lon; a self-intersecting outline is refused",)),
])
def test_geojson_bad_files(name: str, parts: tuple[str, ...]) -> None:
    fails(ZONES / name, *parts)


@pytest.mark.parametrize(("text", "parts"), [
    ('{"type": "Topology"}', ("type must be one of FeatureCollection, Feature,", "got 'Topology'")),
    ('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, "geometry": '
     '{"type": "Polygon", "coordinates": [[[8.5, 47.4], [8.6, 47.4], [8.5, 47.4]]]}}]}',
     ("features[0] ('z.geojson #0').geometry.coordinates needs at least 3 distinct vertices, got 2",)),
    ('{"type": "Feature", "properties": {"name": "Far"}, "geometry": {"type": "Point", "coordinates": '
     '[8.5, 95.0]}}', ()),  # a Point without radius_m is skipped (with a note) before its position is read
    ('{"type": "Feature", "properties": {"name": "N", "radius_m": 50}, "geometry": {"type": "Point", '
     '"coordinates": [8.5, 95.0]}}', ("the Feature ('N').geometry.coordinates latitude must be within [-90, 90] "
                                      "deg, got 95.0",)),
    ('{"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:3857"}}, "features": []}',
     ("crs must be lon/lat on WGS 84", "got 'EPSG:3857'")),
    ('{"type": "FeatureCollection", "features": [\n  {"type": "Feature",}\n]}',
     ("is not valid JSON at line 2, column 22",)),
    ('{"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": '
     '[[[8.5, 47.4], [8.6, 47.4], [8.7, 47.4], [8.5, 47.4]]]}}', ("has zero area (all vertices on one line)",)),
])
def test_geojson_bad_content(tmp_path: Path, text: str, parts: tuple[str, ...]) -> None:
    path = write(tmp_path, "z.geojson", text)
    if not parts:
        r = read_zone_file(path)
        assert r.circles == () and r.polygons == ()
        return
    fails(path, *parts)


def test_geojson_repeated_vertex_is_dropped_and_touching_ring_is_refused(tmp_path: Path) -> None:
    ring = [[8.5, 47.4], [8.6, 47.4], [8.6, 47.4], [8.6, 47.5], [8.5, 47.4]]
    geo = {"type": "Polygon", "coordinates": [ring]}
    r = read_zone_file(write(tmp_path, "a.geojson", json.dumps(geo)))
    assert r.polygons[0].vertices_deg == ((47.4, 8.5), (47.4, 8.6), (47.5, 8.6))
    assert any("1 repeated vertex(es) dropped" in n for n in r.notes)
    # a figure eight through one shared vertex (not consecutive): refused as self-intersecting
    eight = [[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 2.0], [1.0, 1.0], [0.0, 0.0]]
    fails(write(tmp_path, "b.geojson", json.dumps({"type": "Polygon", "coordinates": [eight]})),
          "the geometry.coordinates: edges", "cross at (1.000000, 1.000000) lat/lon")


def test_geojson_antimeridian_polygon_is_valid(tmp_path: Path) -> None:
    ring = [[179.9, -17.0], [-179.9, -17.0], [-179.9, -16.8], [179.9, -16.8], [179.9, -17.0]]
    r = read_zone_file(write(tmp_path, "fiji.geojson", json.dumps({"type": "Polygon", "coordinates": [ring]})))
    assert r.polygons[0].vertices_deg[1] == (-17.0, -179.9)


def test_format_by_content_when_the_extension_is_wrong_or_missing() -> None:
    bare = read_zone_file(ZONES / "bare_polygon_no_extension")
    assert bare.format is ZoneFormat.GEOJSON
    assert bare.polygons == (NoFlyPolygon(name="bare_polygon_no_extension #0",
                                          vertices_deg=((46.0, 9.0), (46.0, 9.1), (46.1, 9.1))),)
    wrong = read_zone_file(ZONES / "looks_like_kml.kml")
    assert wrong.format is ZoneFormat.GEOJSON
    assert wrong.notes == (f"{ZONES / 'looks_like_kml.kml'}: read as GeoJSON by its content "
                           f"(the extension .kml suggests KML)",)
    assert detect_format((ZONES / "airspace.txt").read_bytes(), ".geojson") is ZoneFormat.OPENAIR
    assert detect_format((ZONES / "zones.kml").read_bytes(), "") is ZoneFormat.KML
    assert detect_format((ZONES / "fence.plan").read_bytes(), ".json") is ZoneFormat.QGC_PLAN
    assert detect_format(b"hello", ".air") is ZoneFormat.OPENAIR
    assert detect_format(b"hello", ".docx") is None


def test_unknown_empty_and_missing_files(tmp_path: Path) -> None:
    fails(write(tmp_path, "notes.md", "hello world\n"), "cannot tell the zone format", "extension .md")
    fails(write(tmp_path, "empty.geojson", "  \n"), "the file is empty")
    fails(tmp_path / "nope.geojson", "no such file")


# --------------------------------------------------------------------------------------------
# KML / KMZ
# --------------------------------------------------------------------------------------------

KML_POLYGONS = (
    NoFlyPolygon(name="Field", vertices_deg=((47.40, 8.50), (47.40, 8.52), (47.42, 8.52), (47.42, 8.50))),
    NoFlyPolygon(name="Pair part 1", vertices_deg=((47.40, 8.60), (47.40, 8.61), (47.41, 8.61))),
    NoFlyPolygon(name="Pair part 2", vertices_deg=((47.40, 8.62), (47.40, 8.63), (47.41, 8.63))),
)


def test_kml_fixture_reads_polygons_and_skips_points_and_lines() -> None:
    r = read_zone_file(ZONES / "zones.kml")
    assert r.format is ZoneFormat.KML
    assert r.circles == ()
    assert r.polygons == (*KML_POLYGONS, NoFlyPolygon(name="zones.kml #4", vertices_deg=(
        (47.40, 8.70), (47.40, 8.71), (47.41, 8.705))))
    notes = "\n".join(r.notes)
    assert "Placemark 0 ('Field', line 8)" in notes and "1 hole(s) ignored" in notes
    assert "Placemark 2 ('Antenna', line 31): a Point is not a zone because KML has no circles; skipped" in notes
    assert "Placemark 3 ('Power line', line 35): a LineString encloses no area; skipped" in notes


def test_kmz_is_read(tmp_path: Path) -> None:
    path = tmp_path / "zones.kmz"
    with zipfile.ZipFile(path, "w") as z:
        z.write(ZONES / "zones.kml", "doc.kml")
    r = read_zone_file(path)
    assert r.format is ZoneFormat.KML and r.polygons[:3] == KML_POLYGONS


@pytest.mark.parametrize(("name", "parts"), [
    ("bad_coordinates.kml", ("Placemark 0 ('Broken', line 3) cannot be read: could not convert string to float: "
                             "'north'",)),
    ("not_well_formed.kml", ("line 4: not well-formed XML: Opening and ending tag mismatch",)),
])
def test_kml_bad_files(name: str, parts: tuple[str, ...]) -> None:
    fails(ZONES / name, *parts)


def test_xml_that_is_not_kml(tmp_path: Path) -> None:
    fails(write(tmp_path, "x.kml", '<?xml version="1.0"?><gpx><kml/></gpx>'),
          "is XML but not KML (its root element is <gpx>, expected <kml>)")


# --------------------------------------------------------------------------------------------
# OpenAir
# --------------------------------------------------------------------------------------------


def test_openair_fixture_every_record_type() -> None:
    r = read_zone_file(ZONES / "airspace.txt")
    assert r.format is ZoneFormat.OPENAIR
    assert r.circles == (
        NoFlyZone(name="Prohibited Circle", lat_deg=dm(47, 30), lon_deg=dm(8, 40), radius_m=1.5 * NM_M),
        NoFlyZone(name="Full Arc", lat_deg=dm(47, 15), lon_deg=dm(8, 45), radius_m=1.0 * NM_M),
    )
    names = [p.name for p in r.polygons]
    assert names == ["Restricted Box", "Danger Sector", "DB Pie", "High Level"]
    box = r.polygons[0]
    assert box.vertices_deg == ((dm(47, 23), dm(8, 29)), (dm(47, 25), dm(8, 29)), (dm(47, 25), dm(8, 31)),
                                (dm(47, 23), dm(8, 31)))
    assert r.left_out == ()
    notes = "\n".join(r.notes)
    assert "line 60: a terrain record ('Lake Outline') is not airspace; skipped" in notes
    assert "2 arc(s) drawn as polygons that contain them" in notes


def test_openair_altitude_band_filtering() -> None:
    path = ZONES / "airspace.txt"
    low = read_zone_file(path, altitude_m=500.0)
    assert [z.name for z in low.left_out] == ["High Level"]
    assert low.left_out[0].reason == (
        "line 52 ('High Level'): its band FL 100 (2493..3603 m AMSL) to FL 195 (5099..6788 m AMSL) does not "
        "include the mission altitude 500 m AMSL")
    # 2500 ft MSL is 762 m: a mission at 800 m is above the Restricted Box; ceilings AGL stay (ground unknown)
    above = read_zone_file(path, altitude_m=800.0)
    assert [z.name for z in above.left_out] == ["Restricted Box", "High Level"]
    assert "Danger Sector" in above.names and "DB Pie" in above.names
    # the pressure-altitude spread keeps FL 100 (3048 m nominal) for a mission at 2600 m
    assert "High Level" in read_zone_file(path, altitude_m=2600.0).names
    # a mission that climbs from 400 m to 800 m touches the Restricted Box band: kept
    assert "Restricted Box" in read_zone_file(path, altitude_m=(400.0, 800.0)).names
    # with the ground known, 1000 ft AGL..5000 ft AMSL at ground 400 m is 704..1524 m
    known = read_zone_file(path, altitude_m=600.0, ground_elevation_m=400.0)
    assert "Danger Sector" in [z.name for z in known.left_out]
    assert "Danger Sector" in read_zone_file(path, altitude_m=1000.0, ground_elevation_m=400.0).names


@pytest.mark.parametrize(("text", "low", "high"), [
    ("SFC", -430.0, 8849.0),
    ("GND", -430.0, 8849.0),
    ("2500ft MSL", 2500 * FT_M, 2500 * FT_M),
    ("2500 FT AMSL", 2500 * FT_M, 2500 * FT_M),
    ("1500 ALT", 1500 * FT_M, 1500 * FT_M),
    ("3000", 3000 * FT_M, 3000 * FT_M),
    ("900m", 900.0, 900.0),
    ("900 M MSL", 900.0, 900.0),
    ("1000 ft AGL", 1000 * FT_M - 430.0, 1000 * FT_M + 8849.0),
    ("2000F GND", 2000 * FT_M - 430.0, 2000 * FT_M + 8849.0),
    ("FL 65", 6500 * FT_M - 250 - 650 * FT_M, 6500 * FT_M + 250 + 650 * FT_M),
    ("FL95", 9500 * FT_M - 250 - 950 * FT_M, 9500 * FT_M + 250 + 950 * FT_M),
    ("UNL", math.inf, math.inf),
    ("unlimited", math.inf, math.inf),
])
def test_altitude_limits(text: str, low: float, high: float) -> None:
    lim = parse_limit(text, ground_m=(-430.0, 8849.0))
    assert lim is not None
    assert lim.low_m == pytest.approx(low) and lim.high_m == pytest.approx(high)


def test_unreadable_altitude_keeps_the_zone(tmp_path: Path) -> None:
    path = write(tmp_path, "a.txt", "AC R\nAN Odd\nAL SFC\nAH BY NOTAM\nV X=47:30:00 N 008:40:00 E\nDC 1\n")
    r = read_zone_file(path, altitude_m=50_000.0)
    assert r.names == ("Odd",)
    assert any("line 4: AH 'BY NOTAM' is not an altitude this reader knows" in n for n in r.notes)
    assert parse_limit("BY NOTAM", ground_m=(0.0, 0.0)) is None


def _arc_covered(vertices_deg: tuple[tuple[float, float], ...], arc_lat_lon: np.ndarray) -> tuple[float, float]:
    """(largest signed distance of an arc point from the polygon, negative inside; largest gap) in metres,
    in a mission plane centred 80 km away."""
    frame = LocalFrame(47.0, 9.0)
    v = np.array(vertices_deg)
    x, y = frame.to_local(lat_deg=v[:, 0], lon_deg=v[:, 1])
    poly = polygon_geometry.counter_clockwise(np.column_stack([x, y]))
    px, py = frame.to_local(lat_deg=arc_lat_lon[:, 0], lon_deg=arc_lat_lon[:, 1])
    d = polygon_geometry.point_signed_distance(poly, px, py)
    return float(d.max()), float((-d).max())


def _true_arc(center: tuple[float, float], radius_m: float, b0: float, sweep_deg: float) -> np.ndarray:
    bearings = b0 + np.linspace(0.0, sweep_deg, 4001)
    lon, lat, _ = GEOD.fwd(np.full_like(bearings, center[1]), np.full_like(bearings, center[0]), bearings,
                           np.full_like(bearings, radius_m))
    return np.column_stack([lat, lon])


def test_openair_arcs_are_never_inside_the_true_arc() -> None:
    r = read_zone_file(ZONES / "airspace.txt")
    sector, pie = r.polygons[1], r.polygons[2]
    # DA 2,0,90 clockwise about 47:20 N 8:20 E (the zone is the sector: on the centre's side)
    worst, gap = _arc_covered(sector.vertices_deg, _true_arc((dm(47, 20), dm(8, 20)), 2 * NM_M, 0.0, 90.0))
    assert worst <= 1e-6 and gap <= ARC_TOLERANCE_M + ARC_PAD_M + 0.01
    # DB counter-clockwise from north round to east: 270 degrees
    c = (dm(47, 35), dm(8, 35))
    _, _, r_pie = GEOD.inv(c[1], c[0], dm(8, 35), dm(47, 37))
    worst, gap = _arc_covered(pie.vertices_deg, _true_arc(c, r_pie, 0.0, -270.0))
    assert worst <= 1e-6 and gap <= ARC_TOLERANCE_M + ARC_PAD_M + 0.5


def test_openair_concave_arc_is_approximated_into_the_circle(tmp_path: Path) -> None:
    """A bite out of a square (the zone on the far side of the arc): the chords lie inside the circle."""
    text = ("AC R\nAN Bite\nAL SFC\nAH UNL\n"
            "DP 47:24.0 N 008:24.0 E\nDP 47:26.4 N 008:24.0 E\nDP 47:26.4 N 008:27.6 E\n"
            "V X=47:22.2 N 008:25.8 E\nV D=-\nDB 47:24.0 N 008:27.6 E, 47:24.0 N 008:24.0 E\n")
    r = read_zone_file(write(tmp_path, "bite.txt", text))
    (bite,) = r.polygons
    c = (47.37, 8.43)
    az0, _, radius = GEOD.inv(c[1], c[0], 8.46, 47.40)
    az1, _, _ = GEOD.inv(c[1], c[0], 8.40, 47.40)
    sweep = -((az0 - az1) % 360.0)
    worst, gap = _arc_covered(bite.vertices_deg, _true_arc(c, radius, az0, sweep))
    assert worst <= 1e-6 and gap <= ARC_TOLERANCE_M + ARC_PAD_M + 0.01
    # and the bite's vertices are on or inside the circle, i.e. the zone got larger
    for lat, lon in bite.vertices_deg[4:-1]:
        assert GEOD.inv(c[1], c[0], lon, lat)[2] <= radius + 1e-6


@pytest.mark.parametrize(("name", "parts"), [
    ("bad_openair_coordinate.txt", ("line 6 cannot be read (invalid coordinate format: \"47:25:00 X 008:29:00 E\")"
                                    ": 'DP 47:25:00 X 008:29:00 E'",)),
    ("bad_openair_mixed_dc.txt", ("line 7 DC must be the only shape of its airspace",)),
    ("bad_openair_bowtie.txt", ("line 1 ('Bowtie') outline (lines 5-8): edges 0 and 2 cross at (47.410000, "
                                "8.510000) lat/lon; a self-intersecting outline is refused",)),
])
def test_openair_bad_files(name: str, parts: tuple[str, ...]) -> None:
    fails(ZONES / name, *parts)


@pytest.mark.parametrize(("text", "parts"), [
    ("AC R\nAN X\nXX 12\n", ("line 3 cannot be read (unknown record type XX in line 3): 'XX 12'",)),
    ("AC R\nAN X\nDB 47:24:00 N 008:30:00 E, 47:25:00 N 008:30:00 E\n",
     ("line 3 DB needs a centre: set it with a 'V X=' record before the arc",)),
    ("AC R\nAN X\nDA 1,0,90\n", ("line 3 cannot be read (center undefined)",)),
    ("AC\nAN X\n", ("line 1 AC needs an airspace class",)),
    ("AC R\nAN Empty\nAL SFC\nAH UNL\n", ("line 1 ('Empty') has no DP, DC, DA or DB record",)),
    ("AC R\nAN X\nV X=47:30:00 N 008:40:00 E\nDC 0\n", ("line 4 radius must be > 0 NM, got 0",)),
    ("AC R\nAN X\nDP 95:00:00 N 008:29:00 E\nDP 47:25:00 N 008:29:00 E\nDP 47:25:00 N 008:31:00 E\n",
     ("line 3 latitude must be within [-90, 90] deg, got 95.0",)),
])
def test_openair_bad_content(tmp_path: Path, text: str, parts: tuple[str, ...]) -> None:
    fails(write(tmp_path, "a.txt", text), *parts)


def test_openair_latin1_and_duplicate_names(tmp_path: Path) -> None:
    text = "AC R\nAN Zürich\nV X=47:30:00 N 008:40:00 E\nDC 1\nAC R\nAN Zürich\nDC 2\n"
    path = tmp_path / "latin.txt"
    path.write_bytes(text.encode("latin-1"))
    r = read_zone_file(path)
    assert r.names == ("Zürich", "Zürich (2)")
    assert r.circles[1].radius_m == 2 * NM_M
    assert any("not UTF-8; read as Latin-1" in n for n in r.notes)


# --------------------------------------------------------------------------------------------
# QGC .plan
# --------------------------------------------------------------------------------------------


def test_qgc_plan_exclusion_fences() -> None:
    r = read_zone_file(ZONES / "fence.plan")
    assert r.format is ZoneFormat.QGC_PLAN
    assert r.circles == (NoFlyZone(name="fence.plan circle 0", lat_deg=47.398, lon_deg=8.546, radius_m=120.5),)
    assert r.polygons == (NoFlyPolygon(name="fence.plan polygon 0", vertices_deg=(
        (47.400, 8.550), (47.400, 8.555), (47.403, 8.555), (47.403, 8.550))),)
    assert [n.split(": ", 1)[1] for n in r.notes] == [
        "geoFence.circles[1] is an inclusion fence (the area to stay inside), not a no-fly zone; skipped",
        "geoFence.polygons[1] is an inclusion fence (the area to stay inside), not a no-fly zone; skipped",
    ]


def test_qgc_plan_bad_fences(tmp_path: Path) -> None:
    fails(ZONES / "fence_version1.plan", "geoFence.version must be 2 (QGC ignores fences of other versions), got 1")
    plan = json.loads((ZONES / "fence.plan").read_text())
    plan["geoFence"]["circles"][0]["inclusion"] = 0
    fails(write(tmp_path, "a.plan", json.dumps(plan)), "geoFence.circles[0].inclusion must be true or false, got 0")
    plan["geoFence"]["circles"][0].update(inclusion=False, circle={"center": [47.4], "radius": 10})
    fails(write(tmp_path, "b.plan", json.dumps(plan)),
          "geoFence.circles[0].circle.center must be a [lat_deg, lon_deg] pair of numbers, got [47.4]")
    plan["geoFence"]["circles"][0]["circle"] = {"center": [47.4, 8.5], "radius": 0}
    fails(write(tmp_path, "c.plan", json.dumps(plan)), "geoFence.circles[0].circle radius must be a number > 0 m")


# --------------------------------------------------------------------------------------------
# several files
# --------------------------------------------------------------------------------------------


def test_read_zone_files_relative_paths_and_unique_names(tmp_path: Path) -> None:
    (tmp_path / "a.geojson").write_text((ZONES / "zones.geojson").read_text())
    (tmp_path / "b.geojson").write_text((ZONES / "zones.geojson").read_text())
    results = read_zone_files(["a.geojson", "b.geojson", ZONES / "airspace.txt"], tmp_path, 500.0,
                              taken_names={"Tower"})
    assert [r.format for r in results] == [ZoneFormat.GEOJSON, ZoneFormat.GEOJSON, ZoneFormat.OPENAIR]
    assert results[0].source == str(tmp_path / "a.geojson")
    assert results[0].circles[0].name == "Tower (2)"
    assert results[1].circles[0].name == "Tower (3)"
    assert results[1].polygons[0].name == "Lake (2)"
    names = [n for r in results for n in r.names]
    assert len(names) == len(set(names))
    assert any("the zone name 'Lake' is already used; this zone is named 'Lake (2)'" in n for n in results[1].notes)
    assert [z.name for z in results[2].left_out] == ["High Level"]
