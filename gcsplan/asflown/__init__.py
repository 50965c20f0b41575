"""The as-flown construction: missions that keep the margin as the flight model flies them.

* :mod:`~gcsplan.asflown.check` - the as-flown checks (legs as flown on the autopilot's flat map, the
  simulated flight).
* :mod:`~gcsplan.asflown.precompensate` - waypoint pre-compensation against the simulated corner cut.
* :mod:`~gcsplan.asflown.construct` - pre-compensate, encode, read back what is stored, fly, judge.
* :mod:`~gcsplan.asflown.via` - how the simulated flight passes the via points.
* :mod:`~gcsplan.asflown.build` - ``build_mission``: all of the above for one profile.
* :mod:`~gcsplan.asflown.replan` - re-planning with more clearance around the zones that need it.
"""
