"""A mission that starts on a runway: ``start: {lat_deg, lon_deg, heading_deg, runway: {takeoff_roll_m?, length_m?,
climb_angle_deg?, pitch_deg?}}`` (docs/landing.md, "A runway start").

The start point is where the take-off roll begins, the start heading the runway heading. The aircraft rolls
``takeoff_roll_m`` along the heading on the ground, climbs straight along it at ``climb_angle_deg`` to the mission's
``altitude_m`` (NAV_TAKEOFF: ArduPlane climbs at full throttle with at least ``pitch_deg`` of pitch and holds the
heading; PX4's runway take-off, ``RWTO_TKOFF 1``, holds the line from the launch point to the take-off waypoint) and
the planned path starts where that climb-out ends. :func:`parse_runway` resolves the defaults:

- ``takeoff_roll_m``: :data:`SITL_TAKEOFF_ROLL_M` (35 m, the stock ArduPlane SITL plane's ground roll from a
  standstill to 0.3 m up, measured: TKOFF_ROTATE_SPD 0, full throttle) times ``(cruise / 22 m/s)^2`` (a roll at a
  constant acceleration to a lift-off speed in proportion to the cruise speed; the SITL plane cruises at 22 m/s);
- ``pitch_deg``: ``export.takeoff_pitch_deg`` (15 deg by default, ArduPlane's TKOFF_LVL_PITCH default): NAV_TAKEOFF
  param1, the least pitch ArduPlane holds in the climb;
- ``climb_angle_deg``: what the aircraft can climb at its cruise speed, ``asin(aircraft.max_climb_rate_m_s / V)``
  (13.1 deg for the SITL plane's TECS_CLMB_MAX of 5 m/s at 22 m/s), at most ``pitch_deg``; a steeper one is refused.
  The planned climb is a bound, not a prediction: the SITL plane climbs at full throttle at 10 m/s (21 deg) and
  reaches 80 m 244 m from the start (measured), well inside the 378 m the defaults plan; NAV_TAKEOFF then flies on to
  the first waypoint, ahead on the same line.
- ``length_m`` (optional): the runway's length; a roll longer than it is refused.

The export machinery keeps its one climb-out of ``export.takeoff``: the loader sets ``export.takeoff`` and
``export.takeoff_climb_angle_deg`` to the angle of the straight line from the runway start to the climb-out end,
``atan(altitude / (roll + altitude / tan(climb_angle)))`` (:attr:`RunwayStart.export_climb_angle_deg`), so the
plan, the export, the simulated flight and ``gcsplan fly`` all start the path at the same climb-out end.
:func:`check_runway_clear` refuses a runway inside a zone, a roll or a climb-out that does not keep the margin
(one-line errors at load); :mod:`gcsplan.verify.climbout` checks them again in the plan's own plane.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gcsplan.errors import show_value as _show
from gcsplan.mission.landing import check_pieces_clear

if TYPE_CHECKING:
    from gcsplan.mission.load import NoFlyPolygon, NoFlyZone, _Reader

RUNWAY_KEYS = {"takeoff_roll_m", "length_m", "climb_angle_deg", "pitch_deg"}
#: the stock ArduPlane SITL plane's take-off roll (m): standstill to 0.3 m up (measured, instance 23, still air)
SITL_TAKEOFF_ROLL_M = 35.0
#: the SITL plane's cruise speed (m/s, AIRSPEED_CRUISE), which :data:`SITL_TAKEOFF_ROLL_M` was measured at
SITL_CRUISE_SPEED_M_S = 22.0


@dataclass(frozen=True, slots=True, kw_only=True)
class RunwayStart:
    """A runway the mission takes off from, its defaults resolved (module docstring); lengths along the heading."""

    lat_deg: float
    lon_deg: float
    heading_deg: float
    takeoff_roll_m: float
    #: the runway's stated length; None: not given (the roll is then not checked against it)
    length_m: float | None
    climb_angle_deg: float
    pitch_deg: float
    #: the altitude the climb-out ends at (m above home): the mission's ``altitude_m``
    climb_alt_m: float

    @property
    def climb_length_m(self) -> float:
        """Horizontal length of the climb from lift-off to ``climb_alt_m``."""
        return self.climb_alt_m / math.tan(math.radians(self.climb_angle_deg))

    @property
    def climbout_length_m(self) -> float:
        """Runway start to climb-out end: the roll and the climb."""
        return self.takeoff_roll_m + self.climb_length_m

    @property
    def export_climb_angle_deg(self) -> float:
        """``export.takeoff_climb_angle_deg`` that puts the climb-out end where the roll and the climb end."""
        return math.degrees(math.atan2(self.climb_alt_m, self.climbout_length_m))


def default_takeoff_roll_m(cruise_speed_m_s: float) -> float:
    """:data:`SITL_TAKEOFF_ROLL_M` scaled by ``(cruise / 22 m/s)^2`` (module docstring)."""
    return SITL_TAKEOFF_ROLL_M * (cruise_speed_m_s / SITL_CRUISE_SPEED_M_S) ** 2


def parse_runway(rd: _Reader, raw: object, *, lat_deg: float, lon_deg: float, heading_deg: float, altitude_m: float,
                 cruise_speed_m_s: float, max_climb_rate_m_s: float, default_pitch_deg: float) -> RunwayStart:
    """The ``start.runway`` block (``{}`` or null: every default), defaults resolved; one-line errors."""
    m = rd.mapping({} if raw is None else raw, "start.runway", RUNWAY_KEYS, set())
    raw_roll = m.get("takeoff_roll_m")
    roll = default_takeoff_roll_m(cruise_speed_m_s) if raw_roll is None else rd.number(
        raw_roll, "start.runway.takeoff_roll_m", ge=0.0)
    length = None if m.get("length_m") is None else rd.number(m["length_m"], "start.runway.length_m", gt=0.0)
    if length is not None and roll > length:
        got = _show(raw_roll) if raw_roll is not None else f"{roll:g} (the default)"
        raise rd.fail("start.runway.takeoff_roll_m", f"is longer than the runway (start.runway.length_m {length:g} m), "
                                                     f"got {got}; expected at most {length:g} m")
    raw_pitch = m.get("pitch_deg")
    pitch = default_pitch_deg if raw_pitch is None else rd.number(raw_pitch, "start.runway.pitch_deg", gt=0.0,
                                                                  le=45.0)
    ratio = max_climb_rate_m_s / cruise_speed_m_s
    limit = 90.0 if ratio >= 1.0 else math.degrees(math.asin(ratio))
    raw_angle = m.get("climb_angle_deg")
    if raw_angle is None:
        angle = min(limit, pitch)
    else:
        angle = rd.number(raw_angle, "start.runway.climb_angle_deg", gt=0.0, le=45.0)
        need = cruise_speed_m_s * math.sin(math.radians(angle))
        if need > max_climb_rate_m_s * (1.0 + 1e-9):
            raise rd.fail("start.runway.climb_angle_deg", f"needs a climb of {need:.2f} m/s at the cruise speed "
                                                          f"{cruise_speed_m_s:g} m/s, more than "
                                                          f"aircraft.max_climb_rate_m_s ({max_climb_rate_m_s:g} m/s), "
                                                          f"got {_show(raw_angle)}; expected at most {limit:.2f} deg")
        if angle > pitch:
            raise rd.fail("start.runway.climb_angle_deg", f"is steeper than the take-off pitch "
                                                          f"(start.runway.pitch_deg {pitch:g} deg), got "
                                                          f"{_show(raw_angle)}; expected at most {pitch:g} deg")
    return RunwayStart(lat_deg=lat_deg, lon_deg=lon_deg, heading_deg=heading_deg, takeoff_roll_m=roll,
                       length_m=length, climb_angle_deg=angle, pitch_deg=pitch, climb_alt_m=altitude_m)


def check_runway_clear(rd: _Reader, runway: RunwayStart, zones: Sequence[NoFlyZone],
                       polygons: Sequence[NoFlyPolygon], *, margin_m: float, earth_radius_m: float) -> None:
    """One-line errors for a runway inside a zone, or a take-off roll or climb-out that does not keep the margin.

    Checked in an equirectangular view around the runway start (exact to centimetres over a few km): the start
    point, the runway (its stated length), the roll and the straight climb-out along the heading, against
    circles and polygons. The plan's own plane is checked again by :mod:`gcsplan.verify.climbout`.
    """
    hdg = math.radians(runway.heading_deg)
    ux, uy = math.sin(hdg), math.cos(hdg)  # east, north

    def at(d: float) -> tuple[float, float]:
        return d * ux, d * uy

    o, roll_end, end = at(0.0), at(runway.takeoff_roll_m), at(runway.climbout_length_m)
    pieces: list[tuple[str, tuple[float, float], tuple[float, float]]] = [("the runway's start point", o, o)]
    if runway.length_m is not None:
        pieces.append((f"the runway ({runway.length_m:g} m along start.heading_deg)", o, at(runway.length_m)))
    pieces += [(f"the take-off roll ({runway.takeoff_roll_m:.0f} m)", o, roll_end),
               (f"the climb-out ({runway.climb_length_m:.0f} m at {runway.climb_angle_deg:.1f} deg to "
                f"{runway.climb_alt_m:g} m)", roll_end, end)]

    def fail(what: str, name: str, clr: float) -> None:
        where = "inside" if clr <= 0 else f"{clr:.1f} m from"
        raise rd.fail("start.runway:", f"{what} is {where} zone '{name}', expected a clearance > safety_margin_m "
                                       f"({margin_m:g} m); move the runway or change start.heading_deg / "
                                       f"start.runway.climb_angle_deg")

    check_pieces_clear(pieces, (), zones, polygons, origin_deg=(runway.lat_deg, runway.lon_deg), margin_m=margin_m,
                       earth_radius_m=earth_radius_m, fail=fail)
