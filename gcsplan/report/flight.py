"""The ``## Flown in ArduPlane SITL`` (or ``PX4 SITL``) section of ``report.md``: predicted beside flown, per zone,
the figure.

:func:`append_flight_section` replaces an earlier section of that title (a second ``gcsplan fly`` of the same
autopilot into the same folder) or appends it; a folder without a report gets one holding only the section.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from gcsplan.export.atomic import write_atomic
from gcsplan.sitl.score import FlightScore

__all__ = ["SECTION_TITLE", "append_flight_section", "flight_section", "section_title"]

SECTION_TITLE = "## Flown in ArduPlane SITL"


def section_title(vehicle: str = "ArduPlane SITL") -> str:
    """``## Flown in <vehicle>``."""
    return f"## Flown in {vehicle}"


def flight_section(score: FlightScore, *, facts: Sequence[tuple[str, str]], figure: Path | None, outdir: Path,
                   notes: Sequence[str] = (), vehicle: str = "ArduPlane SITL", extra: Sequence[str] = ()) -> list[str]:
    """The section's Markdown lines: the facts of the run, the predicted/flown table, ``extra`` lines (the camera
    lines' table), notes and the figure."""
    lines = [section_title(vehicle), ""]
    lines += [f"- {k}: {v}" for k, v in facts]
    lines += ["", "| quantity | predicted | flown |", "|---|---|---|"]
    lines += [f"| {q} | {p} | {f} |" for q, p, f in score.rows()]
    if math.isfinite(score.rms_from_predicted_m):
        lines += ["", f"Flown track vs predicted track: RMS {score.rms_from_predicted_m:.2f} m, "
                      f"max {score.max_from_predicted_m:.2f} m (after the climb-out)."]
    lines += list(extra)
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    if figure is not None:
        rel = Path(os.path.relpath(Path(figure).resolve(), Path(outdir).resolve())).as_posix()
        lines += ["", f"![planned, predicted and flown tracks]({rel})"]
    return [*lines, ""]


def append_flight_section(report_path: Path, lines: Sequence[str], *, title: str | None = None) -> Path:
    """Write ``lines`` as the SITL section of ``report_path`` (replacing an earlier one of its title, the first
    line), atomically."""
    try:
        text = Path(report_path).read_text(encoding="utf-8")
    except FileNotFoundError:
        text = f"# gcsplan report: {title or Path(report_path).parent.name}\n"
    head, sep, rest = text.partition("\n" + (lines[0] if lines else SECTION_TITLE) + "\n")
    if sep:  # drop the old section up to the next top-level section
        nxt = rest.find("\n## ")
        head = head + (rest[nxt:] if nxt >= 0 else "")
    body = head.rstrip("\n") + "\n\n" + "\n".join(lines).rstrip("\n") + "\n"
    write_atomic(Path(report_path), body)
    return Path(report_path)

