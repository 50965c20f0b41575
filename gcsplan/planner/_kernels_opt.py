"""Compiled kernels of the improvement mode (numba, nopython): spatial index, exact tangent graph,
obstacle-aware heuristic, anytime search and trajectory post-optimisation.

Pure functions on floats and arrays only, like :mod:`gcsplan.planner._kernels` (whose Dubins words,
exact segment/point distance, segment bounding box and grid-indexed segment test they reuse).

Zones are given as inflated circles ``(zx, zy, zr)`` (true radius + safety margin) with the grid
index ``(gm, gs, gi, stamp)`` described in :mod:`gcsplan.planner._kernels`.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

# numba's cache is keyed by this file only: a change to a kernel imported here (seg_free_grid also
# tests the polygons packed in the grid meta, since the polygon support) needs this file touched too.
from gcsplan.planner._kernels import (
    WORD_SIGNS,
    _next_query,
    dubins_normalise,
    dubins_words,
    mod2pi,
    seg_free_grid,
    segment_point_distance,
    wrap_pi,
)

TWO_PI = 2.0 * math.pi
INF = np.inf

jit = numba.njit(cache=True, fastmath=False, nogil=True)

# control slots (private to the improvement mode; the user's progress array is separate)
CT_STOP = 0
CT_SIZE = 2

# status codes of anytime_search
AS_DONE = 0  # every pass completed (the last one at weight 1)
AS_OPEN_EXHAUSTED = 1  # OPEN emptied without any solution
AS_NODE_LIMIT = 2
AS_CANCELLED = 3  # progress[PR_CANCEL] was set
AS_STOPPED = 4  # control[CT_STOP] was set (time)


# ----------------------------------------------------------------------------------------------
# uniform grid of candidate zone lists (the index itself and the segment test live in _kernels)


@jit
def point_free_grid(
    px: float, py: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, shrink: float, skip: int,
) -> bool:
    """True when (px, py) is not strictly inside any zone other than ``skip`` (radii reduced by
    ``shrink``; a positive ``shrink`` makes the test permissive)."""
    x0 = gm[0]
    y0 = gm[1]
    cs = gm[2]
    nx = int(gm[3])
    ny = int(gm[4])
    ix = math.floor((px - x0) / cs)
    iy = math.floor((py - y0) / cs)
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return True
    c = ix * ny + iy
    for p in range(gs[c], gs[c + 1]):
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
def line_free_lb(
    ax: float, ay: float, bx: float, by: float, skip1: int, skip2: int,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, tol: float,
) -> bool:
    """True when the segment a-b does not enter the open interior of any zone (radii reduced by
    ``tol``) other than ``skip1``/``skip2`` (the circles it is tangent to). Permissive by design:
    it is used for lower bounds and for proofs of separation, where grazing must count as free."""
    length = math.hypot(bx - ax, by - ay)
    if length <= 0.0:
        return point_free_grid(ax, ay, zx, zy, zr, gm, gs, gi, tol, skip1)
    yaw = math.atan2(by - ay, bx - ax)
    x0 = gm[0]
    y0 = gm[1]
    cs = gm[2]
    nx = int(gm[3])
    ny = int(gm[4])
    q = _next_query(stamp)
    ux = (bx - ax) / length
    uy = (by - ay) / length
    ix = math.floor((ax - x0) / cs)
    iy = math.floor((ay - y0) / cs)
    jx = math.floor((bx - x0) / cs)
    jy = math.floor((by - y0) / cs)
    sx = 1 if ux > 0 else -1
    sy = 1 if uy > 0 else -1
    if abs(ux) > 1e-15:
        tdx = cs / abs(ux)
        tmx = (x0 + (ix + (1 if sx > 0 else 0)) * cs - ax) / ux
    else:
        tdx = INF
        tmx = INF
    if abs(uy) > 1e-15:
        tdy = cs / abs(uy)
        tmy = (y0 + (iy + (1 if sy > 0 else 0)) * cs - ay) / uy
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
                    if j in (skip1, skip2):
                        continue
                    r = zr[j] - tol
                    if r <= 0.0:
                        continue
                    if segment_point_distance(ax, ay, yaw, 0.0, length, zx[j], zy[j]) < r:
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


# ----------------------------------------------------------------------------------------------
# Dubins paths against the grid


@jit
def path_free_grid(
    x0: float, y0: float, yaw0: float, word: int, t: float, p: float, q: float, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
) -> bool:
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
        if not seg_free_grid(x, y, yaw, k, seg_len, zx, zy, zr, region, gm, gs, gi, stamp):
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
def dubins_free_best(
    x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, work: np.ndarray,
    limit: float,
) -> tuple[int, float]:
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
        if path_free_grid(x0, y0, yaw0, i, work[i, 0], work[i, 1], work[i, 2], radius,
                          zx, zy, zr, region, gm, gs, gi, stamp):
            return i, lens[i]
    return -1, INF


@jit
def dubins_len(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float,
               work: np.ndarray) -> float:
    """Length (metres) of the shortest Dubins path, obstacles ignored."""
    d, a, b = dubins_normalise(x0, y0, yaw0, x1, y1, yaw1, radius)
    dubins_words(d, a, b, work)
    best = INF
    for i in range(6):
        if not math.isnan(work[i, 0]):
            s = work[i, 0] + work[i, 1] + work[i, 2]
            if s < best:
                best = s
    return best * radius


# ----------------------------------------------------------------------------------------------
# exact Euclidean shortest paths around circles: the tangent (visibility) graph


@jit
def _arc_free(c: int, a0: float, sweep: float, ov_start: np.ndarray, ov_c: np.ndarray, ov_h: np.ndarray,
              tol_ang: float) -> bool:
    """The counter-clockwise arc [a0, a0 + sweep] of circle ``c`` stays outside every overlapping
    circle's open disc (``ov_c``/``ov_h``: centre angle and half-width of each overlap)."""
    for p in range(ov_start[c], ov_start[c + 1]):
        h = ov_h[p] - tol_ang
        if h <= 0.0:
            continue
        if h >= math.pi:
            return False
        lo = ov_c[p] - h
        # the open interval (lo, lo + 2h) meets [a0, a0 + sweep] ?
        if mod2pi(lo - a0) < sweep:
            return False
        if mod2pi(a0 - lo) < 2.0 * h:
            return False
    return True


