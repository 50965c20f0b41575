"""Resampling a verified trajectory into the waypoints an autopilot flies (no MAVLink, no flight model).

* :mod:`~gcsplan.waypoints.legs` - leg and segment geometry shared by the resampler and the as-flown checks
  (the flat map, leg-to-zone clearances).
* :mod:`~gcsplan.waypoints.corners` - the vertex model of an arc (where to put a corner, how it is cut).
* :mod:`~gcsplan.waypoints.simplify` - vertex removal within the tolerances (kernel
  :mod:`~gcsplan.waypoints._kernels`).
* :mod:`~gcsplan.waypoints.resample` - ``resample``: trajectory to ``MissionWaypoint`` list.
"""
