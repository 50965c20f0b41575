"""Seeded fixed-wing survey ``.plan`` files in QGroundControl's own format (issue 22 part 3).

Each survey is what QGroundControl writes for a fixed-wing ArduPilot vehicle: a NAV_TAKEOFF, a
``ComplexItem`` "survey" whose ``TransectStyleComplexItem.Items`` hold the expanded items in QGC's own
order (``SurveyComplexItem``: transects across a convex field polygon at the survey angle, every other one
reversed (lawnmower), "fly alternate transects" when asked: the even transects, then the odd ones
backwards; each extended by the turnaround distance at both ends), and a closing LOITER_UNLIM of radius R.
The camera items are those of ``TransectStyleComplexItem::_buildAndAppendMissionItems`` without images in
the turnaround: turnaround waypoint, survey entry waypoint + DO_SET_CAM_TRIGG_DIST(d, 0, 1), survey exit
waypoint + DO_SET_CAM_TRIGG_DIST(0, 0, 1), turnaround waypoint. The line spacing is below 2 R (the
aircraft cannot turn from one line into the next), and the geoFence (version 2) holds exclusion circles and
polygons beside the field, past the line ends, where the turns go.

``python tools/make_surveys.py OUTDIR [--count 6] [--seed 22]`` writes ``survey_<seed>_<k>.plan``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcsplan.geo import LocalFrame

__all__ = ["SurveySpec", "make_survey", "spec_of", "survey_document", "write_surveys"]

#: QGC's turnaround distance for a fixed-wing vehicle (SurveyComplexItem: _defaultFixedWingTurnaroundDistance)
QGC_FIXED_WING_TURNAROUND_M = 50.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SurveySpec:
    """One survey: field centre and size, angle, spacing, trigger distance, R, zones beside it."""

    name: str
    lat_deg: float
    lon_deg: float
    width_m: float
    height_m: float
    angle_deg: float
    line_spacing_m: float
    trigger_distance_m: float
    min_turn_radius_m: float
    altitude_m: float
    alternate: bool
    turnaround_m: float
    jitter_m: tuple[tuple[float, float], ...]
    circles: tuple[tuple[float, float, float], ...]  # (x_m, y_m, radius_m) in the field's frame
    polygons: tuple[tuple[tuple[float, float], ...], ...]
    home_xy_m: tuple[float, float]


def spec_of(seed: int, k: int, *, small: bool = False) -> SurveySpec:
    """The k-th survey of a seed (``small``: a 2-3 line survey for a short SITL test)."""
    rng = np.random.default_rng([seed, k])
    radius = float(rng.uniform(80.0, 120.0))
    spacing = float(rng.uniform(0.6, 1.6) * radius)  # below 2 R
    lines = int(rng.integers(2, 4)) if small else int(rng.integers(4, 8))
    height = spacing * (lines - 0.1)
    width = float(rng.uniform(350.0, 450.0)) if small else float(rng.uniform(600.0, 1000.0))
    angle = float(rng.uniform(0.0, 180.0))
    jitter = tuple((float(rng.uniform(-0.08, 0.08) * width), float(rng.uniform(-0.05, 0.05) * height))
                   for _ in range(4))
    ta = QGC_FIXED_WING_TURNAROUND_M
    # zones past the line ends (the field's frame: lines along x), where QGC's turns go
    circles: list[tuple[float, float, float]] = []
    polygons: list[tuple[tuple[float, float], ...]] = []
    for side in (-1.0, 1.0):
        gap = float(rng.uniform(1.2, 2.2) * radius) + ta
        y = float(rng.uniform(-0.3, 0.3) * height)
        if rng.random() < 0.5:
            r = float(rng.uniform(40.0, 90.0))
            circles.append((side * (width / 2 + gap + r), y, r))
        else:
            x0 = side * (width / 2 + gap)
            d = float(rng.uniform(80.0, 160.0))
            h = float(rng.uniform(80.0, 180.0))
            polygons.append(((x0, y - h / 2), (x0 + side * d, y - h / 2), (x0 + side * d, y + h / 2),
                             (x0, y + h / 2)))
    home = (float(rng.uniform(-0.3, 0.3) * width), -(height / 2 + float(rng.uniform(300.0, 500.0))))
    return SurveySpec(
        name=f"survey_{seed}_{k}{'_small' if small else ''}", lat_deg=float(rng.uniform(-40.0, 50.0)),
        lon_deg=float(rng.uniform(-120.0, 150.0)), width_m=width, height_m=height, angle_deg=angle,
        line_spacing_m=spacing, trigger_distance_m=float(rng.choice([20.0, 25.0, 30.0, 40.0])),
        min_turn_radius_m=radius, altitude_m=float(rng.choice([80.0, 100.0, 120.0])),
        alternate=bool(rng.random() < 0.5), turnaround_m=ta, jitter_m=jitter, circles=tuple(circles),
        polygons=tuple(polygons), home_xy_m=home)


def _rot(spec: SurveySpec, x: float, y: float) -> tuple[float, float]:
    """The field's frame (lines along x) to east/north."""
    a = math.radians(spec.angle_deg)
    return x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a)


