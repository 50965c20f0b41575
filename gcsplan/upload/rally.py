"""Rally points over mavsdk 4.x (issue 19): MissionRaw ``upload_rally_points`` / ``download_rallypoints``.

The package's mission_type RALLY items (:attr:`gcsplan.mavlink.items.MissionPackage.rally`) go up after the
fence and are read back and compared (``kind`` "rally") like the mission and the fence
(:func:`gcsplan.upload.readback.compare_readback`). A package without rally points leaves the vehicle's
rally points alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from gcsplan.mavlink.items import MISSION_TYPE_RALLY, RawItem
from gcsplan.upload.transfer import from_mavsdk, to_mavsdk

__all__ = ["download_rally", "upload_rally"]


async def upload_rally(link: Any, items: Sequence[RawItem]) -> None:
    """Send the rally items (mission_type RALLY); an error names the rally upload and what the vehicle holds."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    rally_mavsdk = to_mavsdk(items)

    async def do_rally() -> None:
        await link.mission_raw.upload_rally_points(rally_mavsdk)

    try:
        await link.run("rally upload", do_rally)
    except MissionRawError as exc:
        err = await link.error(exc, what="rally upload", n_items=len(items), upload=True)
        err.vehicle_state = ("mission and fence uploaded but the rally upload failed: the vehicle's rally points are "
                             "undefined — upload again before flight")
        raise err from exc


async def download_rally(link: Any, n_items: int) -> tuple[RawItem, ...]:
    """The vehicle's rally points (mission_type RALLY)."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    try:
        got, _ = await link.run("rally download", link.mission_raw.download_rallypoints)
    except MissionRawError as exc:
        raise await link.error(exc, what="rally read-back", n_items=n_items, upload=False) from exc
    from dataclasses import replace

    return tuple(replace(it, mission_type=MISSION_TYPE_RALLY) for it in from_mavsdk(got))
