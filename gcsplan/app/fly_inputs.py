"""What ``gcsplan fly`` reads of a mission file it did not plan: the zones of its fence and the margin of the
``trajectory.json`` beside it (:mod:`gcsplan.app.fly`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from gcsplan.errors import GcsplanError
from gcsplan.geo import LocalFrame
from gcsplan.mavlink.items import MissionPackage
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["fence_zones", "sidecar_margin"]

#: MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
_FENCE_CIRCLE, _FENCE_VERTEX = 5004, 5002


def fence_zones(pkg: MissionPackage, frame: LocalFrame) -> tuple[tuple[CircleZone, ...], tuple[PolygonZone, ...]]:
    """The exclusion circles and polygons of the package's fence, in ``frame``."""
    circles: list[CircleZone] = []
    polys: list[PolygonZone] = []
    verts: list[tuple[float, float]] = []
    for it in pkg.fence:
        e, n = (float(v) for v in frame.to_local(lat_deg=it.lat_deg, lon_deg=it.lon_deg))
        if it.command == _FENCE_CIRCLE:
            circles.append(CircleZone(name=f"fence{it.seq}", x_m=e, y_m=n, radius_m=float(it.param1)))
        elif it.command == _FENCE_VERTEX:
            verts.append((e, n))
            if len(verts) == int(it.param1):
                area = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(verts, verts[1:] + verts[:1], strict=True))
                polys.append(PolygonZone(name=f"fence{it.seq}", vertices_m=tuple(verts if area > 0 else verts[::-1])))
                verts = []
    return tuple(circles), tuple(polys)


def sidecar_margin(path: Path, notes: list[str]) -> tuple[float, float | None]:
    """(margin, R_min) from a ``trajectory.json`` next to the file (gcsplan's output folder), else (0, None).

    Raises
    ------
    GcsplanError
        When that file is there but unreadable, not JSON, or without a finite ``mission.safety_margin_m``
        >= 0 and ``mission.min_turn_radius_m`` > 0: scoring the flight against a margin of 0 instead would
        hide the mistake.
    """
    side = path.parent / "trajectory.json"
    if not side.exists():
        notes.append("no trajectory.json beside the file: the margin is taken as 0 (clearance to the fence)")
        return 0.0, None
    expected = ("expected gcsplan's trajectory.json with mission.safety_margin_m (>= 0) and "
                "mission.min_turn_radius_m (> 0); remove it to score against the fence alone (margin 0)")
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise GcsplanError(f"{side}: cannot be read ({' '.join(str(exc).split())}); {expected}") from exc
    except (ValueError, RecursionError) as exc:  # RecursionError: nested too deep for the parser
        raise GcsplanError(f"{side}: not valid JSON ({' '.join(str(exc).split())}); {expected}") from exc
    mission = doc.get("mission") if isinstance(doc, dict) else None
    if not isinstance(mission, dict):
        raise GcsplanError(f"{side}: mission must be an object, got {_shown(mission)}; {expected}")
    values: list[float] = []
    for key, low_ok in (("safety_margin_m", True), ("min_turn_radius_m", False)):
        v = mission.get(key)
        try:
            f = float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan
        except OverflowError:  # an integer beyond any float
            f = math.inf
        if not math.isfinite(f) or not (f >= 0 if low_ok else f > 0):
            raise GcsplanError(f"{side}: mission.{key} must be a number {'>= 0' if low_ok else '> 0'}, got "
                               f"{_shown(v)}; {expected}")
        values.append(f)
    margin, radius = values
    notes.append(f"margin {margin:g} m and R_min {radius:g} m from {side}")
    return margin, radius


def _shown(value: Any) -> str:
    """A value for a one-line error (``missing`` for None, long texts cut)."""
    if value is None:
        return "missing"
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."
