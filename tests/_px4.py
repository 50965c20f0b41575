"""Helpers for the tests against PX4 SITL: the firmware (or a clean skip) and a PX4 per test.

The firmware is the one ``$GCSPLAN_PX4`` names (the px4 binary or its folder, checked by
:func:`gcsplan.sitl.px4.find_px4`; ``.ci/run`` sets it to ``../shared/px4-sitl``); without it every ``px4``
test is skipped with the reason. PX4 instances 1-3 are the tests' (UDP 18571-18573, 14541-14543); each test or
module starts its own and stops it by pid when done.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcsplan.sitl.process import SitlError
from gcsplan.sitl.px4 import ENV_PX4, Px4Process, find_px4, px4_running

#: the home of the PX4 storage recordings (lat, lon, alt AMSL m)
PX4_HOME = (47.3977419, 8.5455938, 488.0)


def _lookup() -> tuple[Path | None, str]:
    if not os.environ.get(ENV_PX4):
        return None, f"no PX4 SITL: set ${ENV_PX4} to the px4 binary or its folder to run the px4 tests"
    try:
        return find_px4(), ""
    except SitlError as exc:
        return None, f"no PX4 SITL: {exc}"


def px4_binary() -> Path | None:
    """The px4 binary ``$GCSPLAN_PX4`` names, or None."""
    return _lookup()[0]


#: skip cleanly, with the reason, when there is no PX4
NEEDS_PX4 = pytest.mark.skipif(px4_binary() is None, reason=_lookup()[1] or "no PX4")
#: mark a module's tests: ``pytestmark = PX4``
PX4 = [pytest.mark.px4, NEEDS_PX4]


@contextlib.contextmanager
def px4(instance: int, home: tuple[float, float, float] = PX4_HOME, speedup: float = 10.0,
        tmp: Path | None = None) -> Iterator[Px4Process]:
    """One PX4 SITL for a test (stopped by pid when the block ends)."""
    binary = px4_binary()
    assert binary is not None
    with px4_running(home, binary=binary, instance=instance, speedup=speedup, run_dir=tmp) as proc:
        yield proc
