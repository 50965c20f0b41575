"""The ``## Failsafe returns`` section of ``report.md`` and its figure (issue 19, part 3).

What the export found (:class:`gcsplan.asflown.rally.ReturnPlan`): the RTL from every point of the mission as
flown, stock (to home) and with the rally points placed; the points; the stretches no placement makes safe; the
vehicle parameters the returns assume; and, after ``gcsplan fly --failsafe-at``, the returns flown in SITL.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from gcsplan.asflown.autoland import RTL_RETURN_PATH, RTL_THEN_LAND, LandingSequence
from gcsplan.asflown.rally import ReturnPlan
from gcsplan.asflown.return_path import ReturnPath, path_returns
from gcsplan.asflown.returns import evaluate_returns, onward_legs
from gcsplan.export.atomic import write_atomic
from gcsplan.flight.model import TrackingModel
from gcsplan.geo import LocalFrame
from gcsplan.units import FloatArray
from gcsplan.zones import CircleZone, PolygonZone

__all__ = ["RETURNS_TITLE", "append_returns_section", "plan_returns_section", "returns_lines"]

RETURNS_TITLE = "## Failsafe returns"
#: the figure draws a modelled return every this many metres along the mission
FIGURE_SPACING_M = 100.0


def returns_lines(plan: ReturnPlan, frame: LocalFrame, *, figure: Path | None, outdir: Path,
                  flown: Sequence[Sequence[str]] = ()) -> list[str]:
    """The section's Markdown lines (``flown``: one row per SITL return, as :data:`FLOWN_HEADER`)."""
    n = len(plan.stock)
    worst_stock = min((s.min_clearance_m for s in plan.stock), default=math.inf)
    worst = min((s.min_clearance_m for s in plan.planned), default=math.inf)
    out = [RETURNS_TITLE, "",
           f"ArduPlane RTL from every {plan.spacing_m:.0f} m of the mission as flown (the turn from the mission "
           "heading onto the straight line to the nearest rally point or home, the line, the loiter there; the "
           "calibrated "
           "flight model, docs/returns.md).", "",
           f"- stock (no rally point, to home): **{plan.stock_clear} of {n}** returns keep the {plan.margin_m:g} m "
           f"margin (worst {worst_stock:.1f} m)"]
    if plan.params.autoland == RTL_THEN_LAND:
        out.append("- with the landing (`RTL_AUTOLAND 1`): each return goes on from the loiter through the landing "
                   "sequence to the touchdown, flown from 12 points round the loiter with every about-turn both ways")
    if plan.params.autoland == RTL_RETURN_PATH:
        out.append(f"- no rally point keeps them all, so the mission is the return path (DO_RETURN_PATH_START, "
                   f"`RTL_AUTOLAND 4`: RTL rejoins the nearest leg and flies on to the landing): "
                   f"**{plan.planned_clear} of {n}** keep it (worst {worst:.1f} m)")
    if plan.rally_xy_m:
        out.append(f"- with {len(plan.rally_xy_m)} rally point(s): **{plan.planned_clear} of {n}** keep it "
                   f"(worst {worst:.1f} m)")
    if plan.stretches:
        out += ["", "Stretches whose returns miss the margin (no placement found that keeps it):", "",
                "| from m | to m | zone | min clearance m | why |", "|---|---|---|---|---|"]
        out += [f"| {s.from_m:.0f} | {s.to_m:.0f} | {s.zone} | {s.min_clearance_m:.1f} | {s.why} |"
                for s in plan.stretches]
    if plan.rally_xy_m:
        out += ["", "| rally point | lat | lon |", "|---|---|---|"]
        for k, (x, y) in enumerate(plan.rally_xy_m):
            lat, lon = frame.to_geodetic(x, y)
            out.append(f"| R{k + 1} | {float(lat):.7f} | {float(lon):.7f} |")
    if plan.rally_xy_m or plan.stretches or plan.params.autoland:
        out += ["", "Vehicle parameters these returns assume: "
                + ", ".join(f"`{k} {v:g}`" for k, v in plan.needed_params.items())
                + " (RALLY_LIMIT_KM must be at least the farthest rally distance, or 0)."]
    if flown:
        out += ["", "Flown in ArduPlane SITL (`gcsplan fly --failsafe-at`):", "",
                "| fraction | failsafe | trigger m | target | flown min clearance m | zone | margin | model m | "
                "flown vs model max m |", "|---|---|---|---|---|---|---|---|---|"]
        out += ["| " + " | ".join(row) + " |" for row in flown]
    if figure is not None:
        out += ["", f"![failsafe returns]({figure.relative_to(outdir).as_posix()})"]
    return [*out, ""]


