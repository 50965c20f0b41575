"""Transports of the simulated vehicle: the vehicle end of a mavsdk connection URL.

``udpin://HOST:PORT`` binds and answers the last sender, ``udpout://HOST:PORT`` sends to a fixed
peer, ``tcpin://`` listens for one ground station at a time, ``tcpout://`` connects (and
reconnects), ``serial:///dev/ttyUSB0:57600`` uses pyserial. :func:`open_transport` parses the URL.
"""

from __future__ import annotations

import contextlib
import logging
import select
import socket
import time
from typing import Protocol

from gcsplan.testvehicle.model import SimVehicleError

__all__ = ["MavlinkWriter", "SerialTransport", "TcpTransport", "Transport", "UdpTransport", "open_transport"]

_LOG = logging.getLogger("gcsplan.testvehicle")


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


class UdpTransport:
    """UDP: ``udpin`` binds and answers the last sender, ``udpout`` sends to a fixed peer."""

    def __init__(self, sock: socket.socket, peer: tuple[str, int] | None, label: str) -> None:
        self._sock = sock
        self._peer = peer
        self._fixed_peer = peer is not None
        self._label = label

    @classmethod
    def bind(cls, host: str, port: int) -> UdpTransport:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise SimVehicleError(f"cannot bind UDP {host}:{port}: {exc}") from exc
        bound_host, bound_port = sock.getsockname()[:2]
        return cls(sock, None, f"udpin://{bound_host}:{bound_port}")

    @classmethod
    def connect(cls, host: str, port: int) -> UdpTransport:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("0.0.0.0" if host not in ("127.0.0.1", "localhost") else "127.0.0.1", 0))
        return cls(sock, (socket.gethostbyname(host), port), f"udpout://{host}:{port}")

    @property
    def port(self) -> int:
        return int(self._sock.getsockname()[1])

    def recv(self, timeout_s: float) -> bytes | None:
        ready, _, _ = select.select([self._sock], [], [], timeout_s)
        if not ready:
            return None
        try:
            data, addr = self._sock.recvfrom(65535)
        except (ConnectionRefusedError, ConnectionResetError):
            return None  # ICMP port unreachable from an earlier send: peer not there yet
        if not self._fixed_peer:
            self._peer = (addr[0], addr[1])
        return data

    def send(self, data: bytes) -> None:
        if self._peer is None:
            return  # udpin: nobody has talked to us yet
        with contextlib.suppress(OSError):
            self._sock.sendto(data, self._peer)

    def close(self) -> None:
        self._sock.close()

    def describe(self) -> str:
        return self._label


class TcpTransport:
    """TCP: ``tcpin`` listens for one ground station at a time, ``tcpout`` connects."""

    def __init__(self, host: str, port: int, *, listen: bool) -> None:
        self._host = host
        self._port = port
        self._listen = listen
        self._server: socket.socket | None = None
        self._conn: socket.socket | None = None
        self._next_connect = 0.0
        if listen:
            server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                server.bind((host, port))
            except OSError as exc:
                server.close()
                raise SimVehicleError(f"cannot listen on TCP {host}:{port}: {exc}") from exc
            server.listen(1)
            self._server = server

    def _ensure(self, timeout_s: float) -> bool:
        if self._conn is not None:
            return True
        if self._server is not None:
            ready, _, _ = select.select([self._server], [], [], timeout_s)
            if ready:
                self._conn, _ = self._server.accept()
                _LOG.info("ground station connected over TCP")
            return self._conn is not None
        now = time.monotonic()
        if now < self._next_connect:
            time.sleep(min(timeout_s, self._next_connect - now))
            return False
        try:
            sock = socket.create_connection((self._host, self._port), timeout=1.0)
        except OSError:
            self._next_connect = now + 1.0
            return False
        self._conn = sock
        _LOG.info("connected to TCP %s:%d", self._host, self._port)
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        if not self._ensure(timeout_s):
            return None
        assert self._conn is not None
        ready, _, _ = select.select([self._conn], [], [], timeout_s)
        if not ready:
            return None
        try:
            data = self._conn.recv(65535)
        except OSError:
            data = b""
        if not data:
            _LOG.info("TCP peer closed the connection")
            self._conn.close()
            self._conn = None
            return None
        return data

    def send(self, data: bytes) -> None:
        if self._conn is None:
            return
        try:
            self._conn.sendall(data)
        except OSError:
            self._conn.close()
            self._conn = None

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
        if self._server is not None:
            self._server.close()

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
        try:
            self._port = serial.Serial(device, baud, timeout=0)
        except Exception as exc:  # pyserial raises SerialException (an OSError subclass)
            raise SimVehicleError(f"cannot open serial port {device}: {exc}") from exc
        self._label = f"serial://{device}:{baud}"

    def recv(self, timeout_s: float) -> bytes | None:
        ready, _, _ = select.select([self._port.fileno()], [], [], timeout_s)
        if not ready:
            return None
        data = self._port.read(4096)
        return bytes(data) if data else None

    def send(self, data: bytes) -> None:
        self._port.write(data)

    def close(self) -> None:
        self._port.close()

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
