"""The margin outline of a polygonal zone, for display (``trajectory.geojson`` and the figures).

:func:`offset_outline` draws the ring at the safety margin outside a polygon; the planner, the verifier and the
as-flown checks measure the margin exactly (:mod:`gcsplan.polygon_geometry`) and never use this outline.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gcsplan.polygon_geometry import counter_clockwise, signed_area
from gcsplan.units import FloatArray


def offset_outline(vertices: FloatArray, distance_m: float, *, max_step_rad: float = math.radians(3.0)
                   ) -> FloatArray:
    """The outline at ``distance_m`` outside a polygon, (M, 2), counter-clockwise, not closed, for display.

    Edges are moved out along their normals; convex vertices get round arcs (sampled every
    ``max_step_rad``), concave vertices the intersection of the neighbouring offset edges (a mitre).
    Where that outline crosses itself (a notch or a gap narrower than twice the margin), it is shapely's
    ``buffer`` of the polygon instead (round joins, the same arc sampling): its outer ring, since the
    pockets a margin closes off are not drawn.
    """
    v = counter_clockwise(vertices)
    if distance_m <= 0:
        return v.copy()
    out = _mitred_outline(v, distance_m, max_step_rad)
    import shapely  # only outputs with polygons load it

    if shapely.LinearRing(out).is_simple:
        return out
    return _buffered_outline(v, distance_m, max_step_rad)


def _mitred_outline(v: FloatArray, distance_m: float, max_step_rad: float) -> FloatArray:
    """The offset outline of counter-clockwise vertices with round convex and mitred concave corners."""
    n = v.shape[0]
    d = np.roll(v, -1, axis=0) - v  # edge i: v[i] -> v[i+1]
    ln = np.hypot(d[:, 0], d[:, 1])
    nrm = np.column_stack([d[:, 1], -d[:, 0]]) / ln[:, None]  # outward for ccw
    out: list[npt.ArrayLike] = []
    for i in range(n):
        p = i - 1  # edge into vertex i
        cr = d[p, 0] * d[i, 1] - d[p, 1] * d[i, 0]
        a0 = math.atan2(nrm[p, 1], nrm[p, 0])
        a1 = math.atan2(nrm[i, 1], nrm[i, 0])
        if cr > 0:  # convex: arc from the previous edge's normal to the next one's (counter-clockwise)
            sweep = (a1 - a0) % (2.0 * math.pi)
            m = max(1, math.ceil(sweep / max_step_rad))
            for t in np.linspace(0.0, sweep, m + 1):
                out.append(v[i] + distance_m * np.array([math.cos(a0 + t), math.sin(a0 + t)]))
        else:  # concave (or straight): miter
            bis = nrm[p] + nrm[i]
            nb = math.hypot(bis[0], bis[1])
            if nb < 1e-12:
                out.append(v[i] + distance_m * nrm[i])
                continue
            bis = bis / nb
            cos_half = float(bis @ nrm[i])
            out.append(v[i] + distance_m / max(cos_half, 1e-6) * bis)
    return np.asarray(out, dtype=np.float64)


def _buffered_outline(v: FloatArray, distance_m: float, max_step_rad: float) -> FloatArray:
    """The outer ring of shapely's round-joined buffer of the polygon, counter-clockwise, not closed."""
    import shapely

    region = shapely.Polygon(v).buffer(distance_m, quad_segs=max(1, math.ceil(0.5 * math.pi / max_step_rad)))
    if isinstance(region, shapely.MultiPolygon):  # vertices that are not simple in the local plane: the largest part
        region = max(region.geoms, key=lambda g: g.area)
    ring = np.asarray(region.exterior.coords, dtype=np.float64)[:-1, :2]
    return ring if signed_area(ring) > 0 else ring[::-1].copy()
