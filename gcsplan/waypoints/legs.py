"""Geometry of legs and segments shared by the resampler and the as-flown checks.

Exact distances in the local plane: points to a segment (line or arc), a straight leg to circles and
polygons, points to every zone; the merged segment list both sides measure against; and the
distance between ArduPilot's flat-map straight leg and the local-plane chord (``Location::get_distance_NE``).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import STRAIGHT_EPS_1PM, Segment
from gcsplan.units import FloatArray
from gcsplan.waypoints import _kernels as _wk
from gcsplan.zones import CircleZone, PolygonZone

#: relative curvature difference below which consecutive segments are merged
MERGE_REL_TOL = 1e-9
#: metres per 1e-7 degree in ArduPilot's Location::get_distance_NE (LOCATION_SCALING_FACTOR)
ARDUPILOT_SCALING_M_PER_E7 = 0.011131884502145034


class FlatMap(enum.StrEnum):
    """Where an autopilot's straight leg runs: ArduPilot's flat-earth N/E map or the local plane (PX4)."""

    ARDUPILOT = "ardupilot"
    PLANE = "plane"


def merge_segments(segments: Sequence[Segment]) -> tuple[Segment, ...]:
    """Join consecutive segments of equal curvature (the search emits many equal primitives).

    The merged segment keeps the first one's start pose and ``source``; its length is the sum.

    >>> from gcsplan.planner.state_space import Pose2
    >>> a = Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=10.0)
    >>> b = Segment(start=Pose2(10.0, 0.0, 0.0), curvature_1pm=0.0, length_m=5.0)
    >>> [s.length_m for s in merge_segments([a, b])]
    [15.0]
    """
    out: list[Segment] = []
    for seg in segments:
        if out:
            prev = out[-1]
            k0, k1 = prev.curvature_1pm, seg.curvature_1pm
            same = abs(k0 - k1) <= MERGE_REL_TOL * max(abs(k0), abs(k1)) or (
                abs(k0) < STRAIGHT_EPS_1PM and abs(k1) < STRAIGHT_EPS_1PM
            )
            if same:
                out[-1] = Segment(start=prev.start, curvature_1pm=prev.curvature_1pm,
                                  length_m=prev.length_m + seg.length_m, source=prev.source)
                continue
        out.append(seg)
    return tuple(out)


def zone_arrays(zones: Sequence[CircleZone]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Centres and radii of circular zones as three float arrays ``(x, y, radius)``."""
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    return zx, zy, zr


def polygon_vertices(polygons: Sequence[PolygonZone]) -> list[FloatArray]:
    """Each polygon's (n, 2) vertices, counter-clockwise."""
    return [_poly.counter_clockwise(p.array) for p in polygons]


def arc_center(seg: Segment) -> tuple[float, float]:
    """Centre of an arc segment's turning circle."""
    r = 1.0 / seg.curvature_1pm
    x, y, yaw = seg.start
    return (x - r * math.sin(yaw), y + r * math.cos(yaw))