def _corners(spec: SurveySpec) -> list[tuple[float, float]]:
    w, h = spec.width_m / 2, spec.height_m / 2
    base = [(-w, -h), (w, -h), (w, h), (-w, h)]
    return [(x + jx, y + jy) for (x, y), (jx, jy) in zip(base, spec.jitter_m, strict=True)]


def _transects(spec: SurveySpec) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Each transect (field frame) across the convex polygon, bottom to top, all west to east."""
    poly = _corners(spec)
    ys = [p[1] for p in poly]
    y0, y1 = min(ys), max(ys)
    n = max(1, math.ceil((y1 - y0) / spec.line_spacing_m))
    start = (y0 + y1) / 2 - (n - 1) * spec.line_spacing_m / 2
    out = []
    for i in range(n):
        y = start + i * spec.line_spacing_m
        xs = []
        for (xa, ya), (xb, yb) in zip(poly, poly[1:] + poly[:1], strict=True):
            if (ya - y) * (yb - y) <= 0 and ya != yb:
                xs.append(xa + (y - ya) / (yb - ya) * (xb - xa))
        if len(xs) >= 2:
            out.append(((min(xs), y), (max(xs), y)))
    return out


def _ordered(spec: SurveySpec) -> list[list[tuple[float, float]]]:
    """QGC's order: alternate transects when asked, every other one reversed, turnarounds added."""
    tr = _transects(spec)
    if spec.alternate:
        tr = [t for i, t in enumerate(tr) if i % 2 == 0] + [tr[i] for i in range(len(tr) - 1, 0, -1) if i % 2]
    out = []
    for i, (a, b) in enumerate(tr):
        if i % 2:
            a, b = b, a
        ux = math.copysign(1.0, b[0] - a[0])
        t = spec.turnaround_m
        out.append([(a[0] - ux * t, a[1]), a, b, (b[0] + ux * t, b[1])])
    return out


def _simple(seq: int, command: int, frame: int, params: list[Any]) -> dict[str, Any]:
    return {"autoContinue": True, "command": command, "doJumpId": seq, "frame": frame, "params": params,
            "type": "SimpleItem"}


