"""Resampling: the exact trajectory segments become the waypoints an autopilot will fly.

No fixed-wing autopilot flies an arc command, so every turn becomes a short polygon whose legs the
autopilot flies as straight lines, switching to the next leg early (turn anticipation). This module
chooses where those polygon vertices go; :mod:`gcsplan.asflown.check` then checks, independently, what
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

The model of one vertex (the corner a vehicle flies at a vertex, and the fewest vertices per arc)
lives in :mod:`gcsplan.waypoints.corners`; vertices the model does not need are removed by
:mod:`gcsplan.waypoints.simplify`.

Straight legs
-------------
ArduPilot flies a leg as a straight line on a local flat-earth map built from the two end points'
latitude and longitude (``Location::get_distance_NE``), which is not the straight line of the planning plane.
Legs whose flat-map line strays more than ``flat_map_tolerance_m`` from the planned line are split
into equal parts.
"""


from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcsplan import polygon_geometry as _poly
from gcsplan.geo import LocalFrame
from gcsplan.planner.state_space import STRAIGHT_EPS_1PM, Segment, propagate
from gcsplan.trajectory import Trajectory
from gcsplan.units import FloatArray, wrap_to_pi
from gcsplan.waypoints.corners import ArcModel, ResampleSettings, SwitchModel, place_arc
from gcsplan.waypoints.legs import (
    FlatMap,
    arc_center,
    arc_point_distances,
    flat_map_leg_deviation_m,
    flat_map_leg_deviations_m,
    merge_segments,
    point_arc_distance,
    polygon_vertices,
    zone_arrays,
)
from gcsplan.waypoints.simplify import Simplifier, Vertex, slack_samples
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["ArcPlacement", "MissionWaypoint", "ResampleSettings", "Resampling", "SwitchModel", "resample"]

#: arcs sweeping less than this are treated as straight (their tangent lines meet at the arc)
MIN_ARC_SWEEP_RAD = 1e-7
#: vertices closer than this (relative to the turn radius) are merged into one
DUPLICATE_REL_TOL = 1e-9


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionWaypoint:
    """One resampled waypoint.

    ``role`` is ``"start"``, ``"arc"`` (a polygon vertex of an arc), ``"split"`` (a point that
    splits a long straight leg), ``"camera"`` (a survey line's start or end, added by
    :func:`gcsplan.asflown.build.pin_carried_points`) or ``"goal"``. ``curvature_1pm`` is the signed curvature of the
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


_Box = tuple[float, float, float, float, float]
"""A polygon's bounding box (x0, x1, y0, y1) and its largest absolute coordinate."""


def _box(vertices: FloatArray) -> _Box:
    """The bounding box of the vertices and their largest absolute coordinate."""
    x, y = vertices[:, 0].tolist(), vertices[:, 1].tolist()
    return min(x), max(x), min(y), max(y), max(max(map(abs, x)), max(map(abs, y)))


def _slacks(seg: Segment, zones: Sequence[CircleZone], margin_m: float, polygons: Sequence[FloatArray] = (),
            settings: ResampleSettings | None = None, boxes: Sequence[_Box] = (),
            circles: tuple[FloatArray, FloatArray] | None = None) -> tuple[float, float]:
    """Clearance beyond the margin this arc has on its inner and outer side (polygons: counter-clockwise
    vertex arrays).

    With ``settings`` and the polygons' ``boxes`` (:func:`_box`), a polygon so far from the arc that its
    slack, whichever side it counts for, leaves the allowance at ``tolerance_m`` (``slack_fraction * slack
    >= tolerance_m``, :func:`_far_polygon`) is left out: the allowances :func:`_arc_vertices` takes from
    the result stay the same. ``circles``: this arc's :func:`~gcsplan.waypoints.legs.point_arc_distance` to the
    zone centres, when computed already (:func:`~gcsplan.waypoints.legs.arc_point_distances`).
    """
    if not zones and not polygons:
        return math.inf, math.inf
    zx, zy, zr = zone_arrays(zones)
    d, c = circles if circles is not None else point_arc_distance(seg, zx, zy)
    slack_l = (d - zr - margin_m).tolist()
    c_l = c.tolist()
    far = settings is not None and settings.slack_fraction > 0 and len(boxes) == len(polygons)
    for p, v in enumerate(polygons):
        if far and settings is not None and _far_polygon(seg, v, boxes[p], margin_m, settings):
            continue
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


