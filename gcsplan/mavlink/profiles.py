"""Autopilot profiles: how one mission is encoded for ArduPilot, PX4 or a generic MAVLink vehicle.

A profile owns what differs between autopilots (docs/export.md, Profiles):

=====================  ==========================  ==========================  =========================
                       ``ardupilot``               ``px4``                     ``generic``
=====================  ==========================  ==========================  =========================
home                   item 0 = home placeholder   no home item                no home item
                       (NAV_WAYPOINT, frame 0,
                       AMSL); the vehicle
                       overwrites it
frames                 3 GLOBAL_RELATIVE_ALT with  same                        same
                       degE7 integers
item limit             655 incl. home (SITL        500 (NuttX boards)          none known
                       default storage)
NAV_WAYPOINT p2        acceptance = turn           0 (fixed-wing PX4 uses      anticipation hint (m)
                       anticipation hint, whole    NAV_ACC_RAD / the NPFG
                       metres 1..255 (else 0: the  switch distance, not p2)
                       vehicle's WP_RADIUS rule)
NAV_WAYPOINT p3        0 (stored as a pass-by      0 (ignored by PX4)          signed pass radius of the
                       *distance* 0..255; a                                    arc (+ CW, - CCW), as the
                       negative value comes back                               MAVLink spec defines it
                       as 255)
NAV_WAYPOINT p4        0 (comes back 0)            NaN (keep yaw mode)         NaN
final loiter           LOITER_UNLIM, p3 = signed   LOITER_UNLIM, p3 = signed   LOITER_UNLIM, p3 signed
                       radius; whole metres to     radius (float)              radius (float)
                       255 m, multiples of 10 m
                       above, at most 65 530 m
                       (16-bit storage)
takeoff (optional)     NAV_TAKEOFF p1 = pitch      NAV_TAKEOFF p1 = pitch      NAV_TAKEOFF p1 = pitch
                       p4 = 0 (ArduPlane holds     p4 = NaN (runway take-off,  p4 = NaN; a runway start:
                       the heading it rolls on)    RWTO_TKOFF 1, holds the     the runway heading (the
                                                   line from launch to the     spec's yaw, deg)
                                                   item)
=====================  ==========================  ==========================  =========================

The take-off item is at the end of the climb-out (the plan's start) on the start heading's line; a runway start
(``start.runway``, :mod:`gcsplan.mission.runway`) puts it where the roll and the climb end.

Radii are never sent as values the vehicle would silently change: the loiter radius is rounded
*up* to the next value the profile stores exactly (so it stays >= the minimum turn radius and the
circle is placed tangent with the radius actually stored) and clamped only when it exceeds the
storage, with a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcsplan.errors import ExportError
from gcsplan.mavlink.definitions import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_GENERIC,
    MAV_AUTOPILOT_PX4,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
)
from gcsplan.planner.state_space import Pose2
from gcsplan.settings import Autopilot
from gcsplan.waypoints.legs import FlatMap

#: ArduPlane stores NAV_WAYPOINT param2/param3 in one byte each
ARDUPILOT_BYTE_MAX_M = 255
#: ArduPlane stores LOITER_UNLIM's radius in 16 bits; above 255 m only multiples of 10 m survive
ARDUPILOT_LOITER_MAX_M = 65530
ARDUPILOT_LOITER_STEP_ABOVE_BYTE_M = 10


@dataclass(frozen=True, slots=True, kw_only=True)
class EncodedRadius:
    """A loiter radius as a profile can store it.

    ``param`` is the signed value sent (+ clockwise, - counter-clockwise), ``radius_m`` its
    magnitude (what the vehicle flies), ``rounded``/``clamped`` say whether it differs from the
    requested radius, ``warning`` explains that.
    """

    param: float
    radius_m: float
    requested_m: float
    rounded: bool
    clamped: bool
    warning: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class FinalLoiter:
    """The loiter that ends the mission: centre (local plane), radii and direction."""

    x_m: float
    y_m: float
    planned_radius_m: float
    encoded: EncodedRadius
    ccw: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class AutopilotProfile:
    """Encoding rules of one autopilot family (see the module docstring)."""

    name: Autopilot
    firmware_type: int
    has_home_item: bool
    max_items: int
    waypoint_frame: int
    hint_limit_m: float
    flat_map: FlatMap
    description: str

    # ---------------------------------------------------------------- NAV_WAYPOINT parameters

    def waypoint_params(self, *, anticipation_m: float, pass_radius_m: float, acceptance_m: float | None
                        ) -> tuple[float, float, float, float]:
        """(p1, p2, p3, p4) of a NAV_WAYPOINT.

        ``acceptance_m`` (from the mission file) overrides the anticipation hint when given.
        """
        if self.name == Autopilot.ARDUPILOT:
            want = anticipation_m if acceptance_m is None else acceptance_m
            return 0.0, float(self.ardupilot_acceptance(want)), 0.0, 0.0
        if self.name == Autopilot.PX4:
            return 0.0, 0.0, 0.0, math.nan
        want = anticipation_m if acceptance_m is None else acceptance_m
        return 0.0, round(max(0.0, want), 2), round(pass_radius_m, 2), math.nan

    @staticmethod
    def ardupilot_acceptance(distance_m: float) -> int:
        """ArduPlane param2: whole metres 1..255, or 0 (vehicle WP_RADIUS rule) when it does not fit.

        >>> [AutopilotProfile.ardupilot_acceptance(d) for d in (0.0, 0.4, 87.6, 255.9, 300.0)]
        [0, 1, 87, 255, 0]
        """
        if not distance_m > 0:
            return 0
        if distance_m >= ARDUPILOT_BYTE_MAX_M + 1:
            return 0
        return max(1, min(ARDUPILOT_BYTE_MAX_M, math.floor(distance_m)))

    def takeoff_params(self, *, pitch_deg: float, runway_heading_deg: float | None = None
                       ) -> tuple[float, float, float, float]:
        """(p1, p2, p3, p4) of NAV_TAKEOFF: p1 the least pitch; p4 the yaw (``runway_heading_deg`` of a runway
        start for the generic profile, which the MAVLink spec defines as the yaw to hold; ArduPlane stores 0 and
        holds the heading it rolls on; PX4's runway take-off holds the line from the launch point to the item).

        >>> get_profile("generic").takeoff_params(pitch_deg=15.0, runway_heading_deg=90.0)
        (15.0, 0.0, 0.0, 90.0)
        >>> get_profile("ardupilot").takeoff_params(pitch_deg=12.0, runway_heading_deg=90.0)
        (12.0, 0.0, 0.0, 0.0)
        """
        if self.name == Autopilot.ARDUPILOT:
            return float(pitch_deg), 0.0, 0.0, 0.0
        if self.name == Autopilot.GENERIC and runway_heading_deg is not None:
            return float(pitch_deg), 0.0, 0.0, float(runway_heading_deg)
        return float(pitch_deg), 0.0, 0.0, math.nan

    # ---------------------------------------------------------------- loiter radius

    def encode_loiter_radius(self, radius_m: float, *, ccw: bool) -> EncodedRadius:
        """The stored radius nearest above ``radius_m`` (clamped to the storage, with a warning).

        >>> p = get_profile("ardupilot")
        >>> [p.encode_loiter_radius(r, ccw=False).radius_m for r in (150.0, 150.2, 256.0, 90000.0)]
        [150.0, 151.0, 260.0, 65530.0]
        >>> get_profile("ardupilot").encode_loiter_radius(150.0, ccw=True).param
        -150.0
        """
        if not (math.isfinite(radius_m) and radius_m > 0):
            raise ExportError(f"loiter radius must be > 0, got {radius_m}")
        sign = -1.0 if ccw else 1.0
        if self.name != Autopilot.ARDUPILOT:
            stored = math.ceil(round(radius_m * 100.0, 6)) / 100.0
            rounded = abs(stored - radius_m) > 1e-9
            return EncodedRadius(param=sign * stored, radius_m=stored, requested_m=radius_m,
                                 rounded=rounded, clamped=False)
        if radius_m <= ARDUPILOT_BYTE_MAX_M:
            stored = float(math.ceil(round(radius_m, 9)))
        else:
            step = ARDUPILOT_LOITER_STEP_ABOVE_BYTE_M
            stored = float(step * math.ceil(round(radius_m / step, 9)))
        clamped = stored > ARDUPILOT_LOITER_MAX_M
        if clamped:
            stored = float(ARDUPILOT_LOITER_MAX_M)
        rounded = not clamped and abs(stored - radius_m) > 1e-9
        warning = ""
        if clamped:
            warning = (
                f"ArduPilot: final loiter radius {radius_m:.0f} m exceeds the {ARDUPILOT_LOITER_MAX_M} m "
                f"LOITER_UNLIM storage; sent {stored:.0f} m (the vehicle circles the planned centre at "
                f"that radius or at its own minimum turn radius, inside the planned circle)"
            )
        elif rounded:
            why = "whole metres" if radius_m <= ARDUPILOT_BYTE_MAX_M else "multiples of 10 m above 255 m"
            warning = (
                f"ArduPilot: final loiter radius {radius_m:.2f} m rounded up to {stored:.0f} m "
                f"(ArduPilot stores {why}); the circle is placed tangent at the goal with {stored:.0f} m"
            )
        return EncodedRadius(param=sign * stored, radius_m=stored, requested_m=radius_m, rounded=rounded,
                             clamped=clamped, warning=warning)

    def final_loiter(self, goal: Pose2, *, radius_m: float, ccw: bool) -> FinalLoiter:
        """The loiter at the goal, tangent to the final heading, turning ``ccw`` (or clockwise).

        The centre is ``radius`` to the left (counter-clockwise) or right of the goal, where
        ``radius`` is the stored radius when it could be stored (it is >= the requested one), else
        the requested radius (a clamped radius is a vehicle limit, not a plan).
        """
        enc = self.encode_loiter_radius(radius_m, ccw=ccw)
        r = radius_m if enc.clamped else enc.radius_m
        side = 1.0 if ccw else -1.0
        x = goal.x_m - side * r * math.sin(goal.yaw_rad)
        y = goal.y_m + side * r * math.cos(goal.yaw_rad)
        return FinalLoiter(x_m=x, y_m=y, planned_radius_m=r, encoded=enc, ccw=ccw)


PROFILES: dict[Autopilot, AutopilotProfile] = {
    Autopilot.ARDUPILOT: AutopilotProfile(
        name=Autopilot.ARDUPILOT, firmware_type=MAV_AUTOPILOT_ARDUPILOTMEGA, has_home_item=True, max_items=655,
        waypoint_frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, hint_limit_m=float(ARDUPILOT_BYTE_MAX_M),
        flat_map=FlatMap.ARDUPILOT, description="ArduPlane (item 0 = home, 655 items incl. home)",
    ),
    Autopilot.PX4: AutopilotProfile(
        name=Autopilot.PX4, firmware_type=MAV_AUTOPILOT_PX4, has_home_item=False, max_items=500,
        waypoint_frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, hint_limit_m=0.0, flat_map=FlatMap.PLANE,
        description="PX4 fixed wing (no home item, 500 items)",
    ),
    Autopilot.GENERIC: AutopilotProfile(
        name=Autopilot.GENERIC, firmware_type=MAV_AUTOPILOT_GENERIC, has_home_item=False, max_items=0,
        waypoint_frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, hint_limit_m=math.inf, flat_map=FlatMap.ARDUPILOT,
        description="MAVLink spec semantics (signed pass radius, acceptance radius honoured)",
    ),
}


def get_profile(name: Autopilot | str) -> AutopilotProfile:
    """The profile called ``name`` (an :class:`~gcsplan.settings.Autopilot` or its text).

    Raises
    ------
    ExportError
        For an unknown name.
    """
    try:
        return PROFILES[Autopilot(name)]
    except (KeyError, ValueError):
        raise ExportError(f"unknown autopilot profile {name!r}; expected one of {', '.join(PROFILES)}") from None