@jit
def tangent_graph(
    px: np.ndarray, py: np.ndarray, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, tol: float,
):
    """The tangent graph of points ``(px, py)`` among circles ``(zx, zy, zr)``.

    Nodes 0..P-1 are the points; the others are tangent points on circles. Edges are free tangent
    segments (point-circle, circle-circle, point-point) and free arcs between consecutive nodes on
    each circle. Touching a circle counts as free (the closure of the free space, whose shortest
    paths bound the strict problem from below). Returns (node_x, node_y, node_c, node_a, eu, ev, ew,
    circ_start, circ_nodes) with node_c = -1 for points and circ_nodes the nodes of each circle
    sorted by angle.
    """
    n = zx.shape[0]
    npnt = px.shape[0]
    nxl = [0.0]
    nyl = [0.0]
    ncl = [0]
    nal = [0.0]
    nxl.pop()
    nyl.pop()
    ncl.pop()
    nal.pop()
    eu = [0]
    ev = [0]
    ew = [0.0]
    eu.pop()
    ev.pop()
    ew.pop()
    for i in range(npnt):
        nxl.append(px[i])
        nyl.append(py[i])
        ncl.append(-1)
        nal.append(0.0)
    # circles swallowed by another circle have no free boundary
    dead = np.zeros(n, dtype=np.bool_)
    # overlap intervals on each circle
    ov_cnt = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = math.hypot(zx[j] - zx[i], zy[j] - zy[i])
            if d + zr[i] <= zr[j] - tol and not (d == 0.0 and zr[i] == zr[j] and j > i):
                dead[i] = True
            if d < zr[i] + zr[j] - tol and d > abs(zr[i] - zr[j]):
                ov_cnt[i + 1] += 1
    # identical circles: keep the first only
    for i in range(n):
        for j in range(i):
            if zx[i] == zx[j] and zy[i] == zy[j] and zr[i] == zr[j]:
                dead[i] = True
    ov_start = np.cumsum(ov_cnt)
    ov_c = np.empty(ov_start[-1])
    ov_h = np.empty(ov_start[-1])
    fill = ov_start[:-1].copy()
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = math.hypot(zx[j] - zx[i], zy[j] - zy[i])
            if d < zr[i] + zr[j] - tol and d > abs(zr[i] - zr[j]):
                cosh = (d * d + zr[i] * zr[i] - zr[j] * zr[j]) / (2.0 * d * zr[i])
                cosh = min(1.0, max(-1.0, cosh))
                ov_c[fill[i]] = math.atan2(zy[j] - zy[i], zx[j] - zx[i])
                ov_h[fill[i]] = math.acos(cosh)
                fill[i] += 1

    # point - point
    for a in range(npnt):
        for b in range(a + 1, npnt):
            if line_free_lb(px[a], py[a], px[b], py[b], -1, -1, zx, zy, zr, gm, gs, gi, stamp, tol):
                eu.append(a)
                ev.append(b)
                ew.append(math.hypot(px[b] - px[a], py[b] - py[a]))
    # point - circle
    for a in range(npnt):
        for c in range(n):
            if dead[c]:
                continue
            dx = px[a] - zx[c]
            dy = py[a] - zy[c]
            d = math.hypot(dx, dy)
            if d < zr[c] - tol:
                continue  # the point is inside this circle
            phi = math.atan2(dy, dx)
            ca = min(1.0, zr[c] / d) if d > 0.0 else 1.0
            al = math.acos(ca)
            for s in range(2):
                th = phi + al if s == 0 else phi - al
                tx = zx[c] + zr[c] * math.cos(th)
                ty = zy[c] + zr[c] * math.sin(th)
                if not point_free_grid(tx, ty, zx, zy, zr, gm, gs, gi, tol, c):
                    continue
                if not line_free_lb(px[a], py[a], tx, ty, c, -1, zx, zy, zr, gm, gs, gi, stamp, tol):
                    continue
                nid = len(nxl)
                nxl.append(tx)
                nyl.append(ty)
                ncl.append(c)
                nal.append(mod2pi(th))
                eu.append(a)
                ev.append(nid)
                ew.append(math.sqrt(max(0.0, d * d - zr[c] * zr[c])))
                if al == 0.0:
                    break
    # circle - circle
    for i in range(n):
        if dead[i]:
            continue
        for j in range(i + 1, n):
            if dead[j]:
                continue
            dx = zx[j] - zx[i]
            dy = zy[j] - zy[i]
            d = math.hypot(dx, dy)
            if d <= abs(zr[i] - zr[j]) or d == 0.0:
                continue
            phi = math.atan2(dy, dx)
            for kind in range(2):
                if kind == 0:
                    cv = (zr[i] - zr[j]) / d
                else:
                    if d <= zr[i] + zr[j]:
                        continue
                    cv = (zr[i] + zr[j]) / d
                al = math.acos(min(1.0, max(-1.0, cv)))
                for s in range(2):
                    th = phi + al if s == 0 else phi - al
                    tix = zx[i] + zr[i] * math.cos(th)
                    tiy = zy[i] + zr[i] * math.sin(th)
                    thj = th if kind == 0 else th + math.pi
                    tjx = zx[j] + zr[j] * math.cos(thj)
                    tjy = zy[j] + zr[j] * math.sin(thj)
                    if not point_free_grid(tix, tiy, zx, zy, zr, gm, gs, gi, tol, i):
                        continue
                    if not point_free_grid(tjx, tjy, zx, zy, zr, gm, gs, gi, tol, j):
                        continue
                    if not line_free_lb(tix, tiy, tjx, tjy, i, j, zx, zy, zr, gm, gs, gi, stamp, tol):
                        continue
                    a = len(nxl)
                    nxl.append(tix)
                    nyl.append(tiy)
                    ncl.append(i)
                    nal.append(mod2pi(th))
                    b = len(nxl)
                    nxl.append(tjx)
                    nyl.append(tjy)
                    ncl.append(j)
                    nal.append(mod2pi(thj))
                    eu.append(a)
                    ev.append(b)
                    ew.append(math.hypot(tjx - tix, tjy - tiy))
    nn = len(nxl)
    node_x = np.empty(nn)
    node_y = np.empty(nn)
    node_c = np.empty(nn, dtype=np.int64)
    node_a = np.empty(nn)
    for u in range(nn):
        node_x[u] = nxl[u]
        node_y[u] = nyl[u]
        node_c[u] = ncl[u]
        node_a[u] = nal[u]
    # nodes of each circle sorted by angle, and the arcs between neighbours
    cc = np.zeros(n + 1, dtype=np.int64)
    for u in range(npnt, nn):
        cc[node_c[u] + 1] += 1
    circ_start = np.cumsum(cc)
    circ_nodes = np.empty(circ_start[-1], dtype=np.int64)
    fill2 = circ_start[:-1].copy()
    for u in range(npnt, nn):
        c = node_c[u]
        circ_nodes[fill2[c]] = u
        fill2[c] += 1
    for c in range(n):
        s0 = circ_start[c]
        s1 = circ_start[c + 1]
        m = s1 - s0
        if m == 0:
            continue
        angs = np.empty(m)
        for q in range(m):
            angs[q] = node_a[circ_nodes[s0 + q]]
        order = np.argsort(angs)
        tmp = circ_nodes[s0:s1].copy()
        for q in range(m):
            circ_nodes[s0 + q] = tmp[order[q]]
        if m < 2:
            continue
        tol_ang = tol / zr[c]
        for q in range(m):
            u = circ_nodes[s0 + q]
            v = circ_nodes[s0 + (q + 1) % m]
            sweep = mod2pi(node_a[v] - node_a[u])
            if m == 2 and q == 1 and sweep == 0.0:
                continue
            if _arc_free(c, node_a[u], sweep, ov_start, ov_c, ov_h, tol_ang):
                eu.append(u)
                ev.append(v)
                ew.append(zr[c] * sweep)
    ne = len(eu)
    e_u = np.empty(ne, dtype=np.int64)
    e_v = np.empty(ne, dtype=np.int64)
    e_w = np.empty(ne)
    for e in range(ne):
        e_u[e] = eu[e]
        e_v[e] = ev[e]
        e_w[e] = ew[e]
    return node_x, node_y, node_c, node_a, e_u, e_v, e_w, circ_start, circ_nodes


