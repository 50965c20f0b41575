"""Airspace floors and ceilings (OpenAir ``AL``/``AH``) as ranges of possible altitude above mean sea level.

A limit is turned into the interval of altitudes (metres AMSL) it can mean, so that a zone is left out
only when the mission altitude is *certainly* outside its band:

- ``nnn ft|m [MSL|AMSL|ALT]`` (no unit means feet, as OpenAir files write it): exactly that altitude.
- ``SFC``/``GND`` and ``nnn ft|m AGL|SFC|GND|ASFC|AAL``: the ground under the zone plus that height.
  Ground elevation is not known here unless the caller gives it; by default it is anything from
  :data:`GROUND_MIN_M` (Dead Sea shore) to :data:`GROUND_MAX_M` (Everest).
- ``FL nnn`` (and ``nnn ft STD``): pressure altitude nnn × 100 ft, whose height above sea level depends on the day's
  pressure and temperature; it is taken as ±(:data:`FL_PRESSURE_SPREAD_M` +
  :data:`FL_TEMPERATURE_SPREAD` × height) around the standard-atmosphere value.
- ``UNL``/``UNLIM``/``UNLIMITED``/``UNLTD``: no ceiling.

>>> lim = parse_limit("FL 65", ground_m=(0.0, 0.0))
>>> round(lim.nominal_m, 1), round(lim.low_m), round(lim.high_m)
(1981.2, 1533, 2429)
>>> parse_limit("2500 ft AGL", ground_m=(400.0, 400.0)).low_m
1162.0
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

FT_M = 0.3048
GROUND_MIN_M = -430.0
GROUND_MAX_M = 8849.0
FL_PRESSURE_SPREAD_M = 250.0
FL_TEMPERATURE_SPREAD = 0.10

_GROUND_WORDS = ("SFC", "GND", "AGL", "ASFC", "AAL")
_UNLIMITED = ("UNL", "UNLIM", "UNLIMITED", "UNLTD")
_NUMBER = re.compile(
    r"^(?P<value>\d+(?:\.\d+)?)\s*(?P<unit>FT|F|M|MTR|METERS?|METRES?)?\s*(?P<ref>MSL|AMSL|ALT|AGL|SFC|GND|ASFC|AAL|STD)?$")
_FLIGHT_LEVEL = re.compile(r"^FL\s*(?P<level>\d+(?:\.\d+)?)$")


@dataclass(frozen=True, slots=True, kw_only=True)
class AltitudeLimit:
    """A floor or ceiling: its text, the altitude it nominally means and the range it may mean (m AMSL)."""

    text: str
    nominal_m: float
    low_m: float
    high_m: float

    def describe(self) -> str:
        """``"FL 65 (1533..2429 m AMSL)"``, ``"1500 ft MSL (457 m AMSL)"`` or ``"UNL"``."""
        if math.isinf(self.nominal_m):
            return self.text
        if self.low_m == self.high_m:
            return f"{self.text} ({self.nominal_m:.0f} m AMSL)"
        return f"{self.text} ({self.low_m:.0f}..{self.high_m:.0f} m AMSL)"


def parse_limit(text: str, *, ground_m: tuple[float, float]) -> AltitudeLimit | None:
    """The :class:`AltitudeLimit` of an OpenAir limit text, or None when it cannot be read.

    Parameters
    ----------
    text : str
        The value of an ``AL`` or ``AH`` record, e.g. ``"FL 95"``, ``"4500ft MSL"``, ``"SFC"``.
    ground_m : tuple of float
        The lowest and highest ground elevation (m AMSL) the zone may stand on.
    """
    t = " ".join(text.upper().split())
    g_lo, g_hi = ground_m
    if t in _UNLIMITED:
        return AltitudeLimit(text=text.strip(), nominal_m=math.inf, low_m=math.inf, high_m=math.inf)
    if t in ("SFC", "GND", "0"):
        return AltitudeLimit(text=text.strip(), nominal_m=g_lo, low_m=g_lo, high_m=g_hi)
    m = _FLIGHT_LEVEL.match(t)
    if m:
        return _pressure(text, float(m.group("level")) * 100.0 * FT_M)
    m = _NUMBER.match(t)
    if m:
        unit = m.group("unit") or "FT"
        h = float(m.group("value")) * (FT_M if unit in ("FT", "F") else 1.0)
        ref = m.group("ref") or "MSL"
        if ref == "STD":
            return _pressure(text, h)
        if ref in _GROUND_WORDS:
            return AltitudeLimit(text=text.strip(), nominal_m=h + g_lo, low_m=h + g_lo, high_m=h + g_hi)
        return AltitudeLimit(text=text.strip(), nominal_m=h, low_m=h, high_m=h)
    return None


def _pressure(text: str, h: float) -> AltitudeLimit:
    """A pressure altitude ``h`` (standard atmosphere, m) as the range of altitudes AMSL it may be."""
    spread = FL_PRESSURE_SPREAD_M + FL_TEMPERATURE_SPREAD * h
    return AltitudeLimit(text=text.strip(), nominal_m=h, low_m=h - spread, high_m=h + spread)


def band_excludes(floor: AltitudeLimit, ceiling: AltitudeLimit, altitude_m: tuple[float, float]) -> bool:
    """True when the altitudes ``altitude_m`` (low, high; m AMSL) lie certainly below the floor or above the
    ceiling; a mission altitude on a limit counts as inside the band."""
    lo, hi = altitude_m
    return hi < floor.low_m or lo > ceiling.high_m
