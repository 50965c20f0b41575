"""Polygonal no-fly zones in the local plane and their packed form for the compiled kernels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gcsplan.planner import _kernels as _k
from gcsplan.units import FloatArray
from gcsplan.zones import PolygonZone


def ccw_vertices(vertices_m: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """The vertices in counter-clockwise order."""
    v = list(vertices_m)
    area = 0.0
    for i in range(len(v)):
        x0, y0 = v[i]
        x1, y1 = v[(i + 1) % len(v)]
        area += x0 * y1 - x1 * y0
    return tuple(v) if area > 0 else tuple(reversed(v))


@dataclass(frozen=True, slots=True)
class PackedPolygons:
    """Flat edge arrays (CSR by polygon) for :mod:`gcsplan.planner._kernels.polygon`."""

    ex0: FloatArray
    ey0: FloatArray
    ex1: FloatArray
    ey1: FloatArray
    start: npt.NDArray[np.int64]
    count: int
    margin_m: float
    box: FloatArray  # (4 P,) margin-grown bounding boxes (xmin, xmax, ymin, ymax) per polygon

    @classmethod
    def build(cls, polygons: Sequence[PolygonZone], margin_m: float) -> PackedPolygons:
        """Pack ``polygons``; with none, arrays of length 0 (the kernels then do nothing)."""
        xs0: list[float] = []
        ys0: list[float] = []
        xs1: list[float] = []
        ys1: list[float] = []
        start = [0]
        box = np.zeros((len(polygons), 4))
        for p, poly in enumerate(polygons):
            v = poly.vertices_m
            for i in range(len(v)):
                xs0.append(v[i][0])
                ys0.append(v[i][1])
                xs1.append(v[(i + 1) % len(v)][0])
                ys1.append(v[(i + 1) % len(v)][1])
            start.append(len(xs0))
            x0, x1, y0, y1 = poly.bounds()
            box[p] = (x0 - margin_m, x1 + margin_m, y0 - margin_m, y1 + margin_m)
        f = np.float64
        return cls(np.array(xs0, dtype=f), np.array(ys0, dtype=f), np.array(xs1, dtype=f), np.array(ys1, dtype=f),
                   np.array(start, dtype=np.int64), len(polygons), float(margin_m), box.reshape(-1))

    def meta_tail(self) -> FloatArray:
        """The floats appended to a zone grid's meta array (layout in ``_kernels.polygon.grid_poly_free``);
        empty without polygons, so a circle-only grid is unchanged."""
        if self.count == 0:
            return np.zeros(0)
        head = np.array([self.margin_m, float(self.count), float(self.ex0.size)])
        return np.concatenate([head, self.start.astype(np.float64), self.box, self.ex0, self.ey0, self.ex1,
                               self.ey1])

    def kernel_args(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, npt.NDArray[np.int64], int,
                                   float, FloatArray]:
        """(ex0, ey0, ex1, ey1, start, count, margin, box) in the kernels' argument order."""
        return self.ex0, self.ey0, self.ex1, self.ey1, self.start, self.count, self.margin_m, self.box

    def containing(self, x_m: float, y_m: float) -> int:
        """Index of a polygon the point is inside of or within the margin of, else -1."""
        if self.count == 0:
            return -1
        return int(_k.point_is_free_poly(x_m, y_m, self.ex0, self.ey0, self.ex1, self.ey1, self.start, self.count,
                                         self.margin_m))

    def boundary_distance(self, index: int, x_m: float, y_m: float) -> float:
        """Distance from a point to polygon ``index``'s boundary."""
        lo, hi = int(self.start[index]), int(self.start[index + 1])
        return min(_k.point_edge_distance(x_m, y_m, float(self.ex0[i]), float(self.ey0[i]), float(self.ex1[i]),
                                          float(self.ey1[i])) for i in range(lo, hi))

    def segment_is_free(self, x_m: float, y_m: float, yaw_rad: float, curvature_1pm: float, length_m: float
                        ) -> bool:
        """The compiled test for one segment (bounding box from its end points and arc extremes)."""
        if self.count == 0:
            return True
        bx0, bx1, by0, by1 = _k.segment_bbox(x_m, y_m, yaw_rad, curvature_1pm, length_m)
        return bool(_k.segment_is_free_poly(x_m, y_m, yaw_rad, curvature_1pm, length_m, *self.kernel_args(),
                                            bx0, bx1, by0, by1))


def empty_packed() -> PackedPolygons:
    """No polygons."""
    return PackedPolygons.build((), 0.0)


def extent(polygons: Sequence[PolygonZone], margin_m: float) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of all polygons grown by the margin; infinities when there are none."""
    if not polygons:
        return math.inf, -math.inf, math.inf, -math.inf
    b = np.array([p.bounds() for p in polygons])
    return (float(b[:, 0].min()) - margin_m, float(b[:, 1].max()) + margin_m,
            float(b[:, 2].min()) - margin_m, float(b[:, 3].max()) + margin_m)
