"""mavsdk's native handle, created and destroyed one thread at a time.

``mavsdk_create`` entered from two threads at once crashes the process (a segmentation fault in
``Mavsdk.__init__``, measured with two failsafe flights uploading in parallel), so every handle of the product is
made by :func:`create_mavsdk` and released by :func:`destroy_mavsdk` under one process-wide lock.
"""

from __future__ import annotations

import threading
from typing import Any

__all__ = ["NATIVE_LOCK", "create_mavsdk", "destroy_mavsdk"]

#: held while a native mavsdk handle is created or destroyed (the server side of testvehicle takes it too)
NATIVE_LOCK = threading.Lock()


def create_mavsdk(config: Any) -> Any:
    """A ``mavsdk.asyncio.Mavsdk`` for ``config`` (a ``Configuration``), made under the process-wide lock."""
    from mavsdk.asyncio import Mavsdk

    with NATIVE_LOCK:
        return Mavsdk(config)


def destroy_mavsdk(instance: Any) -> None:
    """Release ``instance``'s native handle under the process-wide lock."""
    with NATIVE_LOCK:
        instance.destroy()