@jit
def dijkstra(nn: int, eu: np.ndarray, ev: np.ndarray, ew: np.ndarray, source: int) -> tuple[np.ndarray, np.ndarray]:
    """Distances and predecessors from ``source`` in the undirected graph (eu, ev, ew)."""
    ne = eu.shape[0]
    deg = np.zeros(nn + 1, dtype=np.int64)
    for e in range(ne):
        deg[eu[e] + 1] += 1
        deg[ev[e] + 1] += 1
    st = np.cumsum(deg)
    adj = np.empty(2 * ne, dtype=np.int64)
    aw = np.empty(2 * ne)
    fill = st[:-1].copy()
    for e in range(ne):
        adj[fill[eu[e]]] = ev[e]
        aw[fill[eu[e]]] = ew[e]
        fill[eu[e]] += 1
        adj[fill[ev[e]]] = eu[e]
        aw[fill[ev[e]]] = ew[e]
        fill[ev[e]] += 1
    dist = np.full(nn, INF)
    pred = np.full(nn, -1, dtype=np.int64)
    dist[source] = 0.0
    heap = [(0.0, source)]
    while len(heap) > 0:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for p in range(st[u], st[u + 1]):
            v = adj[p]
            nd = d + aw[p]
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                heapq.heappush(heap, (nd, v))
    return dist, pred


