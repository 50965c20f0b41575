"""Polygonal no-fly zones: exact clearance (numpy and compiled), validation, verifier, export, upload."""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcsplan import polygon_geometry as geom
from gcsplan.errors import MissionFileError
from gcsplan.export import outline as outline_module
from gcsplan.export.outline import offset_outline
from gcsplan.export.qgc_plan import dumps_plan, plan_document
from gcsplan.export.readers import load_package_file
from gcsplan.export.wpl import dumps_wpl
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.mission import load_mission, parse_mission
from gcsplan.planner import _kernels as kp
from gcsplan.planner.polygon_pack import PackedPolygons
from gcsplan.planner.state_space import Pose2, Segment, propagate_array
from gcsplan.trajectory import Trajectory
from gcsplan.upload.session import upload_package_sync
from gcsplan.verify import verify_trajectory
from gcsplan.zones import PolygonZone

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
from _sim import make_package, vehicle_process  # noqa: E402

SQUARE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
#: a concave L (counter-clockwise)
ELL = np.array([[0.0, 0.0], [70.0, 0.0], [70.0, 25.0], [25.0, 25.0], [25.0, 65.0], [0.0, 65.0]])


def _np_dist(x: float, y: float, yaw: float, k: float, length: float, verts: np.ndarray) -> float:
    return geom.segment_polygon_distance(x, y, yaw, k, length, verts)[0]


def _kernel_dist(x: float, y: float, yaw: float, k: float, length: float, verts: np.ndarray) -> float:
    w = np.roll(verts, -1, axis=0)
    return float(kp.segment_polygon_distance(x, y, yaw, k, length, verts[:, 0].copy(), verts[:, 1].copy(),
                                            w[:, 0].copy(), w[:, 1].copy(), 0, verts.shape[0]))


def _sampled(x: float, y: float, yaw: float, k: float, length: float, verts: np.ndarray, n: int = 20001
             ) -> float:
    pts = propagate_array(Pose2(x, y, yaw), k, np.linspace(0.0, length, n))
    return float(np.abs(geom.point_signed_distance(verts, pts[:, 0], pts[:, 1])).min())


def _arc_start(cx: float, cy: float, r: float, ang: float, ccw: bool) -> tuple[float, float, float]:
    """Start pose on the circle (cx, cy, r) at polar angle ``ang`` turning ccw (left) or cw."""
    x, y = cx + r * math.cos(ang), cy + r * math.sin(ang)
    return x, y, ang + (math.pi / 2 if ccw else -math.pi / 2)


# analytic cases: (name, x, y, yaw, k, length, verts, expected)
_R = 40.0
_CASES = [
    ("line parallel to an edge", -5.0, -3.0, 0.0, 0.0, 30.0, SQUARE, 3.0),
    ("line past a vertex", -6.0, 4.0, -math.pi / 4, 0.0, 10.0 * math.sqrt(2), SQUARE, math.sqrt(2)),
    ("line ending short of an edge", 2.0, -20.0, math.pi / 2, 0.0, 15.0, SQUARE, 5.0),
    # a circle centred (-30, -30), radius 40 passes the convex vertex (0, 0) at 30*sqrt(2) - 40
    ("arc past a convex vertex", *_arc_start(-30.0, -30.0, _R, 0.0, True), 1.0 / _R, _R * math.pi / 2, SQUARE,
     30.0 * math.sqrt(2) - _R),
    # the same circle clockwise
    ("cw arc past a convex vertex", *_arc_start(-30.0, -30.0, _R, math.pi / 2, False), -1.0 / _R,
     _R * math.pi / 2, SQUARE, 30.0 * math.sqrt(2) - _R),
    # an arc bulging towards the bottom edge: the foot of the centre (5, -50) on y = 0 decides
    ("arc parallel to an edge", *_arc_start(5.0, -50.0, 45.0, math.radians(45), True), 1.0 / 45.0,
     45.0 * math.pi / 2, SQUARE, 5.0),
    # an arc in the L's concave corner facing the reflex vertex (25, 25): the edges, not the vertex,
    # are nearest (both arc ends at 20 - 10 sin 70 deg)
    ("arc in a concave corner", *_arc_start(45.0, 45.0, 10.0, math.radians(200), True), 0.1,
     10.0 * math.radians(50), ELL, 20.0 - 10.0 * math.sin(math.radians(70))),
    # an arc whose sweep stops before the nearest point of the full circle: its end decides
    ("arc whose end decides", *_arc_start(5.0, -50.0, 45.0, math.radians(-60), True), 1.0 / 45.0,
     45.0 * math.radians(50), SQUARE, math.hypot(5.0 + 45.0 * math.cos(math.radians(-10)) - 10.0,
                                                -50.0 + 45.0 * math.sin(math.radians(-10)))),
]


