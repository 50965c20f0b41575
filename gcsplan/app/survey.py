"""Fixed-wing survey repair: order the camera lines for the aircraft and make them via points of the route.

:func:`expand_survey` takes a mission with a :class:`~gcsplan.mission.survey.Survey` (from a QGC plan's
survey or corridor scan, or a mission YAML's ``survey:`` polygon) and returns the mission the route
machinery plans (:mod:`gcsplan.app.route`): each camera line becomes four via points with the line's
heading (the lead-in start, the line start, the line end, the lead-out end), so the legs between them are
one straight line through the camera segment, and every turn between lines is planned by the kinematic
search at R, clear of the zones by the margin. The camera commands ride on the middle two as carried items
(:class:`~gcsplan.mission.route.CarriedItem`): the trigger "on" (with the survey's other camera commands)
after the mission waypoint at the line start, the trigger "off" after the one at the line end. The
resampler keeps no vertex on a straight, so the export adds a waypoint at each of those route points
(:func:`gcsplan.asflown.build.pin_carried_points`; a waypoint on a straight changes nothing flown), and the
camera triggers on the line only.

- **Lead-in**: ``max(R, 4 L1)`` where ``L1 = ζ T V / π`` is the L1 distance of the vehicle the mission is
  exported for (:func:`gcsplan.flight.model.default_tracking_model` with ``export.vehicle``: the ArduPlane
  SITL plane, ``T`` = 15 s and ``ζ`` = 0.75 at its speed, or its dynamically similar copy). After the
  planned turn ends tangent to the line at the lead-in start, the aircraft (which lags the planned turn)
  converges on the line within about two L1 distances; four leave the cross-track at the line start below
  the stated tolerance, ``0.02 R`` (:data:`SETTLE_TOLERANCE_PER_RADIUS`; measured with the flight model in
  ``tests/test_survey.py``: at most 1.3 m at R = 100 m, against 2.7 m with two L1 distances).
  **Lead-out**: ``L1``, the most an ArduPlane turns early before a waypoint (its switching distance is
  ``min(WP_RADIUS, L1)``), so the line end is flown straight.
- **Order**: each line in either direction; the cost between two lines is the Dubins distance at R from
  the lead-out end pose of one to the lead-in start pose of the next, plus the legs from the point
  before the survey and to the point after it. Up to :data:`EXACT_MAX_LINES` lines the order is exact
  (dynamic programming over subsets); beyond, the best of greedy from the best first line, the alternate
  and the skip-n order below, then 2-opt (segment
  reversal with the directions flipped) and Or-opt (moving one line, either direction) until no move
  improves. Deterministic (ties go to the lower line number).
- **Compared orders** (lengths by the same measure, lines + lead-ins/outs + Dubins turns at R, zones not
  counted): ``alternate`` (boustrophedon: neighbour after neighbour, directions alternating), ``skip-<n>``
  (every ``n+1``-th line, ``n = ceil(2R / spacing) - 1``, so consecutive lines are at least 2R apart, then
  back through the ones left) and ``qgc``: QGC's stored order and directions flown as stored, each line
  with its turnaround extension (``TurnAroundDistance``) on both sides, joined by Dubins turns at R.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from gcsplan.app.solve import build_problem
from gcsplan.app.survey_clearance import clear_turn_length_m, escapes, segment_clearance_m, shortest_clear
from gcsplan.app.survey_order import best_directions, exact_order, heuristic_order, pattern, tour_cost
from gcsplan.errors import MissionFileError
from gcsplan.geo import LocalFrame
from gcsplan.mission import Mission
from gcsplan.mission.route import CarriedItem, ViaPoint
from gcsplan.mission.survey import OrderedLine, Survey, SurveyLine, SurveyRoute
from gcsplan.planner.dubins import shortest_length_m
from gcsplan.planner.problem import PlanningProblem, PlanStatus
from gcsplan.planner.state_space import Pose2
from gcsplan.units import yaw_rad_to_heading_deg

#: the flight model's ArduPlane NAVL1_PERIOD (s) and NAVL1_DAMPING (gcsplan.flight.model)
L1_PERIOD_S = 15.0
L1_DAMPING = 0.75
#: the cross-track the lead-in leaves at the line start, per metre of R (2 m at R = 100 m), as simulated by the
#: flight model (tests/test_survey.py)
SETTLE_TOLERANCE_PER_RADIUS = 0.02
#: the most lines ordered exactly (dynamic programming over subsets: 2^n n^2 steps)
EXACT_MAX_LINES = 12
#: the search region around each leg of a survey mission, per metre of R (unless ``planner.region_margin_m``
#: is set): the turn from one line to a close one loops out by up to 2R beyond both ends
REGION_MARGIN_PER_RADIUS = 3.0
#: via points per camera line: lead-in start, line start, line end, lead-out end
VIA_PER_LINE = 4
#: the lead-in in L1 distances
LEAD_IN_L1 = 4.0


@dataclass(frozen=True, slots=True, kw_only=True)
class _Line:
    """A line in the local plane: camera segment a->b, unit direction, in/out poses both ways."""

    line: SurveyLine
    a: tuple[float, float]
    b: tuple[float, float]
    length_m: float
    yaw_rad: float
    #: (lead-in start pose, lead-out end pose) flown forward (a->b) and reversed (b->a)
    fwd: tuple[Pose2, Pose2]
    rev: tuple[Pose2, Pose2]
    offset_m: float

    def poses(self, reverse: bool) -> tuple[Pose2, Pose2]:
        return self.rev if reverse else self.fwd


def l1_distance_m(mission: Mission) -> float:
    """The L1 distance of the vehicle the mission is exported for (ArduPlane's rule, ``export.vehicle``)."""
    from gcsplan.flight.model import default_tracking_model
    from gcsplan.settings import Autopilot

    veh = mission.export.vehicle
    sim = None if veh.similarity == "auto" else veh.similarity == "on"
    try:
        model = default_tracking_model(Autopilot.ARDUPILOT, min_turn_radius_m=mission.aircraft.min_turn_radius_m,
                                       cruise_speed_m_s=mission.aircraft.cruise_speed_m_s,
                                       ground_speed_m_s=veh.ground_speed_m_s, similarity=sim, **veh.overrides())
    except ValueError:  # refused with its message at export (gcsplan.asflown.build.vehicle_model)
        return L1_DAMPING * L1_PERIOD_S * mission.aircraft.cruise_speed_m_s / math.pi
    return veh.l1_distance_m if veh.l1_distance_m is not None else model.l1_distance_m


def lead_lengths_m(mission: Mission) -> tuple[float, float]:
    """(lead-in, lead-out) in metres (module docstring)."""
    l1 = l1_distance_m(mission)
    return max(mission.planning_radius_m, LEAD_IN_L1 * l1), l1


def _local_lines(lines: Sequence[SurveyLine], frame: LocalFrame, lead_in: float, lead_out: float) -> list[_Line]:
    out: list[_Line] = []
    h0 = None
    for ln in lines:
        e, n = frame.to_local(lat_deg=np.array([ln.start_lat_deg, ln.end_lat_deg]),
                              lon_deg=np.array([ln.start_lon_deg, ln.end_lon_deg]))
        a, b = (float(e[0]), float(n[0])), (float(e[1]), float(n[1]))
        length = math.dist(a, b)
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        ux, uy = math.cos(yaw), math.sin(yaw)
        back = yaw + math.pi
        fwd = (Pose2(a[0] - lead_in * ux, a[1] - lead_in * uy, yaw), Pose2(b[0] + lead_out * ux, b[1] + lead_out * uy,
                                                                          yaw))
        rev = (Pose2(b[0] + lead_in * ux, b[1] + lead_in * uy, math.remainder(back, 2 * math.pi)),
               Pose2(a[0] - lead_out * ux, a[1] - lead_out * uy, math.remainder(back, 2 * math.pi)))
        h0 = yaw if h0 is None else h0
        mx, my = 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])
        out.append(_Line(line=ln, a=a, b=b, length_m=length, yaw_rad=yaw, fwd=fwd, rev=rev,
                         offset_m=-mx * math.sin(h0) + my * math.cos(h0)))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class _Ends:
    """The poses before and after the survey (a point without a heading is reached by its distance)."""

    before: Pose2
    before_has_heading: bool
    after: Pose2
    after_has_heading: bool


