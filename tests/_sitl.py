"""Helpers for the tests against ArduPlane SITL: the binary (or a clean skip), a SITL per test, a lossy relay.

The binary is the one ``$GCSPLAN_ARDUPLANE`` names (checked by :func:`gcsplan.sitl.process.find_binary`;
``.ci/run`` sets it); without it, or when it names no executable, every ``sitl`` test is skipped with that
reason. SITL instances 0-4 and 7 are the tests' (ports 5760-5800, 5830); each test or module starts its
own and stops it by pid when done.

:class:`LossyTcpRelay` puts a delaying, lossy link between a ground station (UDP, ``udpout://``) and
SITL's MAVLink TCP port: the TCP stream is cut into whole MAVLink frames, and every frame in either
direction is delayed by ``delay_s`` and dropped with probability ``drop`` (seeded), like
``tests/_sim.py``'s ``LossyUdpRelay`` does for the simulated vehicle.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.mavlink.items import MissionPackage, RawItem
from gcsplan.sitl.process import ENV_BINARY, SitlError, SitlProcess, find_binary, sitl_running
from gcsplan.upload.signing_relay import split_frames
from tests._sim import DelayLine

FIXTURES = Path(__file__).parent / "fixtures" / "sitl_storage"
#: the home every storage recording used (lat, lon, alt AMSL m, heading deg)
STORAGE_HOME = (47.3977419, 8.5455938, 488.0, 0.0)


def _lookup() -> tuple[Path | None, str]:
    """(the binary ``$GCSPLAN_ARDUPLANE`` names, "") or (None, why not)."""
    if not os.environ.get(ENV_BINARY):
        return None, f"no ArduPlane SITL: set ${ENV_BINARY} to an arduplane binary to run the sitl tests"
    try:
        return find_binary(), ""
    except SitlError as exc:
        return None, f"no ArduPlane SITL: {exc}"


def sitl_binary() -> Path | None:
    """The arduplane binary ``$GCSPLAN_ARDUPLANE`` names, or None."""
    return _lookup()[0]


#: skip a test cleanly, with the reason, when there is no binary
NEEDS_SITL = pytest.mark.skipif(sitl_binary() is None, reason=_lookup()[1] or "no SITL")
#: mark a module's tests: ``pytestmark = SITL``
SITL = [pytest.mark.sitl, NEEDS_SITL]


@contextlib.contextmanager
def sitl(instance: int, home: tuple[float, float, float, float] = STORAGE_HOME, speedup: float = 10.0,
         tmp: Path | None = None) -> Iterator[SitlProcess]:
    """One SITL for a test (stopped by pid when the block ends)."""
    binary = sitl_binary()
    assert binary is not None
    with sitl_running(home, binary=binary, instance=instance, speedup=speedup, run_dir=tmp) as proc:
        yield proc


def package_from_json(doc: dict[str, Any], *, items_key: str = "items_sent", fence_key: str = "fence_sent"
                      ) -> MissionPackage:
    """The MissionPackage of a recorded fixture."""

    def items(rows: list[dict[str, Any]]) -> tuple[RawItem, ...]:
        return tuple(RawItem(**{k: (float("nan") if v is None else v) for k, v in r.items()}) for r in rows)

    home = doc["home"]
    return MissionPackage(profile="ardupilot", items=items(doc[items_key]), fence=items(doc.get(fence_key, [])),
                          home_lat_deg=home[0], home_lon_deg=home[1], home_alt_m=home[2], name=doc["name"])


def stored_items(doc: dict[str, Any], key: str) -> tuple[RawItem, ...]:
    """Recorded stored items of a fixture."""
    return tuple(RawItem(**{k: (float("nan") if v is None else v) for k, v in r.items()}) for r in doc[key])


def load_fixture(name: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((FIXTURES / f"{name}.json").read_text())
    return data


# --------------------------------------------------------------------------------------
# Lossy relay: UDP ground station <-> SITL TCP
# --------------------------------------------------------------------------------------


class LossyTcpRelay(DelayLine):
    """A ground station on ``udpout://127.0.0.1:<front>`` talks to SITL's TCP ``port`` with delay and loss.

    SITL's TCP byte stream is cut into MAVLink frames (:func:`split_frames`) so that loss drops whole
    frames, as on a radio link.
    """

    def __init__(self, port: int, *, delay_s: float = 0.1, drop: float = 0.1, seed: int = 3) -> None:
        super().__init__(delay_s=delay_s, drop=drop, seed=seed, name="lossy-tcp-relay")
        self._back = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        self._back.setblocking(False)
        self._stream = bytearray()

    def __enter__(self) -> LossyTcpRelay:
        super().__enter__()
        return self

    def _deliver(self, frame: tuple[bool, bytes]) -> None:
        to_vehicle, data = frame
        if to_vehicle:
            self._back.sendall(data)
        elif self._gcs is not None:
            self._front.sendto(data, self._gcs)

    def _receive(self, sock: socket.socket) -> bool:
        try:
            if sock is self._front:
                data, addr = self._front.recvfrom(65535)
                self._gcs = (addr[0], addr[1])
                for f in split_frames(bytearray(data)):
                    self._enqueue((True, f))
            else:
                chunk = self._back.recv(65536)
                if not chunk:
                    return False
                self._stream += chunk
                for f in split_frames(self._stream):
                    self._enqueue((False, f))
        except (BlockingIOError, OSError):
            pass
        return True
