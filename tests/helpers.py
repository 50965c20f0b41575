"""Small builders for test missions (YAML text in a temporary folder)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import yaml


def small_mission(**overrides: Any) -> dict[str, Any]:
    """A small-UAV mission dict: 150 m turn radius, ~1.5 km east, one zone off the line."""
    base: dict[str, Any] = {
        "name": "small",
        "start": {"lat_deg": 47.0, "lon_deg": 8.0, "heading_deg": 90.0},
        "goal": {"lat_deg": 47.0, "lon_deg": 8.02, "heading_deg": 90.0},
        "altitude_m": 120.0,
        "aircraft": {"min_turn_radius_m": 150.0, "cruise_speed_m_s": 20.0},
        "safety_margin_m": 30.0,
        "no_fly_zones": [{"name": "tower", "lat_deg": 47.0003, "lon_deg": 8.01, "radius_m": 150.0}],
    }
    base.update(overrides)
    return base


def write_mission(tmp_path: Path, data: dict[str, Any], name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def process_gone(pid: int, within_s: float = 5.0) -> bool:
    """True once ``pid`` has exited (or is a zombie) within ``within_s`` seconds."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        if not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().split()[2]:
            return True
        time.sleep(0.1)
    return False


def with_rally(path: Path, folder: Path, rally: str = "auto") -> Path:
    """A copy of the mission file ``path`` in ``folder`` with ``export.rally: rally`` (the failsafe returns
    modelled and, with ``auto``, rally points placed; the default ``off`` does neither)."""
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    doc.setdefault("export", {})["rally"] = rally
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / path.name
    out.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return out
