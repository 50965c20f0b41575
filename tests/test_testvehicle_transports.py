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


# --------------------------------------------------------------------------------------------
# The parameter protocol (gcsplan.testvehicle.params)
# --------------------------------------------------------------------------------------------


def _param_values(mav: object, *, until: int, timeout_s: float = 5.0) -> list[object]:
    """PARAM_VALUE messages received until ``until`` of them came (or ``timeout_s`` passed)."""
    got: list[object] = []
    end = time.monotonic() + timeout_s
    while len(got) < until and time.monotonic() < end:
        m = mav.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)  # type: ignore[attr-defined]
        if m is not None:
            got.append(m)
    return got


@contextlib.contextmanager
def _gcs(url: str) -> Iterator[object]:
    from pymavlink import mavutil

    mav = mavutil.mavlink_connection(url.replace("udpout://", "udpout:"), source_system=245, source_component=190)
    try:
        mav.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert mav.wait_heartbeat(timeout=5) is not None
        yield mav
    finally:
        mav.close()


def test_the_ardupilot_vehicle_serves_reads_and_sets_its_parameters() -> None:
    from gcsplan.testvehicle import start_sim_vehicle_in_thread
    from gcsplan.upload.vehicle_params import parameter_names

    names = sorted((*parameter_names("ardupilot"), "SYSID_THISMAV"))
    with start_sim_vehicle_in_thread("ardupilot", params={"NAVL1_PERIOD": 25.0}) as url, _gcs(url) as mav:
        m = mav.mav  # type: ignore[attr-defined]
        m.param_request_list_send(1, 1)
        listed = {str(v.param_id): v for v in _param_values(mav, until=len(names))}
        assert sorted(listed) == names
        assert sorted(int(v.param_index) for v in listed.values()) == list(range(len(names)))
        assert {int(v.param_count) for v in listed.values()} == {len(names)}
        assert listed["NAVL1_PERIOD"].param_value == 25.0  # the --param value
        assert listed["AIRSPEED_CRUISE"].param_value == 22.0 and listed["ROLL_LIMIT_DEG"].param_value == 65.0
        # ArduPilot's AP_Int16 travels cast to float; the float32 store rounds 0.02
        assert (listed["WP_RADIUS"].param_type, listed["WP_RADIUS"].param_value) == (
            mavlink2.MAV_PARAM_TYPE_INT16, 50.0)
        assert listed["NAVL1_XTRACK_I"].param_type == mavlink2.MAV_PARAM_TYPE_REAL32
        assert listed["NAVL1_XTRACK_I"].param_value == pytest.approx(0.02, rel=1e-7)
        m.param_request_read_send(1, 1, b"", 0)  # by index
        assert [str(v.param_id) for v in _param_values(mav, until=1)] == [names[0]]
        m.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)  # unknown: not answered (as ArduPilot)
        assert _param_values(mav, until=1, timeout_s=0.5) == []
        m.param_set_send(1, 1, b"WP_RADIUS", 60.4, mavlink2.MAV_PARAM_TYPE_INT16)
        echo = _param_values(mav, until=1)
        assert [(str(v.param_id), v.param_value) for v in echo] == [("WP_RADIUS", 60.0)]  # an integer
        m.param_request_read_send(1, 1, b"WP_RADIUS", -1)
        assert [v.param_value for v in _param_values(mav, until=1)] == [60.0]


def test_the_px4_vehicle_sends_integers_bytewise() -> None:
    from gcsplan.sitl.px4_flight import connect_px4, read_px4_params, set_px4_params
    from gcsplan.testvehicle import start_sim_vehicle_in_thread

    with start_sim_vehicle_in_thread("px4") as url:
        mav = connect_px4(url.replace("udpout://", "udpout:"), timeout_s=10.0)
        try:
            got = read_px4_params(mav, ("MAV_SYS_ID", "NPFG_PERIOD", "FW_R_LIM", "NAV_ACC_RAD", "FW_AIRSPD_TRIM"))
            assert got == {"MAV_SYS_ID": 1.0, "NPFG_PERIOD": 10.0, "FW_R_LIM": 50.0, "NAV_ACC_RAD": 10.0,
                           "FW_AIRSPD_TRIM": 22.0}
            mav.mav.param_request_read_send(1, 1, b"MAV_SYS_ID", -1)
            raw = _param_values(mav, until=1)
            assert raw and raw[0].param_type == mavlink2.MAV_PARAM_TYPE_INT32  # type: ignore[attr-defined]
            assert 0.0 < raw[0].param_value < 1e-40  # type: ignore[attr-defined]  # the int's bytes, not 1.0
            assert set_px4_params(mav, {"MAV_SYS_ID": 7, "NAV_ACC_RAD": 12.5}) == {"MAV_SYS_ID": 7.0,
                                                                                  "NAV_ACC_RAD": 12.5}
            assert read_px4_params(mav, ("MAV_SYS_ID",)) == {"MAV_SYS_ID": 7.0}
        finally:
            mav.close()


def test_a_parameter_the_vehicle_lacks_is_refused_at_start() -> None:
    import subprocess
    import sys
    from pathlib import Path

    from gcsplan.testvehicle import start_sim_vehicle_in_thread

    repo = Path(__file__).resolve().parent.parent
    env = {"PYTHONPATH": str(repo), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "gcsplan.testvehicle", "--connect", "udpin://127.0.0.1:0",
                           "--autopilot", "px4", "--param", "NAVL1_PERIOD=25"],
                          capture_output=True, text=True, timeout=60, cwd=repo, env=env)
    assert proc.returncode == 1
    assert proc.stderr.startswith("error: --param NAVL1_PERIOD: the simulated px4 vehicle has no such parameter; "
                                  "expected one of FW_AIRSPD_TRIM, FW_PN_R_SLEW_MAX, FW_R_LIM, MAV_SYS_ID, ")
    proc = subprocess.run([sys.executable, "-m", "gcsplan.testvehicle", "--connect", "udpin://127.0.0.1:0",
                           "--param", "NAVL1_PERIOD"], capture_output=True, text=True, timeout=60, cwd=repo, env=env)
    assert proc.returncode == 2 and "--param 'NAVL1_PERIOD': expected NAME=NUMBER" in proc.stderr
    with pytest.raises(SimVehicleError, match=r"the generic vehicle .* has no parameters"), \
            start_sim_vehicle_in_thread("generic", params={"NAVL1_PERIOD": 25.0}):
        pass
