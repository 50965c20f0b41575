"""Batches: many missions, one output folder each, on a process pool (``gcsplan plan A.yaml B.yaml -j N``) or
on a dask.distributed cluster (``--dask ADDRESS``, :func:`run_batch_dask`).

:func:`run_job` plans and writes one mission and never raises: every failure becomes a
:class:`JobResult`. It is a plain picklable function of a picklable :class:`BatchJob`, so the same
batch runs on any engine over several machines: :func:`run_batch_dask` maps it over a dask cluster
(each worker warms the kernels once), ``ray.get([ray.remote(run_job).remote(j) for j in jobs])`` on Ray.

Each mission is written into a staging folder next to its output folder and moved into place only
when every file of it was written; a mission that fails with an error leaves its output folder as
it was (no partial files). A mission whose plan fails or whose export is refused is a reported
outcome, as with one mission: its ``trajectory.json`` (and report) is written, stale mission files
of an earlier run are removed.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcsplan.errors import GcsplanError, MissionFileError
from gcsplan.mission import Mission
from gcsplan.mission.qgc_repair import RepairOptions
from gcsplan.settings import Autopilot, PlannerMode
from gcsplan.units import format_length_m
from gcsplan.wind import Wind

MISSION_SUFFIXES = (".yaml", ".yml")


@dataclass(frozen=True, slots=True, kw_only=True)
class BatchJob:
    """One mission of a batch.

    ``outdir`` is the output folder; when None it is ``output_root / <mission name>``.
    """

    mission: str
    outdir: str | None = None
    output_root: str = "out"
    autopilot: Autopilot = Autopilot.ARDUPILOT
    mode: PlannerMode | None = None
    figures: bool = True
    #: draw the figures in a drawer forked before the planning (what the command line asks for); only a job
    #: run in the calling process does, never one in a pool worker
    figures_in_background: bool = False
    #: ``--wind``: overrides the missions' ``wind:`` (None: each mission's own)
    wind: Wind | None = None
    #: ``--zones``: zone files added to every mission
    zones: tuple[str, ...] = ()
    #: the repair options (``--min-turn-radius-m`` ...) for ``.plan`` inputs (a QGC plan repaired, as ``gcsplan plan``)
    repair: RepairOptions | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class JobResult:
    """What became of one :class:`BatchJob` (picklable; ``ok`` is what ``gcsplan plan`` exits 0 on)."""

    mission: str
    name: str
    ok: bool
    status: str
    message: str = ""
    outdir: str = ""
    length_m: float | None = None
    min_clearance_m: float | None = None
    mission_items: int | None = None
    planning_time_s: float = 0.0
    wall_time_s: float = 0.0
    scale_m: float = 1.0
    written: tuple[str, ...] = field(default=())


def mission_paths(arguments: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Mission files from file and folder arguments (a folder gives its ``*.yaml``/``*.yml``, sorted).

    A file argument may also be a QGroundControl ``.plan``: it is repaired with the batch's repair flags
    (``--min-turn-radius-m`` ...; they apply to the ``.plan`` inputs only), and ``--zones`` adds to every mission.

    Raises
    ------
    MissionFileError
        When an argument does not exist, or a folder holds no mission file.
    """
    out: list[Path] = []
    for arg in arguments:
        p = Path(arg)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in MISSION_SUFFIXES and q.is_file())
            if not found:
                raise MissionFileError(f"{p}: the folder holds no mission file (expected *.yaml or *.yml)")
            out.extend(found)
        elif p.exists():
            out.append(p)
        else:
            raise MissionFileError(f"{p}: no such file or folder (expected a mission YAML file or a folder of them)")
    return out


def _with_mode(mission: Mission, mode: PlannerMode | None) -> Mission:
    if mode is None or mode == mission.planner.mode:
        return mission
    return dataclasses.replace(mission, planner=dataclasses.replace(mission.planner, mode=mode))


def _commit(staging: Path, outdir: Path, exported: bool) -> None:
    """Move every entry of ``staging`` into ``outdir`` (folders replaced whole); stale mission files go."""
    from gcsplan.export.files import FILES

    outdir.mkdir(parents=True, exist_ok=True)
    for entry in sorted(staging.iterdir()):
        target = outdir / entry.name
        if entry.is_dir() and target.is_dir():
            shutil.rmtree(target)
        os.replace(entry, target)
    if not exported:
        for name in FILES:
            (outdir / name).unlink(missing_ok=True)


def _repair_options(job: BatchJob) -> RepairOptions | None:
    """The repair options for a ``.plan`` job; none for a mission YAML (in a batch the flags are for the plans)."""
    from gcsplan.app.repair import is_qgc_plan

    return job.repair if is_qgc_plan(job.mission) else None


