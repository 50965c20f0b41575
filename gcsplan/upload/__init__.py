"""Upload a MissionPackage to a vehicle with mavsdk and prove it by reading it back.

Modules (imported explicitly; the package imports nothing itself, so mavsdk loads only for an upload):

* :mod:`~gcsplan.upload.session` - :func:`~gcsplan.upload.session.upload_package` (connect, detect the
  autopilot, upload mission and fence, read back, compare) and its blocking wrapper;
* :mod:`~gcsplan.upload.transfer` - mavsdk plumbing: per-message timeout, retries, error translation;
* :mod:`~gcsplan.upload.readback` - :func:`~gcsplan.upload.readback.compare_readback`, item by item;
* :mod:`~gcsplan.upload.storage` - how ArduPilot / PX4 / generic vehicles store items: the one model
  used by the read-back tolerances and by the simulated vehicle;
* :mod:`~gcsplan.upload.report` - :class:`~gcsplan.upload.report.UploadReport` and the vehicle-state texts.

Mission files are read by :mod:`gcsplan.export.readers`; this package takes a MissionPackage only.
"""
