"""Record what PX4 SITL stores for the missions the tests send: tests/fixtures/px4_storage/*.json.

One PX4 SITL (``--instance``, default 7; home :data:`tests._px4.PX4_HOME`, default parameters, the SIH
fixed-wing airframe). First, with PX4's default ``MIS_TKO_LAND_REQ`` 2, a mission without a landing
(``landing_required``): the product's upload, then the same items sent raw with pymavlink to see PX4's
MISSION_ACK, and the STATUSTEXTs PX4 sends. Then ``MIS_TKO_LAND_REQ`` is set to 0 and for each package
the mission and fence go through the product's path (mavsdk, :func:`gcsplan.upload.session.upload_package_sync`;
a read-back mismatch is recorded, not fatal), rally points through mavsdk's MissionRaw (the product does not
upload rally points), and mission, fence and rally are read back with pymavlink (an independent parser on
PX4's GCS port):

* ``paper``: the packaged paper-nfz.yaml, planned and exported for px4, with its circle fence;
* ``uav``: the packaged uav-airfield.yaml (small UAV, fence circles);
* ``edge``: hand-made items (take-off pitch and yaw, waypoint hold / acceptance / pass radius / yaw incl. NaN,
  loiters with signed radii, LOITER_TIME / LOITER_TO_ALT flags, NAV_LAND, DO_CHANGE_SPEED, frames 0/2/3/6,
  decimal altitudes), a fence of circles and polygons (inclusion and exclusion), rally points in frames
  6/3/0, and ``probes``: single items sent alone (LOITER_TURNS, DO_CHANGE_SPEED in global frames, a
  waypoint in MAV_FRAME_MISSION, terrain frames, NaN parameters, ...): PX4's MISSION_ACK and what it holds;
* ``refusal``: the capacities PX4 announces (the largest MISSION_COUNT it answers with a request instead of
  MAV_MISSION_NO_SPACE, per mission type), a mission of that many waypoints sent raw (does it hold them all?),
  a 501-item mission (the px4 profile's 500-item limit plus one), a mission one item above the capacity: what
  mavsdk reports, the raw MISSION_ACK and STATUSTEXT, and what PX4 holds afterwards.

Every document keeps the STATUSTEXTs PX4 sent while it was recorded. tests/test_px4_storage_model.py checks
gcsplan's storage model and the simulated PX4 vehicle against these files without PX4. Run:
``GCSPLAN_PX4=../shared/px4-sitl python3 tools/record_px4_storage.py`` (a few minutes at speed-up 1).
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink import mavutil

from gcsplan.errors import UploadError
from gcsplan.export.atomic import dumps_json, write_atomic
from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, MissionPackage, RawItem
from gcsplan.sitl.flight import download_items
from gcsplan.sitl.process import SitlError
from gcsplan.sitl.px4 import find_px4, px4_running
from gcsplan.sitl.px4_flight import arm_in_mission, connect_px4, read_px4_params, set_px4_params
from gcsplan.sitl.record import items_document
from gcsplan.upload.session import upload_package_sync
from gcsplan.upload.storage import model_differences
from tests._px4 import PX4_HOME
from tests._sim import make_package

E7 = 10_000_000
FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "px4_storage"
#: MAV_CMD_NAV_RALLY_POINT
RALLY_POINT = 5100
_T = TypeVar("_T")


# --------------------------------------------------------------------------------------
# Packages
# --------------------------------------------------------------------------------------


def planned_package(mission_name: str) -> MissionPackage:
    """A packaged mission planned and exported for px4."""
    from gcsplan.app.pipeline import plan
    from gcsplan.asflown.build import build_mission
    from gcsplan.cli import packaged_missions
    from gcsplan.mission import load_mission

    path = next(p for p in packaged_missions() if p.name == mission_name)
    result = plan(load_mission(path))
    result.raise_for_status()
    return build_mission(result, "px4").package


def edge_items() -> tuple[RawItem, ...]:
    """Mission items at the edges of what PX4 stores (no home item: seq 0 is the take-off)."""
    lat, lon = round(PX4_HOME[0] * E7), round(PX4_HOME[1] * E7)
    nan = float("nan")
    rows: list[dict[str, Any]] = [
        dict(frame=6, command=22, param1=15.0, param4=90.0, z=30.5),             # take-off pitch 15, yaw 90
        dict(frame=6, command=16, param1=5.0, param2=12.7, param3=30.0, param4=45.0, z=100.377),
        dict(frame=6, command=16, param1=0.4, param2=0.0, param3=-20.0, param4=nan, z=120.74),
        dict(frame=3, command=16, param2=25.0, param3=12.5, param4=-170.0, z=99.999),
        dict(frame=0, command=16, param4=270.0, z=600.5),                         # AMSL, yaw past 180
        dict(frame=6, command=16, param4=359.9, z=50.004),
        dict(frame=6, command=17, param3=80.5, param4=nan, z=100.0),              # LOITER_UNLIM +radius
        dict(frame=6, command=17, param3=-120.25, z=100.0),                       # LOITER_UNLIM -radius
        dict(frame=6, command=19, param1=30.0, param3=-60.5, param4=0.0, z=110.0),  # LOITER_TIME
        dict(frame=3, command=31, param1=1.0, param2=-90.0, z=80.0),             # LOITER_TO_ALT
        dict(frame=2, command=178, param1=0.0, param2=14.5, param3=-1.0),        # DO_CHANGE_SPEED
        dict(frame=6, command=16, param1=2.25, param2=9.5, param3=0.0, param4=nan, z=90.125),
        dict(frame=6, command=17, param1=5.0, param2=7.0, param3=95.0, param4=-45.3, z=100.0),  # unused p1/p2
        dict(frame=6, command=19, param1=12.5, param2=0.5, param3=70.0, param4=2.0, z=100.0),   # heading, xtrack
        dict(frame=6, command=31, param1=0.0, param2=85.5, param3=3.0, param4=1.0, z=60.0),
        dict(frame=6, command=16, param1=-3.0, param2=-4.0, param4=-720.5, z=-5.5),           # negatives
        dict(frame=6, command=21, param1=30.0, param2=1.0, param3=4.0, param4=123.4, z=0.0),   # NAV_LAND
    ]
    return tuple(RawItem(seq=i, current=1 if i == 0 else 0, x=lat + 900 * (i + 1), y=lon + 701 * i, **r)
                 for i, r in enumerate(rows))


def edge_fence() -> tuple[RawItem, ...]:
    """Exclusion and inclusion circles with decimal radii, an exclusion square and an inclusion pentagon."""
    lat, lon = round(PX4_HOME[0] * E7), round(PX4_HOME[1] * E7)
    out: list[RawItem] = []

    def add(command: int, param1: float, dlat: int, dlon: int, **kw: Any) -> None:
        out.append(RawItem(**{"autocontinue": 0, **kw}, seq=len(out), frame=0, command=command, param1=param1,
                           x=lat + dlat, y=lon + dlon, mission_type=MISSION_TYPE_FENCE))

    add(5004, 250.5, 25000, -24000)   # circle exclusion (home outside: PX4 refuses a fence around home)
    add(5004, 33.3, 9000, 3000, autocontinue=1)  # PX4 keeps no autocontinue of fence items
    add(5003, 5000.7, 10000, 5000)    # circle inclusion
    for a, b in ((1, 1), (1, 3), (3, 3), (3, 1)):
        add(5002, 4.0, 4000 * a, 4000 * b)  # polygon exclusion (square)
    for a, b in ((-300, -300), (-300, 300), (100, 450), (500, 0), (100, -450)):
        add(5001, 5.0, 1000 * a, 1000 * b, z=12.5)  # polygon inclusion (pentagon, with an altitude)
    return tuple(out)


def edge_rally() -> tuple[RawItem, ...]:
    """Rally points in the relative and the absolute frame, decimal altitudes."""
    lat, lon = round(PX4_HOME[0] * E7), round(PX4_HOME[1] * E7)
    rows = [dict(frame=6, z=50.5, x=lat + 12345, y=lon - 6789),
            dict(frame=3, z=75.25, x=lat - 20000, y=lon + 15000),
            dict(frame=0, z=560.125, x=lat + 3, y=lon + 7, param1=1.5, autocontinue=1)]
    return tuple(RawItem(**{"autocontinue": 0, **r}, seq=i, command=RALLY_POINT, mission_type=MISSION_TYPE_RALLY)
                 for i, r in enumerate(rows))


def probe_items() -> tuple[RawItem, ...]:
    """Single items sent one at a time (each alone as a mission): which PX4 accepts, and what it stores of them."""
    lat, lon = round(PX4_HOME[0] * E7), round(PX4_HOME[1] * E7)
    nan = float("nan")
    rows: list[dict[str, Any]] = [
        dict(frame=6, command=18, param1=2.0, param3=100.0, z=100.0),    # LOITER_TURNS
        dict(frame=6, command=178, param1=1.0, param2=13.0, param3=55.0),  # DO_CHANGE_SPEED in a global frame
        dict(frame=3, command=178, param1=1.0, param2=13.0, param3=-1.0),
        dict(frame=0, command=178, param1=1.0, param2=13.0, param3=-1.0),
        dict(frame=2, command=16, param2=10.0, z=100.0),                  # NAV_WAYPOINT in MAV_FRAME_MISSION
        dict(frame=10, command=16, z=100.0),                               # terrain frames
        dict(frame=11, command=16, z=100.0),
        dict(frame=5, command=16, z=500.25),                               # GLOBAL_INT
        dict(frame=6, command=21, param1=0.0, param4=nan, z=0.0),         # NAV_LAND
        dict(frame=2, command=189),                                        # DO_LAND_START
        dict(frame=6, command=16, param1=nan, z=100.0),                    # NaN hold
        dict(frame=6, command=16, param2=nan, z=100.0),                    # NaN acceptance
        dict(frame=6, command=16, param3=nan, z=100.0),                    # NaN pass radius
        dict(frame=6, command=17, param3=nan, z=100.0),                    # NaN loiter radius
        dict(frame=6, command=16, z=nan),                                  # NaN altitude
        dict(frame=6, command=16, x=910_000_000, z=100.0),                 # latitude out of range
    ]
    return tuple(RawItem(seq=0, current=1, **{"x": lat + 1000, "y": lon + 1000, **r}) for r in rows)


def small_rally() -> tuple[RawItem, ...]:
    """Two rally points (the live upload test's)."""
    return edge_rally()[:2]


def edge_package() -> MissionPackage:
    """The ``edge`` mission and fence (its rally points are :func:`edge_rally`)."""
    return MissionPackage(profile="px4", items=edge_items(), fence=edge_fence(), home_lat_deg=PX4_HOME[0],
                          home_lon_deg=PX4_HOME[1], home_alt_m=PX4_HOME[2], name="edge")


# --------------------------------------------------------------------------------------
# Talking to PX4
# --------------------------------------------------------------------------------------


class StatusTexts:
    """Collects PX4's STATUSTEXTs on the pymavlink link in a thread (heartbeats it once a second)."""

    def __init__(self, mav: Any) -> None:
        self._mav = mav
        self._lock = threading.Lock()
        self._texts: list[str] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._mav.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0)
                next_hb = now + 1.0
            m = self._mav.recv_match(type="STATUSTEXT", blocking=True, timeout=0.2)
            if m is not None:
                with self._lock:
                    self._texts.append(str(m.text))

    @contextmanager
    def running(self) -> Iterator[StatusTexts]:
        """Collect while the block runs (the link is the thread's only then)."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="px4-statustext", daemon=True)
        self._thread.start()
        try:
            yield self
        finally:
            self._stop.set()
            self._thread.join()

    def take(self) -> list[str]:
        """The texts collected since the last call."""
        with self._lock:
            out, self._texts = self._texts, []
        return out


def _run_mavsdk(url: str, operation: Callable[[Any], Any], timeout_s: float = 30.0) -> Any:
    """Run ``await operation(mission_raw)`` on a fresh mavsdk ground station at ``url``."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    async def go() -> Any:
        instance = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await instance.add_any_connection(url)
            system = await instance.first_autopilot(timeout_s=timeout_s)
            if system is None:
                raise RuntimeError(f"no autopilot on {url} within {timeout_s:g} s")
            return await operation(MissionRawAsync(system))
        finally:
            instance.destroy()

    return asyncio.run(go())


