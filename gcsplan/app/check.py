"""``gcsplan check``: does the vehicle still hold the mission and fence of a file? Read only.

:func:`load_check_source` reads FILE as ``gcsplan upload`` does: a ``.plan`` / ``.waypoints`` with
:func:`gcsplan.export.readers.load_package_file`, a mission YAML planned and encoded for ``autopilot``
(the same planner, so the same items as its upload). :func:`check_rows` words a
:class:`~gcsplan.upload.check.CheckReport` for the command line. The vehicle side is
:func:`gcsplan.upload.check.check_package`.
"""

from __future__ import annotations

import os
from pathlib import Path

from gcsplan.mavlink.items import MissionPackage
from gcsplan.upload.check import CheckReport


def run_check(pkg: MissionPackage, url: str, *, key_file: str | None, transfer: str, timeout_s: float, fence: bool,
              message_timeout_s: float, retries: int) -> CheckReport:
    """Check ``url`` for ``pkg`` with mavsdk, or with the adaptive client on a slow or signed link.

    A signed link is always read with the adaptive client (pymavlink signs; mavsdk cannot).
    """
    from gcsplan.upload.adaptive import check_package_adaptive, uses_adaptive_transfer
    from gcsplan.upload.check import check_package_sync

    options = {"timeout_s": timeout_s, "fence": fence, "message_timeout_s": message_timeout_s, "retries": retries}
    if key_file is not None or uses_adaptive_transfer(url, transfer):
        from gcsplan.upload.signing import load_key

        key = load_key(key_file) if key_file is not None else None
        return check_package_adaptive(pkg, url, key=key, **options)  # type: ignore[arg-type]
    return check_package_sync(pkg, url, **options)  # type: ignore[arg-type]

__all__ = ["check_rows", "load_check_source", "run_check", "verdict"]


def load_check_source(path: str | os.PathLike[str], autopilot: str) -> tuple[MissionPackage, str]:
    """(package, description) of FILE, read like ``gcsplan upload`` reads it.

    Raises
    ------
    MissionFileError
        A file that cannot be read (naming the file, the field and the value).
    PlanningError
        A mission YAML that has no safe plan.
    """
    file = Path(path)
    if file.suffix.lower() in (".yaml", ".yml"):
        from gcsplan.app.pipeline import plan
        from gcsplan.asflown.build import build_mission
        from gcsplan.mission import load_mission

        result = plan(load_mission(file))
        result.raise_for_status()
        pkg = build_mission(result, autopilot).package
        return pkg, f"{file} (planned for {autopilot}: {len(pkg.items)} items, {len(pkg.fence)} fence items)"
    from gcsplan.export.readers import load_package_file

    pkg = load_package_file(file)
    return pkg, str(file)


def verdict(report: CheckReport, file: str) -> str:
    """The one-line answer about ``file``."""
    what = "mission and fence" if report.fence is not None else "mission (fence not compared)"
    if report.holds:
        return f"the vehicle holds exactly the {what} of {file}"
    n = len(report.difference_lines())
    return f"the vehicle does NOT hold the {what} of {file}: {n} difference{'s' if n != 1 else ''}"


def check_rows(report: CheckReport, file: str) -> list[tuple[str, str]]:
    """Summary rows of ``gcsplan check``: the vehicle, the verdict, the comparisons, the differences, the ids."""
    r = report
    rows = [
        ("vehicle", f"{r.vehicle_autopilot} {r.vehicle_type.lower()} (system {r.system_id}) on {r.url}"),
        ("profile", r.profile + (f" ({r.note})" if r.note else "")),
        ("result", verdict(r, file)),
        ("read-back", r.mission.summary()),
        ("", r.fence.summary() if r.fence is not None else "fence: not compared (--no-fence)"),
    ]
    rows.extend(("difference", line) for line in r.difference_lines())
    rows.append(("vehicle ids", r.identity.describe()))
    rows.append(("read time", f"{r.readback_time_s:.2f} s (nothing was sent to change the vehicle)"))
    return rows
