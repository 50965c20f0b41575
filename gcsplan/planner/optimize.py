"""The improvement mode, ``planner.mode: optimize`` (issue 6): shorter paths within a time budget.

:func:`plan_optimized` keeps the paper's lattice (primitives, keys, terminal Dubins connection) and
adds, within ``planner.time_budget_s``:

1. the paper's search itself (its kernel, unchanged), in a second thread, so that the answer is
   never longer than paper mode's whenever that search ends within 90 % of the budget;
2. a candidate seeded from the exact Euclidean shortest path around the zones
   (:mod:`gcsplan.planner.lower_bound`): tangent poses at its circle contacts joined by Dubins paths;
3. an anytime repairing search (ARA*-style): the paper's weight, then lower weights down to 1,
   reusing OPEN, the per-key costs and the inconsistent nodes between passes, pruning with the best
   cost found, with the admissible heuristic max(Dubins length, obstacle-aware Euclidean bound), the
   hardest turns pushed first (:func:`extremes_first`) and the shortest *free* Dubins word for the
   terminal connection;
4. a post-optimisation of the candidates, shortest first (:func:`post_optimize`): shortest chains of
   exact Dubins shortcuts between the junctions of the path, then a pattern search on the remaining
   via poses.

The failures that can be proven at initialisation (:func:`~gcsplan.planner.search.initial_failure`)
are reported before any of this, as in paper mode.

Every link is checked exactly (closed-form distance to arcs and lines) against zones inflated by a
hair (``CLEARANCE_PAD_PER_RADIUS``), so the strict clearance holds with room for rounding; the
pipeline's independent verifier checks the result as in paper mode. Segment ``source`` values:
``"search"`` (lattice primitives), ``"dubins"`` (the terminal connection of a search) and
``"shortcut"`` (links made by the post-optimisation).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from gcsplan.planner import _kernels as _k
from gcsplan.planner.budget import Budget as _Budget
from gcsplan.planner.budget import Channel as _Channel
from gcsplan.planner.dubins import WORDS, DubinsPath
from gcsplan.planner.lower_bound import GoalDistanceBound, shortest_path_around_circles
from gcsplan.planner.problem import PlanningProblem, PlanStatus, SearchProgress, SearchResult, SearchTrace
from gcsplan.planner.search import chain_segments, initial_failure, lattice, plan_path
from gcsplan.planner.spatial import ZoneGrid
from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.settings import PlannerConfig, PlannerMode
from gcsplan.units import FloatArray

#: zones are inflated by this fraction of R_min in the improvement mode's checks (0.09 m at 90 km)
CLEARANCE_PAD_PER_RADIUS = 1e-6
#: the obstacle-aware heuristic is used up to this many zones (its set-up grows like n^2 log n)
GEO_HEURISTIC_MAX_ZONES = 400
#: deadlines, as shares of the time budget: the paper's search (in its own thread), the anytime
#: passes when a path is already known, and when none is; what remains is for post-optimisation
PAPER_END_SHARE = 0.9
ANYTIME_END_SHARE = 0.75
NO_PATH_END_SHARE = 0.9
#: weights after the paper's: w <- 1 + (w - 1) * WEIGHT_DECAY until below 1.01, then 1
WEIGHT_DECAY = 0.5
MAX_SOLUTIONS = 64
#: candidates longer than this factor times the best path so far are not post-optimised
POST_OPT_SKIP_RATIO = 1.03


def _total(segments: list[Segment]) -> float:
    return float(sum(s.length_m for s in segments))


@dataclass(frozen=True, slots=True)
class _Scene:
    """Arrays shared by the kernels of the main thread for one problem: ``grid`` (exact inflated
    radii, for the final check) and ``padded`` (radii + pad, for everything the improvement mode
    builds). The paper's search, in its own thread, builds its own (each grid has its own scratch)."""

    problem: PlanningProblem
    config: PlannerConfig
    region: FloatArray
    grid: ZoneGrid
    padded: ZoneGrid
    radius_m: float

    @classmethod
    def build(cls, problem: PlanningProblem, config: PlannerConfig) -> _Scene:
        obstacles = problem.obstacles(config.region_margin_m)
        region = obstacles.region.as_array()
        bounds = (float(region[0]), float(region[1]), float(region[2]), float(region[3]))
        zx = obstacles._zx
        zy = obstacles._zy
        zr = obstacles.inflated_radii_m
        r = problem.min_turn_radius_m
        grid = ZoneGrid.build(zx, zy, zr, bounds, polygons=problem.packed_polygons())
        cell = float(grid.meta[2])
        pad = CLEARANCE_PAD_PER_RADIUS * r
        padded = ZoneGrid.build(zx, zy, zr + pad, bounds, cell_m=cell, polygons=problem.packed_polygons(pad))
        return cls(problem=problem, config=config, region=region, grid=grid, padded=padded, radius_m=r)

    def kernel_scene(self, padded: bool = True) -> _k.Scene:
        """The kernels' scene of the padded (default) or exact zones, in the search region."""
        return (self.padded if padded else self.grid).kernel_scene(self.region)


