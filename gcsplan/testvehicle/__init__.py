"""The built-in simulated vehicle: the vehicle side of the MAVLink mission protocol.

``gcsplan sim-vehicle --connect URL --autopilot ardupilot|px4|generic`` (or
``python -m gcsplan.testvehicle``) runs a vehicle that accepts missions and fences, serves them
back, logs what it received and runs until interrupted. Modules:

* :mod:`~gcsplan.testvehicle.model` - what is emulated of each autopilot (limits, timing, which
  items it refuses); what it stores of an item is :mod:`gcsplan.upload.storage`, shared with the
  read-back;
* :mod:`~gcsplan.testvehicle.params` - the parameters the ``ardupilot`` / ``px4`` vehicle serves (the stock
  values the packaged missions are built with; ``--param NAME=VALUE`` for others);
* :mod:`~gcsplan.testvehicle.transports` - UDP, TCP and serial links (mavsdk-style URLs, on pymavlink's
  ``mavutil``);
* :mod:`~gcsplan.testvehicle.pymavlink_vehicle` - the ``ardupilot`` / ``px4`` vehicle;
* :mod:`~gcsplan.testvehicle.raw_server` - the ``generic`` vehicle, mavsdk's MissionRawServer;
* :mod:`~gcsplan.testvehicle.run` - :func:`run_sim_vehicle`, :func:`start_sim_vehicle_in_thread`;
* :mod:`~gcsplan.testvehicle.cli` - the command line.
"""

from gcsplan.testvehicle.cli import add_sim_vehicle_arguments, build_arg_parser, sim_vehicle_main
from gcsplan.testvehicle.model import AUTOPILOTS, SimVehicleError, VehicleModel, vehicle_model
from gcsplan.testvehicle.run import run_sim_vehicle, start_sim_vehicle_in_thread

__all__ = [
    "AUTOPILOTS",
    "SimVehicleError",
    "VehicleModel",
    "add_sim_vehicle_arguments",
    "build_arg_parser",
    "run_sim_vehicle",
    "sim_vehicle_main",
    "start_sim_vehicle_in_thread",
    "vehicle_model",
]
