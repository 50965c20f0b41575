"""Dubins words (numba, nopython), after Shkel & Lumelsky in radius-normalised units.

``d`` is the distance over the radius, ``alpha``/``beta`` the start/goal yaw relative to the
start→goal line (Eq. 22). Word index order: 0 LSL, 1 RSR, 2 LSR, 3 RSL, 4 RLR, 5 LRL.
"""

from __future__ import annotations

import math

import numpy as np

from gcsplan.planner._kernels._cache import jit
from gcsplan.planner._kernels.geometry import INF, TWO_PI, mod2pi, wrap_pi

DUBINS_ZERO = -1e-10

#: turn direction (+1 left, 0 straight, -1 right) of the three parts of each word
WORD_SIGNS = np.array(
    [[1, 0, 1], [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [-1, 1, -1], [1, -1, 1]], dtype=np.int64
)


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


@jit
def dubins_len(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float, radius: float,
               work: np.ndarray) -> float:
    """Length (metres) of the shortest Dubins path, obstacles ignored."""
    return dubins_shortest(x0, y0, yaw0, x1, y1, yaw1, radius, work)[1]
