"""Camera lines of a survey mission, read from its MAVLink items, and how a flown track kept them.

A camera line is a straight leg flown with the distance trigger on (issue 22). It is read from the
mission's own items, so it works for QGroundControl's stored survey items and for gcsplan's repaired
survey alike (:func:`camera_lines`):

- a ``DO_SET_CAM_TRIGG_DIST`` (MAV_CMD 206) with ``param1`` d > 0 after a position item opens a line at
  that position (QGC: the survey entry; gcsplan: the line start);
- the line runs straight through the following position items and ends at the position item followed
  by a ``DO_SET_CAM_TRIGG_DIST`` with ``param1`` 0 (QGC: the survey exit; gcsplan: the line end), or,
  when the camera stays on (QGC's "images in turnaround": no off command until the last turnaround), at
  the last position before the path turns (more than :data:`STRAIGHT_DEG` off the line's heading);
- a trigger-on at a position that continues a line already open on the same heading moves the line's
  start there (QGC's "images in turnaround" triggers at the first turnaround point and again at the
  survey entry: the entry is the line start).

The position items are NAV_WAYPOINT (16), NAV_SPLINE_WAYPOINT (82) and CONDITION_GATE (4501, which QGC
writes instead of a waypoint at the trigger points for a firmware that supports it). QGC's
"hover and capture" (a waypoint with a hold and IMAGE_START_CAPTURE, multicopter) has no line and is not
scored here.

:func:`score_camera_lines` scores a flown track (local metres, with the active mission item of each
sample) against the lines: each line is cut into stations every :data:`STATION_M`; a station's
cross-track is the smallest distance from the line at which the track passed it moving forward while
flying the line's items; the share of the line within ``tolerance_m`` is the share of stations so
passed; the triggers on the line are the camera feedback positions within the tolerance of the line
and between its ends, against ``floor(length / d) + 1`` expected (ArduPilot takes one picture at the
trigger-on, ``param3`` 1, then one every d metres). :func:`line_tolerance_m` is the tolerance used by
``gcsplan fly``: 10 % of the line spacing, at least 5 m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gcsplan.geo import LocalFrame
from gcsplan.mavlink.items import RawItem
from gcsplan.units import FloatArray

__all__ = [
    "MAV_CMD_DO_SET_CAM_TRIGG_DIST",
    "CameraLine",
    "CameraLinesScore",
    "LineScore",
    "camera_lines",
    "has_camera_commands",
    "line_spacing_m",
    "line_tolerance_m",
    "score_camera_lines",
    "score_flight_lines",
]

MAV_CMD_DO_SET_CAM_TRIGG_DIST = 206
MAV_CMD_IMAGE_START_CAPTURE = 2000
#: the items with a position a camera line runs through
POSITION_COMMANDS = frozenset({16, 82, 4501})
#: a path that turns more than this off the line's heading has left the line
STRAIGHT_DEG = 10.0
#: the along-line step at which a line's cross-track is measured
STATION_M = 1.0
#: the tolerance: this share of the line spacing, but at least TOLERANCE_FLOOR_M
TOLERANCE_SHARE_OF_SPACING = 0.10
TOLERANCE_FLOOR_M = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraLine:
    """One camera line: from the position item ``start_seq`` to ``end_seq`` (mission sequence numbers)."""

    index: int
    start_seq: int
    end_seq: int
    start_lat_deg: float
    start_lon_deg: float
    end_lat_deg: float
    end_lon_deg: float
    trigger_distance_m: float


@dataclass(frozen=True, slots=True, kw_only=True)
class LineScore:
    """How one camera line was flown (cross-track statistics over the stations passed; nan when none)."""

    index: int
    start_seq: int
    end_seq: int
    length_m: float
    trigger_distance_m: float
    tolerance_m: float
    median_cross_track_m: float
    max_cross_track_m: float
    within_share: float
    triggers_on_line: int
    triggers_expected: int

    def as_dict(self) -> dict[str, float | int | None]:
        """JSON-ready (nan as None)."""
        out: dict[str, float | int | None] = {}
        for name in self.__slots__:
            v = getattr(self, name)
            out[name] = None if isinstance(v, float) and not math.isfinite(v) else v
        return out


def has_camera_commands(items: Sequence[RawItem]) -> bool:
    """True when the mission sets a camera trigger distance or captures images."""
    return any(it.command in (MAV_CMD_DO_SET_CAM_TRIGG_DIST, MAV_CMD_IMAGE_START_CAPTURE) for it in items)


def _heading(frame: LocalFrame, a: RawItem, b: RawItem) -> tuple[float, float]:
    """(heading rad, length m) of the segment a -> b in the local frame."""
    xa, ya = frame.to_local(lat_deg=a.lat_deg, lon_deg=a.lon_deg)
    xb, yb = frame.to_local(lat_deg=b.lat_deg, lon_deg=b.lon_deg)
    return math.atan2(float(yb - ya), float(xb - xa)), math.hypot(float(xb - xa), float(yb - ya))


def _off(h0: float, h1: float) -> float:
    return abs(math.degrees((h1 - h0 + math.pi) % (2.0 * math.pi) - math.pi))


def camera_lines(items: Sequence[RawItem]) -> tuple[CameraLine, ...]:
    """The camera lines of a mission's items, in flight order (the rules: module docstring)."""
    positions: list[RawItem] = []
    on: dict[int, float] = {}
    off: set[int] = set()
    for it in items:
        if it.command in POSITION_COMMANDS and (it.x != 0 or it.y != 0):
            positions.append(it)
        elif it.command == MAV_CMD_DO_SET_CAM_TRIGG_DIST and positions:
            k = len(positions) - 1
            if it.param1 > 0.0:
                on[k] = float(it.param1)
                off.discard(k)
            else:
                off.add(k)
                on.pop(k, None)
    if not positions:
        return ()
    frame = LocalFrame(positions[0].lat_deg, positions[0].lon_deg)
    out: list[tuple[int, int, float]] = []
    start: int | None = None
    dist = 0.0
    heading: float | None = None
    camera_on = False
    for k in range(len(positions)):
        if start is not None and k > start:
            h, length = _heading(frame, positions[k - 1], positions[k])
            if length > 0.5:
                if heading is None:
                    heading = h
                elif _off(heading, h) > STRAIGHT_DEG:  # the path turned: the line ended at k - 1
                    out.append((start, k - 1, dist))
                    start, heading = None, None
        if k in on:
            if start is not None and k > start and heading is not None and k + 1 < len(positions):
                h_next, len_next = _heading(frame, positions[k], positions[k + 1])
                if len_next > 0.5 and _off(heading, h_next) <= STRAIGHT_DEG and k not in off:
                    start, dist, heading = k, on[k], None  # the camera's own re-trigger at the survey entry
                    camera_on = True
                    continue
            if start is not None and k > start:
                out.append((start, k, dist))
            start, dist, heading, camera_on = k, on[k], None, True
        elif k in off:
            if start is not None and k > start:
                out.append((start, k, dist))
            start, heading, camera_on = None, None, False
    if start is not None and camera_on and len(positions) - 1 > start:
        out.append((start, len(positions) - 1, dist))
    return tuple(
        CameraLine(index=i, start_seq=positions[a].seq, end_seq=positions[b].seq,
                   start_lat_deg=positions[a].lat_deg, start_lon_deg=positions[a].lon_deg,
                   end_lat_deg=positions[b].lat_deg, end_lon_deg=positions[b].lon_deg, trigger_distance_m=d)
        for i, (a, b, d) in enumerate(out))


