"""What planning in wind costs: the conservative ground radius R_g against still-air planning.

Seeded small-UAV scenes (the generator of ``tools/bench_asflown.py``: R_min 150 m, 22 m/s, margin
50 m, 8-20 circular zones on a 5-8 km route) are planned in paper mode in still air and with
``--wind W@FROM`` for W = 5 and 10 m/s. The planning radius R_g does not depend on the direction, so
each scene is planned once per speed; the flight time in wind (``∫ ds / V_g``) is evaluated for 8
directions (every 45°). Printed per speed, over the scenes solved at every radius (median [min, max]):

- length of the R_g path / length of the still-air path;
- flight time of the R_g path in the wind / flight time of the still-air path in the same wind (what the
  method costs against flying the still-air path, which may not be flyable);
- flight time of the R_g path in the wind / still-air flight time (what the wind itself costs);
- how many still-air paths the independent verifier rejects in that wind (some arc tighter than
  kappa_max at its ground course), and the worst curvature ratio.

Method (b), trochoidal (air-relative) planning, is not built; its gain over R_g is bounded by the
time R_g loses against the still-air path (the second ratio), as it can be no faster than a path that
is flyable at every course and no shorter in time than the infeasible still-air path in the wind.

Run: ``python3 tools/bench_wind.py [--seeds 1-24]`` (~30 s after the kernels are compiled).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_asflown import _seeds, scene_yaml  # noqa: E402

from gcsplan.app.pipeline import plan  # noqa: E402
from gcsplan.mission import Mission, parse_mission  # noqa: E402
from gcsplan.mission.wind import with_wind  # noqa: E402
from gcsplan.result import PlanResult  # noqa: E402
from gcsplan.verify.wind import check_wind_curvature  # noqa: E402
from gcsplan.wind import Wind, path_flight_time_s  # noqa: E402
from gcsplan.wind_plan import grid_wind  # noqa: E402

SPEEDS = (5.0, 10.0)
DIRECTIONS = tuple(range(0, 360, 45))


def _segments(result: PlanResult) -> list[tuple[float, float, float]]:
    assert result.trajectory is not None
    return [(s.start.yaw_rad, s.curvature_1pm, s.length_m) for s in result.trajectory.segments]


def _stats(values: list[float]) -> str:
    return f"{statistics.median(values):.4f} [{min(values):.4f}, {max(values):.4f}]"


def scene_rows(mission: Mission) -> dict[float, dict[str, list[float]]] | None:
    """Per wind speed: the ratios of one scene over the 8 directions; None when a radius has no path."""
    still = plan(mission)
    if not still.solved:
        return None
    va = mission.aircraft.cruise_speed_m_s
    out: dict[float, dict[str, list[float]]] = {}
    for w in SPEEDS:
        windy = plan(with_wind(mission, Wind(w, 0.0)))
        if not windy.solved:
            return None
        assert windy.trajectory is not None and still.trajectory is not None
        row: dict[str, list[float]] = {"length": [windy.trajectory.length_m / still.trajectory.length_m],
                                       "vs_still_path": [], "vs_still_air": [], "still_ratio": []}
        for d in DIRECTIONS:
            gw = grid_wind(with_wind(mission, Wind(w, float(d))), still.frame)
            assert gw is not None
            t_rg = path_flight_time_s(_segments(windy), va, gw.east_m_s, gw.north_m_s)
            t_still_path = path_flight_time_s(_segments(still), va, gw.east_m_s, gw.north_m_s)
            row["vs_still_path"].append(t_rg / t_still_path)
            row["vs_still_air"].append(t_rg / (still.trajectory.length_m / va))
            chk = check_wind_curvature(still.trajectory, airspeed_m_s=va, min_turn_radius_m=gw.min_turn_radius_m,
                                       wind_east_m_s=gw.east_m_s, wind_north_m_s=gw.north_m_s)
            row["still_ratio"].append(chk.worst_ratio)
        out[w] = row
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-24", help="a range a-b or a comma list (default 1-24)")
    args = ap.parse_args()
    seeds = _seeds(args.seeds)
    per_speed: dict[float, dict[str, list[float]]] = {w: {} for w in SPEEDS}
    unsolved: list[int] = []
    for seed in seeds:
        mission = parse_mission(yaml.safe_load(scene_yaml(seed)), f"bench{seed}.yaml")
        rows = scene_rows(mission)
        if rows is None:
            unsolved.append(seed)
            continue
        for w, row in rows.items():
            for k, v in row.items():
                per_speed[w].setdefault(k, []).extend(v)
    solved = len(seeds) - len(unsolved)
    print(f"{len(seeds)} seeded scenes (R_min 150 m, 22 m/s), {solved} solved in still air and at every R_g"
          + (f"; no path at some radius: seeds {', '.join(map(str, unsolved))}" if unsolved else ""))
    print("| wind m/s | R_g m | length R_g / still-air | T_wind(R_g) / T_wind(still-air path) | "
          "T_wind(R_g) / T_still-air | still-air paths rejected in this wind | "
          "worst κ / κ_max(χ) of a still-air path |")
    print("|---|---|---|---|---|---|---|")
    for w, row in per_speed.items():
        rg = 150.0 * ((22.0 + w) / 22.0) ** 2
        bad = sum(1 for r in row["still_ratio"] if r > 1.0 + 1e-9)
        print(f"| {w:g} | {rg:.1f} | {_stats(row['length'])} | {_stats(row['vs_still_path'])} | "
              f"{_stats(row['vs_still_air'])} | {bad}/{len(row['still_ratio'])} | {max(row['still_ratio']):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
