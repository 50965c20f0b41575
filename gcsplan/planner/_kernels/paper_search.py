"""The paper's weighted kinematic A* (Eq. 15-26), numba nopython."""

from __future__ import annotations

import heapq
import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.collision import dubins_path_free, seg_free
from gcsplan.planner._kernels.dubins import dubins_shortest
from gcsplan.planner._kernels.lattice import (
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
    ST_CANCELLED,
    ST_NODE_LIMIT,
    ST_OPEN_EXHAUSTED,
    ST_SOLVED,
    child_pose,
    grow_rows,
    lattice_key,
    pool_columns,
    pool_new,
    pool_set,
)
from gcsplan.planner._kernels.scene import Lattice, Scene

#: Fibonacci hashing multiplier of the lattice-key table (2^64 / golden ratio)
_HASH_MUL = np.uint64(11400714819323198485)


@jit
def _slot(keys: np.ndarray, key: int) -> int:
    """The slot of ``key`` in the open-addressing table ``keys`` (its own, or the empty one it would take)."""
    mask = keys.shape[0] - 1
    shift = np.uint64(64 - int(math.log2(keys.shape[0])))
    i = int((np.uint64(key) * _HASH_MUL) >> shift) & mask
    while keys[i] != key and keys[i] != -1:
        i = (i + 1) & mask
    return int(i)


@jit
def _grown(keys: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The table with twice the slots, every entry kept."""
    k2 = np.full(2 * keys.shape[0], -1, dtype=np.int64)
    v2 = np.empty(2 * keys.shape[0])
    for i in range(keys.shape[0]):
        if keys[i] != -1:
            j = _slot(k2, keys[i])
            k2[j] = keys[i]
            v2[j] = vals[i]
    return k2, v2


@jit
def _record(trace: np.ndarray, n_trace: int, node: int, x: float, y: float, yaw: float, g: float, h: float,
            f: float, open_size: int) -> None:
    """Row ``n_trace`` of the trace: (node, x, y, yaw, g, h, f, open_size)."""
    trace[n_trace, 0] = node
    trace[n_trace, 1] = x
    trace[n_trace, 2] = y
    trace[n_trace, 3] = yaw
    trace[n_trace, 4] = g
    trace[n_trace, 5] = h
    trace[n_trace, 6] = f
    trace[n_trace, 7] = open_size


@jit
def weighted_astar(lat: Lattice, s: Scene, weight: float, progress: np.ndarray):
    """The paper's weighted kinematic A* (Eq. 15-26) on lattice ``lat`` among the zones of ``s``.

    Collisions are tested through the grid index of the scene
    (:func:`~gcsplan.planner._kernels.collision.seg_free`), which gives the answers of testing every zone.

    ``progress`` (PR_SIZE,) is updated every 64 expansions so another thread can show progress;
    setting ``progress[PR_CANCEL]`` to non-zero stops the search with ST_CANCELLED.

    Returns (status, final_node, word, dubins_params(3), node_x, node_y, node_yaw, node_g,
    node_parent, node_prim, trace(n_exp, 8), generated, open_size_at_end). ``trace`` rows are
    (node, x, y, yaw, g, h, f, open_size) per expanded node.
    """
    region = s.region
    xmin = region[0]
    ymin = region[2]
    cell = lat.cell
    nh = lat.n_headings
    radius = lat.radius
    prim_len = lat.prim_len
    ny = (math.floor((region[3] - region[2]) / cell)) + 2
    pf, pi_ = pool_new(1024)
    trace = np.empty((1024, 8))
    n_trace = 0
    work = np.empty((6, 3))
    curvatures = lat.curvatures
    nprims = curvatures.shape[0]
    eps = lat.eps
    connect_dist = lat.connect_dist
    node_limit = lat.node_limit
    gx = lat.goal[0]
    gy = lat.goal[1]
    gyaw = lat.goal[2]
    x = lat.start[0]
    y = lat.start[1]
    yaw = lat.start[2]

    # the best g per lattice key: an open-addressing table (keys >= 0, -1 = empty), kept at most half full
    bkeys = np.full(4096, -1, dtype=np.int64)
    bvals = np.empty(4096)
    n_best = 0
    pool_set(pf, pi_, 0, x, y, yaw, 0.0, 0.0, -1, -1)
    n_nodes = 1
    i0 = _slot(bkeys, lattice_key(x, y, yaw, xmin, ymin, cell, nh, ny))
    bkeys[i0] = lattice_key(x, y, yaw, xmin, ymin, cell, nh, ny)
    bvals[i0] = 0.0
    n_best = 1
    _, h0 = dubins_shortest(x, y, yaw, gx, gy, gyaw, radius, work)
    heap = [(weight * h0, 0, 0)]
    counter = 1
    generated = 1
    status = ST_OPEN_EXHAUSTED
    final = -1
    word = -1
    params = np.zeros(3)

    while len(heap) > 0:
        f, _, node = heapq.heappop(heap)
        x = pf[node, NF_X]
        y = pf[node, NF_Y]
        yaw = pf[node, NF_YAW]
        g = pf[node, NF_G]
        if g > bvals[_slot(bkeys, lattice_key(x, y, yaw, xmin, ymin, cell, nh, ny))]:
            continue  # lazy discard: a cheaper node took this key after we were pushed
        near_goal = math.hypot(x - gx, y - gy) <= connect_dist
        if near_goal or node == 0:
            wi, h = dubins_shortest(x, y, yaw, gx, gy, gyaw, radius, work)
        else:  # the h stored when the node was generated: the same call on the same pose
            wi = -1
            h = pf[node, NF_H]
        if n_trace == trace.shape[0]:
            trace = grow_rows(trace, n_trace)
        _record(trace, n_trace, node, x, y, yaw, g, h, g + weight * h, len(heap))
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
            near_goal
            and wi >= 0
            and dubins_path_free(x, y, yaw, wi, work[wi, 0], work[wi, 1], work[wi, 2], radius, s)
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
            cxn, cyn, cyaw = child_pose(x, y, yaw, k, prim_len)
            # the key test before the collision test: both must pass and neither changes the other's answer
            ck = lattice_key(cxn, cyn, cyaw, xmin, ymin, cell, nh, ny)
            ci = _slot(bkeys, ck)
            if bkeys[ci] == ck and not (gc < bvals[ci] - eps):
                continue
            if not seg_free(x, y, yaw, k, prim_len, s):
                continue
            if bkeys[ci] != ck:
                n_best += 1
                if 2 * n_best > bkeys.shape[0]:
                    bkeys, bvals = _grown(bkeys, bvals)
                    ci = _slot(bkeys, ck)
                bkeys[ci] = ck
            bvals[ci] = gc
            _, hc = dubins_shortest(cxn, cyn, cyaw, gx, gy, gyaw, radius, work)
            if n_nodes == pf.shape[0]:
                pf = grow_rows(pf, n_nodes)
                pi_ = grow_rows(pi_, n_nodes)
            pool_set(pf, pi_, n_nodes, cxn, cyn, cyaw, gc, hc, node, pi)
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
    nx_, ny_, nyaw, ng, npar, nprim = pool_columns(pf, pi_, n_nodes)
    return (status, final, word, params, nx_, ny_, nyaw, ng, npar, nprim, trace[:n_trace].copy(), generated,
            len(heap))
