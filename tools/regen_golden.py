"""Regenerate the export golden files ``tests/golden/export-small.{plan,waypoints,geojson}``.

Run from the repository root: ``python tools/regen_golden.py``. The files are written by the
export stage for the ArduPilot profile; review the diff before committing.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from gcsplan.export.files import export_all  # noqa: E402
from tests.export_golden import GOLDEN_DIR, GOLDEN_FILES, golden_result  # noqa: E402


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = export_all(golden_result(), Path(tmp), "ardupilot", count_profiles=False)
        for path in out.paths:
            target = GOLDEN_DIR / GOLDEN_FILES[path.name]
            shutil.copyfile(path, target)
            print(f"wrote {target.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