def _far_polygon(seg: Segment, vertices: FloatArray, box: _Box, margin_m: float, settings: ResampleSettings) -> bool:
    """True when a lower bound of the arc's distance to the polygon (less a rounding allowance) is a slack
    whose share ``slack_fraction`` reaches ``tolerance_m``.

    The bounds: the gap between the bounding boxes of the arc's circle and of the polygon (``box``), and
    the midpoint's distance to the polygon less half the arc's length (no point of the arc is farther from
    its midpoint).
    """
    cx, cy = arc_center(seg)
    r = 1.0 / abs(seg.curvature_1pm)
    x0, x1, y0, y1, big = box
    low = max(x0 - (cx + r), (cx - r) - x1, y0 - (cy + r), (cy - r) - y1)
    allow = 1e-6 + 1e-9 * (big + abs(cx) + abs(cy) + r + seg.length_m)
    if not (low - allow > 0 and settings.slack_fraction * (low - allow - margin_m) >= settings.tolerance_m):
        q = propagate(seg.start, seg.curvature_1pm, 0.5 * seg.length_m)
        to_mid = float(_poly.point_signed_distance(vertices, np.array([q.x_m]), np.array([q.y_m]))[0])
        low = max(low, to_mid - 0.5 * seg.length_m)
    low -= allow
    return low > 0 and settings.slack_fraction * (low - margin_m) >= settings.tolerance_m


def _placement_name(n: int, alpha1: float, sweep: float) -> str:
    """How the vertices of an arc stand: on it, straddling it, circumscribed or farther outside."""
    if alpha1 <= 1e-12:
        return "chord"
    if n == 1 or abs(alpha1 - 0.5 * sweep / n) <= 1e-9 * max(1.0, sweep):
        return "circumscribed"
    if alpha1 > 0.5 * sweep / n:
        return "outside"
    return "straddle"


@dataclass(slots=True)
class _ArcVertices:
    """The arcs' vertices between the start and the goal point, with their placement."""

    pts: list[Vertex]
    arcs: list[ArcPlacement]
    model_max_deviation_m: float


def _arc_vertices(segs: Sequence[Segment], start: Vertex, zones: Sequence[CircleZone], margin_m: float,
                  settings: ResampleSettings, polygons: Sequence[PolygonZone]) -> _ArcVertices:
    """The start point, then every arc's vertices (straight segments get none)."""
    out = _ArcVertices(pts=[start], arcs=[], model_max_deviation_m=0.0)
    pverts = polygon_vertices(polygons)
    boxes = [_box(v) for v in pverts]
    placed = [i for i, seg in enumerate(segs)
              if not (seg.is_straight or abs(seg.curvature_1pm) * seg.length_m < MIN_ARC_SWEEP_RAD)]
    row = {i: j for j, i in enumerate(placed)}
    zx, zy, _ = zone_arrays(zones)
    # every placed arc's distances to the zone centres at once (the same floats as one arc at a time)
    dist, cos = arc_point_distances([segs[i] for i in placed], zx, zy) if placed and zones else (None, None)
    s_base = 0.0
    for i, seg in enumerate(segs):
        sweep = abs(seg.curvature_1pm) * seg.length_m
        if i not in row:
            s_base += seg.length_m
            continue
        r = 1.0 / abs(seg.curvature_1pm)
        side = 1.0 if seg.curvature_1pm > 0 else -1.0
        cx, cy = arc_center(seg)
        a0 = math.atan2(seg.start.y_m - cy, seg.start.x_m - cx)
        circles = (dist[row[i]], cos[row[i]]) if dist is not None and cos is not None else None
        slack_in, slack_out = _slacks(seg, zones, margin_m, pverts, settings, boxes, circles)
        allow_in = min(settings.tolerance_m, settings.slack_fraction * slack_in)
        allow_out = min(settings.tolerance_m, settings.slack_fraction * slack_out)
        model = ArcModel(r, sweep, settings)
        n, alpha1, dev_in, dev_out, ok = place_arc(model, allow_in, allow_out, settings.min_leg_m)
        if n == 1:
            alpha1 = 0.5 * sweep
        rw = r / math.cos(alpha1)
        angles, _ = model.vertex_angles(n, alpha1)
        for ang in angles:
            a = a0 + side * ang
            out.pts.append((cx + rw * math.cos(a), cy + rw * math.sin(a), "arc", s_base + ang * r,
                            seg.curvature_1pm, r))
        out.arcs.append(ArcPlacement(
            index=i, s_start_m=s_base, radius_m=r, sweep_rad=sweep, left=side > 0, n_vertices=n,
            vertex_radius_m=rw, placement=_placement_name(n, alpha1, sweep), allow_in_m=allow_in,
            allow_out_m=allow_out, dev_in_m=dev_in, dev_out_m=dev_out, feasible=ok,
        ))
        out.model_max_deviation_m = max(out.model_max_deviation_m, dev_in, dev_out)
        s_base += seg.length_m
    return out


