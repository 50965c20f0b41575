"""Shared test configuration.

The suite runs on two pytest-xdist workers, one module at a time each (``-n 2 --dist loadfile``), so two modules
may fly at once: every module that starts a SITL uses instance numbers no other module uses (ports are
``5760 + 10 N`` for ArduPlane, ``14540 + N`` / ``18570 + N`` for PX4). Taken: ArduPlane 0 and 3
(test_sitl_upload), 1, 4, 5 and 7 (test_sitl_fly), 8 (test_check), 9 (test_vehicle_params), 10 (test_signing),
11 (test_adaptive_upload), 13 (test_camera_lines), 15 (test_landing_sitl), 16 (test_landing_returns_sitl), 17 and 18
(test_returns_sitl), 21 (test_adaptive_rally), 23 (test_runway_start); PX4 1 and 9 (test_px4_fly), 3
(test_px4_returns), 4 (test_check), 7 (test_px4_upload), 8 (test_landing_sitl); PX4 2 and 3 are also the PX4
failsafe measurements' (docs/returns.md, not with the suite). The benchmarks in ``tools/`` use ArduPlane 5, 6, 12,
13, 14, 17 and 18 (not with the suite).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=200)
settings.register_profile("dev", deadline=None, max_examples=100)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

REPO = Path(__file__).resolve().parent.parent
MISSIONS = REPO / "missions"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def paper_mission_path() -> Path:
    return MISSIONS / "paper-nfz.yaml"
