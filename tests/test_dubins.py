"""Dubins paths on cases with known answers."""

from __future__ import annotations

import math

import pytest

from gcsplan.planner import dubins


def test_straight_ahead_is_a_line():
    p = dubins.shortest_path((0.0, 0.0, 0.0), (1000.0, 0.0, 0.0), 100.0)
    assert p.length_m == pytest.approx(1000.0)
    assert [s.curvature_1pm for s in p.segments()] == [0.0]


def test_u_turn_is_half_a_circle():
    # from (0,0) heading east to (0, 2r) heading west: a left half circle
    r = 50.0
    p = dubins.shortest_path((0.0, 0.0, 0.0), (0.0, 2 * r, math.pi), r)
    assert p.length_m == pytest.approx(math.pi * r)
    assert p.word[0] == "L"


def test_turn_in_place_needs_a_full_circle():
    r = 10.0
    p = dubins.shortest_path((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), r)
    assert p.length_m == pytest.approx(0.0, abs=1e-9)
    q = dubins.shortest_path((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), r)
    # a quarter turn on the spot cannot be done in less than a full-circle-ish CCC / CSC path
    assert q.length_m > 2 * r
    for turn in (math.pi / 6, math.pi / 2, 2.5, -math.pi / 2, -2.5):
        q = dubins.shortest_path((0.0, 0.0, 0.0), (0.0, 0.0, turn), r)
        assert q.length_m >= 2 * math.pi * r, f"turning {turn:.3f} rad on the spot takes at least a full circle"
        # the shortest way is a CCC word whose middle arc is 2 pi - acos((6 + 2 cos turn) / 8) (d = 0)
        assert q.word == ("LRL" if turn > 0 else "RLR")
        middle = 2 * math.pi - math.acos((6.0 + 2.0 * math.cos(turn)) / 8.0)
        assert q.lengths_m[1] == pytest.approx(r * middle)
        assert q.length_m == pytest.approx(r * (abs(turn) + 2.0 * middle - 2 * math.pi))


def test_close_poses_use_ccc_words():
    r = 100.0
    p = dubins.shortest_path((0.0, 0.0, 0.0), (20.0, 0.0, math.pi), r)
    assert p.word in ("RLR", "LRL") or p.length_m > math.pi * r
    assert p.word in ("RLR", "LRL"), "poses closer than 4 r: a CCC word is the shortest"
    csc = [q.length_m for q in dubins.all_paths((0.0, 0.0, 0.0), (20.0, 0.0, math.pi), r) if q.word[1] == "S"]
    assert csc and p.length_m < min(csc)
    # three arcs of radius r turning alternately, the middle one 2 pi - acos((6 - d^2 - 2) / 8) with d = 0.2
    ks = [s.curvature_1pm * r for s in p.segments()]
    assert ks == pytest.approx([1.0, -1.0, 1.0] if p.word == "LRL" else [-1.0, 1.0, -1.0])
    assert p.lengths_m[1] == pytest.approx(r * (2 * math.pi - math.acos((6.0 - 0.2**2 - 2.0) / 8.0)))


def test_radius_must_be_positive():
    with pytest.raises(ValueError, match="radius_m"):
        dubins.shortest_path((0, 0, 0), (1, 0, 0), 0.0)


def test_end_property_matches_goal():
    p = dubins.shortest_path((10.0, -5.0, 1.0), (-300.0, 400.0, -2.0), 75.0)
    e = p.end
    assert (e.x_m, e.y_m) == pytest.approx((-300.0, 400.0), abs=1e-6)