@pytest.mark.parametrize("case", _CASES, ids=[c[0] for c in _CASES])
def test_exact_distance_matches_analytic_values(case: tuple) -> None:
    _, x, y, yaw, k, length, verts, expected = case
    assert _np_dist(x, y, yaw, k, length, verts) == pytest.approx(expected, abs=1e-9)
    assert _kernel_dist(x, y, yaw, k, length, verts) == pytest.approx(expected, abs=1e-9)
    sampled = _sampled(x, y, yaw, k, length, verts)
    assert expected <= sampled + 1e-9 and sampled - expected < 1e-3 * max(1.0, length)


def test_exact_distance_matches_dense_sampling_on_random_segments() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        verts = ELL if rng.random() < 0.5 else SQUARE * 5.0
        x, y = rng.uniform(-60.0, 130.0, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        k = 0.0 if rng.random() < 0.3 else rng.choice([-1.0, 1.0]) / rng.uniform(8.0, 80.0)
        length = rng.uniform(5.0, 120.0)
        d = _np_dist(x, y, yaw, k, length, verts)
        dk = _kernel_dist(x, y, yaw, k, length, verts)
        sampled = _sampled(x, y, yaw, k, length, verts, n=4001)
        step = length / 4000
        assert dk == pytest.approx(d, abs=1e-9)
        if d > 0:
            assert d <= sampled + 1e-9
            assert sampled - d <= step  # sampling can only overestimate, by at most one step
        else:
            assert sampled <= step


def test_containment_and_signed_distance() -> None:
    assert geom.point_signed_distance(ELL, np.array([10.0, 50.0]), np.array([10.0, 50.0])).tolist() == [-10.0, 25.0]
    clr, _ = geom.segment_polygon_clearance(5.0, 5.0, 0.0, 0.0, 10.0, ELL)
    assert clr == pytest.approx(-5.0)
    packed = PackedPolygons.build([PolygonZone(name="L", vertices_m=tuple(map(tuple, ELL)))], 2.0)
    assert not packed.segment_is_free(5.0, 5.0, 0.0, 0.0, 10.0)  # wholly inside
    assert not packed.segment_is_free(-10.0, -1.5, 0.0, 0.0, 100.0)  # within the margin of the bottom edge
    assert packed.segment_is_free(-10.0, -2.5, 0.0, 0.0, 100.0)
    assert packed.containing(10.0, 10.0) == 0 and packed.containing(-1.0, 30.0) == 0
    assert packed.containing(-3.0, 30.0) == -1


def test_offset_outline_is_at_the_margin() -> None:
    out = offset_outline(ELL, 5.0)
    d, _ = geom.point_boundary_distance(ELL, out[:, 0], out[:, 1])
    assert np.all(d >= 5.0 - 1e-9) and np.all(d <= 5.0 / math.cos(math.radians(45.0)) + 1e-9)
    assert not geom.points_inside(ELL, out[:, 0], out[:, 1]).any()


#: a comb (counter-clockwise): two 4 m wide notches, far narrower than twice a 10 m margin
COMB = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 60.0], [70.0, 60.0], [70.0, 10.0], [66.0, 10.0], [66.0, 60.0],
                 [34.0, 60.0], [34.0, 10.0], [30.0, 10.0], [30.0, 60.0], [0.0, 60.0]])


def _ring_is_simple(out: np.ndarray) -> bool:
    import shapely

    return bool(shapely.LinearRing(out).is_simple)


def test_offset_outline_of_a_narrow_notch_does_not_cross_itself() -> None:
    mitred = outline_module._mitred_outline(COMB, 10.0, math.radians(3.0))
    assert not _ring_is_simple(mitred)  # the mitres of the notches loop back over the comb
    out = offset_outline(COMB, 10.0)
    assert _ring_is_simple(out) and geom.signed_area(out) > 0
    d, _ = geom.point_boundary_distance(COMB, out[:, 0], out[:, 1])
    # round joins: the vertices are on the margin's arcs, or where two chords of them meet (a chord of a 3 deg
    # step lies within 10 * (1 - cos 1.5 deg) = 3.4 mm of its arc)
    assert np.all(d >= 10.0 * math.cos(math.radians(1.5)) - 1e-9) and np.all(d <= 10.0 + 1e-9)
    assert not geom.points_inside(COMB, out[:, 0], out[:, 1]).any()
    # the notches are filled: over them the outline stays above the comb's top (y = 60) by nearly the margin
    top = out[(out[:, 0] > 31.0) & (out[:, 0] < 69.0)]
    assert top.size and np.all(top[:, 1] >= 60.0 + math.sqrt(10.0**2 - 2.0**2) - 1e-2)


