"""A plain Python + numpy implementation of the paper's search, as a speed baseline for the kernel.

The same algorithm as ``gcsplan.planner._kernels.weighted_astar`` (Eq. 15-26, children in ascending
curvature order, strict pruning rule, terminal Dubins check when a node is expanded, exact clearance
to arcs and lines), written the straightforward way: Python loops and ``heapq`` for the search, the
six Dubins words in scalar ``math``, and the clearance of each primitive vectorised over the zones
with numpy. It returns the same path as the compiled kernel (the benchmark checks), only slower;
``tools/bench_plan.py`` prints the ratio.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from gcsplan.planner.problem import PlanningProblem
from gcsplan.settings import PlannerConfig

TWO_PI = 2.0 * math.pi
WORD_SIGNS = ((1, 0, 1), (-1, 0, -1), (1, 0, -1), (-1, 0, 1), (-1, 1, -1), (1, -1, 1))


def _mod2pi(a: float) -> float:
    r = a - TWO_PI * math.floor(a / TWO_PI)
    return 0.0 if r >= TWO_PI else r


def _words(d: float, alpha: float, beta: float) -> list[tuple[float, float, float] | None]:
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out: list[tuple[float, float, float] | None] = [None] * 6
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if tmp >= -1e-10:
        th = math.atan2(cb - ca, d + sa - sb)
        out[0] = (_mod2pi(-alpha + th), math.sqrt(max(tmp, 0.0)), _mod2pi(beta - th))
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if tmp >= -1e-10:
        th = math.atan2(ca - cb, d - sa + sb)
        out[1] = (_mod2pi(alpha - th), math.sqrt(max(tmp, 0.0)), _mod2pi(-beta + th))
    tmp = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if tmp >= -1e-10:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out[2] = (_mod2pi(-alpha + th), p, _mod2pi(-beta + th))
    tmp = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if tmp >= -1e-10:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out[3] = (_mod2pi(alpha - th), p, _mod2pi(beta - th))
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1.0:
        p = TWO_PI - math.acos(tmp)
        th = math.atan2(ca - cb, d - sa + sb)
        t = _mod2pi(alpha - th + 0.5 * p)
        out[4] = (t, p, _mod2pi(alpha - beta - t + p))
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1.0:
        p = TWO_PI - math.acos(tmp)
        th = math.atan2(-ca + cb, d + sa - sb)
        t = _mod2pi(-alpha + th + 0.5 * p)
        out[5] = (t, p, _mod2pi(beta - alpha - t + p))
    return out


def _dubins(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, r: float
            ) -> tuple[int, float, tuple[float, float, float] | None]:
    dx, dy = (x1 - x0) / r, (y1 - y0) / r
    d = math.sqrt(dx * dx + dy * dy)
    th = _mod2pi(math.atan2(dy, dx)) if d > 0.0 else 0.0
    words = _words(d, _mod2pi(yaw0 - th), _mod2pi(yaw1 - th))
    best, best_len, params = -1, math.inf, None
    for i, w in enumerate(words):
        if w is not None and w[0] + w[1] + w[2] < best_len:
            best, best_len, params = i, w[0] + w[1] + w[2], w
    return best, best_len * r, params


def _bbox(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float, float]:
    if abs(k) < 1e-12:
        x1, y1 = x + length * math.cos(yaw), y + length * math.sin(yaw)
        return min(x, x1), max(x, x1), min(y, y1), max(y, y1)
    sweep = k * length
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    xs, ys = [x, x1], [y, y1]
    r = 1.0 / k
    cx, cy, rad = x - r * math.sin(yaw), y + r * math.cos(yaw), abs(r)
    phi0 = math.atan2(y - cy, x - cx)
    for q in range(4):
        ang = q * 0.5 * math.pi
        rel = _mod2pi(ang - phi0) if sweep >= 0.0 else _mod2pi(phi0 - ang)
        if rel <= abs(sweep):
            xs.append(cx + rad * math.cos(ang))
            ys.append(cy + rad * math.sin(ang))
    return min(xs), max(xs), min(ys), max(ys)


def _distances(x: float, y: float, yaw: float, k: float, length: float, zx: np.ndarray, zy: np.ndarray
               ) -> np.ndarray:
    """Exact distance from every zone centre to the segment (vectorised over zones)."""
    if abs(k) < 1e-12:
        ux, uy = math.cos(yaw), math.sin(yaw)
        t = np.clip((zx - x) * ux + (zy - y) * uy, 0.0, length)
        return np.hypot(zx - (x + t * ux), zy - (y + t * uy))
    r = 1.0 / k
    cx, cy, rad = x - r * math.sin(yaw), y + r * math.cos(yaw), abs(r)
    sweep = k * length
    phi0 = math.atan2(y - cy, x - cx)
    vx, vy = zx - cx, zy - cy
    dc = np.hypot(vx, vy)
    phic = np.arctan2(vy, vx)
    rel = np.mod(phic - phi0, TWO_PI) if sweep >= 0.0 else np.mod(phi0 - phic, TWO_PI)
    yaw1 = yaw + sweep
    x1 = x + (math.sin(yaw1) - math.sin(yaw)) / k
    y1 = y + (math.cos(yaw) - math.cos(yaw1)) / k
    d_end = np.minimum(np.hypot(zx - x, zy - y), np.hypot(zx - x1, zy - y1))
    on_arc = (rel <= abs(sweep)) & (dc > 0.0)
    return np.where(on_arc, np.abs(dc - rad), np.where(dc > 0.0, d_end, rad))


def _free(x: float, y: float, yaw: float, k: float, length: float, zx: np.ndarray, zy: np.ndarray,
          zr: np.ndarray, region: tuple[float, float, float, float]) -> bool:
    bx0, bx1, by0, by1 = _bbox(x, y, yaw, k, length)
    if bx0 < region[0] or bx1 > region[1] or by0 < region[2] or by1 > region[3]:
        return False
    if zx.size == 0:
        return True
    return bool((_distances(x, y, yaw, k, length, zx, zy) > zr).all())


def _path_free(x: float, y: float, yaw: float, word: int, params: tuple[float, float, float], r: float,
               zx: np.ndarray, zy: np.ndarray, zr: np.ndarray, region: tuple[float, float, float, float]) -> bool:
    for j in range(3):
        seg = params[j] * r
        if seg <= 0.0:
            continue
        k = WORD_SIGNS[word][j] / r
        if not _free(x, y, yaw, k, seg, zx, zy, zr, region):
            return False
        if WORD_SIGNS[word][j] == 0:
            x, y = x + seg * math.cos(yaw), y + seg * math.sin(yaw)
        else:
            yaw1 = yaw + k * seg
            x, y = x + (math.sin(yaw1) - math.sin(yaw)) / k, y + (math.cos(yaw) - math.cos(yaw1)) / k
            yaw = yaw1
    return True


def plan_numpy(problem: PlanningProblem, config: PlannerConfig) -> tuple[str, float, int, int]:
    """Run the paper's search; returns (status, length_m, expanded, generated)."""
    obstacles = problem.obstacles(config.region_margin_m)
    reg = obstacles.region
    region = (reg.x_min_m, reg.x_max_m, reg.y_min_m, reg.y_max_m)
    zx, zy, zr = obstacles._zx, obstacles._zy, obstacles.inflated_radii_m
    r = problem.min_turn_radius_m
    lp = config.primitive_length_m
    curv = [f / r for f in config.curvature_fractions]
    cell, nh = config.cell_m, config.n_headings
    xmin, ymin = region[0], region[2]
    ny = math.floor((region[3] - region[2]) / cell) + 2
    gx, gy, gyaw = problem.goal

    def key(x: float, y: float, yaw: float) -> int:
        ix = max(0, math.floor((x - xmin) / cell))
        iy = max(0, math.floor((y - ymin) / cell))
        m = yaw - TWO_PI * math.floor(yaw / TWO_PI)
        return (ix * ny + iy) * nh + min(nh - 1, math.floor(m / TWO_PI * nh))

    sx, sy, syaw = problem.start
    nodes: list[tuple[float, float, float, float, int]] = [(sx, sy, syaw, 0.0, -1)]
    best = {key(sx, sy, syaw): 0.0}
    heap = [(config.heuristic_weight * _dubins(sx, sy, syaw, gx, gy, gyaw, r)[1], 0, 0)]
    counter, generated, expanded = 1, 1, 0
    while heap:
        _, _, node = heapq.heappop(heap)
        x, y, yaw, g, _ = nodes[node]
        if g > best[key(x, y, yaw)]:
            continue
        expanded += 1
        wi, h, params = _dubins(x, y, yaw, gx, gy, gyaw, r)
        if (math.hypot(x - gx, y - gy) <= config.connect_distance_m and wi >= 0 and params is not None
                and _path_free(x, y, yaw, wi, params, r, zx, zy, zr, region)):
            return "solved", g + h, expanded, generated
        gc = g + lp
        for k in curv:
            if abs(k) < 1e-12:
                cx, cy, cyaw = x + lp * math.cos(yaw), y + lp * math.sin(yaw), yaw
            else:
                yaw1 = yaw + k * lp
                cx = x + (math.sin(yaw1) - math.sin(yaw)) / k
                cy = y + (math.cos(yaw) - math.cos(yaw1)) / k
                cyaw = _mod2pi(yaw1 + math.pi) - math.pi
            if not _free(x, y, yaw, k, lp, zx, zy, zr, region):
                continue
            ck = key(cx, cy, cyaw)
            if ck in best and not (gc < best[ck] - config.g_tolerance_m):
                continue
            best[ck] = gc
            nodes.append((cx, cy, cyaw, gc, node))
            hc = _dubins(cx, cy, cyaw, gx, gy, gyaw, r)[1]
            heapq.heappush(heap, (gc + config.heuristic_weight * hc, counter, len(nodes) - 1))
            counter += 1
            generated += 1
        if generated >= config.node_limit:
            return "node_limit", math.nan, expanded, generated
    return "open_exhausted", math.nan, expanded, generated
