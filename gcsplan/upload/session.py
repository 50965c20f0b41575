"""Upload a :class:`~gcsplan.mavlink.items.MissionPackage` to an autopilot with mavsdk 4.x and prove it.

The package that talks to mavsdk (the native ``mavsdk.asyncio`` binding). One call,
:func:`upload_package`, does the whole job:

1. connect as a ground station and wait for an autopilot (``timeout_s``);
2. detect ArduPilot / PX4 / generic from its heartbeat and check it against the package's
   profile (a generic vehicle, as every MAVSDK-based one is, gets the package's profile);
3. upload the mission with progress, then the fence items (mission_type FENCE);
4. download both back and compare them item by item with the tolerances the vehicle's
   storage implies (:func:`~gcsplan.upload.readback.compare_readback`);
5. return an :class:`~gcsplan.upload.report.UploadReport`, or raise an
   :class:`~gcsplan.errors.UploadError` whose ``vehicle_state`` says what the vehicle's mission
   is now. Success is never reported unless the read-back matched.

Slow links: the per-message timeout and the retries are :mod:`gcsplan.upload.transfer`'s.
Mission files (``.plan``, ``.waypoints``) are read by :mod:`gcsplan.export.readers`; this package
only takes a MissionPackage.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from gcsplan.errors import ProfileMismatchError, ReadbackMismatchError, UploadError, VehicleNotFoundError
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, PROFILES, MissionPackage, RawItem
from gcsplan.settings import Autopilot
from gcsplan.upload.identity import OpaqueIdWatch
from gcsplan.upload.native import create_mavsdk, destroy_mavsdk
from gcsplan.upload.readback import ReadbackComparison, compare_readback
from gcsplan.upload.report import STATE_MISMATCH, STATE_UNCHANGED, UploadReport
from gcsplan.upload.transfer import (
    from_mavsdk,
    retrying,
    route_mavsdk_log,
    set_message_timeout,
    to_mavsdk,
    transfer_error,
)

if TYPE_CHECKING:
    from gcsplan.asflown.vehicle_record import VehicleRecord

__all__ = [
    "DEFAULT_MESSAGE_TIMEOUT_S",
    "DEFAULT_RETRIES",
    "DEFAULT_TIMEOUT_S",
    "UploadReport",
    "route_mavsdk_log",
    "upload_package",
    "upload_package_sync",
]

_LOG = logging.getLogger("gcsplan.upload")

#: Seconds to wait for an autopilot's heartbeat.
DEFAULT_TIMEOUT_S = 10.0
#: Per-message timeout of mavsdk's mission transfer. mavsdk gives up a transfer after five
#: of these without an answer. 1.5 s is MAVLink's recommended default protocol timeout; a
#: 57600-baud SiK radio that is also streaming telemetry has round trips of a few hundred
#: milliseconds and ArduPilot re-requests a lost item only every second, so 0.5 s (mavsdk's
#: default) gives up after ~2.5 s, i.e. after two lost packets in a row.
DEFAULT_MESSAGE_TIMEOUT_S = 1.5
#: Whole-transfer repeats after a TIMEOUT (so up to three attempts).
DEFAULT_RETRIES = 2


def _check_package(pkg: MissionPackage) -> None:
    """Reject a package mavsdk would refuse before sending anything, with a clear message."""

    def fail(why: str) -> None:
        raise UploadError(f"mission package {pkg.name!r} cannot be uploaded: {why}", STATE_UNCHANGED)

    if pkg.profile not in PROFILES:
        fail(f"profile must be one of {', '.join(PROFILES)}, got {pkg.profile!r}")
    if not pkg.items:
        fail("it has no mission items")
    for kind, items, mtype in (("mission", pkg.items, MISSION_TYPE_MISSION), ("fence", pkg.fence, MISSION_TYPE_FENCE)):
        for index, item in enumerate(items):
            if item.seq != index:
                fail(f"{kind} item {index} has seq {item.seq}; seq must run 0..{len(items) - 1}")
            if item.mission_type != mtype:
                fail(f"{kind} item {index} has mission_type {item.mission_type}, expected {mtype}")
            if not isinstance(item.x, int) or not isinstance(item.y, int):
                fail(f"{kind} item {index}: x/y must be integers (degrees × 1e7)")
    currents = sum(1 for item in pkg.items if item.current)
    if currents != 1:
        fail(f"exactly one mission item must have current=1, found {currents}")


def _autopilot_name(value: Any) -> str:
    name = str(getattr(value, "name", value)).lower()
    try:
        return Autopilot(name)
    except ValueError:
        return "unknown"


def _choose_profile(pkg: MissionPackage, autopilot: str, url: str) -> tuple[str, str, str]:
    """(profile, storage, note): an ArduPilot or PX4 vehicle must match the package's profile."""
    if autopilot in (Autopilot.ARDUPILOT, Autopilot.PX4):
        if pkg.profile != autopilot:
            raise ProfileMismatchError(
                f"{pkg.name!r} was encoded for the {pkg.profile} profile but the vehicle on {url} is "
                f"{'an ArduPilot' if autopilot == Autopilot.ARDUPILOT else 'a PX4'} autopilot; plan it again "
                f"with --autopilot {autopilot}",
                "unchanged: nothing was sent; the vehicle's mission is unchanged",
            )
        return autopilot, autopilot, ""
    note = (
        f"vehicle announces a {autopilot} autopilot (as MAVSDK-based vehicles do); "
        f"using the file's profile '{pkg.profile}' and comparing exactly"
    )
    return pkg.profile, Autopilot.GENERIC, note


