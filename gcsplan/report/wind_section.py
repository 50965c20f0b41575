"""The wind of a plan in the outputs: the summary row and the report's ``## Wind`` section.

Both read only the typed metrics (:class:`gcsplan.metrics.WindMeasures`, made by :mod:`gcsplan.wind_plan`)
and are empty for a mission without wind.
"""

from __future__ import annotations

import math

from gcsplan.metrics import PlanMetrics, WindMeasures
from gcsplan.result import PlanResult
from gcsplan.units import LengthScale, yaw_rad_to_heading_deg


def _seconds(t: float) -> str:
    return f"{t:.1f} s" if math.isfinite(t) else "n/a"


def _ratio(wind: WindMeasures) -> float:
    r = wind.in_flight.wind_curvature_ratio_max if wind.in_flight is not None else None
    return math.nan if r is None else float(r)


def wind_summary(metrics: PlanMetrics, scale: LengthScale, min_turn_radius_m: float) -> str | None:
    """The ``wind`` row of the plan summary, or None without wind."""
    w = metrics.wind
    if w is None:
        return None
    text = f"{w.wind_speed_m_s:g} m/s from {w.wind_from_deg:g}° (true)"
    if metrics.path is not None and w.in_flight is not None:
        text += (f"; flight time {_seconds(metrics.path.flight_time_s)} in the wind "
                 f"(still air {_seconds(w.in_flight.still_air_flight_time_s)})")
    text += f"; planned at R_g {scale.fmt(w.planning_radius_m)} (R_min {scale.fmt(min_turn_radius_m)})"
    ratio = _ratio(w)
    if math.isfinite(ratio):
        text += f"; curvature <= {ratio:.3f} of what it can fly in this wind"
    return text


def wind_section(result: PlanResult, scale: LengthScale) -> list[str]:
    """The ``## Wind`` section of ``report.md`` (empty without wind)."""
    metrics = result.metrics
    wm = metrics.wind
    if wm is None:
        return []
    ac = result.mission.aircraft
    w, va, r = wm.wind_speed_m_s, ac.cruise_speed_m_s, ac.min_turn_radius_m
    we, wn = wm.wind_east_m_s, wm.wind_north_m_s
    towards = yaw_rad_to_heading_deg(math.atan2(wn, we)) if w > 0 else 0.0
    lines = ["", "## Wind", "",
             f"- **Wind {w:g} m/s from {wm.wind_from_deg:g}°** (true north, the direction it blows "
             f"from), steady and uniform. In the local plane the air moves towards grid {towards:.1f}° "
             f"(east {we:.2f} m/s, north {wn:.2f} m/s).",
             ]
    rg = wm.planning_radius_m
    if w > 0:
        lines.append(
            f"- **Planned with the conservative ground radius** R_g = R_min ((V + W) / V)² = {scale.fmt(r)} × "
            f"(({va:g} + {w:g}) / {va:g})² = {scale.fmt(rg)}: the ground turn the aircraft can fly at its still-air "
            "bank limit at every ground course, the tightest being with a tailwind. The search, the Dubins "
            "connection and every planner default that scales with the radius use R_g (settings given in the "
            "mission's `planner:` block stay as given).")
    else:
        lines.append(f"- Calm: planned exactly as in still air, at R_min {scale.fmt(r)}.")
    if metrics.path is not None and wm.in_flight is not None:
        t, t0 = metrics.path.flight_time_s, wm.in_flight.still_air_flight_time_s
        lines.append(
            f"- **Flight time in this wind {_seconds(t)}** over the ground (∫ ds / V_g along the trajectory, "
            f"V_g the wind-triangle ground speed at each course), against {_seconds(t0)} in still air at "
            f"{va:g} m/s (×{t / t0:.3f}); length {scale.fmt(metrics.path.length_m)}.")
    ratio = _ratio(wm)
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
