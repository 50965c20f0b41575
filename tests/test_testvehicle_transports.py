"""The test vehicle's links (gcsplan.testvehicle.transports, on pymavlink's mavutil), over loopback.

Every port comes from binding port 0; the peers are plain sockets, so what is checked is what a ground
station sees: which address the vehicle answers, that a stream peer can leave and another come.
"""

from __future__ import annotations

import contextlib
import importlib.util
import socket
import threading
import time
from collections.abc import Iterator

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.testvehicle import SimVehicleError, run_sim_vehicle
from gcsplan.testvehicle.transports import TcpTransport, Transport, UdpTransport, open_transport


def _recv(transport: Transport, deadline_s: float = 5.0) -> bytes:
    """The next bytes ``transport`` receives (fails after ``deadline_s``)."""
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        data = transport.recv(0.05)
        if data:
            return data
    raise AssertionError("nothing received")


def _free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.mark.parametrize(("url", "expected"), [
    ("127.0.0.1:14540", "connection URL '127.0.0.1:14540' has no scheme; use udpin://, udpout://, tcpin://"),
    ("udpin://127.0.0.1", "connection URL 'udpin://127.0.0.1' needs HOST:PORT, e.g. udpin://127.0.0.1:14540"),
    ("udpin://127.0.0.1:port", "connection URL 'udpin://127.0.0.1:port': port 'port' is not a number"),
    ("tcpin://127.0.0.1:70000", "connection URL 'tcpin://127.0.0.1:70000': port 70000 is outside 0..65535"),
    ("quic://127.0.0.1:14540", "connection URL 'quic://127.0.0.1:14540': unsupported scheme 'quic'"),
    ("serial:///dev/ttyUSB0", "connection URL 'serial:///dev/ttyUSB0': expected serial:///dev/ttyUSB0:57600"),
])
def test_a_bad_url_is_refused_with_the_url_and_what_is_expected(url: str, expected: str) -> None:
    with pytest.raises(SimVehicleError) as info:
        open_transport(url)
    assert str(info.value).startswith(expected)


def test_a_udp_port_in_use_is_refused() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        with pytest.raises(SimVehicleError, match=f"cannot bind UDP 127.0.0.1:{port}: "):
            open_transport(f"udpin://127.0.0.1:{port}")


def test_udpin_answers_the_last_sender_only() -> None:
    vehicle = UdpTransport.bind("127.0.0.1", 0)
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert vehicle.describe() == f"udpin://127.0.0.1:{vehicle.port}"
        vehicle.send(b"nobody")  # nobody has talked to it yet: nothing is sent, nothing fails
        for sock in (a, b):
            sock.settimeout(5.0)
            sock.bind(("127.0.0.1", 0))
        a.sendto(b"from a", ("127.0.0.1", vehicle.port))
        assert _recv(vehicle) == b"from a"
        vehicle.send(b"to a")
        assert a.recvfrom(100)[0] == b"to a"
        b.sendto(b"from b", ("127.0.0.1", vehicle.port))
        assert _recv(vehicle) == b"from b"
        vehicle.send(b"to b")
        assert b.recvfrom(100)[0] == b"to b"
        a.settimeout(0.3)
        with pytest.raises(TimeoutError):
            a.recvfrom(100)  # a spoke first: it no longer gets the answers
    finally:
        a.close()
        b.close()
        vehicle.close()


def test_udpout_sends_to_its_peer_and_hears_it() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(5.0)
        port = gcs.getsockname()[1]
        vehicle = open_transport(f"udpout://127.0.0.1:{port}")
        try:
            assert vehicle.describe() == f"udpout://127.0.0.1:{port}"
            vehicle.send(b"heartbeat")
            data, address = gcs.recvfrom(100)
            assert data == b"heartbeat"
            gcs.sendto(b"request", address)
            assert _recv(vehicle) == b"request"
        finally:
            vehicle.close()


