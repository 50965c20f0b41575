"""Heading and yaw conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcsplan.units import (
    heading_deg_to_yaw_rad,
    wrap_to_pi,
    yaw_rad_to_heading_deg,
    yaw_rad_to_heading_deg_array,
)


@pytest.mark.parametrize(("heading", "yaw"), [(0, 90), (90, 0), (180, -90), (270, 180), (290, 160), (280, 170)])
def test_compass_to_enu(heading, yaw):
    assert math.degrees(heading_deg_to_yaw_rad(heading)) % 360 == pytest.approx(yaw % 360)


@given(st.floats(0.0, 359.999))
def test_round_trip(h):
    back = yaw_rad_to_heading_deg(heading_deg_to_yaw_rad(h))
    assert 0.0 <= back < 360.0
    assert (back - h + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-9)
    assert yaw_rad_to_heading_deg_array(np.array([heading_deg_to_yaw_rad(h)]))[0] == pytest.approx(back)


@given(st.floats(-100.0, 100.0))
def test_wrap_range(a):
    w = wrap_to_pi(a)
    assert -math.pi <= w < math.pi
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)