def append_returns_section(outdir: Path, plan: ReturnPlan, *, frame: LocalFrame, model: TrackingModel,
                           mission_xy_m: FloatArray, zones: Sequence[CircleZone], polygons: Sequence[PolygonZone],
                           min_turn_radius_m: float, flown: Sequence[Sequence[str]] = (),
                           flown_tracks: Sequence[FloatArray] = (), figure: bool = True,
                           landing: LandingSequence | None = None, path_points: ReturnPath | None = None
                           ) -> list[Path]:
    """Write the section into ``outdir/report.md`` (replacing an earlier one) and, with ``figure``, ``returns.png``.

    With ``landing`` the figure draws the onward legs through the landing sequence too, and with ``path_points`` (a
    return along the mission) the rejoins instead of the lines to the rally points.
    """
    written: list[Path] = []
    fig_path: Path | None = None
    if figure:
        step = max(1, round(FIGURE_SPACING_M / plan.spacing_m))
        states = [s.state for s in plan.planned[::step]]
        if plan.params.autoland == RTL_RETURN_PATH and path_points is not None:
            tracks = path_returns(states, mission_xy_m=mission_xy_m, path=path_points, model=model, zones=zones,
                                  polygons=polygons)
        else:
            tracks = evaluate_returns(states, home_xy_m=plan.home_xy_m, rally_xy_m=plan.rally_xy_m, model=model,
                                      params=plan.params, zones=zones, polygons=polygons, keep_tracks=True,
                                      landing=landing)
        drawn = [(t.track_xy_m, t.min_clearance_m >= plan.margin_m) for t in tracks]
        for leg in onward_legs([plan.home_xy_m, *plan.rally_xy_m], landing, model=model, params=plan.params,
                               zones=zones, polygons=polygons, keep_tracks=True):
            if leg is not None:
                drawn += [(t, leg.min_clearance_m >= plan.margin_m) for t in leg.tracks_xy_m[::3]]
        from gcsplan.report.forked import child_succeeded, figure_processes, fork_child

        def draw() -> None:
            from gcsplan.report.figures.returns import write_returns_figure

            write_returns_figure(
                outdir, mission_xy_m=mission_xy_m, returns=drawn,
                flown=flown_tracks, zones=zones, polygons=polygons, margin_m=plan.margin_m,
                home_xy_m=plan.home_xy_m, rally_xy_m=plan.rally_xy_m,
                loiter_radius_m=plan.params.radius_m * model.eas2tas_sq, min_turn_radius_m=min_turn_radius_m,
                title=f"failsafe returns: stock {plan.stock_clear}/{len(plan.stock)} keep the margin, "
                      + ("along the mission (RTL_AUTOLAND 4)" if plan.params.autoland == RTL_RETURN_PATH else
                         f"with {len(plan.rally_xy_m)} rally point(s)")
                      + f" {plan.planned_clear}/{len(plan.planned)}")

        # drawn in a forked child where figures are (matplotlib stays out of the planning process)
        child = fork_child(draw, name="gcsplan-returns-figure") if figure_processes() > 1 else None
        if child is None or not child_succeeded(child, 120.0):
            draw()
        fig_path = Path(outdir) / "figures" / "returns.png"
        written.append(fig_path)
    lines = returns_lines(plan, frame, figure=fig_path, outdir=outdir, flown=flown)
    report = Path(outdir) / "report.md"
    try:
        text = report.read_text(encoding="utf-8")
    except FileNotFoundError:
        text = f"# gcsplan report: {Path(outdir).name}\n"
    head, sep, rest = text.partition("\n" + RETURNS_TITLE + "\n")
    if sep:
        nxt = rest.find("\n## ")
        head = head + (rest[nxt:] if nxt >= 0 else "")
    write_atomic(report, head.rstrip("\n") + "\n\n" + "\n".join(lines).rstrip("\n") + "\n")
    written.append(report)
    return written


def plan_returns_section(outdir: Path, export: object, result: object, *, figure: bool) -> list[Path]:
    """The section for ``gcsplan plan`` (an :class:`~gcsplan.export.files.ExportOutcome` of an ArduPilot build).

    Returns the paths written that the plan does not list already (none: report.md and figures/ are listed).
    """
    from gcsplan.asflown.autoland import landing_sequence_of
    from gcsplan.asflown.build import polygons_of, zones_of
    from gcsplan.asflown.return_path import path_points_of
    from gcsplan.export.files import ExportOutcome
    from gcsplan.result import PlanResult

    if not isinstance(export, ExportOutcome) or export.returns is None or not isinstance(result, PlanResult):
        return []
    fl = export.built.report.flight
    end = fl.goal_index if fl.reached_goal else fl.track_xy_m.shape[0]
    append_returns_section(outdir, export.returns, frame=result.frame, model=export.built.model,
                           mission_xy_m=fl.track_xy_m[:end], zones=zones_of(result), polygons=polygons_of(result),
                           min_turn_radius_m=result.mission.aircraft.min_turn_radius_m, figure=figure,
                           landing=landing_sequence_of(export.package, result.frame),
                           path_points=path_points_of(export.package, result.frame))
    return []  # report.md and figures/ are already among the plan's written paths
