"""The checks of a polygon outline read from a file: an area, and edges that do not cross (shapely).

Shared by the mission file (``no_fly_zones[i].vertices``, :mod:`gcsplan.mission.load`) and the zone-file
readers (:mod:`gcsplan.mission.zone_files`). The checks run on an equirectangular view of the (lat, lon)
vertices (:func:`plane_view`; a zone is small against the Earth). Shapely decides whether the outline is
simple; only when it is not does :func:`first_crossing` find the first pair of edges that cross, for the
message. Shapely is imported on the first polygon; this module imports no numba.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.units import FloatArray

#: relative tolerance of the orientation tests of :func:`first_crossing`
_EPS = 1e-12


@dataclass(frozen=True, slots=True, kw_only=True)
class OutlineProblem:
    """Why an outline is not simple: shapely's reason and the first pair of edges that cross or touch.

    ``edges`` is None when shapely refuses the outline but no pair of edges meets by :func:`first_crossing`'s
    test (the message then names shapely's reason and location only).
    """

    reason: str
    edges: tuple[int, int] | None


def plane_view(verts: Sequence[tuple[float, float]]) -> tuple[FloatArray, float]:
    """An equirectangular (east, north) view of (lat, lon) vertices in degrees, for planar checks.

    Longitudes are unwrapped around the first vertex (a polygon may cross the antimeridian) and scaled
    by the cosine of the mean latitude. Returns the (n, 2) array and that latitude (radians).
    """
    lat0 = math.radians(sum(v[0] for v in verts) / len(verts))
    lon_ref = verts[0][1]
    xy = np.array([[((v[1] - lon_ref + 180.0) % 360.0 - 180.0) * math.cos(lat0), v[0]] for v in verts],
                  dtype=np.float64)
    return xy, lat0


def from_plane(x: float, y: float, lat0: float, lon_ref: float) -> tuple[float, float]:
    """Inverse of :func:`plane_view` for one point: (lat_deg, lon_deg)."""
    lon = lon_ref + x / math.cos(lat0)
    return y, (lon + 180.0) % 360.0 - 180.0


def signed_area(xy: FloatArray) -> float:
    """Shoelace area of an (n, 2) outline: positive for counter-clockwise vertices."""
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def has_area(xy: FloatArray) -> bool:
    """False when all the vertices lie on one line (to rounding), so the outline encloses no area."""
    rel = xy[1:] - xy[0]
    spread = float(np.abs(rel[:-1, 0] * rel[1:, 1] - rel[:-1, 1] * rel[1:, 0]).sum())  # 0 when collinear
    extent = float(np.ptp(xy, axis=0).max())
    return spread > 1e-12 * max(extent, 1e-9) ** 2


def outline_problem(xy: FloatArray) -> OutlineProblem | None:
    """None when the outline (n >= 3 vertices, not closed) is simple by shapely's ``is_valid_reason``."""
    import shapely  # only missions with polygons load it

    reason = str(shapely.is_valid_reason(shapely.Polygon(xy)))
    if reason == "Valid Geometry":
        return None
    return OutlineProblem(reason=reason, edges=first_crossing(xy))


def first_crossing(xy: FloatArray) -> tuple[int, int] | None:
    """The first pair of edges (i, j), i < j, that cross or touch other than at their shared vertex, or None.

    Edge i runs from vertex i to vertex i+1. Adjacent edges only fail when they fold back onto each other
    (collinear, opposite directions). Pairs are tried in order (i, then j), so the answer is the first of
    all pairs; only adjacent pairs and pairs whose bounding boxes meet (shapely's ``STRtree``) can fail, so
    only they are tried.
    """
    import shapely

    v = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = v.shape[0]
    w = np.roll(v, -1, axis=0)
    x0, y0, x1, y1 = v[:, 0].tolist(), v[:, 1].tolist(), w[:, 0].tolist(), w[:, 1].tolist()
    # the "on" test accepts points up to 1e-12 outside an edge's box: grow the boxes by more than that
    pad = 1e-9 * max(1.0, float(np.abs(v).max()))
    lo = np.minimum(v, w) - pad
    hi = np.maximum(v, w) + pad
    boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    a, b = shapely.STRtree(boxes).query(boxes, predicate="intersects")
    pairs = {(int(i), int(j)) for i, j in zip(a, b, strict=True) if i < j}
    pairs.update((i, i + 1) for i in range(n - 1))
    pairs.add((0, n - 1))
    for i, j in sorted(pairs):
        if j == i + 1 or (i == 0 and j == n - 1):
            # shared vertex: they fail only when collinear and overlapping
            ax, ay = x1[i] - x0[i], y1[i] - y0[i]
            bx, by = x1[j] - x0[j], y1[j] - y0[j]
            cr = ax * by - ay * bx
            dot = ax * bx + ay * by
            scale = math.hypot(ax, ay) * math.hypot(bx, by)
            if abs(cr) <= _EPS * scale and dot < 0:
                return i, j
            continue
        if _segments_touch(x0[i], y0[i], x1[i], y1[i], x0[j], y0[j], x1[j], y1[j]):
            return i, j
    return None


def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _segments_touch(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float) -> bool:
    scale = max(abs(bx - ax), abs(by - ay), abs(dx - cx), abs(dy - cy), 1e-300) ** 2
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    tol = _EPS * scale
    if ((o1 > tol and o2 < -tol) or (o1 < -tol and o2 > tol)) and (
            (o3 > tol and o4 < -tol) or (o3 < -tol and o4 > tol)):
        return True

    def on(px: float, py: float, qx: float, qy: float, rx: float, ry: float, o: float) -> bool:
        return abs(o) <= tol and min(px, qx) - 1e-12 <= rx <= max(px, qx) + 1e-12 and \
            min(py, qy) - 1e-12 <= ry <= max(py, qy) + 1e-12

    return (on(ax, ay, bx, by, cx, cy, o1) or on(ax, ay, bx, by, dx, dy, o2)
            or on(cx, cy, dx, dy, ax, ay, o3) or on(cx, cy, dx, dy, bx, by, o4))
