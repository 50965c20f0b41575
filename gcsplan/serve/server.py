"""The web application of ``gcsplan serve``: the page, its JSON API and the tiles (Starlette on uvicorn).

Every plan runs in a worker thread (:class:`Planner`; the compiled kernels release the GIL), so the event
loop keeps answering while plans run. The page sends each edit with its client id and a sequence number
(``X-Gcsplan-Client``, ``X-Gcsplan-Seq``); a plan superseded by a later edit of the same client is not started
when it is still queued, its search is cancelled when it is running, and its result is discarded (409
``stale``) when it finishes late: the latest edit wins. Bad requests are 4xx JSON ``{"error": "<one line>"}``;
nothing answers with a traceback.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import functools
import json
import math
import threading
from collections.abc import AsyncIterator, Awaitable, Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import FileResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from gcsplan import __version__
from gcsplan.app.live import LivePlan, live_plan
from gcsplan.errors import GcsplanError, MissionFileError, UploadError
from gcsplan.planner.problem import SearchProgress
from gcsplan.serve.documents import (
    MAX_FILE_BYTES,
    document_of_plan,
    document_of_yaml,
    mission_of_document,
    yaml_of_document,
    zones_of_file,
)
from gcsplan.serve.tiles import MBTiles
from gcsplan.settings import Autopilot

#: OpenStreetMap's tile server and the attribution its tile usage policy asks for
OSM_TILES_URL = "https://tile.openstreetmap.org/{z}/{x}/{y}.png"
OSM_ATTRIBUTION = '&copy; <a href="https://www.openstreetmap.org/copyright">OpenStreetMap</a> contributors'
#: the files ``POST /api/export/{kind}`` gives: kind -> (file name, media type)
EXPORTS = {
    "plan": ("mission.plan", "application/json"),
    "waypoints": ("mission.waypoints", "text/plain; charset=utf-8"),
    "geojson": ("trajectory.geojson", "application/geo+json"),
    "yaml": ("mission.yaml", "application/yaml"),
}
#: the GeoJSON features ``POST /api/plan?geojson=lite`` keeps (the rest are the answer's own arrays too)
LITE_KINDS = frozenset(("final_loiter", "margin", "no_fly_zone", "start", "goal"))
#: the largest JSON body read (bytes)
MAX_JSON_BYTES = 5_000_000
#: plans kept for the exports and uploads that follow them
CACHE_SIZE = 32
STATIC = Path(str(resources.files("gcsplan.serve").joinpath("static")))


@dataclass(frozen=True, slots=True, kw_only=True)
class ServeConfig:
    """How ``gcsplan serve`` was started."""

    document: dict[str, Any] | None = None
    source: str = "mission.yaml"
    autopilot: str = Autopilot.ARDUPILOT.value
    connect: str | None = None
    tiles_url: str = OSM_TILES_URL
    tiles_attribution: str = OSM_ATTRIBUTION
    tiles_file: str | None = None
    workers: int = 2
    upload_timeout_s: float = 20.0


class StalePlanError(Exception):
    """A plan superseded by a later edit of the same page."""


class BadRequestError(Exception):
    """A request the API refuses: ``status`` and the one-line message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Planner:
    """Plans on worker threads, latest edit winning per client, the last plans cached for the exports."""

    workers: int = 2
    pool: ThreadPoolExecutor = field(init=False)
    _latest: collections.OrderedDict[str, int] = field(default_factory=collections.OrderedDict)
    _cache: collections.OrderedDict[tuple[str, str, str], LivePlan] = field(default_factory=collections.OrderedDict)
    _running: dict[tuple[str, int], SearchProgress] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    planned: int = 0
    discarded: int = 0

    def __post_init__(self) -> None:
        self.pool = ThreadPoolExecutor(max_workers=max(1, self.workers), thread_name_prefix="gcsplan-plan")

    def note_edit(self, client: str | None, seq: int | None) -> None:
        """Record that ``client`` sent edit ``seq``: earlier ones are stale, their running searches cancelled."""
        if client is None or seq is None:
            return
        with self._lock:
            if seq > self._latest.get(client, -1):
                self._latest[client] = seq
                self._latest.move_to_end(client)
                while len(self._latest) > 1000:
                    self._latest.popitem(last=False)
            for (c, s), progress in self._running.items():
                if c == client and s < seq:
                    progress.cancel()

    def is_stale(self, client: str | None, seq: int | None) -> bool:
        """True when ``client`` has sent an edit after ``seq``."""
        if client is None or seq is None:
            return False
        with self._lock:
            return self._latest.get(client, -1) > seq

    def plan_sync(self, document: Mapping[str, Any], source: str, autopilot: str, client: str | None = None,
                  seq: int | None = None) -> LivePlan:
        """Validate and plan (cached); raises MissionFileError for a bad mission, StalePlanError when superseded."""
        key = (json.dumps(document, sort_keys=True), source, autopilot)
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return hit
        if self.is_stale(client, seq):
            self._discard()
            raise StalePlanError
        mission = mission_of_document(document, source)
        progress = SearchProgress()
        edit = (client, seq) if client is not None and seq is not None else None
        if edit is not None:
            with self._lock:
                self._running[edit] = progress
        try:
            out = live_plan(mission, autopilot, progress)
        finally:
            if edit is not None:
                with self._lock:
                    self._running.pop(edit, None)
        if self.is_stale(client, seq):  # superseded while it ran (its search perhaps cancelled): not kept
            self._discard()
            raise StalePlanError
        with self._lock:
            self.planned += 1
            self._cache[key] = out
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        return out

    def _discard(self) -> None:
        with self._lock:
            self.discarded += 1

    async def plan(self, document: Mapping[str, Any], source: str, autopilot: str, client: str | None = None,
                   seq: int | None = None) -> LivePlan:
        """:meth:`plan_sync` on a worker thread."""
        self.note_edit(client, seq)
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(
            self.pool, functools.partial(self.plan_sync, document, source, autopilot, client, seq))

    async def run(self, fn: Callable[[], Any]) -> Any:
        """Any blocking call on a worker thread."""
        return await asyncio.get_running_loop().run_in_executor(self.pool, fn)


