"""A plan for the live map (``gcsplan serve``): in process, no files, no figures.

:func:`live_plan` does what ``gcsplan plan`` does up to the files (:func:`gcsplan.app.pipeline.plan`, the
export built as flown with the re-plans of :func:`gcsplan.asflown.replan.export_with_replans`) and returns a
:class:`LivePlan`: status, metrics, the ``trajectory.geojson`` document (path, simulated flight, waypoints,
zones and margins), the MAVLink items and the summary rows the command line prints. The bytes of
``mission.plan``, ``mission.waypoints`` and ``trajectory.geojson`` are made on request
(:meth:`LivePlan.file_bytes`), by the export's own writers (:meth:`gcsplan.export.files.ExportBuild.text`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from gcsplan.app.pipeline import plan
from gcsplan.errors import GcsplanError
from gcsplan.mission import Mission
from gcsplan.planner.problem import SearchProgress
from gcsplan.result import PlanResult
from gcsplan.settings import Autopilot

if TYPE_CHECKING:
    from gcsplan.asflown.build import BuiltMission
    from gcsplan.export.files import ExportBuild
    from gcsplan.mavlink.items import MissionPackage

#: the files a live plan can give (the names ``gcsplan plan`` writes)
LIVE_FILES = ("mission.plan", "mission.waypoints", "trajectory.geojson")


@dataclass(frozen=True, slots=True, kw_only=True)
class LiveMetrics:
    """The measures the page shows: lengths and the minimum clearance, with where it is."""

    length_m: float
    straight_line_m: float
    min_clearance_m: float
    min_clearance_zone: str
    min_clearance_at_m: float
    #: where the minimum clearance is (None without zones)
    min_clearance_lat_deg: float | None
    min_clearance_lon_deg: float | None
    margin_m: float
    exported_length_m: float | None = None
    asflown_length_m: float | None = None
    asflown_min_clearance_m: float | None = None
    mission_items: int | None = None

    def as_json(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers become None)."""
        return {k: _finite(getattr(self, k)) for k in self.__dataclass_fields__}


@dataclass(frozen=True, slots=True, kw_only=True)
class LivePlan:
    """One live plan: what the page draws and the files on request.

    ``error`` is the command line's one-line message (without ``error:``) when the plan failed or its mission
    was not exported, else ``""``; ``export_result`` is the plan the exported mission follows (a re-plan when the
    flight needed more clearance) and ``built`` that mission, both None without an exported mission.
    """

    mission: Mission
    autopilot: str
    result: PlanResult
    status: str
    solved: bool
    error: str
    metrics: LiveMetrics | None
    trajectory_latlon: tuple[tuple[float, float], ...]
    flown_latlon: tuple[tuple[float, float], ...]
    items: tuple[dict[str, Any], ...]
    warnings: tuple[str, ...]
    summary: tuple[tuple[str, str], ...]
    geojson: dict[str, Any] | None
    time_s: float
    export: ExportBuild | None = None

    @property
    def built(self) -> BuiltMission | None:
        """The exported mission (None without one)."""
        return self.export.built if self.export is not None else None

    @property
    def export_result(self) -> PlanResult | None:
        """The plan the exported mission follows (None without one)."""
        return self.export.result if self.export is not None else None

    @property
    def exported(self) -> bool:
        """True when the plan is solved and its mission built (the files exist)."""
        return self.built is not None

    def file_bytes(self, name: str) -> bytes:
        """The bytes ``gcsplan plan`` writes as ``name`` (one of :data:`LIVE_FILES`).

        Raises
        ------
        GcsplanError
            When the plan has no exported mission (the message is :attr:`error`).
        KeyError
            For a name not in :data:`LIVE_FILES`.
        """
        if name not in LIVE_FILES:
            raise KeyError(name)
        if self.export is None:
            raise GcsplanError(self.error or f"{self.mission.name}: no mission to export")
        return self.export.text(name).encode("utf-8")

    @property
    def package(self) -> MissionPackage:
        """The MAVLink mission (what an upload sends). Raises GcsplanError without one."""
        if self.built is None:
            raise GcsplanError(self.error or f"{self.mission.name}: no mission to export")
        return self.built.package

    def as_json(self) -> dict[str, Any]:
        """The answer of ``POST /api/plan`` (docs/serve.md)."""
        return {
            "name": self.mission.name, "status": self.status, "solved": self.solved, "exported": self.exported,
            "error": self.error, "autopilot": self.autopilot,
            "metrics": self.metrics.as_json() if self.metrics is not None else None,
            "trajectory": [list(p) for p in self.trajectory_latlon],
            "flown": [list(p) for p in self.flown_latlon],
            "items": list(self.items), "warnings": list(self.warnings),
            "summary": [list(r) for r in self.summary], "geojson": self.geojson,
            "time_ms": round(self.time_s * 1e3, 2),
        }


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _items(pkg: MissionPackage) -> tuple[dict[str, Any], ...]:
    from gcsplan.mavlink.definitions import command_name
    from gcsplan.units import deg_e7_to_deg

    return tuple({
        "seq": it.seq, "command": it.command, "command_name": command_name(it.command), "frame": it.frame,
        "params": [_finite(float(v)) for v in (it.param1, it.param2, it.param3, it.param4)],
        "lat_deg": deg_e7_to_deg(it.x), "lon_deg": deg_e7_to_deg(it.y), "alt_m": _finite(float(it.z)),
    } for it in pkg.items)


