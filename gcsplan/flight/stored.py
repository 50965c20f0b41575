"""The mission as the vehicle stores it, read back into the local plane for the flight model.

:func:`read_stored` turns the items of a :class:`~gcsplan.mavlink.items.MissionPackage` that
:class:`~gcsplan.mavlink.encode.MissionEncoder` wrote into what :func:`gcsplan.flight.model.simulate`
flies: the climb-out prefix, the waypoints with the acceptance radius the profile honours, and the final
loiter with its stored radius and direction.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcsplan.flight.model import FlownLoiter, FlownWaypoint
from gcsplan.mavlink.definitions import MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from gcsplan.mavlink.encode import MissionEncoder, local
from gcsplan.mavlink.items import MissionPackage
from gcsplan.settings import Autopilot


@dataclass(frozen=True, slots=True, kw_only=True)
class StoredMission:
    """What the vehicle holds, in the local plane: climb-out prefix (start, take-off end), waypoints, loiter."""

    prefix: tuple[tuple[float, float], ...]
    waypoints: tuple[FlownWaypoint, ...]
    loiter: FlownLoiter | None


def read_stored(encoder: MissionEncoder, package: MissionPackage) -> StoredMission:
    """The items of ``package`` (written by ``encoder``) as the vehicle stores and flies them."""
    result, profile = encoder.result, encoder.profile
    prefix: tuple[tuple[float, float], ...] = ()
    wps: list[FlownWaypoint] = []
    loiter: FlownLoiter | None = None
    items = package.items[1:] if profile.has_home_item else package.items
    for it in items:
        x, y = local(result, it)
        if it.command == MAV_CMD_NAV_TAKEOFF:
            s = result.problem.start
            prefix = ((s.x_m, s.y_m), (x, y))
        elif it.command == MAV_CMD_NAV_WAYPOINT:
            acc = 0.0 if profile.name == Autopilot.PX4 else float(it.param2)
            wps.append(FlownWaypoint(x_m=x, y_m=y, acceptance_m=acc))
        elif it.command == MAV_CMD_NAV_LOITER_UNLIM:
            loiter = FlownLoiter(x_m=x, y_m=y, radius_m=abs(it.param3),
                                 planned_radius_m=encoder.loiter.planned_radius_m, ccw=it.param3 < 0)
    return StoredMission(prefix=prefix, waypoints=tuple(wps), loiter=loiter)
