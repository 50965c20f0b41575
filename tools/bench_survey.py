"""Fly seeded fixed-wing surveys in ArduPlane SITL: QGroundControl's own order against gcsplan's repair (issue 22).

For each survey of ``tools/make_surveys.py`` (line spacing below 2 R, zones beside the field):

1. **QGC's order**: the ``.plan`` flown as QGroundControl stored it (``gcsplan fly FILE.plan``:
   :func:`gcsplan.app.fly.fly_source`), SITL instance 13;
2. **gcsplan**: ``gcsplan plan FILE.plan --min-turn-radius-m R --safety-margin-m M -o DIR``, then
   ``DIR/mission.plan`` flown the same way, SITL instance 14.

Each flight is scored by ``gcsplan fly`` itself (its camera lines: :mod:`gcsplan.flight.camera_lines`). When
the repaired plan has no camera line of its own (a repair that drops the trigger commands), its track is
scored against the input's lines by position alone (marked ``by position``). The table: planned length,
flight time (the mission part), the share of each camera line's length flown within the tolerance (all
lines together and the worst line), triggers on the lines against the expected count, min clearance to the
zones.

``python tools/bench_survey.py [--count 6] [--seed 22] [--speedup 20] [--margin 30] [--out DIR]``
(needs ``$GCSPLAN_ARDUPLANE``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_surveys import make_survey

from gcsplan.app.fly import FlyOptions, FlyOutcome, fly_source
from gcsplan.export.readers import load_package_file
from gcsplan.flight.camera_lines import CameraLinesScore, score_flight_lines
from gcsplan.sitl.run import path_length_m

QGC_INSTANCE, GCSPLAN_INSTANCE = 13, 14


@dataclass(frozen=True, slots=True, kw_only=True)
class Row:
    """One flight of one survey."""

    survey: str
    order: str
    length_m: float
    time_s: float
    camera: CameraLinesScore | None
    matched: str
    min_clearance_m: float
    note: str = ""


def _row(survey: str, order: str, outcome: FlyOutcome, camera: CameraLinesScore | None, matched: str) -> Row:
    return Row(survey=survey, order=order, length_m=path_length_m(outcome.run.package.items),
               time_s=outcome.score.duration_s, camera=camera, matched=matched,
               min_clearance_m=outcome.score.flown.min_clearance_m)


def _by_position(src: Path, outcome: FlyOutcome) -> CameraLinesScore | None:
    """The input's camera lines scored against another mission's track (position alone)."""
    pkg = load_package_file(src)
    scene = outcome.scene
    tr = outcome.run.track
    e, n = scene.frame.to_local(lat_deg=tr.lat_deg, lon_deg=tr.lon_deg)
    return score_flight_lines(pkg.items, scene.frame, np.column_stack([e, n]), None, tr.camera_feedback)


def bench(count: int, seed: int, speedup: float, margin_m: float, out: Path) -> list[Row]:
    """Fly each survey both ways; the rows (a failed flight is a row with its error as the note)."""
    rows: list[Row] = []
    for k in range(count):
        path, spec = make_survey(seed, k, out / "surveys")
        name = spec.name
        t0 = time.monotonic()
        try:
            qgc = fly_source(path, outdir=out / name / "qgc",
                             options=FlyOptions(speedup=speedup, instance=QGC_INSTANCE, progress=False))
            rows.append(_row(name, "QGC", qgc, qgc.camera, "own items"))
        except Exception as exc:
            rows.append(Row(survey=name, order="QGC", length_m=math.nan, time_s=math.nan, camera=None, matched="",
                            min_clearance_m=math.nan, note=" ".join(str(exc).split())[:160]))
        rep = out / name / "gcsplan"
        cmd = [sys.executable, "-m", "gcsplan", "plan", str(path), "--min-turn-radius-m",
               f"{spec.min_turn_radius_m:.1f}", "--safety-margin-m", f"{margin_m:g}", "-o", str(rep)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0 or not (rep / "mission.plan").exists():
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            rows.append(Row(survey=name, order="gcsplan", length_m=math.nan, time_s=math.nan, camera=None,
                            matched="", min_clearance_m=math.nan, note=f"plan exit {done.returncode}: {last[:160]}"))
            continue
        try:
            ours = fly_source(rep / "mission.plan", outdir=rep,
                              options=FlyOptions(speedup=speedup, instance=GCSPLAN_INSTANCE, progress=False))
            if ours.camera is not None:
                rows.append(_row(name, "gcsplan", ours, ours.camera, "own items"))
            else:
                rows.append(_row(name, "gcsplan", ours, _by_position(path, ours), "by position"))
        except Exception as exc:
            rows.append(Row(survey=name, order="gcsplan", length_m=math.nan, time_s=math.nan, camera=None,
                            matched="", min_clearance_m=math.nan, note=" ".join(str(exc).split())[:160]))
        print(f"{name}: {time.monotonic() - t0:.0f} s wall", file=sys.stderr, flush=True)
    return rows


def _cells(r: Row) -> list[str]:
    c = r.camera
    if c is None:
        lines = within = worst = trig = "-"
    else:
        lines = str(len(c.lines))
        within = f"{100 * c.within_share:.1f} %"
        worst = f"{100 * min(ln.within_share for ln in c.lines):.1f} %" if c.lines else "-"
        trig = f"{sum(ln.triggers_on_line for ln in c.lines)} / {sum(ln.triggers_expected for ln in c.lines)}"
    def f(v: float, fmt: str) -> str:
        return "-" if not math.isfinite(v) else format(v, fmt)

    return [r.survey, r.order, f(r.length_m, ".0f"), f(r.time_s, ".0f"), lines, within, worst, trig,
            f(r.min_clearance_m, ".1f"), r.matched, r.note]


def table(rows: list[Row]) -> str:
    """The Markdown table."""
    head = ["survey", "order", "length m", "time s", "lines", "within tol.", "worst line", "triggers on lines",
            "min clearance m", "lines matched", "note"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(_cells(r)) + " |" for r in rows]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=22)
    ap.add_argument("--speedup", type=float, default=20.0)
    ap.add_argument("--margin", type=float, default=30.0, help="--safety-margin-m of the repair (m)")
    ap.add_argument("--out", type=Path, default=Path("out/bench_survey"))
    a = ap.parse_args(argv)
    rows = bench(a.count, a.seed, a.speedup, a.margin, a.out)
    text = table(rows)
    print(text)
    (a.out / "bench_survey.md").write_text(text + "\n", encoding="utf-8")
    def clean(v: float) -> float | None:
        return v if math.isfinite(v) else None

    doc = [{"survey": r.survey, "order": r.order, "length_m": clean(r.length_m), "time_s": clean(r.time_s),
            "min_clearance_m": clean(r.min_clearance_m), "matched": r.matched, "note": r.note,
            "camera_lines": None if r.camera is None else r.camera.document()} for r in rows]
    (a.out / "bench_survey.json").write_text(json.dumps(doc, indent=1) + "\n",
                                             encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
