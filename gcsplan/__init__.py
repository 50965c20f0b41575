"""gcsplan: plan flyable fixed-wing trajectories around no-fly zones and turn them into MAVLink missions.

The stable Python API::

    import gcsplan
    mission = gcsplan.load_mission("missions/paper-nfz.yaml")
    result = gcsplan.plan(mission)        # .status, .trajectory, .metrics
    gcsplan.dubins.shortest_path((0, 0, 0), (1000, 0, 0), radius_m=150)
"""

from gcsplan.errors import GcsplanError, MissionFileError, NoPathFoundError, UploadError
from gcsplan.mission import Mission, load_mission
from gcsplan.pipeline import plan
from gcsplan.planner import dubins
from gcsplan.planner.search import PlanStatus
from gcsplan.result import PlanResult
from gcsplan.trajectory import Trajectory

__all__ = [
    "GcsplanError",
    "Mission",
    "MissionFileError",
    "NoPathFoundError",
    "PlanResult",
    "PlanStatus",
    "Trajectory",
    "UploadError",
    "__version__",
    "dubins",
    "load_mission",
    "plan",
]

__version__ = "0.1.0"
