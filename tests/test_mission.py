"""Mission loading: every validation error names the file, the field, the value and what is expected."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from gcsplan.errors import MissionFileError
from gcsplan.mission import load_mission
from tests.helpers import small_mission, write_mission


def _set(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    d = copy.deepcopy(data)
    cur: Any = d
    parts = path.replace("]", "").replace("[", ".").split(".")
    for p in parts[:-1]:
        cur = cur[int(p)] if p.isdigit() else cur.setdefault(p, {})
    last = parts[-1]
    if value is _DELETE:
        del cur[last]
    elif last.isdigit():
        cur[int(last)] = value
    else:
        cur[last] = value
    return d


class _Deleted:
    """The field is left out (a stable repr: pytest-xdist's workers must collect the same test ids)."""

    def __repr__(self) -> str:
        return "<deleted>"


_DELETE = _Deleted()

CASES = [
    ("no_fly_zones[0].radius_m", -3, "no_fly_zones[0].radius_m must be > 0, got -3"),
    ("no_fly_zones[0].radius_m", 0, "no_fly_zones[0].radius_m must be > 0, got 0"),
    ("no_fly_zones[0].radius_m", "big", "no_fly_zones[0].radius_m must be a number, got 'big'"),
    ("no_fly_zones[0].lat_deg", 91.0, "no_fly_zones[0].lat_deg must be <= 90, got 91.0"),
    ("no_fly_zones[0].lon_deg", -181.0, "no_fly_zones[0].lon_deg must be >= -180, got -181.0"),
    ("no_fly_zones[0].name", "", "no_fly_zones[0].name must be a non-empty string"),
    ("no_fly_zones[0].name", _DELETE, "no_fly_zones[0].name is required"),
    ("no_fly_zones[0].height_m", 3, "no_fly_zones[0].height_m is not a known key"),
    ("no_fly_zones[0]", "tower", "no_fly_zones[0] must be a mapping, got 'tower'"),
    ("no_fly_zones", {"a": 1}, "no_fly_zones must be a list, got a mapping"),
    ("start.lat_deg", 95.0, "start.lat_deg must be <= 90, got 95.0"),
    ("start.lat_deg", True, "start.lat_deg must be a number, got True"),
    ("start.lon_deg", 200.0, "start.lon_deg must be <= 180, got 200.0"),
    ("start.heading_deg", 360.0, "start.heading_deg must be < 360, got 360.0"),
    ("start.heading_deg", -1.0, "start.heading_deg must be >= 0, got -1.0"),
    ("start.heading_deg", float("nan"), "start.heading_deg must be finite, got nan"),
    ("start.heading_deg", _DELETE, "start.heading_deg is required"),
    ("goal.heading", 10.0, "goal.heading is not a known key (expected one of: alt_m, heading_deg, lat_deg, lon_deg)"),
    ("goal", [1, 2], "goal must be a mapping, got a list"),
    ("goal", _DELETE, "goal is required"),
    ("altitude_m", 0, "altitude_m must be > 0, got 0"),
    ("altitude_m", None, "altitude_m must be a number, got nothing (null)"),
    ("aircraft.min_turn_radius_m", -5.0, "aircraft.min_turn_radius_m must be > 0, got -5.0"),
    ("aircraft.cruise_speed_m_s", 0.0, "aircraft.cruise_speed_m_s must be > 0, got 0.0"),
    ("aircraft.max_bank_deg", 30, "aircraft.max_bank_deg is not a known key"),
    ("safety_margin_m", -1.0, "safety_margin_m must be >= 0, got -1.0"),
    ("earth_radius_m", 1000.0, "earth_radius_m must be >= 6e+06, got 1000.0"),
    ("heading_reference", "magnetic", "heading_reference must be one of true, grid, got 'magnetic'"),
    ("name", "a/b", "name must be usable as a folder name"),
    ("nofly_zones", [], "nofly_zones is not a known key"),
    ("planner.primitve_length_m", 20.0, "planner.primitve_length_m is not a known key"),
    ("planner.node_limit", 0, "planner.node_limit must be >= 1, got 0"),
    ("planner.node_limit", 1.5, "planner.node_limit must be a whole number, got 1.5"),
    ("planner.n_headings", 2, "planner.n_headings must be >= 4, got 2"),
    ("planner.heuristic_weight", 0.5, "planner.heuristic_weight must be >= 1 (1 = plain A*), got 0.5"),
    ("planner.mode", "fast", "planner.mode must be one of paper, optimize, got 'fast'"),
    ("planner.curvature_fractions", [0.0, 2.0], "planner.curvature_fractions[1] must be <= 1, got 2.0"),
    ("planner.curvature_fractions", [0.0], "planner.curvature_fractions needs at least one turning level"),
    ("planner.cell_m", -1.0, "planner.cell_m must be a finite number > 0, got -1.0"),
    ("planner.time_budget_s", 0.0, "planner.time_budget_s must be > 0, got 0.0"),
    ("planner.connect_distance_m", 5.0, "planner.connect_distance_m smaller than one primitive"),
    ("planner", [], "planner must be a mapping, got a list"),
]


@pytest.mark.parametrize(("path", "value", "expected"), CASES, ids=[c[0] + "=" + repr(c[1]) for c in CASES])
def test_every_field_error_names_file_field_and_value(tmp_path: Path, path: str, value: Any, expected: str):
    f = write_mission(tmp_path, _set(small_mission(), path, value))
    with pytest.raises(MissionFileError) as exc:
        load_mission(f)
    msg = str(exc.value)
    assert msg.startswith(f"{f}: "), msg
    assert expected in msg, msg


def test_the_example_message_of_the_brief(tmp_path: Path):
    data = small_mission()
    data["no_fly_zones"] = [
        {"name": f"z{i}", "lat_deg": 47.01 + i * 0.001, "lon_deg": 8.01, "radius_m": 10.0} for i in range(3)
    ]
    data["no_fly_zones"][2]["radius_m"] = -3
    f = write_mission(tmp_path, data, "x.yaml")
    with pytest.raises(MissionFileError, match=r"x\.yaml: no_fly_zones\[2\]\.radius_m must be > 0, got -3$"):
        load_mission(f)


def test_zone_names_must_be_unique(tmp_path: Path):
    data = small_mission()
    data["no_fly_zones"] = data["no_fly_zones"] * 2
    with pytest.raises(MissionFileError, match=r"no_fly_zones\[1\]\.name must be unique, got 'tower' "
                                               r"\(also no_fly_zones\[0\]\.name\)"):
        load_mission(write_mission(tmp_path, data))


@pytest.mark.parametrize(("vertices", "expected"), [
    # a repeat of an earlier, not the previous, vertex: named by its first occurrence
    ([[47.01, 8.0], [47.01, 8.01], [47.02, 8.01], [47.02, 8.0], [47.01, 8.01]],
     r"m\.yaml: no_fly_zones\[1\]\.vertices\[4\] repeats vertex 1 \(47\.01, 8\.01\); vertices must be distinct$"),
    # a spike: edge 1 folds back onto edge 0
    ([[47.01, 8.0], [47.01, 8.02], [47.01, 8.01], [47.02, 8.0]],
     r"m\.yaml: no_fly_zones\[1\]\.vertices: edges 0 and 1 cross; the polygon must be simple \(edge i runs from "
     r"vertex i to vertex i\+1\)$"),
    # a vertex on a non-adjacent edge (touching, not crossing)
    ([[47.01, 8.0], [47.01, 8.02], [47.02, 8.02], [47.01, 8.01], [47.02, 8.0]],
     r"no_fly_zones\[1\]\.vertices: edges 0 and 2 cross; the polygon must be simple"),
    ([[47.01, 8.0], [47.01, 8.01], [47.01, 8.02]], r"no_fly_zones\[1\]\.vertices has zero area \(all vertices on "
                                                   r"one line\); the polygon must enclose an area$"),
])
def test_polygon_outline_errors(tmp_path: Path, vertices: list[list[float]], expected: str):
    data = small_mission()
    data["no_fly_zones"].append({"name": "p", "vertices": vertices})
    with pytest.raises(MissionFileError, match=expected):
        load_mission(write_mission(tmp_path, data))


def test_primitive_whose_largest_turn_is_below_one_heading_bin_is_rejected(tmp_path: Path):
    # R = 150 m, 72 bins of 5 deg: a 10 m primitive turns 3.8 deg at most
    data = small_mission(planner={"primitive_length_m": 10.0, "cell_m": 5.0})
    with pytest.raises(MissionFileError) as exc:
        load_mission(write_mission(tmp_path, data))
    msg = str(exc.value)
    assert "planner.primitive_length_m" in msg
    assert "smaller than one heading bin" in msg and "got 10.0" in msg


def test_primitive_shorter_than_a_cell_is_rejected(tmp_path: Path):
    data = small_mission(planner={"primitive_length_m": 20.0, "cell_m": 30.0})
    with pytest.raises(MissionFileError, match="shorter than one grid cell"):
        load_mission(write_mission(tmp_path, data))


def test_file_level_errors(tmp_path: Path):
    with pytest.raises(MissionFileError, match="no such file"):
        load_mission(tmp_path / "missing.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(MissionFileError, match=r"empty\.yaml: the file is empty"):
        load_mission(empty)
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: {lat_deg: 1\n  goal: [\n")
    with pytest.raises(MissionFileError, match=r"bad\.yaml: not valid YAML at line \d+, column \d+"):
        load_mission(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(MissionFileError, match=r"list\.yaml: the top level must be a mapping, got a list"):
        load_mission(lst)


def test_defaults_scale_with_the_turn_radius(tmp_path: Path):
    m = load_mission(write_mission(tmp_path, small_mission()))
    c = m.planner
    assert c.primitive_length_m == pytest.approx(150.0 * 12 / 90)
    assert c.cell_m == pytest.approx(150.0 * 5 / 90)
    assert c.connect_distance_m == pytest.approx(300.0)
    assert c.region_margin_m == pytest.approx(200.0)
    assert c.output_step_m == pytest.approx(150.0 * 2 / 90)
    assert (c.n_headings, c.heuristic_weight, c.node_limit, c.mode) == (72, 1.25, 500_000, "paper")
    assert m.heading_reference == "true"
    assert m.name == "small"


def test_paper_file_has_the_paper_values(paper_mission_path: Path):
    m = load_mission(paper_mission_path)
    c = m.planner
    assert (c.primitive_length_m, c.cell_m, c.n_headings, c.collision_step_m, c.output_step_m) == (
        12000.0, 5000.0, 72, 800.0, 2000.0)
    assert (c.heuristic_weight, c.connect_distance_m, c.node_limit, c.region_margin_m) == (
        1.25, 180000.0, 500000, 120000.0)
    assert m.heading_reference == "grid"
    assert [z.name for z in m.zones] == ["NFZ-1", "NFZ-2", "NFZ-3", "NFZ-4"]
    # the explicit planner block equals the scaled defaults at 90 km
    from gcsplan.settings import PlannerConfig

    assert PlannerConfig.for_radius(90_000.0) == c
