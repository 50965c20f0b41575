"""The ``trajectory.json`` document (design.md §4).

Geometry is rounded to fixed precision (1e-6 m, 1e-12 rad, 1e-10 deg) so the same plan gives the
same bytes; measured times appear only in fields ending in ``_time_s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.result import PlanResult, problem_polygons
from gcsplan.units import yaw_rad_to_heading_deg, yaw_rad_to_heading_deg_array

SCHEMA = "gcsplan.trajectory/1"
#: the largest number of expansion records written to trajectory.json (evenly strided beyond)
MAX_TRACE_RECORDS = 100_000


def _r(x: float, nd: int) -> float:
    v = round(float(x), nd)
    return 0.0 if v == 0.0 else v


def _metric_value(key: str, value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _metric_value(key, v) for k, v in value.items()}
    if isinstance(value, float):
        if key.endswith("_time_s"):
            return _r(value, 6)
        return _r(value, 6) if math.isfinite(value) else None
    return value


def trajectory_document(result: PlanResult) -> dict[str, Any]:
    """The ``trajectory.json`` contents for a plan result (solved or failed)."""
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
        "metrics": {k: _metric_value(k, v) for k, v in sorted(result.metrics.items())},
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
        doc["samples"] = [
            {
                "s_m": _r(smp[i, 0], 6),
                "x_m": _r(smp[i, 1], 6),
                "y_m": _r(smp[i, 2], 6),
                "lat_deg": _r(lat[i], 10),
                "lon_deg": _r(lon[i], 10),
                "heading_deg": _r(true_h[i], 9) % 360.0,
                "grid_heading_deg": _r(grid_h[i], 9) % 360.0,
                "curvature_1pm": _r(smp[i, 4], 15),
                "clearance_m": _r(clr[i], 6) if math.isfinite(clr[i]) else None,
            }
            for i in range(smp.shape[0])
        ]
    return doc


def _pose_doc(p: Any) -> dict[str, float]:
    return {"x_m": _r(p.x_m, 6), "y_m": _r(p.y_m, 6), "yaw_rad": _r(p.yaw_rad, 12),
            "grid_heading_deg": _r(yaw_rad_to_heading_deg(p.yaw_rad), 9)}


def _config_dict(result: PlanResult) -> dict[str, Any]:
    c = result.config
    return {name: getattr(c, name) for name in c.__dataclass_fields__}


def _search_doc(result: PlanResult) -> dict[str, Any]:
    t = result.search.trace
    n = int(t.x_m.shape[0])
    stride = max(1, math.ceil(n / MAX_TRACE_RECORDS))
    idx = range(0, n, stride)
    return {
        "expanded_nodes": n,
        "stride": stride,
        "dubins_word": result.search.dubins_word,
        "zones_involved": list(result.search.zones_involved),
        "expanded": [
            {
                "x_m": _r(t.x_m[i], 3), "y_m": _r(t.y_m[i], 3), "yaw_rad": _r(t.yaw_rad[i], 9),
                "g_m": _r(t.g_m[i], 3), "h_m": _r(t.h_m[i], 3), "f_m": _r(t.f_m[i], 3),
                "open_size": int(t.open_size[i]),
            }
            for i in idx
        ],
    }
