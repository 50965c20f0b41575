"""A mission that ends on a runway: ``landing: {lat_deg, lon_deg, heading_deg, alt_amsl_m?, approach_length_m?,
glide_slope_deg?}`` (docs/landing.md).

:func:`parse_landing` validates the block and resolves the defaults from the aircraft (``aircraft.max_sink_rate_m_s``,
``aircraft.max_climb_rate_m_s``: the SITL plane's TECS_SINK_MAX / TECS_CLMB_MAX, 5 m/s each) and the mission:

- ``glide_slope_deg``: 4.5 deg (under PX4's FW_LND_ANG default of 5 deg; ArduPlane has no slope parameter, it
  descends on the line from the waypoint before NAV_LAND to the touchdown), refused when the sink it needs at
  cruise speed, ``V tan(slope)``, exceeds 0.8 x the sink limit;
- ``approach_length_m``: the glide from the cruise altitude, ``altitude_m / tan(slope)``, plus a straight settling
  segment of 2 R_min at the approach altitude before the glide starts (the final-approach fix, FAF, is its start);
- the approach altitude (at the FAF, above the touchdown) is ``(approach_length - settle) tan(slope)``, at most the
  cruise altitude; below it the route descends within the sink limit (:mod:`gcsplan.verify.landing`).

The go-around is what ArduPlane does on an abort (AP_Landing ``type_slope_verify_abort_landing``): heading hold on
the FAF-to-touchdown bearing with throttle up until the abort altitude (NAV_LAND param1, here the approach altitude
but at least :data:`MIN_ABORT_ALT_M`), then ``restart_landing_sequence`` jumps to DO_LAND_START and flies to the FAF
again. :func:`check_landing_clear` checks the runway, the approach and that go-around against the zones at load
(one-line errors); the verifier checks them again in the plan's own plane.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gcsplan.errors import show_value as _show

if TYPE_CHECKING:
    from gcsplan.mission.load import NoFlyPolygon, NoFlyZone, _Reader

LANDING_KEYS = {"lat_deg", "lon_deg", "heading_deg", "alt_amsl_m", "approach_length_m", "glide_slope_deg"}
#: default glide slope (deg): under PX4's FW_LND_ANG default (5 deg, its feasibility limit); ArduPlane flies the line
DEFAULT_GLIDE_SLOPE_DEG = 4.5
#: the SITL plane's TECS_CLMB_MAX and TECS_SINK_MAX (m/s), read from ArduPlane SITL 4.7.0-dev
DEFAULT_MAX_CLIMB_RATE_M_S = 5.0
DEFAULT_MAX_SINK_RATE_M_S = 5.0
#: straight settling segment at the approach altitude before the glide starts, in R_min
SETTLE_PER_RADIUS = 2.0
#: the lowest abort altitude (m above the touchdown) sent in NAV_LAND param1
MIN_ABORT_ALT_M = 30.0
#: the fraction of the sink / climb limit a planned descent or climb may use (TECS needs headroom)
RATE_FRACTION = 0.8


@dataclass(frozen=True, slots=True, kw_only=True)
class Landing:
    """A runway at the end of the mission, its defaults resolved (module docstring).

    Lengths in metres along the runway heading; altitudes in metres above the touchdown point.
    """

    lat_deg: float
    lon_deg: float
    heading_deg: float
    #: the touchdown's altitude AMSL; None: the home altitude (export.home_altitude_amsl_m)
    alt_amsl_m: float | None
    approach_length_m: float
    glide_slope_deg: float
    settle_length_m: float
    approach_alt_m: float
    abort_alt_m: float
    max_climb_rate_m_s: float
    max_sink_rate_m_s: float
    #: the aircraft's cruise speed (m/s), which the climb and sink rates are flown at
    cruise_speed_m_s: float

    @property
    def glide_length_m(self) -> float:
        """Horizontal length of the glide (from the end of the settling segment to the touchdown)."""
        return self.approach_length_m - self.settle_length_m

    @property
    def abort_climb_length_m(self) -> float:
        """Horizontal length of the go-around's straight climb from the touchdown to the abort altitude at the
        climb limit (the latest abort, just before the touchdown, is the longest)."""
        return self.abort_alt_m / math.tan(math.asin(min(1.0, RATE_FRACTION * self.max_climb_rate_m_s
                                                                 / self.cruise_speed_m_s)))


def faf_lat_lon(landing: Landing, earth_radius_m: float) -> tuple[float, float]:
    """The final-approach fix: ``approach_length_m`` before the touchdown, against the runway heading (great circle)."""
    return destination(landing.lat_deg, landing.lon_deg, (landing.heading_deg + 180.0) % 360.0,
                       landing.approach_length_m, earth_radius_m)


def destination(lat_deg: float, lon_deg: float, bearing_deg: float, distance_m: float, earth_radius_m: float
                ) -> tuple[float, float]:
    """The point ``distance_m`` from (lat, lon) along the great circle of initial ``bearing_deg``."""
    d = distance_m / earth_radius_m
    la, lo, b = math.radians(lat_deg), math.radians(lon_deg), math.radians(bearing_deg)
    la2 = math.asin(math.sin(la) * math.cos(d) + math.cos(la) * math.sin(d) * math.cos(b))
    lo2 = lo + math.atan2(math.sin(b) * math.sin(d) * math.cos(la), math.cos(d) - math.sin(la) * math.sin(la2))
    return math.degrees(la2), (math.degrees(lo2) + 540.0) % 360.0 - 180.0


def parse_landing(rd: _Reader, raw: object, *, altitude_m: float, min_turn_radius_m: float, cruise_speed_m_s: float,
                  max_climb_rate_m_s: float, max_sink_rate_m_s: float) -> Landing | None:
    """The ``landing`` block (absent or null: None), defaults resolved; one-line errors as the loader's."""
    if raw is None:
        return None
    m = rd.mapping(raw, "landing", LANDING_KEYS, {"lat_deg", "lon_deg", "heading_deg"})
    lat = rd.number(m["lat_deg"], "landing.lat_deg", ge=-90.0, le=90.0)
    lon = rd.number(m["lon_deg"], "landing.lon_deg", ge=-180.0, le=180.0)
    heading = rd.number(m["heading_deg"], "landing.heading_deg", ge=0.0, lt=360.0)
    alt_amsl = None if m.get("alt_amsl_m") is None else rd.number(m["alt_amsl_m"], "landing.alt_amsl_m", ge=-500.0,
                                                                  le=10_000.0)
    raw_slope = m.get("glide_slope_deg")
    slope = DEFAULT_GLIDE_SLOPE_DEG if raw_slope is None else rd.number(raw_slope, "landing.glide_slope_deg", gt=0.0,
                                                                        lt=30.0)
    sink = cruise_speed_m_s * math.tan(math.radians(slope))
    if sink > RATE_FRACTION * max_sink_rate_m_s:
        most = math.degrees(math.atan(RATE_FRACTION * max_sink_rate_m_s / cruise_speed_m_s))
        raise rd.fail("landing.glide_slope_deg", f"needs a sink of {sink:.2f} m/s at the cruise speed "
                      f"{cruise_speed_m_s:g} m/s, more than {RATE_FRACTION:g} x aircraft.max_sink_rate_m_s "
                      f"({max_sink_rate_m_s:g} m/s), got {_show(raw_slope)}; expected at most "
                      f"{most:.2f} deg")
    settle = SETTLE_PER_RADIUS * min_turn_radius_m
    tan_s = math.tan(math.radians(slope))
    default_length = altitude_m / tan_s + settle
    raw_length = m.get("approach_length_m")
    length = default_length if raw_length is None else rd.number(raw_length, "landing.approach_length_m", gt=0.0)
    if length < settle + min_turn_radius_m:
        raise rd.fail("landing.approach_length_m", f"must be at least the settling segment (2 R_min = {settle:g} m) "
                      f"plus R_min ({min_turn_radius_m:g} m) of glide, got {_show(raw_length)}")
    approach_alt = min(altitude_m, (length - settle) * tan_s)
    out = Landing(lat_deg=lat, lon_deg=lon, heading_deg=heading, alt_amsl_m=alt_amsl, approach_length_m=length,
                  glide_slope_deg=slope, settle_length_m=settle, approach_alt_m=approach_alt,
                  abort_alt_m=max(MIN_ABORT_ALT_M, approach_alt), max_climb_rate_m_s=max_climb_rate_m_s,
                  max_sink_rate_m_s=max_sink_rate_m_s, cruise_speed_m_s=cruise_speed_m_s)
    return out


