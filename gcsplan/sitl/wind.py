"""Wind for ``gcsplan fly --wind SPEED@FROM``: SITL's steady wind, and the flight times in wind.

ArduPlane SITL takes a steady wind from an extra defaults file: ``SIM_WIND_SPD`` (m/s),
``SIM_WIND_DIR`` (degrees true, the direction the wind blows **from**: confirmed by a flight, the fitted
air-mass velocity of an 8 m/s ``SIM_WIND_DIR 270`` run was 8.11 m/s towards the east) and
``SIM_WIND_TURB 0`` (no turbulence). :func:`write_wind_parm` writes that file into the run folder.

:func:`goal_pass_time_s` measures a flight time the same way on the predicted and on the flown track:
from the closest approach to the planned start (the climb-out end) to the closest approach to the goal.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gcsplan.export.atomic import write_atomic
from gcsplan.units import FloatArray
from gcsplan.wind import Wind

__all__ = ["WIND_PARM_FILE", "goal_pass_time_s", "wind_parm_text", "write_wind_parm"]

WIND_PARM_FILE = "sitl_wind.parm"


def wind_parm_text(wind: Wind) -> str:
    """The extra defaults of a steady wind (no turbulence).

    >>> print(wind_parm_text(Wind(10.0, 135.0)), end="")
    SIM_WIND_SPD 10
    SIM_WIND_DIR 135
    SIM_WIND_TURB 0
    """
    return f"SIM_WIND_SPD {wind.speed_m_s:g}\nSIM_WIND_DIR {wind.from_deg:g}\nSIM_WIND_TURB 0\n"


def write_wind_parm(folder: Path, wind: Wind) -> Path:
    """Write :func:`wind_parm_text` to ``folder/sitl_wind.parm`` (atomically) and return its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / WIND_PARM_FILE
    write_atomic(path, wind_parm_text(wind))
    return path.resolve()


def goal_pass_time_s(xy_m: FloatArray, t_s: FloatArray, start_xy_m: tuple[float, float],
                     goal_xy_m: tuple[float, float]) -> float:
    """Time from the closest approach to ``start_xy_m`` to the later closest approach to ``goal_xy_m`` (NaN: none)."""
    if xy_m.shape[0] < 2:
        return math.nan
    d_start = np.hypot(xy_m[:, 0] - start_xy_m[0], xy_m[:, 1] - start_xy_m[1])
    i0 = int(np.argmin(d_start))
    d_goal = np.hypot(xy_m[i0:, 0] - goal_xy_m[0], xy_m[i0:, 1] - goal_xy_m[1])
    i1 = i0 + int(np.argmin(d_goal))
    return float(t_s[i1] - t_s[i0])