def run_job(job: BatchJob) -> JobResult:
    """Plan one mission and write its outputs; never raises (errors are on the result).

    Parameters
    ----------
    job : BatchJob
        The mission file, where its outputs go and the options of ``gcsplan plan``.

    Returns
    -------
    JobResult
        Status, the main numbers and the files written, or the one-line error.
    """
    from gcsplan.app import repair as pr
    from gcsplan.app.pipeline import plan_and_export

    t0 = time.perf_counter()
    name = Path(job.mission).stem
    outdir: Path | None = None
    try:
        inp = pr.load_mission_input(job.mission, zones=job.zones, options=_repair_options(job))
        mission = inp.mission
        if job.wind is not None:
            from gcsplan.mission.wind import with_wind

            mission = with_wind(mission, job.wind)
        mission = _with_mode(mission, job.mode)
        name = mission.name
        outdir = Path(job.outdir) if job.outdir is not None else Path(job.output_root) / mission.name
        outdir.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.", suffix=".partial", dir=outdir.parent))
        try:
            outcome = plan_and_export(mission, staging, autopilot=job.autopilot, figures=job.figures, notes=inp.notes,
                                      figures_in_background=job.figures_in_background)
            if inp.route is not None and outcome.export is not None:
                pr.carry_plan_extras(staging / "mission.plan", inp.route, mission)
            _commit(staging, outdir, outcome.export is not None)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    except Exception as exc:  # one mission's failure never stops the batch
        text = str(exc) if isinstance(exc, GcsplanError) else f"unexpected {type(exc).__name__}: {exc}"
        return JobResult(mission=job.mission, name=name, ok=False, status="error", message=" ".join(text.split()),
                         outdir=str(outdir or ""), wall_time_s=time.perf_counter() - t0)
    result = outcome.result
    m = result.metrics
    message = ""
    if not result.solved:
        message = result.failure_reason
    elif outcome.error is not None:
        message = f"the mission was not exported: {outcome.error}"
    return JobResult(
        mission=job.mission, name=name, ok=outcome.ok,
        status=result.status.value if outcome.error is None else "export_refused", message=message,
        outdir=str(outdir), length_m=m.path.length_m if m.path else None,
        min_clearance_m=m.clearances.min_clearance_m if m.clearances else None,
        mission_items=m.export.mission_items if m.export else None, planning_time_s=float(m.search.planning_time_s),
        wall_time_s=time.perf_counter() - t0, scale_m=mission.aircraft.min_turn_radius_m,
        written=tuple(str(outdir / p.relative_to(staging)) for p in outcome.written),
    )


def _warm_worker() -> None:
    """Load the compiled kernels once per worker process (from the cache the parent filled)."""
    from gcsplan.planner.search import warm_up

    warm_up()


def default_jobs() -> int:
    """The number of worker processes by default: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_outdirs(jobs: Sequence[BatchJob]) -> None:
    """Refuse a batch in which two missions would write into the same folder (before anything runs)."""
    seen: dict[Path, str] = {}
    for job in jobs:
        if job.outdir is None:
            try:
                from gcsplan.app import repair as pr

                name = pr.load_mission_input(job.mission, options=_repair_options(job)).mission.name
            except GcsplanError:
                continue  # reported by its job
            outdir = Path(job.output_root) / name
        else:
            outdir = Path(job.outdir)
        key = outdir.resolve()
        if key in seen:
            raise GcsplanError(f"{job.mission}: writes into {outdir} like {seen[key]} (mission name "
                               f"{outdir.name!r} twice); rename one mission or plan them separately")
        seen[key] = job.mission


def run_batch(jobs: Sequence[BatchJob], n_jobs: int | None = None,
              on_result: Callable[[JobResult], None] | None = None, *, dask: str | None = None) -> list[JobResult]:
    """Run ``jobs`` on a pool of ``n_jobs`` processes (default: every core); results in job order.

    The parent loads (or compiles, once) the numba kernels before the pool starts, so the workers
    only load them from the cache. ``on_result`` is called in the parent as each job finishes.
    With ``dask`` (a scheduler address, ``gcsplan plan --dask``) the jobs run on that cluster instead
    (:func:`run_batch_dask`; ``n_jobs`` does not apply).
    """
    from gcsplan.planner.search import warm_up

    if dask is not None:
        return run_batch_dask(jobs, dask, on_result)

    n = min(default_jobs() if n_jobs is None else max(1, n_jobs), max(1, len(jobs)))
    warm_up()
    if n == 1:
        results = []
        for job in jobs:
            results.append(run_job(job))
            if on_result is not None:
                on_result(results[-1])
        return results
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else None)  # fork: kernels already loaded
    with ProcessPoolExecutor(max_workers=n, initializer=_warm_worker, mp_context=context) as pool:
        futures = [pool.submit(run_job, dataclasses.replace(job, figures_in_background=False)) for job in jobs]
        return _collect(jobs, futures, "the worker process", on_result)


def _collect(jobs: Sequence[BatchJob], futures: Sequence[Any], worker: str,
             on_result: Callable[[JobResult], None] | None) -> list[JobResult]:
    """The futures' results in the jobs' order; a future that raised (its worker died: killed, out of memory) is
    that job failed, not the batch."""
    out: list[JobResult] = []
    for job, fut in zip(jobs, futures, strict=True):
        try:
            out.append(fut.result())
        except Exception as exc:
            out.append(JobResult(mission=job.mission, name=Path(job.mission).stem, ok=False, status="error",
                                 message=f"{worker} failed: {type(exc).__name__}: {exc}"))
        if on_result is not None:
            on_result(out[-1])
    return out


DASK_MISSING = ("--dask: dask.distributed is not installed; install gcsplan's dask extra "
                "(pip install 'gcsplan[dask]') or plan the batch with -j")


def _run_job_in(cwd: str, job: BatchJob) -> JobResult:
    """:func:`run_job` with the client's working folder (the batch's relative paths are the client's)."""
    if os.getcwd() != cwd and os.path.isdir(cwd):
        os.chdir(cwd)
    return run_job(job)


