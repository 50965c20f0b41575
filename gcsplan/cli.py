"""Command line: ``gcsplan run | plan | validate | upload | sim-vehicle``.

Exit codes: 0 success, 1 handled error (message on stderr), 2 usage error. Tracebacks only with
``--debug``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gcsplan.errors import GcsplanError, UploadError
from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.export.files import FILES, ExportOutcome, export_all
from gcsplan.export.trajectory_json import trajectory_document
from gcsplan.mavlink.items import MissionPackage
from gcsplan.mission import Mission, load_mission
from gcsplan.pipeline import plan
from gcsplan.result import PlanResult

if TYPE_CHECKING:
    from gcsplan.upload.session import UploadReport

AUTOPILOTS = ("ardupilot", "px4", "generic")


@dataclass
class Outcome:
    """What a plan command produced, for the summary."""

    result: PlanResult
    written: list[Path] = field(default_factory=list)
    lines: list[tuple[str, str]] = field(default_factory=list)
    export: ExportOutcome | None = None
    removed: list[Path] = field(default_factory=list)
    error: GcsplanError | None = None


def fmt_length(value_m: float, scale_m: float) -> str:
    """A length in km when the aircraft's scale is large, else in metres."""
    if scale_m >= 10_000.0:
        return f"{value_m / 1000.0:.3f} km"
    return f"{value_m:.2f} m"


def plan_summary(result: PlanResult) -> list[tuple[str, str]]:
    """Rows of the compact plan summary."""
    m = result.metrics
    r = result.mission.aircraft.min_turn_radius_m
    rows: list[tuple[str, str]] = []
    verified = " (verified)" if result.solved else ""
    rows.append(("status", f"{result.status.value}{verified}"))
    if not result.solved:
        rows.append(("reason", result.failure_reason))
    if "length_m" in m:
        rows.append((
            "length",
            f"{fmt_length(m['length_m'], r)} (straight line {fmt_length(m['straight_line_m'], r)}, "
            f"ratio {m['length_over_straight']:.4f})",
        ))
        rows.append((
            "min clearance",
            f"{fmt_length(m['min_clearance_m'], r)} to {m['min_clearance_zone']} at "
            f"{fmt_length(m['min_clearance_at_m'], r)} along track "
            f"(margin {fmt_length(result.mission.safety_margin_m, r)})",
        ))
        near = [
            f"{k} {v}" for k, v in m.get("zone_pass_side", {}).items()
            if m["zone_min_clearance_m"][k] < 3.0 * r + result.mission.safety_margin_m
        ]
        if near:
            rows.append(("route", "passes " + ", ".join(near)))
    rows.append((
        "search",
        f"{m['expanded_nodes']} expanded, {m['generated_nodes']} generated, OPEN {m['open_size_at_end']} at end",
    ))
    rows.append(("time", f"planning {m['planning_time_s'] * 1e3:.1f} ms, total {m['total_time_s'] * 1e3:.1f} ms"))
    return rows


def print_rows(title: str, rows: Sequence[tuple[str, str]]) -> None:
    """A two-column table on stdout."""
    print(title)
    width = max((len(k) for k, _ in rows), default=0)
    for k, v in rows:
        print(f"  {k.ljust(width)}  {v}")


def default_outdir(mission: Mission) -> Path:
    """``out/<mission name>/``."""
    return Path("out") / mission.name


def plan_and_write(mission: Mission, outdir: Path, *, autopilot: str, figures: bool, quiet: bool = False
                   ) -> Outcome:
    """Plan, verify and write every output; the trajectory is written only if verified."""
    from gcsplan.planner.search import warm_up
    from gcsplan.report.markdown import length_scale
    from gcsplan.report.progress import progress_enabled, run_with_search_progress

    warm_up()  # load the compiled kernels in this thread, outside the measured planning time
    result = run_with_search_progress(
        lambda progress: plan(mission, progress),
        enabled=progress_enabled(quiet),
        scale=length_scale(mission.aircraft.min_turn_radius_m),
        node_limit=mission.planner.node_limit,
    )
    outcome = Outcome(result=result)
    export = None
    export_error: GcsplanError | None = None
    if result.solved:
        try:
            export = export_all(result, outdir, autopilot)
        except GcsplanError as exc:  # refused as flown: the trajectory is still written, then we fail
            export_error = exc
    if export is not None:
        result.metrics.update(export.metrics)
        outcome.export = export
    else:
        outcome.removed = _remove_stale_exports(outdir)
    doc = trajectory_document(result)
    path = outdir / "trajectory.json"
    write_atomic(path, dumps_json(doc))
    outcome.written.append(path)
    if export is not None:
        outcome.written.extend(export.paths)
    if figures:
        from gcsplan.report.figures import draw_figures
        from gcsplan.report.markdown import write_report

        waypoints = flown = None
        if export is not None:
            waypoints = np.array([[w.lat_deg, w.lon_deg] for w in export.built.waypoints])
            flown = export.built.report.flight.track_xy_m
        figs = draw_figures(result, outdir, waypoints_latlon=waypoints, flown_xy_m=flown)
        warnings = list(export.warnings) if export is not None else []
        if export_error is not None:
            warnings.append(f"mission export refused: {export_error}")
        outcome.written.append(write_report(result, outdir, figures=figs, document=doc, warnings=warnings))
        if figs:
            outcome.written.append(outdir / "figures")
    outcome.lines = plan_summary(result) + (list(export.rows) if export is not None else [])
    if outcome.removed:
        outcome.lines.append(("removed", "stale " + ", ".join(p.name for p in outcome.removed)
                              + " of an earlier run (this plan produced no mission)"))
    if export_error is not None:
        outcome.lines.append(("export", f"refused: {export_error}"))
        outcome.error = export_error
    return outcome


