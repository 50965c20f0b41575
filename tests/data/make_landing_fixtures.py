"""Make the recorded-landing fixtures of ``tests/test_landing_asflown.py`` from ``gcsplan fly`` output folders.

How the fixtures were produced (ArduPlane SITL 4.7.0-dev, stock plane.parm, still air, instance 22, speed-up 20)::

    GCSPLAN_ARDUPLANE=/work/shared/sitl/bin/arduplane \\
        gcsplan fly missions/uav-landing.yaml --instance 22 --speedup 20 -o /tmp/c_fly1
    gcsplan fly tests/data/landing_spiral.yaml --instance 22 --speedup 20 -o /tmp/c_fly2
    python tests/data/make_landing_fixtures.py /tmp/c_fly1 tests/data/landing_sitl_uav.json
    python tests/data/make_landing_fixtures.py /tmp/c_fly2 tests/data/landing_sitl_spiral.json

Each fixture holds, in a local east/north plane about the touchdown (equirectangular, R = 6371 km), the landing
sequence as the vehicle stored it (``mission.waypoints`` of the folder: the last route waypoint, the FAF item,
the glide start, NAV_LAND), the state where the FAF item became active (position, ground course, bank) and the
recorded track (5 Hz) from there to the touchdown (``sitl_flight.json``'s ``landing.touchdown_time_s``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

R_EARTH_M = 6_371_000.0
#: the SITL's mission seq is the file's + 1: ``gcsplan fly`` inserts NAV_TAKEOFF after home
SEQ_OFFSET = 1


def main(folder: Path, out: Path) -> None:
    rows = [line.split("\t") for line in (folder / "mission.waypoints").read_text().splitlines()[1:]]
    items = [{"seq": int(r[0]), "cmd": int(r[3]), "p1": float(r[4]), "p2": float(r[5]), "p4": float(r[7]),
              "lat": float(r[8]), "lon": float(r[9]), "z": float(r[10])} for r in rows]
    land = items[-1]
    lat0, lon0 = land["lat"], land["lon"]

    def xy(lat: float, lon: float) -> list[float]:
        return [round(math.radians(lon - lon0) * R_EARTH_M * math.cos(math.radians(lat0)), 3),
                round(math.radians(lat - lat0) * R_EARTH_M, 3)]

    k_start = next(i for i, it in enumerate(items) if it["cmd"] == 189)
    prev = next(it for it in reversed(items[:k_start]) if it["cmd"] == 16)
    faf, settle = items[k_start + 1], items[k_start + 2]
    doc = json.loads((folder / "sitl_flight.json").read_text())
    tr = doc["track"]
    t_td = float(doc["landing"]["touchdown_time_s"])
    faf_seq = faf["seq"] + SEQ_OFFSET
    k0 = next(i for i, s in enumerate(tr["seq"]) if s == faf_seq)
    pts = [xy(a, b) for a, b in zip(tr["lat_deg"], tr["lon_deg"], strict=True)]
    course = math.atan2(pts[k0 + 1][1] - pts[k0 - 1][1], pts[k0 + 1][0] - pts[k0 - 1][0])
    keep = [i for i in range(k0, len(pts)) if tr["t_s"][i] <= t_td and (i - k0) % 2 == 0]
    fixture = {
        "produced": __doc__.split("\n\n")[1].strip(),
        "mission": doc["mission"], "speedup": doc["speedup"], "instance": doc["instance"],
        "items": {
            "prev": xy(prev["lat"], prev["lon"]), "prev_alt_m": prev["z"],
            "faf_command": faf["cmd"], "faf": xy(faf["lat"], faf["lon"]), "faf_p2": faf["p2"], "faf_alt_m": faf["z"],
            "settle": xy(settle["lat"], settle["lon"]), "settle_p2": settle["p2"], "touchdown": [0.0, 0.0],
        },
        "faf_seq": faf_seq,
        "start": {"xy_m": pts[k0], "course_rad": course, "roll_deg": tr["roll_deg"][k0], "t_s": tr["t_s"][k0]},
        "track": {"t_s": [tr["t_s"][i] for i in keep], "xy_m": [pts[i] for i in keep],
                  "seq": [tr["seq"][i] for i in keep]},
        "touchdown_sitl": doc["landing"],
    }
    out.write_text(json.dumps(fixture, indent=None, separators=(",", ":")) + "\n")
    print(f"{out}: {len(keep)} samples from t = {tr['t_s'][k0]:.1f} s to {t_td:.1f} s")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
