"""Greedy removal of resampled vertices the flown-path model does not need (wiggly primitive chains).

A vertex goes when the leg that replaces it and the modelled corners at its neighbours
(:func:`gcsplan.waypoints.corners.corner_model`) stay within the cross-track tolerance of the planned
path and keep their share of every zone's slack; the cheapest removal goes first.
"""

from __future__ import annotations

import bisect
import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.polygon_geometry import CheckedShape, PolygonSet, SlackWindow, polygons_clear
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, wrap_to_pi
from gcsplan.waypoints._kernels import SampledPath, simplify_check_args
from gcsplan.waypoints.corners import ResampleSettings, corner_model
from gcsplan.waypoints.legs import point_clearances, polygon_vertices, zone_arrays
from gcsplan.zones import CircleZone, PolygonZone

Vertex = tuple[float, float, str, float, float, float]
"""A resampled vertex on its way to a waypoint: x, y, role, s, curvature, radius."""

_NO_POINTS = np.zeros(0)

#: where a replacing leg is checked, as fractions of its length
_LEG_FRACTIONS = np.linspace(0.0, 1.0, 9)


@dataclass(frozen=True, slots=True)
class SlackSamples:
    """The planned path sampled at arc length ``s``: positions and the slack beyond the margin per zone.

    (The as-flown pre-compensation samples the path with its normals instead:
    :class:`gcsplan.asflown.precompensate.PathSamples`.)
    """

    s: FloatArray
    x: FloatArray
    y: FloatArray
    slack: FloatArray  # (N, Z): clearance beyond the margin per zone


def slack_samples(trajectory: Trajectory, zones: Sequence[CircleZone], margin_m: float, step_m: float,
                 polygons: Sequence[PolygonZone] = ()) -> SlackSamples:
    """Samples of ``trajectory`` every ``step_m`` with their slack to every zone, then every polygon."""
    smp = trajectory.sample(step_m)
    x, y = smp[:, 1], smp[:, 2]
    slack = point_clearances(x, y, *zone_arrays(zones), polygon_vertices(polygons)) - margin_m
    return SlackSamples(smp[:, 0].copy(), x.copy(), y.copy(), np.maximum(slack, 0.0))