def point_arc_distance(seg: Segment, px: FloatArray, py: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact distance from points to a segment (line or arc) and the outward-radial cosine.

    Returns ``(distance, c)`` where for an arc ``c`` is the cosine between the outward radial
    direction at the closest point and the direction from the point to that closest point,
    i.e. ``c > 0`` means the point lies inwards (towards the centre) of the arc; for lines
    ``c`` is 0.
    """
    x, y, yaw = seg.start
    length = seg.length_m
    if seg.is_straight:
        ux, uy = math.cos(yaw), math.sin(yaw)
        t = np.clip((px - x) * ux + (py - y) * uy, 0.0, length)
        d = np.hypot(px - (x + t * ux), py - (y + t * uy))
        return d, np.zeros_like(d)
    dist, c = arc_point_distances([seg], np.atleast_1d(px), np.atleast_1d(py))
    shape = np.shape(px)
    return dist[0].reshape(shape), c[0].reshape(shape)


def arc_point_distances(segs: Sequence[Segment], px: FloatArray, py: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:func:`point_arc_distance` of every arc of ``segs`` (none straight) to the points at once: (S, P) arrays.

    One arc is a row; :func:`point_arc_distance` of an arc is this with one row, so the values are the same
    floats whichever is called.
    """
    n = len(segs)
    col = np.zeros((n, 11))  # cx, cy, r, side, a0, sweep, ex0, ey0, ex1, ey1 per arc
    for i, seg in enumerate(segs):
        x, y, _ = seg.start
        k = seg.curvature_1pm
        rk = 1.0 / abs(k)
        sk = 1.0 if k > 0 else -1.0
        ox, oy = arc_center(seg)
        b0 = math.atan2(y - oy, x - ox)
        sw = abs(k) * seg.length_m
        b1 = b0 + sk * sw
        col[i, :10] = (ox, oy, rk, sk, b0, sw, ox + rk * math.cos(b0), oy + rk * math.sin(b0),
                       ox + rk * math.cos(b1), oy + rk * math.sin(b1))
    cx, cy, r, side, a0, sweep, ex0, ey0, ex1, ey1 = (col[:, j, None] for j in range(10))
    qx_, qy_ = np.asarray(px, dtype=np.float64)[None, :], np.asarray(py, dtype=np.float64)[None, :]
    ang = np.arctan2(qy_ - cy, qx_ - cx)
    travel = np.mod(side * (ang - a0), 2 * math.pi)
    on_arc = travel <= sweep
    dc = np.hypot(qx_ - cx, qy_ - cy)
    d0 = np.hypot(qx_ - ex0, qy_ - ey0)
    d1 = np.hypot(qx_ - ex1, qy_ - ey1)
    d_end = np.minimum(d0, d1)
    d_arc = np.abs(dc - r)
    use_arc = on_arc & (d_arc <= d_end)
    dist = np.where(use_arc, d_arc, d_end)
    qx = np.where(use_arc, cx + r * np.cos(ang), np.where(d0 <= d1, ex0, ex1))
    qy = np.where(use_arc, cy + r * np.sin(ang), np.where(d0 <= d1, ey0, ey1))
    rx, ry = (qx - cx) / r, (qy - cy) / r
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(dist > 0, ((qx_ - qx) * rx + (qy_ - qy) * ry) / np.where(dist > 0, dist, 1.0), 0.0)
    return dist, -c


def segment_distance(ax: float, ay: float, bx: float, by: float, px: FloatArray, py: FloatArray) -> FloatArray:
    """Exact distance from points to the straight leg A→B (its end points included)."""
    ux, uy = bx - ax, by - ay
    ll = ux * ux + uy * uy
    if ll == 0.0:
        return np.asarray(np.hypot(px - ax, py - ay), dtype=np.float64)
    t = np.clip(((px - ax) * ux + (py - ay) * uy) / ll, 0.0, 1.0)
    return np.asarray(np.hypot(px - (ax + t * ux), py - (ay + t * uy)), dtype=np.float64)


def leg_polygon_clearance(ax: float, ay: float, bx: float, by: float, vertices: FloatArray) -> float:
    """Exact clearance of the straight leg A→B to a polygon (<= 0 when it meets or lies inside it)."""
    d, _ = _poly.line_polygon_distance(ax, ay, bx, by, vertices)
    if d > 0 and bool(_poly.points_inside(vertices, np.array([ax]), np.array([ay]))[0]):
        return -d
    return d


def leg_clearances(ax: float, ay: float, bx: float, by: float, zx: FloatArray, zy: FloatArray, zr: FloatArray,
                   pverts: Sequence[FloatArray]) -> FloatArray:
    """Clearance of the straight leg A→B to each circle, then each polygon (exact)."""
    return np.concatenate([
        segment_distance(ax, ay, bx, by, zx, zy) - zr,
        np.array([leg_polygon_clearance(ax, ay, bx, by, v) for v in pverts], dtype=np.float64),
    ])


def point_clearances(px: FloatArray, py: FloatArray, zx: FloatArray, zy: FloatArray, zr: FloatArray,
                     pverts: Sequence[FloatArray]) -> FloatArray:
    """(N, Z + P) clearance of points to each circle, then each polygon (negative inside)."""
    ax, ay, cx, cy, cr = (np.ascontiguousarray(a, dtype=np.float64) for a in (px, py, zx, zy, zr))
    circles: FloatArray = _wk.circle_clearance_matrix(ax, ay, cx, cy, cr)
    if not pverts:
        return circles
    cols = [circles, *(_poly.point_signed_distance(v, px, py)[:, None] for v in pverts)]
    return np.concatenate(cols, axis=1)


def point_clearances_m(px: FloatArray, py: FloatArray, zones: Sequence[CircleZone],
                       polygons: Sequence[PolygonZone] = ()) -> FloatArray:
    """(N, Z + P) clearance of points to each zone, then each polygon (negative inside)."""
    return point_clearances(px, py, *zone_arrays(zones), polygon_vertices(polygons))


def track_clearance(xy: FloatArray, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone]
                    ) -> tuple[float, str, tuple[float, float]]:
    """(least clearance m, the zone's name, where) of a track (N, 2); (inf, "", (nan, nan)) without zones or points."""
    if not (zones or polygons) or xy.shape[0] == 0:
        return math.inf, "", (math.nan, math.nan)
    clr = point_clearances_m(xy[:, 0], xy[:, 1], zones, polygons)
    k = int(np.argmin(clr.min(axis=1)))
    j = int(np.argmin(clr[k]))
    names = [z.name for z in zones] + [p.name for p in polygons]
    return float(clr[k, j]), names[j], (float(xy[k, 0]), float(xy[k, 1]))


