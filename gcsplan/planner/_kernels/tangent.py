"""Exact Euclidean shortest paths around circles (numba, nopython): the tangent (visibility) graph,
Dijkstra on it, and the obstacle-aware lower bound on the distance to the goal built from it."""

from __future__ import annotations

import heapq
import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.collision import line_free_lb, point_free
from gcsplan.planner._kernels.geometry import INF, mod2pi
from gcsplan.planner._kernels.scene import GoalBound, Scene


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
def _overlaps(zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, tol: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(dead, ov_start, ov_c, ov_h): the circles swallowed by another (no free boundary) and, in CSR
    form per circle, the centre angle and half-width of its overlap with each other circle."""
    n = zx.shape[0]
    dead = np.zeros(n, dtype=np.bool_)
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
    return dead, ov_start, ov_c, ov_h


@jit
def _add_node(nodes: tuple[list[float], list[float], list[int], list[float]], x: float, y: float, c: int,
              a: float) -> int:
    nid = len(nodes[0])
    nodes[0].append(x)
    nodes[1].append(y)
    nodes[2].append(c)
    nodes[3].append(a)
    return nid


@jit
def _add_edge(edges: tuple[list[int], list[int], list[float]], u: int, v: int, w: float) -> None:
    edges[0].append(u)
    edges[1].append(v)
    edges[2].append(w)


@jit
def _point_edges(px: np.ndarray, py: np.ndarray, s: Scene, dead: np.ndarray, tol: float,
                 nodes: tuple[list[float], list[float], list[int], list[float]],
                 edges: tuple[list[int], list[int], list[float]]) -> None:
    """Free point-point segments and free tangents from each point to each circle."""
    zx = s.zx
    zy = s.zy
    zr = s.zr
    npnt = px.shape[0]
    for a in range(npnt):
        for b in range(a + 1, npnt):
            if line_free_lb(px[a], py[a], px[b], py[b], -1, -1, s, tol):
                _add_edge(edges, a, b, math.hypot(px[b] - px[a], py[b] - py[a]))
    for a in range(npnt):
        for c in range(zx.shape[0]):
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
            for sd in range(2):
                th = phi + al if sd == 0 else phi - al
                tx = zx[c] + zr[c] * math.cos(th)
                ty = zy[c] + zr[c] * math.sin(th)
                if not point_free(tx, ty, s, tol, c):
                    continue
                if not line_free_lb(px[a], py[a], tx, ty, c, -1, s, tol):
                    continue
                nid = _add_node(nodes, tx, ty, c, mod2pi(th))
                _add_edge(edges, a, nid, math.sqrt(max(0.0, d * d - zr[c] * zr[c])))
                if al == 0.0:
                    break


@jit
def _circle_edges(s: Scene, dead: np.ndarray, tol: float,
                  nodes: tuple[list[float], list[float], list[int], list[float]],
                  edges: tuple[list[int], list[int], list[float]]) -> None:
    """Free outer and inner common tangents between each pair of circles."""
    zx = s.zx
    zy = s.zy
    zr = s.zr
    n = zx.shape[0]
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
                for sd in range(2):
                    th = phi + al if sd == 0 else phi - al
                    tix = zx[i] + zr[i] * math.cos(th)
                    tiy = zy[i] + zr[i] * math.sin(th)
                    thj = th if kind == 0 else th + math.pi
                    tjx = zx[j] + zr[j] * math.cos(thj)
                    tjy = zy[j] + zr[j] * math.sin(thj)
                    if not point_free(tix, tiy, s, tol, i):
                        continue
                    if not point_free(tjx, tjy, s, tol, j):
                        continue
                    if not line_free_lb(tix, tiy, tjx, tjy, i, j, s, tol):
                        continue
                    a = _add_node(nodes, tix, tiy, i, mod2pi(th))
                    b = _add_node(nodes, tjx, tjy, j, mod2pi(thj))
                    _add_edge(edges, a, b, math.hypot(tjx - tix, tjy - tiy))


@jit
def _arc_edges(zr: np.ndarray, npnt: int, node_c: np.ndarray, node_a: np.ndarray, ov_start: np.ndarray,
               ov_c: np.ndarray, ov_h: np.ndarray, tol: float, edges: tuple[list[int], list[int], list[float]]
               ) -> tuple[np.ndarray, np.ndarray]:
    """The nodes of each circle sorted by angle (CSR: circ_start, circ_nodes), and the free arcs
    between neighbours added to ``edges``."""
    n = zr.shape[0]
    nn = node_c.shape[0]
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
                _add_edge(edges, u, v, zr[c] * sweep)
    return circ_start, circ_nodes


@jit
def tangent_graph(px: np.ndarray, py: np.ndarray, s: Scene, tol: float):
    """The tangent graph of points ``(px, py)`` among the circles of ``s``.

    Nodes 0..P-1 are the points; the others are tangent points on circles. Edges are free tangent
    segments (point-circle, circle-circle, point-point) and free arcs between consecutive nodes on
    each circle. Touching a circle counts as free (the closure of the free space, whose shortest
    paths bound the strict problem from below). Returns (node_x, node_y, node_c, node_a, eu, ev, ew,
    circ_start, circ_nodes) with node_c = -1 for points and circ_nodes the nodes of each circle
    sorted by angle.
    """
    nxl = [0.0]
    nyl = [0.0]
    ncl = [0]
    nal = [0.0]
    nodes = (nxl, nyl, ncl, nal)
    eu = [0]
    ev = [0]
    ew = [0.0]
    edges = (eu, ev, ew)
    for lst in (nxl, nyl, nal):
        lst.pop()
    ncl.pop()
    eu.pop()
    ev.pop()
    ew.pop()
    npnt = px.shape[0]
    for i in range(npnt):
        _add_node(nodes, px[i], py[i], -1, 0.0)
    dead, ov_start, ov_c, ov_h = _overlaps(s.zx, s.zy, s.zr, tol)
    _point_edges(px, py, s, dead, tol, nodes, edges)
    _circle_edges(s, dead, tol, nodes, edges)
    node_x = np.array(nxl)
    node_y = np.array(nyl)
    node_c = np.array(ncl, dtype=np.int64)
    node_a = np.array(nal)
    circ_start, circ_nodes = _arc_edges(s.zr, npnt, node_c, node_a, ov_start, ov_c, ov_h, tol, edges)
    return (node_x, node_y, node_c, node_a, np.array(eu, dtype=np.int64), np.array(ev, dtype=np.int64),
            np.array(ew), circ_start, circ_nodes)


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
    b: GoalBound, s: Scene,
) -> float:
    """A lower bound on the Euclidean length of any free path from (x, y) to the goal (gx, gy).

    ``b.dist`` holds the exact tangent-graph distance from the goal to every node. A shortest path
    from (x, y) is the direct segment when it is free, or else leaves along a tangent to some circle
    c, follows c in the direction the tangent imposes to the next node and continues optimally; the
    bound is the smallest such candidate whose first segment is free. Candidates are tried in order
    of value so usually one or two segment checks suffice. Arcs from the tangent point to the next
    node are not checked, which can only lower the value (the bound stays admissible).
    ``b.vals``/``b.tx``/``b.ty``/``b.tc`` are scratch arrays of size 2 * n.
    """
    dist = b.dist
    node_a = b.node_a
    circ_start = b.circ_start
    circ_nodes = b.circ_nodes
    tol = b.tol
    vals = b.vals
    tx_ = b.tx
    ty_ = b.ty
    tc_ = b.tc
    direct = math.hypot(gx - x, gy - y)
    if line_free_lb(x, y, gx, gy, -1, -1, s, tol):
        return direct
    zx = s.zx
    zy = s.zy
    zr = s.zr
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
        for sd in range(2):
            th = mod2pi(phi + al) if sd == 0 else mod2pi(phi - al)
            # next node counter-clockwise (sd == 0) or clockwise (sd == 1) from th
            lo = s0
            hi = s1
            while lo < hi:
                mid = (lo + hi) // 2
                if node_a[circ_nodes[mid]] < th:
                    lo = mid + 1
                else:
                    hi = mid
            if sd == 0:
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
        if line_free_lb(x, y, tx_[i], ty_[i], int(tc_[i]), -1, s, tol):
            return vmin
        vals[i] = INF
    return direct


# ----------------------------------------------------------------------------------------------
# obstacle-aware heuristic with a per-cell cache


@jit
def geo_bound_cached(
    x: float, y: float, gx: float, gy: float, b: GoalBound, s: Scene,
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
        if line_free_lb(x, y, qx, qy, -1, -1, s, b.tol):
            return v
    v = goal_bound_query(x, y, gx, gy, b, s)
    if ck not in cache_v:
        cache_x[ck] = x
        cache_y[ck] = y
        cache_v[ck] = v
    return v
