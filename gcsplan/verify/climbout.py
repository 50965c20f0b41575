"""The verifier's check of a take-off: the roll on the runway and the straight climb-out along its heading.

In the plan's local plane, plain numbers (the verifier knows no mission file and no globe). The take-off is a
straight line from the runway start along the start heading: the roll (``roll_m``, on the ground), then the climb
(``climb_m``) to where the planned path starts. :func:`verify_climbout` runs
:func:`~gcsplan.verify.check.verify_trajectory` on each piece (exact clearance to every circle and polygon, strictly
greater than the margin) and names the piece and the zone of every problem.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from gcsplan.planner.state_space import Pose2, Segment
from gcsplan.trajectory import Trajectory
from gcsplan.verify.check import verify_trajectory
from gcsplan.zones import CircleZone, PolygonZone


@dataclass(frozen=True, slots=True, kw_only=True)
class ClimbOutVerification:
    """The verdict on a take-off's roll and climb-out; ``ok`` when ``problems`` is empty.

    ``min_clearance_m`` / ``min_clearance_zone``: the least clearance of the whole take-off and its zone ('' with
    no zones); ``problems`` one line per piece that misses the margin (its least clearance and zone).
    """

    ok: bool
    problems: tuple[str, ...]
    roll_min_clearance_m: float
    climb_min_clearance_m: float
    min_clearance_m: float
    min_clearance_zone: str
    end: Pose2


def climbout_paths(start: Pose2, *, roll_m: float, climb_m: float) -> tuple[tuple[str, Trajectory], ...]:
    """(label, straight trajectory) of the roll (when ``roll_m`` > 0) and of the climb, in flight order."""
    out: list[tuple[str, Trajectory]] = []
    pose = start
    for label, length in (("the take-off roll", roll_m), ("the climb-out", climb_m)):
        if length <= 0.0:
            continue
        seg = Segment(start=pose, curvature_1pm=0.0, length_m=length, source="takeoff")
        out.append((label, Trajectory([seg])))
        pose = seg.end
    return tuple(out)


def verify_climbout(start: Pose2, *, roll_m: float, climb_m: float, zones: Sequence[CircleZone],
                    polygons: Sequence[PolygonZone], margin_m: float, min_turn_radius_m: float
                    ) -> ClimbOutVerification:
    """Check the roll and the climb-out from ``start`` along its yaw against the zones (module docstring)."""
    problems: list[str] = []
    clear = {"the take-off roll": math.inf, "the climb-out": math.inf}
    best, best_zone = math.inf, ""
    end = start
    for label, traj in climbout_paths(start, roll_m=roll_m, climb_m=climb_m):
        s, g = traj.start, traj.end
        end = g
        rep = verify_trajectory(traj, start=(s.x_m, s.y_m, s.yaw_rad), goal=(g.x_m, g.y_m, g.yaw_rad), zones=zones,
                                margin_m=margin_m, min_turn_radius_m=min_turn_radius_m, polygons=polygons)
        clear[label] = rep.min_clearance_m
        if rep.min_clearance_m < best:
            best, best_zone = rep.min_clearance_m, rep.min_clearance_zone
        if not rep.ok:
            where = "inside" if rep.min_clearance_m <= 0.0 else f"{rep.min_clearance_m:.1f} m from"
            problems.append(f"{label} ({traj.length_m:.0f} m) is {where} zone '{rep.min_clearance_zone}'")
    return ClimbOutVerification(ok=not problems, problems=tuple(problems),
                                roll_min_clearance_m=clear["the take-off roll"],
                                climb_min_clearance_m=clear["the climb-out"], min_clearance_m=best,
                                min_clearance_zone=best_zone, end=end)


__all__ = ["ClimbOutVerification", "climbout_paths", "verify_climbout"]