def flat_map_leg_deviation_m(
    frame: LocalFrame, ax_m: float, ay_m: float, bx_m: float, by_m: float, *, n: int = 33
) -> float:
    """Largest distance between ArduPilot's flat-map straight leg A→B and the local-plane chord.

    ArduPilot tracks the set of points P with ``get_distance_NE(A, P) ∥ get_distance_NE(A, B)``,
    where ``get_distance_NE`` scales longitude differences by ``cos`` of the mean latitude of its
    two arguments (``Location::get_distance_NE``). The leg is sampled at ``n`` points.
    """
    lat, lon = frame.to_geodetic(np.array([ax_m, bx_m]), np.array([ay_m, by_m]))
    lat_a, lat_b = float(lat[0]), float(lat[1])
    lon_a, lon_b = float(lon[0]), float(lon[1])
    dlon = (lon_b - lon_a + 180.0) % 360.0 - 180.0
    t = np.linspace(0.0, 1.0, n)
    lat_p = lat_a + t * (lat_b - lat_a)
    scale_b = math.cos(math.radians(0.5 * (lat_a + lat_b)))
    scale_p = np.maximum(np.cos(np.radians(0.5 * (lat_a + lat_p))), 0.01)
    lon_p = lon_a + t * dlon * scale_b / scale_p
    px, py = frame.to_local(lat_deg=lat_p, lon_deg=lon_p)
    ux, uy = bx_m - ax_m, by_m - ay_m
    length = math.hypot(ux, uy)
    if length == 0.0:
        return 0.0
    ux, uy = ux / length, uy / length
    d = np.abs((px - ax_m) * uy - (py - ay_m) * ux)
    return float(d.max())


def flat_map_leg_deviations_m(frame: LocalFrame, ax_m: FloatArray, ay_m: FloatArray, bx_m: FloatArray,
                              by_m: FloatArray, *, n: int = 33) -> FloatArray:
    """:func:`flat_map_leg_deviation_m` of many legs A→B at once (two projections in all): the same floats.

    Each leg's scalars are computed as there (``math``); the arrays are the same element-wise numpy and PROJ
    operations on more rows.
    """
    ax, ay, bx, by = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (ax_m, ay_m, bx_m, by_m))
    m = ax.shape[0]
    out = np.zeros(m)
    if m == 0:
        return out
    lat, lon = frame.to_geodetic(np.concatenate([ax, bx]), np.concatenate([ay, by]))
    lat_a, lat_b, lon_a, lon_b = lat[:m].tolist(), lat[m:].tolist(), lon[:m].tolist(), lon[m:].tolist()
    t = np.linspace(0.0, 1.0, n)
    dlon = np.array([(b - a + 180.0) % 360.0 - 180.0 for a, b in zip(lon_a, lon_b, strict=True)])
    scale_b = np.array([math.cos(math.radians(0.5 * (a + b))) for a, b in zip(lat_a, lat_b, strict=True)])
    la, lb = np.array(lat_a)[:, None], np.array(lat_b)[:, None]
    lat_p = la + t[None, :] * (lb - la)
    scale_p = np.maximum(np.cos(np.radians(0.5 * (la + lat_p))), 0.01)
    lon_p = np.array(lon_a)[:, None] + t[None, :] * dlon[:, None] * scale_b[:, None] / scale_p
    px, py = frame.to_local(lat_deg=lat_p.reshape(-1), lon_deg=lon_p.reshape(-1))
    px, py = px.reshape(m, n), py.reshape(m, n)
    for i, (xa, ya, xb, yb) in enumerate(zip(ax.tolist(), ay.tolist(), bx.tolist(), by.tolist(), strict=True)):
        ux, uy = xb - xa, yb - ya
        length = math.hypot(ux, uy)
        if length == 0.0:
            continue
        ux, uy = ux / length, uy / length
        out[i] = float(np.abs((px[i] - xa) * uy - (py[i] - ya) * ux).max())
    return out