def _cost_from(before: _Ends, p: Pose2, r: float) -> float:
    if before.before_has_heading:
        return shortest_length_m(before.before, p, r)
    return math.hypot(p.x_m - before.before.x_m, p.y_m - before.before.y_m)


def _cost_to(ends: _Ends, p: Pose2, r: float) -> float:
    if ends.after_has_heading:
        return shortest_length_m(p, ends.after, r)
    return math.hypot(p.x_m - ends.after.x_m, p.y_m - ends.after.y_m)


def _cost_tables(lines: list[_Line], ends: _Ends, r: float, problem: PlanningProblem | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Node k = 2 i + d (line i, d = 1 reversed): (first[k], between[k, k'], last[k], straight[k], and
    turn_blocked[k, k']: no Dubins path of that turn keeps the margin).

    With ``problem``, a turn between lines costs the shortest Dubins path clear of its zones by the margin
    (:func:`clear_turn_length_m`)."""
    n = 2 * len(lines)
    poses = [ln.poses(bool(d)) for ln in lines for d in (0, 1)]
    first = np.array([_cost_from(ends, p[0], r) for p in poses])
    last = np.array([_cost_to(ends, p[1], r) for p in poses])
    between = np.full((n, n), np.inf)
    turn_blocked = np.zeros((n, n), dtype=bool)
    for k in range(n):
        for q in range(n):
            if k // 2 != q // 2:
                between[k, q], clear = clear_turn_length_m(problem, poses[k][1], poses[q][0], r)
                turn_blocked[k, q] = not clear
    straight = np.array([math.dist((p[0].x_m, p[0].y_m), (p[1].x_m, p[1].y_m)) for p in poses])
    return first, between, last, straight, turn_blocked


def _qgc_length_m(lines: list[_Line], ends: _Ends, r: float) -> float:
    """QGC's stored order and directions: each line with its turnaround both sides, Dubins turns at R between."""
    total = 0.0
    prev: Pose2 | None = None
    for ln in lines:
        ux, uy = math.cos(ln.yaw_rad), math.sin(ln.yaw_rad)
        t = ln.line.turnaround_m
        a = Pose2(ln.a[0] - t * ux, ln.a[1] - t * uy, ln.yaw_rad)
        b = Pose2(ln.b[0] + t * ux, ln.b[1] + t * uy, ln.yaw_rad)
        total += ln.length_m + 2.0 * t + (_cost_from(ends, a, r) if prev is None else shortest_length_m(prev, a, r))
        prev = b
    assert prev is not None
    return total + _cost_to(ends, prev, r)


def _signed(tour: Sequence[int], lines: list[_Line]) -> tuple[int, ...]:
    return tuple(-lines[k // 2].line.number if k % 2 else lines[k // 2].line.number for k in tour)


def _node_escapes(problem: PlanningProblem, ln: _Line, reverse: int) -> bool:
    """The line flown that way can be reached and left: its lead-in start escapes backwards and its lead-out end
    forwards (:func:`escapes`)."""
    p_in, p_out = ln.poses(bool(reverse))
    back = Pose2(p_in.x_m, p_in.y_m, p_in.yaw_rad + math.pi)
    r = problem.min_turn_radius_m
    return escapes(problem, p_out, r) and escapes(problem, back, r)


def _check_clear(mission: Mission, survey: Survey, lines: list[_Line], problem: PlanningProblem) -> set[int]:
    """Raise when a camera line is not clear by the margin; the nodes (2 i + reversed) whose lead-in/out is not,
    or whose lead-in start or lead-out end is trapped (:func:`_node_escapes`)."""
    margin = problem.margin_m
    blocked: set[int] = set()
    for i, ln in enumerate(lines):
        d, zone = segment_clearance_m(problem, ln.a, ln.b)
        if d <= margin:
            where = "is inside" if d < 0 else "comes within the margin of"
            raise MissionFileError(f"{_line_where(mission, survey, ln)}: its camera line {where} zone {zone} "
                                   f"({d:.1f} m from it); every camera line must be clear of the zones by the margin "
                                   f"({margin:g} m)")
        why = ""
        for rev in (0, 1):
            p_in, p_out = ln.poses(bool(rev))
            d, zone = segment_clearance_m(problem, (p_in.x_m, p_in.y_m), (p_out.x_m, p_out.y_m))
            if d <= margin:
                why = f"comes within the margin of zone {zone} ({d:.1f} m from it)"
            elif not _node_escapes(problem, ln, rev):
                why = "ends too close to a zone to turn at R clear of it by the margin"
            else:
                continue
            blocked.add(2 * i + rev)
        if {2 * i, 2 * i + 1} <= blocked:
            raise MissionFileError(f"{_line_where(mission, survey, ln)}: its lead-in or lead-out (either way) {why}; "
                                   f"every camera line must be clear of the zones by the margin ({margin:g} m)")
    return blocked


def _line_where(mission: Mission, survey: Survey, ln: _Line) -> str:
    s = ln.line
    return (f"{mission.source}: {survey.where} {s.label} ({s.start_lat_deg:.6f}, {s.start_lon_deg:.6f} -> "
            f"{s.end_lat_deg:.6f}, {s.end_lon_deg:.6f})")


#: the lead-in and lead-out of a line, as fractions of the full ones, tried in turn until one direction is clear
LEAD_SCALES = (1.0, 0.5, 0.25, 0.1)


def _fit_leads(mission: Mission, survey: Survey, frame: LocalFrame, problem: PlanningProblem, lead_in: float,
               lead_out: float, start_at: dict[int, int] | None = None
               ) -> tuple[list[_Line], set[int], tuple[str, ...]]:
    """The lines with their leads, the blocked nodes, and the lines whose leads had to be shortened.

    A line whose full lead-in or lead-out comes within the margin of a zone both ways is tried with the leads
    scaled by :data:`LEAD_SCALES` (line ``i`` from ``LEAD_SCALES[start_at[i]]`` on: a line whose leads leave no
    turn clear of the zones): the aircraft then may still be converging at the line start (said in the
    report); when even the shortest is not clear, or the camera line itself is not, the error names them.
    """
    lines = _local_lines(survey.lines, frame, lead_in, lead_out)
    blocked: set[int] = set()
    shortened: list[str] = []
    for i, ln in enumerate(lines):
        for scale in LEAD_SCALES[(start_at or {}).get(i, 0):]:
            short = _local_lines([ln.line], frame, lead_in * scale, lead_out * scale)[0]
            trial = replace(ln, fwd=short.fwd, rev=short.rev)
            try:
                nodes = _check_clear(mission, survey, [trial], problem)
            except MissionFileError:
                if scale == LEAD_SCALES[-1]:
                    raise
                continue
            lines[i] = trial
            blocked |= {2 * i + node for node in nodes}
            if scale < 1.0:
                shortened.append(f"{ln.line.label}: lead-in {lead_in * scale:.0f} m and lead-out "
                                 f"{lead_out * scale:.0f} m ({scale:g} of the full ones, which come within the "
                                 "margin of a zone or leave no turn clear of it); the aircraft may still be "
                                 "converging at its start")
            break
    return lines, blocked, tuple(shortened)


def _turn_dead_lines(turn_blocked: np.ndarray, blocked: set[int], n_lines: int) -> list[int]:
    """Lines with a flyable direction every turn out of which (or into which) is blocked."""
    dead = []
    for i in range(n_lines):
        for k in (2 * i, 2 * i + 1):
            if k in blocked:
                continue
            others = [q for q in range(2 * n_lines) if q // 2 != i and q not in blocked]
            if others and (all(turn_blocked[k, q] for q in others) or all(turn_blocked[q, k] for q in others)):
                dead.append(i)
                break
    return dead


def _ends(mission: Mission, frame: LocalFrame, problem: PlanningProblem, after_via: int) -> _Ends:
    def pose_of(i: int) -> tuple[Pose2, bool]:  # route point i: 0 start, 1.. via, len+1 goal
        if i == 0:
            return problem.start, True
        if i == len(mission.via) + 1:
            return problem.goal, True
        v = mission.via[i - 1]
        e, n = frame.to_local(lat_deg=v.lat_deg, lon_deg=v.lon_deg)
        if v.heading_deg is None:
            return Pose2(float(e), float(n), 0.0), False
        from gcsplan.app.solve import heading_to_yaw_rad

        yaw = heading_to_yaw_rad(mission, frame, lat_deg=v.lat_deg, lon_deg=v.lon_deg, heading_deg=v.heading_deg)
        return Pose2(float(e), float(n), yaw), True

    (b, bh), (a, ah) = pose_of(after_via), pose_of(after_via + 1)
    return _Ends(before=b, before_has_heading=bh, after=a, after_has_heading=ah)


def _avoid(survey: Survey, lines: list[_Line], first: np.ndarray, between: np.ndarray, last: np.ndarray) -> None:
    """Leave the survey's :attr:`~gcsplan.mission.survey.Survey.avoid_turns` out of the cost tables (in place)."""
    node = {ln.line.number: 2 * i for i, ln in enumerate(lines)}

    def of(signed: int) -> int:
        return node[abs(signed)] + (1 if signed < 0 else 0)

    for a, b in survey.avoid_turns:
        if (a and abs(a) not in node) or (b and abs(b) not in node):
            continue
        if a == 0:
            first[of(b)] = np.inf
        elif b == 0:
            last[of(a)] = np.inf
        else:
            between[of(a), of(b)] = np.inf


#: how many times :func:`expand_survey` re-orders the lines round turns the search cannot fly
MAX_REORDERS = 8


def _unsearchable(tour: Sequence[int], lines: list[_Line], ends: _Ends, problem: PlanningProblem, mission: Mission,
                  searched: dict[tuple[int, int], bool]) -> list[tuple[int, int]]:
    """The transitions of ``tour`` that the route's search would not fly: (node, node'), with -1 for the pose
    before or after the survey (when it has a heading; else the leg is the route's to plan).

    A transition whose shortest Dubins path keeps the margin is flown as that path (the route's
    ``dubins_first``); any other is searched as the route will search it (same planner settings, the survey's
    region margin), and ``searched`` remembers the outcome.
    """
    from gcsplan.app.solve import run_search

    r = problem.min_turn_radius_m
    config = mission.planner
    if "region_margin_m" not in dict(mission.planner_overrides):
        config = replace(config, region_margin_m=max(config.region_margin_m, REGION_MARGIN_PER_RADIUS * r))
    hops: list[tuple[int, int, Pose2, Pose2]] = []
    if ends.before_has_heading:
        hops.append((-1, tour[0], ends.before, lines[tour[0] // 2].poses(bool(tour[0] % 2))[0]))
    for a, b in itertools.pairwise(tour):
        hops.append((a, b, lines[a // 2].poses(bool(a % 2))[1], lines[b // 2].poses(bool(b % 2))[0]))
    if ends.after_has_heading:
        hops.append((tour[-1], -1, lines[tour[-1] // 2].poses(bool(tour[-1] % 2))[1], ends.after))
    failed = []
    for a, b, p, q in hops:
        if (a, b) not in searched:
            if shortest_clear(problem, p, q, r):
                searched[(a, b)] = True
            else:
                leg = PlanningProblem(start=p, goal=q, zones=problem.zones, margin_m=problem.margin_m,
                                      min_turn_radius_m=r, polygons=problem.polygons)
                searched[(a, b)] = run_search(leg, config).status is PlanStatus.SOLVED
        if not searched[(a, b)]:
            failed.append((a, b))
    return failed


def _compass_deg(mission: Mission, frame: LocalFrame, x_m: float, y_m: float, yaw_rad: float) -> float:
    if mission.heading_reference == "grid":
        h = yaw_rad_to_heading_deg(yaw_rad)
    else:
        h = frame.grid_yaw_to_true_heading_deg(east_m=x_m, north_m=y_m, yaw_rad=yaw_rad)
    h = round(h % 360.0, 9)
    return 0.0 if h >= 360.0 else h


def expand_survey(mission: Mission) -> Mission:
    """The mission with its survey's lines as via points and camera items (module docstring).

    A mission without a survey, or already expanded, is returned as it is.

    Raises
    ------
    MissionFileError
        When the survey has no lines or a line (with its lead-in and lead-out) is not clear of a zone by the
        margin (naming the line and the zone).
    """
    survey = mission.survey
    if survey is None or mission.survey_route is not None:
        return mission
    if not survey.lines:
        raise MissionFileError(f"{mission.source}: {survey.where} has no camera lines; a survey needs at least one")
    frame, problem = build_problem(mission)
    r = mission.planning_radius_m
    lead_in, lead_out = lead_lengths_m(mission)
    start_at: dict[int, int] = {}
    while True:  # shorten the leads of lines that leave no turn clear, while that helps (module docstring)
        lines, blocked, shortened = _fit_leads(mission, survey, frame, problem, lead_in, lead_out, start_at)
        ends = _ends(mission, frame, problem, survey.after_via)
        first, between, last, straight, turn_blocked = _cost_tables(lines, ends, r, problem)
        for k in blocked:  # a direction whose lead-in or lead-out is not clear is not flown
            first[k] = last[k] = np.inf
            between[k, :] = between[:, k] = np.inf
        _avoid(survey, lines, first, between, last)
        # turns no Dubins path of which keeps the margin are left out when a tour without them exists (the search
        # might not find a way round the zone); otherwise they stay, penalised
        strict = np.where(turn_blocked, np.inf, between)
        if len(lines) > EXACT_MAX_LINES:
            break
        trial = exact_order(first, strict, last)
        if len(trial) == len(lines) and math.isfinite(tour_cost(trial, first, strict, last, straight)):
            between = strict
            break
        grow = [i for i in _turn_dead_lines(turn_blocked, blocked, len(lines))
                if start_at.get(i, 0) < len(LEAD_SCALES) - 1]
        if not grow:
            break
        for i in grow:
            start_at[i] = start_at.get(i, 0) + 1
    across = sorted(range(len(lines)), key=lambda i: (lines[i].offset_m, i))
    spacing = survey.line_spacing_m
    skip = max(1, math.ceil(2.0 * r / spacing) - 1) if spacing > 0 else 1
    alt = best_directions(across, first, between, last, straight)
    skip_tour = best_directions(pattern(across, skip)[0], first, between, last, straight)
    method = "exact" if len(lines) <= EXACT_MAX_LINES else "heuristic"
    searched: dict[tuple[int, int], bool] = {}
    for _ in range(MAX_REORDERS + 1):  # re-order round the turns the search cannot fly (module docstring)
        if method == "exact":
            tour = exact_order(first, between, last)
        else:
            tour = heuristic_order(first, between, last, straight, seeds=(alt, skip_tour))
        if len(tour) != len(lines) or not math.isfinite(tour_cost(tour, first, between, last, straight)):
            break
        failed = _unsearchable(tour, lines, ends, problem, mission, searched)
        if not failed:
            break
        for a, b in failed:
            if a < 0:
                first[b] = np.inf
            elif b < 0:
                last[a] = np.inf
            else:
                between[a, b] = np.inf
    if len(tour) != len(lines) or not math.isfinite(tour_cost(tour, first, between, last, straight)):
        raise MissionFileError(f"{mission.source}: {survey.where}: no order flies every camera line clear of the zones "
                               f"by the margin ({problem.margin_m:g} m)")
    orders = (
        ("gcsplan", _signed(tour, lines), tour_cost(tour, first, between, last, straight)),
        ("alternate", _signed(alt, lines), tour_cost(alt, first, between, last, straight)),
        (f"skip-{skip}", _signed(skip_tour, lines), tour_cost(skip_tour, first, between, last, straight)),
        ("qgc", tuple(ln.line.number for ln in lines), _qgc_length_m(lines, ends, r)),
    )
    new_via: list[ViaPoint] = []
    ordered: list[OrderedLine] = []
    carried: list[CarriedItem] = []
    k0 = survey.after_via
    for pos, k in enumerate(tour):
        ln = lines[k // 2]
        rev = bool(k % 2)
        p_in, p_out = ln.poses(rev)
        s_xy, e_xy = (ln.b, ln.a) if rev else (ln.a, ln.b)
        lat, lon = frame.to_geodetic(np.array([p_in.x_m, p_out.x_m, s_xy[0], e_xy[0]]),
                                     np.array([p_in.y_m, p_out.y_m, s_xy[1], e_xy[1]]))
        heading = _compass_deg(mission, frame, p_in.x_m, p_in.y_m, p_in.yaw_rad)
        via_index = k0 + VIA_PER_LINE * pos
        # lead-in start, line start, line end, lead-out end: one straight line, the camera on between the middle two
        for x_m, y_m, j in ((p_in.x_m, p_in.y_m, 0), (s_xy[0], s_xy[1], 2), (e_xy[0], e_xy[1], 3),
                            (p_out.x_m, p_out.y_m, 1)):
            new_via.append(ViaPoint(lat_deg=float(lat[j]), lon_deg=float(lon[j]),
                                    heading_deg=_compass_deg(mission, frame, x_m, y_m, p_in.yaw_rad),
                                    alt_m=survey.altitude_m))
        s_ll = (float(lat[2]), float(lon[2]))
        e_ll = (float(lat[3]), float(lon[3]))
        point = via_index + 1  # route point of the lead-in start (0 is the start); the line start is point + 1
        src = ln.line
        carried += [replace(c, point=point + 1) for c in src.on_items]
        carried += [replace(c, point=point + 2) for c in src.off_items]
        ordered.append(OrderedLine(line=src, order=pos + 1, reversed=rev, heading_deg=heading,
                                   start_lat_deg=s_ll[0], start_lon_deg=s_ll[1], end_lat_deg=e_ll[0],
                                   end_lon_deg=e_ll[1], length_m=ln.length_m, via_index=via_index))
    shift = VIA_PER_LINE * len(tour)
    old = [replace(c, point=c.point + shift) if c.point > k0 else c for c in mission.carried_items]
    before = [c for c in old if c.point <= k0]
    after = [replace(c, point=k0 + shift) for c in survey.after_items] + [c for c in old if c.point > k0]
    route = SurveyRoute(lines=tuple(ordered), lead_in_m=lead_in, lead_out_m=lead_out,
                        settle_tolerance_m=SETTLE_TOLERANCE_PER_RADIUS * mission.aircraft.min_turn_radius_m,
                        method=method, orders=orders, shortened=shortened,
                        qgc_measure="QGC's stored order and directions, each line with its turnaround "
                                    f"({survey.turnaround_m:g} m) both sides, Dubins turns at R between",
                        source_via=mission.via, source_carried_items=mission.carried_items,
                        source_planner=mission.planner)
    via = mission.via[:k0] + tuple(new_via) + mission.via[k0:]
    planner = mission.planner
    if "region_margin_m" not in dict(mission.planner_overrides):  # a turn between close lines loops out by 2R
        planner = replace(planner, region_margin_m=max(planner.region_margin_m, REGION_MARGIN_PER_RADIUS * r))
    return replace(mission, via=via, carried_items=tuple(before + carried + after), survey_route=route,
                   planner=planner)
