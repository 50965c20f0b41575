"""The ``trajectory.json`` document (``gcsplan.trajectory/2``; docs/export.md).

Geometry is rounded to fixed precision (1e-6 m, 1e-12 rad, 1e-10 deg) so the same plan gives the
same bytes; measured times appear only in fields ending in ``_time_s``.

The search trace (``search.expanded``) is columnar since ``gcsplan.trajectory/2``: one array per
field (``x_m``, ``y_m``, ``yaw_rad``, ``g_m``, ``h_m``, ``f_m``, ``open_size``), element ``i`` of every
array describing the ``i``-th recorded expansion, each array written on one line
(:func:`dumps_trajectory_document`). Version 1 wrote one object per expansion, about 1.1 M JSON
values for a 32 000-node search. ``samples`` is written one compact object (sorted keys) per line: the
same JSON values as the indented form, encoded by json's C encoder (the indenting encoder is pure Python).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from itertools import repeat
from typing import Any

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.export.atomic import dumps_json
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.units import yaw_rad_to_heading_deg, yaw_rad_to_heading_deg_array

SCHEMA = "gcsplan.trajectory/2"
#: the largest number of expansion records written to trajectory.json (evenly strided beyond)
MAX_TRACE_RECORDS = 100_000
#: the columns of the search trace and their decimals (None: whole numbers)
TRACE_COLUMNS: dict[str, int | None] = {
    "x_m": 3, "y_m": 3, "yaw_rad": 9, "g_m": 3, "h_m": 3, "f_m": 3, "open_size": None,
}
#: stands in for the trace columns while the rest of the document is encoded (a NUL cannot occur in JSON text)
_COLUMN_MARK = "\x00trace-column:"


def _r(x: float, nd: int) -> float:
    v = round(float(x), nd)
    return 0.0 if v == 0.0 else v


def _rounded(values: Any, nd: int) -> list[float]:
    """``[_r(v, nd) for v in values]`` (Python's correctly rounded ``round``), without a call per value."""
    return [0.0 if v == 0.0 else v for v in map(round, np.asarray(values, dtype=np.float64).tolist(), repeat(nd))]


def _metric_value(key: str, value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _metric_value(key, v) for k, v in value.items()}
    if isinstance(value, float):
        if key.endswith("_time_s"):
            return _r(value, 6)
        return _r(value, 6) if math.isfinite(value) else None
    return value


def trajectory_document(result: PlanResult, vehicle: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``trajectory.json`` contents for a plan result (solved or failed).

    ``vehicle``: the exported mission's vehicle record
    (:meth:`gcsplan.asflown.vehicle_record.VehicleRecord.as_json`), the top-level ``vehicle`` object.
    """
    m = result.mission
    f = result.frame
    doc: dict[str, Any] = {
        "schema": SCHEMA,
        "mission": {
            "name": m.name,
            "source": m.source,
            "heading_reference": m.heading_reference,
            "start": {"lat_deg": m.start.lat_deg, "lon_deg": m.start.lon_deg, "heading_deg": m.start.heading_deg},
            "goal": {"lat_deg": m.goal.lat_deg, "lon_deg": m.goal.lon_deg, "heading_deg": m.goal.heading_deg},
            "altitude_m": m.altitude_m,
            "min_turn_radius_m": m.aircraft.min_turn_radius_m,
            "cruise_speed_m_s": m.aircraft.cruise_speed_m_s,
            "safety_margin_m": m.safety_margin_m,
            "no_fly_zones": [
                {"name": z.name, "lat_deg": z.lat_deg, "lon_deg": z.lon_deg, "radius_m": z.radius_m,
                 "x_m": _r(pz.x_m, 6), "y_m": _r(pz.y_m, 6)}
                for z, pz in zip(m.zones, result.problem.zones, strict=True)
            ],
            **({"no_fly_polygons": [
                {"name": p.name, "vertices_deg": [[a, b] for a, b in p.vertices_deg],
                 "vertices_m": [[_r(x, 6), _r(y, 6)] for x, y in pp.vertices_m]}
                for p, pp in zip(m.polygons, problem_polygons(result.problem), strict=True)
            ]} if m.polygons else {}),
            **({"via": [{"lat_deg": v.lat_deg, "lon_deg": v.lon_deg, "heading_deg": v.heading_deg,
                         "pass_within_m": v.pass_within_m} for v in m.via]} if m.via else {}),
            **({"zones_from": [{"source": z.source, "format": z.format.value, "zones": list(z.names),
                                "left_out": [{"name": o.name, "reason": o.reason} for o in z.left_out],
                                "notes": list(z.notes)} for z in m.zone_files]} if m.zone_files else {}),
        },
        "frame": {
            "projection": "aeqd",
            "origin_lat_deg": f.origin_lat_deg,
            "origin_lon_deg": f.origin_lon_deg,
            "earth_radius_m": f.earth_radius_m,
        },
        "headings": {
            "heading_deg": "compass degrees from true north, clockwise",
            "grid_heading_deg": "compass degrees from grid north of the local plane, clockwise",
            "yaw_rad": "local plane, radians from east, counter-clockwise",
        },
        "planner": {k: (list(v) if isinstance(v, tuple) else v) for k, v in _config_dict(result).items()},
        "problem": {
            "start": _pose_doc(result.problem.start),
            "goal": _pose_doc(result.problem.goal),
            "region_m": dict(zip(
                ("x_min_m", "x_max_m", "y_min_m", "y_max_m"),
                [_r(v, 6) for v in result.problem.region(result.config.region_margin_m).as_array()],
                strict=True,
            )),
        },
        "status": result.status.value,
        "failure_reason": result.failure_reason,
        "segments": [],
        "samples": [],
        "metrics": {k: _metric_value(k, v) for k, v in sorted(result.metrics.as_dict().items())},
        "search": _search_doc(result),
    }
    traj = result.trajectory
    if traj is not None:
        doc["segments"] = [
            {
                "source": s.source,
                "x_m": _r(s.start.x_m, 6),
                "y_m": _r(s.start.y_m, 6),
                "yaw_rad": _r(s.start.yaw_rad, 12),
                "curvature_1pm": _r(s.curvature_1pm, 15),
                "length_m": _r(s.length_m, 6),
            }
            for s in traj.segments
        ]
        smp = traj.sample(result.config.output_step_m)
        lat, lon = f.to_geodetic(smp[:, 1], smp[:, 2])
        true_h = f.grid_yaw_to_true_heading_deg_array(smp[:, 1], smp[:, 2], smp[:, 3])
        grid_h = yaw_rad_to_heading_deg_array(smp[:, 3])
        zx = np.array([z.x_m for z in result.problem.zones])
        zy = np.array([z.y_m for z in result.problem.zones])
        zr = np.array([z.radius_m for z in result.problem.zones])
        if len(zr):
            clr = (np.hypot(smp[:, 1, None] - zx[None, :], smp[:, 2, None] - zy[None, :]) - zr[None, :]).min(1)
        else:
            clr = np.full(smp.shape[0], math.inf)
        for poly in problem_polygons(result.problem):
            pclr = _poly.point_signed_distance(_poly.counter_clockwise(poly.array), smp[:, 1], smp[:, 2])
            clr = np.minimum(clr, pclr)
        clr_r = [(_r(c, 6) if math.isfinite(c) else None) for c in clr.tolist()]
        keys = ("s_m", "x_m", "y_m", "lat_deg", "lon_deg", "heading_deg", "grid_heading_deg", "curvature_1pm",
                "clearance_m")
        doc["samples"] = [
            dict(zip(keys, row, strict=True))
            for row in zip(
                _rounded(smp[:, 0], 6), _rounded(smp[:, 1], 6), _rounded(smp[:, 2], 6), _rounded(lat, 10),
                _rounded(lon, 10), [h % 360.0 for h in _rounded(true_h, 9)], [h % 360.0 for h in _rounded(grid_h, 9)],
                _rounded(smp[:, 4], 15), clr_r, strict=True,
            )
        ]
    if m.survey_route is not None:
        doc["survey"] = survey_document(result)
    if m.landing is not None and traj is not None:  # the runway, approach, go-around, altitudes (docs/landing.md)
        from gcsplan.asflown.build import export_options_of
        from gcsplan.mavlink.landing import landing_plan

        lp = landing_plan(result, export_options_of(m))
        if lp is not None:
            doc["landing"] = lp.as_json()
    if vehicle is not None:
        doc["vehicle"] = dict(vehicle)
    return doc


def survey_document(result: PlanResult) -> dict[str, Any]:
    """The ``survey`` key of a repaired survey (:mod:`gcsplan.app.survey`): its lines, orders and lengths.

    ``lines``: in the flown order, each with its camera segment as flown (``start``/``end`` lat/lon), its
    heading, trigger distance and its number in the survey's own order, its ends in the local plane
    (``start_x_m`` ... , the ``frame`` of the document), and where the trigger commands
    are (the line start and the line end, docs/survey.md). ``orders``: the length of each
    order by one measure (lines, lead-ins/outs or QGC's turnarounds, Dubins turns at R; zones not counted).
    With a planned trajectory: ``route_length_m`` (the whole route), ``survey_length_m`` (from the first
    lead-in start to the last lead-out end along the planned path), ``camera_length_m`` (the camera lines)
    and ``turnaround_share``, the part of the survey length (and, at the constant cruise speed, of its
    time) that is not on a camera line.
    """
    from gcsplan.mavlink.route_items import route_stations_m

    m = result.mission
    sr = m.survey_route
    sv = m.survey
    assert sr is not None and sv is not None
    ends = np.array([[ol.start_lat_deg, ol.start_lon_deg, ol.end_lat_deg, ol.end_lon_deg] for ol in sr.lines])
    sx, sy = result.frame.to_local(lat_deg=ends[:, 0], lon_deg=ends[:, 1])
    ex, ey = result.frame.to_local(lat_deg=ends[:, 2], lon_deg=ends[:, 3])
    out: dict[str, Any] = {
        "where": sv.where,
        "kind": sv.kind,
        "n_lines": len(sr.lines),
        "line_spacing_m": _r(sv.line_spacing_m, 6),
        "lead_in_m": _r(sr.lead_in_m, 6),
        "lead_out_m": _r(sr.lead_out_m, 6),
        "settle_tolerance_m": _r(sr.settle_tolerance_m, 6),
        "shortened_leads": list(sr.shortened),
        "order_method": sr.method,
        "lines": [
            {"order": ol.order, "number": ol.line.number, "reversed": ol.reversed,
             "start_lat_deg": _r(ol.start_lat_deg, 10), "start_lon_deg": _r(ol.start_lon_deg, 10),
             "end_lat_deg": _r(ol.end_lat_deg, 10), "end_lon_deg": _r(ol.end_lon_deg, 10),
             "heading_deg": _r(ol.heading_deg, 9), "length_m": _r(ol.length_m, 6),
             "start_x_m": _r(float(sx[k]), 6), "start_y_m": _r(float(sy[k]), 6),
             "end_x_m": _r(float(ex[k]), 6), "end_y_m": _r(float(ey[k]), 6),
             "trigger_distance_m": ol.line.trigger_distance_m, "via_index": ol.via_index,
             "lead_in_start_lat_deg": _r(m.via[ol.via_index].lat_deg, 10),
             "lead_in_start_lon_deg": _r(m.via[ol.via_index].lon_deg, 10),
             "lead_out_end_lat_deg": _r(m.via[ol.via_index + 3].lat_deg, 10),
             "lead_out_end_lon_deg": _r(m.via[ol.via_index + 3].lon_deg, 10)}
            for k, ol in enumerate(sr.lines)
        ],
        "orders": [{"name": name, "lines": list(order), "length_m": _r(length, 6) if math.isfinite(length) else None}
                   for name, order, length in sr.orders],
        "qgc_measure": sr.qgc_measure,
    }
    traj = result.trajectory
    if traj is not None and result.metrics.route_legs:
        st = route_stations_m(result)
        first, last = st[sr.lines[0].via_index + 1], st[sr.lines[-1].via_index + 4]
        camera = sum(ol.length_m for ol in sr.lines)
        section = last - first
        out["route_length_m"] = _r(traj.length_m, 6)
        out["survey_length_m"] = _r(section, 6)
        out["camera_length_m"] = _r(camera, 6)
        out["turnaround_share"] = _r(1.0 - camera / section, 6) if section > 0 else None
    return out


def _pose_doc(p: Any) -> dict[str, float]:
    return {"x_m": _r(p.x_m, 6), "y_m": _r(p.y_m, 6), "yaw_rad": _r(p.yaw_rad, 12),
            "grid_heading_deg": _r(yaw_rad_to_heading_deg(p.yaw_rad), 9)}


def _config_dict(result: PlanResult) -> dict[str, Any]:
    c = result.config
    return {name: getattr(c, name) for name in c.__dataclass_fields__}


def _trace_column(values: np.ndarray[Any, Any], decimals: int | None) -> list[Any]:
    """One trace column as a list: rounded floats (no ``-0.0``, non-finite as None) or whole numbers."""
    if decimals is None:
        return np.asarray(values, dtype=np.int64).tolist()  # type: ignore[no-any-return]
    a = np.round(np.asarray(values, dtype=np.float64), decimals) + 0.0
    out: list[Any] = a.tolist()
    if not bool(np.isfinite(a).all()):
        out = [v if math.isfinite(v) else None for v in out]
    return out


def _search_doc(result: PlanResult) -> dict[str, Any]:
    t = result.search.trace
    n = int(t.x_m.shape[0])
    stride = max(1, math.ceil(n / MAX_TRACE_RECORDS))
    return {
        "expanded_nodes": n,
        "stride": stride,
        "dubins_word": result.search.dubins_word,
        "zones_involved": list(result.search.zones_involved),
        "expanded": {name: _trace_column(getattr(t, name)[::stride], nd) for name, nd in TRACE_COLUMNS.items()},
    }


def _rows_text(rows: list[Any], indent: int) -> str | None:
    """A list of flat objects (numbers, strings without braces, None), one compact object per line.

    ``None`` when a row is not flat or a string holds a brace (the row split would break).
    """
    if not rows:
        return "[]"
    pad = " " * indent
    body = json.dumps(rows, sort_keys=True, separators=(",", ":"), allow_nan=False)[1:-1]
    if body.count("{") != len(rows) or body.count("}") != len(rows):
        return None
    return "[\n" + pad + "  " + body.replace("},{", "},\n" + pad + "  {") + "\n" + pad + "]"


def _indented_rows(rows: list[Any], indent: int) -> str | None:
    """A list of flat objects exactly as ``json.dumps(..., indent=2, sort_keys=True)`` writes it at ``indent``.

    Encoded compactly by the C encoder and then indented; ``None`` (encode it the usual way) unless every
    row is a non-empty flat object of finite numbers, ``None`` and strings without escapes or brackets.
    """
    if not rows:
        return "[]"
    if not all(isinstance(r, Mapping) and r for r in rows):
        return None
    try:
        body = json.dumps(rows, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        return None
    n = len(rows)
    if "\\" in body or body.count("{") != n or body.count("}") != n or body.count("[") != 1 or body.count("]") != 1:
        return None
    p1 = " " * (indent + 2)
    p2 = " " * (indent + 4)
    body = body[2:-2].replace('":', '": ').replace(',"', ",\n" + p2 + '"').replace(
        "},{", "\n" + p1 + "},\n" + p1 + "{\n" + p2)
    return "[\n" + p1 + "{\n" + p2 + body + "\n" + p1 + "}\n" + " " * indent + "]"


def dumps_trajectory_document(doc: Mapping[str, Any]) -> str:
    """The text of ``trajectory.json``: :func:`~gcsplan.export.atomic.dumps_json`, big arrays compact.

    Deterministic like ``dumps_json`` (sorted keys, two-space indent), except that each array of
    ``search.expanded`` is written on one line and ``samples`` one compact object (sorted keys) per
    line: the same JSON values, written by the C encoder instead of the indenting pure-Python one.
    """
    search = doc.get("search")
    columns: Mapping[str, Any] = {}
    if isinstance(search, Mapping) and isinstance(search.get("expanded"), Mapping):
        columns = search["expanded"]
    samples = doc.get("samples")
    rows = samples if isinstance(samples, list) and all(isinstance(r, Mapping) for r in samples) else None
    rows_text = _rows_text(rows, 2) if rows is not None else None
    segments = doc.get("segments")
    seg_text = _indented_rows(segments, 2) if isinstance(segments, list) else None
    marked: dict[str, Any] = dict(doc)
    if columns:
        marked["search"] = {**search, "expanded": {k: _COLUMN_MARK + k for k in columns}}  # type: ignore[dict-item]
    if rows_text is not None:
        marked["samples"] = _COLUMN_MARK + "samples"
    if seg_text is not None:
        marked["segments"] = _COLUMN_MARK + "segments"
    text = dumps_json(marked)
    parts = [(json.dumps(_COLUMN_MARK + k), json.dumps(v, separators=(",", ":"), allow_nan=False))
             for k, v in columns.items()]
    if rows_text is not None:
        parts.append((json.dumps(_COLUMN_MARK + "samples"), rows_text))
    if seg_text is not None:
        parts.append((json.dumps(_COLUMN_MARK + "segments"), seg_text))
    if any(text.count(mark) != 1 for mark, _ in parts):  # a name holding the mark itself: write it plainly
        return dumps_json(doc)
    for mark, value in parts:
        text = text.replace(mark, value, 1)
    return text