def upload_rally(url: str, rally: tuple[RawItem, ...]) -> dict[str, Any]:
    """Upload rally points with mavsdk's MissionRaw.upload_rally_points: {"ok": ...} or the error."""
    from gcsplan.upload.transfer import to_mavsdk

    async def op(mission_raw: Any) -> None:
        await mission_raw.upload_rally_points(to_mavsdk(rally))

    t0 = time.monotonic()
    try:
        _run_mavsdk(url, op)
    except Exception as exc:  # recorded, not fatal: the fixture says what mavsdk reported
        return {"ok": False, "error": type(exc).__name__, "message": str(exc),
                "time_s": round(time.monotonic() - t0, 2)}
    return {"ok": True, "time_s": round(time.monotonic() - t0, 2)}


def upload(pkg: MissionPackage, url: str) -> dict[str, Any]:
    """The product's upload (mission and fence, read back and verified): its outcome as a document."""
    t0 = time.monotonic()
    try:
        report = upload_package_sync(pkg, url, timeout_s=30.0)
    except UploadError as exc:
        return {"ok": False, "error": type(exc).__name__, "message": str(exc), "vehicle_state": exc.vehicle_state,
                "time_s": round(time.monotonic() - t0, 2)}
    return {"ok": True, "mission_readback": report.mission_readback.summary(),
            "mission_notes": list(report.mission_readback.notes),
            "fence_readback": report.fence_readback.summary() if report.fence_readback else None,
            "time_s": round(time.monotonic() - t0, 2)}


