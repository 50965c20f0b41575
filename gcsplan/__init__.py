"""gcsplan: plan flyable fixed-wing trajectories around no-fly zones and turn them into MAVLink missions.

The stable Python API::

    import gcsplan
    mission = gcsplan.load_mission("missions/paper-nfz.yaml")
    result = gcsplan.plan(mission)        # .status, .trajectory, .metrics
    outcome = gcsplan.plan_and_export(mission, "out/paper-nfz")   # what `gcsplan plan` writes
    gcsplan.dubins.shortest_path((0, 0, 0), (1000, 0, 0), radius_m=150)
"""

from gcsplan.process import collection_paused

with collection_paused():  # the import makes ~100 000 objects that live to the end: walking them finds nothing
    from gcsplan.app.pipeline import PlanOutcome, plan, plan_and_export
    from gcsplan.errors import GcsplanError, MissionFileError, NoPathFoundError, UploadError
    from gcsplan.mission import Mission, load_mission
    from gcsplan.planner import dubins
    from gcsplan.planner.problem import PlanStatus
    from gcsplan.result import PlanResult
    from gcsplan.trajectory import Trajectory

__all__ = [
    "GcsplanError",
    "Mission",
    "MissionFileError",
    "NoPathFoundError",
    "PlanOutcome",
    "PlanResult",
    "PlanStatus",
    "Trajectory",
    "UploadError",
    "__version__",
    "dubins",
    "load_mission",
    "plan",
    "plan_and_export",
]

__version__ = "0.1.0"
