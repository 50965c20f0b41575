"""Exact collision tests against the inflated circles, the region and the polygons (numba, nopython).

The zones, the region and the grid index come in a :class:`~gcsplan.planner._kernels.scene.Scene`;
the grid test (:func:`seg_free`) gives exactly the answer of the loop over every zone
(:func:`segment_is_free`) while testing only the zones listed in the cells a segment can touch. Long
lines walk the cells they cross (one walk, :func:`_line_blocked`, for both the strict segment test
and the permissive test of the lower bounds, :func:`line_free_lb`).

:func:`seg_free_grid`, :func:`point_free_grid` and :func:`path_free_grid` take the arrays one by one,
for callers outside the planner (tests, benchmarks) that hold a grid's ``kernel_index()``.
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.dubins import WORD_SIGNS, dubins_normalise, dubins_words
from gcsplan.planner._kernels.geometry import INF, segment_bbox, segment_point_distance
from gcsplan.planner._kernels.polygon import GM_BASE, grid_poly_free
from gcsplan.planner._kernels.scene import Scene

#: below this many zones the segment test loops over all of them (cheaper than the grid)
GRID_MIN_ZONES = 64

# the zone test applied along a grid walk
TEST_SEGMENT = 0  # strict: a zone blocks when the segment comes within its radius (closed disc)
TEST_LINE_LB = 1  # permissive: the open disc of radius r - tol, two zones skipped (lower bounds)


@jit
def grid_build(zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, gm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists (starts, items) of the zones whose padded bounding box overlaps each cell."""
    x0, y0, cs, nx, ny = _grid_meta(gm)
    pad = 1e-6 * cs
    n = zx.shape[0]
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for j in range(n):
        i0, i1, k0, k1 = _zone_cells(zx[j], zy[j], zr[j], pad, x0, y0, cs, nx, ny)
        for i in range(i0, i1 + 1):
            for k in range(k0, k1 + 1):
                counts[i * ny + k + 1] += 1
    starts = np.cumsum(counts)
    items = np.empty(starts[-1], dtype=np.int64)
    fill = starts[:-1].copy()
    for j in range(n):
        i0, i1, k0, k1 = _zone_cells(zx[j], zy[j], zr[j], pad, x0, y0, cs, nx, ny)
        for i in range(i0, i1 + 1):
            for k in range(k0, k1 + 1):
                c = i * ny + k
                items[fill[c]] = j
                fill[c] += 1
    return starts, items


@jit
def _zone_cells(x: float, y: float, r: float, pad: float, x0: float, y0: float, cs: float, nx: int, ny: int
                ) -> tuple[int, int, int, int]:
    """The cell range (i0, i1, k0, k1) of a zone's padded bounding box."""
    i0 = max(0, math.floor((x - r - pad - x0) / cs))
    i1 = min(nx - 1, math.floor((x + r + pad - x0) / cs))
    k0 = max(0, math.floor((y - r - pad - y0) / cs))
    k1 = min(ny - 1, math.floor((y + r + pad - y0) / cs))
    return i0, i1, k0, k1


@jit
def _grid_meta(gm: np.ndarray) -> tuple[float, float, float, int, int]:
    """(x0, y0, cell, nx, ny) of a grid meta array."""
    return gm[0], gm[1], gm[2], int(gm[3]), int(gm[4])


@jit
def _next_query(stamp: np.ndarray) -> int:
    q = int(stamp[-1]) + 1
    stamp[-1] = q
    return q


@jit
def _cell_range(lo: float, hi: float, o: float, cs: float, nmax: int) -> tuple[int, int]:
    a = math.floor((lo - o) / cs)
    b = math.floor((hi - o) / cs)
    return max(a, 0), min(b, nmax - 1)


@jit
def _outside_region(region: np.ndarray, box: tuple[float, float, float, float]) -> bool:
    return bool(box[0] < region[0] or box[1] > region[1] or box[2] < region[2] or box[3] > region[3])


@jit
def _zone_blocks(zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, j: int, x: float, y: float, yaw: float,
                 k: float, length: float, box: tuple[float, float, float, float]) -> bool:
    """Zone ``j`` comes within its radius of the segment (cheap reject: its disc misses the bbox)."""
    r = zr[j]
    if zx[j] + r < box[0] or zx[j] - r > box[1] or zy[j] + r < box[2] or zy[j] - r > box[3]:
        return False
    return bool(segment_point_distance(x, y, yaw, k, length, zx[j], zy[j]) <= r)


@jit
def _any_zone_blocks(zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, x: float, y: float, yaw: float, k: float,
                     length: float, box: tuple[float, float, float, float]) -> bool:
    for j in range(zx.shape[0]):  # noqa: SIM110 (a generator does not compile in nopython mode)
        if _zone_blocks(zx, zy, zr, j, x, y, yaw, k, length, box):
            return True
    return False