def test_tcpin_serves_one_ground_station_after_another() -> None:
    port = _free_tcp_port()
    vehicle = open_transport(f"tcpin://127.0.0.1:{port}")
    try:
        assert vehicle.describe() == f"tcpin://127.0.0.1:{port}"
        for name in (b"first", b"second"):
            with socket.create_connection(("127.0.0.1", port), timeout=5.0) as gcs:
                gcs.sendall(name)
                assert _recv(vehicle) == name
                vehicle.send(b"ack " + name)
                assert gcs.recv(100) == b"ack " + name
            assert vehicle.recv(0.2) is None  # the peer left: back to listening
            vehicle.send(b"to nobody")  # no peer: nothing is sent, nothing fails
    finally:
        vehicle.close()


def test_tcpout_connects_when_the_ground_station_listens_and_reconnects(capfd: pytest.CaptureFixture[str]) -> None:
    port = _free_tcp_port()
    vehicle = TcpTransport("127.0.0.1", port, listen=False)
    try:
        assert vehicle.recv(0.05) is None  # nobody listens yet: no error, it tries again later
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as server:
            server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            server.bind(("127.0.0.1", port))
            server.listen(1)
            server.settimeout(5.0)
            for name in (b"first", b"second"):
                accepted: list[socket.socket] = []
                acceptor = threading.Thread(target=lambda got=accepted: got.append(server.accept()[0]))
                acceptor.start()
                end = time.monotonic() + 5.0
                while acceptor.is_alive() and time.monotonic() < end:
                    vehicle.recv(0.05)  # (re)connects at most once a second
                acceptor.join(5.0)
                with accepted[0] as gcs:
                    gcs.settimeout(5.0)
                    vehicle.send(b"hello " + name)
                    assert gcs.recv(100) == b"hello " + name
                    gcs.sendall(name)
                    assert _recv(vehicle) == name
                assert vehicle.recv(0.2) is None  # the peer closed: the vehicle reconnects
    finally:
        vehicle.close()
    assert vehicle.describe() == f"tcpout://127.0.0.1:{port}"
    assert "EOF on TCP socket" not in capfd.readouterr().out  # pymavlink's own print is silenced


@pytest.mark.skipif(importlib.util.find_spec("serial") is not None, reason="pyserial is installed")
def test_serial_without_pyserial_says_what_to_install() -> None:
    with pytest.raises(SimVehicleError, match=r"a serial sim-vehicle needs pyserial \(pip install pyserial\)"):
        open_transport("serial:///dev/ttyUSB0:57600")


@contextlib.contextmanager
def _vehicle_thread(url: str) -> Iterator[None]:
    stop, ready = threading.Event(), threading.Event()
    thread = threading.Thread(target=run_sim_vehicle, args=(url, "px4"),
                              kwargs={"stop_event": stop, "ready": lambda _endpoint: ready.set()}, daemon=True)
    thread.start()
    try:
        assert ready.wait(10.0), "the vehicle did not start"
        yield
    finally:
        stop.set()
        thread.join(5.0)


def test_the_vehicle_answers_the_mission_protocol_over_tcp() -> None:
    port = _free_tcp_port()
    with _vehicle_thread(f"tcpin://127.0.0.1:{port}"), \
            socket.create_connection(("127.0.0.1", port), timeout=5.0) as gcs:
        mav = mavlink2.MAVLink(None, srcSystem=245, srcComponent=190)
        gcs.sendall(mav.mission_request_list_encode(1, 1, mavlink2.MAV_MISSION_TYPE_MISSION).pack(mav))
        kinds: list[str] = []
        end = time.monotonic() + 5.0
        while not {"HEARTBEAT", "MISSION_COUNT"} <= set(kinds) and time.monotonic() < end:  # 1 Hz heartbeat
            for msg in mav.parse_buffer(gcs.recv(4096)) or ():
                kinds.append(msg.get_type())
                if msg.get_type() == "MISSION_COUNT":
                    assert msg.count == 0  # PX4 keeps no home item
        assert "HEARTBEAT" in kinds and "MISSION_COUNT" in kinds
