"""Mission export: from a verified trajectory to the files ground stations and autopilots use.

Modules (imported explicitly; this package imports nothing itself, so that ``gcsplan.mission`` can
import :mod:`gcsplan.mission.export_options` without pulling in the pipeline):

* :mod:`gcsplan.mission.export_options` - the ``export:`` block of a mission file (:class:`ExportOptions`).
* :mod:`gcsplan.export.files` - :func:`~gcsplan.export.files.export_all`: build the mission
  (:func:`gcsplan.asflown.build.build_mission`) and write its files; re-planning, when the flight needs
  it, is orchestration (:func:`gcsplan.app.pipeline.export_as_flown`).
* :mod:`gcsplan.export.qgc_plan` - ``mission.plan`` (QGroundControl JSON).
* :mod:`gcsplan.export.wpl` - ``mission.waypoints`` (QGC WPL 110).
* :mod:`gcsplan.export.geojson` - ``trajectory.geojson``.
"""
