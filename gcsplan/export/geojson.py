"""``trajectory.geojson``: the plan for GIS tools (RFC 7946, WGS 84 longitude/latitude).

Features, each with a ``kind`` property:

* ``path`` - the planned trajectory (LineString, sampled every R_min/30 and at every segment end);
* ``simulated_flight`` - the as-flown simulation (LineString, thinned to at most 2000 points);
* ``start`` / ``goal`` - Points with their heading;
* ``home`` / ``takeoff`` / ``waypoint`` / ``loiter`` - the mission items with seq, command and
  parameters (NaN as null);
* ``final_loiter`` - the loiter circle as encoded (LineString; a mission without a landing);
* ``approach``, ``go_around_left`` / ``go_around_right`` - a landing's final approach (FAF to touchdown) and its
  go-around either way (LineStrings; a mission with ``landing:``, docs/landing.md);
* ``no_fly_zone`` and ``margin`` - each zone and its margin ring as Polygons (circles with 128
  vertices computed in the local plane, counter-clockwise); a polygonal zone is its own vertices
  (``shape: "polygon"``) and its margin outline the rounded offset polygon (round corners sampled
  every 3 degrees, for display).

Coordinates are rounded to 1e-8 deg; output is deterministic (sorted keys).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from itertools import repeat
from typing import Any, TextIO

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.export.outline import offset_outline
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.definitions import command_name
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mavlink.profiles import get_profile
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, deg_e7_to_deg
from gcsplan.zones import CircleZone, PolygonZone

CIRCLE_VERTICES = 128
MAX_TRACK_POINTS = 2000


def _pos(lon: float, lat: float) -> list[float]:
    return [round(float(lon), 8), round(float(lat), 8)]


def _line(frame: LocalFrame, x: FloatArray, y: FloatArray) -> list[list[float]]:
    """``[_pos(lon, lat), ...]`` of the points, without a call per point (the same ``round`` of the same floats)."""
    lat, lon = frame.to_geodetic(np.asarray(x), np.asarray(y))
    lons = map(round, np.atleast_1d(lon).astype(np.float64).tolist(), repeat(8))
    lats = map(round, np.atleast_1d(lat).astype(np.float64).tolist(), repeat(8))
    return [[a, b] for a, b in zip(lons, lats, strict=True)]


def _ring(frame: LocalFrame, cx: float, cy: float, r: float) -> list[list[float]]:
    t = np.linspace(0.0, 2.0 * math.pi, CIRCLE_VERTICES + 1)
    pts = _line(frame, cx + r * np.cos(t), cy + r * np.sin(t))
    pts[-1] = pts[0]
    return pts


def _p(value: float) -> float | None:
    return round(float(value), 6) if math.isfinite(value) else None


def _feature(geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def geojson_document(
    *,
    frame: LocalFrame,
    trajectory: Trajectory,
    package: MissionPackage,
    zones: Sequence[CircleZone],
    margin_m: float,
    min_turn_radius_m: float,
    start_heading_deg: float,
    goal_heading_deg: float,
    loiter_xy_radius_m: tuple[float, float, float] | None = None,
    track_xy_m: FloatArray | None = None,
    polygons: Sequence[PolygonZone] = (),
    landing_paths: Sequence[tuple[str, Trajectory]] = (),
) -> dict[str, Any]:
    """The GeoJSON FeatureCollection as a dict (``landing_paths``: a landing's approach and go-arounds, by kind)."""
    feats: list[dict[str, Any]] = []
    step = max(min_turn_radius_m / 30.0, trajectory.length_m * 1e-5)
    smp = trajectory.sample(step)
    ends = trajectory.sample_at(np.asarray(trajectory.segment_starts_m))
    s_all = np.unique(np.concatenate([smp[:, 0], ends[:, 0]]))
    pts = trajectory.sample_at(s_all)
    feats.append(_feature({"type": "LineString", "coordinates": _line(frame, pts[:, 1], pts[:, 2])},
                          kind="path", length_m=round(trajectory.length_m, 3)))
    if track_xy_m is not None and track_xy_m.shape[0] >= 2:
        stride = max(1, math.ceil(track_xy_m.shape[0] / MAX_TRACK_POINTS))
        tr = track_xy_m[::stride]
        if stride > 1 and not np.array_equal(tr[-1], track_xy_m[-1]):
            tr = np.vstack([tr, track_xy_m[-1]])
        feats.append(_feature({"type": "LineString", "coordinates": _line(frame, tr[:, 0], tr[:, 1])},
                              kind="simulated_flight"))
    for kind, path in landing_paths:  # sampled like the path
        lp = path.sample(max(min_turn_radius_m / 30.0, path.length_m * 1e-5))
        feats.append(_feature({"type": "LineString", "coordinates": _line(frame, lp[:, 1], lp[:, 2])},
                              kind=kind, length_m=round(path.length_m, 3)))
    s0, s1 = trajectory.start, trajectory.end
    feats.append(_feature({"type": "Point", "coordinates": _line(frame, np.array([s0.x_m]), np.array([s0.y_m]))[0]},
                          kind="start", heading_deg=round(start_heading_deg, 6)))
    feats.append(_feature({"type": "Point", "coordinates": _line(frame, np.array([s1.x_m]), np.array([s1.y_m]))[0]},
                          kind="goal", heading_deg=round(goal_heading_deg, 6)))
    has_home = get_profile(package.profile).has_home_item
    for it in package.items:
        if it.seq == 0 and has_home:
            kind = "home"
        elif command_name(it.command) == "MAV_CMD_NAV_TAKEOFF":
            kind = "takeoff"
        elif command_name(it.command).startswith("MAV_CMD_NAV_LOITER"):
            kind = "loiter"
        else:
            kind = "waypoint"
        feats.append(_feature(
            {"type": "Point", "coordinates": _pos(deg_e7_to_deg(it.y), deg_e7_to_deg(it.x))},
            kind=kind, seq=it.seq, command=it.command, command_name=command_name(it.command), frame=it.frame,
            param1=_p(it.param1), param2=_p(it.param2), param3=_p(it.param3), param4=_p(it.param4),
            alt_m=_p(it.z),
        ))
    if loiter_xy_radius_m is not None:
        lx, ly, lr = loiter_xy_radius_m
        feats.append(_feature({"type": "LineString", "coordinates": _ring(frame, lx, ly, lr)},
                              kind="final_loiter", radius_m=round(lr, 3)))
    for z in zones:
        feats.append(_feature({"type": "Polygon", "coordinates": [_ring(frame, z.x_m, z.y_m, z.radius_m)]},
                              kind="no_fly_zone", name=z.name, radius_m=round(z.radius_m, 3)))
        feats.append(_feature(
            {"type": "Polygon", "coordinates": [_ring(frame, z.x_m, z.y_m, z.radius_m + margin_m)]},
            kind="margin", name=z.name, radius_m=round(z.radius_m + margin_m, 3), margin_m=round(margin_m, 3),
        ))
    for p in polygons:
        v = _poly.counter_clockwise(p.array)
        ring = _line(frame, np.append(v[:, 0], v[0, 0]), np.append(v[:, 1], v[0, 1]))
        ring[-1] = ring[0]
        feats.append(_feature({"type": "Polygon", "coordinates": [ring]}, kind="no_fly_zone", name=p.name,
                              shape="polygon", n_vertices=int(v.shape[0])))
        o = offset_outline(v, margin_m)
        oring = _line(frame, np.append(o[:, 0], o[0, 0]), np.append(o[:, 1], o[0, 1]))
        oring[-1] = oring[0]
        feats.append(_feature({"type": "Polygon", "coordinates": [oring]}, kind="margin", name=p.name,
                              shape="polygon", margin_m=round(margin_m, 3)))
    return {"type": "FeatureCollection", "name": package.name, "features": feats}


def dumps_geojson(document: Mapping[str, Any]) -> str:
    """A :func:`geojson_document` as deterministic text (sorted keys, newline at the end)."""
    return json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n"


def dump_geojson(document: Mapping[str, Any], fp: TextIO) -> None:
    """Write :func:`dumps_geojson` to a text stream."""
    fp.write(dumps_geojson(document))
