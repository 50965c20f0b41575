"""``gcsplan serve``: its options and its body (the command line keeps a few lines of it).

The server is uvicorn on a socket bound here (so a port 0 becomes a real one before the URL is printed),
running :func:`gcsplan.serve.server.create_app` until Ctrl-C.
"""

from __future__ import annotations

import argparse
import socket
import sys
import threading

from gcsplan.settings import Autopilot

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a port number in 0..65535 (0: any free port), got {text!r}")
    return value


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def add_serve_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``gcsplan serve`` (docs/serve.md)."""
    p.add_argument("mission", nargs="?", default=None,
                   help="mission YAML to open (default: the packaged uav-airfield.yaml)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"address to listen on (default {DEFAULT_HOST}: this computer only)")
    p.add_argument("--port", type=_port, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: any free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default web browser")
    p.add_argument("--connect", metavar="URL", help="vehicle link the page may upload to (with read-back); without "
                                                    "it the page cannot upload")
    p.add_argument("--tiles", metavar="FILE", help="base map from this MBTiles file (offline), served as /tiles/z/x/y")
    p.add_argument("--tiles-url", metavar="URL", default=None,
                   help="base map tile URL with {z}/{x}/{y} (default OpenStreetMap); 'none': the graticule only")
    p.add_argument("--autopilot", choices=[a.value for a in Autopilot], default=Autopilot.ARDUPILOT.value,
                   help="MAVLink encoding profile the page starts with (default ardupilot)")
    p.add_argument("--workers", type=_workers, default=2, metavar="N",
                   help="planning threads (default 2)")


def serve_main(args: argparse.Namespace) -> int:
    """Run the server until Ctrl-C; prints its URL first. Returns the exit code."""
    import uvicorn

    from gcsplan.planner.search import warm_up
    from gcsplan.process import resume_collection
    from gcsplan.serve.documents import document_of_file
    from gcsplan.serve.server import OSM_ATTRIBUTION, OSM_TILES_URL, ServeConfig, create_app

    resume_collection()  # a server that runs until stopped (gcsplan.process)
    mission = args.mission
    if mission is None:
        from importlib import resources

        mission = str(resources.files("gcsplan").joinpath("missions", "uav-airfield.yaml"))
    document = document_of_file(mission)
    tiles_url = OSM_TILES_URL if args.tiles_url is None else ("" if args.tiles_url == "none" else args.tiles_url)
    attribution = OSM_ATTRIBUTION if args.tiles_url is None else ""
    config = ServeConfig(document=document, source=mission if args.mission else "uav-airfield.yaml",
                         autopilot=args.autopilot, connect=args.connect, tiles_url=tiles_url,
                         tiles_attribution=attribution, tiles_file=args.tiles, workers=args.workers)
    app = create_app(config)
    warm = threading.Thread(target=warm_up, name="gcsplan-warm-up", daemon=True)
    warm.start()  # load the compiled kernels while the page loads
    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((args.host, args.port))
    except OSError as exc:
        sock.close()
        print(f"error: cannot listen on {args.host}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    sock.listen(128)
    port = sock.getsockname()[1]
    shown = f"[{args.host}]" if family == socket.AF_INET6 else args.host
    url = f"http://{shown}:{port}/"
    if not args.quiet:
        print(f"gcsplan serve: {url} ({document.get('name', 'mission')}; Ctrl-C stops)"
              + (f"; uploads to {args.connect}" if args.connect else ""), flush=True)
    else:
        print(url, flush=True)
    if args.open:
        import webbrowser

        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False, lifespan="on"))
    server.run(sockets=[sock])
    return 0


__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "add_serve_arguments", "serve_main"]