def _json(data: Any, status: int = 200) -> Response:
    return Response(json.dumps(data, allow_nan=False, separators=(",", ":")), status_code=status,
                    media_type="application/json")


def _error(status: int, message: str, **extra: Any) -> Response:
    return _json({"error": " ".join(message.split()), **extra}, status)


async def _document(request: Request) -> dict[str, Any]:
    body = await request.body()
    if len(body) > MAX_JSON_BYTES:
        raise BadRequestError(413, f"the request body is {len(body)} bytes; at most {MAX_JSON_BYTES} are read")
    try:
        data = json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadRequestError(400, f"the request body is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise BadRequestError(422, f"the request body must be a mission (a JSON object of the mission YAML schema), "
                              f"got {type(data).__name__}")
    return data


def _autopilot(request: Request, default: str) -> str:
    value = request.query_params.get("autopilot", default)
    if value not in {a.value for a in Autopilot}:
        raise BadRequestError(422, f"autopilot must be one of {', '.join(a.value for a in Autopilot)}, got {value!r}")
    return value


def _source(request: Request, default: str) -> str:
    value = request.query_params.get("source", default)
    if not value or any(c in value for c in "\0\n"):
        raise BadRequestError(422, f"source must be a file name, got {value!r}")
    return value


def _edit(request: Request) -> tuple[str | None, int | None]:
    client = request.headers.get("x-gcsplan-client")
    seq = request.headers.get("x-gcsplan-seq")
    try:
        return client, (int(seq) if seq is not None else None)
    except ValueError:
        raise BadRequestError(400, f"X-Gcsplan-Seq must be a whole number, got {seq!r}") from None


