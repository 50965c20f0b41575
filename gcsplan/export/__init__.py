"""Mission export: from a verified trajectory to the files ground stations and autopilots use.

Modules (imported explicitly; this package imports nothing itself, so that ``gcsplan.mission`` can
import :mod:`gcsplan.mission.export_options` without pulling in the pipeline):

* :mod:`gcsplan.mission.export_options` - the ``export:`` block of a mission file (:class:`ExportOptions`).
* :mod:`gcsplan.mavlink.build` - :func:`~gcsplan.mavlink.build.export_all` (resample, verify as
  flown, encode, write) and :func:`~gcsplan.mavlink.build.build_mission` (the same without files).
* :mod:`gcsplan.export.qgc_plan` - ``mission.plan`` (QGroundControl JSON).
* :mod:`gcsplan.export.wpl` - ``mission.waypoints`` (QGC WPL 110).
* :mod:`gcsplan.export.geojson` - ``trajectory.geojson``.
"""
