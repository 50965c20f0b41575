"""The built-in simulated vehicle: the vehicle side of the MAVLink mission protocol.

``gcsplan sim-vehicle --connect URL --autopilot ardupilot|px4|generic`` runs a vehicle that
accepts missions and fences, serves them back, logs what it received and runs until
interrupted. Two implementations sit behind one entry point:

``generic``
    mavsdk's own ``MissionRawServer`` on a mavsdk instance configured as an autopilot
    component, unchanged. It accepts and serves missions, fences and rally points and
    announces itself as a generic autopilot (``MAV_AUTOPILOT_GENERIC``); it has no item
    limit and never changes what it stores (formats.md §3.6).
``ardupilot`` / ``px4``
    MissionRawServer can neither announce another autopilot nor refuse an upload, so these
    two are a vehicle written on pymavlink's MAVLink 2 message layer (heartbeat, upload,
    download, clear, AUTOPILOT_VERSION). It models what a ground station sees of the
    real firmware (formats.md §0, §4, §5.3, §6):

    - heartbeat at 1 Hz with ``MAV_TYPE_FIXED_WING`` and ``MAV_AUTOPILOT_ARDUPILOTMEGA``
      or ``MAV_AUTOPILOT_PX4``;
    - item limits: ArduPilot 655 items including home, PX4 500; a larger MISSION_COUNT is
      refused at once with ``MAV_MISSION_NO_SPACE`` (ArduPilot also sends the STATUSTEXT
      "Only 655 items are supported");
    - ArduPilot: item 0 is replaced by the vehicle's home; it asks for items with
      MISSION_REQUEST (#40); NAV_WAYPOINT param2/param3 are stored as whole metres 0-255
      (negative → 255) and param1/param4 come back 0; NAV_TAKEOFF pitch in whole degrees;
      loiter radii keep their sign, whole
      metres, LOITER_TURNS radii above 255 m rounded down to 10 m; altitudes are stored in
      centimetres; frames come back without ``_INT``; an upload is not atomic (MISSION_COUNT
      truncates the stored mission and items are written as they arrive);
    - PX4: asks with MISSION_REQUEST_INT, stores a mission only when the upload completes,
      refuses terrain and local frames with ``MAV_MISSION_UNSUPPORTED_FRAME`` and
      NAV_LOITER_TURNS with ``MAV_MISSION_UNSUPPORTED``; NAV_WAYPOINT param3 is not stored
      (comes back 0).

Use :func:`start_sim_vehicle_in_thread` to run one in-process on a free loopback port.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import select
import signal
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.errors import GcsplanError

__all__ = [
    "AUTOPILOTS",
    "SimVehicleError",
    "StoredItem",
    "VehicleModel",
    "run_sim_vehicle",
    "sim_vehicle_main",
    "start_sim_vehicle_in_thread",
    "vehicle_model",
]

AUTOPILOTS = ("ardupilot", "px4", "generic")

_LOG = logging.getLogger("gcsplan.simvehicle")

#: Default home (PX4/ArduPilot SITL default location near Zürich), metres AMSL.
DEFAULT_HOME_LAT_DEG = 47.3977419
DEFAULT_HOME_LON_DEG = 8.5455938
DEFAULT_HOME_ALT_M = 488.0

_SYSTEM_ID = 1
_COMPONENT_ID = mavlink2.MAV_COMP_ID_AUTOPILOT1

_MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
_FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
_RALLY = mavlink2.MAV_MISSION_TYPE_RALLY
_TYPE_NAMES = {_MISSION: "mission", _FENCE: "fence", _RALLY: "rally"}

# MAV_FRAME_*_INT → the frame ArduPilot reports back (common.xml: "synonymous replacement").
_ARDUPILOT_FRAME_BACK = {
    mavlink2.MAV_FRAME_GLOBAL_INT: mavlink2.MAV_FRAME_GLOBAL,
    mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
_ARDUPILOT_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_MISSION,
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
_PX4_FRAMES = frozenset(
    {
        mavlink2.MAV_FRAME_MISSION,
        mavlink2.MAV_FRAME_GLOBAL,
        mavlink2.MAV_FRAME_GLOBAL_INT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)
_PX4_UNSUPPORTED_COMMANDS = frozenset(
    {mavlink2.MAV_CMD_NAV_LOITER_TURNS, 36}  # 36 = MAV_CMD_NAV_ARC_WAYPOINT (newer XML)
)
# ArduPilot accepts NaN only in param4 of these (AP_Mission sanity_check_params).
_NAN_P4_OK = frozenset(
    {
        mavlink2.MAV_CMD_NAV_WAYPOINT,
        mavlink2.MAV_CMD_NAV_LAND,
        mavlink2.MAV_CMD_NAV_TAKEOFF,
        mavlink2.MAV_CMD_NAV_VTOL_TAKEOFF,
    }
)
_INVALID_PARAM = (
    mavlink2.MAV_MISSION_INVALID_PARAM1,
    mavlink2.MAV_MISSION_INVALID_PARAM2,
    mavlink2.MAV_MISSION_INVALID_PARAM3,
    mavlink2.MAV_MISSION_INVALID_PARAM4,
)


class SimVehicleError(GcsplanError, RuntimeError):
    """The simulated vehicle could not start (bad URL, port in use, ...)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class StoredItem:
    """One mission item as the simulated vehicle stores it (MISSION_ITEM_INT fields)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int


@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleModel:
    """What the pymavlink vehicle emulates of one autopilot.

    ``mission_limit`` counts every stored mission item (ArduPilot: home included).
    ``request_interval_s`` is how long the vehicle waits for a requested item before it
    asks again; ``upload_timeout_s`` is how long it waits without progress before it
    cancels an upload.
    """

    autopilot: str
    mav_autopilot: int
    mission_limit: int | None
    home_in_item0: bool
    legacy_request: bool
    atomic_upload: bool
    request_interval_s: float
    upload_timeout_s: float
    flight_sw_version: int


def vehicle_model(autopilot: str) -> VehicleModel:
    """Return the behaviour the pymavlink vehicle emulates for ``ardupilot`` or ``px4``.

    Raises
    ------
    SimVehicleError
        For any other name (``generic`` is MissionRawServer, not a pymavlink model).
    """
    if autopilot == "ardupilot":
        # ArduPilot MissionItemProtocol: resend MISSION_REQUEST every 1 s, give up after 8 s.
        return VehicleModel(
            autopilot="ardupilot",
            mav_autopilot=mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
            mission_limit=655,
            home_in_item0=True,
            legacy_request=True,
            atomic_upload=False,
            request_interval_s=1.0,
            upload_timeout_s=8.0,
            flight_sw_version=(4 << 24) | (7 << 16) | (0 << 8),
        )
    if autopilot == "px4":
        # PX4 MavlinkMissionManager: retry 250 ms, protocol timeout 5 s, 500 items on NuttX.
        return VehicleModel(
            autopilot="px4",
            mav_autopilot=mavlink2.MAV_AUTOPILOT_PX4,
            mission_limit=500,
            home_in_item0=False,
            legacy_request=False,
            atomic_upload=True,
            request_interval_s=0.25,
            upload_timeout_s=5.0,
            flight_sw_version=(1 << 24) | (16 << 16) | (0 << 8),
        )
    raise SimVehicleError(f"unknown sim-vehicle autopilot {autopilot!r}; expected one of {', '.join(AUTOPILOTS)}")


# --------------------------------------------------------------------------------------
# Transports (mavsdk connection URLs, vehicle side)
# --------------------------------------------------------------------------------------


class _Transport(Protocol):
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


class _UdpTransport:
    """UDP: ``udpin`` binds and answers the last sender, ``udpout`` sends to a fixed peer."""

    def __init__(self, sock: socket.socket, peer: tuple[str, int] | None, label: str) -> None:
        self._sock = sock
        self._peer = peer
        self._fixed_peer = peer is not None
        self._label = label

    @classmethod
    def bind(cls, host: str, port: int) -> _UdpTransport:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise SimVehicleError(f"cannot bind UDP {host}:{port}: {exc}") from exc
        bound_host, bound_port = sock.getsockname()[:2]
        return cls(sock, None, f"udpin://{bound_host}:{bound_port}")

    @classmethod
    def connect(cls, host: str, port: int) -> _UdpTransport:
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


class _TcpTransport:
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


class _SerialTransport:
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


def _open_transport(url: str) -> _Transport:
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
        return _SerialTransport(device, int(baud_text))
    host, port = _split_host_port(url, rest)
    if scheme in ("udpin", "udp"):
        return _UdpTransport.bind(host or "0.0.0.0", port)
    if scheme == "udpout":
        return _UdpTransport.connect(host, port)
    if scheme == "tcpin":
        return _TcpTransport(host, port, listen=True)
    if scheme in ("tcpout", "tcp"):
        return _TcpTransport(host, port, listen=False)
    raise SimVehicleError(f"connection URL {url!r}: unsupported scheme {scheme!r}")


class _Writer:
    """File-like adapter: pymavlink's MAVLink object writes packed messages here."""

    def __init__(self, transport: _Transport) -> None:
        self.transport = transport

    def write(self, data: bytes) -> None:
        self.transport.send(bytes(data))


