"""Report sections for routes and zone files: the legs of a route with via points, the zone files read.

:func:`route_section` lists each leg (from, to, length, straight line, minimum clearance, end heading,
how far from its point it ended); :func:`zone_files_section` the zone files with the zones taken,
the zones left out (and why) and the readers' notes. Both are empty for a mission without them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from gcsplan.result import PlanResult
from gcsplan.units import LengthScale

ROUTE_METRICS = ("route_legs",)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(c.replace("|", "\\|").replace("\n", " ") for c in row) + " |" for row in rows]
    return out


def route_section(result: PlanResult, metrics: Mapping[str, Any], scale: LengthScale) -> list[str]:
    """The ``## Route`` section: via points and one row per leg (``metrics.route_legs``)."""
    m = result.mission
    legs = metrics.get("route_legs")
    if not m.via or not isinstance(legs, list):
        return []
    lines = ["", "## Route", "",
             f"{len(m.via)} via point(s) between start and goal, {len(m.via) + 1} legs, each planned with the "
             "same search and verified, then joined (continuous position and heading) and verified again.", ""]
    vrows = [[f"via[{i}]", f"{v.lat_deg:.6f}", f"{v.lon_deg:.6f}",
              "chosen by the planner" if v.heading_deg is None else f"{v.heading_deg:g}°",
              "exactly" if v.pass_within_m == 0 else f"within {scale.fmt(v.pass_within_m)}"]
             for i, v in enumerate(m.via)]
    lines += _table(["point", "lat (deg)", "lon (deg)", "heading", "passed"], vrows)
    margin = m.safety_margin_m
    rows = []
    for leg in legs:
        ok = "length_m" in leg
        rows.append([
            str(leg["leg"]), f"{leg['from']} → {leg['to']}", str(leg["status"]),
            scale.fmt(leg["length_m"]) if ok else "n/a",
            scale.fmt(leg["straight_line_m"]),
            (f"{scale.fmt_vs(leg['min_clearance_m'], margin)} ({leg['min_clearance_zone']})"
             if ok and leg.get("min_clearance_zone") else "n/a" if not ok else "no zones"),
            f"{leg['end_heading_deg']:.2f}°" if ok else "n/a",
            scale.fmt(leg["end_offset_m"]) if ok else "n/a",
            str(leg["searches"]),
        ])
    lines += ["", f"Legs (margin {scale.fmt(margin)}; exact values under `route_legs` in `trajectory.json`):", ""]
    lines += _table(["leg", "from → to", "status", "length", "straight line", "minimum clearance",
                     f"heading at the end ({m.heading_reference})", "ended from its point", "searches"], rows)
    return lines


def zone_files_section(result: PlanResult) -> list[str]:
    """The ``## Zone files`` section: each file, the zones taken, left out (with the reason) and notes."""
    files = result.mission.zone_files
    if not files:
        return []
    lines = ["", "## Zone files", ""]
    band = result.mission.zone_band_m
    if band is not None:
        lines += [f"Zones with an altitude band are left out only when the band certainly misses the altitudes "
                  f"flown, {band[0]:,.6g} m to {band[1]:,.6g} m AMSL (home to cruise).", ""]
    rows = [[f"`{f.source}`", f.format.value, str(len(f.circles)), str(len(f.polygons)), str(len(f.left_out))]
            for f in files]
    lines += _table(["file", "format", "circles", "polygons", "left out"], rows)
    out = [[o.name, f"`{o.source}`", o.reason] for f in files for o in f.left_out]
    if out:
        lines += ["", "Zones left out:", "", *_table(["zone", "file", "why"], out)]
    notes = [n for f in files for n in f.notes]
    if notes:
        lines += ["", "Notes:", ""] + [f"- {n}" for n in notes]
    return lines