@jit
def segment_is_free(
    x: float, y: float, yaw: float, k: float, length: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
) -> bool:
    """True when the whole segment keeps a distance strictly greater than ``zr`` from every centre
    and stays inside ``region`` = [xmin, xmax, ymin, ymax] (every zone tested, no grid)."""
    box = segment_bbox(x, y, yaw, k, length)
    if _outside_region(region, box):
        return False
    return not _any_zone_blocks(zx, zy, zr, x, y, yaw, k, length, box)


@jit
def _line_blocked(s: Scene, x: float, y: float, ux: float, uy: float, ex: float, ey: float, q: int, test: int,
                  yaw: float, k: float, length: float, box: tuple[float, float, float, float],
                  skip1: int, skip2: int, tol: float) -> bool:
    """Walk the cells crossed by the line from (x, y) to (ex, ey), direction (ux, uy) (Amanatides &
    Woo), and their neighbours (against rounding at cell corners); True as soon as a zone listed
    there, not yet seen in query ``q``, fails test ``test`` (TEST_SEGMENT or TEST_LINE_LB) of the segment
    (x, y, yaw, k, length)."""
    x0, y0, cs, nx, ny = _grid_meta(s.gm)
    ix = math.floor((x - x0) / cs)
    iy = math.floor((y - y0) / cs)
    jx = math.floor((ex - x0) / cs)
    jy = math.floor((ey - y0) / cs)
    sx = 1 if ux > 0 else -1
    sy = 1 if uy > 0 else -1
    if abs(ux) > 1e-15:
        tdx = cs / abs(ux)
        tmx = (x0 + (ix + (1 if sx > 0 else 0)) * cs - x) / ux
    else:
        tdx = INF
        tmx = INF
    if abs(uy) > 1e-15:
        tdy = cs / abs(uy)
        tmy = (y0 + (iy + (1 if sy > 0 else 0)) * cs - y) / uy
    else:
        tdy = INF
        tmy = INF
    steps = abs(jx - ix) + abs(jy - iy) + 1
    gs = s.gs  # locals: LLVM does not hoist the field loads past the stamp writes
    gi = s.gi
    stamp = s.stamp
    zx = s.zx
    zy = s.zy
    zr = s.zr
    for _ in range(steps):
        for ddx in range(-1, 2):
            cx_ = ix + ddx
            if cx_ < 0 or cx_ >= nx:
                continue
            for ddy in range(-1, 2):
                cy_ = iy + ddy
                if cy_ < 0 or cy_ >= ny:
                    continue
                c = cx_ * ny + cy_
                for p in range(gs[c], gs[c + 1]):
                    j = gi[p]
                    if stamp[j] == q:
                        continue
                    stamp[j] = q
                    if test == TEST_SEGMENT:
                        if _zone_blocks(zx, zy, zr, j, x, y, yaw, k, length, box):
                            return True
                    elif j != skip1 and j != skip2:
                        r = zr[j] - tol
                        if r > 0.0 and segment_point_distance(x, y, yaw, 0.0, length, zx[j], zy[j]) < r:
                            return True
        if ix == jx and iy == jy:
            break
        if tmx < tmy:
            tmx += tdx
            ix += sx
        else:
            tmy += tdy
            iy += sy
    return False


@jit
def seg_free(x: float, y: float, yaw: float, k: float, length: float, s: Scene) -> bool:
    """Same answer as :func:`segment_is_free`, testing only the zones listed in the cells the
    segment can touch: its bounding box for arcs and short lines, the cells it crosses (and their
    neighbours) for long lines. Polygons packed after the grid meta
    (:func:`gcsplan.planner._kernels.polygon.grid_poly_free`) are tested first; a grid without them
    skips that test."""
    box = segment_bbox(x, y, yaw, k, length)
    if _outside_region(s.region, box):
        return False
    if s.gm.shape[0] > GM_BASE and not grid_poly_free(x, y, yaw, k, length, s.gm, box[0], box[1], box[2], box[3]):
        return False
    if s.zx.shape[0] <= GRID_MIN_ZONES:
        # a handful of zones: the plain loop is cheaper than walking the grid
        return not _any_zone_blocks(s.zx, s.zy, s.zr, x, y, yaw, k, length, box)
    cs = s.gm[2]
    q = _next_query(s.stamp)
    if abs(k) < 1e-12 and length > 2.0 * cs:
        ux = math.cos(yaw)
        uy = math.sin(yaw)
        return not _line_blocked(s, x, y, ux, uy, x + length * ux, y + length * uy, q, TEST_SEGMENT,
                                 yaw, k, length, box, -1, -1, 0.0)
    ny = int(s.gm[4])
    i0, i1 = _cell_range(box[0], box[1], s.gm[0], cs, int(s.gm[3]))
    k0, k1 = _cell_range(box[2], box[3], s.gm[1], cs, ny)
    gs = s.gs  # locals: LLVM does not hoist the field loads past the stamp writes
    gi = s.gi
    stamp = s.stamp
    zx = s.zx
    zy = s.zy
    zr = s.zr
    for i in range(i0, i1 + 1):
        for kk in range(k0, k1 + 1):
            c = i * ny + kk
            for p in range(gs[c], gs[c + 1]):
                j = gi[p]
                if stamp[j] == q:
                    continue
                stamp[j] = q
                if _zone_blocks(zx, zy, zr, j, x, y, yaw, k, length, box):
                    return False
    return True