def survey_document(spec: SurveySpec) -> dict[str, Any]:
    """The ``.plan`` document of a survey (QGC's keys and layout)."""
    frame = LocalFrame(spec.lat_deg, spec.lon_deg)

    def geo(x: float, y: float) -> list[float]:
        e, n = _rot(spec, x, y)
        lat, lon = frame.to_geodetic(e, n)
        return [float(lat), float(lon)]

    home = geo(*spec.home_xy_m)
    items: list[dict[str, Any]] = [_simple(1, 22, 3, [15, 0, 0, None, *home, spec.altitude_m])]
    stored: list[dict[str, Any]] = []
    seq = 2
    visual: list[list[float]] = []
    for pts in _ordered(spec):
        for k, (x, y) in enumerate(pts):
            lat, lon = geo(x, y)
            stored.append(_simple(seq, 16, 3, [0, 0, 0, None, lat, lon, spec.altitude_m]))
            seq += 1
            if k in (1, 2):
                d = spec.trigger_distance_m if k == 1 else 0
                stored.append(_simple(seq, 206, 2, [d, 0, 1, 0, 0, 0, 0]))
                seq += 1
            visual.append([lat, lon])
    lines = len(_ordered(spec))
    length = sum(math.dist(a, b) for a, b in _transects(spec))
    survey = {
        "TransectStyleComplexItem": {
            "CameraCalc": {"AdjustedFootprintFrontal": spec.trigger_distance_m,
                           "AdjustedFootprintSide": spec.line_spacing_m, "CameraName": "Manual (no camera specs)",
                           "DistanceToSurface": spec.altitude_m, "DistanceToSurfaceRelative": True, "version": 1},
            "CameraShots": int(length // spec.trigger_distance_m) + lines,
            "CameraTriggerInTurnAround": False, "FollowTerrain": False, "HoverAndCapture": False,
            "Items": stored, "Refly90Degrees": False, "TurnAroundDistance": spec.turnaround_m,
            "VisualTransectPoints": visual, "version": 1},
        "angle": round((90.0 - spec.angle_deg) % 360.0, 3), "complexItemType": "survey", "entryLocation": 0,
        "flyAlternateTransects": spec.alternate, "polygon": [geo(x, y) for x, y in _corners(spec)],
        "splitConcavePolygons": False, "type": "ComplexItem", "version": 5}
    items.append(survey)
    last = geo(0.0, spec.height_m / 2 + 2.5 * spec.min_turn_radius_m)
    items.append(_simple(seq, 17, 3, [0, 0, spec.min_turn_radius_m, 0, *last, spec.altitude_m]))
    circles = [{"circle": {"center": geo(x, y), "radius": r}, "inclusion": False, "version": 1}
               for x, y, r in spec.circles]
    polygons = [{"inclusion": False, "polygon": [geo(x, y) for x, y in poly], "version": 1}
                for poly in spec.polygons]
    return {
        "fileType": "Plan", "geoFence": {"circles": circles, "polygons": polygons, "version": 2},
        "groundStation": "QGroundControl",
        "mission": {"cruiseSpeed": 22, "firmwareType": 3, "globalPlanAltitudeMode": 1, "hoverSpeed": 5,
                    "items": items, "plannedHomePosition": [*home, 0], "vehicleType": 1, "version": 2},
        "rallyPoints": {"points": [], "version": 2}, "version": 1}


def make_survey(seed: int, k: int, outdir: Path, *, small: bool = False) -> tuple[Path, SurveySpec]:
    """Write the k-th survey of ``seed`` into ``outdir``; (its path, its spec)."""
    spec = spec_of(seed, k, small=small)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / f"{spec.name}.plan"
    path.write_text(json.dumps(survey_document(spec), indent=4) + "\n", encoding="utf-8")
    return path, spec


def write_surveys(outdir: Path, *, count: int = 6, seed: int = 22) -> list[tuple[Path, SurveySpec]]:
    """``count`` surveys of ``seed`` in ``outdir``."""
    return [make_survey(seed, k, outdir) for k in range(count)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=22)
    ap.add_argument("--small", action="store_true", help="one small survey (2-3 lines) per index")
    a = ap.parse_args(argv)
    for k in range(a.count):
        path, spec = make_survey(a.seed, k, a.outdir, small=a.small)
        print(f"{path}: R {spec.min_turn_radius_m:.0f} m, spacing {spec.line_spacing_m:.0f} m, "
              f"{len(_transects(spec))} lines, alternate {spec.alternate}, {len(spec.circles)} circle(s), "
              f"{len(spec.polygons)} polygon(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
