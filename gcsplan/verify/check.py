"""Independent verification of a trajectory: continuity, curvature, end poses and exact clearance.

This module deliberately shares no geometry code with the search (it does not import the planner's
kernels, collision model or propagation): it recomputes every segment end and every closest point
with its own closed forms, and cross-checks the closed-form clearance against dense sampling.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, wrap_to_pi
from gcsplan.zones import CircleZone, PolygonZone

if TYPE_CHECKING:  # the type only: the segments are measured with this module's own closed forms
    from gcsplan.planner.state_space import Segment

POSITION_TOL_M = 1e-3
YAW_TOL_RAD = 1e-6
CURVATURE_REL_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class VerificationReport:
    """Result of :func:`verify_trajectory`; ``ok`` is True only when ``problems`` is empty."""

    ok: bool
    problems: tuple[str, ...]
    min_clearance_m: float
    min_clearance_at_m: float
    min_clearance_zone: str
    zone_min_clearance_m: dict[str, float] = field(default_factory=dict)
    zone_min_clearance_at_m: dict[str, float] = field(default_factory=dict)
    zone_pass_side: dict[str, str] = field(default_factory=dict)
    max_abs_curvature_1pm: float = 0.0
    max_position_gap_m: float = 0.0
    max_yaw_gap_rad: float = 0.0
    start_position_error_m: float = 0.0
    start_yaw_error_rad: float = 0.0
    goal_position_error_m: float = 0.0
    goal_yaw_error_rad: float = 0.0
    sampled_min_clearance_m: float = math.inf


#: the relative precision below which an arc is measured as its chord (about 45 ulp of its radius)
NEARLY_STRAIGHT = 1e-14


def _end(x: float, y: float, yaw: float, k: float, length: float) -> tuple[float, float, float]:
    if k == 0.0:
        return x + length * math.cos(yaw), y + length * math.sin(yaw), yaw
    # chord form: independent of the propagation formula used by the planner
    dpsi = k * length
    chord = 2.0 * math.sin(dpsi / 2.0) / k
    mid = yaw + dpsi / 2.0
    return x + chord * math.cos(mid), y + chord * math.sin(mid), yaw + dpsi


def _closest(x: float, y: float, yaw: float, k: float, length: float, cx: FloatArray, cy: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Distance from each centre to the segment and the arc length of the closest point.

    An arc so nearly straight that its centre's distance would lose more digits than the arc bulges
    (sagitta ``|k| L² / 8`` within ``NEARLY_STRAIGHT * r``) is measured as its chord, less the sagitta: a
    distance that is never larger than the true one, and within about 1e-7 L of it.
    """
    sagitta = abs(k) * length * length / 8.0
    if k == 0.0 or sagitta <= NEARLY_STRAIGHT / abs(k):
        ux, uy = math.cos(yaw), math.sin(yaw)
        t = np.clip((cx - x) * ux + (cy - y) * uy, 0.0, length)
        return np.hypot(cx - (x + t * ux), cy - (y + t * uy)) - sagitta, t
    r = 1.0 / abs(k)
    side = 1.0 if k > 0 else -1.0
    ox = x - side * r * math.sin(yaw)
    oy = y + side * r * math.cos(yaw)
    # angle travelled along the arc to reach the radial line through each centre
    a0 = math.atan2(y - oy, x - ox)
    ac = np.arctan2(cy - oy, cx - ox)
    travel = np.mod(side * (ac - a0), 2 * math.pi)  # in [0, 2pi)
    sweep = abs(k) * length
    dc = np.hypot(cx - ox, cy - oy)
    on_arc = travel <= sweep
    d_arc = np.abs(dc - r)
    ex, ey, _ = _end(x, y, yaw, k, length)
    d0 = np.hypot(cx - x, cy - y)
    d1 = np.hypot(cx - ex, cy - ey)
    d_end = np.minimum(d0, d1)
    s_end = np.where(d0 <= d1, 0.0, length)
    dist = np.where(on_arc, np.minimum(d_arc, d_end), d_end)
    s = np.where(on_arc & (d_arc <= d_end), travel * r, s_end)
    return dist, s


_OCTANTS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