@dataclass(slots=True, kw_only=True)
class _Link:
    """One connected vehicle: runs transfers with the timeout and retries, words their failures."""

    instance: Any
    system: Any
    mission_raw: Any
    url: str
    autopilot: str
    message_timeout_s: float
    retries: int
    warnings: list[str] = field(default_factory=list)

    def _note_retry(self, what: str, attempt: int, result: str) -> None:
        self.warnings.append(f"{what} attempt {attempt} ended with {result}; repeated")

    async def run(self, what: str, operation: Callable[[], Any]) -> tuple[Any, int]:
        """Run a transfer (a coroutine factory) with the per-message timeout, retrying TIMEOUTs."""

        async def attempt() -> Any:
            set_message_timeout(self.instance, self.message_timeout_s)
            return await operation()

        return await retrying(what, attempt, system=self.system, retries=self.retries, on_retry=self._note_retry)

    async def error(self, exc: Any, *, what: str, n_items: int, upload: bool) -> UploadError:
        """The gcsplan error for a transfer that failed with ``exc``."""
        try:
            connected = bool(await self.system.is_connected())
        except Exception:  # only used to word the message
            connected = False
        return transfer_error(
            exc,
            what=what,
            url=self.url,
            attempts=self.retries + 1,
            message_timeout_s=self.message_timeout_s,
            autopilot=self.autopilot,
            n_items=n_items,
            connected=connected,
            upload=upload,
        )


async def _upload_mission(link: _Link, items: Sequence[RawItem], progress: Callable[[int, int], None] | None) -> int:
    """Upload the mission items with progress; return the number of attempts it took."""
    from mavsdk.asyncio.plugins.mission_raw import MissionPlan, MissionRawError, MissionRawResult

    n_items = len(items)
    mission_items = to_mavsdk(items)
    last_done = -1

    async def do_upload() -> None:
        nonlocal last_done
        last_done = -1
        async for result, data in link.mission_raw.upload_mission_with_progress(MissionPlan(mission_items)):
            value = getattr(data, "progress", None)
            if result == MissionRawResult.SUCCESS:
                done = n_items
            elif value is not None and math.isfinite(value):
                done = min(n_items, max(0, round(value * (n_items + 1))))
            else:
                continue
            if progress is not None and done != last_done:
                progress(done, n_items)
            last_done = done

    try:
        _, attempts = await link.run("mission upload", do_upload)
    except MissionRawError as exc:
        raise await link.error(exc, what="mission upload", n_items=n_items, upload=True) from exc
    return int(attempts)


async def _upload_fence(link: _Link, items: Sequence[RawItem]) -> None:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    fence_mavsdk = to_mavsdk(items)

    async def do_fence() -> None:
        await link.mission_raw.upload_geofence(fence_mavsdk)

    try:
        await link.run("fence upload", do_fence)
    except MissionRawError as exc:
        err = await link.error(exc, what="fence upload", n_items=len(items), upload=True)
        err.vehicle_state = (
            "mission uploaded but the fence upload failed: the vehicle's fence is undefined — "
            "upload again before flight"
        )
        raise err from exc


