"""What a SITL flight leaves on disk: ``sitl_flight.json`` and the flown track as a GeoJSON feature.

``sitl_flight.json`` (schema ``gcsplan-sitl-flight/1``) holds the items sent and what the vehicle
stores (mission and fence, as MISSION_ITEM_INT fields), the vehicle's parameters, the track at 5 Hz
(simulated time ``t_s``), the STATUSTEXTs and the score. The flown track goes into
``trajectory.geojson`` as one LineString feature of ``kind`` ``sitl_flight`` (replacing an earlier
one; the file is created when missing).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.errors import ExportError, show_value
from gcsplan.export.geojson import MAX_TRACK_POINTS, dumps_geojson
from gcsplan.mavlink.items import RawItem
from gcsplan.sitl.run import FlightRun
from gcsplan.sitl.score import FlightScore, TrackMeasures

__all__ = ["FEATURE_KIND", "SCHEMA", "flight_document", "flown_feature", "items_document", "merge_feature"]

SCHEMA = "gcsplan-sitl-flight/1"
FEATURE_KIND = "sitl_flight"
TRACK_HZ = 5.0


def items_document(items: Sequence[RawItem]) -> list[dict[str, Any]]:
    """RawItems as plain dicts (NaN parameters as None)."""
    return [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in dataclasses.asdict(it).items()} for it in items]


def _measures(m: TrackMeasures | None) -> dict[str, Any] | None:
    if m is None:
        return None
    d = dataclasses.asdict(m)
    d["kept_margin"] = m.kept_margin
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _keep(t_s: np.ndarray, hz: float) -> list[int]:
    keep, nxt = [], -math.inf
    for i, t in enumerate(t_s):
        if t >= nxt - 1e-6:
            keep.append(i)
            nxt = float(t) + 1.0 / hz
    return keep


def flight_document(run: FlightRun, score: FlightScore) -> dict[str, Any]:
    """The ``sitl_flight.json`` document."""
    tr = run.track
    k = _keep(tr.t_s, TRACK_HZ)
    track = {"t_s": [round(float(tr.t_s[i]), 3) for i in k],
             "lat_deg": [round(float(tr.lat_deg[i]), 8) for i in k],
             "lon_deg": [round(float(tr.lon_deg[i]), 8) for i in k],
             "alt_m": [round(float(tr.alt_m[i]), 2) for i in k],
             "roll_deg": [round(float(tr.roll_deg[i]), 2) for i in k],
             "seq": [int(tr.seq[i]) for i in k]}

    def clean(v: float) -> float | None:
        return v if math.isfinite(v) else None

    return {
        "schema": SCHEMA,
        "mission": run.package.name,
        "instance": run.instance,
        "speedup": run.speedup,
        "params": dict(run.params),
        "items_sent": items_document(run.package.items),
        "fence_sent": items_document(run.package.fence),
        "mission_stored": items_document(run.stored_mission),
        "fence_stored": items_document(run.stored_fence),
        "prearm_text": list(run.prearm_text),
        "statustext": [[round(t, 3), s] for t, s in tr.statustext],
        "loiter_reached_s": clean(tr.loiter_reached_s),
        "track": track,
        "score": {"margin_m": score.margin_m, "flown": _measures(score.flown), "predicted": _measures(score.predicted),
                  "rms_from_predicted_m": clean(score.rms_from_predicted_m),
                  "max_from_predicted_m": clean(score.max_from_predicted_m),
                  "clearance_error_m": clean(score.clearance_error_m), "duration_s": score.duration_s,
                  "expected_with_track_noise": None if score.expected is None else {
                      "expected_min_clearance_m": clean(score.expected.expected_m),
                      "p05_min_clearance_m": clean(score.expected.p05_m),
                      "closest_zone_candidates": score.expected_zone.split(", ") if score.expected_zone else [],
                      "clearance_error_m": clean(score.expected_clearance_error_m)}},
        "wall_time_s": round(tr.wall_time_s, 3),
        "setup_wall_time_s": round(run.setup_wall_s, 3),
    }


def flown_feature(run: FlightRun, score: FlightScore) -> dict[str, Any]:
    """The flown track as a GeoJSON LineString feature (at most ``MAX_TRACK_POINTS`` points)."""
    tr = run.track
    step = max(1, math.ceil(tr.t_s.shape[0] / MAX_TRACK_POINTS))
    idx = list(range(0, tr.t_s.shape[0], step))
    if idx and idx[-1] != tr.t_s.shape[0] - 1:
        idx.append(tr.t_s.shape[0] - 1)
    coords = [[round(float(tr.lon_deg[i]), 8), round(float(tr.lat_deg[i]), 8)] for i in idx]
    f = score.flown
    return {"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {"kind": FEATURE_KIND,
                           "autopilot": "PX4 SITL" if run.package.profile == "px4" else "ArduPlane SITL",
                           "speedup": run.speedup,
                           "min_clearance_m": round(f.min_clearance_m, 3) if math.isfinite(f.min_clearance_m) else None,
                           "min_clearance_zone": f.min_clearance_zone, "margin_m": score.margin_m,
                           "kept_margin": f.kept_margin, "time_inside_margin_s": round(f.time_inside_margin_s, 2)}}


def _no_constant(name: str) -> object:
    raise ValueError(f"{name} is not a JSON number")


def merge_feature(path: Path, feature: dict[str, Any]) -> str:
    """The text of ``path`` (a FeatureCollection, or a new one) with ``feature`` replacing any of its kind."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"), parse_constant=_no_constant)
    except FileNotFoundError:
        doc = {"type": "FeatureCollection", "features": []}
    except RecursionError:
        raise ExportError(f"{path}: cannot add the flown track: not readable JSON: it is nested too deeply") from None
    except (OSError, ValueError) as exc:
        raise ExportError(f"{path}: cannot add the flown track: not readable JSON: {' '.join(str(exc).split())}"
                          ) from None
    if not isinstance(doc, dict):
        raise ExportError(f"{path}: must be a GeoJSON FeatureCollection (a mapping), got {show_value(doc)}")
    features = doc.get("features", [])
    if not isinstance(features, list):
        raise ExportError(f"{path}: features must be a list (a GeoJSON FeatureCollection), got {show_value(features)}")

    def kind_of(f: object) -> object:
        props = f.get("properties") if isinstance(f, dict) else None
        return props.get("kind") if isinstance(props, dict) else None

    kind = feature["properties"]["kind"]
    doc["features"] = [f for f in features if kind_of(f) != kind]
    doc["features"].append(feature)
    try:
        return dumps_geojson(doc)
    except ValueError as exc:  # a number too large for a float in the file (1e999 reads as infinity)
        raise ExportError(f"{path}: cannot add the flown track: {' '.join(str(exc).split())}") from None
