"""Compiled geometry and search kernels (numba, nopython).

Pure functions on floats and arrays only: no I/O, no globals, no Python objects. They are the
single implementation of Dubins words, exact segment/circle distances and the weighted A*;
the public modules (``dubins``, ``collision``, ``search``) wrap them in typed value objects.

Dubins words follow Shkel & Lumelsky in radius-normalised units: ``d`` is the distance over the
radius, ``alpha``/``beta`` the start/goal yaw relative to the start→goal line (Eq. 22). Word index
order: 0 LSL, 1 RSR, 2 LSR, 3 RSL, 4 RLR, 5 LRL.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

from gcsplan.planner._kernels_poly import GM_BASE, grid_poly_free

TWO_PI = 2.0 * math.pi
DUBINS_ZERO = -1e-10
INF = np.inf

#: turn direction (+1 left, 0 straight, -1 right) of the three parts of each word
WORD_SIGNS = np.array(
    [[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [-1, 1, -1], [1, -1, 1]], dtype=np.int64
)

# search status codes (mirrored by search.PlanStatus)
ST_SOLVED = 0
ST_OPEN_EXHAUSTED = 1
ST_NODE_LIMIT = 2
ST_CANCELLED = 3

# slots of the shared progress array (written by the kernel, read by another thread)
PR_EXPANDED = 0
PR_GENERATED = 1
PR_OPEN = 2
PR_BEST_F = 3
PR_CANCEL = 4
PR_SIZE = 5

jit = numba.njit(cache=True, fastmath=False, nogil=True)


@jit
def mod2pi(a: float) -> float:
    """a mod 2pi in [0, 2pi), with values within 1e-10 rad of a full turn snapped to 0 (as OMPL does)."""
    if a < 0.0 and a > -1e-10:
        return 0.0
    r = a - TWO_PI * math.floor(a / TWO_PI)
    if TWO_PI - r < 1e-10:
        r = 0.0
    return r


@jit
def wrap_pi(a: float) -> float:
    return mod2pi(a + math.pi) - math.pi


@jit
def _word_end_error(d: float, alpha: float, beta: float, word: int, t: float, p: float, q: float) -> float:
    """Position + heading miss of a word in the normalised frame (start (0,0,alpha), goal (d,0,beta))."""
    x = 0.0
    y = 0.0
    h = alpha
    for j in range(3):
        seg = t if j == 0 else (p if j == 1 else q)
        sgn = WORD_SIGNS[word, j]
        if sgn == 0:
            x += seg * math.cos(h)
            y += seg * math.sin(h)
        else:
            h1 = h + sgn * seg
            x += sgn * (math.sin(h1) - math.sin(h))
            y += sgn * (math.cos(h) - math.cos(h1))
            h = h1
    return math.hypot(x - d, y) + abs(wrap_pi(h - beta))


@jit
def _single_arc_fix(d: float, alpha: float, beta: float, word: int, out: np.ndarray) -> None:
    """LSL/RSR whose straight part vanishes: the split of the turn between t and q is then numerically
    arbitrary and may add a full circle. Try the single-arc split and keep it when it reaches the goal."""
    if out[word, 1] > 1e-6:
        return
    turn = mod2pi(beta - alpha) if word == 0 else mod2pi(alpha - beta)
    if turn + out[word, 1] >= out[word, 0] + out[word, 1] + out[word, 2]:
        return
    if _word_end_error(d, alpha, beta, word, turn, out[word, 1], 0.0) <= 1e-9:
        out[word, 0] = turn
        out[word, 2] = 0.0


@jit
def dubins_words(d: float, alpha: float, beta: float, out: np.ndarray) -> None:
    """Fill ``out`` (6, 3) with normalised (t, p, q) for each word; NaN where a word does not exist."""
    sa = math.sin(alpha)
    sb = math.sin(beta)
    ca = math.cos(alpha)
    cb = math.cos(beta)
    cab = math.cos(alpha - beta)
    for i in range(6):
        for j in range(3):
            out[i, j] = np.nan
    # LSL
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if tmp >= DUBINS_ZERO:
        th = math.atan2(cb - ca, d + sa - sb)
        out[0, 0] = mod2pi(-alpha + th)
        out[0, 1] = math.sqrt(max(tmp, 0.0))
        out[0, 2] = mod2pi(beta - th)
        _single_arc_fix(d, alpha, beta, 0, out)
    # RSR
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if tmp >= DUBINS_ZERO:
        th = math.atan2(ca - cb, d - sa + sb)
        out[1, 0] = mod2pi(alpha - th)
        out[1, 1] = math.sqrt(max(tmp, 0.0))
        out[1, 2] = mod2pi(-beta + th)
        _single_arc_fix(d, alpha, beta, 1, out)
    # LSR
    tmp = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if tmp >= DUBINS_ZERO:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out[2, 0] = mod2pi(-alpha + th)
        out[2, 1] = p
        out[2, 2] = mod2pi(-beta + th)
    # RSL
    tmp = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if tmp >= DUBINS_ZERO:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out[3, 0] = mod2pi(alpha - th)
        out[3, 1] = p
        out[3, 2] = mod2pi(beta - th)
    # RLR
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1.0:
        p = TWO_PI - math.acos(tmp)
        th = math.atan2(ca - cb, d - sa + sb)
        t = mod2pi(alpha - th + 0.5 * p)
        out[4, 0] = t
        out[4, 1] = p
        out[4, 2] = mod2pi(alpha - beta - t + p)
    # LRL
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1.0:
        p = TWO_PI - math.acos(tmp)
        th = math.atan2(-ca + cb, d + sa - sb)
        t = mod2pi(-alpha + th + 0.5 * p)
        out[5, 0] = t
        out[5, 1] = p
        out[5, 2] = mod2pi(beta - alpha - t + p)


@jit
def dubins_normalise(
    x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float
) -> tuple[float, float, float]:
    dx = (x1 - x0) / radius
    dy = (y1 - y0) / radius
    d = math.sqrt(dx * dx + dy * dy)
    th = mod2pi(math.atan2(dy, dx)) if d > 0.0 else 0.0
    return d, mod2pi(yaw0 - th), mod2pi(yaw1 - th)


@jit
def dubins_shortest(
    x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float,
    work: np.ndarray,
) -> tuple[int, float]:
    """Index of the shortest word and its length in metres; ``work`` is a (6, 3) scratch array."""
    d, a, b = dubins_normalise(x0, y0, yaw0, x1, y1, yaw1, radius)
    dubins_words(d, a, b, work)
    best = -1
    best_len = INF
    for i in range(6):
        if not math.isnan(work[i, 0]):
            s = work[i, 0] + work[i, 1] + work[i, 2]
            if s < best_len:
                best_len = s
                best = i
    return best, best_len * radius


# ----------------------------------------------------------------------------------------------
# exact distance from a point to a constant-curvature segment


@jit
def segment_point_distance(
    x: float, y: float, yaw: float, k: float, length: float, px: float, py: float
) -> float:
    """Exact minimum distance from point (px, py) to the segment starting at (x, y, yaw)."""
    if abs(k) < 1e-12:
        ux = math.cos(yaw)
        uy = math.sin(yaw)
        t = (px - x) * ux + (py - y) * uy
        if t < 0.0:
            t = 0.0
        elif t > length:
            t = length
        ex = px - (x + t * ux)
        ey = py - (y + t * uy)
        return math.sqrt(ex * ex + ey * ey)
    r = 1.0 / k
    cx = x - r * math.sin(yaw)
    cy = y + r * math.cos(yaw)
    rad = abs(r)
    vx = px - cx
    vy = py - cy
    dc = math.sqrt(vx * vx + vy * vy)
    sweep = k * length
    phi0 = math.atan2(y - cy, x - cx)
    if dc > 0.0:
        phic = math.atan2(vy, vx)
        rel = mod2pi(phic - phi0) if sweep >= 0.0 else mod2pi(phi0 - phic)
        if rel <= abs(sweep):
            return abs(dc - rad)
    else:
        return rad
    # closest is an end point
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    d0 = math.sqrt((px - x) ** 2 + (py - y) ** 2)
    d1 = math.sqrt((px - x1) ** 2 + (py - y1) ** 2)
    return min(d0, d1)


@jit
def segment_bbox(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float, float]:
    """Exact axis-aligned bounding box (xmin, xmax, ymin, ymax) of a segment."""
    if abs(k) < 1e-12:
        x1 = x + length * math.cos(yaw)
        y1 = y + length * math.sin(yaw)
        return min(x, x1), max(x, x1), min(y, y1), max(y, y1)
    sweep = k * length
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    xmin = min(x, x1)
    xmax = max(x, x1)
    ymin = min(y, y1)
    ymax = max(y, y1)
    r = 1.0 / k
    cx = x - r * math.sin(yaw)
    cy = y + r * math.cos(yaw)
    rad = abs(r)
    phi0 = math.atan2(y - cy, x - cx)
    for q in range(4):
        ang = q * 0.5 * math.pi
        rel = mod2pi(ang - phi0) if sweep >= 0.0 else mod2pi(phi0 - ang)
        if rel <= abs(sweep):
            ex = cx + rad * math.cos(ang)
            ey = cy + rad * math.sin(ang)
            xmin = min(xmin, ex)
            xmax = max(xmax, ex)
            ymin = min(ymin, ey)
            ymax = max(ymax, ey)
    return xmin, xmax, ymin, ymax


@jit
def segment_is_free(
    x: float, y: float, yaw: float, k: float, length: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
) -> bool:
    """True when the whole segment keeps a distance strictly greater than ``zr`` from every centre
    and stays inside ``region`` = [xmin, xmax, ymin, ymax]."""
    bx0, bx1, by0, by1 = segment_bbox(x, y, yaw, k, length)
    if bx0 < region[0] or bx1 > region[1] or by0 < region[2] or by1 > region[3]:
        return False
    # cheap reject: a zone whose inflated disc does not touch the bbox cannot collide
    for i in range(zx.shape[0]):
        r = zr[i]
        if zx[i] + r < bx0 or zx[i] - r > bx1 or zy[i] + r < by0 or zy[i] - r > by1:
            continue
        if segment_point_distance(x, y, yaw, k, length, zx[i], zy[i]) <= r:
            return False
    return True


@jit
def dubins_path_is_free(
    x0: float, y0: float, yaw0: float, word: int, params: np.ndarray, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
) -> bool:
    x = x0
    y = y0
    yaw = yaw0
    for j in range(3):
        seg_len = params[j] * radius
        if seg_len <= 0.0:
            continue
        k = WORD_SIGNS[word, j] / radius
        if not segment_is_free(x, y, yaw, k, seg_len, zx, zy, zr, region):
            return False
        if WORD_SIGNS[word, j] == 0:
            x += seg_len * math.cos(yaw)
            y += seg_len * math.sin(yaw)
        else:
            yaw1 = yaw + k * seg_len
            x += (math.sin(yaw1) - math.sin(yaw)) / k
            y += (math.cos(yaw) - math.cos(yaw1)) / k
            yaw = yaw1
    return True


# ----------------------------------------------------------------------------------------------
# spatial index: a uniform grid of candidate zone lists
#
# A grid is the tuple (gm, gs, gi, stamp):
#   gm    float (5,): x0, y0, cell, nx, ny of a uniform grid of square cells;
#   gs    int64 (nx*ny + 1,), gi int64: CSR lists of the zones whose (slightly padded) bounding box
#         overlaps each cell, cell (ix, iy) at row ix * ny + iy;
#   stamp int64 (n + 1,): scratch to test each zone once per query (last slot: query counter).
# A zone that can touch a segment is listed in a cell the segment passes through, so testing the
# zones listed in those cells gives exactly the answer of the loop over all zones, at a cost that
# does not grow with the number of zones far from the segment.

#: below this many zones the segment test loops over all of them (cheaper than the grid)
GRID_MIN_ZONES = 64


@jit
def grid_build(zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, gm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists (starts, items) of the zones whose padded bounding box overlaps each cell."""
    x0 = gm[0]
    y0 = gm[1]
    cs = gm[2]
    nx = int(gm[3])
    ny = int(gm[4])
    pad = 1e-6 * cs
    n = zx.shape[0]
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for j in range(n):
        i0 = max(0, math.floor((zx[j] - zr[j] - pad - x0) / cs))
        i1 = min(nx - 1, math.floor((zx[j] + zr[j] + pad - x0) / cs))
        k0 = max(0, math.floor((zy[j] - zr[j] - pad - y0) / cs))
        k1 = min(ny - 1, math.floor((zy[j] + zr[j] + pad - y0) / cs))
        for i in range(i0, i1 + 1):
            for k in range(k0, k1 + 1):
                counts[i * ny + k + 1] += 1
    starts = np.cumsum(counts)
    items = np.empty(starts[-1], dtype=np.int64)
    fill = starts[:-1].copy()
    for j in range(n):
        i0 = max(0, math.floor((zx[j] - zr[j] - pad - x0) / cs))
        i1 = min(nx - 1, math.floor((zx[j] + zr[j] + pad - x0) / cs))
        k0 = max(0, math.floor((zy[j] - zr[j] - pad - y0) / cs))
        k1 = min(ny - 1, math.floor((zy[j] + zr[j] + pad - y0) / cs))
        for i in range(i0, i1 + 1):
            for k in range(k0, k1 + 1):
                c = i * ny + k
                items[fill[c]] = j
                fill[c] += 1
    return starts, items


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
def _zone_blocks(x: float, y: float, yaw: float, k: float, length: float, j: int,
                 zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                 bx0: float, bx1: float, by0: float, by1: float) -> bool:
    r = zr[j]
    if zx[j] + r < bx0 or zx[j] - r > bx1 or zy[j] + r < by0 or zy[j] - r > by1:
        return False
    return bool(segment_point_distance(x, y, yaw, k, length, zx[j], zy[j]) <= r)


