"""The ``generic`` simulated vehicle: mavsdk's own ``MissionRawServer``, unchanged.

A mavsdk instance configured as an autopilot component accepts and serves missions, fences and
rally points and announces itself as a generic autopilot (``MAV_AUTOPILOT_GENERIC``); it has no
item limit and never changes what it stores (observed with mavsdk 4.1.0).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from gcsplan.testvehicle.model import MISSION_TYPE_NAMES, SimVehicleError, log_item
from gcsplan.upload.native import NATIVE_LOCK
from gcsplan.upload.transfer import route_mavsdk_log

__all__ = ["run_mission_raw_server"]

_LOG = logging.getLogger("gcsplan.testvehicle")


def run_mission_raw_server(url: str, stop_event: threading.Event, ready: Callable[[str], None]) -> None:
    """Serve missions on ``url`` (a mavsdk connection URL) until ``stop_event`` is set.

    Raises
    ------
    SimVehicleError
        When mavsdk cannot open ``url``.
    """
    # Imported here: only the generic vehicle needs mavsdk's native library.
    from mavsdk.component_type import ComponentType
    from mavsdk.mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.mission_raw_server import (
        MissionRawServer,
        MissionRawServerResult,
    )

    route_mavsdk_log()
    config = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
    with NATIVE_LOCK:
        instance = Mavsdk(config)
    try:
        try:
            instance.add_any_connection_with_handle(url)
        except Exception as exc:  # mavsdk.exceptions.ConnectionError
            raise SimVehicleError(f"mavsdk could not open {url!r}: {exc}") from exc
        server = MissionRawServer(instance.server_component())

        def on_mission(result: Any, plan: Any, _user_data: Any = None) -> None:
            items = list(plan.mission_items)
            if result != MissionRawServerResult.SUCCESS:
                _LOG.warning("upload ended with %s after %d items", getattr(result, "name", result), len(items))
                return
            kind = MISSION_TYPE_NAMES.get(items[0].mission_type, "?") if items else "mission"
            _LOG.info("%s upload accepted: %d items", kind, len(items))
            for item in items:
                log_item(_LOG, kind, item)

        handle = server.subscribe_incoming_mission(on_mission)
        ready(url)
        while not stop_event.wait(0.25):
            pass
        server.unsubscribe_incoming_mission(handle)
    finally:
        with NATIVE_LOCK:
            instance.destroy()