async def _download(link: _Link, *, fence: bool, n_items: int) -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    """Read the mission (and the fence when one was sent) back."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    try:
        downloaded, _ = await link.run("mission download", link.mission_raw.download_mission)
        got_mission = from_mavsdk(downloaded)
        got_fence: tuple[RawItem, ...] = ()
        if fence:
            downloaded_fence, _ = await link.run("fence download", link.mission_raw.download_geofence)
            got_fence = from_mavsdk(downloaded_fence)
    except MissionRawError as exc:
        raise await link.error(exc, what="read-back", n_items=n_items, upload=False) from exc
    return got_mission, got_fence


def _verify(comparisons: Sequence[ReadbackComparison | None], url: str) -> None:
    """Raise ReadbackMismatchError naming the first differences unless every comparison matched."""
    bad = [c for c in comparisons if c is not None and not c.ok]
    if not bad:
        return
    details = []
    for comparison in bad:
        details.append(comparison.summary())
        details.extend(d.describe() for d in comparison.differences[:5])
        if len(comparison.differences) > 5:
            details.append(f"... and {len(comparison.differences) - 5} more differences")
    raise ReadbackMismatchError(
        f"read-back from {url} differs from what was sent:\n  " + "\n  ".join(details),
        STATE_MISMATCH,
    )


def _fence_note(pkg: MissionPackage, fence: bool) -> str:
    if not fence:
        return "skipped (--no-fence); the vehicle's fence was not changed"
    if not pkg.fence:
        return "the package has no fence items; the vehicle's fence was not changed"
    return ""


def _check_arguments(timeout_s: float, message_timeout_s: float, retries: int) -> None:
    if not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
    if not message_timeout_s > 0:
        raise ValueError(f"message_timeout_s must be > 0, got {message_timeout_s}")
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")


async def _find_autopilot(instance: Any, url: str, timeout_s: float) -> Any:
    from mavsdk.asyncio.exceptions import MavsdkConnectionError

    try:
        await instance.add_any_connection(url)
    except MavsdkConnectionError as exc:
        raise UploadError(f"cannot open connection {url!r}: {exc}", STATE_UNCHANGED) from exc
    started = time.monotonic()
    system = await instance.first_autopilot(timeout_s=timeout_s)
    if system is None:
        raise VehicleNotFoundError(
            f"no autopilot answered on {url} within {timeout_s:g} s; check the URL, the link "
            "and that the vehicle is powered",
            STATE_UNCHANGED,
        )
    _LOG.info("autopilot found after %.2f s", time.monotonic() - started)
    return system


# ---- pre-upload hook: the vehicle the mission was built for (gcsplan.upload.vehicle_check; issue 20 part 3) ----
async def _pre_upload_vehicle_check(system: Any, pkg: MissionPackage, vehicle: VehicleRecord | None,
                                    url: str) -> list[str]:
    """Notes for the report; raises VehicleTuningError (nothing sent) when the vehicle's tuning is unsafe."""
    if vehicle is None:
        return []
    from gcsplan.upload.vehicle_check import check_vehicle

    return await check_vehicle(system, pkg, vehicle, url)
# ---- end of the pre-upload hook ----