# ---------------------------------------------------------------- load-time clearance (one-line errors)

def _plane(lat0: float, lon0: float, earth_radius_m: float, lat: float, lon: float) -> tuple[float, float]:
    """An equirectangular view around the touchdown (m east, m north): exact to centimetres over a few km."""
    k = math.pi / 180.0 * earth_radius_m
    return (lon - lon0) * k * math.cos(math.radians(lat0)), (lat - lat0) * k


def _seg_point(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0 if ll == 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / ll))
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


def _seg_seg(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float], d: tuple[float, float]) -> float:
    def cross(o: tuple[float, float], p: tuple[float, float], q: tuple[float, float]) -> float:
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    if (cross(a, b, c) * cross(a, b, d) < 0) and (cross(c, d, a) * cross(c, d, b) < 0):
        return 0.0
    return min(_seg_point(*a, *b, *c), _seg_point(*a, *b, *d), _seg_point(*c, *d, *a), _seg_point(*c, *d, *b))


def _inside(poly: Sequence[tuple[float, float]], x: float, y: float) -> bool:
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def check_landing_clear(rd: _Reader, landing: Landing, zones: Sequence[NoFlyZone], polygons: Sequence[NoFlyPolygon],
                        *, margin_m: float, min_turn_radius_m: float, earth_radius_m: float) -> None:
    """One-line errors for a runway inside a zone, or an approach / go-around that does not keep the margin.

    The pieces checked (module docstring): the touchdown point, the final approach (FAF to touchdown), the
    go-around's straight climb, the turn back (the circles of R_min either side of the climb's end, as L1 may
    turn either way onto the bearing back to the FAF) and the re-entry turn at the FAF (R_min either side).
    The verifier checks the exact go-around path again in the plan's plane (:mod:`gcsplan.verify.landing`).
    """
    lat0, lon0 = landing.lat_deg, landing.lon_deg
    hdg = math.radians(landing.heading_deg)
    ux, uy = math.sin(hdg), math.cos(hdg)  # east, north
    td = (0.0, 0.0)
    faf = (-landing.approach_length_m * ux, -landing.approach_length_m * uy)
    ga_len = landing.abort_climb_length_m
    ga = (ga_len * ux, ga_len * uy)
    r = min_turn_radius_m
    turn_back = "the go-around's turn back (R_min either side of the climb's end)"
    reentry = "the re-entry turn at the final-approach fix (R_min either side)"
    circles = [(turn_back, (ga[0] + s * r * uy, ga[1] - s * r * ux), r) for s in (1.0, -1.0)]
    circles += [(reentry, (faf[0] + s * r * uy, faf[1] - s * r * ux), r) for s in (1.0, -1.0)]
    pieces: list[tuple[str, tuple[float, float], tuple[float, float]]] = [
        ("the runway's touchdown point", td, td), ("the final approach", faf, td),
        ("the go-around's straight climb", td, ga),
    ]

    def fail(what: str, name: str, clr: float) -> None:
        where = "inside" if clr <= 0 else f"{clr:.1f} m from"
        raise rd.fail("landing:", f"{what} is {where} zone '{name}', expected a clearance > safety_margin_m "
                                 f"({margin_m:g} m); move the runway point or change landing.heading_deg / "
                                 f"landing.approach_length_m")

    check_pieces_clear(pieces, circles, zones, polygons, origin_deg=(lat0, lon0), margin_m=margin_m,
                       earth_radius_m=earth_radius_m, fail=fail)


