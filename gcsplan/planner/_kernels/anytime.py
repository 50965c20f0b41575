"""Anytime weighted kinematic A* (ARA*-style) on the paper's lattice, numba nopython."""

from __future__ import annotations

import heapq
import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.collision import dubins_free_best, seg_free
from gcsplan.planner._kernels.dubins import dubins_len
from gcsplan.planner._kernels.geometry import INF
from gcsplan.planner._kernels.lattice import (
    CT_STOP,
    NF_G,
    NF_H,
    NF_X,
    NF_Y,
    NF_YAW,
    PR_BEST_F,
    PR_CANCEL,
    PR_EXPANDED,
    PR_GENERATED,
    PR_OPEN,
    child_pose,
    float_dict,
    grow_rows,
    int_dict,
    lattice_key,
    pool_columns,
    pool_new,
    pool_set,
)
from gcsplan.planner._kernels.scene import GoalBound, Lattice, Scene
from gcsplan.planner._kernels.tangent import geo_bound_cached

# status codes of anytime_search
AS_DONE = 0  # every pass completed (the last one at weight 1)
AS_OPEN_EXHAUSTED = 1  # OPEN emptied without any solution
AS_NODE_LIMIT = 2
AS_CANCELLED = 3  # progress[PR_CANCEL] was set
AS_STOPPED = 4  # control[CT_STOP] was set (time)


@jit
def _heuristic(x: float, y: float, yaw: float, g: float, C: float, lat: Lattice, s: Scene, b: GoalBound,
               hc: tuple, work: np.ndarray) -> float:
    """max(Dubins length to the goal, obstacle-aware bound when ``b.use``); the bound is not computed
    when g + the Dubins length already reaches the best cost ``C``. ``hc`` is the bound's cache
    (cache_x, cache_y, cache_v, cell, x0, y0, ny)."""
    gl = lat.goal
    h = dubins_len(x, y, yaw, gl[0], gl[1], gl[2], lat.radius, work)
    if not b.use or g + h >= C:
        return h
    hg = geo_bound_cached(x, y, gl[0], gl[1], b, s, hc[0], hc[1], hc[2], hc[3], hc[4], hc[5], hc[6])
    return hg if hg > h else h


@jit
def _reopen(heap: list, incons: list, pf: np.ndarray, rep: dict, kg: tuple, w: float, C: float,
            counter: int) -> int:
    """A new pass at weight ``w``: OPEN <- OPEN + INCONS with f recomputed (each key's current node,
    pruned by C); returns the push counter."""
    nodes = [0]
    nodes.pop()
    while len(heap) > 0:
        _, _, nd = heapq.heappop(heap)
        nodes.append(nd)
    for nd in incons:
        nodes.append(nd)
    incons.clear()
    for nd in nodes:
        kk = lattice_key(pf[nd, NF_X], pf[nd, NF_Y], pf[nd, NF_YAW], kg[0], kg[1], kg[2], kg[3], kg[4])
        if rep[kk] != nd:
            continue
        if pf[nd, NF_G] + pf[nd, NF_H] >= C:
            continue
        heapq.heappush(heap, (pf[nd, NF_G] + w * pf[nd, NF_H], counter, nd))
        counter += 1
    return counter


@jit
def _save_solution(sols: tuple, n_sol: int, node: int, wd: int, work: np.ndarray, C: float, w: float) -> int:
    """Record a solution (the last slot is overwritten when full); returns the solution count.
    ``sols`` = (node, word, params (S, 3), cost, weight)."""
    cap = sols[0].shape[0]
    si = n_sol if n_sol < cap else cap - 1
    sols[0][si] = node
    sols[1][si] = wd
    sols[2][si, 0] = work[wd, 0]
    sols[2][si, 1] = work[wd, 1]
    sols[2][si, 2] = work[wd, 2]
    sols[3][si] = C
    sols[4][si] = w
    return n_sol + 1 if n_sol < cap else n_sol


