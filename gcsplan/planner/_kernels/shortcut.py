"""Post-optimisation of a path (numba, nopython): the shortest chain of exact free Dubins
shortcuts between its junctions, then a pattern search on the remaining via poses."""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.collision import dubins_free_best
from gcsplan.planner._kernels.dubins import dubins_len
from gcsplan.planner._kernels.geometry import INF, wrap_pi
from gcsplan.planner._kernels.lattice import CT_STOP
from gcsplan.planner._kernels.scene import Scene


@jit
def shortcut_dp(
    poses: np.ndarray, orig_len: np.ndarray, radius: float, s: Scene, max_span: int,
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
        wd, ln = dubins_free_best(a[0], a[1], a[2], b[0], b[1], b[2], radius, s, work,
                                  orig_len[j - 1] * (1.0 + 1e-9) + 1e-9)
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
                                      poses[j, 2], radius, s, work, best[j] - best[i] - 1e-9)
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
def _link(a: np.ndarray, b: np.ndarray, radius: float, s: Scene, work: np.ndarray, limit: float) -> float:
    _, ln = dubins_free_best(a[0], a[1], a[2], b[0], b[1], b[2], radius, s, work, limit)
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
    vias: np.ndarray, fixed_len: np.ndarray, radius: float, s: Scene,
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
            cost[i] = _link(v[i], v[i + 1], radius, s, work, INF)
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
                    c = _link(v[i - 1], v[i + 1], radius, s, work, old - 1e-9)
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
            zj = _nearest_zone(v[i, 0], v[i, 1], s.zx, s.zy, s.zr)
            for mv in range(nmoves):
                st = step
                while True:
                    _move(v[i], mv, st, radius, s.zx, s.zy, zj, cand)
                    old = cost[i - 1] + cost[i]
                    lb1 = dubins_len(v[i - 1, 0], v[i - 1, 1], v[i - 1, 2], cand[0], cand[1], cand[2], radius, work)
                    lb2 = dubins_len(cand[0], cand[1], cand[2], v[i + 1, 0], v[i + 1, 1], v[i + 1, 2], radius, work)
                    if not lb1 + lb2 < old - 1e-9:
                        break
                    c1 = _link(v[i - 1], cand, radius, s, work, old - lb2 - 1e-9)
                    evals += 1
                    if c1 == INF:
                        break
                    c2 = _link(cand, v[i + 1], radius, s, work, old - c1 - 1e-9)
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
def chain_words(vias: np.ndarray, radius: float, s: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per link of a via chain: the shortest free Dubins word (-1 if none), its parts (normalised)
    and its length."""
    r = vias.shape[0] - 1
    work = np.empty((6, 3))
    words = np.empty(r, dtype=np.int64)
    params = np.zeros((r, 3))
    lens = np.empty(r)
    for i in range(r):
        wd, ln = dubins_free_best(vias[i, 0], vias[i, 1], vias[i, 2], vias[i + 1, 0], vias[i + 1, 1],
                                  vias[i + 1, 2], radius, s, work, INF)
        words[i] = wd
        lens[i] = ln
        if wd >= 0:
            params[i, 0] = work[wd, 0]
            params[i, 1] = work[wd, 1]
            params[i, 2] = work[wd, 2]
    return words, params, lens
