"""Run a simulated vehicle: in the foreground (:func:`run_sim_vehicle`) or in a background
thread on a free loopback port (:func:`start_sim_vehicle_in_thread`, for tests and ``gcsplan run``).

``ardupilot`` / ``px4`` are the pymavlink vehicle (:mod:`gcsplan.testvehicle.pymavlink_vehicle`),
``generic`` is mavsdk's MissionRawServer (:mod:`gcsplan.testvehicle.raw_server`).
"""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence

from gcsplan.settings import Autopilot
from gcsplan.testvehicle.model import (
    DEFAULT_HOME_ALT_M,
    DEFAULT_HOME_LAT_DEG,
    DEFAULT_HOME_LON_DEG,
    SimVehicleError,
    check_autopilot,
)
from gcsplan.testvehicle.params import SimParameter, stock_parameters
from gcsplan.testvehicle.pymavlink_vehicle import run_pymavlink_vehicle
from gcsplan.testvehicle.raw_server import run_mission_raw_server
from gcsplan.testvehicle.transports import Transport, UdpTransport, open_transport

__all__ = ["run_sim_vehicle", "start_sim_vehicle_in_thread"]


def run_sim_vehicle(
    url: str,
    autopilot: str = Autopilot.ARDUPILOT,
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    stop_event: threading.Event | None = None,
    fault_readback_seq: int | None = None,
    ready: Callable[[str], None] | None = None,
    params: Mapping[str, float] | None = None,
    param_protocol: bool = True,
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
    params : mapping, optional
        Parameter values instead of the stock ones (:func:`~gcsplan.testvehicle.params.stock_parameters`),
        e.g. ``{"NAVL1_PERIOD": 25.0}``; ardupilot / px4 only.
    param_protocol : bool
        False: the vehicle answers no parameter request (a vehicle without a parameter protocol).

    Raises
    ------
    SimVehicleError
        If the URL is malformed, the port cannot be opened, the autopilot is unknown or a parameter in
        ``params`` is not the vehicle's.
    """
    check_autopilot(autopilot)
    stop = stop_event if stop_event is not None else threading.Event()
    notify = ready if ready is not None else (lambda _endpoint: None)
    if autopilot == Autopilot.GENERIC and fault_readback_seq is not None:
        raise SimVehicleError("fault_readback_seq needs --autopilot ardupilot or px4")
    parameters = _parameters(autopilot, params, param_protocol)
    _run_vehicle(url, autopilot, (home_lat_deg, home_lon_deg, home_alt_m), stop, fault_readback_seq, notify,
                 parameters)


def _parameters(autopilot: str, params: Mapping[str, float] | None, param_protocol: bool
                ) -> tuple[SimParameter, ...] | None:
    """What the vehicle serves (None: no parameter protocol); raises SimVehicleError for a bad ``params``."""
    values = stock_parameters(autopilot, params)
    return values if param_protocol else None


def _run_vehicle(
    endpoint: str | Transport,
    autopilot: str,
    home: tuple[float, float, float],
    stop: threading.Event,
    fault_readback_seq: int | None,
    ready: Callable[[str], None],
    parameters: Sequence[SimParameter] | None,
) -> None:
    """MissionRawServer on a URL (generic), or the pymavlink vehicle on a URL or an open transport."""
    if autopilot == Autopilot.GENERIC:
        run_mission_raw_server(str(endpoint), stop, ready)
        return
    run_pymavlink_vehicle(
        open_transport(endpoint) if isinstance(endpoint, str) else endpoint,
        autopilot,
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_m=home[2],
        stop_event=stop,
        fault_readback_seq=fault_readback_seq,
        ready=ready,
        parameters=parameters,
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def start_sim_vehicle_in_thread(
    autopilot: str = Autopilot.ARDUPILOT,
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    fault_readback_seq: int | None = None,
    start_timeout_s: float = 5.0,
    params: Mapping[str, float] | None = None,
    param_protocol: bool = True,
) -> Iterator[str]:
    """Run a simulated vehicle in a background thread on a free loopback UDP port.

    Yields the URL a ground station connects with (``udpout://127.0.0.1:PORT``); the vehicle
    stops when the ``with`` block ends. ``params`` / ``param_protocol``: as :func:`run_sim_vehicle`.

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

    check_autopilot(autopilot)
    parameters = _parameters(autopilot, params, param_protocol)  # before a port is bound: a bad name fails here
    endpoint: str | Transport
    if autopilot == Autopilot.GENERIC:
        port = _free_udp_port()
        endpoint, fault = f"udpin://127.0.0.1:{port}", None  # the generic vehicle has no fault hook
    else:
        transport = UdpTransport.bind("127.0.0.1", 0)  # bound here: no port race
        endpoint, port, fault = transport, transport.port, fault_readback_seq
    home = (home_lat_deg, home_lon_deg, home_alt_m)

    def target() -> None:
        try:
            _run_vehicle(endpoint, autopilot, home, stop, fault, on_ready, parameters)
        except BaseException as exc:  # handed to the caller's thread below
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
