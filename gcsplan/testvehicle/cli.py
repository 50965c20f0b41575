"""Command line of the simulated vehicle: ``gcsplan sim-vehicle`` and ``python -m gcsplan.testvehicle``.

``--connect URL --autopilot ardupilot|px4|generic`` runs a vehicle that accepts missions and
fences, serves them back, logs what it received and runs until interrupted.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Mapping, Sequence
from typing import Any

from gcsplan.settings import Autopilot
from gcsplan.testvehicle.model import (
    AUTOPILOTS,
    DEFAULT_HOME_ALT_M,
    DEFAULT_HOME_LAT_DEG,
    DEFAULT_HOME_LON_DEG,
    SimVehicleError,
)
from gcsplan.testvehicle.params import parse_param_assignment
from gcsplan.testvehicle.run import run_sim_vehicle

__all__ = ["add_sim_vehicle_arguments", "build_arg_parser", "main", "sim_vehicle_main"]

_LOG = logging.getLogger("gcsplan.testvehicle")


def sim_vehicle_main(
    url: str,
    autopilot: str = Autopilot.ARDUPILOT,
    *,
    home_lat_deg: float = DEFAULT_HOME_LAT_DEG,
    home_lon_deg: float = DEFAULT_HOME_LON_DEG,
    home_alt_m: float = DEFAULT_HOME_ALT_M,
    fault_readback_seq: int | None = None,
    params: Mapping[str, float] | None = None,
    param_protocol: bool = True,
) -> int:
    """Run the vehicle in the foreground until SIGINT/SIGTERM; return the exit code.

    ``params`` (values instead of the stock parameters) and ``param_protocol``: as
    :func:`~gcsplan.testvehicle.run.run_sim_vehicle`.

    Prints one line ``sim-vehicle ready: ...`` on stdout once listening; logs what it
    receives through :mod:`logging` (``gcsplan.testvehicle``).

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
            params=params,
            param_protocol=param_protocol,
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
    """Arguments of ``gcsplan sim-vehicle`` (also ``python -m gcsplan.testvehicle``)."""
    parser = argparse.ArgumentParser(
        prog="gcsplan sim-vehicle",
        description="Simulated vehicle that accepts missions and fences (MAVLink mission protocol).",
    )
    add_sim_vehicle_arguments(parser)
    add_param_arguments(parser)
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
        default=Autopilot.ARDUPILOT.value,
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


def add_param_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--param NAME=VALUE`` and ``--no-params`` (``python -m gcsplan.testvehicle``)."""
    parser.add_argument(
        "--param",
        action="append",
        type=_param_type,
        default=[],
        metavar="NAME=VALUE",
        help="start with this parameter value instead of the stock one (repeatable), e.g. NAVL1_PERIOD=25; "
        "the vehicle serves the parameters an upload compares (ardupilot / px4)",
    )
    parser.add_argument(
        "--no-params",
        action="store_true",
        help="answer no parameter request (a vehicle without the parameter protocol)",
    )


def _param_type(text: str) -> tuple[str, float]:
    try:
        return parse_param_assignment(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m gcsplan.testvehicle --connect URL [--autopilot ...]``."""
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
        params=dict(args.param),
        param_protocol=not args.no_params,
    )