def _ends(frame: LocalFrame, line: CameraLine) -> tuple[FloatArray, FloatArray]:
    a = np.array(frame.to_local(lat_deg=line.start_lat_deg, lon_deg=line.start_lon_deg), dtype=float)
    b = np.array(frame.to_local(lat_deg=line.end_lat_deg, lon_deg=line.end_lon_deg), dtype=float)
    return a, b


def line_spacing_m(lines: Sequence[CameraLine], frame: LocalFrame) -> float:
    """The median distance from each line's middle to the nearest other line within 10 deg of its heading
    (nan for fewer than two such lines)."""
    ends = [_ends(frame, ln) for ln in lines]
    gaps: list[float] = []
    for i, (a, b) in enumerate(ends):
        u = b - a
        n = float(np.hypot(*u))
        if n < 1.0:
            continue
        u = u / n
        best = math.inf
        for j, (c, d) in enumerate(ends):
            v = d - c
            m = float(np.hypot(*v))
            if j == i or m < 1.0 or abs(float(u @ (v / m))) < math.cos(math.radians(STRAIGHT_DEG)):
                continue
            mid = 0.5 * (c + d) - a
            best = min(best, abs(float(u[0] * mid[1] - u[1] * mid[0])))
        if math.isfinite(best) and best > 0.5:
            gaps.append(best)
    return float(np.median(gaps)) if gaps else math.nan


