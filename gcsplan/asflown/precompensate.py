"""Waypoint pre-compensation: place the waypoints so that the *flown* track keeps the clearance.

The planned path is the reference. For every station s of the path the lateral *band* [lo(s), hi(s)] is the
set of signed offsets t along the path's left normal n(s) for which P(s) + t·n(s) lies outside every zone
inflated by the clearance C (margin + buffer): for zone j the normal line meets the inflated circle at
t1 <= t2 (t = -b ∓ √(b² − q), b = n·(P − c), q = |P − c|² − (r + C)²) and the allowed side is the one nearer
the path point. A station whose band is empty (lo > hi) is a gap narrower than the aircraft needs; the two
zones bounding it are reported.

The iteration (iterative learning control, one simulation per round, :func:`precompensate`): fly the list
with the calibrated vehicle (:func:`gcsplan.flight.model.simulate`), project every flown point onto the
path (station, signed offset d), and move each movable waypoint along n by the largest band violation of
the samples it shapes (stations within ±L1/2; a sample with no waypoint in reach goes to the two waypoints
bounding its leg). The correction accumulates and is one-sided: nothing is pulled back where the track is
inside the band. It stops when the exact clearance of the flight is >= C, the goal pose is passed and no
violation is left, or after ``max_rounds``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gcsplan import polygon_geometry as _poly
from gcsplan.flight._kernels import PathFrame, Stations, assign, project_track, violations
from gcsplan.flight.model import FlownLoiter, FlownWaypoint, SimulatedFlight, TrackingModel, simulate
from gcsplan.units import FloatArray
from gcsplan.waypoints.legs import clearances, obstacle_distances

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True, kw_only=True)
class PathSamples:
    """Dense samples of the planned path: station, position, unit left normal."""

    s: FloatArray
    x: FloatArray
    y: FloatArray
    nx: FloatArray
    ny: FloatArray

    @classmethod
    def from_poses(cls, poses: FloatArray) -> PathSamples:
        """From (K, 5) rows (s, x, y, yaw, curvature) as :meth:`gcsplan.trajectory.Trajectory.sample` returns."""
        yaw = poses[:, 3]
        return cls(s=poses[:, 0].copy(), x=poses[:, 1].copy(), y=poses[:, 2].copy(), nx=-np.sin(yaw), ny=np.cos(yaw))

    @property
    def step_m(self) -> float:
        """Station step."""
        return float(self.s[1] - self.s[0]) if self.s.size > 1 else 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Band:
    """Allowed signed offsets per station and the zones defining them (-1: none)."""

    lo: FloatArray
    hi: FloatArray
    zone_lo: IntArray
    zone_hi: IntArray


def lateral_band(ps: PathSamples, zones: FloatArray, clearance_m: float, cap_m: float) -> Band:
    """The band of every station (see the module docstring); constraints beyond ``cap_m`` are ignored."""
    k = ps.s.size
    lo = np.full(k, -cap_m)
    hi = np.full(k, cap_m)
    jlo = np.full(k, -1, dtype=np.int64)
    jhi = np.full(k, -1, dtype=np.int64)
    for j in range(zones.shape[0]):
        zx, zy, zr = zones[j]
        rho = zr + clearance_m
        dx = ps.x - zx
        dy = ps.y - zy
        b = ps.nx * dx + ps.ny * dy
        disc = b * b - (dx * dx + dy * dy - rho * rho)
        ok = disc > 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        t1 = -b - sq
        t2 = -b + sq
        upper = ok & ((t1 >= 0) | ((t1 < 0) & (t2 > 0) & (-t1 < t2)))  # zone on the left: t <= t1
        lower = ok & ~upper  # zone on the right: t >= t2
        m = upper & (t1 < hi)
        hi[m] = t1[m]
        jhi[m] = j
        m = lower & (t2 > lo)
        lo[m] = t2[m]
        jlo[m] = j
    return Band(lo=lo, hi=hi, zone_lo=jlo, zone_hi=jhi)


#: offsets sampled along each normal for a polygon's band constraint
POLYGON_BAND_SAMPLES = 161


def add_polygon_band(band: Band, ps: PathSamples, polygons: Sequence[FloatArray], clearance_m: float, cap_m: float,
                     first_index: int) -> Band:
    """Tighten ``band`` with polygons (counter-clockwise vertex arrays, numbered from ``first_index``).

    Along each normal the signed distance is sampled on [-cap, cap]; the allowed interval is the run of
    offsets keeping ``clearance_m`` that contains 0, or, where 0 itself does not, the nearest such offsets on
    the side where the distance grows (the band then asks for a move to that side).
    """
    lo, hi = band.lo.copy(), band.hi.copy()
    jlo, jhi = band.zone_lo.copy(), band.zone_hi.copy()
    t = np.linspace(-cap_m, cap_m, POLYGON_BAND_SAMPLES)
    mid = POLYGON_BAND_SAMPLES // 2
    for p, verts in enumerate(polygons):
        rows = _band_rows(ps, verts, cap_m, clearance_m)
        px = ps.x[rows, None] + t[None, :] * ps.nx[rows, None]
        py = ps.y[rows, None] + t[None, :] * ps.ny[rows, None]
        d = _poly.point_signed_distance(verts, px.ravel(), py.ravel()).reshape(px.shape)
        bad = d < clearance_m
        for r in np.nonzero(bad.any(axis=1))[0]:
            k = rows[r]
            row = bad[r]
            if not row[mid]:
                left = np.nonzero(row[:mid])[0]
                right = np.nonzero(row[mid:])[0]
                if left.size and t[left[-1] + 1] > lo[k]:
                    lo[k], jlo[k] = t[left[-1] + 1], first_index + p
                if right.size and t[mid + right[0] - 1] < hi[k]:
                    hi[k], jhi[k] = t[mid + right[0] - 1], first_index + p
            elif d[r, -1] >= d[r, 0]:
                ok = np.nonzero(~row[mid:])[0]
                if ok.size and t[mid + ok[0]] > lo[k]:
                    lo[k], jlo[k] = t[mid + ok[0]], first_index + p
            else:
                ok = np.nonzero(~row[:mid])[0]
                if ok.size and t[ok[-1]] < hi[k]:
                    hi[k], jhi[k] = t[ok[-1]], first_index + p
    return Band(lo=lo, hi=hi, zone_lo=jlo, zone_hi=jhi)


def _band_rows(ps: PathSamples, vertices: FloatArray, cap_m: float, clearance_m: float) -> IntArray:
    """The stations whose normal (offsets within ``cap_m``) may come within ``clearance_m`` of the polygon.

    The others lie farther than ``cap_m + clearance_m`` (+ a rounding allowance) from the polygon's
    boundary, outside it, so that every sample of their normal keeps the clearance.
    """
    reach = cap_m + clearance_m + 1e-6 + 1e-9 * (float(np.abs(vertices).max()) + cap_m)
    d = _poly.point_signed_distance(vertices, ps.x, ps.y)
    rows: IntArray = np.nonzero(~(d > reach))[0]
    return rows


@dataclass(frozen=True, slots=True, kw_only=True)
class PrecompSettings:
    """Tuning of :func:`precompensate` (lengths relative to R_min or the vehicle's L1 distance)."""

    inner_per_radius: float = 0.001  # aim this far inside the band (0.15 m at R 150 m)
    window_l1: float = 0.5  # a waypoint corrects violations within ±window·L1 of its station
    max_rounds: int = 40
    max_shift_per_radius: float = 0.3  # total move of one waypoint
    cap_per_radius: float = 0.5  # band constraints farther than this are ignored
    goal_corridor_per_radius: float = 0.05  # near the goal the track stays this close to the path ...
    goal_corridor_l1: float = 3.0  # ... over the last this many L1 distances
    goal_tolerance_per_radius: float = 0.1
    goal_heading_tolerance_deg: float = 15.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Squeeze:
    """A run of stations where the band is empty: the gap between two zones is too narrow by ``deficit_m``."""

    s_m: float
    zone_a: int
    zone_b: int
    deficit_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class PrecompResult:
    """The moved waypoints and the last simulated flight (see :func:`precompensate`)."""

    wp_xy: FloatArray
    rounds: int
    ok: bool
    flight: SimulatedFlight
    min_clearance_m: float
    min_zone: int
    max_shift_m: float
    squeeze: tuple[Squeeze, ...] = ()
    stuck: tuple[tuple[float, int, float], ...] = field(default=())  # (station, zone, deficit) left at the end
    goal_miss_m: float = math.nan
    goal_heading_error_deg: float = math.nan
    baseline_min_clearance_m: float = math.nan  # the list as given, before any move


def goal_pass(flight: SimulatedFlight, goal_xy_yaw: tuple[float, float, float]) -> tuple[float, float]:
    """Closest approach to the goal (up to shortly into the loiter) and the heading error there (deg)."""
    n_all = flight.track_xy_m.shape[0]
    g = flight.goal_index if flight.goal_index >= 0 else n_all
    n = max(1, min(n_all, g + max(1, (n_all - g) // 8)))
    tr = flight.track_xy_m[:n]
    d = np.hypot(tr[:, 0] - goal_xy_yaw[0], tr[:, 1] - goal_xy_yaw[1])
    k = int(np.argmin(d))
    err = abs(math.degrees((float(flight.yaw_rad[k]) - goal_xy_yaw[2] + math.pi) % (2 * math.pi) - math.pi))
    return float(d[k]), err


def _squeezes(path: PathSamples, band: Band) -> tuple[Squeeze, ...]:
    mask = band.lo > band.hi
    if not mask.any():
        return ()
    idx = np.nonzero(mask)[0]
    out = []
    for run in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1):
        k = int(run[np.argmax(band.lo[run] - band.hi[run])])
        out.append(Squeeze(s_m=float(path.s[k]), zone_a=int(band.zone_lo[k]), zone_b=int(band.zone_hi[k]),
                           deficit_m=float(band.lo[k] - band.hi[k])))
    return tuple(out)


def _frame(path: PathSamples) -> PathFrame:
    """The path samples as the projection kernel reads them."""
    return PathFrame(x_m=path.x, y_m=path.y, nx=path.nx, ny=path.ny)


def _stuck(flight: SimulatedFlight, path: PathSamples, zones: FloatArray, clearance_m: float,
           back: int, fwd: int, polygons: Sequence[FloatArray] = ()) -> tuple[tuple[float, int, float], ...]:
    """(station, zone, deficit) of every run of flown points closer than the clearance."""
    nm = flight.goal_index if flight.goal_index >= 0 else flight.track_xy_m.shape[0]
    tr = flight.track_xy_m[:nm]
    if not zones.shape[0] + len(polygons) or not tr.shape[0]:
        return ()
    jj = project_track(tr[:, 0].copy(), tr[:, 1].copy(), _frame(path), back, fwd).sample_index
    d = obstacle_distances(tr[:, 0].copy(), tr[:, 1].copy(), zones, polygons)
    bad = np.nonzero(d.min(axis=1) < clearance_m)[0]
    out = []
    if bad.size:
        for run in np.split(bad, np.nonzero(np.diff(bad) > 1)[0] + 1):
            p = int(run[np.argmin(d[run].min(axis=1))])
            j = int(np.argmin(d[p]))
            out.append((float(path.s[jj[p]]), j, float(clearance_m - d[p, j])))
    return tuple(out)


def precompensate(
    wp_xy: FloatArray, p2: FloatArray, movable: npt.NDArray[np.bool_], station_m: FloatArray, path: PathSamples,
    zones: FloatArray, *, clearance_m: float, model: TrackingModel, loiter: FlownLoiter | None,
    start_xy_yaw: tuple[float, float, float], goal_xy_yaw: tuple[float, float, float], min_turn_radius_m: float,
    goal_waypoint: int, settings: PrecompSettings | None = None, polygons: Sequence[FloatArray] = (),
) -> PrecompResult:
    """Move waypoints until the simulated flight keeps ``clearance_m`` from every zone (module docstring).

    ``wp_xy`` (n, 2) and ``p2`` are the waypoints and acceptance radii as the vehicle stores them,
    ``station_m`` the path station each stands for, ``zones`` (N, 3) east/north/true radius, ``polygons``
    counter-clockwise vertex arrays (numbered after the circles in the result).
    """
    st = settings if settings is not None else PrecompSettings()
    r = min_turn_radius_m
    l1 = model.guidance_length_m
    cap = st.cap_per_radius * r
    band = lateral_band(path, zones, clearance_m, cap)
    if polygons:
        band = add_polygon_band(band, path, polygons, clearance_m, cap, zones.shape[0])
    squeeze = _squeezes(path, band)
    empty = band.lo > band.hi
    mid = 0.5 * (band.lo + band.hi)
    lo_t = np.where(empty, mid, band.lo)
    hi_t = np.where(empty, mid, band.hi)
    near_goal = (path.s >= path.s[-1] - st.goal_corridor_l1 * l1) & ~empty
    wc = st.goal_corridor_per_radius * r
    lo_c = np.where(near_goal, np.maximum(lo_t, np.minimum(-wc, hi_t - 2 * wc)), lo_t)
    hi_c = np.where(near_goal, np.minimum(hi_t, np.maximum(wc, lo_t + 2 * wc)), hi_t)
    nxw = np.interp(station_m, path.s, path.nx)
    nyw = np.interp(station_m, path.s, path.ny)
    nrm = np.hypot(nxw, nyw)
    normal = np.column_stack([nxw / nrm, nyw / nrm])
    shift = np.zeros(wp_xy.shape[0])
    max_shift = st.max_shift_per_radius * r
    back = 10
    fwd = int(max(40.0, 4.0 * model.speed_m_s * model.step_s / max(path.step_m, 1e-9) + 10))
    eps = st.inner_per_radius * r
    movable_b = np.asarray(movable, dtype=np.bool_)
    frame = _frame(path)
    stations = Stations(station_m=station_m, movable=movable_b)
    corridor = False
    rounds = 0
    baseline = math.nan
    while True:
        cur = wp_xy + shift[:, None] * normal
        flown = [FlownWaypoint(x_m=float(x), y_m=float(y), acceptance_m=float(a))
                 for (x, y), a in zip(cur, p2, strict=True)]
        fl = simulate(flown, start_xy_yaw=start_xy_yaw, model=model, loiter=loiter, path_length_m=float(path.s[-1]),
                      goal_waypoint=goal_waypoint)
        nm = fl.goal_index if fl.goal_index >= 0 else fl.track_xy_m.shape[0]
        tx = fl.track_xy_m[:nm, 0].copy()
        ty = fl.track_xy_m[:nm, 1].copy()
        clr, zj, _ = clearances(tx, ty, zones, polygons)
        if rounds == 0:
            baseline = clr
        proj = project_track(tx, ty, frame, back, fwd)
        need = violations(proj, lo_t, hi_t, 0.0)
        viol = max(float(need.left_m.max(initial=0.0)), float(need.right_m.max(initial=0.0)))
        gm, ge = goal_pass(fl, goal_xy_yaw)
        clr_ok = clr >= clearance_m and fl.goal_index >= 0
        goal_ok = gm <= st.goal_tolerance_per_radius * r and ge <= st.goal_heading_tolerance_deg
        if (clr_ok and goal_ok and viol <= 0.0) or rounds >= st.max_rounds:
            break
        if clr_ok and not goal_ok and not corridor:
            corridor = True
            lo_t, hi_t = lo_c, hi_c
        need = violations(proj, lo_t, hi_t, eps)
        w = st.window_l1 * l1
        d = assign(need.left_m, path.s, stations, w, w) - assign(need.right_m, path.s, stations, w, w)
        d[~movable_b] = 0.0
        if not np.any(d != 0.0):
            break
        shift = np.clip(shift + d, -max_shift, max_shift)
        rounds += 1
    stuck = () if clr >= clearance_m else _stuck(fl, path, zones, clearance_m, back, fwd, polygons)
    return PrecompResult(
        wp_xy=cur, rounds=rounds, ok=bool(clr >= clearance_m and fl.goal_index >= 0), flight=fl, min_clearance_m=clr,
        min_zone=zj, max_shift_m=float(np.abs(shift).max(initial=0.0)), squeeze=squeeze, stuck=stuck, goal_miss_m=gm,
        goal_heading_error_deg=ge, baseline_min_clearance_m=baseline,
    )
