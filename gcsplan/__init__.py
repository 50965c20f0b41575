"""gcsplan: plan flyable fixed-wing trajectories around no-fly zones and turn them into MAVLink missions.

The stable Python API::

    import gcsplan
    mission = gcsplan.load_mission("missions/paper-nfz.yaml")
    result = gcsplan.plan(mission)        # .status, .trajectory, .metrics
    outcome = gcsplan.plan_and_export(mission, "out/paper-nfz")   # what `gcsplan plan` writes
    gcsplan.dubins.shortest_path((0, 0, 0), (1000, 0, 0), radius_m=150)

``import gcsplan`` imports nothing else and changes nothing in the process: each public name is
imported on first use (PEP 562), so ``import gcsplan.mission`` does not load the planner or numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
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

#: public name -> the module that defines it
_HOMES = {
    "GcsplanError": "gcsplan.errors",
    "Mission": "gcsplan.mission",
    "MissionFileError": "gcsplan.errors",
    "NoPathFoundError": "gcsplan.errors",
    "PlanOutcome": "gcsplan.app.pipeline",
    "PlanResult": "gcsplan.result",
    "PlanStatus": "gcsplan.planner.problem",
    "Trajectory": "gcsplan.trajectory",
    "UploadError": "gcsplan.errors",
    "load_mission": "gcsplan.mission",
    "plan": "gcsplan.app.pipeline",
    "plan_and_export": "gcsplan.app.pipeline",
}


def __getattr__(name: str) -> object:
    """Import a public name on first use (PEP 562) and keep it here."""
    if name == "dubins":
        value: object = importlib.import_module("gcsplan.planner.dubins")
    elif name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
    else:
        raise AttributeError(f"module 'gcsplan' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
