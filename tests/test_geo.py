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