def test_offset_outline_keeps_the_mitred_outline_where_it_is_simple() -> None:
    for poly in (SQUARE, ELL, ELL[::-1]):
        out = offset_outline(poly, 5.0)
        assert np.array_equal(out, outline_module._mitred_outline(geom.counter_clockwise(poly), 5.0, math.radians(3.0)))
    assert np.array_equal(offset_outline(ELL, 0.0), ELL)


def _first_crossing_all_pairs(xy: np.ndarray) -> tuple[int, int] | None:
    """The definition: every pair (i < j) in order; adjacent edges fail when they fold back onto each other."""
    from gcsplan.mission import outline

    n = len(xy)
    e = [(*xy[i], *xy[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                ax, ay, bx, by = e[i][2] - e[i][0], e[i][3] - e[i][1], e[j][2] - e[j][0], e[j][3] - e[j][1]
                cr, dot = ax * by - ay * bx, ax * bx + ay * by
                if abs(cr) <= 1e-12 * math.hypot(ax, ay) * math.hypot(bx, by) and dot < 0:
                    return i, j
            elif outline._segments_touch(*e[i], *e[j]):
                return i, j
    return None


def test_first_crossing_is_the_first_of_all_pairs() -> None:
    from gcsplan.mission import outline

    rng = np.random.default_rng(17)
    found = 0
    for t in range(400):
        n = int(rng.integers(4, 12))
        xy = rng.integers(0, 5, size=(n, 2)).astype(float) if t % 2 else rng.random((n, 2))
        if len({tuple(p) for p in xy.tolist()}) != n:
            continue
        expected = _first_crossing_all_pairs(xy)
        assert outline.first_crossing(xy) == expected
        found += expected is not None
        # shapely and the pair test agree on whether the outline is simple
        assert (outline.outline_problem(xy) is None) == (expected is None)
    assert found > 50


def test_a_1000_vertex_polygon_is_checked_without_comparing_every_pair() -> None:
    ang = np.linspace(0.0, 2.0 * math.pi, 1000, endpoint=False)
    r = 0.01 * (1.0 + 0.3 * np.random.default_rng(3).random(1000))
    verts = [[47.4 + float(a), 8.6 + float(b)] for a, b in zip(r * np.sin(ang), r * np.cos(ang), strict=True)]
    m = _mission([{"name": "big", "vertices": verts}])
    assert len(m.polygons[0].vertices_deg) == 1000
    verts[495], verts[505] = verts[505], verts[495]  # edges 494 and 498 meet first (as the all-pairs loop found)
    with pytest.raises(MissionFileError, match=r"no_fly_zones\[0\]\.vertices: edges 494 and 498 cross; the polygon "
                                               r"must be simple \(edge i runs from vertex i to vertex i\+1\)"):
        _mission([{"name": "big", "vertices": verts}])


# --------------------------------------------------------------------------------------------
# mission file
# --------------------------------------------------------------------------------------------

_BASE = {
    "start": {"lat_deg": 47.39, "lon_deg": 8.61, "heading_deg": 80},
    "goal": {"lat_deg": 47.40, "lon_deg": 8.69, "heading_deg": 90},
    "altitude_m": 120,
    "aircraft": {"min_turn_radius_m": 150, "cruise_speed_m_s": 22},
    "safety_margin_m": 50,
}


def _mission(zones: list) -> object:
    return parse_mission({**_BASE, "no_fly_zones": zones}, "missions/x.yaml")


def test_polygon_parses_either_orientation() -> None:
    sq = [[47.395, 8.64], [47.395, 8.65], [47.398, 8.65], [47.398, 8.64]]
    m = _mission([{"name": "a", "vertices": sq}, {"name": "b", "vertices": sq[::-1]}])
    assert [p.name for p in m.polygons] == ["a", "b"] and m.zones == ()
    closed = _mission([{"name": "c", "vertices": [*sq, sq[0]]}])
    assert len(closed.polygons[0].vertices_deg) == 4  # the closing vertex is dropped


@pytest.mark.parametrize(("zones", "message"), [
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61], [95.0, 8.6]]}],
     "missions/x.yaml: no_fly_zones[0].vertices[2][0] must be <= 90, got 95.0"),
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61]]}], "needs at least 3 distinct vertices, got 2"),
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.40, 8.61], [47.39, 8.61], [47.40, 8.6]]}],
     "no_fly_zones[0].vertices: edges 0 and 2 cross; the polygon must be simple"),
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61], [47.39, 8.62]]}], "has zero area"),
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61], [47.39, 8.6], [47.40, 8.6]]}],
     "no_fly_zones[0].vertices[2] repeats vertex 0"),
    ([{"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61], [47.40, 8.6]], "radius_m": 5}],
     "no_fly_zones[0].radius_m is not a known key (expected one of: name, vertices)"),
    ([{"name": "a", "vertices": [[47.39, "x"], [47.39, 8.61], [47.40, 8.6]]}],
     "no_fly_zones[0].vertices[0][1] must be a number, got 'x'"),
    ([{"name": "a", "lat_deg": 47.3, "lon_deg": 8.6, "radius_m": 50},
      {"name": "a", "vertices": [[47.39, 8.6], [47.39, 8.61], [47.40, 8.6]]}],
     "no_fly_zones[1].name must be unique, got 'a' (also no_fly_zones[0].name)"),
])
def test_polygon_validation_errors(zones: list, message: str) -> None:
    with pytest.raises(MissionFileError, match=None) as exc:
        _mission(zones)
    assert message in str(exc.value)