def record(pkg: MissionPackage, proc: Any, mav: Any, texts: StatusTexts,
           rally: tuple[RawItem, ...] = ()) -> dict[str, Any]:
    """Upload ``pkg`` (and ``rally``), read mission, fence and rally back: the fixture document."""
    with texts.running():
        up = upload(pkg, proc.url)
        rally_up = upload_rally(proc.url, rally) if rally else None
        time.sleep(1.0)  # PX4's feasibility check reports a moment after the upload
    statustext = texts.take()
    stored = download_items(mav)
    fence = download_items(mav, mission_type=MISSION_TYPE_FENCE)
    rally_stored = download_items(mav, mission_type=MISSION_TYPE_RALLY)
    doc: dict[str, Any] = {
        "name": pkg.name, "home": list(PX4_HOME), "upload": up, "items_sent": items_document(pkg.items),
        "fence_sent": items_document(pkg.fence), "mission_stored": items_document(stored),
        "fence_stored": items_document(fence), "statustext": statustext,
    }
    if rally:
        doc.update(rally_upload=rally_up, rally_sent=items_document(rally), rally_stored=items_document(rally_stored))
    return doc


def _drain(mav: Any) -> None:
    while mav.recv_match(blocking=False) is not None:
        pass


def raw_upload(mav: Any, items: tuple[RawItem, ...], mission_type: int = MISSION_TYPE_MISSION,
               timeout_s: float = 10.0) -> dict[str, Any]:
    """Upload ``items`` with pymavlink (MISSION_COUNT, answer each request): PX4's MISSION_ACK and STATUSTEXTs.

    With ``len(items)`` above PX4's capacity only the count is sent (and refused).
    """
    _drain(mav)
    mav.mav.mission_count_send(mav.target_system, mav.target_component, len(items), mission_type)
    texts: list[str] = []
    ack: int | None = None
    sent = 0
    end = time.monotonic() + timeout_s
    while ack is None and time.monotonic() < end:
        m = mav.recv_match(type=["MISSION_ACK", "STATUSTEXT", "MISSION_REQUEST", "MISSION_REQUEST_INT"],
                           blocking=True, timeout=0.5)
        if m is None:
            continue
        kind = m.get_type()
        if kind == "STATUSTEXT":
            texts.append(str(m.text))
        elif kind == "MISSION_ACK":
            if int(getattr(m, "mission_type", 0)) == mission_type:
                ack = int(m.type)
        elif int(getattr(m, "mission_type", 0)) == mission_type and 0 <= int(m.seq) < len(items):
            it = items[int(m.seq)]
            mav.mav.mission_item_int_send(mav.target_system, mav.target_component, it.seq, it.frame, it.command,
                                          it.current, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                          it.x, it.y, it.z, mission_type)
            sent = max(sent, int(m.seq) + 1)
    end = time.monotonic() + 1.5
    while time.monotonic() < end:  # the feasibility check's texts follow the ACK
        m = mav.recv_match(type="STATUSTEXT", blocking=True, timeout=0.3)
        if m is not None:
            texts.append(str(m.text))
    name = mavutil.mavlink.enums["MAV_MISSION_RESULT"][ack].name if ack is not None else None
    return {"count": len(items), "items_sent": sent, "mission_ack": ack, "mission_ack_name": name,
            "statustext": texts}