# ----------------------------------------------------------------------------------------------
# searches


@dataclass
class _Run:
    """What the searches produced so far: candidate paths (with the Dubins word of their tail) and
    the searches' counters and final status codes (None when a search did not run)."""

    candidates: list[tuple[list[Segment], str]]
    expanded: int = 0
    generated: int = 0
    open_size: int = 0
    paper_status: PlanStatus | None = None
    anytime_status: int | None = None
    trace: SearchTrace | None = None


def _paper_search(scene: _Scene, channel: _Channel, run: _Run) -> None:
    """Paper mode's own search (:func:`~gcsplan.planner.search.plan_path`, unchanged), recorded in
    ``run``; it stops at the channel's deadline through the progress object it is given."""
    progress = SearchProgress()
    progress.array = channel.progress
    res = plan_path(scene.problem, scene.config, progress)
    run.expanded += res.expanded_nodes
    run.generated += res.generated_nodes
    run.open_size = res.open_size_at_end
    run.paper_status = res.status
    run.trace = res.trace
    if res.status is PlanStatus.SOLVED:
        run.candidates.append((list(res.segments), res.dubins_word))


def anytime_weights(w0: float) -> FloatArray:
    """The weights of the anytime passes: ``w0``, then halving the excess over 1, ending at 1.

    >>> [round(float(w), 4) for w in anytime_weights(1.25)]
    [1.25, 1.125, 1.0625, 1.0312, 1.0156, 1.0078, 1.0]
    """
    ws = [float(w0)]
    while ws[-1] > 1.01:
        ws.append(1.0 + (ws[-1] - 1.0) * WEIGHT_DECAY)
    if ws[-1] != 1.0:
        ws.append(1.0)
    return np.array(ws)


def extremes_first(fractions: tuple[float, ...]) -> tuple[float, ...]:
    """The curvature levels in the order the anytime search pushes children: hardest turns first.

    Children that fall in the same (cell, heading) key are pruned unless strictly cheaper, so the
    first one pushed wins ties. The paper's ascending order lets the 2/3 left turn claim the key of
    the full left turn (12 km primitives turn 7.6 and 5.1 degrees, often the same 5 degree bin), so
    the lattice cannot turn left at the full rate and misses escapes an aircraft can fly.

    >>> extremes_first((-1.0, -0.5, 0.0, 0.5, 1.0))
    (1.0, -1.0, 0.5, -0.5, 0.0)
    """
    return tuple(sorted(fractions, key=lambda f: (-abs(f), -f)))


