"""The public API surface (design.md §4)."""

from __future__ import annotations

import gcsplan


def test_all_is_sorted_and_importable():
    assert gcsplan.__all__ == sorted(gcsplan.__all__)
    for name in gcsplan.__all__:
        assert hasattr(gcsplan, name), name


def test_stable_names():
    assert callable(gcsplan.load_mission)
    assert callable(gcsplan.plan)
    p = gcsplan.dubins.shortest_path((0.0, 0.0, 0.0), (1000.0, 0.0, 0.0), radius_m=150.0)
    assert p.word == "LSL" or p.word == "RSR"
    assert p.length_m == 1000.0