def _infeasible_warning(arcs: Sequence[ArcPlacement]) -> list[str]:
    """A warning when some arc has no vertex placement within its allowances."""
    infeasible = [a for a in arcs if not a.feasible]
    if not infeasible:
        return []
    worst = max(infeasible, key=lambda a: max(a.dev_in_m - a.allow_in_m, a.dev_out_m - a.allow_out_m))
    excess = max(worst.dev_in_m - worst.allow_in_m, worst.dev_out_m - worst.allow_out_m)
    return [
        f"{len(infeasible)} arc(s): no vertex placement keeps the modelled corner within the allowance "
        f"(worst by {excess:.3g} m at s = {worst.s_start_m:.1f} m, radius {worst.radius_m:.1f} m); "
        f"the as-flown checks decide"
    ]


def _drop_duplicates(pts: Sequence[Vertex], dup_m: float) -> list[Vertex]:
    """Merge vertices closer than ``dup_m`` (chord points at shared arc ends, a first vertex at the start)."""
    clean: list[Vertex] = []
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
    return clean


def _split_for_flat_map(frame: LocalFrame, clean: Sequence[Vertex], settings: ResampleSettings
                        ) -> tuple[list[Vertex], int, float]:
    """Split long legs into equal parts for the flat-map tolerance: (vertices, splits, largest deviation)."""
    final: list[Vertex] = [clean[0]]
    n_split = 0
    max_flat = 0.0
    xs, ys = np.array([v[0] for v in clean]), np.array([v[1] for v in clean])
    first = (np.zeros(max(0, len(clean) - 1)) if settings.flat_map == FlatMap.PLANE else
             flat_map_leg_deviations_m(frame, xs[:-1], ys[:-1], xs[1:], ys[1:]))  # each leg's, all at once
    for leg, p in enumerate(clean[1:]):
        q = final[-1]  # the previous vertex: its leg's splits go in before p
        dev = float(first[leg])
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
    return final, n_split, max_flat


def _waypoints(frame: LocalFrame, final: Sequence[Vertex]) -> list[MissionWaypoint]:
    """The vertices as waypoints: latitude/longitude, the polygon's turn and the anticipation."""
    xs = np.array([p[0] for p in final])
    ys = np.array([p[1] for p in final])
    lat, lon = frame.to_geodetic(xs, ys)
    wps: list[MissionWaypoint] = []
    for j, p in enumerate(final):
        turn = 0.0
        if 0 < j < len(final) - 1:
            h0 = math.atan2(p[1] - final[j - 1][1], p[0] - final[j - 1][0])
            h1 = math.atan2(final[j + 1][1] - p[1], final[j + 1][0] - p[0])
            turn = wrap_to_pi(h1 - h0)
        anticipation = p[5] * math.tan(min(0.5 * abs(turn), 1.5)) if p[5] > 0 else 0.0
        wps.append(MissionWaypoint(
            x_m=p[0], y_m=p[1], lat_deg=float(lat[j]), lon_deg=float(lon[j]), role=p[2], s_m=p[3],
            curvature_1pm=p[4], turn_rad=turn, anticipation_m=anticipation,
        ))
    return wps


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
    s0 = trajectory.start
    placed = _arc_vertices(segs, (s0.x_m, s0.y_m, "start", 0.0, 0.0, 0.0), zones, margin_m, settings, polygons)
    end = trajectory.end
    placed.pts.append((end.x_m, end.y_m, "goal", trajectory.length_m, 0.0, 0.0))
    warnings = _infeasible_warning(placed.arcs)
    clean = _drop_duplicates(placed.pts, DUPLICATE_REL_TOL * max(1.0, trajectory.length_m))
    # remove vertices the flown-path model does not need (wiggly primitive chains)
    if settings.simplify and len(clean) > 2:
        r_min = min((1.0 / abs(sg.curvature_1pm) for sg in segs if not sg.is_straight), default=trajectory.length_m)
        step = max(min(0.25 * settings.tolerance_m, 0.02 * r_min), 1e-6 * trajectory.length_m)
        samples = slack_samples(trajectory, zones, margin_m, step, polygons)
        clean = Simplifier(clean, samples, zones, margin_m, settings, polygons).run()
    final, n_split, max_flat = _split_for_flat_map(frame, clean, settings)
    return Resampling(
        waypoints=tuple(_waypoints(frame, final)), arcs=tuple(placed.arcs), tolerance_m=settings.tolerance_m,
        flat_map_tolerance_m=settings.flat_map_tolerance_m, model_max_deviation_m=placed.model_max_deviation_m,
        max_flat_map_deviation_m=max_flat, n_split_points=n_split, n_merged_segments=len(segs),
        warnings=tuple(warnings),
    )