@jit
def point_free(px: float, py: float, s: Scene, shrink: float, skip: int) -> bool:
    """True when (px, py) is not strictly inside any zone other than ``skip`` (radii reduced by
    ``shrink``; a positive ``shrink`` makes the test permissive)."""
    x0, y0, cs, nx, ny = _grid_meta(s.gm)
    ix = math.floor((px - x0) / cs)
    iy = math.floor((py - y0) / cs)
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return True
    c = ix * ny + iy
    zx = s.zx
    zy = s.zy
    zr = s.zr
    gi = s.gi
    for p in range(s.gs[c], s.gs[c + 1]):
        j = gi[p]
        if j == skip:
            continue
        r = zr[j] - shrink
        dx = px - zx[j]
        dy = py - zy[j]
        if dx * dx + dy * dy < r * r:
            return False
    return True


@jit
def line_free_lb(ax: float, ay: float, bx: float, by: float, skip1: int, skip2: int, s: Scene, tol: float) -> bool:
    """True when the segment a-b does not enter the open interior of any zone (radii reduced by
    ``tol``) other than ``skip1``/``skip2`` (the circles it is tangent to). Permissive by design:
    it is used for lower bounds and for proofs of separation, where grazing must count as free."""
    length = math.hypot(bx - ax, by - ay)
    if length <= 0.0:
        return point_free(ax, ay, s, tol, skip1)
    yaw = math.atan2(by - ay, bx - ax)
    q = _next_query(s.stamp)
    ux = (bx - ax) / length
    uy = (by - ay) / length
    return not _line_blocked(s, ax, ay, ux, uy, bx, by, q, TEST_LINE_LB, yaw, 0.0, length, (0.0, 0.0, 0.0, 0.0),
                             skip1, skip2, tol)


@jit
def dubins_path_free(x0: float, y0: float, yaw0: float, word: int, t: float, p: float, q: float, radius: float,
                     s: Scene) -> bool:
    """Exact continuous check of a Dubins path (word index, normalised part lengths t, p, q)."""
    x = x0
    y = y0
    yaw = yaw0
    for j in range(3):
        if j == 0:
            seg_len = t * radius
        elif j == 1:
            seg_len = p * radius
        else:
            seg_len = q * radius
        if seg_len <= 0.0:
            continue
        sgn = WORD_SIGNS[word, j]
        k = sgn / radius
        if not seg_free(x, y, yaw, k, seg_len, s):
            return False
        if sgn == 0:
            x += seg_len * math.cos(yaw)
            y += seg_len * math.sin(yaw)
        else:
            yaw1 = yaw + k * seg_len
            x += (math.sin(yaw1) - math.sin(yaw)) / k
            y += (math.cos(yaw) - math.cos(yaw1)) / k
            yaw = yaw1
    return True


@jit
def dubins_free_best(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float,
                     s: Scene, work: np.ndarray, limit: float) -> tuple[int, float]:
    """The shortest collision-free Dubins word shorter than ``limit`` (metres): (index, length), or
    (-1, inf). ``work`` (6, 3) receives the normalised parts of every word."""
    d, a, b = dubins_normalise(x0, y0, yaw0, x1, y1, yaw1, radius)
    dubins_words(d, a, b, work)
    lens = np.empty(6)
    for i in range(6):
        if math.isnan(work[i, 0]):
            lens[i] = INF
        else:
            lens[i] = (work[i, 0] + work[i, 1] + work[i, 2]) * radius
    order = np.argsort(lens)
    for oi in range(6):
        i = order[oi]
        if not lens[i] < limit:
            break
        if dubins_path_free(x0, y0, yaw0, i, work[i, 0], work[i, 1], work[i, 2], radius, s):
            return i, lens[i]
    return -1, INF


# ----------------------------------------------------------------------------------------------
# the same tests with the arrays one by one (tests, benchmarks)


@jit
def seg_free_grid(
    x: float, y: float, yaw: float, k: float, length: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
) -> bool:
    """:func:`seg_free` with the scene's arrays one by one."""
    return seg_free(x, y, yaw, k, length, Scene(zx, zy, zr, region, gm, gs, gi, stamp))


@jit
def point_free_grid(px: float, py: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, shrink: float, skip: int) -> bool:
    """:func:`point_free` with the scene's arrays one by one (no region or scratch needed)."""
    return point_free(px, py, Scene(zx, zy, zr, np.empty(0), gm, gs, gi, np.empty(0, dtype=np.int64)), shrink, skip)


@jit
def path_free_grid(
    x0: float, y0: float, yaw0: float, word: int, t: float, p: float, q: float, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
) -> bool:
    """:func:`dubins_path_free` with the scene's arrays one by one."""
    return dubins_path_free(x0, y0, yaw0, word, t, p, q, radius, Scene(zx, zy, zr, region, gm, gs, gi, stamp))
