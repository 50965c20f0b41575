"""MAVLink frame facts: which frames carry latitude/longitude, and their ``_INT`` synonyms.

The one definition used by the file readers (:mod:`gcsplan.export`), the read-back comparison
and storage model (:mod:`gcsplan.upload`) and the simulated vehicle (:mod:`gcsplan.testvehicle`).
common.xml calls each ``MAV_FRAME_*_INT`` a "synonymous replacement" of the frame without the
suffix; ArduPilot reports the frame without it (observed on ArduPlane SITL: 6 -> 3, 5 -> 0, 11 -> 10).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

from gcsplan.mavlink import definitions as _mavlink
from gcsplan.units import deg_to_deg_e7

__all__ = ["FRAME_WITHOUT_INT", "GLOBAL_FRAMES", "frame_without_int", "item_xy"]

#: ``MAV_FRAME_*_INT`` -> the same frame without ``_INT``.
FRAME_WITHOUT_INT: Mapping[int, int] = MappingProxyType(
    {
        _mavlink.MAV_FRAME_GLOBAL_INT: _mavlink.MAV_FRAME_GLOBAL,
        _mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: _mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        _mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: _mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    }
)

#: Frames whose x/y are latitude/longitude (degE7 in MISSION_ITEM_INT) and z an altitude.
GLOBAL_FRAMES: frozenset[int] = frozenset(FRAME_WITHOUT_INT) | frozenset(FRAME_WITHOUT_INT.values())


def frame_without_int(frame: int) -> int:
    """The frame without its ``_INT`` suffix (any other frame unchanged).

    >>> frame_without_int(6), frame_without_int(3), frame_without_int(2)
    (3, 3, 2)
    """
    return int(FRAME_WITHOUT_INT.get(frame, frame))


def item_xy(frame: int, lat: float, lon: float) -> tuple[int, int]:
    """MISSION_ITEM_INT x/y from a file's latitude/longitude columns.

    Degrees become degE7 in a global frame; in any other frame the values are kept as integers
    (0 when not finite).

    >>> item_xy(3, 47.3977419, 8.5455938), item_xy(2, 5.0, float("nan"))
    ((473977419, 85455938), (5, 0))
    """
    if frame in GLOBAL_FRAMES:
        return deg_to_deg_e7(lat), deg_to_deg_e7(lon)
    return (int(lat) if math.isfinite(lat) else 0), (int(lon) if math.isfinite(lon) else 0)
