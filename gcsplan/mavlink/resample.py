"""Resampling: the exact trajectory segments become the waypoints an autopilot will fly.

No fixed-wing autopilot flies an arc command, so every turn becomes a short polygon whose legs the
autopilot flies as straight lines, switching to the next leg early (turn anticipation). This module
chooses where those polygon vertices go; :mod:`gcsplan.mavlink.asflown` then checks, independently, what
the vehicle does with them.

Where the vertices of an arc go
-------------------------------
An arc of radius ``R`` and sweep ``Θ`` gets ``n`` vertices, all at one radius ``R_w ≥ R`` from the
arc's centre. The first and the last vertex lie on the tangent lines at the arc's ends, so the legs
that enter and leave the polygon are the adjacent straight segments themselves (a straight
segment gets no waypoints of its own: the legs pass exactly along it). One parameter spans the
family:

* ``R_w = R`` - *chord points*: vertices on the arc (its end points included), every leg inside
  the arc, deepest at the chord midpoints: ``R (1 - cos(δ/2))``.
* ``R_w = R / cos(δ/2)`` - *circumscribed*: the legs touch the arc at their midpoints and the
  vertices stand outside by ``R (sec(δ/2) - 1)``; a vehicle that starts each turn at the tangent
  point flies the arc itself.
* in between - *straddling chords*: vertices outside, chord midpoints inside, both by
  ``e = R (1 - c) / (1 + c)``, ``c = cos(δ/2)``: half the chord-point error for the same count,
  so the fewest waypoints for a symmetric tolerance.

The choice is made per arc from the clearance that arc has to spare on each side. Deviating
towards a zone costs clearance, away from it costs nothing, so the allowed deviation on each side
is ``min(tolerance, slack_fraction × slack)`` where ``slack`` is the arc's clearance beyond the
margin to the zones on that side. Free arcs get straddling chords; an arc that bends away from a
nearby zone (the usual place of the planned minimum clearance) gets chord points (everything the
vehicle flies, its corner cutting included, stays inside the arc); an arc wrapped around a zone
gets the circumscribed polygon. The smallest ``n`` whose modelled deviation fits both allowances
wins.

The model of one vertex
-----------------------
A vertex with turn angle ``δ_v`` is left ``d`` metres before it (the profile's switching rule, or
the anticipation hint ``R tan(δ_v/2)`` a profile can encode per item). The corner is modelled as
a fillet tangent to both legs: radius ``ρ = d / tan(δ_v/2)``, apex ``ρ (sec(δ_v/2) - 1)`` inside
the vertex. If ``ρ`` is smaller than the vehicle's own turn radius, the turn starts too late and the
vehicle overshoots the next leg outwards by ``ρ_v (1 - cos δ_v) - d sin δ_v``; that is added to the
outward deviation.

Straight legs
-------------
ArduPilot flies a leg as a straight line on a local flat-earth map built from the two end points'
latitude and longitude (formats.md §5.1), which is not the straight line of the planning plane.
Legs whose flat-map line strays more than ``flat_map_tolerance_m`` from the planned line are split
into equal parts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import STRAIGHT_EPS_1PM, Segment, propagate
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone

#: relative curvature difference below which consecutive segments are merged
MERGE_REL_TOL = 1e-9
#: arcs sweeping less than this are treated as straight (their tangent lines meet at the arc)
MIN_ARC_SWEEP_RAD = 1e-7
#: vertices closer than this (relative to the turn radius) are merged into one
DUPLICATE_REL_TOL = 1e-9
#: the most vertices one arc may get
MAX_VERTICES_PER_ARC = 4000
#: metres per 1e-7 degree in ArduPilot's Location::get_distance_NE (LOCATION_SCALING_FACTOR)
ARDUPILOT_SCALING_M_PER_E7 = 0.011131884502145034

SwitchModel = Callable[[float], float]
"""Anticipation distance (m) before a vertex as a function of its absolute turn angle (rad)."""





@dataclass(frozen=True, slots=True, kw_only=True)
class MissionWaypoint:
    """One resampled waypoint.

    ``role`` is ``"start"``, ``"arc"`` (a polygon vertex of an arc), ``"split"`` (a point that
    splits a long straight leg) or ``"goal"``. ``curvature_1pm`` is the signed curvature of the
    arc the vertex stands for (positive = left, 0 elsewhere), ``turn_rad`` the signed heading
    change of the polygon at the vertex, ``anticipation_m`` the distance before the vertex at which
    a turn of the planned radius starts (``R tan(|turn|/2)``, 0 where there is no turn) and
    ``s_m`` the arc length of the planned path that the vertex belongs to.
    """

    x_m: float
    y_m: float
    lat_deg: float
    lon_deg: float
    role: str
    s_m: float
    curvature_1pm: float = 0.0
    turn_rad: float = 0.0
    anticipation_m: float = 0.0

    @property
    def pass_radius_m(self) -> float:
        """The MAVLink NAV_WAYPOINT param3 convention: + clockwise, - counter-clockwise, 0 through.

        >>> MissionWaypoint(x_m=0, y_m=0, lat_deg=0, lon_deg=0, role="arc", s_m=0,
        ...                 curvature_1pm=1 / 150).pass_radius_m
        -150.0
        """
        k = self.curvature_1pm
        if abs(k) < STRAIGHT_EPS_1PM:
            return 0.0
        return -math.copysign(1.0 / abs(k), k)


@dataclass(frozen=True, slots=True, kw_only=True)
class ArcPlacement:
    """How one merged arc was resampled (diagnostics for the report and the tests)."""

    index: int
    s_start_m: float
    radius_m: float
    sweep_rad: float
    left: bool
    n_vertices: int
    vertex_radius_m: float
    placement: str
    allow_in_m: float
    allow_out_m: float
    dev_in_m: float
    dev_out_m: float
    feasible: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class ResampleSettings:
    """Tolerances and the vehicle model the resampler designs against.

    Parameters
    ----------
    tolerance_m : float
        Cross-track tolerance of the polygon (legs and modelled corner cuts) from a free arc, > 0.
    flat_map_tolerance_m : float
        Largest allowed distance of the autopilot's flat-map straight leg from the planned line, > 0.
    slack_fraction : float
        Share of an arc's clearance beyond the margin that may be spent on deviating towards a
        zone, in (0, 1].
    vehicle_turn_radius_m : float
        The tightest turn the vehicle flies (bank limit), > 0; used for the overshoot model.
    switch_model : callable, optional
        Anticipation distance the vehicle uses before a vertex when no per-waypoint hint applies,
        from the vertex's turn angle. When None the vehicle is assumed to honour every hint.
    hint_limit_m : float
        Largest per-waypoint anticipation hint ``R tan(δ_v/2)`` the profile can encode (ArduPilot:
        255 m of NAV_WAYPOINT param2; PX4 fixed wing ignores it: 0); larger hints fall back to
        ``switch_model``.
    min_leg_m : float
        Legs shorter than this are avoided (a vehicle that switches at a fixed acceptance radius
        skips shorter legs), >= 0.
    simplify : bool
        Remove vertices greedily while the flown-path model (legs and modelled corners) stays
        within ``tolerance_m`` of the planned path and keeps its share of every zone's slack.
    flat_map : str
        ``"ardupilot"`` (legs on ArduPilot's flat-earth N/E map) or ``"plane"`` (legs straight in
        the local azimuthal-equidistant plane, as PX4's map projection centred at home).
    """

    tolerance_m: float
    flat_map_tolerance_m: float
    slack_fraction: float = 0.5
    vehicle_turn_radius_m: float
    switch_model: SwitchModel | None = None
    hint_limit_m: float = math.inf
    min_leg_m: float = 0.0
    simplify: bool = True
    flat_map: str = "ardupilot"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0):
            raise ValueError(f"tolerance_m must be > 0, got {self.tolerance_m}")
        if not (math.isfinite(self.flat_map_tolerance_m) and self.flat_map_tolerance_m > 0):
            raise ValueError(f"flat_map_tolerance_m must be > 0, got {self.flat_map_tolerance_m}")
        if not 0.0 < self.slack_fraction <= 1.0:
            raise ValueError(f"slack_fraction must be in (0, 1], got {self.slack_fraction}")
        if not self.vehicle_turn_radius_m > 0:
            raise ValueError(f"vehicle_turn_radius_m must be > 0, got {self.vehicle_turn_radius_m}")
        if self.flat_map not in ("ardupilot", "plane"):
            raise ValueError(f"flat_map must be 'ardupilot' or 'plane', got {self.flat_map!r}")
        if self.switch_model is None and self.hint_limit_m < math.inf:
            raise ValueError("a switch_model is required when hints are limited")

    def anticipation_m(self, turn_rad: float, radius_m: float) -> float:
        """Distance before a vertex at which the vehicle turns: the hint if encodable, else its rule."""
        hint = radius_m * math.tan(min(0.5 * abs(turn_rad), 1.5))
        if hint <= self.hint_limit_m or self.switch_model is None:
            return hint
        return self.switch_model(abs(turn_rad))


@dataclass(frozen=True, slots=True, kw_only=True)
class Resampling:
    """The resampled waypoints with the numbers that justify them."""

    waypoints: tuple[MissionWaypoint, ...]
    arcs: tuple[ArcPlacement, ...]
    tolerance_m: float
    flat_map_tolerance_m: float
    model_max_deviation_m: float
    max_flat_map_deviation_m: float
    n_split_points: int
    n_merged_segments: int
    warnings: tuple[str, ...] = field(default=())


# --------------------------------------------------------------------------------------------
# Segment merging
# --------------------------------------------------------------------------------------------


def merge_segments(segments: Sequence[Segment]) -> tuple[Segment, ...]:
    """Join consecutive segments of equal curvature (the search emits many equal primitives).

    The merged segment keeps the first one's start pose and ``source``; its length is the sum.

    >>> from gcsplan.planner.state_space import Pose2
    >>> a = Segment(start=Pose2(0.0, 0.0, 0.0), curvature_1pm=0.0, length_m=10.0)
    >>> b = Segment(start=Pose2(10.0, 0.0, 0.0), curvature_1pm=0.0, length_m=5.0)
    >>> [s.length_m for s in merge_segments([a, b])]
    [15.0]
    """
    out: list[Segment] = []
    for seg in segments:
        if out:
            prev = out[-1]
            k0, k1 = prev.curvature_1pm, seg.curvature_1pm
            same = abs(k0 - k1) <= MERGE_REL_TOL * max(abs(k0), abs(k1)) or (
                abs(k0) < STRAIGHT_EPS_1PM and abs(k1) < STRAIGHT_EPS_1PM
            )
            if same:
                out[-1] = Segment(start=prev.start, curvature_1pm=prev.curvature_1pm,
                                  length_m=prev.length_m + seg.length_m, source=prev.source)
                continue
        out.append(seg)
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------


def arc_center(seg: Segment) -> tuple[float, float]:
    """Centre of an arc segment's turning circle."""
    r = 1.0 / seg.curvature_1pm
    x, y, yaw = seg.start
    return (x - r * math.sin(yaw), y + r * math.cos(yaw))


def point_arc_distance(seg: Segment, px: FloatArray, py: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact distance from points to a segment (line or arc) and the outward-radial cosine.

    Returns ``(distance, c)`` where for an arc ``c`` is the cosine between the outward radial
    direction at the closest point and the direction from the point to that closest point,
    i.e. ``c > 0`` means the point lies inwards (towards the centre) of the arc; for lines
    ``c`` is 0.
    """
    x, y, yaw = seg.start
    length = seg.length_m
    if seg.is_straight:
        ux, uy = math.cos(yaw), math.sin(yaw)
        t = np.clip((px - x) * ux + (py - y) * uy, 0.0, length)
        d = np.hypot(px - (x + t * ux), py - (y + t * uy))
        return d, np.zeros_like(d)
    k = seg.curvature_1pm
    r = 1.0 / abs(k)
    side = 1.0 if k > 0 else -1.0
    cx, cy = arc_center(seg)
    a0 = math.atan2(y - cy, x - cx)
    ang = np.arctan2(py - cy, px - cx)
    travel = np.mod(side * (ang - a0), 2 * math.pi)
    sweep = abs(k) * length
    on_arc = travel <= sweep
    dc = np.hypot(px - cx, py - cy)
    # ends
    a1 = a0 + side * sweep
    ex0, ey0 = cx + r * math.cos(a0), cy + r * math.sin(a0)
    ex1, ey1 = cx + r * math.cos(a1), cy + r * math.sin(a1)
    d0 = np.hypot(px - ex0, py - ey0)
    d1 = np.hypot(px - ex1, py - ey1)
    d_end = np.minimum(d0, d1)
    d_arc = np.abs(dc - r)
    use_arc = on_arc & (d_arc <= d_end)
    dist = np.where(use_arc, d_arc, d_end)
    # closest point and outward radial there
    qx = np.where(use_arc, cx + r * np.cos(ang), np.where(d0 <= d1, ex0, ex1))
    qy = np.where(use_arc, cy + r * np.sin(ang), np.where(d0 <= d1, ey0, ey1))
    rx, ry = (qx - cx) / r, (qy - cy) / r
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(dist > 0, ((px - qx) * rx + (py - qy) * ry) / np.where(dist > 0, dist, 1.0), 0.0)
    # c is the cosine between the outward radial and the direction to the point: flip it so that
    # a positive value means "the point lies inwards"
    return dist, -c


def flat_map_leg_deviation_m(
    frame: LocalFrame, ax_m: float, ay_m: float, bx_m: float, by_m: float, *, n: int = 33
) -> float:
    """Largest distance between ArduPilot's flat-map straight leg A→B and the local-plane chord.

    ArduPilot tracks the set of points P with ``get_distance_NE(A, P) ∥ get_distance_NE(A, B)``,
    where ``get_distance_NE`` scales longitude differences by ``cos`` of the mean latitude of its
    two arguments (``Location::get_distance_NE``). The leg is sampled at ``n`` points.
    """
    lat, lon = frame.to_geodetic(np.array([ax_m, bx_m]), np.array([ay_m, by_m]))
    lat_a, lat_b = float(lat[0]), float(lat[1])
    lon_a, lon_b = float(lon[0]), float(lon[1])
    dlon = (lon_b - lon_a + 180.0) % 360.0 - 180.0
    t = np.linspace(0.0, 1.0, n)
    lat_p = lat_a + t * (lat_b - lat_a)
    scale_b = math.cos(math.radians(0.5 * (lat_a + lat_b)))
    scale_p = np.maximum(np.cos(np.radians(0.5 * (lat_a + lat_p))), 0.01)
    lon_p = lon_a + t * dlon * scale_b / scale_p
    px, py = frame.to_local(lat_deg=lat_p, lon_deg=lon_p)
    ux, uy = bx_m - ax_m, by_m - ay_m
    length = math.hypot(ux, uy)
    if length == 0.0:
        return 0.0
    ux, uy = ux / length, uy / length
    d = np.abs((px - ax_m) * uy - (py - ay_m) * ux)
    return float(d.max())


# --------------------------------------------------------------------------------------------
# The vertex model of one arc
# --------------------------------------------------------------------------------------------


def corner_model(turn_rad: float, radius_m: float, settings: ResampleSettings) -> tuple[float, float]:
    """(cut, overshoot) at a vertex: how far inside the vertex the flown corner passes, and how far
    outside the next leg a late turn carries the vehicle (0 when the turn starts early enough)."""
    dv = abs(turn_rad)
    if dv <= 0.0:
        return 0.0, 0.0
    half = min(0.5 * dv, 1.5)
    tan_half = math.tan(half)
    d = settings.anticipation_m(dv, radius_m)
    rho = d / tan_half
    cut = rho * (1.0 / math.cos(half) - 1.0)
    over = 0.0
    rho_v = settings.vehicle_turn_radius_m
    if rho < rho_v:
        over = max(0.0, rho_v * (1.0 - math.cos(min(dv, math.pi))) - d * math.sin(min(dv, math.pi)))
    return cut, over


@dataclass(frozen=True, slots=True)
class _ArcModel:
    radius_m: float
    sweep_rad: float
    settings: ResampleSettings

    def vertex_angles(self, n: int, alpha1: float) -> tuple[list[float], float]:
        """Travel angles of the vertices and the interior spacing."""
        th = self.sweep_rad
        if n == 1:
            return [0.5 * th], 0.0
        delta = (th - 2.0 * alpha1) / (n - 1)
        return [alpha1 + j * delta for j in range(n)], delta

    def turns(self, n: int, alpha1: float) -> list[float]:
        """Absolute turn angle of the polygon at each vertex."""
        if n == 1:
            return [self.sweep_rad]
        _, delta = self.vertex_angles(n, alpha1)
        end = alpha1 + 0.5 * delta
        return [end] + [delta] * (n - 2) + [end]

    def distinct_turns(self, n: int, alpha1: float) -> list[float]:
        """The distinct turn angles of :meth:`turns` (the end vertices and one interior vertex)."""
        if n == 1:
            return [self.sweep_rad]
        _, delta = self.vertex_angles(n, alpha1)
        end = alpha1 + 0.5 * delta
        return [end] if n == 2 else [end, delta]

    def deviations(self, n: int, alpha1: float) -> tuple[float, float]:
        """(inward, outward) modelled deviation from the arc for ``n`` vertices at ``R/cos(alpha1)``."""
        r = self.radius_m
        if n == 1:
            alpha1 = 0.5 * self.sweep_rad
        rw = r / math.cos(alpha1)
        _, delta = self.vertex_angles(n, alpha1)
        out = rw - r
        inward = (r - rw * math.cos(0.5 * delta)) if n >= 2 else -out
        for dv in self.distinct_turns(n, alpha1):
            cut, over = corner_model(dv, r, self.settings)
            inward = max(inward, r - (rw - cut))
            out = max(out, rw - r + over)
        return inward, out


def _place_arc(
    model: _ArcModel, allow_in: float, allow_out: float, min_leg_m: float
) -> tuple[int, float, float, float, bool]:
    """Fewest vertices (and their radius) meeting both allowances: (n, alpha1, dev_in, dev_out, ok)."""
    th = model.sweep_rad
    r = model.radius_m
    best: tuple[float, int, float, float, float] | None = None
    n_max = MAX_VERTICES_PER_ARC
    if min_leg_m > 0:
        n_max = max(1, min(n_max, int(th * r / min_leg_m) + 1))
    for n in range(1, n_max + 1):
        if n == 1:
            if th >= 0.5 * math.pi:
                continue
            candidates = [0.5 * th]
        else:
            hi = min(th / n, 0.5 * th, 1.2)
            candidates = list(np.linspace(0.0, hi, 49))
        for a1 in candidates:
            dev_in, dev_out = model.deviations(n, float(a1))
            excess = max(dev_in - allow_in, dev_out - allow_out)
            if excess <= 0.0:
                # feasible: among feasible alpha1 keep the most balanced one
                score = min(allow_in - dev_in, allow_out - dev_out)
                if best is None or best[1] != n or score > best[0]:
                    best = (score, n, float(a1), dev_in, dev_out)
        if best is not None and best[1] == n:
            return n, best[2], best[3], best[4], True
    # infeasible: least excess over all n tried (coarse)
    least: tuple[float, int, float, float, float] | None = None
    for n in range(1, n_max + 1, max(1, n_max // 200)):
        hi = 0.5 * th if n == 1 else min(th / n, 0.5 * th, 1.2)
        for a1 in ([hi] if n == 1 else np.linspace(0.0, hi, 25)):
            dev_in, dev_out = model.deviations(n, float(a1))
            excess = max(dev_in - allow_in, dev_out - allow_out)
            if least is None or excess < least[0]:
                least = (excess, n, float(a1), dev_in, dev_out)
    assert least is not None
    return least[1], least[2], least[3], least[4], False


# --------------------------------------------------------------------------------------------
# Vertex removal
# --------------------------------------------------------------------------------------------

_Pt = tuple[float, float, str, float, float, float]  # x, y, role, s, curvature, radius


@dataclass(frozen=True, slots=True)
class _PathSamples:
    s: FloatArray
    x: FloatArray
    y: FloatArray
    slack: FloatArray  # (N, Z): clearance beyond the margin per zone


def _poly_vertices(polygons: Sequence[PolygonZone]) -> list[FloatArray]:
    return [_poly.counter_clockwise(p.array) for p in polygons]


def _point_clearances(px: FloatArray, py: FloatArray, zx: FloatArray, zy: FloatArray, zr: FloatArray,
                      pverts: Sequence[FloatArray]) -> FloatArray:
    """(N, Z + P) clearance of points to each circle, then each polygon (negative inside)."""
    cols = [np.hypot(px[:, None] - zx[None, :], py[:, None] - zy[None, :]) - zr[None, :]]
    cols += [_poly.point_signed_distance(v, px, py)[:, None] for v in pverts]
    return np.concatenate(cols, axis=1) if cols else np.zeros((px.shape[0], 0))


def leg_polygon_clearance(ax: float, ay: float, bx: float, by: float, vertices: FloatArray) -> float:
    """Exact clearance of the straight leg A→B to a polygon (<= 0 when it meets or lies inside it)."""
    d, _ = _poly.line_polygon_distance(ax, ay, bx, by, vertices)
    if d > 0 and bool(_poly.points_inside(vertices, np.array([ax]), np.array([ay]))[0]):
        return -d
    return d


def _path_samples(trajectory: Trajectory, zones: Sequence[CircleZone], margin_m: float, step_m: float,
                  polygons: Sequence[PolygonZone] = ()) -> _PathSamples:
    smp = trajectory.sample(step_m)
    x, y = smp[:, 1], smp[:, 2]
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    slack = _point_clearances(x, y, zx, zy, zr, _poly_vertices(polygons)) - margin_m
    return _PathSamples(smp[:, 0].copy(), x.copy(), y.copy(), np.maximum(slack, 0.0))


def _seg_dist(ax: float, ay: float, bx: float, by: float, px: FloatArray, py: FloatArray) -> FloatArray:
    ux, uy = bx - ax, by - ay
    ll = ux * ux + uy * uy
    if ll == 0.0:
        return np.asarray(np.hypot(px - ax, py - ay), dtype=np.float64)
    t = np.clip(((px - ax) * ux + (py - ay) * uy) / ll, 0.0, 1.0)
    return np.asarray(np.hypot(px - (ax + t * ux), py - (ay + t * uy)), dtype=np.float64)


class _Simplifier:
    """Greedy removal of polygon vertices while the flown-path model stays within tolerance."""

    def __init__(self, pts: list[_Pt], samples: _PathSamples, zones: Sequence[CircleZone],
                 margin_m: float, settings: ResampleSettings, polygons: Sequence[PolygonZone] = ()) -> None:
        self.pts = pts
        self.smp = samples
        self.settings = settings
        self.margin = margin_m
        self.zx = np.array([z.x_m for z in zones], dtype=np.float64)
        self.zy = np.array([z.y_m for z in zones], dtype=np.float64)
        self.zr = np.array([z.radius_m for z in zones], dtype=np.float64)
        self.pverts = _poly_vertices(polygons)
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

    def _section(self, s0: float, s1: float) -> slice:
        lo = int(np.searchsorted(self.smp.s, min(s0, s1), side="left"))
        hi = int(np.searchsorted(self.smp.s, max(s0, s1), side="right"))
        return slice(max(0, lo - 1), min(self.smp.s.shape[0], hi + 1))

    def _points_ok(self, px: FloatArray, py: FloatArray, sec: slice) -> bool:
        """Points of the modelled flown path: near the planned path and clear of zones."""
        sx, sy = self.smp.x[sec], self.smp.y[sec]
        if sx.shape[0] == 0:
            return True
        d = np.hypot(px[:, None] - sx[None, :], py[:, None] - sy[None, :]).min(axis=1)
        if float(d.max()) > self.tol + 0.5 * self.step:
            return False
        if self.n_obstacles:
            need = self.margin + self.keep * self.smp.slack[sec].min(axis=0)
            clr = _point_clearances(px, py, self.zx, self.zy, self.zr, self.pverts)
            if bool((clr < need[None, :]).any()):
                return False
        return True

    def _corner_points(self, a: int, b: int, c: int) -> tuple[FloatArray, FloatArray]:
        """Modelled apex and overshoot points of the corner at b (legs a→b→c)."""
        pa, pb, pc = self.pts[a], self.pts[b], self.pts[c]
        h0 = math.atan2(pb[1] - pa[1], pb[0] - pa[0])
        h1 = math.atan2(pc[1] - pb[1], pc[0] - pb[0])
        turn = (h1 - h0 + math.pi) % (2 * math.pi) - math.pi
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

    def cost(self, j: int) -> float | None:
        """Deviation added by removing vertex j, or None when the removal is not allowed."""
        a, b = self.prev[j], self.next[j]
        if a < 0 or b < 0 or self.pts[j][2] in ("start", "goal"):
            return None
        pa, pb = self.pts[a], self.pts[b]
        if math.hypot(pb[0] - pa[0], pb[1] - pa[1]) < self.settings.min_leg_m:
            return None
        sec = self._section(pa[3], pb[3])
        sx, sy = self.smp.x[sec], self.smp.y[sec]
        dev = float(_seg_dist(pa[0], pa[1], pb[0], pb[1], sx, sy).max()) if sx.shape[0] else 0.0
        if dev > self.tol:
            return None
        t = np.linspace(0.0, 1.0, 9)
        lx = pa[0] + t * (pb[0] - pa[0])
        ly = pa[1] + t * (pb[1] - pa[1])
        if not self._points_ok(lx, ly, sec):
            return None
        if self.n_obstacles:
            need = self.margin + self.keep * self.smp.slack[sec].min(axis=0)
            clr = np.concatenate([
                _seg_dist(pa[0], pa[1], pb[0], pb[1], self.zx, self.zy) - self.zr,
                np.array([leg_polygon_clearance(pa[0], pa[1], pb[0], pb[1], v) for v in self.pverts]),
            ])
            if bool((clr < need).any()):
                return None
        # the corners at a and b change
        self.alive[j] = False
        self.next[a], self.prev[b] = b, a
        try:
            for u in (a, b):
                pu, nu = self.prev[u], self.next[u]
                if pu < 0 or nu < 0:
                    continue
                cx, cy = self._corner_points(pu, u, nu)
                if not self._points_ok(cx, cy, self._section(self.pts[pu][3], self.pts[nu][3])):
                    return None
        finally:
            self.alive[j] = True
            self.next[a], self.prev[b] = j, j
        return dev

    def run(self) -> list[_Pt]:
        import heapq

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
            now = self.cost(j)
            if now is None:
                continue
            if now > c + 1e-12:
                heapq.heappush(heap, (now, j, ver))
                continue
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


# --------------------------------------------------------------------------------------------
# Resampling
# --------------------------------------------------------------------------------------------


def _polygon_side(seg: Segment, vertices: FloatArray) -> tuple[float, float]:
    """(clearance, c) of an arc to a polygon, c > 0 when the polygon's nearest point lies inwards."""
    x, y, yaw = seg.start
    d, s = _poly.segment_polygon_distance(x, y, yaw, seg.curvature_1pm, seg.length_m, vertices)
    q = propagate(seg.start, seg.curvature_1pm, s)
    inside = bool(_poly.points_inside(vertices, np.array([q.x_m]), np.array([q.y_m]))[0])
    if d <= 0 or inside:
        return -1.0 if inside else 0.0, 0.0
    _, near = _poly.point_boundary_distance(vertices, np.array([q.x_m]), np.array([q.y_m]))
    cx, cy = arc_center(seg)
    r = 1.0 / abs(seg.curvature_1pm)
    rx, ry = (q.x_m - cx) / r, (q.y_m - cy) / r
    c = -((near[0, 0] - q.x_m) * rx + (near[0, 1] - q.y_m) * ry) / d
    return d, float(c)


def _slacks(seg: Segment, zones: Sequence[CircleZone], margin_m: float,
            polygons: Sequence[PolygonZone] = ()) -> tuple[float, float]:
    """Clearance beyond the margin this arc has on its inner and outer side."""
    if not zones and not polygons:
        return math.inf, math.inf
    zx = np.array([z.x_m for z in zones], dtype=np.float64)
    zy = np.array([z.y_m for z in zones], dtype=np.float64)
    zr = np.array([z.radius_m for z in zones], dtype=np.float64)
    d, c = point_arc_distance(seg, zx, zy)
    slack_l = (d - zr - margin_m).tolist()
    c_l = c.tolist()
    for v in _poly_vertices(polygons):
        dp, cp = _polygon_side(seg, v)
        slack_l.append(dp - margin_m)
        c_l.append(cp)
    s_in, s_out = math.inf, math.inf
    for sl, ci in zip(slack_l, c_l, strict=True):
        # c > 0: the zone lies inwards of the closest point; near-tangential zones count both ways
        if ci > -0.2:
            s_in = min(s_in, sl)
        if ci < 0.2:
            s_out = min(s_out, sl)
    return max(s_in, 0.0), max(s_out, 0.0)


def resample(
    trajectory: Trajectory,
    frame: LocalFrame,
    *,
    zones: Sequence[CircleZone],
    margin_m: float,
    settings: ResampleSettings,
    polygons: Sequence[PolygonZone] = (),
) -> Resampling:
    """Waypoints for ``trajectory`` (see the module docstring for the method).

    Parameters
    ----------
    trajectory : Trajectory
        The verified exact path (local plane).
    frame : LocalFrame
        Converts the local plane to latitude/longitude.
    zones : sequence of CircleZone
        No-fly zones (true radii) in the local plane.
    polygons : sequence of PolygonZone
        Polygonal no-fly zones in the local plane.
    margin_m : float
        The safety margin, >= 0.
    settings : ResampleSettings
        Tolerances and vehicle model.

    Returns
    -------
    Resampling
        Waypoints from the start point to the goal point, and the per-arc placement.
    """
    segs = merge_segments(trajectory.segments)
    pts: list[tuple[float, float, str, float, float, float]] = []  # x, y, role, s, curvature, radius
    s0 = trajectory.start
    pts.append((s0.x_m, s0.y_m, "start", 0.0, 0.0, 0.0))
    arcs: list[ArcPlacement] = []
    warnings: list[str] = []
    model_dev = 0.0
    s_base = 0.0
    for i, seg in enumerate(segs):
        sweep = abs(seg.curvature_1pm) * seg.length_m
        if seg.is_straight or sweep < MIN_ARC_SWEEP_RAD:
            s_base += seg.length_m
            continue
        r = 1.0 / abs(seg.curvature_1pm)
        side = 1.0 if seg.curvature_1pm > 0 else -1.0
        cx, cy = arc_center(seg)
        a0 = math.atan2(seg.start.y_m - cy, seg.start.x_m - cx)
        slack_in, slack_out = _slacks(seg, zones, margin_m, polygons)
        allow_in = min(settings.tolerance_m, settings.slack_fraction * slack_in)
        allow_out = min(settings.tolerance_m, settings.slack_fraction * slack_out)
        model = _ArcModel(r, sweep, settings)
        n, alpha1, dev_in, dev_out, ok = _place_arc(model, allow_in, allow_out, settings.min_leg_m)
        if n == 1:
            alpha1 = 0.5 * sweep
        rw = r / math.cos(alpha1)
        angles, _ = model.vertex_angles(n, alpha1)
        for ang in angles:
            a = a0 + side * ang
            pts.append((cx + rw * math.cos(a), cy + rw * math.sin(a), "arc", s_base + ang * r,
                        seg.curvature_1pm, r))
        if alpha1 <= 1e-12:
            placement = "chord"
        elif n == 1 or abs(alpha1 - 0.5 * sweep / n) <= 1e-9 * max(1.0, sweep):
            placement = "circumscribed"
        elif alpha1 > 0.5 * sweep / n:
            placement = "outside"
        else:
            placement = "straddle"
        arcs.append(ArcPlacement(
            index=i, s_start_m=s_base, radius_m=r, sweep_rad=sweep, left=side > 0, n_vertices=n,
            vertex_radius_m=rw, placement=placement, allow_in_m=allow_in, allow_out_m=allow_out,
            dev_in_m=dev_in, dev_out_m=dev_out, feasible=ok,
        ))
        model_dev = max(model_dev, dev_in, dev_out)
        s_base += seg.length_m
    end = trajectory.end
    pts.append((end.x_m, end.y_m, "goal", trajectory.length_m, 0.0, 0.0))
    infeasible = [a for a in arcs if not a.feasible]
    if infeasible:
        worst = max(infeasible, key=lambda a: max(a.dev_in_m - a.allow_in_m, a.dev_out_m - a.allow_out_m))
        excess = max(worst.dev_in_m - worst.allow_in_m, worst.dev_out_m - worst.allow_out_m)
        warnings.append(
            f"{len(infeasible)} arc(s): no vertex placement keeps the modelled corner within the allowance "
            f"(worst by {excess:.3g} m at s = {worst.s_start_m:.1f} m, radius {worst.radius_m:.1f} m); "
            f"the as-flown checks decide"
        )

    # drop duplicates (chord points at shared arc ends, a first vertex at the start point)
    clean: list[_Pt] = []
    dup_m = DUPLICATE_REL_TOL * max(1.0, trajectory.length_m)
    for p in pts:
        if clean and math.hypot(p[0] - clean[-1][0], p[1] - clean[-1][1]) <= dup_m:
            if clean[-1][2] == "start":
                continue
            if p[2] != "goal" and clean[-1][5] > 0:
                # two arcs share a chord end: keep the later vertex with the tighter radius
                p = (p[0], p[1], p[2], p[3], p[4], min(p[5], clean[-1][5]))
            clean[-1] = p
            continue
        clean.append(p)

    # remove vertices the flown-path model does not need (wiggly primitive chains)
    if settings.simplify and len(clean) > 2:
        r_min = min((1.0 / abs(sg.curvature_1pm) for sg in segs if not sg.is_straight), default=trajectory.length_m)
        step = max(min(0.25 * settings.tolerance_m, 0.02 * r_min), 1e-6 * trajectory.length_m)
        samples = _path_samples(trajectory, zones, margin_m, step, polygons)
        clean = _Simplifier(clean, samples, zones, margin_m, settings, polygons).run()

    # split long legs for the flat-map tolerance
    final: list[tuple[float, float, str, float, float, float]] = [clean[0]]
    n_split = 0
    max_flat = 0.0
    for p in clean[1:]:
        q = final[-1]
        dev = 0.0 if settings.flat_map == "plane" else flat_map_leg_deviation_m(frame, q[0], q[1], p[0], p[1])
        k = 1
        while dev > settings.flat_map_tolerance_m and k < 10_000:
            k = max(k + 1, math.ceil(k * math.sqrt(dev / settings.flat_map_tolerance_m)))
            dev = max(
                flat_map_leg_deviation_m(
                    frame, q[0] + (p[0] - q[0]) * j / k, q[1] + (p[1] - q[1]) * j / k,
                    q[0] + (p[0] - q[0]) * (j + 1) / k, q[1] + (p[1] - q[1]) * (j + 1) / k,
                )
                for j in range(k)
            )
        for j in range(1, k):
            f = j / k
            final.append((q[0] + (p[0] - q[0]) * f, q[1] + (p[1] - q[1]) * f, "split",
                          q[3] + (p[3] - q[3]) * f, 0.0, 0.0))
            n_split += 1
        max_flat = max(max_flat, dev)
        final.append(p)

    xs = np.array([p[0] for p in final])
    ys = np.array([p[1] for p in final])
    lat, lon = frame.to_geodetic(xs, ys)
    wps: list[MissionWaypoint] = []
    for j, p in enumerate(final):
        turn = 0.0
        if 0 < j < len(final) - 1:
            h0 = math.atan2(p[1] - final[j - 1][1], p[0] - final[j - 1][0])
            h1 = math.atan2(final[j + 1][1] - p[1], final[j + 1][0] - p[0])
            turn = (h1 - h0 + math.pi) % (2 * math.pi) - math.pi
        anticipation = p[5] * math.tan(min(0.5 * abs(turn), 1.5)) if p[5] > 0 else 0.0
        wps.append(MissionWaypoint(
            x_m=p[0], y_m=p[1], lat_deg=float(lat[j]), lon_deg=float(lon[j]), role=p[2], s_m=p[3],
            curvature_1pm=p[4], turn_rad=turn, anticipation_m=anticipation,
        ))
    return Resampling(
        waypoints=tuple(wps), arcs=tuple(arcs), tolerance_m=settings.tolerance_m,
        flat_map_tolerance_m=settings.flat_map_tolerance_m, model_max_deviation_m=model_dev,
        max_flat_map_deviation_m=max_flat, n_split_points=n_split, n_merged_segments=len(segs),
        warnings=tuple(warnings),
    )