def _anytime_search(scene: _Scene, channel: _Channel, run: _Run, bound: GoalDistanceBound | None,
                    incumbent: float) -> None:
    p = scene.problem
    c = scene.config
    r = scene.radius_m
    lat = lattice(p, c, extremes_first(c.curvature_fractions))
    if bound is not None:
        kb = bound.kernel_bound()
    else:
        z = np.zeros(1)
        kb = _k.GoalBound(z, z, np.zeros(len(p.zones) + 1, dtype=np.int64), np.zeros(1, dtype=np.int64), 0.0,
                          z, z, z, z, False)
    out = _k.anytime_search(lat, scene.kernel_scene(), kb, anytime_weights(c.heuristic_weight), channel.progress,
                            channel.control, incumbent, MAX_SOLUTIONS)
    (status, n_sol, sol_node, sol_word, sol_params, sol_cost, _sol_w,
     nx, ny, nyaw, _ng, npar, nprim, expanded, generated, open_end, _passes) = out
    run.expanded += int(expanded)
    run.generated += int(generated)
    run.open_size = int(open_end)
    run.anytime_status = int(status)
    # best solutions first
    order = np.argsort(sol_cost[:n_sol])
    for i in order:
        segs = chain_segments(nx, ny, nyaw, npar, nprim, int(sol_node[i]), int(sol_word[i]), sol_params[i],
                              lat.curvatures, c.primitive_length_m, r)
        run.candidates.append((segs, WORDS[int(sol_word[i])]))


# ----------------------------------------------------------------------------------------------
# post-optimisation


def _links(segments: list[Segment]) -> list[list[Segment]]:
    """The links between the junctions of a path: one per segment."""
    return [[s] for s in segments]


def _assemble(scene: _Scene, vias: FloatArray, fixed: np.ndarray, originals: dict[tuple[float, float, float],
              list[Segment]]) -> list[Segment] | None:
    """Segments of a via chain: kept original links, else the shortest free Dubins word, each link
    starting where the previous one really ends. None if a link cannot be built."""
    ks = scene.kernel_scene()
    r = scene.radius_m
    work = np.empty((6, 3))
    out: list[Segment] = []
    pose = Pose2(float(vias[0, 0]), float(vias[0, 1]), float(vias[0, 2]))
    for k in range(vias.shape[0] - 1):
        if fixed[k]:
            key = (float(vias[k, 0]), float(vias[k, 1]), float(vias[k, 2]))
            segs = originals.get(key)
            if segs is None:
                return None
            out.extend(segs)
            pose = segs[-1].end
            continue
        b = vias[k + 1]
        wd, _ = _k.dubins_free_best(pose.x_m, pose.y_m, pose.yaw_rad, float(b[0]), float(b[1]), float(b[2]),
                                    r, ks, work, math.inf)
        if wd < 0:
            return None
        dp = DubinsPath(pose, WORDS[int(wd)], (work[wd, 0] * r, work[wd, 1] * r, work[wd, 2] * r), r)
        segs = list(dp.segments("shortcut"))
        if not segs:
            continue
        out.extend(segs)
        pose = segs[-1].end
    return out


def _valid(scene: _Scene, segments: list[Segment]) -> bool:
    """Every segment exactly outside the (unpadded) inflated zones and inside the region, and the
    chain ends on the goal pose."""
    ks = scene.kernel_scene(padded=False)
    for s in segments:
        x, y, yaw = s.start
        if not _k.seg_free(x, y, yaw, s.curvature_1pm, s.length_m, ks):
            return False
    end = segments[-1].end
    g = scene.problem.goal
    scale = max(1.0, abs(g.x_m), abs(g.y_m))
    return (math.hypot(end.x_m - g.x_m, end.y_m - g.y_m) <= 1e-7 * scale
            and abs(_k.wrap_pi(end.yaw_rad - g.yaw_rad)) <= 1e-9)


def _refine(scene: _Scene, vias: FloatArray, fixed_len: FloatArray, channel: _Channel,
            max_evals: int) -> tuple[FloatArray, float, np.ndarray]:
    r = scene.radius_m
    v, total, _evals, fx = _k.refine_vias(vias, fixed_len, r, scene.kernel_scene(), 0.25 * r, 1e-7 * r, max_evals,
                                          channel.control)
    return v, float(total), fx


