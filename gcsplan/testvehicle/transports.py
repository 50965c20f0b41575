"""Transports of the simulated vehicle: the vehicle end of a mavsdk connection URL, on pymavlink's ``mavutil``.

:func:`open_transport` parses the mavsdk-style URL and opens the matching ``mavutil`` connection
(:func:`pymavlink.mavutil.mavlink_connection`); the vehicle uses it as a byte link (it encodes and
parses MAVLink 2 itself, :mod:`gcsplan.testvehicle.pymavlink_vehicle`):

- ``udpin://HOST:PORT`` (``udpin:``) binds and answers the last sender;
- ``udpout://HOST:PORT`` (``udpout:``) sends to a fixed peer;
- ``tcpin://HOST:PORT`` (``tcpin:``) listens for one ground station at a time;
- ``tcpout://HOST:PORT`` (``tcp:``) connects, and reconnects once a second while there is no peer;
- ``serial:///dev/ttyUSB0:57600`` (the device and ``baud``) uses pyserial.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from typing import Any, Protocol

from gcsplan.testvehicle.model import SimVehicleError

__all__ = ["MavlinkWriter", "SerialTransport", "TcpTransport", "Transport", "UdpTransport", "open_transport"]

_LOG = logging.getLogger("gcsplan.testvehicle")

#: bytes read from a link at a time (more than a UDP datagram of MAVLink holds)
_READ_SIZE = 65535


class Transport(Protocol):
    """A byte link: receive with a timeout, send, close, and say what it is."""

    def recv(self, timeout_s: float) -> bytes | None: ...

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...

    def describe(self) -> str: ...


def _split_host_port(url: str, rest: str) -> tuple[str, int]:
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise SimVehicleError(f"connection URL {url!r} needs HOST:PORT, e.g. udpin://127.0.0.1:14540")
    try:
        port = int(port_text)
    except ValueError:
        raise SimVehicleError(f"connection URL {url!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise SimVehicleError(f"connection URL {url!r}: port {port} is outside 0..65535")
    return host, port


def _connect(device: str, **options: Any) -> Any:
    """``mavutil.mavlink_connection(device, ...)`` (pymavlink is imported only when a link is opened)."""
    from pymavlink import mavutil

    return mavutil.mavlink_connection(device, **options)


def _read(conn: Any, timeout_s: float) -> bytes | None:
    """What ``conn`` has within ``timeout_s``; None when nothing came (``b""``: the peer closed a stream)."""
    if not conn.select(timeout_s):
        return None
    data = conn.recv(_READ_SIZE)
    if isinstance(data, str):  # mavutil's "nothing to read now" (a datagram error, a connection accepted)
        return None
    return bytes(data)


class UdpTransport:
    """UDP: ``udpin`` binds and answers the last sender, ``udpout`` sends to a fixed peer."""

    def __init__(self, conn: Any, label: str, *, last_sender: bool) -> None:
        self._conn = conn
        self._label = label
        self._last_sender = last_sender

    @classmethod
    def bind(cls, host: str, port: int) -> UdpTransport:
        try:
            conn = _connect(f"udpin:{host}:{port}")
        except OSError as exc:
            raise SimVehicleError(f"cannot bind UDP {host}:{port}: {exc}") from exc
        bound_host, bound_port = conn.port.getsockname()[:2]
        return cls(conn, f"udpin://{bound_host}:{bound_port}", last_sender=True)

    @classmethod
    def connect(cls, host: str, port: int) -> UdpTransport:
        try:
            address = socket.gethostbyname(host)
        except OSError as exc:
            raise SimVehicleError(f"cannot resolve the UDP peer {host}: {exc}") from exc
        return cls(_connect(f"udpout:{address}:{port}"), f"udpout://{host}:{port}", last_sender=False)

    @property
    def port(self) -> int:
        return int(self._conn.port.getsockname()[1])

    def recv(self, timeout_s: float) -> bytes | None:
        data = _read(self._conn, timeout_s)
        clients = self._conn.clients
        if data and self._last_sender and len(clients) > 1:  # mavutil answers every sender; we, the last
            alive = self._conn.clients_last_alive
            last = max(clients, key=lambda address: alive.get(address, 0.0))
            self._conn.clients = {last}
            self._conn.clients_last_alive = {last: alive.get(last, 0.0)}
        return data or None

    def send(self, data: bytes) -> None:
        self._conn.write(data)  # udpin: nobody has talked to us yet -> nothing is sent; errors are dropped

    def close(self) -> None:
        self._conn.close()

    def describe(self) -> str:
        return self._label


class TcpTransport:
    """TCP: ``tcpin`` listens for one ground station at a time, ``tcpout`` connects (and reconnects)."""

    def __init__(self, host: str, port: int, *, listen: bool) -> None:
        self._host = host
        self._port = port
        self._listen = listen
        self._conn: Any = None
        self._next_connect = 0.0
        if listen:
            try:
                self._conn = _connect(f"tcpin:{host}:{port}")
            except OSError as exc:
                raise SimVehicleError(f"cannot listen on TCP {host}:{port}: {exc}") from exc

    def _ensure(self, timeout_s: float) -> bool:
        """tcpout: a connection, trying once a second; tcpin: always (mavutil accepts in its recv)."""
        if self._conn is not None:
            return True
        now = time.monotonic()
        if now < self._next_connect:
            time.sleep(min(timeout_s, self._next_connect - now))
            return False
        try:
            self._conn = _connect(f"tcp:{self._host}:{self._port}", retries=0)  # one attempt
        except OSError:
            self._next_connect = now + 1.0
            return False
        # mavutil's tcp link prints "EOF on TCP socket" (stdout) and reconnects at once when the peer closes;
        # here the peer's going is logged and the reconnection is this transport's (once a second)
        self._conn.handle_eof = lambda: None
        self._conn.handle_disconnect = lambda: None
        _LOG.info("connected to TCP %s:%d", self._host, self._port)
        return True

    def _peer_closed(self) -> None:
        _LOG.info("TCP peer closed the connection")
        conn = self._conn
        if self._listen:  # back to listening (what mavutil's tcpin does on a read error)
            conn.port.close()
            conn.port = None
            conn.fd = conn.listen.fileno()
        else:
            conn.close()
            self._conn = None

    def recv(self, timeout_s: float) -> bytes | None:
        if not self._ensure(timeout_s):
            return None
        connected = self._conn.port is not None
        try:
            data = _read(self._conn, timeout_s)
        except OSError:
            data = b""
        if not connected:
            if self._conn.port is not None:
                _LOG.info("ground station connected over TCP")
            return data or None
        if data == b"":  # readable and nothing to read: the peer is gone
            self._peer_closed()
            return None
        return data

    def send(self, data: bytes) -> None:
        if self._conn is None or self._conn.port is None:
            return
        try:
            self._conn.write(data)
        except OSError:
            self._peer_closed()

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def describe(self) -> str:
        return f"{'tcpin' if self._listen else 'tcpout'}://{self._host}:{self._port}"


class SerialTransport:
    """A serial port, through pyserial (optional)."""

    def __init__(self, device: str, baud: int) -> None:
        try:
            import serial  # type: ignore[import-untyped,unused-ignore]
        except ImportError as exc:
            raise SimVehicleError(
                "a serial sim-vehicle needs pyserial (pip install pyserial); "
                "or use --autopilot generic, which uses mavsdk's serial support"
            ) from exc
        if ":" in device or os.path.isfile(device):  # mavutil would open a UDP link or read a log file
            raise SimVehicleError(f"cannot open serial port {device}: not a serial device")
        try:
            self._conn = _connect(device, baud=baud)
        except (OSError, serial.SerialException) as exc:  # SerialException is an OSError subclass
            raise SimVehicleError(f"cannot open serial port {device}: {exc}") from exc
        self._label = f"serial://{device}:{baud}"

    def recv(self, timeout_s: float) -> bytes | None:
        return _read(self._conn, timeout_s) or None

    def send(self, data: bytes) -> None:
        self._conn.write(data)

    def close(self) -> None:
        self._conn.close()

    def describe(self) -> str:
        return self._label


def open_transport(url: str) -> Transport:
    """Open the vehicle end of ``url``.

    Raises
    ------
    SimVehicleError
        For a malformed URL or a port that cannot be opened.
    """
    scheme, sep, rest = url.partition("://")
    if not sep:
        raise SimVehicleError(
            f"connection URL {url!r} has no scheme; use udpin://, udpout://, tcpin://, tcpout:// or serial://"
        )
    scheme = scheme.lower()
    if scheme in ("serial", "serial_flowcontrol"):
        device, _, baud_text = rest.rpartition(":")
        if not device or not baud_text.isdigit():
            raise SimVehicleError(f"connection URL {url!r}: expected serial:///dev/ttyUSB0:57600")
        return SerialTransport(device, int(baud_text))
    host, port = _split_host_port(url, rest)
    if scheme in ("udpin", "udp"):
        return UdpTransport.bind(host or "0.0.0.0", port)
    if scheme == "udpout":
        return UdpTransport.connect(host, port)
    if scheme == "tcpin":
        return TcpTransport(host, port, listen=True)
    if scheme in ("tcpout", "tcp"):
        return TcpTransport(host, port, listen=False)
    raise SimVehicleError(f"connection URL {url!r}: unsupported scheme {scheme!r}")


class MavlinkWriter:
    """File-like adapter: pymavlink's MAVLink object writes packed messages here."""

    def __init__(self, transport: Transport) -> None:
        self.transport = transport

    def write(self, data: bytes) -> None:
        self.transport.send(bytes(data))
