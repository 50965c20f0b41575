"""The ``geoFence`` of a QGroundControl ``.plan``: its exclusion circles and polygons.

The plan is read by :mod:`gcsplan.mission.plan_file` (circles ``{"circle": {"center": [lat, lon],
"radius": m}, "inclusion": false, ...}``, polygons ``{"polygon": [[lat, lon], ...], "inclusion": false,
...}``). Inclusion fences (the area to stay inside) are not no-fly zones: they are skipped with a note.
QGC ignores a fence whose ``version`` is missing or 1; here that is an error, so a fence the user asked
for is never dropped silently. Names are ``"<file name> circle <i>"`` and ``"<file name> polygon <i>"``
(QGC fences have no names).
"""

from __future__ import annotations

from gcsplan.errors import show_field_value as show
from gcsplan.mission.plan_file import GEOFENCE_VERSION, plan_from_json
from gcsplan.mission.zone_files._common import Collector, PendingCircle, PendingRing


def read_qgc_plan(data: object, col: Collector) -> None:
    """Read an already-parsed ``.plan`` JSON object's geoFence into ``col``."""
    fence = plan_from_json(data, col.source).geofence
    if fence is None:
        col.note("the plan has no geoFence; no zones")
        return
    if fence.version != GEOFENCE_VERSION:
        raise col.fail("geoFence.version", f"must be 2 (QGC ignores fences of other versions), "
                                           f"got {show(fence.version)}")
    circles, polygons = fence.circles or (), fence.polygons or ()
    for c in circles:
        where = f"geoFence.circles[{c.index}]"
        if not _inclusion(c.inclusion, where, col):
            col.add([PendingCircle(where=f"{where}.circle", name=f"{col.file_name} circle {c.index}",
                                   lat_deg=c.lat_deg, lon_deg=c.lon_deg, radius_m=c.radius_m)])
    for p in polygons:
        where = f"geoFence.polygons[{p.index}]"
        if not _inclusion(p.inclusion, where, col):
            col.add([PendingRing(where=f"{where}.polygon", name=f"{col.file_name} polygon {p.index}",
                                 vertices_deg=p.vertices_deg)])
    if not circles and not polygons:
        col.note("the geoFence has no circles or polygons; no zones")


def _inclusion(inclusion: bool, where: str, col: Collector) -> bool:
    """``inclusion``, with a note for an inclusion fence."""
    if inclusion:
        col.note(f"{where} is an inclusion fence (the area to stay inside), not a no-fly zone; skipped")
    return inclusion
