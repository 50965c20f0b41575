"""Fingerprint the outputs of every example mission under every autopilot profile.

Missions are named relative to the repository (``trajectory.json`` records the path it was given), so two
clones in different folders give the same fingerprints.

A refactoring must leave ``mission.plan``, ``mission.waypoints``, ``trajectory.geojson`` and the geometry
of ``trajectory.json`` byte-identical. This tool plans each packaged example mission (``missions/*.yaml``)
for each profile with ``gcsplan plan --no-figures`` and prints one SHA-256 per file; ``trajectory.json``
is hashed with every measured time (``*_time_s``) removed, since only those may differ between runs.

    python tools/check_outputs.py --write before.txt     # on the old commit
    python tools/check_outputs.py --compare before.txt   # on the new one: exit 1 on any difference
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
PROFILES = ("ardupilot", "px4", "generic")
BYTE_FILES = ("mission.plan", "mission.waypoints", "trajectory.geojson")


def _without_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if not k.endswith("_time_s")}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def fingerprints(missions: list[Path]) -> dict[str, str]:
    """``{"<mission>/<profile>/<file>": sha256}`` for every mission, profile and checked output."""
    out: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mission in missions:
            for profile in PROFILES:
                folder = Path(tmp) / f"{mission.stem}-{profile}"
                cmd = [sys.executable, "-m", "gcsplan", "--quiet", "plan", str(mission.relative_to(REPO)),
                       "-o", str(folder), "--autopilot", profile, "--no-figures"]
                done = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, check=False)
                key = f"{mission.stem}/{profile}"
                out[f"{key}/exit"] = str(done.returncode)
                for name in BYTE_FILES:
                    path = folder / name
                    out[f"{key}/{name}"] = hashlib.sha256(path.read_bytes()).hexdigest() if path.exists() else "-"
                tj = folder / "trajectory.json"
                if tj.exists():
                    doc = _without_times(json.loads(tj.read_text()))
                    blob = json.dumps(doc, sort_keys=True).encode()
                    out[f"{key}/trajectory.json"] = hashlib.sha256(blob).hexdigest()
                else:
                    out[f"{key}/trajectory.json"] = "-"
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="write the fingerprints to this file")
    group.add_argument("--compare", type=Path, help="compare with fingerprints written before")
    args = parser.parse_args(argv)
    missions = sorted((REPO / "missions").glob("*.yaml"))
    now = fingerprints(missions)
    lines = [f"{k} {v}" for k, v in sorted(now.items())]
    if args.write:
        args.write.write_text("\n".join(lines) + "\n")
        print(f"{len(now)} fingerprints of {len(missions)} missions x {len(PROFILES)} profiles -> {args.write}")
        return 0
    before = dict(line.split(" ", 1) for line in args.compare.read_text().splitlines() if line)
    differ = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
    for k in differ:
        print(f"DIFFERS {k}: {before.get(k)} -> {now.get(k)}")
    print(f"{len(now) - len(differ)} of {len(now)} fingerprints identical "
          f"({len(missions)} missions x {len(PROFILES)} profiles)")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
