"""What the searches share (numba, nopython): the lattice key of Eq. 15, the children of a node,
the node pool, the progress and control slots and the paper search's status codes."""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.geometry import TWO_PI, segment_end, wrap_pi

# search status codes of weighted_astar (mirrored by problem.PlanStatus)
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

# control slots of the improvement mode's kernels (the user's progress array is separate)
CT_STOP = 0
CT_SIZE = 2

# columns of the node pool: floats, then ints
NF_X = 0
NF_Y = 1
NF_YAW = 2
NF_G = 3
NF_H = 4
NI_PARENT = 0
NI_PRIM = 1


@jit
def lattice_key(x: float, y: float, yaw: float, xmin: float, ymin: float, cell: float, nh: int, ny: int) -> int:
    """The (cell, heading) key of a pose (Eq. 15)."""
    ix = max(0, (math.floor((x - xmin) / cell)))
    iy = max(0, (math.floor((y - ymin) / cell)))
    m = yaw - TWO_PI * math.floor(yaw / TWO_PI)
    ip = min(nh - 1, (math.floor(m / TWO_PI * nh)))
    return (ix * ny + iy) * nh + ip


@jit
def child_pose(x: float, y: float, yaw: float, k: float, prim_len: float) -> tuple[float, float, float]:
    """The end pose of a primitive of curvature ``k`` (yaw wrapped to (-pi, pi] after a turn)."""
    ex, ey, eyaw = segment_end(x, y, yaw, k, prim_len)
    if abs(k) < 1e-12:
        return ex, ey, eyaw
    return ex, ey, wrap_pi(eyaw)


@jit
def pool_new(cap: int) -> tuple[np.ndarray, np.ndarray]:
    """An empty node pool: floats (cap, 5) x, y, yaw, g, h and ints (cap, 2) parent, primitive."""
    return np.empty((cap, 5)), np.empty((cap, 2), dtype=np.int64)


@jit
def grow_rows(a: np.ndarray, n: int) -> np.ndarray:
    """A copy of the 2-D array ``a`` (first ``n`` rows kept) with twice as many rows."""
    a2 = np.empty((2 * a.shape[0], a.shape[1]), dtype=a.dtype)
    a2[:n] = a[:n]
    return a2


@jit
def pool_set(pf: np.ndarray, pi: np.ndarray, n: int, x: float, y: float, yaw: float, g: float, h: float,
             parent: int, prim: int) -> None:
    """Store node ``n`` (the caller grows the pool with :func:`grow_rows` when it is full)."""
    pf[n, NF_X] = x
    pf[n, NF_Y] = y
    pf[n, NF_YAW] = yaw
    pf[n, NF_G] = g
    pf[n, NF_H] = h
    pi[n, NI_PARENT] = parent
    pi[n, NI_PRIM] = prim


@jit
def pool_columns(pf: np.ndarray, pi: np.ndarray, n: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, yaw, g, parent, primitive) of the first ``n`` nodes, as contiguous copies."""
    return (pf[:n, NF_X].copy(), pf[:n, NF_Y].copy(), pf[:n, NF_YAW].copy(), pf[:n, NF_G].copy(),
            pi[:n, NI_PARENT].copy(), pi[:n, NI_PRIM].copy())


@jit
def float_dict() -> dict[int, float]:
    """An empty typed dict int64 -> float64."""
    d = dict()
    d[0] = 0.0
    d.pop(0)
    return d


@jit
def int_dict() -> dict[int, int]:
    """An empty typed dict int64 -> int64."""
    d = dict()
    d[0] = 0
    d.pop(0)
    return d