@jit
def seg_free_grid(
    x: float, y: float, yaw: float, k: float, length: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
) -> bool:
    """Same answer as :func:`segment_is_free`, testing only the zones listed in the cells the
    segment can touch: its bounding box for arcs and short lines, the cells it crosses (and their
    neighbours, against rounding at cell corners) for long lines. Polygons packed after the grid
    meta ``gm`` (:func:`gcsplan.planner._kernels_poly.grid_poly_free`) are tested first; a grid
    without them skips that test."""
    bx0, bx1, by0, by1 = segment_bbox(x, y, yaw, k, length)
    if bx0 < region[0] or bx1 > region[1] or by0 < region[2] or by1 > region[3]:
        return False
    if gm.shape[0] > GM_BASE and not grid_poly_free(x, y, yaw, k, length, gm, bx0, bx1, by0, by1):
        return False
    n = zx.shape[0]
    if n <= GRID_MIN_ZONES:
        # a handful of zones: the plain loop is cheaper than walking the grid
        for j in range(n):  # noqa: SIM110 (a generator does not compile in nopython mode)
            if _zone_blocks(x, y, yaw, k, length, j, zx, zy, zr, bx0, bx1, by0, by1):
                return False
        return True
    x0 = gm[0]
    y0 = gm[1]
    cs = gm[2]
    nx = int(gm[3])
    ny = int(gm[4])
    q = _next_query(stamp)
    if abs(k) < 1e-12 and length > 2.0 * cs:
        # walk the cells crossed by the line (Amanatides & Woo)
        ux = math.cos(yaw)
        uy = math.sin(yaw)
        ix = math.floor((x - x0) / cs)
        iy = math.floor((y - y0) / cs)
        jx = math.floor((x + length * ux - x0) / cs)
        jy = math.floor((y + length * uy - y0) / cs)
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
                        if _zone_blocks(x, y, yaw, k, length, j, zx, zy, zr, bx0, bx1, by0, by1):
                            return False
            if ix == jx and iy == jy:
                break
            if tmx < tmy:
                tmx += tdx
                ix += sx
            else:
                tmy += tdy
                iy += sy
        return True
    i0, i1 = _cell_range(bx0, bx1, x0, cs, nx)
    k0, k1 = _cell_range(by0, by1, y0, cs, ny)
    for i in range(i0, i1 + 1):
        for kk in range(k0, k1 + 1):
            c = i * ny + kk
            for p in range(gs[c], gs[c + 1]):
                j = gi[p]
                if stamp[j] == q:
                    continue
                stamp[j] = q
                if _zone_blocks(x, y, yaw, k, length, j, zx, zy, zr, bx0, bx1, by0, by1):
                    return False
    return True


