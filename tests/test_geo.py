"""The local azimuthal equidistant frame: round trips, distances from the centre, headings."""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcsplan.geo import LocalFrame

lat = st.floats(min_value=-80.0, max_value=80.0)
lon = st.floats(min_value=-179.0, max_value=179.0)


@given(lat, lon, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_round_trip_and_distance_from_centre(lat0, lon0, dlat, dlon):
    f = LocalFrame(lat0, lon0)
    la = float(np.clip(lat0 + dlat * 4.0, -89.0, 89.0))
    lo = lon0 + dlon * 4.0
    e, n = f.to_local(lat_deg=la, lon_deg=lo)
    la2, lo2 = f.to_geodetic(e, n)
    assert float(la2) == pytest.approx(la, abs=1e-8)  # 1 mm
    assert (float(lo2) - lo + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-8)  # across the antimeridian
    # aeqd preserves the distance from the centre (sphere geodesic of the same radius)
    _, _, d = pyproj.Geod(a=f.earth_radius_m, b=f.earth_radius_m).inv(lon0, lat0, lo, la)
    # (PROJ snaps points within ~1e-10 rad of the centre to it: 0.1 mm at most)
    assert math.hypot(float(e), float(n)) == pytest.approx(d, rel=1e-9, abs=1e-3)


def test_vectorised_round_trip():
    f = LocalFrame(36.82, 93.70)
    lats = np.linspace(35.0, 39.0, 50)
    lons = np.linspace(86.0, 95.0, 50)
    e, n = f.to_local(lat_deg=lats, lon_deg=lons)
    assert e.shape == (50,)
    la, lo = f.to_geodetic(e, n)
    np.testing.assert_allclose(la, lats, atol=1e-9)
    np.testing.assert_allclose(lo, lons, atol=1e-9)


def test_paper_goal_position_and_convergence():
    f = LocalFrame(36.82, 93.70, 6_371_000.0)
    e, n = f.to_local(lat_deg=37.59, lon_deg=87.71)
    assert float(e) == pytest.approx(-527_446.0, abs=1.0)
    assert float(n) == pytest.approx(102_258.0, abs=1.0)
    assert f.convergence_deg(lat_deg=37.59, lon_deg=87.71) == pytest.approx(-3.63, abs=0.005)
    factors = pyproj.Proj("+proj=aeqd +lat_0=36.82 +lon_0=93.70 +R=6371000").get_factors(87.71, 37.59)
    assert f.convergence_deg(lat_deg=37.59, lon_deg=87.71) == pytest.approx(factors.meridian_convergence, abs=1e-3)


def test_true_heading_round_trip_through_grid_yaw():
    f = LocalFrame(36.82, 93.70)
    for h in (0.0, 45.0, 170.0, 280.0, 359.0):
        yaw = f.true_heading_to_grid_yaw_rad(lat_deg=37.59, lon_deg=87.71, heading_deg=h)
        e, n = f.to_local(lat_deg=37.59, lon_deg=87.71)
        back = f.grid_yaw_to_true_heading_deg(east_m=float(e), north_m=float(n), yaw_rad=yaw)
        assert (back - h + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-7)
        arr = f.grid_yaw_to_true_heading_deg_array(np.array([float(e)]), np.array([float(n)]), np.array([yaw]))
        assert (arr[0] - h + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-7)


def test_true_heading_at_the_centre_is_the_grid_heading():
    f = LocalFrame(47.0, 8.0)
    yaw = f.true_heading_to_grid_yaw_rad(lat_deg=47.0, lon_deg=8.0, heading_deg=90.0)
    assert yaw == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------------------------------
# the mission readers' great circles (gcsplan.mission.sphere: pyproj Geod on a sphere)
# --------------------------------------------------------------------------------------------


def _haversine_m(lat0: float, lon0: float, lat1: float, lon1: float, r: float) -> float:
    p0, p1, dl = math.radians(lat0), math.radians(lat1), math.radians(lon1 - lon0)
    h = math.sin((p1 - p0) / 2) ** 2 + math.cos(p0) * math.cos(p1) * math.sin(dl / 2) ** 2
    return 2.0 * math.asin(min(1.0, math.sqrt(h))) * r


def _initial_bearing_deg(lat0: float, lon0: float, lat1: float, lon1: float) -> float:
    p0, p1, dl = math.radians(lat0), math.radians(lat1), math.radians(lon1 - lon0)
    y = math.sin(dl) * math.cos(p1)
    x = math.cos(p0) * math.sin(p1) - math.sin(p0) * math.cos(p1) * math.cos(dl)
    return math.degrees(math.atan2(y, x)) % 360.0


def _angle_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@given(lat, lon, st.floats(0.0, 359.99), st.floats(1.0, 50_000.0), st.sampled_from([6_371_000.0, 6.0e6, 6.5e6]))
def test_sphere_destination_against_the_spherical_formulas(lat0, lon0, bearing, dist, radius):
    from gcsplan.mission import sphere

    la, lo = sphere.destination(lat0, lon0, bearing, dist, radius)
    assert -180.0 <= lo < 180.0
    assert _haversine_m(lat0, lon0, la, lo, radius) == pytest.approx(dist, rel=1e-9, abs=1e-6)
    assert _angle_deg(_initial_bearing_deg(lat0, lon0, la, lo), bearing) < 1e-6
    d, b = sphere.distance_bearing(lat0, lon0, la, lo, radius)
    assert d == pytest.approx(dist, rel=1e-9, abs=1e-6) and 0.0 <= b < 360.0 and _angle_deg(b, bearing) < 1e-6


def test_sphere_destinations_are_the_single_destinations():
    from gcsplan.mission import sphere

    bearings = [0.0, 33.3, 90.0, 181.5, 359.0]
    distances = [10.0, 900.0, 1852.0, 12_000.0, 5.5]
    many = sphere.destinations(47.4, 179.99, bearings, distances)
    assert many == [sphere.destination(47.4, 179.99, b, d) for b, d in zip(bearings, distances, strict=True)]
    assert sphere.destinations(47.4, 8.5, [], []) == []


def test_sphere_bearing_deg():
    from gcsplan.mission import sphere

    assert sphere.bearing_deg(0.0, 0.0, 0.0, 1.0) == 90.0 and sphere.bearing_deg(0.0, 0.0, 1.0, 0.0) == 0.0
    assert sphere.bearing_deg(47.0, 8.0, 47.0, 8.0) == 0.0 and sphere.distance_bearing(47.0, 8.0, 47.0, 8.0) == (0, 0)
    # the arrival bearing of a great circle from the equator north-east: steeper than the start
    start = sphere.bearing_deg(0.0, 0.0, 40.0, 40.0)
    arrival = sphere.bearing_deg(0.0, 0.0, 40.0, 40.0, final=True)
    assert start == pytest.approx(_initial_bearing_deg(0.0, 0.0, 40.0, 40.0), abs=1e-8)
    assert arrival == pytest.approx((_initial_bearing_deg(40.0, 40.0, 0.0, 0.0) + 180.0) % 360.0, abs=1e-8)
    assert arrival > start + 10.0
    assert round(start, 9) == start  # rounded to 1e-9 deg
