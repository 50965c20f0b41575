"""Does a vehicle still hold a mission package? Read its mission and fence back, change nothing, compare.

:func:`check_package` connects as :func:`~gcsplan.upload.session.upload_package` does (mavsdk, the
same URLs, autopilot detection and profile rule), downloads the mission and the fence with mavsdk's
MissionRaw (the download half of the mission protocol: it sends no item, no clear and no
set-current), and compares them with the package by the read-back rules of the upload
(:func:`~gcsplan.upload.readback.compare_readback`, :mod:`gcsplan.upload.storage`). The result,
a :class:`CheckReport`, also carries the vehicle's opaque ids and read-back hashes
(:mod:`gcsplan.upload.identity`), to be compared with those the upload printed.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass

from gcsplan.errors import UploadError
from gcsplan.mavlink.items import MissionPackage
from gcsplan.upload.identity import MissionIdentity, OpaqueIdWatch
from gcsplan.upload.native import create_mavsdk, destroy_mavsdk
from gcsplan.upload.readback import ReadbackComparison, compare_readback
from gcsplan.upload.session import (
    DEFAULT_MESSAGE_TIMEOUT_S,
    DEFAULT_RETRIES,
    DEFAULT_TIMEOUT_S,
    _autopilot_name,
    _check_arguments,
    _choose_profile,
    _download,
    _find_autopilot,
    _Link,
)
from gcsplan.upload.transfer import route_mavsdk_log, set_message_timeout

__all__ = ["STATE_READ_ONLY", "CheckReport", "check_package", "check_package_sync"]

#: the vehicle state of every error of a check
STATE_READ_ONLY = "unchanged: gcsplan check only reads the vehicle's mission and fence"
#: differences listed before "... and N more"
MAX_LISTED = 20


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckReport:
    """What :func:`check_package` found on the vehicle."""

    url: str
    vehicle_autopilot: str
    vehicle_type: str
    system_id: int
    profile: str
    note: str
    mission: ReadbackComparison
    fence: ReadbackComparison | None  # None: the fence was not compared (fence=False)
    identity: MissionIdentity
    readback_time_s: float

    @property
    def holds(self) -> bool:
        """True: the vehicle holds the package's mission (and fence, when compared) as its storage keeps them."""
        return self.mission.ok and (self.fence is None or self.fence.ok)

    def difference_lines(self) -> tuple[str, ...]:
        """The differences, one a line, worded file against vehicle (at most :data:`MAX_LISTED` per comparison).

        A count that differs is one line (``fence: FILE has 2 items, the vehicle holds 1``); then each field.
        """
        lines: list[str] = []
        for comparison in (self.mission, self.fence):
            if comparison is None or comparison.ok:
                continue
            if comparison.n_sent != comparison.n_received:
                lines.append(f"{comparison.kind}: FILE has {comparison.n_sent} items, the vehicle holds "
                             f"{comparison.n_received}")
            lines.extend(d.describe().replace(": sent ", ": FILE has ", 1) for d in comparison.differences[:MAX_LISTED])
            if len(comparison.differences) > MAX_LISTED:
                lines.append(f"... and {len(comparison.differences) - MAX_LISTED} more {comparison.kind} differences")
        return tuple(lines)


async def check_package(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
) -> CheckReport:
    """Read the vehicle's mission (and fence) on ``url`` and compare them with ``pkg``; nothing is sent to change them.

    ``fence=False`` leaves the fence out of the comparison. A vehicle fence compared with a package
    without fence items differs when the vehicle holds any.

    Raises
    ------
    UploadError
        No autopilot within ``timeout_s`` (:class:`~gcsplan.errors.VehicleNotFoundError`), a package encoded
        for another autopilot (:class:`~gcsplan.errors.ProfileMismatchError`), or a download that failed;
        ``vehicle_state`` is always :data:`STATE_READ_ONLY`.
    """
    _check_arguments(timeout_s, message_timeout_s, retries)
    route_mavsdk_log()

    from mavsdk.asyncio import ComponentType, Configuration
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    instance = create_mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        set_message_timeout(instance, message_timeout_s)
        system = await _find_autopilot(instance, url, timeout_s)
        autopilot = _autopilot_name(await system.autopilot_type())
        vehicle_type = str(getattr(await system.vehicle_type(), "name", "unknown"))
        system_id = int(await system.get_system_id())
        profile, storage, note = _choose_profile(pkg, autopilot, url)
        link = _Link(instance=instance, system=system, mission_raw=MissionRawAsync(system), url=url,
                     autopilot=autopilot, message_timeout_s=message_timeout_s, retries=retries)
        ids = OpaqueIdWatch(system)
        t0 = time.monotonic()
        got_mission, got_fence = await _download(link, fence=fence, n_items=len(pkg.items))
        readback_time_s = time.monotonic() - t0
        identity = ids.identity(got_mission, got_fence if fence else None, storage)
        return CheckReport(
            url=url,
            vehicle_autopilot=autopilot,
            vehicle_type=vehicle_type,
            system_id=system_id,
            profile=profile,
            note=note,
            mission=compare_readback(pkg.items, got_mission, storage, kind="mission"),
            fence=compare_readback(pkg.fence, got_fence, storage, kind="fence") if fence else None,
            identity=identity,
            readback_time_s=readback_time_s,
        )
    except UploadError as exc:
        exc.vehicle_state = STATE_READ_ONLY
        raise
    finally:
        destroy_mavsdk(instance)


def check_package_sync(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
) -> CheckReport:
    """Blocking wrapper around :func:`check_package` (runs its own event loop)."""
    return asyncio.run(
        check_package(pkg, url, timeout_s=timeout_s, fence=fence, message_timeout_s=message_timeout_s,
                      retries=retries)
    )