def _remove_stale_exports(outdir: Path) -> list[Path]:
    """Delete mission files of an earlier run so they cannot be mistaken for this plan's."""
    removed = []
    for name in FILES:
        p = outdir / name
        if p.exists():
            p.unlink()
            removed.append(p)
    return removed


def _cmd_validate(args: argparse.Namespace) -> int:
    mission = load_mission(args.mission)
    c = mission.planner
    print(
        f"{args.mission}: ok: mission '{mission.name}', {len(mission.zones)} no-fly zones"
        + (f" and {len(mission.polygons)} polygons" if mission.polygons else "") + ", "
        + f"R_min {mission.aircraft.min_turn_radius_m:g} m, primitive {c.primitive_length_m:g} m, "
        f"cell {c.cell_m:g} m, mode {c.mode}"
    )
    return 0


def _plan_command(args: argparse.Namespace) -> tuple[Mission, Outcome, list[tuple[str, str]]]:
    """The part `plan` and `run` share: load, plan, write, and the summary rows."""
    mission = load_mission(args.mission)
    if args.mode is not None and args.mode != mission.planner.mode:
        mission = dataclasses.replace(mission, planner=dataclasses.replace(mission.planner, mode=args.mode))
    outdir = Path(args.output) if args.output else default_outdir(mission)
    outcome = plan_and_write(mission, outdir, autopilot=args.autopilot, figures=not args.no_figures,
                             quiet=args.quiet)
    rows = list(outcome.lines)
    rows.append(("wrote", ", ".join(str(p) for p in outcome.written)))
    return mission, outcome, rows


def _cmd_plan(args: argparse.Namespace) -> int:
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


def _upload_rows(report: UploadReport, known_warnings: Sequence[str] = ()) -> list[tuple[str, str]]:
    """Summary rows of an upload (warnings already shown by the plan are not repeated)."""
    r = report
    rows = [
        ("vehicle", f"{r.vehicle_autopilot} {r.vehicle_type.lower()} (system {r.system_id}) on {r.url}"),
        ("profile", r.profile + (f" ({r.note})" if r.note else "")),
        ("uploaded", f"{r.n_mission_items} mission items in {r.mission_attempts} attempt(s), "
                     f"{r.n_fence_items} fence items" + (f" ({r.fence_note})" if r.fence_note else "")),
        ("upload time", f"upload {r.upload_time_s:.2f} s, read-back {r.readback_time_s:.2f} s "
                        f"(per-message timeout {r.message_timeout_s:g} s)"),
        ("read-back", r.mission_readback.summary()),
    ]
    if r.fence_readback is not None:
        rows.append(("", r.fence_readback.summary()))
    for comparison in (r.mission_readback, r.fence_readback):
        if comparison is not None:
            rows.extend(("", f"note: {n}") for n in comparison.notes)
    rows.extend(("warning", w) for w in r.warnings if w not in known_warnings)
    return rows


def _upload(pkg: MissionPackage, url: str | None, args: argparse.Namespace) -> UploadReport:
    """Upload to ``url``, or to the built-in simulated vehicle when ``url`` is None."""
    from gcsplan.report.progress import UploadProgress, progress_enabled
    from gcsplan.upload.session import upload_package_sync

    with UploadProgress(progress_enabled(args.quiet)) as bar:
        kwargs = {
            "timeout_s": args.timeout, "fence": not args.no_fence, "message_timeout_s": args.message_timeout,
            "retries": args.retries, "progress": bar,
        }
        if url is not None:
            return upload_package_sync(pkg, url, **kwargs)  # type: ignore[arg-type]
        from gcsplan.simvehicle.vehicle import start_sim_vehicle_in_thread

        with start_sim_vehicle_in_thread(
            pkg.profile, home_lat_deg=pkg.home_lat_deg, home_lon_deg=pkg.home_lon_deg, home_alt_m=pkg.home_alt_m
        ) as sim_url:
            return upload_package_sync(pkg, sim_url, **kwargs)  # type: ignore[arg-type]


def _upload_failed(exc: UploadError) -> int:
    print(f"error: {exc}", file=sys.stderr)
    print(f"vehicle mission: {exc.vehicle_state}", file=sys.stderr)
    return 1


