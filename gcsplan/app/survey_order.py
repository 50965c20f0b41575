"""The order of a survey's lines: tours over cost tables (node k = 2 i + d: line i, d = 1 reversed).

:func:`exact_order` (dynamic programming over subsets), :func:`heuristic_order` (greedy, then 2-opt with flips
and Or-opt), the fixed patterns QGroundControl's users fly (:func:`pattern`: alternate, skip-n) with their best
directions (:func:`best_directions`), and :func:`tour_cost`. The tables come from :mod:`gcsplan.app.survey`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

__all__ = ["best_directions", "exact_order", "heuristic_order", "pattern", "tour_cost"]


def tour_cost(tour: Sequence[int], first: np.ndarray, between: np.ndarray, last: np.ndarray,
               straight: np.ndarray) -> float:
    c = float(first[tour[0]] + last[tour[-1]] + straight[list(tour)].sum())
    return c + float(sum(between[a, b] for a, b in itertools.pairwise(tour)))


def exact_order(first: np.ndarray, between: np.ndarray, last: np.ndarray) -> list[int]:
    """The cheapest tour over all lines (each once, in either direction): DP over subsets."""
    m = first.size // 2
    full = (1 << m) - 1
    dp = np.full((1 << m, 2 * m), np.inf)
    parent = np.full((1 << m, 2 * m), -1, dtype=np.int64)
    for k in range(2 * m):
        dp[1 << (k // 2), k] = first[k]
    for mask in range(1, full + 1):
        row = dp[mask]
        if not np.isfinite(row).any():
            continue
        cand = row[:, None] + between  # (from, to)
        best_from = np.argmin(cand, axis=0)
        best = cand[best_from, np.arange(2 * m)]
        for j in range(m):
            if mask & (1 << j):
                continue
            nm = mask | (1 << j)
            for q in (2 * j, 2 * j + 1):
                if best[q] < dp[nm, q]:
                    dp[nm, q] = best[q]
                    parent[nm, q] = best_from[q]
    end = int(np.argmin(dp[full] + last))
    tour = [end]
    mask = full
    while parent[mask, tour[-1]] >= 0:
        prev = int(parent[mask, tour[-1]])
        mask &= ~(1 << (tour[-1] // 2))
        tour.append(prev)
    return tour[::-1]


def heuristic_order(first: np.ndarray, between: np.ndarray, last: np.ndarray, straight: np.ndarray,
                     seeds: Sequence[Sequence[int]] = ()) -> list[int]:
    """The cheapest of greedy (from the best first node) and ``seeds``, then 2-opt (with flips) and Or-opt
    until no move improves."""
    m = first.size // 2

    def flip(k: int) -> int:
        return k ^ 1

    k0 = int(np.argmin(first))
    tour = [k0]
    used = {k0 // 2}
    while len(tour) < m:
        row = between[tour[-1]].copy()
        for i in used:
            row[2 * i] = row[2 * i + 1] = np.inf
        k = int(np.argmin(row))
        tour.append(k)
        used.add(k // 2)
    best = tour_cost(tour, first, between, last, straight)
    for seed in seeds:
        c = tour_cost(seed, first, between, last, straight)
        if c < best - 1e-9:
            tour, best = list(seed), c
    improved = True
    while improved:
        improved = False
        for i in range(m):
            for j in range(i + 1, m):
                cand = tour[:i] + [flip(k) for k in reversed(tour[i:j + 1])] + tour[j + 1:]
                c = tour_cost(cand, first, between, last, straight)
                if c < best - 1e-9:
                    tour, best, improved = cand, c, True
        for i in range(m):
            rest = tour[:i] + tour[i + 1:]
            for j in range(m):
                for k in (tour[i], flip(tour[i])):
                    cand = [*rest[:j], k, *rest[j:]]
                    c = tour_cost(cand, first, between, last, straight)
                    if c < best - 1e-9:
                        tour, best, improved = cand, c, True
                        break
                if improved:
                    break
            if improved:
                break
    return tour


def pattern(sorted_lines: list[int], skip: int) -> list[list[int]]:
    """Visit orders of line indices (sorted across the field): every ``skip+1``-th, then back through the rest."""
    n = len(sorted_lines)
    if skip <= 0:
        return [sorted_lines]
    step = skip + 1
    order: list[int] = []
    for phase in range(step):
        seq = list(range(phase, n, step))
        order += seq if phase % 2 == 0 else seq[::-1]
    return [[sorted_lines[i] for i in order]]


def best_directions(seq: list[int], first: np.ndarray, between: np.ndarray, last: np.ndarray,
                     straight: np.ndarray) -> list[int]:
    """The pattern ``seq`` (line indices) flown from either end, directions alternating, first direction either way."""
    best: tuple[float, list[int]] | None = None
    for s in (seq, seq[::-1]):
        for d0 in (0, 1):
            tour = [2 * i + ((d0 + k) % 2) for k, i in enumerate(s)]
            c = tour_cost(tour, first, between, last, straight)
            if best is None or c < best[0] - 1e-9:
                best = (c, tour)
    assert best is not None
    return best[1]
