"""A signing relay on loopback: mavsdk (no signing) <-> this relay <-> the vehicle (signed link).

mavsdk talks to a local UDP port (``relay.url``, a ``udpout://127.0.0.1:PORT`` for mavsdk); the relay
opens the vehicle's link (the URL the user gave: ``tcpout://``, ``udpin://``, ``udpout://``,
``serial://``) with pymavlink. The byte streams are cut into whole MAVLink frames (:func:`split_frames`);
every frame towards the vehicle is signed by :class:`~gcsplan.upload.signing.FrameSigner` (its system and
component ids, sequence and payload unchanged; a MAVLink 1 frame becomes MAVLink 2); a frame of a
message the dialect does not know cannot be signed and is dropped (counted). The vehicle's frames go
back to mavsdk unchanged. When the relay stops, the signer's timestamp is stored beside the key.
"""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Iterator
from typing import Any

from gcsplan.errors import UploadError
from gcsplan.upload.report import STATE_UNCHANGED
from gcsplan.upload.signing import FrameSigner, SigningKey, TimestampStore, signature_valid

__all__ = ["SigningRelay", "pymavlink_device", "signing_relay", "split_frames"]


def split_frames(buf: bytearray) -> list[bytes]:
    """Cut whole MAVLink v1/v2 frames off the front of ``buf`` (bytes before a magic byte are dropped)."""
    out: list[bytes] = []
    while buf:
        if buf[0] not in (0xFD, 0xFE):
            del buf[0]
            continue
        if len(buf) < 3:
            break
        n = (12 + buf[1] + (13 if buf[2] & 1 else 0)) if buf[0] == 0xFD else 8 + buf[1]
        if len(buf) < n:
            break
        out.append(bytes(buf[:n]))
        del buf[:n]
    return out


def pymavlink_device(url: str) -> tuple[str, int]:
    """(pymavlink device, baud) of a mavsdk URL: ``tcpout://H:P`` -> ``tcp:H:P``, ``serial:///dev/x:57600``."""
    scheme, sep, rest = url.partition("://")
    if not sep:
        raise UploadError(f"connection URL {url!r} has no scheme; expected tcpout://, udpin://, udpout:// or "
                          "serial://", STATE_UNCHANGED)
    if scheme == "serial":
        device, _, baud = rest.rpartition(":")
        if not device or not baud.isdigit():
            raise UploadError(f"connection URL {url!r}: expected serial:///dev/DEVICE:BAUD", STATE_UNCHANGED)
        return device, int(baud)
    names = {"tcpout": "tcp", "tcp": "tcp", "udpin": "udpin", "udpout": "udpout", "udp": "udpin"}
    if scheme not in names:
        raise UploadError(f"connection URL {url!r}: scheme {scheme!r} cannot be signed; expected tcpout://, "
                          "udpin://, udpout:// or serial://", STATE_UNCHANGED)
    return f"{names[scheme]}:{rest}", 115200


class SigningRelay:
    """Relay between mavsdk on a loopback UDP port and the vehicle's link, signing towards the vehicle."""

    def __init__(self, vehicle_url: str, key: SigningKey, *, link_id: int = 0) -> None:
        self.vehicle_url = vehicle_url
        self._store = TimestampStore.beside(key)
        self.signer = FrameSigner(secret=key.secret, timestamp=self._store.next_start(), link_id=link_id)
        self.dropped_unsignable = 0
        self.to_vehicle = 0
        self.to_gcs = 0
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._front.settimeout(0.05)
        self._gcs: tuple[str, int] | None = None
        self._back: Any = None
        self._stop = threading.Event()
        self._lock = threading.Lock()  # the signer's timestamp
        self._io = threading.Lock()  # the vehicle's link
        self._threads: list[threading.Thread] = []

    @property
    def url(self) -> str:
        """The URL mavsdk connects with."""
        return f"udpout://127.0.0.1:{self._front.getsockname()[1]}"

    def start(self) -> SigningRelay:
        """Open the vehicle's link and start relaying."""
        from pymavlink import mavutil

        device, baud = pymavlink_device(self.vehicle_url)
        try:
            self._back = mavutil.mavlink_connection(device, baud=baud, autoreconnect=True)
        except Exception as exc:  # pymavlink raises socket, serial and OS errors
            raise UploadError(f"cannot open connection {self.vehicle_url!r}: {exc}", STATE_UNCHANGED) from exc
        for target, name in ((self._from_gcs, "signing-relay-out"), (self._from_vehicle, "signing-relay-in")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def stop(self) -> None:
        """Stop relaying, close both ends and store the last timestamp used beside the key."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._front.close()
        if self._back is not None:
            with contextlib.suppress(Exception):
                self._back.close()
        self._store.save(self.signer.timestamp - 1)

    def _from_gcs(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._front.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            self._gcs = (addr[0], addr[1])
            out = bytearray()
            for frame in split_frames(bytearray(data)):
                with self._lock:
                    signed = self.signer.sign(frame)
                if signed is None:
                    self.dropped_unsignable += 1
                    continue
                out += signed
                self.to_vehicle += 1
            if out:
                with self._io:
                    self._back.write(bytes(out))

    def _from_vehicle(self) -> None:
        stream = bytearray()
        while not self._stop.is_set():
            try:
                self._back.select(0.05)
                with self._io:
                    chunk = self._back.recv(65535)
            except Exception:  # a dropped TCP link reconnects (autoreconnect); keep trying until stopped
                self._stop.wait(0.1)
                continue
            if not chunk:
                continue
            stream += chunk if isinstance(chunk, bytes | bytearray) else chunk.encode("latin-1")
            gcs = self._gcs
            for frame in split_frames(stream):
                self._follow_vehicle_clock(frame)
                if gcs is not None:
                    with contextlib.suppress(OSError):
                        self._front.sendto(frame, gcs)
                        self.to_gcs += 1


    def _follow_vehicle_clock(self, frame: bytes) -> None:
        """Keep signing after the timestamp of the vehicle's own frames signed with our key.

        The vehicle refuses a new stream whose timestamp is more than a minute behind its own clock
        (which follows GPS time; in SITL at speed-up N it runs N times faster than the wall clock),
        so the relay never signs behind a timestamp the vehicle has used. pymavlink does the same.
        """
        if frame[0] == 0xFD and frame[2] & 1 and signature_valid(frame, self.signer.secret):
            ts = int.from_bytes(frame[-12:-6], "little")
            with self._lock:
                self.signer.timestamp = max(self.signer.timestamp, ts + 1)


@contextlib.contextmanager
def signing_relay(vehicle_url: str, key: SigningKey) -> Iterator[SigningRelay]:
    """A started :class:`SigningRelay`, stopped (and its timestamp stored) when the block ends."""
    relay = SigningRelay(vehicle_url, key)
    relay.start()
    try:
        yield relay
    finally:
        relay.stop()