def _latlon(result: PlanResult, x_m: Any, y_m: Any) -> tuple[tuple[float, float], ...]:
    lat, lon = result.frame.to_geodetic(x_m, y_m)
    return tuple((round(float(a), 7), round(float(o), 7)) for a, o in zip(lat.ravel(), lon.ravel(), strict=True))


def live_plan(mission: Mission, autopilot: Autopilot | str = Autopilot.ARDUPILOT,
              progress: SearchProgress | None = None) -> LivePlan:
    """Plan, verify, resample and build the mission as flown for ``autopilot``: no files, no figures.

    Failures (no path, a mission the export refuses, infeasible as flown) are on the record (``status``,
    ``error``), as ``gcsplan plan`` reports them; only a bug raises. ``progress`` is shared with the search
    (another thread may cancel it: the plan is then ``cancelled`` and nothing is built).
    """
    from gcsplan.app.pipeline import build_as_flown
    from gcsplan.asflown.replan import AsFlownInfeasibleError, as_flown_infeasible
    from gcsplan.report.summary import plan_summary

    t0 = time.perf_counter()
    result = plan(mission, progress)
    error = "" if result.solved else f"{mission.name}: {result.status.value}: {result.failure_reason}"
    export: ExportBuild | None = None
    rows: list[tuple[str, str]] = []
    warnings: list[str] = []
    if result.solved:
        try:
            export = build_as_flown(result, autopilot, plan, count_profiles=False)  # re-plan notes included
        except AsFlownInfeasibleError as exc:
            result = as_flown_infeasible(result, exc)
            error = f"{mission.name}: {result.status.value}: {result.failure_reason}"
        except GcsplanError as exc:
            error = f"{mission.name}: the mission was not exported: {exc}"
        else:
            rows, warnings = list(export.rows), list(export.warnings)
            planned = export.reordered if export.reordered is not None else result  # a re-ordered survey: its plan
            result = replace(planned, metrics=replace(planned.metrics, export=export.stats))
    geojson = export.geojson() if export is not None else None
    built = export.built if export is not None else None
    export_result = export.result if export is not None else None
    traj = result.trajectory
    samples: tuple[tuple[float, float], ...] = ()
    metrics = None
    m = result.metrics
    if traj is not None and m.clearances is not None:
        step = max(mission.aircraft.min_turn_radius_m / 10.0, traj.length_m / 2000.0)
        pts = traj.sample(step)
        samples = _latlon(result, pts[:, 1], pts[:, 2])
        c = m.clearances
        lat: float | None = None
        lon: float | None = None
        if c.min_clearance_zone and math.isfinite(c.min_clearance_m):
            at = traj.sample_at(np.array([c.min_clearance_at_m]))
            (lat, lon), = _latlon(result, at[:, 1], at[:, 2])
        metrics = LiveMetrics(
            length_m=float(traj.length_m), straight_line_m=m.search.straight_line_m, min_clearance_m=c.min_clearance_m,
            min_clearance_zone=c.min_clearance_zone, min_clearance_at_m=c.min_clearance_at_m,
            min_clearance_lat_deg=lat, min_clearance_lon_deg=lon, margin_m=mission.safety_margin_m,
            exported_length_m=built.exported_length_m if built is not None else None,
            asflown_length_m=built.asflown_length_m if built is not None else None,
            asflown_min_clearance_m=built.report.flight.min_clearance_m if built is not None else None,
            mission_items=built.item_count if built is not None else None,
        )
    flown: tuple[tuple[float, float], ...] = ()
    if built is not None and export_result is not None:
        track = built.report.flight.track_xy_m
        stride = max(1, track.shape[0] // 2000)
        flown = _latlon(export_result, track[::stride, 0], track[::stride, 1])
    return LivePlan(
        mission=mission, autopilot=str(getattr(autopilot, "value", autopilot)), result=result,
        status=result.status.value, solved=result.solved, error=error, metrics=metrics,
        trajectory_latlon=samples, flown_latlon=flown, items=_items(built.package) if built is not None else (),
        warnings=tuple(warnings), summary=tuple(plan_summary(result) + rows), geojson=geojson,
        time_s=time.perf_counter() - t0, export=export,
    )


__all__ = ["LIVE_FILES", "LiveMetrics", "LivePlan", "live_plan"]
