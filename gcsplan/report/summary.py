"""The summary tables the command line prints: a plan's rows and a two-column table on stdout."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from gcsplan.units import KM_THRESHOLD_M, format_length_m

if TYPE_CHECKING:  # the command line imports this module before it knows whether it will plan
    from gcsplan.result import PlanResult


def fmt_length(value_m: float, scale_m: float) -> str:
    """A length in km when the aircraft's scale is large, else in metres (``inf m`` when there is none)."""
    if math.isfinite(value_m):
        return format_length_m(value_m, scale_m)
    return f"{value_m} {'km' if scale_m >= KM_THRESHOLD_M else 'm'}"


def plan_summary(result: PlanResult) -> list[tuple[str, str]]:
    """Rows of the compact plan summary."""
    m = result.metrics
    r = result.mission.aircraft.min_turn_radius_m
    rows: list[tuple[str, str]] = []
    verified = " (verified)" if result.solved else ""
    rows.append(("status", f"{result.status.value}{verified}"))
    if not result.solved:
        rows.append(("reason", result.failure_reason))
    if m.path is not None and m.clearances is not None:
        rows.append((
            "length",
            f"{fmt_length(m.path.length_m, r)} (straight line {fmt_length(m.search.straight_line_m, r)}, "
            f"ratio {m.path.length_over_straight:.4f})",
        ))
        if m.wind is not None:
            from gcsplan.report.wind_section import wind_summary
            from gcsplan.units import length_scale

            rows.append(("wind", wind_summary(m, length_scale(r, metre_digits=2), r) or ""))
        c = m.clearances
        rows.append((
            "min clearance",
            f"{fmt_length(c.min_clearance_m, r)} to {c.min_clearance_zone} at "
            f"{fmt_length(c.min_clearance_at_m, r)} along track "
            f"(margin {fmt_length(result.mission.safety_margin_m, r)})",
        ))
        near = [
            f"{k} {v}" for k, v in c.zone_pass_side.items()
            if c.zone_min_clearance_m[k] < 3.0 * r + result.mission.safety_margin_m
        ]
        if near:
            rows.append(("route", "passes " + ", ".join(near)))
    s = m.search
    rows.append(("search",
                 f"{s.expanded_nodes} expanded, {s.generated_nodes} generated, OPEN {s.open_size_at_end} at end"))
    total_s = m.timings.total_time_s if m.timings is not None else float("nan")
    rows.append(("time", f"planning {s.planning_time_s * 1e3:.1f} ms, total {total_s * 1e3:.1f} ms"))
    if result.mission.survey_route is not None:
        rows += survey_rows(result)
    return rows


def survey_rows(result: PlanResult) -> list[tuple[str, str]]:
    """Rows of a repaired survey: the lines and their order, the orders compared, the turn-around share."""
    from gcsplan.export.trajectory_json import survey_document

    doc = survey_document(result)
    r = result.mission.aircraft.min_turn_radius_m

    def signed(n: int) -> str:
        return f"{abs(n)}{'r' if n < 0 else ''}"

    order = " ".join(signed(-ln["number"] if ln["reversed"] else ln["number"]) for ln in doc["lines"])
    rows = [("survey", f"{doc['where']}: {doc['n_lines']} camera line(s) kept, flown in the order {order} "
                       f"({doc['order_method']}; r: reversed), lead-in {fmt_length(doc['lead_in_m'], r)}, "
                       f"lead-out {fmt_length(doc['lead_out_m'], r)}")]
    lengths = ", ".join(f"{o['name']} {fmt_length(o['length_m'], r) if o['length_m'] is not None else 'n/a'}"
                        for o in doc["orders"])
    rows.append(("survey orders", f"{lengths} (lines and turns at R, zones not counted)"))
    rows.extend(("survey lead", text) for text in doc.get("shortened_leads", ()))
    if "survey_length_m" in doc:
        share = doc["turnaround_share"]
        rows.append(("survey route", f"{fmt_length(doc['survey_length_m'], r)} from the first lead-in to the last "
                                     f"lead-out, {fmt_length(doc['camera_length_m'], r)} on camera lines; "
                                     f"turn-around share {100 * share:.1f} % of the survey's length and time"
                     if share is not None else "n/a"))
    return rows


def print_rows(title: str, rows: Sequence[tuple[str, str]]) -> None:
    """A two-column table on stdout."""
    print(title)
    width = max((len(k) for k, _ in rows), default=0)
    for k, v in rows:
        print(f"  {k.ljust(width)}  {v}")
