"""Wind in a mission: the ``wind: {speed_m_s, from_deg}`` block and ``--wind SPEED@FROM``.

- :func:`parse_wind_block` validates the block (speed >= 0 and below ``aircraft.cruise_speed_m_s``,
  a finite direction, normalised to [0, 360)).
- :func:`with_wind` gives a mission another wind (``--wind`` overrides the file): the planner settings
  are re-derived for the new planning radius, as :func:`gcsplan.mission.load.parse_mission` does.

A mission in wind is planned exactly as for an aircraft whose minimum turn radius is the conservative
ground radius ``R_g = R_min (V + W)² / V²`` (:func:`gcsplan.wind.planning_radius_m`): the problem's
radius and every planner default that scales with the radius use ``R_g``; settings given in the
mission's ``planner:`` block stay as given. A calm (speed 0) plans exactly as without wind.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from gcsplan.errors import MissionFileError
from gcsplan.errors import show_value as _show
from gcsplan.settings import PlannerConfig
from gcsplan.wind import Wind, headway_problem, normalized_from_deg, planning_radius_m

if TYPE_CHECKING:
    from gcsplan.mission.load import Mission, _Reader

WIND_KEYS = {"speed_m_s", "from_deg"}


def parse_wind_block(rd: _Reader, raw: object, airspeed_m_s: float) -> Wind | None:
    """The ``wind`` block of a mission file (absent or null: no wind)."""
    if raw is None:
        return None
    m = rd.mapping(raw, "wind", WIND_KEYS, WIND_KEYS)
    speed = rd.number(m["speed_m_s"], "wind.speed_m_s", ge=0.0)
    from_deg = rd.number(m["from_deg"], "wind.from_deg")
    problem = headway_problem(speed, airspeed_m_s)
    if problem is not None:
        raise rd.fail("wind.speed_m_s", f"{problem}, got {_show(m['speed_m_s'])}")
    return Wind(speed + 0.0, normalized_from_deg(from_deg))


def planner_for_radius(mission: Mission, radius_m: float, what: str) -> PlannerConfig:
    """The mission's planner settings re-derived at ``radius_m`` (its ``planner:`` overrides and mode kept).

    Raises
    ------
    MissionFileError
        When a setting cannot work at that radius (``what`` says why the radius changed).
    """
    config = PlannerConfig.for_radius(radius_m, **dict(mission.planner_overrides))
    config = dataclasses.replace(config, mode=mission.planner.mode)
    for fld, value, reason in config.problems(radius_m):
        raise MissionFileError(f"{mission.source}: planner.{fld} {reason}, got {_show(value)} ({what})")
    return config


def with_wind(mission: Mission, wind: Wind | None, origin: str = "--wind") -> Mission:
    """``mission`` in ``wind`` (None: no wind), planner settings re-derived for its planning radius.

    Raises
    ------
    MissionFileError
        When the wind is not slower than the cruise airspeed, naming ``origin`` and the mission file.
    """
    if wind is not None:
        problem = headway_problem(wind.speed_m_s, mission.aircraft.cruise_speed_m_s)
        if problem is not None:
            raise MissionFileError(f"{mission.source}: {origin} {wind.speed_m_s:g}@{wind.from_deg:g}: the wind "
                                   f"speed {problem}, got {wind.speed_m_s:g} m/s")
    r = planning_radius_m(mission.aircraft.min_turn_radius_m, mission.aircraft.cruise_speed_m_s, wind)
    what = f"planning radius {r:g} m for {origin} {wind.label()}" if wind is not None else "no wind"
    return dataclasses.replace(mission, wind=wind, planner=planner_for_radius(mission, r, what))
