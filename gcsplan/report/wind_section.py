"""The wind of a plan in the outputs: the summary row and the report's ``## Wind`` section.

Both read only the metrics (:mod:`gcsplan.wind_plan`) and are empty for a mission without wind.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from gcsplan.result import PlanResult
from gcsplan.units import LengthScale, yaw_rad_to_heading_deg


def _f(metrics: Mapping[str, Any], key: str) -> float:
    v = metrics.get(key)
    return float(v) if isinstance(v, int | float) else math.nan


def _seconds(t: float) -> str:
    return f"{t:.1f} s" if math.isfinite(t) else "n/a"


def wind_summary(metrics: Mapping[str, Any], scale: LengthScale, min_turn_radius_m: float) -> str | None:
    """The ``wind`` row of the plan summary, or None without wind."""
    if "wind_speed_m_s" not in metrics:
        return None
    text = f"{_f(metrics, 'wind_speed_m_s'):g} m/s from {_f(metrics, 'wind_from_deg'):g}° (true)"
    if "flight_time_s" in metrics and "still_air_flight_time_s" in metrics:
        text += (f"; flight time {_seconds(_f(metrics, 'flight_time_s'))} in the wind "
                 f"(still air {_seconds(_f(metrics, 'still_air_flight_time_s'))})")
    text += f"; planned at R_g {scale.fmt(_f(metrics, 'planning_radius_m'))} (R_min {scale.fmt(min_turn_radius_m)})"
    ratio = _f(metrics, "wind_curvature_ratio_max")
    if math.isfinite(ratio):
        text += f"; curvature <= {ratio:.3f} of what it can fly in this wind"
    return text


def wind_section(result: PlanResult, metrics: Mapping[str, Any], scale: LengthScale) -> list[str]:
    """The ``## Wind`` section of ``report.md`` (empty without wind)."""
    if "wind_speed_m_s" not in metrics:
        return []
    ac = result.mission.aircraft
    w, va, r = _f(metrics, "wind_speed_m_s"), ac.cruise_speed_m_s, ac.min_turn_radius_m
    we, wn = _f(metrics, "wind_east_m_s"), _f(metrics, "wind_north_m_s")
    towards = yaw_rad_to_heading_deg(math.atan2(wn, we)) if w > 0 else 0.0
    lines = ["", "## Wind", "",
             f"- **Wind {w:g} m/s from {_f(metrics, 'wind_from_deg'):g}°** (true north, the direction it blows "
             f"from), steady and uniform. In the local plane the air moves towards grid {towards:.1f}° "
             f"(east {we:.2f} m/s, north {wn:.2f} m/s).",
             ]
    rg = _f(metrics, "planning_radius_m")
    if w > 0:
        lines.append(
            f"- **Planned with the conservative ground radius** R_g = R_min ((V + W) / V)² = {scale.fmt(r)} × "
            f"(({va:g} + {w:g}) / {va:g})² = {scale.fmt(rg)}: the ground turn the aircraft can fly at its still-air "
            "bank limit at every ground course, the tightest being with a tailwind. The search, the Dubins "
            "connection and every planner default that scales with the radius use R_g (settings given in the "
            "mission's `planner:` block stay as given).")
    else:
        lines.append(f"- Calm: planned exactly as in still air, at R_min {scale.fmt(r)}.")
    if "flight_time_s" in metrics:
        t, t0 = _f(metrics, "flight_time_s"), _f(metrics, "still_air_flight_time_s")
        lines.append(
            f"- **Flight time in this wind {_seconds(t)}** over the ground (∫ ds / V_g along the trajectory, "
            f"V_g the wind-triangle ground speed at each course), against {_seconds(t0)} in still air at "
            f"{va:g} m/s (×{t / t0:.3f}); length {scale.fmt(_f(metrics, 'length_m'))}.")
    ratio = _f(metrics, "wind_curvature_ratio_max")
    if math.isfinite(ratio):
        verdict = "flyable" if ratio <= 1.0 + 1e-9 else "**not flyable**: the plan fails verification"
        lines.append(
            f"- **Verifier, in this wind**: the largest ground-track curvature is {ratio:.4f} × what the aircraft "
            f"can fly at that ground course (κ_max(χ) = (V / R_min) √(V² − w_c²) / V_g², checked exactly on every "
            f"arc): {verdict}.")
    if w > 0:
        lines.append(
            "- **As flown, in this wind**: the as-flown simulation of the exported mission (its margin check and the "
            "pre-compensation of the waypoints) flies the calibrated ArduPlane tracking model in this wind (ground "
            "velocity = air velocity + wind), and `gcsplan fly` flies ArduPlane SITL in it (SIM_WIND_SPD / "
            "SIM_WIND_DIR, no turbulence).")
    return lines
