"""ArduPlane SITL in the loop: start and stop the real autopilot, fly a mission, record and score the flight.

Modules (imported explicitly; importing this package loads nothing else):

* :mod:`~gcsplan.sitl.process` - find the ``arduplane`` binary (``--sitl``, ``$GCSPLAN_ARDUPLANE``, PATH),
  start it with ArduPilot's ``plane.parm`` defaults found beside it, stop it by pid on every exit path,
  :class:`~gcsplan.sitl.process.SitlError`;
* :mod:`~gcsplan.sitl.flight` - the pymavlink ground station: heartbeat, parameters, read-back of
  what the vehicle stores, arm, AUTO, the recorded track;
* :mod:`~gcsplan.sitl.run` - one flight of a mission package (upload through :mod:`gcsplan.upload`);
* :mod:`~gcsplan.sitl.predict` - the predicted track of a mission file (gcsplan's vehicle model);
* :mod:`~gcsplan.sitl.score` - clearance per zone, time inside the margin, cross-track, goal pass,
  predicted beside flown.

``gcsplan fly`` (:mod:`gcsplan.app.fly`) joins them with the planner, the exports and the report.
"""