def line_tolerance_m(spacing_m: float) -> float:
    """The cross-track tolerance for a line spacing: 10 % of it, at least 5 m (5 m without a spacing)."""
    if not math.isfinite(spacing_m):
        return TOLERANCE_FLOOR_M
    return max(TOLERANCE_FLOOR_M, TOLERANCE_SHARE_OF_SPACING * spacing_m)


def score_camera_lines(
    lines: Sequence[CameraLine],
    frame: LocalFrame,
    track_xy_m: FloatArray,
    track_seq: np.ndarray | None,
    triggers_xy_m: FloatArray,
    *,
    tolerance_m: float,
) -> tuple[LineScore, ...]:
    """Each line's cross-track (median, max), the share of its length flown within ``tolerance_m`` and the
    triggers fired on it (rules: module docstring). ``track_seq`` is the active mission item of each sample;
    a line is flown while the active item is after its start, up to its end (the sample before and after
    that window join the track to it). ``track_seq`` None: the whole track is matched to each line by position
    alone (a track of another mission flying the same lines; a pass across a line covers the few stations it
    crosses)."""
    xy = np.asarray(track_xy_m, dtype=float).reshape(-1, 2)
    seq = None if track_seq is None else np.asarray(track_seq)
    trig = np.asarray(triggers_xy_m, dtype=float).reshape(-1, 2)
    out: list[LineScore] = []
    for line in lines:
        a, b = _ends(frame, line)
        u = b - a
        length = float(np.hypot(*u))
        n_st = max(1, int(length // STATION_M) + 1)
        stations = np.linspace(0.0, length, n_st)
        cross = np.full(n_st, np.inf)
        if length > 0.0 and xy.shape[0] >= 2:
            u = u / length
            idx = (np.arange(xy.shape[0]) if seq is None
                   else np.flatnonzero((seq > line.start_seq) & (seq <= line.end_seq)))
            if idx.size:
                lo, hi = max(0, int(idx[0]) - 1), min(xy.shape[0] - 1, int(idx[-1]) + 1)
                d = xy[lo:hi + 1] - a
                along = d @ u
                cr = d[:, 0] * u[1] - d[:, 1] * u[0]
                for k in range(along.shape[0] - 1):
                    a0, a1 = along[k], along[k + 1]
                    if not a1 > a0:
                        continue
                    sel = (stations >= a0) & (stations <= a1)
                    if not sel.any():
                        continue
                    w = (stations[sel] - a0) / (a1 - a0)
                    c = np.abs(cr[k] + w * (cr[k + 1] - cr[k]))
                    cross[sel] = np.minimum(cross[sel], c)
        passed = np.isfinite(cross)
        on_line = 0
        if trig.shape[0] and length > 0.0:
            d = trig - a
            along_t = d @ u
            cr_t = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
            on_line = int(np.count_nonzero((cr_t <= tolerance_m) & (along_t >= -tolerance_m)
                                           & (along_t <= length + tolerance_m)))
        dist = line.trigger_distance_m
        out.append(LineScore(
            index=line.index, start_seq=line.start_seq, end_seq=line.end_seq, length_m=length,
            trigger_distance_m=dist, tolerance_m=tolerance_m,
            median_cross_track_m=float(np.median(cross[passed])) if passed.any() else math.nan,
            max_cross_track_m=float(cross[passed].max()) if passed.any() else math.nan,
            within_share=float(np.count_nonzero(cross <= tolerance_m)) / n_st,
            triggers_on_line=on_line,
            triggers_expected=int(length // dist) + 1 if dist > 0 else 0))
    return tuple(out)


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraLinesScore:
    """The camera lines of a flight: the tolerance, the line spacing it came from, each line's score."""

    tolerance_m: float
    spacing_m: float
    lines: tuple[LineScore, ...]
    triggers_total: int

    @property
    def within_share(self) -> float:
        """The share of the total line length flown within the tolerance."""
        total = sum(ln.length_m for ln in self.lines)
        return sum(ln.within_share * ln.length_m for ln in self.lines) / total if total > 0 else math.nan

    def _tolerance_text(self) -> str:
        spacing = f"{self.spacing_m:.0f} m" if math.isfinite(self.spacing_m) else "unknown"
        return (f"tolerance {self.tolerance_m:.1f} m (10 % of the line spacing {spacing}, at least "
                f"{TOLERANCE_FLOOR_M:g} m)")

    def rows(self) -> list[tuple[str, str]]:
        """Summary rows: the lines together, then one per line."""
        fired = sum(ln.triggers_on_line for ln in self.lines)
        expected = sum(ln.triggers_expected for ln in self.lines)
        share = 100 * self.within_share
        out = [("camera lines", f"{len(self.lines)} lines, {share:.1f} % of their length flown within "
                                f"{self.tolerance_m:.1f} m; triggers on the lines {fired} of {expected} expected "
                                f"({self.triggers_total} CAMERA_FEEDBACK in all); {self._tolerance_text()}")]
        for ln in self.lines:
            out.append((f"  line {ln.index + 1}", _line_text(ln)))
        return out

    def markdown(self) -> list[str]:
        """The report.md lines: a sentence and a table, one row per line."""
        lines = ["", f"Camera lines (DO_SET_CAM_TRIGG_DIST on to off, straight): {len(self.lines)}, "
                     f"{100 * self.within_share:.1f} % of their length flown within the {self._tolerance_text()}; "
                     f"{self.triggers_total} CAMERA_FEEDBACK in all.", "",
                 "| line | items | length | cross-track median | max | within tolerance | triggers on line / "
                 "expected |",
                 "|---|---|---|---|---|---|---|"]
        for ln in self.lines:
            lines.append(f"| {ln.index + 1} | {ln.start_seq}-{ln.end_seq} | {ln.length_m:.0f} m | "
                         f"{_m(ln.median_cross_track_m)} | {_m(ln.max_cross_track_m)} | "
                         f"{100 * ln.within_share:.1f} % | "
                         f"{ln.triggers_on_line} / {ln.triggers_expected} |")
        return lines

    def document(self, shots: FloatArray | None = None) -> dict[str, object]:
        """The ``camera_lines`` block of ``sitl_flight.json``; ``shots``: the CAMERA_FEEDBACK rows (time, lat,
        lon, image index) of the flight, kept as ``camera_feedback``."""
        rows = np.zeros((0, 4)) if shots is None else np.asarray(shots, dtype=float).reshape(-1, 4)
        return {"camera_feedback": {"t_s": [round(float(v), 3) for v in rows[:, 0]],
                                    "lat_deg": [round(float(v), 8) for v in rows[:, 1]],
                                    "lon_deg": [round(float(v), 8) for v in rows[:, 2]],
                                    "image_index": [int(v) for v in rows[:, 3]]},"tolerance_m": self.tolerance_m,
                "line_spacing_m": self.spacing_m if math.isfinite(self.spacing_m) else None,
                "tolerance_rule": f"{TOLERANCE_SHARE_OF_SPACING:g} x line spacing, at least {TOLERANCE_FLOOR_M:g} m",
                "within_share": None if not math.isfinite(self.within_share) else self.within_share,
                "triggers_total": self.triggers_total, "lines": [ln.as_dict() for ln in self.lines]}


def _m(v: float) -> str:
    return f"{v:.1f} m" if math.isfinite(v) else "not flown"


def _line_text(ln: LineScore) -> str:
    return (f"items {ln.start_seq}-{ln.end_seq}, {ln.length_m:.0f} m: cross-track median "
            f"{_m(ln.median_cross_track_m)}, "
            f"max {_m(ln.max_cross_track_m)}, {100 * ln.within_share:.1f} % within; triggers {ln.triggers_on_line} of "
            f"{ln.triggers_expected}")


def score_flight_lines(items: Sequence[RawItem], frame: LocalFrame, track_xy_m: FloatArray,
                       track_seq: np.ndarray | None, feedback: FloatArray) -> CameraLinesScore | None:
    """The camera lines of ``items`` scored against a flight (None when the mission has no camera line).

    ``feedback``: one (time, lat_deg, lon_deg, image index) row per CAMERA_FEEDBACK of the flight.
    """
    lines = camera_lines(items)
    if not lines:
        return None
    rows = np.asarray(feedback, dtype=float).reshape(-1, 4)
    e, n = frame.to_local(lat_deg=rows[:, 1], lon_deg=rows[:, 2])
    spacing = line_spacing_m(lines, frame)
    tol = line_tolerance_m(spacing)
    scores = score_camera_lines(lines, frame, track_xy_m, track_seq, np.column_stack([e, n]), tolerance_m=tol)
    return CameraLinesScore(tolerance_m=tol, spacing_m=spacing, lines=scores, triggers_total=int(rows.shape[0]))
