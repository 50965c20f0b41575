"""Mission export: from a verified trajectory to the files ground stations and autopilots use.

Modules (imported explicitly; this package imports nothing itself, so that ``gcsplan.mission`` can
import :mod:`gcsplan.export.options` without pulling in the pipeline):

* :mod:`gcsplan.export.options` - the ``export:`` block of a mission file (:class:`ExportOptions`).
* :mod:`gcsplan.export.build` - :func:`~gcsplan.export.build.export_all` (resample, verify as
  flown, encode, write) and :func:`~gcsplan.export.build.build_mission` (the same without files).
* :mod:`gcsplan.export.qgc_plan` - ``mission.plan`` (QGroundControl JSON).
* :mod:`gcsplan.export.wpl` - ``mission.waypoints`` (QGC WPL 110).
* :mod:`gcsplan.export.geojson` - ``trajectory.geojson``.
"""