@jit
def dubins_path_is_free_grid(
    x0: float, y0: float, yaw0: float, word: int, params: np.ndarray, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
) -> bool:
    """:func:`dubins_path_is_free` with the grid index (same answer)."""
    x = x0
    y = y0
    yaw = yaw0
    for j in range(3):
        seg_len = params[j] * radius
        if seg_len <= 0.0:
            continue
        k = WORD_SIGNS[word, j] / radius
        if not seg_free_grid(x, y, yaw, k, seg_len, zx, zy, zr, region, gm, gs, gi, stamp):
            return False
        if WORD_SIGNS[word, j] == 0:
            x += seg_len * math.cos(yaw)
            y += seg_len * math.sin(yaw)
        else:
            yaw1 = yaw + k * seg_len
            x += (math.sin(yaw1) - math.sin(yaw)) / k
            y += (math.cos(yaw) - math.cos(yaw1)) / k
            yaw = yaw1
    return True


# ----------------------------------------------------------------------------------------------
# weighted kinematic A*


@jit
def _key(x: float, y: float, yaw: float, xmin: float, ymin: float, cell: float, nh: int, ny: int) -> int:
    ix = max(0, (math.floor((x - xmin) / cell)))
    iy = max(0, (math.floor((y - ymin) / cell)))
    m = yaw - TWO_PI * math.floor(yaw / TWO_PI)
    ip = min(nh - 1, (math.floor(m / TWO_PI * nh)))
    return (ix * ny + iy) * nh + ip