@jit
def goal_bound_query(
    x: float, y: float, gx: float, gy: float,
    dist: np.ndarray, node_a: np.ndarray, circ_start: np.ndarray, circ_nodes: np.ndarray,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, tol: float,
    vals: np.ndarray, tx_: np.ndarray, ty_: np.ndarray, tc_: np.ndarray,
) -> float:
    """A lower bound on the Euclidean length of any free path from (x, y) to the goal (gx, gy).

    ``dist`` holds the exact tangent-graph distance from the goal to every node. A shortest path
    from (x, y) is the direct segment when it is free, or else leaves along a tangent to some circle
    c, follows c in the direction the tangent imposes to the next node and continues optimally; the
    bound is the smallest such candidate whose first segment is free. Candidates are tried in order
    of value so usually one or two segment checks suffice. Arcs from the tangent point to the next
    node are not checked, which can only lower the value (the bound stays admissible).
    ``vals``/``tx_``/``ty_``/``tc_`` are scratch arrays of size 2 * n.
    """
    direct = math.hypot(gx - x, gy - y)
    if line_free_lb(x, y, gx, gy, -1, -1, zx, zy, zr, gm, gs, gi, stamp, tol):
        return direct
    n = zx.shape[0]
    m = 0
    for c in range(n):
        s0 = circ_start[c]
        s1 = circ_start[c + 1]
        if s1 == s0:
            continue
        dx = x - zx[c]
        dy = y - zy[c]
        d = math.hypot(dx, dy)
        r = zr[c]
        if d <= r:
            continue
        phi = math.atan2(dy, dx)
        al = math.acos(r / d)
        lt = math.sqrt(d * d - r * r)
        for s in range(2):
            th = mod2pi(phi + al) if s == 0 else mod2pi(phi - al)
            # next node counter-clockwise (s == 0) or clockwise (s == 1) from th
            lo = s0
            hi = s1
            while lo < hi:
                mid = (lo + hi) // 2
                if node_a[circ_nodes[mid]] < th:
                    lo = mid + 1
                else:
                    hi = mid
            if s == 0:
                u = circ_nodes[lo] if lo < s1 else circ_nodes[s0]
                arc = mod2pi(node_a[u] - th)
            else:
                # last node with angle <= th
                if lo < s1 and node_a[circ_nodes[lo]] == th:
                    u = circ_nodes[lo]
                else:
                    u = circ_nodes[lo - 1] if lo > s0 else circ_nodes[s1 - 1]
                arc = mod2pi(th - node_a[u])
            v = lt + r * arc + dist[u]
            if v < INF:
                vals[m] = v
                tx_[m] = zx[c] + r * math.cos(th)
                ty_[m] = zy[c] + r * math.sin(th)
                tc_[m] = c
                m += 1
    # smallest candidate first (selection: usually the first or second one is visible)
    for _ in range(m):
        i = -1
        vmin = INF
        for q in range(m):
            if vals[q] < vmin:
                vmin = vals[q]
                i = q
        if i < 0 or vmin <= direct:
            return direct
        if line_free_lb(x, y, tx_[i], ty_[i], int(tc_[i]), -1, zx, zy, zr, gm, gs, gi, stamp, tol):
            return vmin
        vals[i] = INF
    return direct


# ----------------------------------------------------------------------------------------------
# obstacle-aware heuristic with a per-cell cache


@jit
def geo_bound_cached(
    x: float, y: float, gx: float, gy: float,
    hb_dist: np.ndarray, hb_ang: np.ndarray, hb_cs: np.ndarray, hb_cn: np.ndarray, hb_tol: float,
    hv: np.ndarray, htx: np.ndarray, hty: np.ndarray, htc: np.ndarray,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
    cache_x: dict, cache_y: dict, cache_v: dict, ccell: float, cx0: float, cy0: float, cny: int,
) -> float:
    """``goal_bound_query`` at (x, y), reusing the value computed at another point q of the same
    cache cell when the segment to q is free: the free distance is 1-Lipschitz along free segments,
    so D(p) >= D(q) - |pq| >= bound(q) - |pq| stays admissible."""
    ck = math.floor((x - cx0) / ccell) * cny + math.floor((y - cy0) / ccell)
    direct = math.hypot(gx - x, gy - y)
    if ck in cache_v:
        qx = cache_x[ck]
        qy = cache_y[ck]
        dq = math.hypot(x - qx, y - qy)
        v = float(cache_v[ck]) - dq
        if v <= direct:
            return direct
        if line_free_lb(x, y, qx, qy, -1, -1, zx, zy, zr, gm, gs, gi, stamp, hb_tol):
            return v
    v = goal_bound_query(x, y, gx, gy, hb_dist, hb_ang, hb_cs, hb_cn, zx, zy, zr, gm, gs, gi, stamp,
                         hb_tol, hv, htx, hty, htc)
    if ck not in cache_v:
        cache_x[ck] = x
        cache_y[ck] = y
        cache_v[ck] = v
    return v


# ----------------------------------------------------------------------------------------------
# anytime weighted kinematic A* (ARA*-style) on the paper's lattice


@jit
def _key(x: float, y: float, yaw: float, xmin: float, ymin: float, cell: float, nh: int, ny: int) -> int:
    ix = max(0, math.floor((x - xmin) / cell))
    iy = max(0, math.floor((y - ymin) / cell))
    m = yaw - TWO_PI * math.floor(yaw / TWO_PI)
    ip = min(nh - 1, math.floor(m / TWO_PI * nh))
    return (ix * ny + iy) * nh + ip


