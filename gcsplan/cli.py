"""Command line: ``gcsplan run | plan | validate | upload | check | fly | sim-vehicle | serve | missions``.

A thin layer over :mod:`gcsplan.app.pipeline`: argparse, exit codes and printing. Exit codes: 0 success,
1 handled error (one line on stderr), 2 usage error. The global options ``--quiet`` and ``--debug``
(tracebacks on errors) may stand before or after the command.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from gcsplan import __version__
from gcsplan.app.failsafe_args import failsafe_fractions
from gcsplan.cli_types import COUNT, HEADING, LATITUDE, LONGITUDE, METRES, POSITIVE_METRES, SECONDS, WIND, number
from gcsplan.cli_types import choice_of as _choice_of
from gcsplan.errors import GcsplanError, UploadError
from gcsplan.mission import Mission, load_mission
from gcsplan.process import resume_collection
from gcsplan.report.summary import fmt_length, plan_summary, print_rows
from gcsplan.settings import Autopilot, PlannerMode

if TYPE_CHECKING:
    from gcsplan.app.pipeline import PlanOutcome
    from gcsplan.mavlink.items import MissionPackage
    from gcsplan.upload.report import UploadReport

#: the options every command takes; defined on the root parser only, accepted after the command too
GLOBAL_FLAGS = ("-q", "--quiet", "--debug")
#: the mission ``gcsplan run`` plans when given none (shipped with the package)
DEFAULT_RUN_MISSION = "paper-nfz.yaml"


def outcome_rows(outcome: PlanOutcome) -> list[tuple[str, str]]:
    """The summary rows of ``gcsplan plan``: the plan, the export, stale files removed, a refused export."""
    rows = plan_summary(outcome.result) + (list(outcome.export.rows) if outcome.export is not None else [])
    if outcome.removed:
        rows.append(("removed", "stale " + ", ".join(p.name for p in outcome.removed)
                     + " of an earlier run (this plan produced no mission)"))
    if outcome.error is not None:
        rows.append(("export", f"refused: {outcome.error}"))
    rows.append(("wrote", ", ".join(str(p) for p in outcome.written)))
    return rows


def default_outdir(mission: Mission) -> Path:
    """``out/<mission name>/``."""
    return Path("out") / mission.name


def packaged_missions() -> list[Path]:
    """The example missions shipped inside the package (``gcsplan/missions/*.yaml``), sorted by name."""
    folder = Path(str(resources.files("gcsplan").joinpath("missions")))
    return sorted(folder.glob("*.yaml"))


def packaged_mission_files() -> list[Path]:
    """The packaged missions and the zone files they read (``zones_from``), sorted by name."""
    folder = Path(str(resources.files("gcsplan").joinpath("missions")))
    return sorted(p for p in folder.iterdir() if p.suffix in (".yaml", ".geojson", ".txt"))


# --- commands ---------------------------------------------------------------------------------


def _cmd_validate(args: argparse.Namespace) -> int:
    mission = load_mission(args.mission)
    c = mission.planner
    print(
        f"{args.mission}: ok: mission '{mission.name}', {len(mission.zones)} no-fly zones"
        + (f" and {len(mission.polygons)} polygons" if mission.polygons else "") + ", "
        + f"R_min {mission.aircraft.min_turn_radius_m:g} m, primitive {c.primitive_length_m:g} m, "
        f"cell {c.cell_m:g} m, mode {c.mode}"
        + (f", wind {mission.wind.label()} (planning radius {mission.planning_radius_m:g} m)" if mission.wind else "")
    )
    return 0


def _plan_command(args: argparse.Namespace) -> tuple[Mission, PlanOutcome, list[tuple[str, str]]]:
    """The part `plan` and `run` share: load, plan, write, and the summary rows."""
    from gcsplan.app import repair as pr
    from gcsplan.app.pipeline import plan_and_export
    from gcsplan.mission.qgc_repair import RepairOptions

    options = RepairOptions(**{k: getattr(args, k) for k in RepairOptions.__dataclass_fields__})
    inp = pr.load_mission_input(args.mission, zones=args.zones or (), options=options)
    mission = inp.mission
    if args.wind is not None:
        from gcsplan.mission.wind import with_wind

        mission = with_wind(mission, args.wind)
    if args.mode is not None and args.mode != mission.planner.mode:
        mission = dataclasses.replace(mission, planner=dataclasses.replace(mission.planner, mode=args.mode))
    vehicle_row = None
    if args.vehicle_from is not None:
        from gcsplan.app.vehicle_check import mission_for_vehicle

        mission, vehicle_row = mission_for_vehicle(mission, args.vehicle_from, args.autopilot)
    outdir = Path(args.output) if args.output else default_outdir(mission)
    outcome = plan_and_export(mission, outdir, autopilot=args.autopilot, figures=not args.no_figures,
                              progress=not args.quiet, notes=inp.notes, count_profiles=args.count_profiles,
                              figures_in_background=True)
    rows = outcome_rows(outcome)
    rows[-1:-1] = [("vehicle from", vehicle_row)] if vehicle_row else []
    r = mission.aircraft.min_turn_radius_m
    rows[-1:-1] = pr.input_rows(inp, outcome.result.metrics.route_legs, lambda v: fmt_length(v, r))
    if inp.route is not None and outcome.export is not None:
        plan_path = outdir / "mission.plan"
        rows[-1:-1] = pr.repaired_rows(plan_path, pr.carry_plan_extras(plan_path, inp.route, mission), inp.route)
    return mission, outcome, rows


def _cmd_plan(args: argparse.Namespace) -> int:
    if len(args.mission) > 1 or Path(args.mission[0]).is_dir() or args.jobs is not None or args.dask:
        return _cmd_plan_batch(args)
    args.mission = args.mission[0]
    mission, outcome, rows = _plan_command(args)
    if not args.quiet:
        print_rows(f"gcsplan plan: {mission.name} ({args.mission})", rows)
    if not outcome.result.solved:
        print(f"error: {mission.name}: {outcome.result.status.value}: {outcome.result.failure_reason}",
              file=sys.stderr)
        return 1
    if outcome.error is not None:
        print(f"error: {mission.name}: the mission was not exported: {outcome.error}", file=sys.stderr)
        return 1
    return 0


def _cmd_plan_batch(args: argparse.Namespace) -> int:
    """``gcsplan plan A.yaml B.yaml DIR … [-j N]``: every mission into its own folder, one summary table."""
    import time

    from gcsplan.app.batch import BatchJob, check_outdirs, default_jobs, failed, mission_paths, run_batch, summary_lines
    from gcsplan.mission.qgc_repair import RepairOptions

    resume_collection()  # a batch runs long and draws many figures: collect what it makes (gcsplan.process)
    t0 = time.perf_counter()
    jobs = [BatchJob(mission=str(p), output_root=args.output or "out", autopilot=args.autopilot, mode=args.mode,
                     figures=not args.no_figures, figures_in_background=True, wind=args.wind,
                     zones=tuple(args.zones or ()),
                     repair=RepairOptions(**{k: getattr(args, k) for k in RepairOptions.__dataclass_fields__}))
            for p in mission_paths(args.mission)]
    check_outdirs(jobs)
    n = min(args.jobs or default_jobs(), len(jobs))
    results = run_batch(jobs, n, dask=args.dask)
    bad = failed(results)
    if not args.quiet:
        print(f"gcsplan plan: {len(jobs)} missions, {len(jobs) - len(bad)} written, {len(bad)} failed "
              f"({'dask ' + args.dask if args.dask else f'{n} process' + ('es' if n > 1 else '')}, "
              f"{time.perf_counter() - t0:.2f} s)")
        print("\n".join(summary_lines(results)))
    if bad:
        print(f"error: {len(bad)} of {len(jobs)} missions failed: "
              + ", ".join(f"{r.name} ({r.mission}: {r.status})" for r in bad), file=sys.stderr)
        return 1
    return 0


def _upload_rows(report: UploadReport, known_warnings: Sequence[str] = ()) -> list[tuple[str, str]]:
    """Summary rows of an upload (warnings already shown by the plan are not repeated)."""
    r = report
    rows = [
        ("vehicle", f"{r.vehicle_autopilot} {r.vehicle_type.lower()} (system {r.system_id}) on {r.url}"),
        ("profile", r.profile + (f" ({r.note})" if r.note else "")),
        ("uploaded", f"{r.n_mission_items} mission items in {r.mission_attempts} attempt(s), "
                     f"{r.n_fence_items} fence items" + (f" ({r.fence_note})" if r.fence_note else "")),
        ("upload time", f"upload {r.upload_time_s:.2f} s, read-back {r.readback_time_s:.2f} s "
                        + (f"(retransmission time-out {r.message_timeout_s:.2g} s at the end)" if r.link_note
                           else f"(per-message timeout {r.message_timeout_s:g} s)")),
        ("read-back", r.mission_readback.summary()),
    ]
    rows += [("", c.summary()) for c in (r.fence_readback, r.rally_readback) if c is not None]
    for comparison in (r.mission_readback, r.fence_readback, r.rally_readback):
        if comparison is not None:
            rows.extend(("", f"note: {n}") for n in comparison.notes)
    if r.identity is not None:
        rows.append(("vehicle ids", r.identity.describe()))
    if r.link_note:
        rows.append(("link", r.link_note))
    rows.extend(("warning", w) for w in r.warnings if w not in known_warnings)
    return rows


def _upload(pkg: MissionPackage, url: str | None, args: argparse.Namespace) -> UploadReport:
    """Upload to ``url``, or to the built-in simulated vehicle when ``url`` is None."""
    resume_collection()  # an upload runs for seconds to minutes: collect what it makes (gcsplan.process)
    from gcsplan.app.signing import uploader
    from gcsplan.report.progress import UploadProgress, progress_enabled

    upload_package_sync = uploader(args.signing_key, args.transfer, url)  # --signing-key, --transfer

    with UploadProgress(progress_enabled(args.quiet)) as bar:
        kwargs = {
            "timeout_s": args.timeout, "fence": not args.no_fence, "message_timeout_s": args.message_timeout,
            "retries": args.retries, "progress": bar, "vehicle": getattr(args, "vehicle_record", None),
        }
        if url is not None:
            return upload_package_sync(pkg, url, **kwargs)  # type: ignore[arg-type]
        from gcsplan.testvehicle import start_sim_vehicle_in_thread

        with start_sim_vehicle_in_thread(
            pkg.profile, home_lat_deg=pkg.home_lat_deg, home_lon_deg=pkg.home_lon_deg, home_alt_m=pkg.home_alt_m
        ) as sim_url:
            return upload_package_sync(pkg, sim_url, **kwargs)  # type: ignore[arg-type]


def _upload_failed(exc: UploadError) -> int:
    print(f"error: {exc}", file=sys.stderr)
    print(f"vehicle mission: {exc.vehicle_state}", file=sys.stderr)
    return 1


def _cmd_run(args: argparse.Namespace) -> int:
    if args.mission is None:
        args.mission = str(_packaged_mission(DEFAULT_RUN_MISSION))
    mission, outcome, rows = _plan_command(args)
    title = f"gcsplan run: {mission.name} ({args.mission})"
    if not outcome.result.solved or outcome.export is None:
        if not args.quiet:
            print_rows(title, rows)
        reason = outcome.error or f"{outcome.result.status.value}: {outcome.result.failure_reason}"
        print(f"error: {mission.name}: {reason}; nothing was uploaded, the vehicle's mission is unchanged",
              file=sys.stderr)
        return 1
    target = args.connect or "built-in simulated vehicle"
    from gcsplan.app.vehicle_check import upload_record

    args.vehicle_record = upload_record(outcome.document) if args.connect else None
    try:
        report = _upload(outcome.export.package, args.connect, args)
    except UploadError as exc:
        if not args.quiet:
            print_rows(title, rows)
        return _upload_failed(exc)
    rows.append(("upload", f"to {target}: the vehicle holds the planned mission (read-back matched)"))
    rows += _upload_rows(report, outcome.export.warnings)
    if not args.quiet:
        print_rows(title, rows)
    return 0


def _cmd_upload(args: argparse.Namespace) -> int:
    from gcsplan.export.readers import load_package_file

    path = Path(args.file)
    if path.suffix.lower() in (".yaml", ".yml"):
        from gcsplan.app.pipeline import plan
        from gcsplan.asflown.build import build_mission
        from gcsplan.asflown.vehicle_record import built_record

        mission = load_mission(path)
        result = plan(mission)
        result.raise_for_status()
        built = build_mission(result, args.autopilot)
        pkg = built.package
        args.vehicle_record = built_record(built, result)
        assert result.trajectory is not None
        source = f"{path} (planned: {result.trajectory.length_m / 1000.0:.3f} km, {len(pkg.items)} items)"
    else:
        pkg = load_package_file(path)
        source = str(path)
        from gcsplan.app.vehicle_check import upload_record

        args.vehicle_record = upload_record(path=path)
    try:
        report = _upload(pkg, args.connect, args)
    except UploadError as exc:
        return _upload_failed(exc)
    if not args.quiet:
        print_rows(f"gcsplan upload: {source}", _upload_rows(report))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from gcsplan.app.check import check_rows, load_check_source, run_check, verdict

    pkg, source = load_check_source(args.file, args.autopilot)
    try:
        report = run_check(pkg, args.connect, key_file=args.signing_key, transfer=args.transfer, timeout_s=args.timeout,
                           fence=not args.no_fence, message_timeout_s=args.message_timeout, retries=args.retries)
    except UploadError as exc:
        return _upload_failed(exc)
    if not args.quiet:
        print_rows(f"gcsplan check: {source}", check_rows(report, args.file))
    elif not report.holds:
        print(f"error: {verdict(report, args.file)}", file=sys.stderr)
    return 0 if report.holds else 1


def _cmd_sim_vehicle(args: argparse.Namespace) -> int:
    import logging

    resume_collection()  # a server that runs until stopped (gcsplan.process)

    from gcsplan.testvehicle import sim_vehicle_main

    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(name)s: %(message)s")
    if not args.verbose:
        logging.getLogger("gcsplan.mavsdk").setLevel(logging.WARNING)
    return sim_vehicle_main(args.connect, args.autopilot, home_lat_deg=args.home_lat_deg,
                            home_lon_deg=args.home_lon_deg, home_alt_m=args.home_alt_m,
                            fault_readback_seq=args.fault_readback_seq, params=dict(args.param),
                            param_protocol=not args.no_params)


def _packaged_mission(name: str) -> Path:
    for path in packaged_missions():
        if path.name == name:
            return path
    raise GcsplanError(f"the packaged mission {name} is missing from this installation of gcsplan")


def _cmd_fly(args: argparse.Namespace) -> int:
    from gcsplan.app.fly import FlyOptions, fly_source

    resume_collection()  # a flight in SITL runs for minutes (gcsplan.process)
    options = FlyOptions(sitl=args.sitl, px4=args.px4, speedup=args.speedup, instance=args.instance,
                         progress=not args.quiet, wind=args.wind, signing_key=args.signing_key,
                         autopilot=None if args.autopilot is None else Autopilot(args.autopilot),
                         failsafe_at=args.failsafe_at or ())
    outcome = fly_source(args.file, outdir=args.output, options=options)
    if not args.quiet:
        print_rows(f"gcsplan fly: {args.file}", outcome.rows())
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from gcsplan.serve.command import serve_main  # the web framework loads for `serve` only

    return serve_main(args)


def _cmd_signing(args: argparse.Namespace) -> int:
    from gcsplan.app.signing import signing_setup_command

    return signing_setup_command(args.connect, args.key, timeout_s=args.timeout, quiet=args.quiet)


def _cmd_missions(args: argparse.Namespace) -> int:
    paths = packaged_missions()
    if args.copy is None:
        if not args.quiet:
            folder = paths[0].parent if paths else "the package"
            print(f"gcsplan missions: {len(paths)} example missions in {folder} (copy them with --copy DIR)")
            width = max((len(p.name) for p in paths), default=0)
            for p in paths:
                print(f"  {p.name.ljust(width)}  {load_mission(p).description}")
        return 0
    dest = Path(args.copy)
    paths = packaged_mission_files()
    clashes = [dest / p.name for p in paths if (dest / p.name).exists()
               and (dest / p.name).read_bytes() != p.read_bytes()]
    if clashes:
        raise GcsplanError(f"{clashes[0]}: exists and differs from the packaged mission; nothing was copied "
                           "(remove it or copy into another folder)")
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for p in paths:
            shutil.copyfile(p, dest / p.name)
    except OSError as exc:
        raise GcsplanError(f"{dest}: cannot copy the missions: {exc.strerror or exc}") from exc
    if not args.quiet:
        print(f"gcsplan missions: copied {', '.join(p.name for p in paths)} to {dest}")
    return 0


# --- argument parsing -------------------------------------------------------------------------


def _add_profile_option(p: argparse.ArgumentParser, help_text: str) -> None:
    p.add_argument("--autopilot", type=_choice_of(Autopilot), choices=list(Autopilot), default=Autopilot.ARDUPILOT,
                   help=help_text)


def _add_plan_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", help="output folder (default out/<mission name>/)")
    _add_profile_option(p, "MAVLink encoding profile")
    p.add_argument("--no-figures", action="store_true", help="do not draw figures or the report")
    p.add_argument("--vehicle-from", metavar="URL", help="read the vehicle's parameters (ArduPilot or PX4 names) from "
                   "this link into the mission's vehicle model (export.vehicle) before planning")
    p.add_argument("--count-profiles", action="store_true",
                   help="also build the other MAVLink profiles to report their item counts (slower)")
    p.add_argument("--mode", type=_choice_of(PlannerMode), choices=list(PlannerMode),
                   help="override planner.mode: the paper's method, or the improvement mode")
    p.add_argument("--zones", action="append", metavar="FILE",
                   help="more no-fly zones from a GeoJSON, KML/KMZ, OpenAir or QGC .plan file (repeatable)")
    p.add_argument("--wind", type=WIND, metavar="SPEED@FROM",
                   help="a steady wind, m/s @ compass degrees true it blows from (e.g. 10@270); overrides the "
                        "mission's wind:, 0@0 plans in still air")
    g = p.add_argument_group("repairing a QGroundControl .plan or .waypoints (MISSION is one)")
    g.add_argument("--min-turn-radius-m", dest="min_turn_radius_m", type=POSITIVE_METRES, metavar="R",
                   help="the aircraft's minimum turn radius (required for a .plan)")
    g.add_argument("--safety-margin-m", dest="safety_margin_m", type=number(float, "metres >= 0", lambda v: v >= 0),
                   metavar="M", help="the distance to keep from every zone (required for a .plan)")
    g.add_argument("--cruise-speed-m-s", dest="cruise_speed_m_s",
                   type=number(float, "a speed in m/s > 0", lambda v: v > 0), metavar="V",
                   help="cruise speed (default: the plan's cruiseSpeed; required for a .waypoints)")
    g.add_argument("--start-heading-deg", dest="start_heading_deg", type=HEADING, metavar="H",
                   help="true heading at the start (default: the bearing of the first leg)")
    g.add_argument("--goal-heading-deg", dest="goal_heading_deg", type=HEADING, metavar="H",
                   help="true heading at the goal (default: the bearing of the last leg)")


def _add_upload_options(p: argparse.ArgumentParser) -> None:
    from gcsplan.upload.session import DEFAULT_MESSAGE_TIMEOUT_S, DEFAULT_RETRIES, DEFAULT_TIMEOUT_S

    p.add_argument("--timeout", type=SECONDS, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"seconds to wait for an autopilot on the link, > 0 (default {DEFAULT_TIMEOUT_S:g})")
    p.add_argument("--no-fence", action="store_true", help="do not upload the no-fly zones as fence circles")
    p.add_argument("--message-timeout", type=SECONDS, default=DEFAULT_MESSAGE_TIMEOUT_S, metavar="S",
                   help=f"per-message timeout of the mission protocol, seconds > 0 (default "
                        f"{DEFAULT_MESSAGE_TIMEOUT_S:g}, suits a 57600 baud telemetry radio)")
    p.add_argument("--retries", type=COUNT, default=DEFAULT_RETRIES, metavar="N",
                   help=f"repeat a timed-out transfer up to N >= 0 times (default {DEFAULT_RETRIES})")
    p.add_argument("--signing-key", metavar="FILE", help=SIGNING_HELP)
    p.add_argument("--transfer", choices=["auto", "mavsdk", "adaptive"], default="auto",
                   help="mission transfer: adaptive (gcsplan's, for slow radios and long round trips; keeps the "
                        "previous mission if it cannot finish), mavsdk's, or auto: adaptive on serial links (default)")


def _add_sim_vehicle_options(p: argparse.ArgumentParser) -> None:
    """The simulated vehicle's own options, with the range checks of this command line."""
    from gcsplan.testvehicle import add_sim_vehicle_arguments
    from gcsplan.testvehicle.cli import add_param_arguments

    add_sim_vehicle_arguments(p)
    add_param_arguments(p)
    checks = {"home_lat_deg": LATITUDE, "home_lon_deg": LONGITUDE, "home_alt_m": METRES, "fault_readback_seq": COUNT}
    for action in p._actions:  # the options are defined by the vehicle; only their types are tightened here
        if action.dest in checks:
            action.type = checks[action.dest]


SIGNING_HELP = "sign every message to the vehicle with this MAVLink 2 key (32 bytes or a passphrase; docs/signing.md)"
_GLOBAL_HELP = "global options: -q/--quiet and --debug may stand before or after the command"


def build_parser(command_name: str | None = None) -> argparse.ArgumentParser:
    """The argparse tree; ``--quiet`` and ``--debug`` exist on the root parser only (see :func:`main`).

    With ``command_name``, the options that import the upload and vehicle modules are defined only
    for that command (so ``gcsplan validate`` does not load MAVSDK, pymavlink or asyncio).
    """

    def full(name: str) -> bool:
        return command_name is None or command_name == name
    p = argparse.ArgumentParser(prog="gcsplan", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"gcsplan {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_text: str, func: Callable[[argparse.Namespace], int]) -> argparse.ArgumentParser:
        sp = sub.add_parser(name, help=help_text, description=help_text, epilog=_GLOBAL_HELP)
        sp.set_defaults(func=func)
        return sp

    sp = command("plan", "plan missions and write their outputs (no upload); several or a folder: a batch",
                 _cmd_plan)
    sp.add_argument("mission", nargs="+",
                    help="mission YAML file(s) or folder(s) of them; with several, each goes to <output>/<name>/ "
                         "(-o names the parent folder, default out/)")
    _add_plan_options(sp)
    sp.add_argument("-j", "--jobs", type=number(int, "a whole number >= 1", lambda v: v >= 1), metavar="N",
                    help="plan a batch on N processes (default: one per core)")
    sp.add_argument("--dask", metavar="ADDRESS", help="plan the batch on the dask.distributed cluster whose "
                    "scheduler is at ADDRESS, e.g. tcp://10.0.0.5:8786 (the dask extra)")

    sr = command("run", "plan, verify, write every output, upload, read back and compare (the main job)", _cmd_run)
    sr.add_argument("mission", nargs="?", default=None,
                    help=f"mission YAML file (default: the packaged {DEFAULT_RUN_MISSION}, see `gcsplan missions`)")
    sr.add_argument("--connect", metavar="URL",
                    help="vehicle link, e.g. tcpout://127.0.0.1:5760 (ArduPilot SITL), udpin://0.0.0.0:14540 "
                         "(PX4 SITL), serial:///dev/ttyACM0:57600; default: the built-in simulated vehicle")
    _add_plan_options(sr)
    if full("run"):
        _add_upload_options(sr)

    su = command("upload", "upload a .plan, .waypoints or mission YAML to a vehicle", _cmd_upload)
    su.add_argument("file", help="mission.plan, mission.waypoints, or a mission YAML (planned first)")
    su.add_argument("--connect", metavar="URL", required=True,
                    help="vehicle link: tcpout://HOST:PORT, udpin://0.0.0.0:PORT, udpout://HOST:PORT, "
                         "serial:///dev/ttyACM0:57600")
    _add_profile_option(su, "encoding profile for a mission YAML (files carry their own)")
    if full("upload"):
        _add_upload_options(su)

    sc = command("check", "read a vehicle's mission and fence (changing nothing) and compare them with a file",
                 _cmd_check)
    sc.add_argument("file", help="mission.plan, mission.waypoints, or a mission YAML (planned as upload plans it)")
    sc.add_argument("--connect", metavar="URL", required=True, help="vehicle link, as for upload")
    _add_profile_option(sc, "encoding profile for a mission YAML (files carry their own)")
    if full("check"):
        _add_upload_options(sc)
        next(a for a in sc._actions if a.dest == "no_fence").help = "compare the mission only, not the fence"

    ss = command("sim-vehicle", "run the built-in simulated vehicle (accepts missions and fences) until Ctrl-C",
                 _cmd_sim_vehicle)
    if full("sim-vehicle"):
        _add_sim_vehicle_options(ss)

    sf = command("fly", "fly a mission in ArduPlane or PX4 SITL and score the flight against the plan", _cmd_fly)
    sf.add_argument("file", help="mission YAML (planned and exported first), mission.plan or mission.waypoints")
    sf.add_argument("--sitl", metavar="PATH", help="the arduplane binary (default $GCSPLAN_ARDUPLANE, else "
                                                   "arduplane on PATH)")
    sf.add_argument("--speedup", type=number(float, "a speed-up in (0, 100]", lambda v: 0 < v <= 100), default=10.0,
                    metavar="N", help="simulation speed-up (default 10)")
    sf.add_argument("--instance", type=COUNT, metavar="N", help="SITL instance, TCP port 5760+10N (PX4: UDP "
                                                                 "18570+N; default: the "
                                                                 "first free)")
    sf.add_argument("-o", "--output", help="output folder (default out/<mission name>/, or the file's folder)")
    sf.add_argument("--wind", type=WIND, metavar="SPEED@FROM",
                    help="SITL's steady wind, m/s @ compass degrees true it blows from (e.g. 10@270); a YAML "
                         "mission is planned in it (overrides its wind:)")
    sf.add_argument("--autopilot", choices=[Autopilot.ARDUPILOT.value, Autopilot.PX4.value], default=None,
                    help="the autopilot flown: ardupilot (ArduPlane SITL) or px4 (PX4 SITL, SIH fixed wing); default: "
                         "ardupilot for a YAML mission, the file's profile for a .plan / .waypoints")
    sf.add_argument("--px4", metavar="PATH", help="the PX4 SITL: the px4 binary or its folder (default $GCSPLAN_PX4, "
                                                  "else px4 on PATH)")
    sf.add_argument("--signing-key", metavar="FILE", help=SIGNING_HELP)
    sf.add_argument("--failsafe-at", metavar="F[,F...]", type=failsafe_fractions, help="after the flight, a "
                    "failsafe return (RTL; at the first also a lost GCS link) at each fraction of the mission, scored")

    sg = command("signing", "MAVLink 2 signing: 'setup' sends a key to a vehicle over a link it trusts", _cmd_signing)
    sg.add_argument("action", choices=["setup"])
    sg.add_argument("--connect", metavar="URL", required=True, help="a link the vehicle trusts (ArduPilot: serial0)")
    sg.add_argument("--key", metavar="FILE", required=True, help="32 raw bytes or a passphrase, mode 600")
    sg.add_argument("--timeout", type=SECONDS, default=10.0, metavar="S", help="seconds to wait (default 10)")

    sw = command("serve", "plan on a map: a local web page that re-plans as you edit (docs/serve.md)", _cmd_serve)
    if full("serve"):
        from gcsplan.serve.command import add_serve_arguments

        add_serve_arguments(sw)

    sv = command("validate", "check a mission file only", _cmd_validate)
    sv.add_argument("mission", help="mission YAML file")

    sm = command("missions", "list the example missions shipped with gcsplan, or copy them", _cmd_missions)
    sm.add_argument("--copy", metavar="DIR", help="copy the example missions into DIR (created when missing)")
    return p


def hoist_global_flags(argv: Sequence[str]) -> list[str]:
    """``argv`` with the global flags moved in front of the command, so they count in either position.

    Everything after a ``--`` is left alone.

    Examples
    --------
    >>> hoist_global_flags(["plan", "m.yaml", "--quiet", "-o", "x"])
    ['--quiet', 'plan', 'm.yaml', '-o', 'x']
    """
    args = list(argv)
    end = args.index("--") if "--" in args else len(args)
    flags = [a for a in args[:end] if a in GLOBAL_FLAGS]
    return flags + [a for a in args[:end] if a not in GLOBAL_FLAGS] + args[end:]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gcsplan`` console script.

    Any exception reaching here becomes one line on stderr and exit 1 (``--debug`` re-raises it, with
    its traceback); Ctrl-C is exit 130.
    """
    argv = hoist_global_flags(sys.argv[1:] if argv is None else argv)
    words = [a for a in argv if not a.startswith("-")]
    parser = build_parser(words[0] if words else None)
    args = parser.parse_args(argv)
    try:
        rc: int = args.func(args)
        return rc
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, GcsplanError):
            print(f"error: {exc}", file=sys.stderr)
        else:
            text = " ".join(str(exc).split()) or "(no message)"
            print(f"error: unexpected {type(exc).__name__}: {text} (run with --debug for the traceback)",
                  file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
