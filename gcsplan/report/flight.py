"""The ``## Flown in ArduPlane SITL`` section of ``report.md``: predicted beside flown, per zone, the figure.

:func:`append_flight_section` replaces an earlier section of that title (a second ``gcsplan fly``
into the same folder) or appends it; a folder without a report gets one holding only the section.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from gcsplan.export.atomic import write_atomic
from gcsplan.sitl.score import FlightScore

__all__ = ["SECTION_TITLE", "append_flight_section", "flight_section"]

SECTION_TITLE = "## Flown in ArduPlane SITL"


def flight_section(score: FlightScore, *, facts: Sequence[tuple[str, str]], figure: Path | None, outdir: Path,
                   notes: Sequence[str] = ()) -> list[str]:
    """The section's Markdown lines: the facts of the run, the predicted/flown table, notes and the figure."""
    lines = [SECTION_TITLE, ""]
    lines += [f"- {k}: {v}" for k, v in facts]
    lines += ["", "| quantity | predicted | flown |", "|---|---|---|"]
    lines += [f"| {q} | {p} | {f} |" for q, p, f in score.rows()]
    if math.isfinite(score.rms_from_predicted_m):
        lines += ["", f"Flown track vs predicted track: RMS {score.rms_from_predicted_m:.2f} m, "
                      f"max {score.max_from_predicted_m:.2f} m (after the climb-out)."]
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    if figure is not None:
        rel = Path(os.path.relpath(Path(figure).resolve(), Path(outdir).resolve())).as_posix()
        lines += ["", f"![planned, predicted and flown tracks]({rel})"]
    return [*lines, ""]


def append_flight_section(report_path: Path, lines: Sequence[str], *, title: str | None = None) -> Path:
    """Write ``lines`` as the SITL section of ``report_path`` (replacing an earlier one), atomically."""
    try:
        text = Path(report_path).read_text(encoding="utf-8")
    except FileNotFoundError:
        text = f"# gcsplan report: {title or Path(report_path).parent.name}\n"
    head, sep, rest = text.partition("\n" + SECTION_TITLE + "\n")
    if sep:  # drop the old section up to the next top-level section
        nxt = rest.find("\n## ")
        head = head + (rest[nxt:] if nxt >= 0 else "")
    body = head.rstrip("\n") + "\n\n" + "\n".join(lines).rstrip("\n") + "\n"
    write_atomic(Path(report_path), body)
    return Path(report_path)