def announced_capacity(mav: Any, mission_type: int, lo: int, hi: int) -> dict[str, Any]:
    """The largest MISSION_COUNT in [lo, hi) PX4 answers with a request (it answers larger ones NO_SPACE).

    Each probe that PX4 accepts is cancelled at once (MISSION_ACK OPERATION_CANCELLED).
    """
    def answer(count: int) -> int | None:
        """MISSION_ACK type, or None when PX4 requested item 0."""
        _drain(mav)
        mav.mav.mission_count_send(mav.target_system, mav.target_component, count, mission_type)
        end = time.monotonic() + 3.0
        result: int | None = -1
        while time.monotonic() < end:
            m = mav.recv_match(type=["MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True,
                               timeout=0.5)
            if m is None or int(getattr(m, "mission_type", 0)) != mission_type:
                continue
            result = int(m.type) if m.get_type() == "MISSION_ACK" else None
            break
        if result is None:
            mav.mav.mission_ack_send(mav.target_system, mav.target_component,
                                     mavutil.mavlink.MAV_MISSION_OPERATION_CANCELLED, mission_type)
            time.sleep(0.3)
        return result

    assert answer(lo) is None, f"PX4 refused a MISSION_COUNT of {lo} (mission_type {mission_type})"
    refused_with = answer(hi)
    assert refused_with is not None, f"PX4 accepted a MISSION_COUNT of {hi} (mission_type {mission_type})"
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if answer(mid) is None:
            lo = mid
        else:
            hi = mid
    return {"mission_type": mission_type, "capacity": lo, "refused_count": hi, "refused_with": answer(hi)}


def _timed(what: str, fn: Callable[[], _T]) -> _T:
    t0 = time.monotonic()
    out = fn()
    print(f"{what}: {time.monotonic() - t0:.1f} s", file=sys.stderr)
    return out


# --------------------------------------------------------------------------------------
# The recordings
# --------------------------------------------------------------------------------------


def record_probes(mav: Any) -> list[dict[str, Any]]:
    """Each :func:`probe_items` item alone as a raw mission: PX4's MISSION_ACK and, when accepted, what it holds."""
    out = []
    for it in probe_items():
        raw = raw_upload(mav, (it,), timeout_s=3.0)
        doc: dict[str, Any] = {"sent": items_document((it,))[0], "mission_ack": raw["mission_ack"],
                               "mission_ack_name": raw["mission_ack_name"], "statustext": raw["statustext"]}
        if raw["mission_ack"] == mavutil.mavlink.MAV_MISSION_ACCEPTED:
            for attempt in range(2):
                try:
                    doc["stored"] = items_document(download_items(mav, timeout_s=10.0))
                    break
                except SitlError as exc:  # recorded: PX4 did not serve the item back
                    doc["stored_error"] = f"attempt {attempt + 1}: {exc}"
        out.append(doc)
    return out


def _px4_log_lines(proc: Any, words: tuple[str, ...]) -> list[str]:
    try:
        lines = (proc.run_dir / "px4.log").read_text(errors="replace").splitlines()
    except OSError:
        return []
    return [line.strip() for line in lines if any(w in line for w in words)]


def record_landing_required(proc: Any, mav: Any, texts: StatusTexts) -> dict[str, Any]:
    """With MIS_TKO_LAND_REQ as PX4 starts (2): a fixed-wing mission without a landing."""
    params = read_px4_params(mav, ("MIS_TKO_LAND_REQ",))
    pkg = replace(make_package("px4", 4), name="landing_required")
    doc = record(pkg, proc, mav, texts)
    doc["params"] = params
    doc["raw"] = raw_upload(mav, pkg.items)
    doc["mission_stored_after_raw"] = items_document(download_items(mav))
    try:
        doc["arm"] = {"armed": True, "statustext": arm_in_mission(mav, timeout_s=6.0)}
        mav.mav.command_long_send(mav.target_system, mav.target_component,
                                  mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)
    except SitlError as exc:
        doc["arm"] = {"armed": False, "message": str(exc)}
    # PX4's console (px4.log): the feasibility check's verdict, which the GCS link did not carry as STATUSTEXT
    doc["px4_log"] = _px4_log_lines(proc, ("mission_feasibility", "[navigator]"))
    return doc


def stored_items_of(doc: dict[str, Any]) -> tuple[RawItem, ...]:
    """The ``mission_stored`` items of a document."""
    return tuple(RawItem(**{k: (float("nan") if v is None else v) for k, v in r.items()})
                 for r in doc["mission_stored"])


def fill_to_capacity(mav: Any, count: int) -> dict[str, Any]:
    """Upload ``count`` waypoints raw and read them all back: does PX4 store as many as it announces?"""
    items = make_package("px4", count).items
    t0 = time.monotonic()
    raw = raw_upload(mav, items, timeout_s=600.0)
    upload_s = time.monotonic() - t0
    t1 = time.monotonic()
    stored = download_items(mav, timeout_s=600.0)  # PX4 serves items only in sequence
    download_s = time.monotonic() - t1
    differing = [s.seq for s, g in zip(items, stored, strict=False) if model_differences("px4", s, g)]
    return {"count": count, "mission_ack": raw["mission_ack"], "items_sent": raw["items_sent"],
            "upload_s": round(upload_s, 1), "download_s": round(download_s, 1), "held_count": len(stored),
            "model_differences": len(differing), "last_item_sent": items_document(items[-1:])[0],
            "last_item_stored": items_document(stored[-1:])[0] if stored else None}


def record_refusal(proc: Any, mav: Any, texts: StatusTexts) -> dict[str, Any]:
    """Capacities, a 501-item mission, and a mission one item above the capacity."""
    caps = {name: announced_capacity(mav, mtype, lo, hi) for name, mtype, lo, hi in
            (("mission", MISSION_TYPE_MISSION, 501, 65535), ("fence", MISSION_TYPE_FENCE, 1, 65535),
             ("rally", MISSION_TYPE_RALLY, 1, 65535))}
    print(f"capacities: {caps}", file=sys.stderr)
    over_profile = replace(make_package("px4", 501), name="refusal-501")
    assert len(over_profile.items) == 501
    n_big = caps["mission"]["capacity"] + 1
    big = replace(make_package("px4", n_big), name="refusal")
    assert len(big.items) == n_big
    full = _timed(f"{n_big - 1} items (raw)", lambda: fill_to_capacity(mav, n_big - 1))
    before_doc = _timed("501 items", lambda: record(over_profile, proc, mav, texts))
    before = {"name": before_doc["name"], "upload": before_doc["upload"], "items_sent_count": len(over_profile.items),
              "mission_stored_count": len(before_doc["mission_stored"]), "statustext": before_doc["statustext"],
              "model_differences": sum(1 for s, g in zip(over_profile.items, stored_items_of(before_doc), strict=True)
                                       if model_differences("px4", s, g))}
    with texts.running():
        up = _timed(f"{n_big} items", lambda: upload(big, proc.url))
        time.sleep(1.0)
    statustext = texts.take()
    raw = raw_upload(mav, big.items)
    after = download_items(mav, timeout_s=120.0)
    return {"name": "refusal", "home": list(PX4_HOME), "capacity": caps, "filled": full, "before": before,
            "items_sent_count": n_big, "upload": up, "statustext": statustext, "raw": raw,
            "mission_stored_after_count": len(after),
            "mission_stored_after_head": items_document(after[:3]),
            "mission_stored_after_tail": items_document(after[-3:])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=int, default=7)
    ap.add_argument("--speedup", type=float, default=1.0, help="PX4 lockstep speed-up (default 1)")
    ap.add_argument("--px4", default=None, help="the px4 binary or its folder (default $GCSPLAN_PX4)")
    ap.add_argument("-o", "--outdir", type=Path, default=FIXTURES)
    ap.add_argument("--only", nargs="*", default=None,
                    help="record only these (landing_required paper uav edge refusal)")
    args = ap.parse_args()
    binary = find_px4(args.px4)
    meta = {"binary_sha256": hashlib.sha256(binary.read_bytes()).hexdigest()[:16],
            "firmware": "PX4 SITL (PX4-Autopilot main 2026-06-30, nguyentri fork 289f3203ec, board px4_sitl_sihfw), "
                        "airframe 10041_sihsim_airplane, default parameters"}
    want = set(args.only) if args.only else {"landing_required", "paper", "uav", "edge", "refusal"}
    docs: dict[str, dict[str, Any]] = {}
    packages = {"paper": lambda: planned_package("paper-nfz.yaml"), "uav": lambda: planned_package("uav-airfield.yaml"),
                "edge": edge_package}
    built = {name: replace(make(), name=name) for name, make in packages.items() if name in want}
    # speed-up 1: the ground station reads every message (at 10 a loaded machine falls behind PX4 and its
    # mission transfers time out); storage does not depend on it
    with px4_running(PX4_HOME, binary=binary, instance=args.instance, speedup=args.speedup) as proc:
        mav = connect_px4(proc.gcs_url)
        time.sleep(8.0)  # PX4's navigator checks a mission only once it has a home and a position
        texts = StatusTexts(mav)
        try:
            if "landing_required" in want:
                docs["landing_required"] = record_landing_required(proc, mav, texts)
                print(f"landing_required: {docs['landing_required']['upload']} {docs['landing_required']['raw']}",
                      file=sys.stderr)
            params = set_px4_params(mav, {"MIS_TKO_LAND_REQ": 0})
            meta["params_set"] = params
            for name, pkg in built.items():
                docs[name] = record(pkg, proc, mav, texts, rally=edge_rally() if name == "edge" else ())
                if name == "edge":
                    docs[name]["probes"] = record_probes(mav)
                print(f"{name}: {len(pkg.items)} items, {len(pkg.fence)} fence: {docs[name]['upload']} "
                      f"{docs[name]['statustext']}", file=sys.stderr)
            if "refusal" in want:
                docs["refusal"] = record_refusal(proc, mav, texts)
                print(f"refusal: {docs['refusal']['upload']}", file=sys.stderr)
        finally:
            mav.close()
    args.outdir.mkdir(parents=True, exist_ok=True)
    for name, doc in docs.items():
        doc["meta"] = meta
        path = args.outdir / f"{name}.json"
        write_atomic(path, dumps_json(doc))
        print(f"wrote {path} ({path.stat().st_size} bytes)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