def _octant(east_m: float, north_m: float) -> str:
    """The compass octant ("N", "NE", ...) of a direction given by its east and north components."""
    ang = math.degrees(math.atan2(east_m, north_m)) % 360.0
    return _OCTANTS[int(((ang + 22.5) % 360.0) // 45.0)]


@dataclass(slots=True)
class _Continuity:
    """Gaps between consecutive segments, the largest curvature and the pose the path ends in."""

    max_gap_m: float = 0.0
    max_yaw_gap_rad: float = 0.0
    max_abs_curvature_1pm: float = 0.0
    end: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _continuity(trajectory: Trajectory, min_turn_radius_m: float, pos_tol: float, problems: list[str]
                ) -> _Continuity:
    """Continuity and curvature, recomputed with the chord formula."""
    segs = trajectory.segments
    out = _Continuity()
    klim = 1.0 / min_turn_radius_m
    yaw_run = segs[0].start.yaw_rad
    px, py, pyaw = segs[0].start
    for i, sg in enumerate(segs):
        x, y, yaw = sg.start
        k = sg.curvature_1pm
        out.max_abs_curvature_1pm = max(out.max_abs_curvature_1pm, abs(k))
        if abs(k) > klim * (1.0 + CURVATURE_REL_TOL):
            problems.append(f"segment {i}: |curvature| {abs(k):.6g} 1/m exceeds 1/R_min = {klim:.6g} 1/m")
        if not sg.length_m > 0:
            problems.append(f"segment {i}: length_m {sg.length_m} is not > 0")
        if i:
            gap = math.hypot(x - px, y - py)
            ygap = abs(wrap_to_pi(yaw - pyaw))
            out.max_gap_m = max(out.max_gap_m, gap)
            out.max_yaw_gap_rad = max(out.max_yaw_gap_rad, ygap)
            if gap > pos_tol:
                problems.append(f"segment {i}: starts {gap:.6g} m from the end of segment {i - 1}")
            if ygap > YAW_TOL_RAD:
                problems.append(f"segment {i}: yaw jumps by {math.degrees(ygap):.6g} deg")
        px, py, pyaw = _end(x, y, yaw, k, sg.length_m)
        yaw_run = pyaw
    out.end = (px, py, yaw_run)
    return out


@dataclass(slots=True)
class _Clearances:
    """Per zone (circles, then polygons, by name): the least clearance, where, and on which side."""

    zone_min: dict[str, float]
    zone_at: dict[str, float]
    sides: dict[str, str]


def _circle_clearances(trajectory: Trajectory, zones: Sequence[CircleZone], cx: FloatArray, cy: FloatArray,
                       rr: FloatArray) -> _Clearances:
    """Exact clearance of the path to each circle, from the closed-form closest points.

    :func:`_closest` for every segment at once: the per-segment constants with the same scalar operations,
    then one (segments, zones) array per step; each zone's least clearance is on the first segment that
    reaches it, as a scan keeping strict improvements finds it.
    """
    names = [z.name for z in zones]
    best = np.full(len(zones), math.inf)
    best_at = np.zeros(len(zones))
    best_xy = np.zeros((len(zones), 2))
    segs = trajectory.segments
    if len(zones) and segs:
        d, s = _closest_all(segs, cx, cy)
        clr = d - rr[None, :]
        first = np.argmin(clr, axis=0)
        cols = np.arange(len(zones))
        bases = np.array([0.0, *itertools.accumulate(sg.length_m for sg in segs)][:-1])
        best = clr[first, cols]
        best_at = bases[first] + s[first, cols]
    out = _Clearances(zone_min={n: float(v) for n, v in zip(names, best, strict=True)},
                      zone_at={n: float(v) for n, v in zip(names, best_at, strict=True)}, sides={})
    if len(zones):
        pts = trajectory.sample_at(best_at)
        best_xy = pts[:, 1:3]
    for i, n in enumerate(names):
        out.sides[n] = _octant(best_xy[i, 0] - cx[i], best_xy[i, 1] - cy[i])
    return out


def _closest_all(segs: Sequence[Segment], cx: FloatArray, cy: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:func:`_closest` of every segment: (segments, centres) distances and arc lengths, the same floats."""
    n = len(segs)
    line = np.zeros(n, dtype=bool)
    # a line's x, y, ux, uy, length, sagitta; an arc's x, y, ox, oy, a0, side, r, sweep, length
    c = np.zeros((n, 9))
    ends = np.zeros((n, 2))
    for i, sg in enumerate(segs):
        x, y, yaw = sg.start
        k, length = sg.curvature_1pm, sg.length_m
        sagitta = abs(k) * length * length / 8.0
        if k == 0.0 or sagitta <= NEARLY_STRAIGHT / abs(k):
            line[i] = True
            c[i, :6] = (x, y, math.cos(yaw), math.sin(yaw), length, sagitta)
            continue
        r = 1.0 / abs(k)
        side = 1.0 if k > 0 else -1.0
        ox = x - side * r * math.sin(yaw)
        oy = y + side * r * math.cos(yaw)
        c[i, :] = (x, y, ox, oy, math.atan2(y - oy, x - ox), side, r, abs(k) * length, length)
        ex, ey, _ = _end(x, y, yaw, k, length)
        ends[i] = (ex, ey)
    dist = np.empty((n, cx.shape[0]))
    s = np.empty((n, cx.shape[0]))
    zx, zy = cx[None, :], cy[None, :]
    li = np.nonzero(line)[0]
    if li.size:
        lx, ly, ux, uy, ll, sag = (c[li, j, None] for j in range(6))
        t = np.clip((zx - lx) * ux + (zy - ly) * uy, 0.0, ll)
        dist[li] = np.hypot(zx - (lx + t * ux), zy - (ly + t * uy)) - sag
        s[li] = t
    ai = np.nonzero(~line)[0]
    if ai.size:
        ax, ay, ox_, oy_, a0, side_, r_, sweep, al = (c[ai, j, None] for j in range(9))
        ex_, ey_ = ends[ai, 0, None], ends[ai, 1, None]
        ac = np.arctan2(zy - oy_, zx - ox_)
        travel = np.mod(side_ * (ac - a0), 2 * math.pi)
        dc = np.hypot(zx - ox_, zy - oy_)
        on_arc = travel <= sweep
        d_arc = np.abs(dc - r_)
        d0 = np.hypot(zx - ax, zy - ay)
        d1 = np.hypot(zx - ex_, zy - ey_)
        d_end = np.minimum(d0, d1)
        s_end = np.where(d0 <= d1, 0.0, al)
        dist[ai] = np.where(on_arc, np.minimum(d_arc, d_end), d_end)
        s[ai] = np.where(on_arc & (d_arc <= d_end), travel * r_, s_end)
    return dist, s


def _polygon_clearances(trajectory: Trajectory, polygons: Sequence[PolygonZone], pverts: Sequence[FloatArray],
                        samples: FloatArray, out: _Clearances) -> None:
    """Exact boundary distance of the path to each polygon (containment makes it negative), into ``out``."""
    segs = trajectory.segments
    bases = [0.0] * len(segs)
    s_base = 0.0
    for i, sg in enumerate(segs):
        bases[i] = s_base
        s_base += sg.length_m
    lengths = np.array([sg.length_m for sg in segs], dtype=np.float64)
    mid = trajectory.sample_at(np.asarray(bases) + 0.5 * lengths) if polygons else samples
    for p, verts in zip(polygons, pverts, strict=True):
        # the first segment of least clearance, as a scan in order keeping strict improvements finds it; a
        # segment's points lie within half its length of its midpoint, so it cannot come nearer than the
        # midpoint's distance less that (and a rounding allowance): segments are taken by that bound and
        # the rest is left out once the bound exceeds the best clearance
        allow = 1e-6 + 1e-9 * (float(np.abs(verts).max()) + float(np.abs(mid[:, 1:3]).max()) + float(lengths.max()))
        low = _poly.point_signed_distance(verts, mid[:, 1], mid[:, 2]) - 0.5 * lengths - allow
        pbest, pat, first = math.inf, 0.0, len(segs)
        for i in np.argsort(low, kind="stable").tolist():
            if low[i] > pbest:
                break
            sg = segs[i]
            x, y, yaw = sg.start
            pd, ps = _poly.segment_polygon_clearance(x, y, yaw, sg.curvature_1pm, sg.length_m, verts)
            if pd < pbest or (pd == pbest and i < first):
                pbest, pat, first = pd, bases[i] + ps, i
        if pbest <= 0.0:
            # the path meets or enters the polygon: report how deep it goes (dense samples)
            sd = _poly.point_signed_distance(verts, samples[:, 1], samples[:, 2])
            k = int(np.argmin(sd))
            if float(sd[k]) < pbest:
                pbest, pat = float(sd[k]), float(samples[k, 0])
        out.zone_min[p.name] = pbest
        out.zone_at[p.name] = pat
        q = trajectory.sample_at(np.array([pat]))[0]
        _, near = _poly.point_boundary_distance(verts, np.array([q[1]]), np.array([q[2]]))
        out.sides[p.name] = _octant(q[1] - near[0, 0], q[2] - near[0, 1])


def verify_trajectory(
    trajectory: Trajectory,
    *,
    start: Sequence[float],
    goal: Sequence[float],
    zones: Sequence[CircleZone],
    margin_m: float,
    min_turn_radius_m: float,
    region: Sequence[float] | None = None,
    sample_step_m: float | None = None,
    polygons: Sequence[PolygonZone] = (),
) -> VerificationReport:
    """Check ``trajectory`` against the problem it was planned for.

    Parameters
    ----------
    start, goal : (x_m, y_m, yaw_rad)
        The required end poses.
    zones : sequence of CircleZone
        True zone radii; clearance must be strictly greater than ``margin_m`` everywhere.
    polygons : sequence of PolygonZone
        Polygonal zones; the clearance to each (distance to its boundary, negative inside) must
        be strictly greater than ``margin_m`` everywhere. Reported with the circles by name.
    region : (x_min_m, x_max_m, y_min_m, y_max_m), optional
        When given, the dense samples must lie inside it.
    sample_step_m : float, optional
        Step of the dense cross-check (default: min turn radius / 200).
    """
    problems: list[str] = []
    segs = trajectory.segments
    scale = max(1.0, max(abs(v) for v in (*start[:2], *goal[:2])))
    pos_tol = POSITION_TOL_M * max(1.0, scale / 1e5)
    cont = _continuity(trajectory, min_turn_radius_m, pos_tol, problems)
    px, py, yaw_run = cont.end

    s0 = segs[0].start
    e_start = math.hypot(s0.x_m - start[0], s0.y_m - start[1])
    y_start = abs(wrap_to_pi(s0.yaw_rad - start[2]))
    e_goal = math.hypot(px - goal[0], py - goal[1])
    y_goal = abs(wrap_to_pi(yaw_run - goal[2]))
    if e_start > pos_tol or y_start > YAW_TOL_RAD:
        problems.append(f"start pose missed by {e_start:.6g} m / {math.degrees(y_start):.6g} deg")
    if e_goal > pos_tol or y_goal > YAW_TOL_RAD:
        problems.append(f"goal pose missed by {e_goal:.6g} m / {math.degrees(y_goal):.6g} deg")

    # exact clearance
    names = [z.name for z in zones]
    cx = np.array([z.x_m for z in zones], dtype=np.float64)
    cy = np.array([z.y_m for z in zones], dtype=np.float64)
    rr = np.array([z.radius_m for z in zones], dtype=np.float64)
    clear = _circle_clearances(trajectory, zones, cx, cy, rr)
    step = sample_step_m if sample_step_m is not None else min_turn_radius_m / 200.0
    samples = trajectory.sample(step)
    pverts = [_poly.counter_clockwise(_poly.as_vertices(p.vertices_m)) for p in polygons]
    _polygon_clearances(trajectory, polygons, pverts, samples, clear)
    zone_min, zone_at = clear.zone_min, clear.zone_at
    all_names = [*names, *(p.name for p in polygons)]
    if all_names:
        min_zone = min(all_names, key=lambda n: zone_min[n])
        min_clr, min_at = zone_min[min_zone], zone_at[min_zone]
    else:
        min_clr, min_at, min_zone = math.inf, 0.0, ""
    for n in all_names:
        if not zone_min[n] > margin_m:
            problems.append(
                f"clearance to zone '{n}' is {zone_min[n]:.3f} m at s = {zone_at[n]:.1f} m, "
                f"required > {margin_m:g} m"
            )

    # dense cross-check of the closed form (and of the region)
    sampled_min = math.inf
    if len(zones):
        dd = np.hypot(samples[:, 1, None] - cx[None, :], samples[:, 2, None] - cy[None, :]) - rr[None, :]
        sampled_min = float(dd.min())
    for verts in pverts:
        sampled_min = min(sampled_min, float(_poly.point_signed_distance(verts, samples[:, 1], samples[:, 2]).min()))
    if all_names and sampled_min < min_clr - 1e-6 * max(1.0, abs(min_clr)):
        problems.append(
            f"dense samples find clearance {sampled_min:.6g} m below the closed-form minimum {min_clr:.6g} m"
        )
    if region is not None:
        x0, x1, y0, y1 = region
        out = (samples[:, 1] < x0) | (samples[:, 1] > x1) | (samples[:, 2] < y0) | (samples[:, 2] > y1)
        if out.any():
            problems.append(f"{int(out.sum())} samples leave the search region")

    return VerificationReport(
        ok=not problems,
        problems=tuple(problems),
        min_clearance_m=min_clr,
        min_clearance_at_m=min_at,
        min_clearance_zone=min_zone,
        zone_min_clearance_m=zone_min,
        zone_min_clearance_at_m=zone_at,
        zone_pass_side=clear.sides,
        max_abs_curvature_1pm=cont.max_abs_curvature_1pm,
        max_position_gap_m=cont.max_gap_m,
        max_yaw_gap_rad=cont.max_yaw_gap_rad,
        start_position_error_m=e_start,
        start_yaw_error_rad=y_start,
        goal_position_error_m=e_goal,
        goal_yaw_error_rad=y_goal,
        sampled_min_clearance_m=sampled_min,
    )
