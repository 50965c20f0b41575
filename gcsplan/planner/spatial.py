"""A uniform grid of candidate zone lists: the spatial index of the collision tests.

Built once per problem; the compiled kernels take its arrays (CSR lists per cell) and test only the
zones listed in the cells a segment can touch, so a check costs about the same with 5 zones or 500.
The answers are identical to a loop over every zone (see :mod:`gcsplan.planner._kernels.collision`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gcsplan.planner import _kernels as _k
from gcsplan.planner.polygon_pack import PackedPolygons
from gcsplan.units import FloatArray

IntArray = npt.NDArray[np.int64]

#: at most this many cells, whatever the scene
MAX_CELLS = 262_144

_UNBOUNDED = np.array([-math.inf, math.inf, -math.inf, math.inf])


@dataclass(frozen=True, slots=True, kw_only=True)
class ZoneGrid:
    """Inflated circles and the grid that lists, per cell, the circles whose bounding box meets it.

    ``meta`` is ``[x0_m, y0_m, cell_m, nx, ny]``; ``starts``/``items`` are the CSR lists; ``stamp``
    is scratch space of the kernels (one query counter plus one slot per zone).
    """

    zx: FloatArray
    zy: FloatArray
    zr: FloatArray
    meta: FloatArray
    starts: IntArray
    items: IntArray
    stamp: IntArray

    @classmethod
    def build(
        cls, zx: FloatArray, zy: FloatArray, zr: FloatArray,
        bounds: tuple[float, float, float, float], cell_m: float | None = None,
        polygons: PackedPolygons | None = None,
    ) -> ZoneGrid:
        """Index circles ``(zx, zy, zr)`` (inflated radii, metres) over ``bounds`` = (xmin, xmax, ymin, ymax).

        ``cell_m`` defaults to about the median radius, coarser when the area holds few zones.
        ``polygons`` (margin included) ride along after the five meta values, so every kernel that
        takes the grid also tests them; without polygons ``meta`` is unchanged.
        """
        zx = np.ascontiguousarray(zx, dtype=np.float64)
        zy = np.ascontiguousarray(zy, dtype=np.float64)
        zr = np.ascontiguousarray(zr, dtype=np.float64)
        x0, x1, y0, y1 = (float(b) for b in bounds)
        if zx.size:
            x0 = min(x0, float((zx - zr).min()))
            x1 = max(x1, float((zx + zr).max()))
            y0 = min(y0, float((zy - zr).min()))
            y1 = max(y1, float((zy + zr).max()))
        w = max(x1 - x0, 1.0)
        h = max(y1 - y0, 1.0)
        if cell_m is None:
            n = int(zx.size)
            med = float(np.median(zr)) if n else max(w, h)
            cell_m = max(med, math.sqrt(w * h / (2.0 * n + 1.0)))
        cell_m = max(float(cell_m), math.sqrt(w * h / MAX_CELLS))
        nx = max(1, math.ceil(w / cell_m))
        ny = max(1, math.ceil(h / cell_m))
        meta = np.array([x0, y0, cell_m, nx, ny], dtype=np.float64)
        starts, items = _k.grid_build(zx, zy, zr, meta)
        if polygons is not None and polygons.count:
            meta = np.concatenate([meta, polygons.meta_tail()])
        stamp = np.zeros(zx.size + 1, dtype=np.int64)
        return cls(zx=zx, zy=zy, zr=zr, meta=meta, starts=starts, items=items, stamp=stamp)

    def kernel_index(self) -> tuple[FloatArray, IntArray, IntArray, IntArray]:
        """``(meta, starts, items, stamp)``, the index arguments of the kernels that take arrays one by one."""
        return (self.meta, self.starts, self.items, self.stamp)

    def kernel_scene(self, region: FloatArray | None = None) -> _k.Scene:
        """The kernels' :class:`~gcsplan.planner._kernels.scene.Scene` of these circles in ``region``
        ([xmin, xmax, ymin, ymax]; unbounded by default, for the kernels that do not test it)."""
        reg = _UNBOUNDED if region is None else np.ascontiguousarray(region, dtype=np.float64)
        return _k.Scene(self.zx, self.zy, self.zr, reg, self.meta, self.starts, self.items, self.stamp)

    @property
    def n_zones(self) -> int:
        """Number of circles."""
        return int(self.zx.size)