@jit
def anytime_search(
    start: np.ndarray, goal: np.ndarray, radius: float, prim_len: float, curvatures: np.ndarray,
    cell: float, n_headings: int, region: np.ndarray,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
    hb_dist: np.ndarray, hb_ang: np.ndarray, hb_cs: np.ndarray, hb_cn: np.ndarray, hb_tol: float,
    hv: np.ndarray, htx: np.ndarray, hty: np.ndarray, htc: np.ndarray, use_geo: bool,
    weights: np.ndarray, connect_dist: float, node_limit: int, eps: float,
    progress: np.ndarray, control: np.ndarray, incumbent: float, max_solutions: int,
):
    """Anytime repairing A* over the paper's lattice (same primitives, keys and pruning rule).

    Runs one improvement pass per entry of ``weights`` (non-increasing, ending at 1), keeping OPEN,
    the per-key best g and the nodes whose g improved after their key was expanded (INCONS) between
    passes, as ARA* does. A pass ends when the smallest f = g + w*h in OPEN is no smaller than the
    best solution cost C; nodes with g + h >= C are pruned (h is admissible). The goal is reached by
    the shortest collision-free Dubins word from an expanded node within ``connect_dist``.
    h = max(Dubins length, obstacle-aware Euclidean bound) when ``use_geo``.

    Stops early when ``control[CT_STOP]`` or ``progress[4]`` (cancel) becomes non-zero.
    Returns (status, n_sol, sol_node, sol_word, sol_params (S, 3), sol_cost, sol_weight,
    node_x, node_y, node_yaw, node_g, node_parent, node_prim, expanded, generated, open_size,
    passes_completed); status is one of the AS_* codes.
    """
    xmin = region[0]
    ymin = region[2]
    kny = math.floor((region[3] - region[2]) / cell) + 2
    cap = 4096
    nx_ = np.empty(cap)
    ny_ = np.empty(cap)
    nyaw = np.empty(cap)
    ng = np.empty(cap)
    nh = np.empty(cap)
    npar = np.empty(cap, dtype=np.int64)
    nprim = np.empty(cap, dtype=np.int64)
    work = np.empty((6, 3))
    nprims = curvatures.shape[0]
    gx = goal[0]
    gy = goal[1]
    gyaw = goal[2]

    sol_node = np.full(max_solutions, -1, dtype=np.int64)
    sol_word = np.full(max_solutions, -1, dtype=np.int64)
    sol_params = np.zeros((max_solutions, 3))
    sol_cost = np.full(max_solutions, INF)
    sol_weight = np.zeros(max_solutions)
    n_sol = 0

    best = dict()
    best[0] = 0.0
    best.pop(0)
    rep = dict()
    rep[0] = 0
    rep.pop(0)
    closed = dict()
    closed[0] = 0
    closed.pop(0)
    cache_x = dict()
    cache_x[0] = 0.0
    cache_x.pop(0)
    cache_y = dict()
    cache_y[0] = 0.0
    cache_y.pop(0)
    cache_v = dict()
    cache_v[0] = 0.0
    cache_v.pop(0)
    ccell = 0.5 * cell
    cny = math.floor((region[3] - region[2]) / ccell) + 2

    h0 = dubins_len(start[0], start[1], start[2], gx, gy, gyaw, radius, work)
    if use_geo:
        h0 = max(h0, geo_bound_cached(start[0], start[1], gx, gy, hb_dist, hb_ang, hb_cs, hb_cn, hb_tol,
                                      hv, htx, hty, htc, zx, zy, zr, gm, gs, gi, stamp,
                                      cache_x, cache_y, cache_v, ccell, xmin, ymin, cny))
    nx_[0] = start[0]
    ny_[0] = start[1]
    nyaw[0] = start[2]
    ng[0] = 0.0
    nh[0] = h0
    npar[0] = -1
    nprim[0] = -1
    n_nodes = 1
    k0 = _key(start[0], start[1], start[2], xmin, ymin, cell, n_headings, kny)
    best[k0] = 0.0
    rep[k0] = 0
    heap = [(weights[0] * h0, 0, 0)]
    incons = [0]
    incons.pop()
    counter = 1
    generated = 1
    expanded = 0
    C = incumbent
    status = 0
    passes = 0
    stop = False
    for wi in range(weights.shape[0]):
        w = weights[wi]
        it = wi + 1
        if wi > 0:
            # new weight: OPEN <- OPEN + INCONS with f recomputed, CLOSED <- empty (new pass stamp)
            nodes = [0]
            nodes.pop()
            while len(heap) > 0:
                _, _, nd = heapq.heappop(heap)
                nodes.append(nd)
            for nd in incons:
                nodes.append(nd)
            incons.clear()
            for nd in nodes:
                kk = _key(nx_[nd], ny_[nd], nyaw[nd], xmin, ymin, cell, n_headings, kny)
                if rep[kk] != nd:
                    continue
                if ng[nd] + nh[nd] >= C:
                    continue
                heapq.heappush(heap, (ng[nd] + w * nh[nd], counter, nd))
                counter += 1
        while len(heap) > 0:
            if heap[0][0] >= C:
                break
            f, _, node = heapq.heappop(heap)
            x = nx_[node]
            y = ny_[node]
            yaw = nyaw[node]
            g = ng[node]
            kk = _key(x, y, yaw, xmin, ymin, cell, n_headings, kny)
            if rep[kk] != node:
                continue
            if kk in closed and closed[kk] == it:
                continue
            closed[kk] = it
            if g + nh[node] >= C:
                continue
            expanded += 1
            if (expanded & 63) == 0:
                progress[0] = expanded
                progress[1] = generated
                progress[2] = len(heap)
                progress[3] = f
                if control[CT_STOP] != 0.0:
                    status = AS_STOPPED
                    stop = True
                    break
                if progress[4] != 0.0:
                    status = AS_CANCELLED
                    stop = True
                    break
            if math.hypot(x - gx, y - gy) <= connect_dist:
                wd, ln = dubins_free_best(x, y, yaw, gx, gy, gyaw, radius, zx, zy, zr, region,
                                          gm, gs, gi, stamp, work, C - g)
                if wd >= 0:
                    C = g + ln
                    si = n_sol if n_sol < max_solutions else max_solutions - 1
                    sol_node[si] = node
                    sol_word[si] = wd
                    sol_params[si, 0] = work[wd, 0]
                    sol_params[si, 1] = work[wd, 1]
                    sol_params[si, 2] = work[wd, 2]
                    sol_cost[si] = C
                    sol_weight[si] = w
                    if n_sol < max_solutions:
                        n_sol += 1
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
                ck = _key(cxn, cyn, cyaw, xmin, ymin, cell, n_headings, kny)
                if ck in best and not (gc < best[ck] - eps):
                    continue
                if not seg_free_grid(x, y, yaw, k, prim_len, zx, zy, zr, region, gm, gs, gi, stamp):
                    continue
                hc = dubins_len(cxn, cyn, cyaw, gx, gy, gyaw, radius, work)
                if gc + hc >= C:
                    continue
                if use_geo:
                    hg = geo_bound_cached(cxn, cyn, gx, gy, hb_dist, hb_ang, hb_cs, hb_cn, hb_tol,
                                          hv, htx, hty, htc, zx, zy, zr, gm, gs, gi, stamp,
                                          cache_x, cache_y, cache_v, ccell, xmin, ymin, cny)
                    if hg > hc:
                        hc = hg
                    if gc + hc >= C:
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
                    a = np.empty(cap)
                    a[:n_nodes] = nh[:n_nodes]
                    nh = a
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
                nh[n_nodes] = hc
                npar[n_nodes] = node
                nprim[n_nodes] = pi
                rep[ck] = n_nodes
                if ck in closed and closed[ck] == it:
                    incons.append(n_nodes)
                else:
                    heapq.heappush(heap, (gc + w * hc, counter, n_nodes))
                    counter += 1
                n_nodes += 1
                generated += 1
            if generated >= node_limit:
                status = AS_NODE_LIMIT
                stop = True
                break
        if stop:
            break
        passes += 1
    if not stop and n_sol == 0:
        status = AS_OPEN_EXHAUSTED
    progress[0] = expanded
    progress[1] = generated
    progress[2] = len(heap)
    return (
        status, n_sol, sol_node, sol_word, sol_params, sol_cost, sol_weight,
        nx_[:n_nodes].copy(), ny_[:n_nodes].copy(), nyaw[:n_nodes].copy(), ng[:n_nodes].copy(),
        npar[:n_nodes].copy(), nprim[:n_nodes].copy(), expanded, generated, len(heap), passes,
    )


