"""Real-link profiles between a ground station (UDP) and ArduPlane SITL's TCP port, for tests and benchmarks.

:class:`RadioLink` extends ``tests/_sitl.py``'s :class:`~tests._sitl.LossyTcpRelay` (whole MAVLink frames,
seeded loss) with what a telemetry radio adds:

- **bandwidth**: frames leave one at a time at ``baud`` (10 bits per byte on the serial side, 8N1); a SiK
  radio's air link is time-division duplex, so both directions share one channel (``shared_channel``);
- **a buffer**: a frame that finds more than ``buffer_bytes`` queued in its direction is dropped, as
  a SiK radio drops serial input it has no room for;
- **RADIO_STATUS**: once a second the "radio" (system 51, component 68, as SiK's firmware) tells the
  vehicle how full its buffer is (``txbuf`` percent free), which is how ArduPilot slows its telemetry
  streams down on a radio (``GCS_MAVLINK::handle_radio_status``).

:data:`PROFILES` are the link profiles of issue 20: a 1.5 s round trip (1.4 s plus up to 0.2 s of jitter, so
frames overtake each other, as on LTE) with 5 % loss each way, and a
57 600-baud SiK radio that also carries the vehicle's telemetry streams (requested by the link itself,
as the ground station's telemetry would be).
"""

from __future__ import annotations

import contextlib
import heapq
import time
from dataclasses import dataclass
from typing import Any

from tests._sitl import LossyTcpRelay

__all__ = ["PROFILES", "LinkProfile", "RadioLink"]

_SIK_SYSTEM, _SIK_COMPONENT = 51, 68


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkProfile:
    """One link: one-way latency, loss each way, and (0: unlimited) the serial rate in baud."""

    name: str
    one_way_s: float
    drop: float
    baud: int = 0
    buffer_bytes: int = 4096
    jitter_s: float = 0.0  # each frame is delayed by up to this much more (uniform): frames overtake each other
    telemetry_hz: int = 0  # the vehicle's streams (all of them) at this rate, 0: none

    def describe(self) -> str:
        rate = f", {self.baud} baud shared both ways" if self.baud else ""
        telemetry = f", telemetry streams at {self.telemetry_hz} Hz" if self.telemetry_hz else ""
        jitter = f" (+0-{self.jitter_s:g} s jitter each way, reordering)" if self.jitter_s else ""
        return (f"{self.name}: {2 * self.one_way_s:g} s round trip{jitter}, {self.drop:.0%} loss each way"
                f"{rate}{telemetry}")


PROFILES = {
    "long-rtt": LinkProfile(name="long-rtt", one_way_s=0.7, drop=0.05, jitter_s=0.1),
    "sik-57600": LinkProfile(name="sik-57600", one_way_s=0.02, drop=0.01, baud=57600, buffer_bytes=2048,
                             telemetry_hz=4),
}


class RadioLink(LossyTcpRelay):
    """A :class:`LinkProfile` between a UDP ground station (``gcs_url``) and SITL's TCP ``port``."""

    def __init__(self, port: int, profile: LinkProfile, *, seed: int = 11) -> None:
        super().__init__(port, delay_s=profile.one_way_s, drop=profile.drop, seed=seed)
        self.profile = profile
        self._busy_until = {True: 0.0, False: 0.0}  # per direction (True: to the vehicle)
        self._queued = {True: 0, False: 0}
        self.overflow_dropped = 0
        self._last_status = 0.0
        from pymavlink.dialects.v20 import common

        self._radio = common.MAVLink(None, srcSystem=_SIK_SYSTEM, srcComponent=_SIK_COMPONENT)

    def __enter__(self) -> RadioLink:
        if self.profile.telemetry_hz:
            self.request_telemetry(self.profile.telemetry_hz)
        super().__enter__()
        return self

    def request_telemetry(self, rate_hz: int) -> None:
        """Ask the vehicle (system 1) to stream all its telemetry at ``rate_hz``, as a ground station does."""
        from pymavlink.dialects.v20 import common

        gcs = common.MAVLink(None, srcSystem=255, srcComponent=191)
        msg = gcs.request_data_stream_encode(1, 1, 0, rate_hz, 1)
        self._back.setblocking(True)
        try:
            self._back.sendall(bytes(msg.pack(gcs)))
        finally:
            self._back.setblocking(False)

    def _enqueue(self, frame: Any) -> None:
        to_vehicle, data = frame
        if self._rng.random() < self._drop:
            self.dropped += 1
            return
        now = done = time.monotonic()
        if self.profile.baud:
            if self._queued[to_vehicle] + len(data) > self.profile.buffer_bytes:
                self.overflow_dropped += 1
                self.dropped += 1
                return
            # a TDM radio: one channel for both directions
            start = max(now, self._busy_until[True], self._busy_until[False])
            done = start + len(data) * 10.0 / self.profile.baud
            self._busy_until[to_vehicle] = done
            self._queued[to_vehicle] += len(data)
            self._radio_status(now)
        jitter = self._rng.uniform(0.0, self.profile.jitter_s) if self.profile.jitter_s else 0.0
        self._counter += 1
        heapq.heappush(self._queue, (done + self._delay_s + jitter, self._counter, (to_vehicle, data)))

    def _deliver(self, frame: tuple[bool, bytes]) -> None:
        to_vehicle, data = frame
        if self.profile.baud:
            self._queued[to_vehicle] -= len(data)
        super()._deliver(frame)

    def _radio_status(self, now: float) -> None:
        """SiK's RADIO_STATUS to the vehicle once a second: txbuf is the free share of the downlink buffer."""
        if now - self._last_status < 1.0:
            return
        self._last_status = now
        free = max(0, 100 - round(100 * self._queued[False] / self.profile.buffer_bytes))
        msg = self._radio.radio_status_encode(200, 200, free, 80, 80, 0, 0)
        with contextlib.suppress(OSError):
            self._back.sendall(bytes(msg.pack(self._radio)))