def check_pieces_clear(pieces: Sequence[tuple[str, tuple[float, float], tuple[float, float]]],
                       circles: Sequence[tuple[str, tuple[float, float], float]],
                       zones: Sequence[NoFlyZone], polygons: Sequence[NoFlyPolygon], *,
                       origin_deg: tuple[float, float], margin_m: float, earth_radius_m: float,
                       fail: Callable[[str, str, float], None]) -> None:
    """``fail(what, zone, clearance)`` for a named segment (a, b) or circle line (centre, radius), east/north metres
    about ``origin_deg``, that comes within ``margin_m`` of a zone or polygon (the load-time checks of a landing and
    of a runway start)."""
    lat0, lon0 = origin_deg
    for z in zones:
        c = _plane(lat0, lon0, earth_radius_m, z.lat_deg, z.lon_deg)
        for what, a, b in pieces:
            clr = _seg_point(*a, *b, *c) - z.radius_m
            if clr <= margin_m:
                fail(what, z.name, clr)
        for what, (cx, cy), rr in circles:
            clr = abs(math.hypot(cx - c[0], cy - c[1]) - rr) - z.radius_m  # the turn is the circle line
            if clr <= margin_m:
                fail(what, z.name, clr)
    for p in polygons:
        vs = [_plane(lat0, lon0, earth_radius_m, la, lo) for la, lo in p.vertices_deg]
        edges = list(zip(vs, vs[1:] + vs[:1], strict=True))
        for what, a, b in pieces:
            clr = -1.0 if _inside(vs, *a) else min(_seg_seg(a, b, e0, e1) for e0, e1 in edges)
            if clr <= margin_m:
                fail(what, p.name, clr)
        for what, (cx, cy), rr in circles:
            dmin = min(_seg_point(*e0, *e1, cx, cy) for e0, e1 in edges)
            dmax = max(math.hypot(vx - cx, vy - cy) for vx, vy in vs)
            clr = dmin - rr if dmin > rr else (rr - dmax if dmax < rr and not _inside(vs, cx, cy) else -1.0)
            if clr <= margin_m:
                fail(what, p.name, clr)
