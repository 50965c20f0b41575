"""MAVLink-shaped mission data shared by the exporters and the uploader.

A :class:`RawItem` is exactly a MISSION_ITEM_INT: ``x``/``y`` are latitude/longitude in degrees
× 1e7 as integers, ``z`` is the altitude in metres in ``frame``. A :class:`MissionPackage` is what
gets written to files and sent to a vehicle: the mission items (for ArduPilot item 0 is home),
the fence items (mission_type 1) and the autopilot profile they were encoded for.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gcsplan.settings import Autopilot
from gcsplan.units import deg_e7_to_deg

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2

#: the profile names as text, in :class:`~gcsplan.settings.Autopilot` order
PROFILES: tuple[str, ...] = tuple(a.value for a in Autopilot)


@dataclass(frozen=True, slots=True, kw_only=True)
class RawItem:
    """One MISSION_ITEM_INT (see MAVLink common.xml)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (from the degE7 integer)."""
        return deg_e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (from the degE7 integer)."""
        return deg_e7_to_deg(self.y)


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionPackage:
    """Mission and fence items encoded for one autopilot profile.

    ``home_lat_deg``/``home_lon_deg``/``home_alt_m`` is the planned home (AMSL altitude);
    ``cruise_speed_m_s`` goes into the .plan file. ``warnings`` carries encoding notes
    (clamped or rounded radii) for the user.
    """

    profile: str
    items: tuple[RawItem, ...]
    fence: tuple[RawItem, ...] = ()
    home_lat_deg: float = 0.0
    home_lon_deg: float = 0.0
    home_alt_m: float = 0.0
    cruise_speed_m_s: float = 0.0
    name: str = "mission"
    warnings: tuple[str, ...] = field(default=())
    #: rally points (mission_type RALLY, MAV_CMD_NAV_RALLY_POINT; issue 19): uploaded and read back with the rest
    rally: tuple[RawItem, ...] = ()
