"""The MAVLink stage: from a verified trajectory to mission items that are safe as flown.

Modules, in data-flow order (imported explicitly; this package imports nothing itself):

* :mod:`~gcsplan.mavlink.items` - ``RawItem`` (one MISSION_ITEM_INT) and ``MissionPackage``;
  :mod:`~gcsplan.mavlink.definitions` - MAVLink enum values; :mod:`~gcsplan.mavlink.frames` - frame facts.
* :mod:`~gcsplan.mavlink.profiles` - what differs between ArduPilot, PX4 and a generic vehicle.
* :mod:`~gcsplan.mavlink.legs` - leg and segment geometry shared by the resampler and the checks.
* :mod:`~gcsplan.mavlink.resample` - trajectory to waypoints (with :mod:`~gcsplan.mavlink.corners`,
  the vertex model, and :mod:`~gcsplan.mavlink.simplify`, vertex removal).
* :mod:`~gcsplan.mavlink.vehicle` - the simulated vehicle: ArduPlane AUTO calibrated against SITL
  (``TrackingModel``, ``simulate``; numba kernel :mod:`~gcsplan.mavlink._tracking_kernels`);
  :mod:`~gcsplan.mavlink.flight_record` - recorded SITL flights, their replay, ``simulate_mission``.
* :mod:`~gcsplan.mavlink.asflown` - the as-flown checks; :mod:`~gcsplan.mavlink.encode` - items
  and back; :mod:`~gcsplan.mavlink.precompensate` - waypoint pre-compensation;
  :mod:`~gcsplan.mavlink.construct` - pre-compensate, encode, decode, fly, judge.
* :mod:`~gcsplan.mavlink.build` - ``build_mission``, which runs all of the above for one profile;
  :mod:`~gcsplan.mavlink.replan` - re-planning with more clearance around the zones named.
"""