async def upload_package(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    progress: Callable[[int, int], None] | None = None,
    vehicle: VehicleRecord | None = None,
) -> UploadReport:
    """Upload a mission (and its fence), read both back and verify them.

    Parameters
    ----------
    pkg : MissionPackage
        Mission and fence items encoded for one profile (``ardupilot``: item 0 is home).
    url : str
        mavsdk connection URL of the ground station end: ``udpin://0.0.0.0:14550``,
        ``udpout://127.0.0.1:14540``, ``tcpout://127.0.0.1:5760``, ``serial:///dev/ttyACM0:57600``.
    timeout_s : float
        Seconds to wait for an autopilot heartbeat, > 0.
    fence : bool
        Upload ``pkg.fence`` as mission_type FENCE; False leaves the vehicle's fence alone.
    message_timeout_s : float
        mavsdk's per-message transfer timeout in seconds, > 0 (mavsdk's own default is 0.5).
    retries : int
        How often a transfer that timed out is repeated while the vehicle is still there, ≥ 0.
    progress : callable, optional
        ``progress(items_done, items_total)`` during the mission upload.
    vehicle : VehicleRecord, optional
        The vehicle the mission was built for: its parameters are read from the vehicle first and, when
        they differ, the mission is checked again with them (:func:`_pre_upload_vehicle_check`).

    Returns
    -------
    UploadReport
        Only when the read-back matched.

    Raises
    ------
    VehicleNotFoundError
        No autopilot within ``timeout_s`` (the vehicle's mission is unchanged).
    ProfileMismatchError
        The package was encoded for another autopilot (nothing was sent).
    VehicleTuningError
        The vehicle's parameters would fly the mission into the margin (nothing was sent).
    VehicleRejectedError
        The vehicle refused the upload (too many items, unsupported frame or command, ...).
    LinkLostError
        The link dropped or timed out during a transfer (the mission is undefined).
    ReadbackMismatchError
        The vehicle holds something else than what was sent.
    UploadError
        Any other failure; ``vehicle_state`` always says what the vehicle holds now.
    """
    _check_arguments(timeout_s, message_timeout_s, retries)
    _check_package(pkg)
    route_mavsdk_log()

    from mavsdk.asyncio import ComponentType, Configuration
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    instance = create_mavsdk(config)
    warnings: list[str] = list(pkg.warnings)
    try:
        if not set_message_timeout(instance, message_timeout_s):
            warnings.append("could not set mavsdk's per-message timeout; its 0.5 s default applies")
        system = await _find_autopilot(instance, url, timeout_s)
        autopilot = _autopilot_name(await system.autopilot_type())
        vehicle_type = str(getattr(await system.vehicle_type(), "name", "unknown"))
        system_id = int(await system.get_system_id())
        profile, storage, note = _choose_profile(pkg, autopilot, url)
        link = _Link(
            instance=instance,
            system=system,
            mission_raw=MissionRawAsync(system),
            url=url,
            autopilot=autopilot,
            message_timeout_s=message_timeout_s,
            retries=retries,
            warnings=warnings,
        )

        warnings += await _pre_upload_vehicle_check(system, pkg, vehicle, url)
        ids = OpaqueIdWatch(system)  # the opaque ids the vehicle gives the new plans (gcsplan.upload.identity)
        t0 = time.monotonic()
        mission_attempts = await _upload_mission(link, pkg.items, progress)
        fence_items = pkg.fence if fence else ()
        if fence_items:
            await _upload_fence(link, fence_items)
        if pkg.rally:  # issue 19: rally points (gcsplan.upload.rally)
            from gcsplan.upload.rally import download_rally, upload_rally

            await upload_rally(link, pkg.rally)
        upload_time_s = time.monotonic() - t0

        t1 = time.monotonic()
        got_mission, got_fence = await _download(link, fence=bool(fence_items), n_items=len(pkg.items))
        readback_time_s = time.monotonic() - t1

        mission_cmp = compare_readback(pkg.items, got_mission, storage, kind="mission")
        fence_cmp = compare_readback(fence_items, got_fence, storage, kind="fence") if fence_items else None
        if fence_cmp is not None and not fence_cmp.ok and autopilot == Autopilot.ARDUPILOT:
            # ArduPlane (4.7) sometimes stores no fence after ACKing one shorter than the fence it held; once more
            warnings.append(f"the vehicle accepted the fence but then held {fence_cmp.n_received} of its "
                            f"{len(fence_items)} items (ArduPlane loses a fence that is shorter than the one it "
                            "replaced); sent it again")
            await _upload_fence(link, fence_items)
            got_mission, got_fence = await _download(link, fence=True, n_items=len(pkg.items))
            mission_cmp = compare_readback(pkg.items, got_mission, storage, kind="mission")
            fence_cmp = compare_readback(fence_items, got_fence, storage, kind="fence")
        rally_cmp = (compare_readback(pkg.rally, await download_rally(link, len(pkg.rally)), storage, kind="rally")
                     if pkg.rally else None)
        _verify((mission_cmp, fence_cmp, rally_cmp), url)
        identity = ids.identity(got_mission, got_fence if fence_items else None, storage)
        return UploadReport(
            url=url,
            vehicle_autopilot=autopilot,
            vehicle_type=vehicle_type,
            system_id=system_id,
            profile=profile,
            note=note,
            n_mission_items=len(pkg.items),
            n_fence_items=len(fence_items),
            fence_note=_fence_note(pkg, fence),
            mission_attempts=mission_attempts,
            message_timeout_s=message_timeout_s,
            upload_time_s=upload_time_s,
            readback_time_s=readback_time_s,
            mission_readback=mission_cmp,
            fence_readback=fence_cmp,
            rally_readback=rally_cmp,
            warnings=tuple(warnings),
            identity=identity,
        )
    finally:
        destroy_mavsdk(instance)


def upload_package_sync(
    pkg: MissionPackage,
    url: str,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    fence: bool = True,
    message_timeout_s: float = DEFAULT_MESSAGE_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    progress: Callable[[int, int], None] | None = None,
    vehicle: VehicleRecord | None = None,
) -> UploadReport:
    """Blocking wrapper around :func:`upload_package` (runs its own event loop).

    Must not be called from a running event loop; ``await upload_package(...)`` there.
    """
    return asyncio.run(
        upload_package(
            pkg,
            url,
            timeout_s=timeout_s,
            fence=fence,
            message_timeout_s=message_timeout_s,
            retries=retries,
            progress=progress,
            vehicle=vehicle,
        )
    )