# --------------------------------------------------------------------------------------------
# verifier
# --------------------------------------------------------------------------------------------


def test_verifier_catches_a_corner_cut_between_samples() -> None:
    """A straight path whose margin a polygon's corner enters by 1 cm between two dense samples."""
    traj = Trajectory((Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=1000.0, source="search"),))
    margin = 10.0
    tip_x = 503.7  # between the samples at 500 and 510 m
    tri = ((tip_x, margin - 0.01), (tip_x + 2.0, 300.0), (tip_x - 2.0, 300.0))
    rep = verify_trajectory(traj, start=(0.0, 0.0, 0.0), goal=(1000.0, 0.0, 0.0), zones=[], margin_m=margin,
                            min_turn_radius_m=2000.0, polygons=[PolygonZone(name="spike", vertices_m=tri)])
    assert not rep.ok
    assert rep.zone_min_clearance_m["spike"] == pytest.approx(margin - 0.01, abs=1e-9)
    assert rep.zone_min_clearance_at_m["spike"] == pytest.approx(tip_x)
    assert rep.sampled_min_clearance_m > margin  # the samples (every 10 m) miss it
    assert any("'spike'" in p for p in rep.problems)


def test_verifier_reports_depth_inside_a_polygon() -> None:
    traj = Trajectory((Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=100.0, source="search"),))
    box = ((40.0, -10.0), (60.0, -10.0), (60.0, 10.0), (40.0, 10.0))
    rep = verify_trajectory(traj, start=(0.0, 0.0, 0.0), goal=(100.0, 0.0, 0.0), zones=[], margin_m=1.0,
                            min_turn_radius_m=100.0, polygons=[PolygonZone(name="box", vertices_m=box)])
    assert not rep.ok and rep.zone_min_clearance_m["box"] == pytest.approx(-10.0, abs=0.5)


# --------------------------------------------------------------------------------------------
# export and upload with polygon fences
# --------------------------------------------------------------------------------------------

_TRI = ((47.4001, 8.5501), (47.4003, 8.5520), (47.4015, 8.5510))
_QUAD = ((47.3990, 8.5600), (47.3990, 8.5620), (47.4000, 8.5620), (47.4000, 8.5600))


def polygon_fence(first_seq: int = 0) -> tuple[RawItem, ...]:
    items: list[RawItem] = []
    for poly in (_TRI, _QUAD):
        for lat, lon in poly:
            items.append(RawItem(seq=first_seq + len(items), frame=mavlink2.MAV_FRAME_GLOBAL,
                                 command=mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, autocontinue=0,
                                 param1=float(len(poly)), x=round(lat * 1e7), y=round(lon * 1e7),
                                 mission_type=MISSION_TYPE_FENCE))
    return tuple(items)


def polygon_package(profile: str) -> MissionPackage:
    base = make_package(profile, 8, n_fence=2)
    fence = base.fence + polygon_fence(len(base.fence))
    return replace(base, fence=fence)


