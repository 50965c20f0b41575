"""MAVLink encoding and what each autopilot stores: from resampled waypoints to mission items.

Modules (imported explicitly; this package imports nothing itself). It knows nothing of flights: the
flight model reads what it writes (:mod:`gcsplan.flight.stored`).

* :mod:`~gcsplan.mavlink.items` - ``RawItem`` (one MISSION_ITEM_INT) and ``MissionPackage``;
  :mod:`~gcsplan.mavlink.definitions` - MAVLink enum values; :mod:`~gcsplan.mavlink.frames` - frame facts.
* :mod:`~gcsplan.mavlink.profiles` - what differs between ArduPilot, PX4 and a generic vehicle (item
  parameters, storage rules, the flat map each autopilot flies legs on).
* :mod:`~gcsplan.mavlink.encode` - waypoints to items (home, take-off, waypoints, loiter, fence);
  :mod:`~gcsplan.mavlink.route_items` - route altitudes and carried items of a repaired plan.
"""