def create_app(config: ServeConfig) -> Starlette:
    """The Starlette application of ``gcsplan serve`` (routes: docs/serve.md)."""
    planner = Planner(workers=config.workers)
    tiles = MBTiles(config.tiles_file) if config.tiles_file else None
    upload_lock = threading.Lock()

    def handler(fn: Callable[[Request], Awaitable[Response]]) -> Callable[[Request], Awaitable[Response]]:
        @functools.wraps(fn)
        async def wrapped(request: Request) -> Response:
            try:
                return await fn(request)
            except BadRequestError as exc:
                return _error(exc.status, str(exc))
            except MissionFileError as exc:
                return _error(422, str(exc))
            except StalePlanError:
                return _error(409, "a later edit superseded this plan; its result was discarded", stale=True)
        return wrapped

    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def health(request: Request) -> Response:
        return _json({"ok": True, "version": __version__, "planned": planner.planned, "discarded": planner.discarded})

    async def config_route(request: Request) -> Response:
        return _json({
            "version": __version__, "document": config.document, "source": config.source,
            "autopilot": config.autopilot, "autopilots": [a.value for a in Autopilot],
            "upload": config.connect is not None, "connect": config.connect,
            "tiles_url": "/tiles/{z}/{x}/{y}" if tiles is not None else config.tiles_url,
            "tiles_attribution": (tiles.info.attribution if tiles is not None else config.tiles_attribution),
            "tiles_max_zoom": tiles.info.max_zoom if tiles is not None else 19,
            "tiles_min_zoom": tiles.info.min_zoom if tiles is not None else 0,
        })

    @handler
    async def plan_route(request: Request) -> Response:
        doc = await _document(request)
        client, seq = _edit(request)
        out = await planner.plan(doc, _source(request, config.source), _autopilot(request, config.autopilot),
                                 client, seq)
        answer = out.as_json()
        view = request.query_params.get("geojson", "full")
        if view not in ("full", "lite"):
            raise BadRequestError(422, f"geojson must be full or lite, got {view!r}")
        if view == "lite" and answer["geojson"] is not None:  # the page has the path, track and items already
            answer["geojson"] = {**answer["geojson"], "features": [
                f for f in answer["geojson"]["features"] if f["properties"]["kind"] in LITE_KINDS]}
        return _json({**answer, "seq": seq})

    @handler
    async def export_route(request: Request) -> Response:
        kind = request.path_params["kind"]
        if kind not in EXPORTS:
            raise BadRequestError(404, f"no export {kind!r}; expected one of {', '.join(EXPORTS)}")
        doc = await _document(request)
        source = _source(request, config.source)
        name, media = EXPORTS[kind]
        if kind == "yaml":
            mission = await planner.run(lambda: mission_of_document(doc, source))
            data = yaml_of_document(doc).encode("utf-8")
            name = f"{mission.name}.yaml"
        else:
            out = await planner.plan(doc, source, _autopilot(request, config.autopilot))
            if not out.exported:
                raise BadRequestError(409, out.error)
            data = out.file_bytes(name)
        return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})

    @handler
    async def upload_route(request: Request) -> Response:
        if config.connect is None:
            raise BadRequestError(403, "uploads are off: start the server with `gcsplan serve --connect URL` to upload "
                                  "to that vehicle")
        doc = await _document(request)
        out = await planner.plan(doc, _source(request, config.source), _autopilot(request, config.autopilot))
        if not out.exported:
            raise BadRequestError(409, f"{out.error}; nothing was uploaded, the vehicle's mission is unchanged")
        if not upload_lock.acquire(blocking=False):
            raise BadRequestError(409, "an upload is already running; wait for its read-back")
        try:
            report = await planner.run(lambda: _upload(out, config))
        except UploadError as exc:
            return _error(502, str(exc), vehicle_state=str(exc.vehicle_state))
        finally:
            upload_lock.release()
        return _json({"ok": report.readback_ok, "url": report.url, "profile": report.profile,
                      "mission_items": report.n_mission_items, "fence_items": report.n_fence_items,
                      "readback": report.mission_readback.summary(),
                      "fence_readback": report.fence_readback.summary() if report.fence_readback else None,
                      "lines": list(report.summary_lines()),
                      "upload_time_s": round(report.upload_time_s, 3),
                      "readback_time_s": round(report.readback_time_s, 3)})

    @handler
    async def drop_route(request: Request) -> Response:
        name = request.query_params.get("name", "")
        if not name:
            raise BadRequestError(422, "name (the dropped file's name) is required, e.g. ?name=zones.geojson")
        data = await request.body()
        if len(data) > MAX_FILE_BYTES:
            raise BadRequestError(413, f"{name}: the file is {len(data)} bytes; at most {MAX_FILE_BYTES} are read")
        taken = request.query_params.getlist("taken")
        suffix = Path(name).suffix.lower()
        if suffix in (".yaml", ".yml"):
            doc = await planner.run(lambda: document_of_yaml(data, name))
            return _json({"kind": "mission", "document": doc, "source": Path(name).name, "notes": []})
        if suffix in (".plan", ".waypoints"):
            current = {"aircraft": {k: _number(request, k) for k in ("min_turn_radius_m", "cruise_speed_m_s")},
                       "safety_margin_m": _number(request, "safety_margin_m")}
            try:
                doc = await planner.run(lambda: document_of_plan(data, name, current))
                return _json({"kind": "mission", "document": doc, "source": Path(name).name, "notes": []})
            except MissionFileError as route_error:
                if suffix == ".waypoints":
                    raise
                try:
                    zones, notes = await planner.run(lambda: zones_of_file(data, name, taken))
                except MissionFileError:
                    raise route_error from None
                if not zones:
                    raise route_error from None
                return _json({"kind": "zones", "zones": zones, "notes": notes})
        zones, notes = await planner.run(lambda: zones_of_file(data, name, taken))
        return _json({"kind": "zones", "zones": zones, "notes": notes})

    async def tile_route(request: Request) -> Response:
        if tiles is None:
            return _error(404, "no tiles: start the server with --tiles FILE.mbtiles")
        try:
            z, x, y = (int(request.path_params[k]) for k in ("z", "x", "y"))
        except ValueError:
            return _error(400, "tile coordinates must be whole numbers")
        data = tiles.tile(z, x, y)
        if data is None:
            return _error(404, f"no tile {z}/{x}/{y} in {tiles.path.name}")
        return Response(data, media_type=tiles.info.media_type, headers={"Cache-Control": "max-age=3600"})

    async def not_found(request: Request, exc: Exception) -> Response:
        status = exc.status_code if isinstance(exc, HTTPException) else 404
        detail = exc.detail if isinstance(exc, HTTPException) else "not found"
        return _error(status, f"{request.method} {request.url.path}: {detail}")

    async def crashed(request: Request, exc: Exception) -> Response:
        text = " ".join(str(exc).split()) or "(no message)"
        if isinstance(exc, GcsplanError):
            return _error(422, text)
        return _error(500, f"unexpected {type(exc).__name__}: {text}")

    routes = [
        Route("/", index),
        Route("/api/health", health),
        Route("/api/config", config_route),
        Route("/api/plan", plan_route, methods=["POST"]),
        Route("/api/export/{kind}", export_route, methods=["POST"]),
        Route("/api/upload", upload_route, methods=["POST"]),
        Route("/api/drop", drop_route, methods=["POST"]),
        Route("/tiles/{z}/{x}/{y}", tile_route),
        Mount("/static", app=StaticFiles(directory=str(STATIC)), name="static"),
    ]
    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        yield
        planner.pool.shutdown(wait=False, cancel_futures=True)
        if tiles is not None:
            tiles.close()

    app = Starlette(routes=routes, exception_handlers={HTTPException: not_found, Exception: crashed},
                    lifespan=lifespan)
    app.state.planner = planner
    return app


def _number(request: Request, key: str) -> float | None:
    value = request.query_params.get(key)
    if value is None:
        return None
    try:
        v = float(value)
    except ValueError:
        raise BadRequestError(422, f"{key} must be a number, got {value!r}") from None
    return v if math.isfinite(v) else None


def _upload(out: LivePlan, config: ServeConfig) -> Any:
    """Upload the plan's mission to ``--connect`` and read it back (:func:`gcsplan.app.signing.uploader`)."""
    from gcsplan.app.signing import uploader
    from gcsplan.asflown.vehicle_record import built_record

    assert config.connect is not None and out.built is not None and out.export_result is not None
    upload = uploader(None, "auto", config.connect)
    return upload(out.package, config.connect, timeout_s=config.upload_timeout_s,
                  vehicle=built_record(out.built, out.export_result))


__all__ = ["EXPORTS", "OSM_ATTRIBUTION", "OSM_TILES_URL", "Planner", "ServeConfig", "StalePlanError", "create_app"]