def _cmd_run(args: argparse.Namespace) -> int:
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
    from gcsplan.upload.session import load_package_file

    path = Path(args.file)
    if path.suffix.lower() in (".yaml", ".yml"):
        from gcsplan.mavlink.build import build_mission

        mission = load_mission(path)
        result = plan(mission)
        result.raise_for_status()
        pkg = build_mission(result, args.autopilot).package
        source = f"{path} (planned: {result.metrics['length_m'] / 1000.0:.3f} km, {len(pkg.items)} items)"
    else:
        pkg = load_package_file(path)
        source = str(path)
    try:
        report = _upload(pkg, args.connect, args)
    except UploadError as exc:
        return _upload_failed(exc)
    if not args.quiet:
        print_rows(f"gcsplan upload: {source}", _upload_rows(report))
    return 0


def _cmd_sim_vehicle(args: argparse.Namespace) -> int:
    import logging

    from gcsplan.simvehicle.vehicle import sim_vehicle_main

    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(name)s: %(message)s")
    if not args.verbose:
        logging.getLogger("gcsplan.mavsdk").setLevel(logging.WARNING)
    return sim_vehicle_main(args.connect, args.autopilot, home_lat_deg=args.home_lat_deg,
                            home_lon_deg=args.home_lon_deg, home_alt_m=args.home_alt_m,
                            fault_readback_seq=args.fault_readback_seq)


def _add_upload_options(p: argparse.ArgumentParser) -> None:
    from gcsplan.upload.session import DEFAULT_MESSAGE_TIMEOUT_S, DEFAULT_RETRIES, DEFAULT_TIMEOUT_S

    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"seconds to wait for an autopilot on the link (default {DEFAULT_TIMEOUT_S:g})")
    p.add_argument("--no-fence", action="store_true", help="do not upload the no-fly zones as fence circles")
    p.add_argument("--message-timeout", type=float, default=DEFAULT_MESSAGE_TIMEOUT_S, metavar="S",
                   help=f"per-message timeout of the mission protocol, seconds (default {DEFAULT_MESSAGE_TIMEOUT_S:g},"
                        " suits a 57600 baud telemetry radio)")
    p.add_argument("--retries", type=int, default=DEFAULT_RETRIES, metavar="N",
                   help=f"repeat a timed-out transfer up to N times (default {DEFAULT_RETRIES})")


def build_parser() -> argparse.ArgumentParser:
    """The argparse tree."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    common.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p = argparse.ArgumentParser(prog="gcsplan", description=__doc__, parents=[common])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sp = sub.add_parser("plan", parents=[common], help="plan a mission and write its outputs (no upload)")
    sp.add_argument("mission", help="mission YAML file")
    sp.add_argument("-o", "--output", help="output folder (default out/<mission name>/)")
    sp.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot", help="MAVLink encoding profile")
    sp.add_argument("--no-figures", action="store_true", help="do not draw figures or the report")
    sp.add_argument("--mode", choices=("paper", "optimize"),
                    help="override planner.mode: the paper's method, or the improvement mode")
    sp.set_defaults(func=_cmd_plan)

    sr = sub.add_parser("run", parents=[common],
                        help="plan, verify, write every output, upload, read back and compare (the main job)")
    sr.add_argument("mission", nargs="?", default="missions/paper-nfz.yaml",
                    help="mission YAML file (default missions/paper-nfz.yaml)")
    sr.add_argument("--connect", metavar="URL",
                    help="vehicle link, e.g. tcpout://127.0.0.1:5760 (ArduPilot SITL), udpin://0.0.0.0:14540 "
                         "(PX4 SITL), serial:///dev/ttyACM0:57600; default: the built-in simulated vehicle")
    sr.add_argument("-o", "--output", help="output folder (default out/<mission name>/)")
    sr.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot", help="MAVLink encoding profile")
    sr.add_argument("--no-figures", action="store_true", help="do not draw figures or the report")
    sr.add_argument("--mode", choices=("paper", "optimize"),
                    help="override planner.mode: the paper's method, or the improvement mode")
    _add_upload_options(sr)
    sr.set_defaults(func=_cmd_run)

    su = sub.add_parser("upload", parents=[common], help="upload a .plan, .waypoints or mission YAML to a vehicle")
    su.add_argument("file", help="mission.plan, mission.waypoints, or a mission YAML (planned first)")
    su.add_argument("--connect", metavar="URL", required=True,
                    help="vehicle link: tcpout://HOST:PORT, udpin://0.0.0.0:PORT, udpout://HOST:PORT, "
                         "serial:///dev/ttyACM0:57600")
    su.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot",
                    help="encoding profile for a mission YAML (files carry their own)")
    _add_upload_options(su)
    su.set_defaults(func=_cmd_upload)

    ss = sub.add_parser("sim-vehicle", parents=[common],
                        help="run the built-in simulated vehicle (accepts missions and fences) until Ctrl-C")
    from gcsplan.simvehicle.vehicle import add_sim_vehicle_arguments

    add_sim_vehicle_arguments(ss)
    ss.set_defaults(func=_cmd_sim_vehicle)

    sv = sub.add_parser("validate", parents=[common], help="check a mission file only")
    sv.add_argument("mission", help="mission YAML file")
    sv.set_defaults(func=_cmd_validate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gcsplan`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc: int = args.func(args)
        return rc
    except GcsplanError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