# --------------------------------------------------------------------------------------
# Storage models
# --------------------------------------------------------------------------------------


def _f32(value: float) -> float:
    """Round a float to the float32 the MAVLink wire carries."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _whole_m_0_255(value: float) -> float:
    """ArduPlane NAV_WAYPOINT p2/p3: float → uint16 (negative wraps, read back 255), ≤ 255."""
    if value < 0:
        return 255.0
    return float(min(255, int(value)))


def _loiter_turns_radius(value: float) -> float:
    """LOITER_TURNS radius: sign kept, whole metres ≤ 255, above that multiples of 10 ≤ 2550."""
    magnitude = abs(value)
    stored = float(int(magnitude)) if magnitude <= 255 else float(min(2550, int(magnitude / 10) * 10))
    return math.copysign(stored, value) if stored else 0.0


def _ardupilot_store(item: StoredItem) -> StoredItem:
    """What ArduPlane reads back for an accepted mission item (formats.md §0, §4.2)."""
    frame = _ARDUPILOT_FRAME_BACK.get(item.frame, item.frame)
    z = item.z
    if item.frame != mavlink2.MAV_FRAME_MISSION:
        z = int(_f32(item.z) * 100.0) / 100.0  # Location.alt is int32 centimetres
    p1, p2, p3, p4 = item.param1, item.param2, item.param3, item.param4
    cmd = item.command
    if cmd == mavlink2.MAV_CMD_NAV_WAYPOINT:
        p1, p2, p3, p4 = 0.0, _whole_m_0_255(p2), _whole_m_0_255(p3), 0.0
    elif cmd == mavlink2.MAV_CMD_NAV_LOITER_TURNS:
        p1 = p1 if p1 < 1 else float(min(255, int(p1)))
        p3 = _loiter_turns_radius(p3)
    elif cmd == mavlink2.MAV_CMD_NAV_TAKEOFF:
        p1 = float(min(65535, int(p1))) if p1 >= 0 else 0.0  # minimum pitch, uint16 degrees
        p2, p3, p4 = 0.0, 0.0, 0.0
    elif cmd == mavlink2.MAV_CMD_NAV_LOITER_UNLIM:
        p3 = math.copysign(float(min(65535, int(abs(p3)))), p3)
    elif cmd == mavlink2.MAV_CMD_NAV_LOITER_TO_ALT:
        p2 = math.copysign(float(min(65535, int(abs(p2)))), p2)
    return replace(item, frame=frame, z=z, param1=p1, param2=p2, param3=p3, param4=p4)


def _px4_store(item: StoredItem) -> StoredItem:
    """What PX4 reads back: NAV_WAYPOINT param3 is not stored (navigator mission_item)."""
    if item.command == mavlink2.MAV_CMD_NAV_WAYPOINT:
        return replace(item, param3=0.0)
    return item


def _check_item(model: VehicleModel, item: StoredItem) -> int:
    """Return MAV_MISSION_ACCEPTED or the MAV_MISSION_RESULT the vehicle refuses with."""
    if item.mission_type != _MISSION:
        if (
            item.command
            in (
                mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            )
            and not item.param1 > 0
        ):
            return int(mavlink2.MAV_MISSION_INVALID_PARAM1)  # radius 0 is refused
        return int(mavlink2.MAV_MISSION_ACCEPTED)
    frames = _ARDUPILOT_FRAMES if model.autopilot == "ardupilot" else _PX4_FRAMES
    if item.frame not in frames:
        return int(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
    if model.autopilot == "px4" and item.command in _PX4_UNSUPPORTED_COMMANDS:
        return int(mavlink2.MAV_MISSION_UNSUPPORTED)
    params = (item.param1, item.param2, item.param3, item.param4)
    for index, value in enumerate(params):
        if math.isfinite(value):
            continue
        if index == 3 and math.isnan(value) and item.command in _NAN_P4_OK:
            continue
        return int(_INVALID_PARAM[index])
    if item.frame != mavlink2.MAV_FRAME_MISSION:
        if not -900_000_000 <= item.x <= 900_000_000:
            return int(mavlink2.MAV_MISSION_INVALID_PARAM5_X)
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return int(mavlink2.MAV_MISSION_INVALID_PARAM6_Y)
        if not math.isfinite(item.z):
            return int(mavlink2.MAV_MISSION_INVALID_PARAM7)
    return int(mavlink2.MAV_MISSION_ACCEPTED)


# --------------------------------------------------------------------------------------
# The pymavlink vehicle
# --------------------------------------------------------------------------------------


@dataclass(slots=True)
class _Upload:
    gcs: tuple[int, int]
    mission_type: int
    count: int
    next_seq: int = 0
    received: list[StoredItem] = field(default_factory=list)
    last_progress: float = 0.0
    last_request: float = 0.0


class _PymavlinkVehicle:
    def __init__(
        self,
        transport: _Transport,
        model: VehicleModel,
        *,
        home_lat_deg: float,
        home_lon_deg: float,
        home_alt_m: float,
        fault_readback_seq: int | None,
    ) -> None:
        self._transport = transport
        self._model = model
        self._mav = mavlink2.MAVLink(_Writer(transport), srcSystem=_SYSTEM_ID, srcComponent=_COMPONENT_ID)
        self._mav.robust_parsing = True
        self._home = StoredItem(
            seq=0,
            frame=mavlink2.MAV_FRAME_GLOBAL,
            command=mavlink2.MAV_CMD_NAV_WAYPOINT,
            current=0,
            autocontinue=1,
            param1=0.0,
            param2=0.0,
            param3=0.0,
            param4=0.0,
            x=round(home_lat_deg * 1e7),
            y=round(home_lon_deg * 1e7),
            z=home_alt_m,
            mission_type=_MISSION,
        )
        self._store: dict[int, list[StoredItem]] = {
            _MISSION: [self._home] if model.home_in_item0 else [],
            _FENCE: [],
            _RALLY: [],
        }
        self._upload: _Upload | None = None
        self._fault_readback_seq = fault_readback_seq
        self._gcs_seen: set[tuple[int, int]] = set()
        self._boot = time.monotonic()

    # -- sending ----------------------------------------------------------------------

    def _send(self, msg: Any) -> None:
        self._mav.send(msg)

    def _heartbeat(self) -> None:
        self._send(
            self._mav.heartbeat_encode(
                mavlink2.MAV_TYPE_FIXED_WING,
                self._model.mav_autopilot,
                mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                0,
                mavlink2.MAV_STATE_STANDBY,
            )
        )

    def _ack(self, gcs: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(gcs[0], gcs[1], result, mission_type))

    def _statustext(self, text: str, severity: int = mavlink2.MAV_SEVERITY_WARNING) -> None:
        self._send(self._mav.statustext_encode(severity, text.encode()[:50]))

    def _request(self, upload: _Upload) -> None:
        gcs = upload.gcs
        if self._model.legacy_request:  # ArduPilot MissionItemProtocol: MISSION_REQUEST for every type
            msg = self._mav.mission_request_encode(gcs[0], gcs[1], upload.next_seq, upload.mission_type)
        else:
            msg = self._mav.mission_request_int_encode(gcs[0], gcs[1], upload.next_seq, upload.mission_type)
        self._send(msg)
        upload.last_request = time.monotonic()

    def _send_item(self, gcs: tuple[int, int], item: StoredItem, *, as_int: bool) -> None:
        z = item.z
        if item.mission_type == _MISSION and item.seq == self._fault_readback_seq:
            z += 1.0  # test hook: this vehicle misreports one item on read-back
        if as_int:
            msg = self._mav.mission_item_int_encode(
                gcs[0],
                gcs[1],
                item.seq,
                item.frame,
                item.command,
                item.current,
                item.autocontinue,
                item.param1,
                item.param2,
                item.param3,
                item.param4,
                item.x,
                item.y,
                z,
                item.mission_type,
            )
        else:
            msg = self._mav.mission_item_encode(
                gcs[0],
                gcs[1],
                item.seq,
                item.frame,
                item.command,
                item.current,
                item.autocontinue,
                item.param1,
                item.param2,
                item.param3,
                item.param4,
                item.x / 1e7,
                item.y / 1e7,
                z,
                item.mission_type,
            )
        self._send(msg)

    # -- receiving --------------------------------------------------------------------

    def _for_us(self, msg: Any) -> bool:
        return getattr(msg, "target_system", 0) in (0, _SYSTEM_ID) and getattr(msg, "target_component", 0) in (
            0,
            _COMPONENT_ID,
        )

    def handle(self, msg: Any) -> None:
        kind = msg.get_type()
        gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            if gcs not in self._gcs_seen:
                self._gcs_seen.add(gcs)
                _LOG.info("ground station %d/%d seen", gcs[0], gcs[1])
            return
        if kind == "BAD_DATA" or not self._for_us(msg):
            return
        handler: Callable[[Any, tuple[int, int]], None] | None = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear,
            "COMMAND_LONG": self._on_command,
            "MISSION_ITEM": self._on_float_item,
        }.get(kind)
        if handler is not None:
            handler(msg, gcs)

    def _on_count(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        count = int(msg.count)
        name = _TYPE_NAMES.get(mtype)
        if name is None:
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
            return
        current = self._upload
        if current is not None and current.gcs != gcs:
            _LOG.warning("refusing upload from %d/%d: an upload from %d/%d is in progress", *gcs, *current.gcs)
            self._ack(gcs, mavlink2.MAV_MISSION_DENIED, mtype)
            return
        limit = self._model.mission_limit
        if mtype == _MISSION and limit is not None and count > limit:
            _LOG.warning("refusing %s upload of %d items: only %d are supported (NO_SPACE)", name, count, limit)
            if self._model.autopilot == "ardupilot":
                self._statustext(f"Only {limit} items are supported")
            self._ack(gcs, mavlink2.MAV_MISSION_NO_SPACE, mtype)
            self._upload = None
            return
        if mtype == _MISSION and not self._model.atomic_upload:
            # ArduPilot truncates at once and writes each item as it arrives (not atomic).
            self._store[mtype] = self._store[mtype][:count]
        if count == 0:
            self._commit(_Upload(gcs=gcs, mission_type=mtype, count=0))
            self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, mtype)
            return
        now = time.monotonic()
        if current is None or current.mission_type != mtype or current.count != count or current.next_seq:
            _LOG.info("%s upload of %d items started by %d/%d", name, count, *gcs)
        self._upload = _Upload(gcs=gcs, mission_type=mtype, count=count, last_progress=now)
        self._request(self._upload)

    def _on_float_item(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is not None and upload.gcs == gcs:
            # Only MISSION_ITEM_INT is supported here (formats.md §6: use the INT variant).
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, int(msg.mission_type))
            self._abort(upload, "float MISSION_ITEM received")

    def _on_item(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is None or upload.gcs != gcs or int(msg.mission_type) != upload.mission_type:
            return
        if int(msg.seq) != upload.next_seq:
            return  # duplicate or out of order: the request timer asks again
        item = StoredItem(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=int(msg.x),
            y=int(msg.y),
            z=float(msg.z),
            mission_type=upload.mission_type,
        )
        result = _check_item(self._model, item)
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            name = mavlink2.enums["MAV_MISSION_RESULT"][result].name
            _LOG.warning(
                "refusing %s item %d (frame %d, command %d): %s",
                _TYPE_NAMES[upload.mission_type],
                item.seq,
                item.frame,
                item.command,
                name,
            )
            self._ack(gcs, result, upload.mission_type)
            self._abort(upload, name)
            return
        item = self._stored_form(item)
        upload.received.append(item)
        if upload.mission_type == _MISSION and not self._model.atomic_upload:
            store = self._store[_MISSION]
            if item.seq < len(store):
                store[item.seq] = item
            else:
                store.append(item)
        _LOG.debug("%s item %d: %s", _TYPE_NAMES[upload.mission_type], item.seq, item)
        upload.next_seq += 1
        upload.last_progress = time.monotonic()
        if upload.next_seq == upload.count:
            self._commit(upload)
            self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, upload.mission_type)
            self._upload = None
        else:
            self._request(upload)

    def _stored_form(self, item: StoredItem) -> StoredItem:
        if item.mission_type != _MISSION:
            return item
        if self._model.autopilot == "ardupilot":
            if item.seq == 0:
                return self._home  # ArduPilot: item 0 is always home
            return _ardupilot_store(item)
        return _px4_store(item)

    def _commit(self, upload: _Upload) -> None:
        mtype = upload.mission_type
        if mtype == _MISSION and self._model.home_in_item0 and upload.count == 0:
            self._store[mtype] = [self._home]
        elif mtype != _MISSION or self._model.atomic_upload:
            self._store[mtype] = list(upload.received)
        self._log_received(mtype)

    def _log_received(self, mtype: int) -> None:
        items = self._store[mtype]
        name = _TYPE_NAMES[mtype]
        _LOG.info("%s upload accepted: %d items", name, len(items))
        for item in items:
            if mtype == _FENCE and item.command == mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
                _LOG.info(
                    "  fence %d: exclusion circle r=%.1f m at %.7f, %.7f",
                    item.seq,
                    item.param1,
                    item.x / 1e7,
                    item.y / 1e7,
                )
            elif mtype == _FENCE and item.command in (
                mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            ):
                excl = item.command == mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
                kind = "exclusion" if excl else "inclusion"
                _LOG.info(
                    "  fence %d: %s polygon vertex (of %d) at %.7f, %.7f",
                    item.seq,
                    kind,
                    round(item.param1),
                    item.x / 1e7,
                    item.y / 1e7,
                )
            elif mtype == _MISSION and self._model.home_in_item0 and item.seq == 0:
                _LOG.info("  item 0: home %.7f, %.7f, %.2f m AMSL", item.x / 1e7, item.y / 1e7, item.z)
            else:
                _LOG.info(
                    "  %s %d: cmd %d frame %d p=(%g, %g, %g, %g) %.7f, %.7f, %.2f m",
                    name,
                    item.seq,
                    item.command,
                    item.frame,
                    item.param1,
                    item.param2,
                    item.param3,
                    item.param4,
                    item.x / 1e7,
                    item.y / 1e7,
                    item.z,
                )

    def _abort(self, upload: _Upload, reason: str) -> None:
        name = _TYPE_NAMES[upload.mission_type]
        if upload.mission_type == _MISSION and not self._model.atomic_upload:
            store = self._store[_MISSION]
            _LOG.warning(
                "%s upload aborted after %d of %d items (%s); the stored mission now holds "
                "%d items, a mix of the new and the previous mission",
                name,
                upload.next_seq,
                upload.count,
                reason,
                len(store),
            )
        else:
            _LOG.warning(
                "%s upload aborted after %d of %d items (%s); the previous %s is kept",
                name,
                upload.next_seq,
                upload.count,
                reason,
                name,
            )
        self._upload = None

    def _on_request_list(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        if mtype not in self._store:
            self._ack(gcs, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
            return
        count = len(self._store[mtype])
        _LOG.info("%s download by %d/%d: %d items", _TYPE_NAMES[mtype], *gcs, count)
        self._send(self._mav.mission_count_encode(gcs[0], gcs[1], count, mtype))

    def _on_request(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        items = self._store.get(mtype)
        if items is None or not 0 <= int(msg.seq) < len(items):
            self._ack(gcs, mavlink2.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        self._send_item(gcs, items[int(msg.seq)], as_int=msg.get_type() == "MISSION_REQUEST_INT")

    def _on_ack(self, msg: Any, gcs: tuple[int, int]) -> None:
        upload = self._upload
        if upload is not None and upload.gcs == gcs and int(msg.type) == mavlink2.MAV_MISSION_OPERATION_CANCELLED:
            self._abort(upload, "cancelled by the ground station")

    def _on_clear(self, msg: Any, gcs: tuple[int, int]) -> None:
        mtype = int(msg.mission_type)
        types = list(self._store) if mtype == mavlink2.MAV_MISSION_TYPE_ALL else [mtype]
        for t in types:
            if t in self._store:
                self._store[t] = [self._home] if (t == _MISSION and self._model.home_in_item0) else []
                _LOG.info("%s cleared by %d/%d", _TYPE_NAMES[t], *gcs)
        self._ack(gcs, mavlink2.MAV_MISSION_ACCEPTED, mtype)

    def _on_command(self, msg: Any, gcs: tuple[int, int]) -> None:
        command = int(msg.command)
        wants_version = command == mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES or (
            command == mavlink2.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        )
        result = mavlink2.MAV_RESULT_ACCEPTED if wants_version else mavlink2.MAV_RESULT_UNSUPPORTED
        self._send(self._mav.command_ack_encode(command, result, 0, 0, gcs[0], gcs[1]))
        if wants_version:
            capabilities = (
                mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            )
            self._send(
                self._mav.autopilot_version_encode(
                    capabilities,
                    self._model.flight_sw_version,
                    0,
                    0,
                    0,
                    [0] * 8,
                    [0] * 8,
                    [0] * 8,
                    0,
                    0,
                    0,
                )
            )

    # -- main loop --------------------------------------------------------------------

    def _tick(self, now: float) -> None:
        upload = self._upload
        if upload is None:
            return
        if now - upload.last_progress > self._model.upload_timeout_s:
            if self._model.autopilot == "ardupilot":
                self._statustext("Mission upload timeout")
            self._ack(upload.gcs, mavlink2.MAV_MISSION_OPERATION_CANCELLED, upload.mission_type)
            self._abort(upload, "timeout")
        elif now - upload.last_request >= self._model.request_interval_s:
            self._request(upload)

    def run(self, stop_event: threading.Event) -> None:
        next_heartbeat = 0.0
        while not stop_event.is_set():
            now = time.monotonic()
            if now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = now + 1.0
            self._tick(now)
            data = self._transport.recv(0.05)
            if data:
                for msg in self._mav.parse_buffer(data) or ():
                    self.handle(msg)


# --------------------------------------------------------------------------------------
# The MissionRawServer vehicle (generic)
# --------------------------------------------------------------------------------------


def _run_mission_raw_server(url: str, stop_event: threading.Event, ready: Callable[[str], None]) -> None:
    # Imported here: only the generic vehicle needs mavsdk's native library.
    from mavsdk.component_type import ComponentType
    from mavsdk.mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.mission_raw_server import (
        MissionRawServer,
        MissionRawServerResult,
    )

    from gcsplan.upload.session import route_mavsdk_log

    route_mavsdk_log()
    config = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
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
            kind = _TYPE_NAMES.get(items[0].mission_type, "?") if items else "mission"
            _LOG.info("%s upload accepted: %d items", kind, len(items))
            for item in items:
                _LOG.info(
                    "  %s %d: cmd %d frame %d p=(%g, %g, %g, %g) %.7f, %.7f, %.2f m",
                    kind,
                    item.seq,
                    item.command,
                    item.frame,
                    item.param1,
                    item.param2,
                    item.param3,
                    item.param4,
                    item.x / 1e7,
                    item.y / 1e7,
                    item.z,
                )

        handle = server.subscribe_incoming_mission(on_mission)
        ready(url)
        while not stop_event.wait(0.25):
            pass
        server.unsubscribe_incoming_mission(handle)
    finally:
        instance.destroy()


# --------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------


def _run_with_transport(
    transport: _Transport,
    autopilot: str,
    *,
    home_lat_deg: float,
    home_lon_deg: float,
    home_alt_m: float,
    stop_event: threading.Event,
    fault_readback_seq: int | None,
    ready: Callable[[str], None],
) -> None:
    model = vehicle_model(autopilot)
    vehicle = _PymavlinkVehicle(
        transport,
        model,
        home_lat_deg=home_lat_deg,
        home_lon_deg=home_lon_deg,
        home_alt_m=home_alt_m,
        fault_readback_seq=fault_readback_seq,
    )
    try:
        ready(transport.describe())
        vehicle.run(stop_event)
    finally:
        transport.close()


def run_sim_vehicle(
    url: str,
    autopilot: str = "ardupilot",
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    stop_event: threading.Event | None = None,
    fault_readback_seq: int | None = None,
    ready: Callable[[str], None] | None = None,
) -> None:
    """Run the simulated vehicle on ``url`` until ``stop_event`` is set.

    Parameters
    ----------
    url : str
        mavsdk-style connection URL for the vehicle's end of the link: ``udpin://HOST:PORT``
        (listen; a ground station then uses ``udpout://HOST:PORT``), ``udpout://HOST:PORT``,
        ``tcpin://HOST:PORT``, ``tcpout://HOST:PORT`` or ``serial:///dev/ttyUSB0:57600``.
    autopilot : str
        ``"ardupilot"``, ``"px4"`` (pymavlink vehicle) or ``"generic"`` (MissionRawServer).
    home_lat_deg, home_lon_deg : float
        Home position in degrees (ArduPilot puts it in mission item 0).
    home_alt_m : float
        Home altitude in metres AMSL.
    stop_event : threading.Event, optional
        Set it to stop the vehicle; ``None`` runs until the process ends.
    fault_readback_seq : int, optional
        Test hook (pymavlink vehicles only): report mission item ``seq`` 1 m too high on
        read-back, so that a ground station's comparison must fail.
    ready : callable, optional
        Called with a description of the bound endpoint once the vehicle is listening.

    Raises
    ------
    SimVehicleError
        If the URL is malformed, the port cannot be opened or the autopilot is unknown.
    """
    if autopilot not in AUTOPILOTS:
        raise SimVehicleError(f"unknown sim-vehicle autopilot {autopilot!r}; expected one of {', '.join(AUTOPILOTS)}")
    stop = stop_event if stop_event is not None else threading.Event()
    notify = ready if ready is not None else (lambda _endpoint: None)
    if autopilot == "generic":
        if fault_readback_seq is not None:
            raise SimVehicleError("fault_readback_seq needs --autopilot ardupilot or px4")
        _run_mission_raw_server(url, stop, notify)
        return
    _run_with_transport(
        _open_transport(url),
        autopilot,
        home_lat_deg=home_lat_deg,
        home_lon_deg=home_lon_deg,
        home_alt_m=home_alt_m,
        stop_event=stop,
        fault_readback_seq=fault_readback_seq,
        ready=notify,
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def start_sim_vehicle_in_thread(
    autopilot: str = "ardupilot",
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    fault_readback_seq: int | None = None,
    start_timeout_s: float = 5.0,
) -> Iterator[str]:
    """Run a simulated vehicle in a background thread on a free loopback UDP port.

    Yields the URL a ground station connects with (``udpout://127.0.0.1:PORT``); the vehicle
    stops when the ``with`` block ends.

    Examples
    --------
    >>> with start_sim_vehicle_in_thread("px4") as url:  # doctest: +SKIP
    ...     report = upload_package_sync(package, url)
    """
    stop = threading.Event()
    started = threading.Event()
    failure: list[BaseException] = []

    def on_ready(_endpoint: str) -> None:
        started.set()

    if autopilot == "generic":
        port = _free_udp_port()

        def target() -> None:
            try:
                run_sim_vehicle(f"udpin://127.0.0.1:{port}", "generic", stop_event=stop, ready=on_ready)
            except BaseException as exc:  # handed to the caller's thread below
                failure.append(exc)
                started.set()

    else:
        model_check = vehicle_model(autopilot)  # fail early on a bad name
        del model_check
        transport = _UdpTransport.bind("127.0.0.1", 0)  # bound here: no port race
        port = transport.port

        def target() -> None:
            try:
                _run_with_transport(
                    transport,
                    autopilot,
                    home_lat_deg=home_lat_deg,
                    home_lon_deg=home_lon_deg,
                    home_alt_m=home_alt_m,
                    stop_event=stop,
                    fault_readback_seq=fault_readback_seq,
                    ready=on_ready,
                )
            except BaseException as exc:
                failure.append(exc)
                started.set()

    thread = threading.Thread(target=target, name=f"sim-vehicle-{autopilot}", daemon=True)
    thread.start()
    try:
        if not started.wait(start_timeout_s):
            raise SimVehicleError(f"simulated {autopilot} vehicle did not start within {start_timeout_s} s")
        if failure:
            raise SimVehicleError(f"simulated {autopilot} vehicle failed to start: {failure[0]}") from failure[0]
        yield f"udpout://127.0.0.1:{port}"
    finally:
        stop.set()
        thread.join(timeout=5.0)


def sim_vehicle_main(
    url: str,
    autopilot: str = "ardupilot",
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    fault_readback_seq: int | None = None,
) -> int:
    """Run the vehicle in the foreground until SIGINT/SIGTERM; return the exit code.

    Prints one line ``sim-vehicle ready: ...`` on stdout once listening; logs what it
    receives through :mod:`logging` (``gcsplan.simvehicle``).

    Returns
    -------
    int
        0 after an interrupt, 1 if the vehicle could not start (message on stderr).
    """
    stop = threading.Event()

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}

    def on_ready(endpoint: str) -> None:
        print(f"sim-vehicle ready: autopilot={autopilot} endpoint={endpoint}", flush=True)

    try:
        run_sim_vehicle(
            url,
            autopilot,
            home_lat_deg=home_lat_deg,
            home_lon_deg=home_lon_deg,
            home_alt_m=home_alt_m,
            stop_event=stop,
            fault_readback_seq=fault_readback_seq,
            ready=on_ready,
        )
    except SimVehicleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    _LOG.info("sim-vehicle stopped")
    return 0


def build_arg_parser() -> argparse.ArgumentParser:
    """Arguments of ``gcsplan sim-vehicle`` (also ``python -m gcsplan.simvehicle``)."""
    parser = argparse.ArgumentParser(
        prog="gcsplan sim-vehicle",
        description="Simulated vehicle that accepts missions and fences (MAVLink mission protocol).",
    )
    add_sim_vehicle_arguments(parser)
    return parser


def add_sim_vehicle_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``sim-vehicle`` options to ``parser`` (for the main CLI's subparser)."""
    parser.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="vehicle end of the link, e.g. udpin://127.0.0.1:14540 (a ground station then "
        "connects with udpout://127.0.0.1:14540), udpout://127.0.0.1:14550, tcpin://127.0.0.1:5760",
    )
    parser.add_argument(
        "--autopilot",
        choices=AUTOPILOTS,
        default="ardupilot",
        help="autopilot to behave like (default: ardupilot); generic = mavsdk MissionRawServer",
    )
    parser.add_argument(
        "--home-lat-deg", type=float, default=DEFAULT_HOME_LAT_DEG, metavar="DEG", help="home latitude, degrees"
    )
    parser.add_argument(
        "--home-lon-deg", type=float, default=DEFAULT_HOME_LON_DEG, metavar="DEG", help="home longitude, degrees"
    )
    parser.add_argument(
        "--home-alt-m", type=float, default=DEFAULT_HOME_ALT_M, metavar="M", help="home altitude, metres AMSL"
    )
    parser.add_argument(
        "--fault-readback-seq",
        type=int,
        default=None,
        metavar="SEQ",
        help=argparse.SUPPRESS,  # test hook: misreport mission item SEQ on read-back
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log every item received")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m gcsplan.simvehicle --connect URL [--autopilot ...]``."""
    args = build_arg_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        stream=sys.stderr,
        format="%(asctime)s %(name)s: %(message)s",
    )
    if not args.verbose:
        logging.getLogger("gcsplan.mavsdk").setLevel(logging.WARNING)
    return sim_vehicle_main(
        args.connect,
        args.autopilot,
        home_lat_deg=args.home_lat_deg,
        home_lon_deg=args.home_lon_deg,
        home_alt_m=args.home_alt_m,
        fault_readback_seq=args.fault_readback_seq,
    )


if __name__ == "__main__":
    sys.exit(main())