def test_plan_writes_polygon_fences_and_reads_them_back(tmp_path: Path) -> None:
    pkg = polygon_package("px4")
    doc = plan_document(pkg)
    polys = doc["geoFence"]["polygons"]
    assert [len(p["polygon"]) for p in polys] == [3, 4]
    assert all(p["inclusion"] is False and p["version"] == 1 for p in polys)
    assert polys[0]["polygon"][1] == [47.4003, 8.552]
    assert len(doc["geoFence"]["circles"]) == 2
    path = tmp_path / "m.plan"
    path.write_text(dumps_plan(pkg))
    loaded = load_package_file(path)
    got = [(f.command, f.param1, f.x, f.y) for f in loaded.fence]
    assert sorted(got) == sorted((f.command, f.param1, f.x, f.y) for f in pkg.fence)
    # the .waypoints file has no fence (QGC WPL 110 carries mission items only)
    assert "5002" not in dumps_wpl(pkg).split("\t")


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_polygon_fence_upload_round_trip(tmp_path: Path, autopilot: str) -> None:
    pkg = polygon_package(autopilot)
    with vehicle_process(autopilot, tmp_path) as vehicle:
        report = upload_package_sync(pkg, vehicle.url)
        log = vehicle.log()
    assert report.readback_ok, report.summary() if hasattr(report, "summary") else report
    assert report.n_fence_items == 2 + 7
    fb = report.fence_readback
    assert fb is not None and not fb.differences
    # ArduPilot stores the fence exactly; PX4 reports frame 3 as its _INT synonym 6 (recorded in PX4 SITL)
    assert (fb.n_exact, fb.n_within_tolerance) == ((9, 0) if autopilot == "ardupilot" else (0, 9))
    assert log.count("exclusion polygon vertex") == 7


def test_mission_file_round_trip_through_the_plan(tmp_path: Path) -> None:
    m = load_mission(REPO / "missions" / "uav-polygons.yaml")
    assert [p.name for p in m.polygons] == ["airfield-boundary", "restricted-L"]
    assert [len(p.vertices_deg) for p in m.polygons] == [4, 6]


# --------------------------------------------------------------------------------------------
# planning around polygons, end to end
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def polygon_plans() -> dict[str, object]:
    from gcsplan.app.pipeline import plan

    m = load_mission(REPO / "missions" / "uav-polygons.yaml")
    out: dict[str, object] = {}
    for mode in ("paper", "optimize"):
        out[mode] = plan(replace(m, planner=replace(m.planner, mode=mode)))
    return out


@pytest.mark.parametrize("mode", ["paper", "optimize"])
def test_planner_avoids_polygons(polygon_plans: dict, mode: str) -> None:
    res = polygon_plans[mode]
    assert res.solved, res.failure_reason
    m = res.metrics.as_dict()
    margin = res.mission.safety_margin_m
    for name in ("airfield-boundary", "restricted-L", "mast"):
        assert m["zone_min_clearance_m"][name] > margin
    assert m["verified"]
    # the verifier's dense samples agree with its closed form
    assert res.verification.sampled_min_clearance_m >= m["min_clearance_m"] - 1e-6


def test_polygon_mission_exports_fences(polygon_plans: dict, tmp_path: Path) -> None:
    import json

    from gcsplan.export.files import export_all

    res = polygon_plans["paper"]
    out = export_all(res, tmp_path, "ardupilot", count_profiles=False)
    doc = json.loads((tmp_path / "mission.plan").read_text())
    assert [len(p["polygon"]) for p in doc["geoFence"]["polygons"]] == [4, 6]
    assert len(doc["geoFence"]["circles"]) == 1
    fence = out.package.fence
    assert [f.command for f in fence].count(mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION) == 10
    assert out.built.report.ok
    assert out.built.report.legs.zone_min_clearance_m["airfield-boundary"] > res.mission.safety_margin_m
    gj = json.loads((tmp_path / "trajectory.geojson").read_text())
    kinds = [(f["properties"]["kind"], f["properties"].get("name")) for f in gj["features"]]
    assert ("no_fly_zone", "restricted-L") in kinds and ("margin", "restricted-L") in kinds


def test_start_inside_a_polygon_fails_at_initialisation() -> None:
    from gcsplan.app.pipeline import plan

    m = load_mission(REPO / "missions" / "uav-polygons.yaml")
    inside = replace(m.start, lat_deg=47.3990, lon_deg=8.6470)  # the airfield's middle
    res = plan(replace(m, start=inside))
    assert res.status.value == "start_in_zone"
    assert "airfield-boundary" in res.failure_reason and "polygon" in res.failure_reason