@jit
def weighted_astar(
    start: np.ndarray, goal: np.ndarray, radius: float, prim_len: float, curvatures: np.ndarray,
    cell: float, n_headings: int, region: np.ndarray,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
    weight: float, connect_dist: float, node_limit: int, eps: float, progress: np.ndarray,
):
    """The paper's weighted kinematic A* (Eq. 15-26).

    Collisions are tested through the grid index ``(gm, gs, gi, stamp)`` of the zones
    (:func:`seg_free_grid`), which gives the answers of testing every zone.

    ``progress`` (PR_SIZE,) is updated every 64 expansions so another thread can show progress;
    setting ``progress[PR_CANCEL]`` to non-zero stops the search with ST_CANCELLED.

    Returns (status, final_node, word, dubins_params(3), node_x, node_y, node_yaw, node_g,
    node_parent, node_prim, trace(n_exp, 8), generated, open_size_at_end). ``trace`` rows are
    (node, x, y, yaw, g, h, f, open_size) per expanded node.
    """
    xmin = region[0]
    ymin = region[2]
    ny = (math.floor((region[3] - region[2]) / cell)) + 2
    cap = 1024
    nx_ = np.empty(cap)
    ny_ = np.empty(cap)
    nyaw = np.empty(cap)
    ng = np.empty(cap)
    npar = np.empty(cap, dtype=np.int64)
    nprim = np.empty(cap, dtype=np.int64)
    tcap = 1024
    trace = np.empty((tcap, 8))
    n_trace = 0
    work = np.empty((6, 3))
    nprims = curvatures.shape[0]
    gx = goal[0]
    gy = goal[1]
    gyaw = goal[2]

    best = dict()
    best[0] = 0.0  # typed dict int64 -> float64
    best.pop(0)

    nx_[0] = start[0]
    ny_[0] = start[1]
    nyaw[0] = start[2]
    ng[0] = 0.0
    npar[0] = -1
    nprim[0] = -1
    n_nodes = 1
    best[_key(start[0], start[1], start[2], xmin, ymin, cell, n_headings, ny)] = 0.0
    _, h0 = dubins_shortest(start[0], start[1], start[2], gx, gy, gyaw, radius, work)
    heap = [(weight * h0, 0, 0)]
    counter = 1
    generated = 1
    status = ST_OPEN_EXHAUSTED
    final = -1
    word = -1
    params = np.zeros(3)

    while len(heap) > 0:
        f, _, node = heapq.heappop(heap)
        x = nx_[node]
        y = ny_[node]
        yaw = nyaw[node]
        g = ng[node]
        kk = _key(x, y, yaw, xmin, ymin, cell, n_headings, ny)
        if g > best[kk]:
            continue  # lazy discard: a cheaper node took this key after we were pushed
        wi, h = dubins_shortest(x, y, yaw, gx, gy, gyaw, radius, work)
        if n_trace == tcap:
            tcap *= 2
            t2 = np.empty((tcap, 8))
            t2[:n_trace] = trace[:n_trace]
            trace = t2
        trace[n_trace, 0] = node
        trace[n_trace, 1] = x
        trace[n_trace, 2] = y
        trace[n_trace, 3] = yaw
        trace[n_trace, 4] = g
        trace[n_trace, 5] = h
        trace[n_trace, 6] = g + weight * h
        trace[n_trace, 7] = len(heap)
        n_trace += 1
        if (n_trace & 63) == 0:
            progress[PR_EXPANDED] = n_trace
            progress[PR_GENERATED] = generated
            progress[PR_OPEN] = len(heap)
            progress[PR_BEST_F] = f
            if progress[PR_CANCEL] != 0.0:
                status = ST_CANCELLED
                break
        # terminal Dubins connection, checked when the node is expanded (Eq. 25-26)
        if (
            math.hypot(x - gx, y - gy) <= connect_dist
            and wi >= 0
            and dubins_path_is_free_grid(x, y, yaw, wi, work[wi], radius, zx, zy, zr, region, gm, gs, gi, stamp)
        ):
                status = ST_SOLVED
                final = node
                word = wi
                params[0] = work[wi, 0]
                params[1] = work[wi, 1]
                params[2] = work[wi, 2]
                break
        gc = g + prim_len
        for pi in range(nprims):
            k = curvatures[pi]
            if abs(k) < 1e-12:
                cxn = x + prim_len * math.cos(yaw)
                cyn = y + prim_len * math.sin(yaw)
                cyaw = yaw
            else:
                yaw1 = yaw + k * prim_len
                cxn = x + (math.sin(yaw1) - math.sin(yaw)) / k
                cyn = y + (math.cos(yaw) - math.cos(yaw1)) / k
                cyaw = wrap_pi(yaw1)
            if not seg_free_grid(x, y, yaw, k, prim_len, zx, zy, zr, region, gm, gs, gi, stamp):
                continue
            ck = _key(cxn, cyn, cyaw, xmin, ymin, cell, n_headings, ny)
            if ck in best and not (gc < best[ck] - eps):
                continue
            best[ck] = gc
            if n_nodes == cap:
                cap *= 2
                a = np.empty(cap)
                a[:n_nodes] = nx_[:n_nodes]
                nx_ = a
                a = np.empty(cap)
                a[:n_nodes] = ny_[:n_nodes]
                ny_ = a
                a = np.empty(cap)
                a[:n_nodes] = nyaw[:n_nodes]
                nyaw = a
                a = np.empty(cap)
                a[:n_nodes] = ng[:n_nodes]
                ng = a
                b = np.empty(cap, dtype=np.int64)
                b[:n_nodes] = npar[:n_nodes]
                npar = b
                b = np.empty(cap, dtype=np.int64)
                b[:n_nodes] = nprim[:n_nodes]
                nprim = b
            nx_[n_nodes] = cxn
            ny_[n_nodes] = cyn
            nyaw[n_nodes] = cyaw
            ng[n_nodes] = gc
            npar[n_nodes] = node
            nprim[n_nodes] = pi
            _, hc = dubins_shortest(cxn, cyn, cyaw, gx, gy, gyaw, radius, work)
            heapq.heappush(heap, (gc + weight * hc, counter, n_nodes))
            counter += 1
            n_nodes += 1
            generated += 1
        if generated >= node_limit:
            status = ST_NODE_LIMIT
            break

    progress[PR_EXPANDED] = n_trace
    progress[PR_GENERATED] = generated
    progress[PR_OPEN] = len(heap)
    return (
        status, final, word, params,
        nx_[:n_nodes].copy(), ny_[:n_nodes].copy(), nyaw[:n_nodes].copy(), ng[:n_nodes].copy(),
        npar[:n_nodes].copy(), nprim[:n_nodes].copy(), trace[:n_trace].copy(), generated, len(heap),
    )