def _warm_plugin() -> object:
    """A dask worker plugin that loads the compiled kernels once, when a worker starts (or joins later).

    Then what the worker's start-up made (gcsplan, numba, numpy, pyproj: objects that live as long as the
    process) is frozen out of the cyclic collector's reach, as in a ``-j`` worker forked from the command
    (:func:`gcsplan.process.resume_collection`): the collector does not walk them again on every mission.
    """
    from distributed import WorkerPlugin

    class WarmKernels(WorkerPlugin):  # type: ignore[misc]
        name = "gcsplan-warm-kernels"

        def setup(self, worker: object) -> None:
            import gc

            _warm_worker()
            gc.freeze()

    return WarmKernels()


def _dask_client(address: str) -> object:
    """A client of the scheduler at ``address``.

    Raises
    ------
    GcsplanError
        When dask.distributed is not installed, or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
    except ImportError:
        raise GcsplanError(DASK_MISSING) from None
    try:
        return Client(address, timeout="10s", set_as_default=False)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError, ValueError) as exc:
        raise GcsplanError(f"--dask {address}: cannot reach the dask scheduler: {exc}") from None


def run_batch_dask(jobs: Sequence[BatchJob], address: str,
                   on_result: Callable[[JobResult], None] | None = None) -> list[JobResult]:
    """Run ``jobs`` on the dask.distributed cluster whose scheduler is at ``address``; results in job order.

    The same :func:`run_job` as :func:`run_batch` (the same outputs, results and failures); paths are taken in
    this process's working folder, so the workers must see the same files (one machine, or a shared file
    system). Each worker loads the compiled kernels once (a worker plugin, also for workers that join later).
    A job whose worker died is a failed :class:`JobResult`, as in :func:`run_batch`. ``on_result`` is called
    here as each job's result arrives, in job order.

    Raises
    ------
    GcsplanError
        When dask.distributed is not installed (:data:`DASK_MISSING`) or the scheduler cannot be reached.
    """
    client: Any = _dask_client(address)
    try:
        client.register_plugin(_warm_plugin())
        cwd = os.getcwd()
        futures = client.map(_run_job_in, [cwd] * len(jobs),
                             [dataclasses.replace(job, figures_in_background=False) for job in jobs], pure=False)
        return _collect(jobs, futures, "the dask worker", on_result)
    finally:
        client.close()


def failed(results: Iterable[JobResult]) -> list[JobResult]:
    """The results that did not end with a written mission."""
    return [r for r in results if not r.ok]


def summary_lines(results: Sequence[JobResult]) -> list[str]:
    """The summary table of a batch, one line per mission (header first)."""
    header = ("mission", "status", "length", "min clearance", "items", "planning", "wall", "output / reason")
    rows = [header]
    for r in results:
        rows.append((
            r.name, r.status,
            format_length_m(r.length_m, r.scale_m) if r.length_m is not None else "-",
            format_length_m(r.min_clearance_m, r.scale_m) if r.min_clearance_m is not None else "-",
            str(r.mission_items) if r.mission_items is not None else "-",
            f"{r.planning_time_s * 1e3:.1f} ms", f"{r.wall_time_s:.2f} s",
            r.outdir if r.ok else (r.message if r.message.startswith(r.mission) else f"{r.message} ({r.mission})"),
        ))
    widths = [max(len(row[i]) for row in rows) for i in range(len(header) - 1)]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(row[:-1], widths, strict=True)) + "  " + row[-1]
            for row in rows]