class Simplifier:
    """Greedy removal of polygon vertices while the flown-path model stays within tolerance."""

    def __init__(self, pts: list[Vertex], samples: SlackSamples, zones: Sequence[CircleZone],
                 margin_m: float, settings: ResampleSettings, polygons: Sequence[PolygonZone] = ()) -> None:
        self.pts = pts
        self.smp = samples
        self.settings = settings
        self.margin = margin_m
        self.zx, self.zy, self.zr = zone_arrays(zones)
        self.pverts = polygon_vertices(polygons)
        self.n_obstacles = len(zones) + len(polygons)
        n = len(pts)
        self.prev = list(range(-1, n - 1))
        self.next = [*range(1, n), -1]
        self.alive = [True] * n
        # the deviation each side may take: what the placement already allowed, and never more
        # than (slack_fraction) of the local slack
        self.keep = 1.0 - settings.slack_fraction
        self.tol = settings.tolerance_m
        self.step = float(np.median(np.diff(samples.s))) if samples.s.shape[0] > 1 else 0.0
        # what the compiled checks read
        self._s = samples.s.tolist()
        self._left = [bisect.bisect_left(self._s, p[3]) for p in pts]
        self._right = [bisect.bisect_right(self._s, p[3]) for p in pts]
        self._slack = np.ascontiguousarray(samples.slack, dtype=np.float64).reshape(len(self._s), -1)
        self._zones = np.ascontiguousarray(np.column_stack([self.zx, self.zy, self.zr]), dtype=np.float64)
        self._path = SampledPath(x_m=np.ascontiguousarray(samples.x, dtype=np.float64),
                                 y_m=np.ascontiguousarray(samples.y, dtype=np.float64), tolerance_m=float(self.tol),
                                 near_m=float(self.tol + 0.5 * self.step))
        # a polygon whose bounding box lies farther than every need it can have (+ a rounding allowance) from
        # the checked points cannot refuse them: its exact checks are skipped
        nz = len(self.zx)
        self._far = np.array([
            (float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max()),
             (margin_m + self.keep * float(self._slack[:, nz + p].max(initial=0.0)) + 1e-6
              + 1e-9 * float(np.abs(v).max())) if self.keep >= 0.0 else math.inf)
            for p, v in enumerate(self.pverts)
        ], dtype=np.float64).reshape(-1, 5)
        # the polygons' vertices one after the other, polygon p from row starts[p] (compiled checks)
        packed = np.vstack(self.pverts) if self.pverts else np.zeros((0, 2))
        # cost(j) depends on j's neighbours only: the leg a→b replacing it and the corners at a and b with their
        # neighbours; both checks are pure functions of those vertex indices and are kept once computed
        self._legs: dict[tuple[int, int], float | None] = {}
        self._corners: dict[tuple[int, int, int], bool] = {}
        self._polygons = PolygonSet(
            vertices=np.ascontiguousarray(packed, dtype=np.float64),
            starts=np.cumsum([0] + [v.shape[0] for v in self.pverts], dtype=np.int64), boxes=self._far,
            first_column=nz)

    def _section(self, a: int, b: int) -> slice:
        """The samples between vertices a and b (and one beyond each end): ``bisect_left`` of the smaller
        station, ``bisect_right`` of the larger (both monotone, so taken per vertex once)."""
        lo = min(self._left[a], self._left[b])
        hi = max(self._right[a], self._right[b])
        return slice(max(0, lo - 1), min(len(self._s), hi + 1))

    def _window(self, sec: slice) -> SlackWindow:
        """The samples of ``sec`` and the needs they set."""
        return SlackWindow(slack_m=self._slack, lo=sec.start, hi=sec.stop, margin_m=self.margin, keep=self.keep)

    def _polygons_ok(self, shape: CheckedShape, window: SlackWindow) -> bool:
        """The polygons' checks (the circles are checked by :func:`simplify_check`): the points of ``shape``,
        and for a leg the leg A→B itself, keep each polygon's need."""
        if not self.pverts:
            return True
        ok: bool = polygons_clear(self._polygons, shape, window)
        return ok

    def _circles(self, leg: bool, ax: float, ay: float, bx: float, by: float, px: FloatArray, py: FloatArray,
                 sec: slice) -> float:
        """:func:`simplify_check` of the shape against the circles (the records' fields passed one by one)."""
        p = self._path
        dev: float = simplify_check_args(leg, ax, ay, bx, by, px, py, _LEG_FRACTIONS, self._slack, sec.start,
                                         sec.stop, self.margin, self.keep, p.x_m, p.y_m, p.tolerance_m, p.near_m,
                                         self._zones)
        return dev

    def _points_ok(self, px: FloatArray, py: FloatArray, sec: slice) -> bool:
        """Points of the modelled flown path: near the planned path and clear of zones."""
        if not self._circles(False, 0.0, 0.0, 0.0, 0.0, px, py, sec) >= 0.0:
            return False
        if not self.pverts:
            return True
        shape = CheckedShape(leg=False, ax_m=0.0, ay_m=0.0, bx_m=0.0, by_m=0.0, px_m=px, py_m=py,
                             leg_fractions=_LEG_FRACTIONS)
        return self._polygons_ok(shape, self._window(sec))

    def _corner_points(self, a: int, b: int, c: int) -> tuple[FloatArray, FloatArray]:
        """Modelled apex and overshoot points of the corner at b (legs a→b→c)."""
        pa, pb, pc = self.pts[a], self.pts[b], self.pts[c]
        h0 = math.atan2(pb[1] - pa[1], pb[0] - pa[0])
        h1 = math.atan2(pc[1] - pb[1], pc[0] - pb[0])
        turn = wrap_to_pi(h1 - h0)
        if abs(turn) < 1e-12:
            return np.array([pb[0]]), np.array([pb[1]])
        radius = pb[5] if pb[5] > 0 else self.settings.vehicle_turn_radius_m
        cut, over = corner_model(turn, radius, self.settings)
        side = 1.0 if turn > 0 else -1.0
        bis = h0 + 0.5 * turn + side * 0.5 * math.pi  # inward bisector
        xs = [pb[0] + cut * math.cos(bis)]
        ys = [pb[1] + cut * math.sin(bis)]
        if over > 0:
            on = h1 - side * 0.5 * math.pi  # outward normal of the next leg
            xs.append(pb[0] + over * math.cos(on))
            ys.append(pb[1] + over * math.sin(on))
        return np.array(xs), np.array(ys)

    def _leg(self, a: int, b: int) -> float | None:
        """The deviation of the leg a→b from the planned path, or None when the leg is refused."""
        key = (a, b)
        if key in self._legs:
            return self._legs[key]
        pa, pb = self.pts[a], self.pts[b]
        sec = self._section(a, b)
        dev = self._circles(True, pa[0], pa[1], pb[0], pb[1], _NO_POINTS, _NO_POINTS, sec)
        out = dev if dev >= 0.0 else None
        if out is not None and self.pverts:
            shape = CheckedShape(leg=True, ax_m=pa[0], ay_m=pa[1], bx_m=pb[0], by_m=pb[1], px_m=_NO_POINTS,
                                 py_m=_NO_POINTS, leg_fractions=_LEG_FRACTIONS)
            out = dev if self._polygons_ok(shape, self._window(sec)) else None
        self._legs[key] = out
        return out

    def _corner(self, pu: int, u: int, nu: int) -> bool:
        """The modelled corner at u between the legs pu→u→nu keeps the tolerance and the slack."""
        key = (pu, u, nu)
        ok = self._corners.get(key)
        if ok is None:
            cx, cy = self._corner_points(pu, u, nu)
            ok = self._corners[key] = self._points_ok(cx, cy, self._section(pu, nu))
        return ok

    def cost(self, j: int) -> float | None:
        """Deviation added by removing vertex j, or None when the removal is not allowed."""
        a, b = self.prev[j], self.next[j]
        if a < 0 or b < 0 or self.pts[j][2] in ("start", "goal"):
            return None
        dev = self._leg(a, b)
        if dev is None:
            return None
        # the corners at a and b change: a's next and b's previous vertex would be each other
        pa, nb = self.prev[a], self.next[b]
        if pa >= 0 and not self._corner(pa, a, b):
            return None
        if nb >= 0 and not self._corner(a, b, nb):
            return None
        return dev

    def run(self) -> list[Vertex]:
        """The vertices that remain, in order (start and goal always stay)."""
        heap: list[tuple[float, int, int]] = []
        version = [0] * len(self.pts)
        for j in range(len(self.pts)):
            c = self.cost(j)
            if c is not None:
                heapq.heappush(heap, (c, j, 0))
        while heap:
            c, j, ver = heapq.heappop(heap)
            if not self.alive[j] or ver != version[j]:
                continue
            # the entry is current: every removal that could change cost(j) bumped version[j], so
            # cost(j) is still c (a pure function of j's neighbourhood) and j goes
            a, b = self.prev[j], self.next[j]
            self.alive[j] = False
            self.next[a], self.prev[b] = b, a
            for u in (self.prev[a], a, b, self.next[b]):
                if u >= 0 and self.alive[u]:
                    version[u] += 1
                    cu = self.cost(u)
                    if cu is not None:
                        heapq.heappush(heap, (cu, u, version[u]))
        return [p for p, ok in zip(self.pts, self.alive, strict=True) if ok]

