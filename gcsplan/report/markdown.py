"""The human-readable ``report.md`` of a plan: mission inputs, metrics, warnings and figures.

Every number in the metrics table comes from the ``metrics`` block of the same
``trajectory.json`` document (:func:`gcsplan.export.trajectory_json.trajectory_document`), so the report and the
data file cannot disagree: each row shows the value in readable units *and* the exact JSON value
under its key. A failed plan gets a report that says why it failed.

This module does not import matplotlib; :mod:`gcsplan.report.figures` draws the images it embeds.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from gcsplan.export.atomic import write_atomic
from gcsplan.export.trajectory_json import trajectory_document
from gcsplan.report.route_section import ROUTE_METRICS, route_section, zone_files_section
from gcsplan.report.wind_section import wind_section
from gcsplan.result import PlanResult
from gcsplan.units import LengthScale, length_scale

__all__ = [
    "FIGURE_CAPTIONS",
    "LengthScale",
    "format_value",
    "label_for",
    "length_scale",
    "render_report",
    "write_report",
]

#: captions of the figures drawn by :mod:`gcsplan.report.figures`, by file stem
FIGURE_CAPTIONS: dict[str, str] = {
    "fig1_trajectory_local": "Figure 1: trajectory in the local east/north frame",
    "fig2_trajectory_geographic": "Figure 2: trajectory in longitude/latitude",
    "fig3_clearance": "Figure 3: clearance to the nearest zone along the track, and per zone",
    "fig4_heading_curvature": "Figure 4: heading and normalised curvature along the track",
    "fig5_search": "Figure 5: the A* search (expanded nodes, costs and OPEN size)",
}


# --- value formatting -------------------------------------------------------------------------

#: readable labels of the trajectory.json metrics, in table order
_METRIC_LABELS: tuple[tuple[str, str], ...] = (
    ("length_m", "trajectory length (exact)"),
    ("exported_length_m", "exported mission length (waypoints, as-flown safe)"),
    ("asflown_length_m", "simulated as-flown length (calibrated ArduPlane model)"),
    ("exported_path_length_m", "length of the re-planned path the exported mission follows"),
    ("polyline_length_m", "polyline length of the output samples (Eq. 27)"),
    ("straight_line_m", "straight line start to goal"),
    ("length_over_straight", "length / straight line"),
    ("flight_time_s", "flight time at cruise speed (over the ground in the wind, when one is given)"),
    ("search_length_m", "length of the A* primitive chain"),
    ("dubins_length_m", "length of the Dubins connection"),
    ("dubins_word", "Dubins word"),
    ("n_primitives", "motion primitives in the path"),
    ("min_clearance_m", "minimum clearance (continuous, exact)"),
    ("min_clearance_zone", "zone of the minimum clearance"),
    ("min_clearance_at_m", "minimum clearance at, along track"),
    ("max_abs_curvature_1pm", "maximum |curvature|"),
    ("max_curvature_ratio", "maximum |curvature| × R_min"),
    ("zone_min_clearance_m", "minimum clearance to zone"),
    ("zone_min_clearance_at_m", "minimum clearance to zone at, along track"),
    ("zone_pass_side", "zone passed on the side"),
    ("goal_position_error_m", "goal position error"),
    ("goal_yaw_error_rad", "goal heading error"),
    ("verified", "verified by the independent checker"),
    ("expanded_nodes", "expanded nodes"),
    ("generated_nodes", "generated nodes"),
    ("open_size_at_end", "OPEN size at the end"),
    ("planning_time_s", "planning time (search)"),
    ("verify_time_s", "verification time"),
    ("total_time_s", "total time"),
)

def _split_words(key: str) -> str:
    return key.replace("_", " ")


def _label_for(key: str) -> tuple[str, str]:
    """A readable label and the unit suffix of a metric key."""
    for suffix in ("_m_s", "_1pm", "_rad", "_deg", "_m", "_s"):
        if key.endswith(suffix):
            return _split_words(key[: -len(suffix)]), suffix
    return _split_words(key), ""


def label_for(key: str) -> str:
    """A readable label for a metric key: the words without the unit suffix.

    >>> label_for("as_flown_min_clearance_m")
    'as flown min clearance'
    """
    return dict(_METRIC_LABELS).get(key) or _label_for(key)[0]


def _fmt_seconds(t: float) -> str:
    if t < 1.0:
        return f"{t * 1e3:.1f} ms"
    if t < 120.0:
        return f"{t:.3f} s"
    minutes, sec = divmod(t, 60.0)
    return f"{t:.1f} s ({int(minutes)} min {sec:.0f} s)"


def format_value(key: str, value: object, scale: LengthScale) -> str:
    """A metric value as readable text, chosen by the unit suffix of its ``key``.

    Lengths (``_m``) use ``scale``; ``_s`` is shown in ms, s or min; ``_rad`` also in degrees;
    ``_m_s`` in m/s; counts get thousands separators. Mappings are shown as ``name: value`` lists.

    Examples
    --------
    >>> format_value("min_clearance_m", 5055.6, length_scale(90_000.0))
    '5.056 km'
    >>> format_value("items", 1234, length_scale(150.0))
    '1,234'
    """
    if value is None:
        return "n/a"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}: {format_value(key, v, scale)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return ", ".join(format_value(key, v, scale) for v in value)
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "n/a"
        _, suffix = _label_for(key)
        if suffix == "_m":
            return scale.fmt(value)
        if suffix == "_s":
            return _fmt_seconds(value)
        if suffix == "_m_s":
            return f"{value:.2f} m/s"
        if suffix == "_rad":
            return f"{value:.3g} rad ({math.degrees(value):.3g}°)"
        if suffix == "_deg":
            return f"{value:.3f}°"
        if suffix == "_1pm":
            return f"{value:.4g} 1/m"
        if key.endswith("ratio") or key.startswith("length_over"):
            return f"{value:.4f}"
        return f"{value:.6g}"
    return str(value)


def _plain(value: object) -> object:
    """JSON-able copy: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    item = getattr(value, "tolist", None)  # numpy scalar or array
    if callable(item):
        return _plain(item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _json_text(value: object) -> str:
    """The value exactly as trajectory.json spells it."""
    return json.dumps(_plain(value), sort_keys=True, allow_nan=False, ensure_ascii=False)


#: planner settings whose default is proportional to the minimum turn radius (the paper's section 4.1 proportions)
_SCALED = frozenset({"primitive_length_m", "cell_m", "collision_step_m", "output_step_m", "connect_distance_m",
                     "region_margin_m"})


def _setting_text(name: str, value: object) -> str:
    """A planner setting with its unit, e.g. ``12000 m``."""
    if isinstance(value, tuple | list):
        return ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    _, suffix = _label_for(name)
    unit = {"_m": " m", "_s": " s", "_m_s": " m/s", "_rad": " rad", "_deg": " deg"}.get(suffix, "")
    return f"{value:g}{unit}"


def _cell(text: str) -> str:
    """Escape a Markdown table cell."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out


# --- report sections --------------------------------------------------------------------------


def _mission_section(result: PlanResult, scale: LengthScale) -> list[str]:
    m = result.mission
    ref = "true north" if m.heading_reference == "true" else "grid north of the local plane"
    lines = ["## Mission", ""]
    if m.description:
        lines += [m.description, ""]
    rows = [
        ["mission file", f"`{m.source}`"],
        ["start (A)", f"{m.start.lat_deg:.6f}° N, {m.start.lon_deg:.6f}° E, heading {m.start.heading_deg:g}°"],
        ["goal (B)", f"{m.goal.lat_deg:.6f}° N, {m.goal.lon_deg:.6f}° E, heading {m.goal.heading_deg:g}°"],
        ["heading reference", f"`{m.heading_reference}` (compass degrees, clockwise from {ref})"],
        ["altitude", f"{m.altitude_m:,.6g} m"],
        ["minimum turn radius R_min", scale.fmt(m.aircraft.min_turn_radius_m)],
        ["cruise speed", f"{m.aircraft.cruise_speed_m_s:g} m/s"],
        ["safety margin", scale.fmt(m.safety_margin_m)],
        ["Earth radius (sphere)", f"{m.earth_radius_m:,.0f} m"],
        ["local frame", f"azimuthal equidistant centred on A ({result.frame.origin_lat_deg:.6f}° N, "
                        f"{result.frame.origin_lon_deg:.6f}° E)"],
    ]
    lines += _table(["input", "value"], rows)
    lines += ["", f"No-fly zones ({len(m.zones)}):", ""]
    zrows = [
        [z.name, f"{z.lat_deg:.6f}", f"{z.lon_deg:.6f}", scale.fmt(z.radius_m),
         f"{scale.to_unit(pz.x_m):.{scale.digits}f}, {scale.to_unit(pz.y_m):.{scale.digits}f}"]
        for z, pz in zip(m.zones, result.problem.zones, strict=True)
    ]
    lines += _table(["zone", "lat (deg)", "lon (deg)", "radius", f"centre east, north ({scale.unit})"], zrows)
    if m.polygons:
        lines += ["", f"Polygonal no-fly zones ({len(m.polygons)}; edges straight in the local plane):", ""]
        prows = []
        for poly in m.polygons:
            verts = "; ".join(f"{lat:.6f}, {lon:.6f}" for lat, lon in poly.vertices_deg)
            prows.append([poly.name, str(len(poly.vertices_deg)), verts])
        lines += _table(["zone", "vertices", "vertices (lat, lon deg)"], prows)
    overrides = dict(m.planner_overrides)
    c = result.config
    prow = [
        [f"`{name}`", _setting_text(name, getattr(c, name)),
         "mission file" if name in overrides else "default (scaled to R_min)" if name in _SCALED else "default"]
        for name in c.__dataclass_fields__
    ]
    lines += ["", "Planner settings (`planner:` block of the mission file):", ""]
    lines += _table(["setting", "value", "from"], prow)
    return lines


def _status_section(result: PlanResult, metrics: Mapping[str, Any], scale: LengthScale) -> list[str]:
    if result.solved:
        lines = [f"**Status: `{result.status.value}`**: a trajectory was found and the independent "
                 "verifier accepted it.", ""]
        if "length_m" in metrics:
            margin = result.mission.safety_margin_m
            if metrics.get("min_clearance_zone"):
                clearance = (f"minimum clearance {scale.fmt_vs(metrics['min_clearance_m'], margin)} to "
                             f"{metrics['min_clearance_zone']} at {scale.fmt(metrics['min_clearance_at_m'])} "
                             f"along track (margin {scale.fmt(margin)})")
            else:
                clearance = "no no-fly zones"
            ratio = format_value("length_over_straight", metrics.get("length_over_straight"), scale)
            lines += [
                f"Length {scale.fmt(metrics['length_m'])} against a straight line of "
                f"{scale.fmt(metrics['straight_line_m'])} (ratio {ratio}); "
                f"{clearance}; {metrics['expanded_nodes']:,} nodes expanded.",
                "",
            ]
        return lines
    lines = [
        f"**Status: `{result.status.value}`: no trajectory.**",
        "",
        "## Why it failed",
        "",
        result.failure_reason or "(no reason given)",
        "",
    ]
    if result.verification is not None and result.verification.problems:
        lines += ["Verifier findings:", ""] + [f"- {p}" for p in result.verification.problems] + [""]
    return lines


def _metrics_rows(metrics: Mapping[str, Any], scale: LengthScale, *, skip: Sequence[str] = ()
                  ) -> list[list[str]]:
    """Rows ``[quantity, value, `key`, exact JSON]``; known keys first, then any other key in order."""
    known = dict(_METRIC_LABELS)
    order = [k for k, _ in _METRIC_LABELS if k in metrics]
    order += sorted(k for k in metrics if k not in known)
    rows: list[list[str]] = []
    for key in order:
        if key in skip:
            continue
        value = metrics[key]
        label = known.get(key) or _label_for(key)[0]
        if isinstance(value, Mapping):
            for sub, v in value.items():
                rows.append([f"{label}: {sub}", format_value(key, v, scale), f"`{key}.{sub}`", _json_text(v)])
            continue
        rows.append([label, format_value(key, value, scale), f"`{key}`", _json_text(value)])
    return rows


def _zone_section(metrics: Mapping[str, Any], result: PlanResult, scale: LengthScale) -> list[str]:
    clr = metrics.get("zone_min_clearance_m")
    if not isinstance(clr, Mapping) or not clr:
        return []
    at = metrics.get("zone_min_clearance_at_m") or {}
    side = metrics.get("zone_pass_side") or {}
    margin = result.mission.safety_margin_m
    rows = []
    for name, v in clr.items():
        ok = isinstance(v, float | int) and v > margin
        rows.append([
            name,
            scale.fmt_vs(float(v), margin) if isinstance(v, float | int) else "n/a",
            format_value("zone_min_clearance_at_m", at.get(name), scale),
            str(side.get(name, "")),
            "ok" if ok else "**below margin**",
        ])
    return [
        "",
        f"Clearance per zone (margin {scale.fmt(margin)}; exact JSON values under "
        "`zone_min_clearance_m.<zone>` in the table above):",
        "",
        *_table(["zone", "minimum clearance", "at (along track)", "passed on the", "vs margin"], rows),
    ]


def _figures_section(figures: Sequence[Path], outdir: Path) -> list[str]:
    if not figures:
        return []
    lines = ["", "## Figures", ""]
    for p in figures:
        rel = Path(os.path.relpath(Path(p).resolve(), Path(outdir).resolve())).as_posix()
        caption = FIGURE_CAPTIONS.get(Path(p).stem, Path(p).stem.replace("_", " "))
        lines += [f"### {caption}", "", f"![{caption}]({rel})", ""]
    return lines


def _survey_section(sv: Mapping[str, Any], scale: LengthScale) -> list[str]:
    """The survey's lines in the flown order and the orders compared (``trajectory.json`` ``survey``)."""
    out = ["", "## Survey", "",
           f"{sv['where']} ({sv['kind']}): {sv['n_lines']} camera line(s), all kept, ordered {sv['order_method']}ly "
           f"for R; lead-in {scale.fmt(sv['lead_in_m'])} (cross-track at the line start below "
           f"{scale.fmt(sv['settle_tolerance_m'])}), lead-out {scale.fmt(sv['lead_out_m'])}. See docs/survey.md.", ""]
    out += _table(["order", "line", "direction", "heading", "length", "trigger distance", "start", "end"],
                  [[str(ln["order"]), str(ln["number"]), "reversed" if ln["reversed"] else "as stored",
                    f"{ln['heading_deg']:.1f} deg", scale.fmt(ln["length_m"]), f"{ln['trigger_distance_m']:g} m",
                    f"{ln['start_lat_deg']:.7f}, {ln['start_lon_deg']:.7f}",
                    f"{ln['end_lat_deg']:.7f}, {ln['end_lon_deg']:.7f}"] for ln in sv["lines"]])
    out += ["", f"Orders compared (one measure: {sv['qgc_measure']} for `qgc`; the others with gcsplan's "
                "lead-ins and lead-outs, Dubins turns at R between lines; zones not counted):", ""]
    out += _table(["order", "lines (- reversed)", "length"],
                  [[o["name"], " ".join(str(n) for n in o["lines"]),
                    scale.fmt(o["length_m"]) if o["length_m"] is not None else "n/a"] for o in sv["orders"]])
    if "survey_length_m" in sv:
        share = sv["turnaround_share"]
        out += ["", f"Planned: route {scale.fmt(sv['route_length_m'])}, survey {scale.fmt(sv['survey_length_m'])} "
                    f"(first lead-in start to last lead-out end), of which {scale.fmt(sv['camera_length_m'])} on "
                    f"camera lines; turn-around share "
                    + (f"{100 * share:.1f} %" if share is not None else "n/a")
                    + " of the survey's length and time (constant cruise speed)."]
    return out


def render_report(
    result: PlanResult,
    outdir: Path,
    *,
    figures: Sequence[Path] = (),
    extra_metrics: Mapping[str, object] | None = None,
    warnings: Sequence[str] = (),
    document: Mapping[str, Any] | None = None,
) -> str:
    """The Markdown text of ``report.md`` (see :func:`write_report`)."""
    doc = document if document is not None else trajectory_document(result)
    metrics: Mapping[str, Any] = doc["metrics"]
    scale = length_scale(result.mission.aircraft.min_turn_radius_m)
    lines = [f"# gcsplan report: {result.mission.name}", ""]
    lines += _status_section(result, metrics, scale)
    lines += _mission_section(result, scale)
    lines += ["", "## Metrics", "",
              "Values in readable units; the last column is the exact value under that key in the "
              "`metrics` block of `trajectory.json`.", ""]
    lines += _table(["quantity", "value", "key", "trajectory.json"],
                    _metrics_rows(metrics, scale, skip=ROUTE_METRICS))
    lines += _zone_section(metrics, result, scale)
    lines += wind_section(result, scale)
    lines += route_section(result, metrics, scale) + zone_files_section(result)
    if "survey" in doc:
        lines += _survey_section(doc["survey"], scale)
    if "landing" in doc:
        from gcsplan.report.landing_section import landing_section

        lines += landing_section(doc)
    if extra_metrics:
        clean = {str(k): _plain(v) for k, v in extra_metrics.items()}
        lines += ["", "## Export and as-flown check", ""]
        lines += _table(["quantity", "value", "key", "exact"], _metrics_rows(clean, scale))
    lines += ["", "## Warnings", ""]
    lines += [f"- {w}" for w in warnings] if warnings else ["None."]
    lines += _figures_section(figures, outdir)
    return "\n".join(lines).rstrip("\n") + "\n"


def write_report(
    result: PlanResult,
    outdir: Path,
    *,
    figures: Sequence[Path],
    extra_metrics: Mapping[str, object] | None = None,
    warnings: Sequence[str] = (),
    document: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``outdir/report.md`` for a plan (solved or failed) and return its path.

    Parameters
    ----------
    result : PlanResult
        The plan to describe.
    outdir : Path
        The output folder; figures are linked relative to it.
    figures : sequence of Path
        PNG files to embed (usually what :func:`gcsplan.report.figures.draw_figures` returned).
    extra_metrics : mapping, optional
        More metrics (export item counts, as-flown clearances, ...). Keys follow the unit-suffix
        convention (``_m``, ``_s``, ...), which picks the display format; values are numbers,
        strings, booleans or mappings of those.
    warnings : sequence of str
        Notes for the user, listed under "Warnings".
    document : mapping, optional
        The ``trajectory.json`` document already written for ``result``; when omitted it is
        rebuilt with :func:`gcsplan.export.trajectory_json.trajectory_document`. Its ``metrics`` block is the
        single source of every number in the metrics table.

    Returns
    -------
    Path
        ``outdir / "report.md"``.

    Raises
    ------
    ExportError
        When the file cannot be written.
    """
    text = render_report(result, outdir, figures=figures, extra_metrics=extra_metrics, warnings=warnings,
                         document=document)
    path = Path(outdir) / "report.md"
    write_atomic(path, text)
    return path