# ----------------------------------------------------------------------------------------------
# post-optimisation: shortcuts between junctions, then continuous refinement of via poses


@jit
def shortcut_dp(
    poses: np.ndarray, orig_len: np.ndarray, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, max_span: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Shortest chain of junctions 0 -> m (poses (m+1, 3)) where consecutive chosen junctions are
    joined by their original geometry (``orig_len[i]`` between i and i+1) or by the shortest free
    Dubins word. Returns (chosen junction indices, link kind per chosen link: -1 original, else the
    Dubins word index, total length). A Dubins word replaces a single original link even when it
    only ties with it (within 1e-9 relative), so that the via poses at both ends stay movable."""
    m = poses.shape[0] - 1
    work = np.empty((6, 3))
    best = np.full(m + 1, INF)
    prev = np.full(m + 1, -1, dtype=np.int64)
    kind = np.full(m + 1, -1, dtype=np.int64)
    best[0] = 0.0
    for j in range(1, m + 1):
        # the original link always works; a free Dubins word between the same poses is preferred
        best[j] = best[j - 1] + orig_len[j - 1]
        prev[j] = j - 1
        kind[j] = -1
        a = poses[j - 1]
        b = poses[j]
        wd, ln = dubins_free_best(a[0], a[1], a[2], b[0], b[1], b[2], radius, zx, zy, zr, region,
                                  gm, gs, gi, stamp, work, orig_len[j - 1] * (1.0 + 1e-9) + 1e-9)
        if wd >= 0:
            best[j] = best[j - 1] + ln
            kind[j] = wd
        i0 = max(0, j - max_span)
        for i in range(i0, j - 1):
            if best[i] == INF:
                continue
            lb = dubins_len(poses[i, 0], poses[i, 1], poses[i, 2], poses[j, 0], poses[j, 1], poses[j, 2],
                            radius, work)
            if not best[i] + lb < best[j] - 1e-9:
                continue
            wd, ln = dubins_free_best(poses[i, 0], poses[i, 1], poses[i, 2], poses[j, 0], poses[j, 1],
                                      poses[j, 2], radius, zx, zy, zr, region, gm, gs, gi, stamp, work,
                                      best[j] - best[i] - 1e-9)
            if wd >= 0:
                best[j] = best[i] + ln
                prev[j] = i
                kind[j] = wd
    cnt = 1
    j = m
    while j > 0:
        cnt += 1
        j = prev[j]
    idx = np.empty(cnt, dtype=np.int64)
    kinds = np.empty(cnt - 1, dtype=np.int64)
    j = m
    p = cnt - 1
    while p >= 0:
        idx[p] = j
        if p > 0:
            kinds[p - 1] = kind[j]
        j = prev[j]
        p -= 1
    return idx, kinds, best[m]


@jit
def _link(a: np.ndarray, b: np.ndarray, radius: float,
          zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
          gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray, work: np.ndarray,
          limit: float) -> float:
    _, ln = dubins_free_best(a[0], a[1], a[2], b[0], b[1], b[2], radius, zx, zy, zr, region,
                             gm, gs, gi, stamp, work, limit)
    return ln


@jit
def _nearest_zone(px: float, py: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray) -> int:
    bj = -1
    bd = INF
    for j in range(zx.shape[0]):
        d = math.hypot(px - zx[j], py - zy[j]) - zr[j]
        if d < bd:
            bd = d
            bj = j
    return bj


@jit
def _move(v: np.ndarray, mv: int, step: float, radius: float, zx: np.ndarray, zy: np.ndarray,
          zj: int, out: np.ndarray) -> None:
    """Apply move ``mv`` (0..9) of size ``step`` metres to via pose ``v`` into ``out``."""
    c = math.cos(v[2])
    s = math.sin(v[2])
    out[0] = v[0]
    out[1] = v[1]
    out[2] = v[2]
    sg = 1.0 if mv % 2 == 0 else -1.0
    t = mv // 2
    if t == 0:  # along the heading
        out[0] += sg * step * c
        out[1] += sg * step * s
    elif t == 1:  # sideways
        out[0] -= sg * step * s
        out[1] += sg * step * c
    elif t == 2:  # turn in place
        out[2] = wrap_pi(v[2] + sg * step / radius)
    elif t == 3:  # slide around the nearest zone (rigid rotation about its centre)
        if zj < 0:
            out[0] += sg * step * c
            out[1] += sg * step * s
            return
        dx = v[0] - zx[zj]
        dy = v[1] - zy[zj]
        rho = math.hypot(dx, dy)
        if rho <= 0.0:
            return
        a = sg * step / rho
        ca = math.cos(a)
        sa = math.sin(a)
        out[0] = zx[zj] + ca * dx - sa * dy
        out[1] = zy[zj] + sa * dx + ca * dy
        out[2] = wrap_pi(v[2] + a)
    else:  # sideways and turn together (keeps a tangent to a nearby curve)
        out[0] -= sg * step * s
        out[1] += sg * step * c
        out[2] = wrap_pi(v[2] + sg * step / radius)


@jit
def refine_vias(
    vias: np.ndarray, fixed_len: np.ndarray, radius: float,
    zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
    gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
    step0: float, step_min: float, max_evals: int, control: np.ndarray,
) -> tuple[np.ndarray, float, int, np.ndarray]:
    """Pattern search on the inner via poses of a chain joined by shortest free Dubins words.

    ``vias`` (r+1, 3) includes the fixed start and goal; ``fixed_len[i]`` is NaN for a link joined
    by a Dubins word and the length of kept original geometry otherwise (its end vias stay). Each
    sweep tries, per via, to delete it, then ten moves (along the heading, sideways, turning,
    sliding around the nearest zone, sideways-and-turning; both signs), each repeated with a doubled
    step while it keeps improving. The step halves after a sweep without improvement. A move is kept
    only when it shortens the two adjacent links, so the total never grows.
    Returns (vias, total length, evaluations, fixed flag per link).
    """
    work = np.empty((6, 3))
    r = vias.shape[0] - 1
    v = vias.copy()
    fx = np.zeros(r, dtype=np.bool_)
    cost = np.empty(r)
    for i in range(r):
        if math.isnan(fixed_len[i]):
            cost[i] = _link(v[i], v[i + 1], radius, zx, zy, zr, region, gm, gs, gi, stamp, work, INF)
        else:
            fx[i] = True
            cost[i] = fixed_len[i]
    cand = np.empty(3)
    trial = np.empty(3)
    step = step0
    evals = 0
    nmoves = 10
    while step >= step_min and evals < max_evals:
        if control[CT_STOP] != 0.0:
            break
        improved = False
        i = 1
        while i < r:
            if fx[i - 1] or fx[i]:
                i += 1
                continue
            old = cost[i - 1] + cost[i]
            # delete the via
            if True:
                lb = dubins_len(v[i - 1, 0], v[i - 1, 1], v[i - 1, 2], v[i + 1, 0], v[i + 1, 1], v[i + 1, 2],
                                radius, work)
                if lb < old - 1e-9:
                    c = _link(v[i - 1], v[i + 1], radius, zx, zy, zr, region, gm, gs, gi, stamp, work,
                              old - 1e-9)
                    evals += 1
                    if c < old - 1e-9:
                        for q in range(i, r):
                            v[q, 0] = v[q + 1, 0]
                            v[q, 1] = v[q + 1, 1]
                            v[q, 2] = v[q + 1, 2]
                        cost[i - 1] = c
                        for q in range(i, r - 1):
                            cost[q] = cost[q + 1]
                            fx[q] = fx[q + 1]
                        r -= 1
                        improved = True
                        continue
            zj = _nearest_zone(v[i, 0], v[i, 1], zx, zy, zr)
            for mv in range(nmoves):
                st = step
                while True:
                    _move(v[i], mv, st, radius, zx, zy, zj, cand)
                    old = cost[i - 1] + cost[i]
                    lb1 = dubins_len(v[i - 1, 0], v[i - 1, 1], v[i - 1, 2], cand[0], cand[1], cand[2], radius, work)
                    lb2 = dubins_len(cand[0], cand[1], cand[2], v[i + 1, 0], v[i + 1, 1], v[i + 1, 2], radius, work)
                    if not lb1 + lb2 < old - 1e-9:
                        break
                    c1 = _link(v[i - 1], cand, radius, zx, zy, zr, region, gm, gs, gi, stamp, work,
                               old - lb2 - 1e-9)
                    evals += 1
                    if c1 == INF:
                        break
                    c2 = _link(cand, v[i + 1], radius, zx, zy, zr, region, gm, gs, gi, stamp, work,
                               old - c1 - 1e-9)
                    if c2 == INF:
                        break
                    trial[0] = cand[0]
                    trial[1] = cand[1]
                    trial[2] = cand[2]
                    v[i, 0] = trial[0]
                    v[i, 1] = trial[1]
                    v[i, 2] = trial[2]
                    cost[i - 1] = c1
                    cost[i] = c2
                    improved = True
                    st *= 2.0
                    if st > 64.0 * step0:
                        break
            i += 1
        if not improved:
            step *= 0.5
    total = 0.0
    for i in range(r):
        total += cost[i]
    return v[: r + 1].copy(), total, evals, fx[:r].copy()


@jit
def chain_words(vias: np.ndarray, radius: float,
                zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: np.ndarray,
                gm: np.ndarray, gs: np.ndarray, gi: np.ndarray, stamp: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per link of a via chain: the shortest free Dubins word (-1 if none), its parts (normalised)
    and its length."""
    r = vias.shape[0] - 1
    work = np.empty((6, 3))
    words = np.empty(r, dtype=np.int64)
    params = np.zeros((r, 3))
    lens = np.empty(r)
    for i in range(r):
        wd, ln = dubins_free_best(vias[i, 0], vias[i, 1], vias[i, 2], vias[i + 1, 0], vias[i + 1, 1],
                                  vias[i + 1, 2], radius, zx, zy, zr, region, gm, gs, gi, stamp, work, INF)
        words[i] = wd
        lens[i] = ln
        if wd >= 0:
            params[i, 0] = work[wd, 0]
            params[i, 1] = work[wd, 1]
            params[i, 2] = work[wd, 2]
    return words, params, lens


# ----------------------------------------------------------------------------------------------
# proofs of infeasibility: a pose that cannot turn away from the zones in front of it


@jit
def _sector_in_disc(r0: float, r1: float, a0: float, a1: float, cx: float, cy: float, cr: float) -> bool:
    """The annular sector {r0 <= rho <= r1, a0 <= phi <= a1} lies in the open disc (cx, cy, cr)."""
    # the farthest point from the centre is a corner, or on an arc in the direction away from it
    cr2 = cr * cr
    for rr in (r0, r1):
        for aa in (a0, a1):
            dx = rr * math.cos(aa) - cx
            dy = rr * math.sin(aa) - cy
            if dx * dx + dy * dy >= cr2:
                return False
    away = math.atan2(-cy, -cx)
    rel = away - a0
    rel = rel - TWO_PI * math.floor(rel / TWO_PI)
    if rel <= a1 - a0:
        for rr in (r0, r1):
            dx = rr * math.cos(away) - cx
            dy = rr * math.sin(away) - cy
            if dx * dx + dy * dy >= cr2:
                return False
    return True


@jit
def _point_covered(px: float, py: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray) -> bool:
    for j in range(zx.shape[0]):
        dx = px - zx[j]
        dy = py - zy[j]
        if dx * dx + dy * dy < zr[j] * zr[j]:
            return True
    return False


@jit
def sector_covered(r0: float, r1: float, a0: float, a1: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                   min_size: float, used: np.ndarray) -> bool:
    """True when the union of the open discs covers the annular sector (subdividing it until each
    piece lies in one disc; False as soon as a piece is smaller than ``min_size`` or a sample point
    is uncovered). ``used[j]`` is set for the discs of the covering. Sound: True only if covered."""
    stack = [(r0, r1, a0, a1)]
    n = zx.shape[0]
    count = 0
    while len(stack) > 0:
        s0, s1, b0, b1 = stack.pop()
        count += 1
        if count > 20000:
            return False
        sm = 0.5 * (s0 + s1)
        bm = 0.5 * (b0 + b1)
        # the centre must be covered
        mx = sm * math.cos(bm)
        my = sm * math.sin(bm)
        if not _point_covered(mx, my, zx, zy, zr):
            return False
        inside = -1
        reach = math.hypot(s1 - s0, s1 * (b1 - b0))
        for j in range(n):
            dx = mx - zx[j]
            dy = my - zy[j]
            if dx * dx + dy * dy >= zr[j] * zr[j]:
                continue  # a disc holding the piece holds its centre
            if _sector_in_disc(s0, s1, b0, b1, zx[j], zy[j], zr[j]):
                inside = j
                break
        if inside >= 0:
            used[inside] = True
            continue
        if reach < min_size:
            return False
        # split the longer side
        if s1 - s0 > sm * (b1 - b0):
            stack.append((s0, sm, b0, b1))
            stack.append((sm, s1, b0, b1))
        else:
            stack.append((s0, s1, b0, bm))
            stack.append((s0, s1, bm, b1))
    return True


@jit
def trap_length(x: float, y: float, yaw: float, radius: float, zx: np.ndarray, zy: np.ndarray, zr: np.ndarray,
                u_max: float, du: float, used: np.ndarray) -> float:
    """The smallest arc length u <= min(u_max, pi R) (scanned every ``du``) such that every path
    with curvature <= 1/R from pose (x, y, yaw) is inside a zone at arc length u; -1 if none.

    For u <= pi R the point p(u) of any such path, in the pose's frame (heading +x), satisfies
    2R sin(u/2R) <= |p| <= u (Schur's comparison theorem), p_x >= R sin(u/R) (heading error at s is
    at most s/R <= pi) and, for u <= pi R / 2, |p_y| <= R (1 - cos(u/R)). So p(u) lies in the annular
    sector rho in [2R sin(u/2R), u], |phi| <= Phi(u); when the zones cover that sector, no path of
    length >= u is free.
    """
    n = zx.shape[0]
    c = math.cos(yaw)
    s = math.sin(yaw)
    lx = np.empty(n)
    ly = np.empty(n)
    near = INF
    for j in range(n):
        dx = zx[j] - x
        dy = zy[j] - y
        lx[j] = c * dx + s * dy
        ly[j] = -s * dx + c * dy
        near = min(near, math.hypot(dx, dy) - zr[j])
    R = radius
    u_top = min(u_max, math.pi * R)
    u = max(du, math.floor(max(near, 0.0) / du) * du)
    while u <= u_top:
        r0 = 2.0 * R * math.sin(u / (2.0 * R))
        r1 = u
        X = R * math.sin(u / R)
        ph = math.acos(min(1.0, max(-1.0, X / r1)))
        if u <= 0.5 * math.pi * R:
            Y = R * (1.0 - math.cos(u / R))
            ph = min(ph, math.asin(min(1.0, Y / r0)))
        # quick rejects: the straight path and both hardest turns are real paths
        ok = _point_covered(u, 0.0, lx, ly, zr)
        if ok:
            ok = _point_covered(R * math.sin(u / R), R * (1.0 - math.cos(u / R)), lx, ly, zr)
        if ok:
            ok = _point_covered(R * math.sin(u / R), -R * (1.0 - math.cos(u / R)), lx, ly, zr)
        if ok:
            used[:] = False
            if sector_covered(r0, r1, -ph, ph, lx, ly, zr, 1e-6 * R, used):
                return u
        u += du
    used[:] = False
    return -1.0
