"""The built-in simulated vehicle: the vehicle side of the MAVLink mission protocol.

``gcsplan sim-vehicle --connect URL --autopilot ardupilot|px4|generic`` (or
``python -m gcsplan.simvehicle``) runs a vehicle that accepts missions and fences, serves them
back, logs what it received and runs until interrupted. Modules:

* :mod:`~gcsplan.simvehicle.model` - what is emulated of each autopilot (limits, timing, which
  items it refuses); what it stores of an item is :mod:`gcsplan.upload.storage`, shared with the
  read-back;
* :mod:`~gcsplan.simvehicle.transports` - UDP, TCP and serial links (mavsdk-style URLs);
* :mod:`~gcsplan.simvehicle.pymavlink_vehicle` - the ``ardupilot`` / ``px4`` vehicle;
* :mod:`~gcsplan.simvehicle.raw_server` - the ``generic`` vehicle, mavsdk's MissionRawServer;
* :mod:`~gcsplan.simvehicle.run` - :func:`run_sim_vehicle`, :func:`start_sim_vehicle_in_thread`;
* :mod:`~gcsplan.simvehicle.cli` - the command line.
"""

from gcsplan.simvehicle.cli import add_sim_vehicle_arguments, build_arg_parser, sim_vehicle_main
from gcsplan.simvehicle.model import AUTOPILOTS, SimVehicleError, VehicleModel, vehicle_model
from gcsplan.simvehicle.run import run_sim_vehicle, start_sim_vehicle_in_thread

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