def _midpoints(scene: _Scene, vias: FloatArray, fixed_len: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The chain with one more via in the middle of every long Dubins link (same total length: a
    piece of a shortest Dubins path is the shortest Dubins path between its ends)."""
    r = scene.radius_m
    words, params, lens = _k.chain_words(vias, r, scene.kernel_scene())
    rows: list[FloatArray] = [vias[0]]
    flen: list[float] = []
    for k in range(vias.shape[0] - 1):
        if math.isnan(fixed_len[k]) and words[k] >= 0 and lens[k] > 0.05 * r:
            a = Pose2(float(vias[k, 0]), float(vias[k, 1]), float(vias[k, 2]))
            dp = DubinsPath(a, WORDS[int(words[k])], (float(params[k, 0]) * r, float(params[k, 1]) * r,
                                                     float(params[k, 2]) * r), r)
            half = 0.5 * dp.length_m
            acc = 0.0
            mid = a
            for s in dp.segments("shortcut"):
                if acc + s.length_m >= half:
                    mid = s.pose_at(half - acc)
                    break
                acc += s.length_m
            rows.append(np.array([mid.x_m, mid.y_m, mid.yaw_rad]))
            flen += [math.nan, math.nan]
        else:
            flen.append(float(fixed_len[k]))
        rows.append(vias[k + 1])
    return np.array(rows, dtype=np.float64), np.array(flen, dtype=np.float64)


def post_optimize(scene: _Scene, segments: list[Segment], channel: _Channel, insert_rounds: int = 2,
                  max_evals: int = 200_000) -> list[Segment]:
    """A path no longer than ``segments``, from the same start to the same goal pose.

    The junctions of the input (the ends of its segments) become via poses;
    :func:`_kernels.shortcut.shortcut_dp` keeps the shortest chain of exact free Dubins shortcuts between
    them (a shortest Dubins path is never longer than the piece of path it replaces),
    :func:`_kernels.shortcut.refine_vias` then moves, turns and deletes the remaining vias (pattern
    search), and new vias are inserted in the middle of long links for another round. The input is
    returned unchanged unless something strictly shorter and exactly clear is found.
    """
    length_in = float(sum(s.length_m for s in segments))
    links = _links(segments)
    g = scene.problem.goal
    poses = np.array([tuple(links[0][0].start)] + [tuple(lk[-1].end) for lk in links], dtype=np.float64)
    poses[-1] = (g.x_m, g.y_m, g.yaw_rad)
    orig_len = np.array([sum(s.length_m for s in lk) for lk in links], dtype=np.float64)
    # original links by their start pose (vias next to a kept original link never move)
    originals = {(float(poses[i, 0]), float(poses[i, 1]), float(poses[i, 2])): links[i] for i in range(len(links))}
    r = scene.radius_m
    idx, kinds, _total = _k.shortcut_dp(poses, orig_len, r, scene.kernel_scene(), 1_000_000)
    vias = poses[idx]
    fixed_len = np.array([orig_len[idx[k]] if kinds[k] < 0 else math.nan for k in range(kinds.size)])
    best = _assemble(scene, vias, ~np.isnan(fixed_len), originals)
    best_len = float(sum(s.length_m for s in best)) if best else math.inf
    for rnd in range(insert_rounds + 1):
        if channel.stopped():
            break
        if rnd:
            vias, fixed_len = _midpoints(scene, vias, fixed_len)
        vias, _total, fixed = _refine(scene, vias, fixed_len, channel, max_evals)
        fixed_len = np.full(fixed.size, math.nan)
        for k in np.flatnonzero(fixed):
            key = (float(vias[k, 0]), float(vias[k, 1]), float(vias[k, 2]))
            fixed_len[k] = sum(s.length_m for s in originals[key])
        cand = _assemble(scene, vias, fixed, originals)
        if cand is None:
            break
        cl = float(sum(s.length_m for s in cand))
        if not cl < best_len - 1e-6 * r:
            break
        best, best_len = cand, cl
    if best is not None and best_len < length_in and _valid(scene, best):
        return best
    return segments


def _seed_from_lower_bound(scene: _Scene, bound: GoalDistanceBound | None) -> list[Segment] | None:
    """A chain through tangent poses at the middle of each circle contact of the Euclidean
    shortest path, joined by shortest free Dubins words (None when a link is blocked)."""
    if bound is None:
        return None
    p = scene.problem
    zx, zy, zr = scene.grid.zx, scene.grid.zy, scene.grid.zr
    path = shortest_path_around_circles(p.start[:2], p.goal[:2], np.c_[zx, zy], zr, grid=scene.grid)
    if not path.reachable:
        return None
    pad = CLEARANCE_PAD_PER_RADIUS * scene.radius_m
    verts = path.vertices
    rows = [tuple(p.start)]
    i = 1
    while i < len(verts) - 1:
        c = verts[i][2]
        j = i
        while j + 1 < len(verts) - 1 and verts[j + 1][2] == c:
            j += 1
        ex, ey = verts[i][0], verts[i][1]
        xx, xy = verts[j][0], verts[j][1]
        px, py = verts[i - 1][0], verts[i - 1][1]
        cx, cy, cr = float(zx[c]), float(zy[c]), float(zr[c])
        ccw = (ex - cx) * (ey - py) - (ey - cy) * (ex - px) > 0.0
        a0 = math.atan2(ey - cy, ex - cx)
        a1 = math.atan2(xy - cy, xx - cx)
        sweep = (a1 - a0) % (2 * math.pi) if ccw else -((a0 - a1) % (2 * math.pi))
        am = a0 + 0.5 * sweep
        rr = cr + 4.0 * pad
        yaw = am + (math.pi / 2 if ccw else -math.pi / 2)
        rows.append((cx + rr * math.cos(am), cy + rr * math.sin(am), float(_k.wrap_pi(yaw))))
        i = j + 1
    rows.append(tuple(p.goal))
    vias = np.array(rows, dtype=np.float64)
    segs = _assemble(scene, vias, np.zeros(vias.shape[0] - 1, dtype=np.bool_), {})
    if segs is None or not _valid(scene, segs):
        return None
    return segs


# ----------------------------------------------------------------------------------------------
# entry point


def plan_optimized(problem: PlanningProblem, config: PlannerConfig, progress: SearchProgress | None = None
                   ) -> SearchResult:
    """Plan ``problem`` in the improvement mode within ``config.time_budget_s`` seconds.

    Returns a :class:`SearchResult` like :func:`gcsplan.planner.search.plan_path`: SOLVED with the
    shortest path found (never longer than paper mode's on the same input when paper mode's search
    ends within the budget), or a failure: the initialisation failures of
    :func:`~gcsplan.planner.search.initial_failure` (START_IN_ZONE, GOAL_IN_ZONE, INFEASIBLE with the
    zones involved), CANCELLED, TIME_LIMIT when a search was still running at the end of the budget,
    NODE_LIMIT, or OPEN_EXHAUSTED when both searches ran out of nodes to expand.
    """
    warm_up()
    t0 = time.perf_counter()
    early = initial_failure(problem, config)
    if early is not None:
        return early
    budget_s = float(config.time_budget_s)
    scene = _Scene.build(problem, config)
    run = _Run(candidates=[])
    best: list[Segment] | None = None
    best_len = math.inf
    best_word = ""

    def consider(segs: list[Segment], word: str) -> None:
        nonlocal best, best_len, best_word
        length = float(sum(s.length_m for s in segs))
        if length < best_len:
            best, best_len = segs, length
            best_word = word if segs[-1].source == "dubins" else ""

    with _Budget(progress, t0, budget_s) as budget:
        # the paper's search runs in its own thread (the kernels release the GIL), so on a machine
        # with two cores it costs the other searches nothing and may use most of the budget
        paper_run = _Run(candidates=[])
        paper_channel = budget.channel(PAPER_END_SHARE)
        errors: list[BaseException] = []

        def paper() -> None:
            try:
                _paper_search(scene, paper_channel, paper_run)
            except BaseException as exc:  # re-raised in this thread below
                errors.append(exc)

        paper_thread = threading.Thread(target=paper, name="gcsplan-paper-search", daemon=True)
        paper_thread.start()
        main = budget.channel(1.0)
        bound = None
        if len(problem.zones) <= GEO_HEURISTIC_MAX_ZONES and not main.stopped():
            bound = GoalDistanceBound((problem.goal.x_m, problem.goal.y_m), scene.padded)
            seed = _seed_from_lower_bound(scene, bound)
            if seed is not None:
                consider(post_optimize(scene, seed, main), "")
        if not main.stopped():
            share = ANYTIME_END_SHARE if best is not None else NO_PATH_END_SHARE
            _anytime_search(scene, budget.channel(share), run, bound, math.inf)
        paper_thread.join()  # its kernel stops by itself at PAPER_END_SHARE of the budget
        if errors:
            raise errors[0]
        # post-optimise the candidates, shortest first; one much longer than the best path so far
        # rarely wins (post-optimisation shortens by a few per cent) and is only compared as it is
        for segs, word in sorted(run.candidates + paper_run.candidates, key=lambda c: _total(c[0])):
            if main.stopped() or _total(segs) > best_len * POST_OPT_SKIP_RATIO:
                consider(segs, word)
            else:
                consider(post_optimize(scene, segs, main), word)
        cancelled = budget.cancelled
    run.expanded += paper_run.expanded
    run.generated += paper_run.generated
    run.paper_status = paper_run.paper_status
    run.trace = paper_run.trace
    common = {
        "expanded_nodes": run.expanded,
        "generated_nodes": run.generated,
        "open_size_at_end": run.open_size,
        "planning_time_s": time.perf_counter() - t0,
        "trace": run.trace or SearchTrace.empty(),
    }
    if best is not None:
        return SearchResult(status=PlanStatus.SOLVED, segments=tuple(best), dubins_word=best_word,
                            **common)  # type: ignore[arg-type]
    status, reason = _failure(run, cancelled, config)
    return SearchResult(status=status, failure_reason=reason, **common)  # type: ignore[arg-type]


def _failure(run: _Run, cancelled: bool, config: PlannerConfig) -> tuple[PlanStatus, str]:
    """The status and message of a run that found no path."""
    if cancelled:
        return PlanStatus.CANCELLED, f"the search was stopped after {run.expanded} expansions"
    stopped = run.paper_status in (None, PlanStatus.CANCELLED) or run.anytime_status in (
        None, _k.AS_STOPPED, _k.AS_CANCELLED)
    if stopped:
        return PlanStatus.TIME_LIMIT, (
            f"no path found within planner.time_budget_s = {config.time_budget_s:g} s ({run.expanded} "
            f"expansions); raise the budget, or the scene may have no solution"
        )
    if run.paper_status is PlanStatus.NODE_LIMIT or run.anytime_status == _k.AS_NODE_LIMIT:
        return PlanStatus.NODE_LIMIT, (
            f"node limit reached: planner.node_limit = {config.node_limit} nodes generated without a "
            f"collision-free Dubins connection"
        )
    return PlanStatus.OPEN_EXHAUSTED, (
        f"the searches exhausted OPEN after {run.expanded} expansions: no chain of primitives reaches a "
        f"collision-free Dubins connection inside the search region"
    )


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) the improvement mode's kernels outside any
    timing, like :func:`gcsplan.planner.search.warm_up` for the paper's."""
    global _warm
    if _warm:
        return
    from gcsplan.planner.search import warm_up as warm_paper
    from gcsplan.zones import CircleZone

    warm_paper()
    zones = (CircleZone(name="a", x_m=400.0, y_m=30.0, radius_m=60.0),
             CircleZone(name="b", x_m=700.0, y_m=-40.0, radius_m=50.0))
    prob = PlanningProblem(start=Pose2(0.0, 0.0, 0.0), goal=Pose2(1100.0, 0.0, 0.0), zones=zones, margin_m=5.0,
                           min_turn_radius_m=100.0)
    cfg = PlannerConfig.for_radius(100.0, mode=PlannerMode.OPTIMIZE, time_budget_s=60.0)
    _warm = True
    plan_optimized(prob, cfg)
    initial_failure(dataclasses.replace(prob, start=Pose2(300.0, 30.0, 0.0)), cfg)