#: points per block of :func:`circle_min_clearance`'s bound
_BLOCK = 32


def circle_min_clearance(px: FloatArray, py: FloatArray, zx: FloatArray, zy: FloatArray, zr: FloatArray
                         ) -> tuple[float, int, int]:
    """The least clearance of points (N > 0) to circles (Z > 0): (value, point index, circle index).

    The same value and the same first (point, circle) in row-major order as ``argmin`` of the whole
    (N, Z) matrix of ``hypot(px - zx, py - zy) - zr``, computed on fewer rows: a block of consecutive
    points is measured only when the distance of some centre to the block's bounding box (a lower bound,
    also in floating point) does not exceed the best value so far (compiled:
    :func:`gcsplan.waypoints._kernels.circle_min_clearance_kernel`; :func:`circle_min_clearance_reference`
    is the numpy version).
    """
    ax, ay, cx, cy, cr = (np.ascontiguousarray(a, dtype=np.float64) for a in (px, py, zx, zy, zr))
    v, i, j = _wk.circle_min_clearance_kernel(ax, ay, cx, cy, cr, _BLOCK)
    return float(v), int(i), int(j)


def circle_min_clearance_reference(px: FloatArray, py: FloatArray, zx: FloatArray, zy: FloatArray, zr: FloatArray
                                   ) -> tuple[float, int, int]:
    """:func:`circle_min_clearance` in numpy (the blocks against the best value of their first points)."""
    n = px.shape[0]
    starts = np.arange(0, n, _BLOCK)
    x0 = np.minimum.reduceat(px, starts)[:, None]
    x1 = np.maximum.reduceat(px, starts)[:, None]
    y0 = np.minimum.reduceat(py, starts)[:, None]
    y1 = np.maximum.reduceat(py, starts)[:, None]
    upper = float((np.hypot(px[starts, None] - zx[None, :], py[starts, None] - zy[None, :]) - zr[None, :]).min())
    gx = np.maximum(np.maximum(x0 - zx[None, :], zx[None, :] - x1), 0.0)
    gy = np.maximum(np.maximum(y0 - zy[None, :], zy[None, :] - y1), 0.0)
    near = ((np.hypot(gx, gy) - zr[None, :]) <= upper).any(axis=1)
    rows = np.nonzero(np.repeat(near, _BLOCK)[:n])[0]
    d = np.hypot(px[rows, None] - zx[None, :], py[rows, None] - zy[None, :]) - zr[None, :]
    r, j = divmod(int(np.argmin(d)), zx.shape[0])
    return float(d[r, j]), int(rows[r]), j


def obstacle_distances(x: FloatArray, y: FloatArray, zones: FloatArray, polygons: Sequence[FloatArray] = ()
                       ) -> FloatArray:
    """(n, N + P) distances of points to every circle, then every polygon boundary (negative inside)."""
    d = np.hypot(x[:, None] - zones[None, :, 0], y[:, None] - zones[None, :, 1]) - zones[None, :, 2]
    if polygons:
        d = np.hstack([d, np.column_stack([_poly.point_signed_distance(v, x, y) for v in polygons])])
    return d


def clearances(x: FloatArray, y: FloatArray, zones: FloatArray, polygons: Sequence[FloatArray] = ()
               ) -> tuple[float, int, int]:
    """(min clearance, obstacle index, point index) of points to circles then polygons (negative inside)."""
    if zones.shape[0] + len(polygons) == 0 or x.size == 0:
        return math.inf, -1, -1
    if not polygons:
        v, p, j = circle_min_clearance(x, y, zones[:, 0].copy(), zones[:, 1].copy(), zones[:, 2].copy())
        return v, j, p
    d = obstacle_distances(x, y, zones, polygons)
    k = int(np.argmin(d))
    p, j = divmod(k, d.shape[1])
    return float(d[p, j]), j, p
