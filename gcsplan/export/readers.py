"""Upload sources that are not mission YAML: a file back into a :class:`~gcsplan.mavlink.items.MissionPackage`.

:func:`load_package_file` picks the reader by extension: a QGroundControl ``.plan``
(:func:`gcsplan.export.qgc_plan.loads_plan`, which reads it with the one ``.plan`` reader,
:mod:`gcsplan.mission.plan_file`) or a QGC WPL 110 ``.waypoints`` / ``.txt``
(:func:`gcsplan.export.wpl.read_wpl`). The CLI reads the file here and hands the package to
:mod:`gcsplan.upload`, which knows no file formats.
"""

from __future__ import annotations

import os
from pathlib import Path

from gcsplan.errors import MissionFileError
from gcsplan.export._source import read_source_text
from gcsplan.export.qgc_plan import loads_plan
from gcsplan.export.wpl import loads_wpl
from gcsplan.mavlink.items import MissionPackage

__all__ = ["load_package_file"]


def load_package_file(path: str | os.PathLike[str]) -> MissionPackage:
    """Read a QGroundControl ``.plan`` or a QGC WPL 110 ``.waypoints`` file.

    ``.plan``: the profile comes from ``mission.firmwareType`` (3 ArduPilot, 12 PX4,
    0 generic); for ArduPilot a home item built from ``plannedHomePosition`` becomes seq 0;
    DO_JUMP targets (``doJumpId``) are renumbered to sequence numbers; fence circles and
    polygons become mission_type FENCE items; rally points are not uploaded (warning).
    ``.waypoints``: ArduPilot style, row 0 is home and stays item 0. In both, item 0 is
    made the single ``current`` item.

    Raises
    ------
    MissionFileError
        Naming the file, the line or field and the offending value.
    """
    file, text = read_source_text(path)
    suffix = Path(file).suffix.lower()
    if suffix == ".plan":
        return loads_plan(text, file)
    if suffix in (".waypoints", ".txt"):
        return loads_wpl(text, file)
    raise MissionFileError(
        f"{file}: unsupported upload source {suffix or '(no extension)'!r}; expected .plan, .waypoints "
        "or a mission YAML (which is planned first)"
    )
