"""The report's landing section: the runway, the approach, the go-around and the altitude profile (docs/landing.md).

It reads the ``landing`` block of ``trajectory.json`` (:meth:`gcsplan.mavlink.landing.LandingPlan.as_json`) and,
when the block holds it, its ``as_flown`` part (:meth:`gcsplan.asflown.landing_flight.LandingFlightReport.as_json`: the
alignment at the FAF or spiral exit, the glide start and the touchdown).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def landing_section(doc: Mapping[str, Any]) -> list[str]:
    """The ``## Landing`` lines of ``report.md`` for a document with a ``landing`` block (else none)."""
    ld = doc.get("landing")
    if not ld:
        return []
    td = ld["touchdown"]
    rows = [
        ("touchdown", f"{td['lat_deg']:.7f}, {td['lon_deg']:.7f} at {td['alt_m']:.1f} m (relative to home), "
                      f"landing heading {ld['heading_deg']:g} deg"),
        ("final approach", f"{ld['approach_length_m']:.0f} m from the final-approach fix (settling "
                           f"{ld['settle_length_m']:.0f} m at {ld['approach_alt_m']:.1f} m, then the glide at "
                           f"{ld['glide_slope_deg']:g} deg)"),
        ("go-around", f"straight climb to {ld['abort_alt_m']:.0f} m, then the turn back to the FAF (either way)"),
        ("descent", f"starts {ld['descent_start_m']:.0f} m along the path"
                    + (f"; spiral of {ld['spiral_turns']:.2f} turns at the FAF" if ld["spiral_turns"] > 0 else "")),
        ("steepest climb / sink", f"{ld['max_climb_rate_m_s']:.2f} / {ld['max_sink_rate_m_s']:.2f} m/s"),
        ("min clearance", f"approach {ld['approach_min_clearance_m']:.1f} m, go-around "
                          f"{ld['go_around_min_clearance_m']:.1f} m, re-entry {ld['reentry_min_clearance_m']:.1f} m"),
        ("verified", "yes" if ld["ok"] else "NO: " + "; ".join(ld["problems"])),
    ]
    flown = ld.get("as_flown")  # the approach as the simulated vehicle flies it (LandingFlightReport.as_json)
    if flown:
        rows += [(f"as flown at the {a['at']}", f"{a['cross_track_m']:+.2f} m across the centre line (+ right), "
                                               f"heading {a['heading_error_deg']:+.1f} deg off")
                 for a in flown["alignment"]]
        state = "aligned" if flown["aligned"] else "NOT aligned"
        rows.append(("as flown", f"{state} by the glide start"
                     + (f", spiral {flown['spiral_turns']:.2f} turns" if flown["spiral_turns"] > 0 else "")
                     + (f", min clearance from DO_LAND_START {flown['min_clearance_m']:.1f} m "
                        f"({flown['min_clearance_zone']})" if flown["min_clearance_zone"] else "")
                     + ("" if flown["touched_down"] else ", did not reach the touchdown")))
    lines = ["", "## Landing", "", "| quantity | value |", "|---|---|"]
    lines += [f"| {q} | {v} |" for q, v in rows]
    lines += ["", "| at | along path (m) | altitude (m) |", "|---|---|---|"]
    lines += [f"| {p['at']} | {p['s_m']:.0f} | {p['alt_m']:.1f} |" for p in ld["altitude_profile"]]
    return lines