@jit
def anytime_search(lat: Lattice, s: Scene, b: GoalBound, weights: np.ndarray, progress: np.ndarray,
                   control: np.ndarray, incumbent: float, max_solutions: int):
    """Anytime repairing A* over the paper's lattice (same primitives, keys and pruning rule).

    Runs one improvement pass per entry of ``weights`` (non-increasing, ending at 1), keeping OPEN,
    the per-key best g and the nodes whose g improved after their key was expanded (INCONS) between
    passes, as ARA* does. A pass ends when the smallest f = g + w*h in OPEN is no smaller than the
    best solution cost C; nodes with g + h >= C are pruned (h is admissible). The goal is reached by
    the shortest collision-free Dubins word from an expanded node within ``lat.connect_dist``.
    h = max(Dubins length, obstacle-aware Euclidean bound) when ``b.use``.

    Stops early when ``control[CT_STOP]`` or ``progress[PR_CANCEL]`` becomes non-zero.
    Returns (status, n_sol, sol_node, sol_word, sol_params (S, 3), sol_cost, sol_weight,
    node_x, node_y, node_yaw, node_g, node_parent, node_prim, expanded, generated, open_size,
    passes_completed); status is one of the AS_* codes.
    """
    # one kernel over 120 lines: OPEN, CLOSED, INCONS and the node pool stay local to the compiled loop
    region = s.region
    kg = (region[0], region[2], lat.cell, lat.n_headings, math.floor((region[3] - region[2]) / lat.cell) + 2)
    pf, pi_ = pool_new(4096)
    work = np.empty((6, 3))
    prim_len = lat.prim_len
    curvatures = lat.curvatures
    eps = lat.eps
    gx = lat.goal[0]
    gy = lat.goal[1]
    gyaw = lat.goal[2]
    sols = (np.full(max_solutions, -1, dtype=np.int64), np.full(max_solutions, -1, dtype=np.int64),
            np.zeros((max_solutions, 3)), np.full(max_solutions, INF), np.zeros(max_solutions))
    n_sol = 0
    best = float_dict()
    rep = int_dict()
    closed = int_dict()
    ccell = 0.5 * lat.cell
    hc = (float_dict(), float_dict(), float_dict(), ccell, kg[0], kg[1],
          math.floor((region[3] - region[2]) / ccell) + 2)

    x = lat.start[0]
    y = lat.start[1]
    yaw = lat.start[2]
    h0 = _heuristic(x, y, yaw, 0.0, INF, lat, s, b, hc, work)
    pool_set(pf, pi_, 0, x, y, yaw, 0.0, h0, -1, -1)
    n_nodes = 1
    k0 = lattice_key(x, y, yaw, kg[0], kg[1], kg[2], kg[3], kg[4])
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
            counter = _reopen(heap, incons, pf, rep, kg, w, C, counter)
        while len(heap) > 0:
            if heap[0][0] >= C:
                break
            f, _, node = heapq.heappop(heap)
            x = pf[node, NF_X]
            y = pf[node, NF_Y]
            yaw = pf[node, NF_YAW]
            g = pf[node, NF_G]
            kk = lattice_key(x, y, yaw, kg[0], kg[1], kg[2], kg[3], kg[4])
            if rep[kk] != node:
                continue
            if kk in closed and closed[kk] == it:
                continue
            closed[kk] = it
            if g + pf[node, NF_H] >= C:
                continue
            expanded += 1
            if (expanded & 63) == 0:
                progress[PR_EXPANDED] = expanded
                progress[PR_GENERATED] = generated
                progress[PR_OPEN] = len(heap)
                progress[PR_BEST_F] = f
                if control[CT_STOP] != 0.0:
                    status = AS_STOPPED
                    stop = True
                    break
                if progress[PR_CANCEL] != 0.0:
                    status = AS_CANCELLED
                    stop = True
                    break
            if math.hypot(x - gx, y - gy) <= lat.connect_dist:
                wd, ln = dubins_free_best(x, y, yaw, gx, gy, gyaw, lat.radius, s, work, C - g)
                if wd >= 0:
                    C = g + ln
                    n_sol = _save_solution(sols, n_sol, node, wd, work, C, w)
            gc = g + prim_len
            for pi in range(curvatures.shape[0]):
                k = curvatures[pi]
                cxn, cyn, cyaw = child_pose(x, y, yaw, k, prim_len)
                ck = lattice_key(cxn, cyn, cyaw, kg[0], kg[1], kg[2], kg[3], kg[4])
                if ck in best and not (gc < best[ck] - eps):
                    continue
                if not seg_free(x, y, yaw, k, prim_len, s):
                    continue
                hcn = _heuristic(cxn, cyn, cyaw, gc, C, lat, s, b, hc, work)
                if gc + hcn >= C:
                    continue
                best[ck] = gc
                if n_nodes == pf.shape[0]:
                    pf = grow_rows(pf, n_nodes)
                    pi_ = grow_rows(pi_, n_nodes)
                pool_set(pf, pi_, n_nodes, cxn, cyn, cyaw, gc, hcn, node, pi)
                rep[ck] = n_nodes
                if ck in closed and closed[ck] == it:
                    incons.append(n_nodes)
                else:
                    heapq.heappush(heap, (gc + w * hcn, counter, n_nodes))
                    counter += 1
                n_nodes += 1
                generated += 1
            if generated >= lat.node_limit:
                status = AS_NODE_LIMIT
                stop = True
                break
        if stop:
            break
        passes += 1
    if not stop and n_sol == 0:
        status = AS_OPEN_EXHAUSTED
    progress[PR_EXPANDED] = expanded
    progress[PR_GENERATED] = generated
    progress[PR_OPEN] = len(heap)
    nx_, ny_, nyaw, ng, npar, nprim = pool_columns(pf, pi_, n_nodes)
    return (status, n_sol, sols[0], sols[1], sols[2], sols[3], sols[4], nx_, ny_, nyaw, ng, npar, nprim,
            expanded, generated, len(heap), passes)
