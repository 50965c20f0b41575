"""The flight model: ArduPlane's AUTO mode as calibrated against the real firmware (ArduPlane SITL).

"The flight model" is this package; the mission-protocol test vehicle is :mod:`gcsplan.testvehicle` (it
flies nothing) and the real autopilot in the loop is :mod:`gcsplan.sitl`.

* :mod:`~gcsplan.flight.model` - ``TrackingModel`` (the vehicle's parameters) and ``simulate`` (numba
  kernel :mod:`~gcsplan.flight._kernels`).
* :mod:`~gcsplan.flight.stored` - the mission as the vehicle stores it, read back for the model.
* :mod:`~gcsplan.flight.record` - recorded SITL flights, their replay, ``simulate_mission``.
"""
