"""Helpers for the upload tests and tools/bench_upload.py: a vehicle in a subprocess, a lossy
UDP relay and a mission-package builder. Loopback only; every port is found by binding port 0.
"""

from __future__ import annotations

import heapq
import math
import os
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from gcsplan.mavlink.items import MISSION_TYPE_FENCE, MissionPackage, RawItem
from gcsplan.settings import Autopilot
from gcsplan.units import deg_to_deg_e7

REPO = Path(__file__).resolve().parent.parent

HOME_LAT_DEG = 47.3977419
HOME_LON_DEG = 8.5455938
HOME_ALT_M = 488.0


def free_udp_port() -> int:
    """A loopback UDP port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


# --------------------------------------------------------------------------------------
# Mission packages
# --------------------------------------------------------------------------------------


def make_package(
    profile: str,
    n_waypoints: int,
    *,
    n_fence: int = 0,
    spacing_m: float = 150.0,
    pass_radius_m: float = 87.6,
    frame: int = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
) -> MissionPackage:
    """A realistic mission: a NAV_TAKEOFF, NAV_WAYPOINTs along a gentle arc north-east of home,
    a final LOITER_UNLIM, and ``n_fence`` exclusion circles beside the track.

    ``n_waypoints`` counts the flight items only; for ``ardupilot`` a home placeholder is
    prepended at seq 0 (so ``len(items) == n_waypoints + 1``).
    """
    items: list[RawItem] = []
    if profile == Autopilot.ARDUPILOT:
        items.append(
            RawItem(
                seq=0,
                frame=mavlink2.MAV_FRAME_GLOBAL,
                command=mavlink2.MAV_CMD_NAV_WAYPOINT,
                current=1,
                x=deg_to_deg_e7(HOME_LAT_DEG),
                y=deg_to_deg_e7(HOME_LON_DEG),
                z=HOME_ALT_M,
            )
        )
    m_per_deg_lat = 111_320.0
    m_per_deg_lon = 111_320.0 * math.cos(math.radians(HOME_LAT_DEG))
    for k in range(n_waypoints):
        s = (k + 1) * spacing_m
        heading = math.radians(20.0 + 0.05 * k)  # slowly curving track
        north = s * math.cos(heading)
        east = s * math.sin(heading)
        last = k == n_waypoints - 1
        if k == 0 and not last:  # climb-out: NAV_TAKEOFF with a minimum pitch of 12.5°
            items.append(
                RawItem(
                    seq=len(items),
                    frame=frame,
                    command=mavlink2.MAV_CMD_NAV_TAKEOFF,
                    current=1 if not items else 0,
                    param1=12.5,
                    param4=0.0 if profile == Autopilot.ARDUPILOT else math.nan,
                    x=deg_to_deg_e7(HOME_LAT_DEG + north / m_per_deg_lat),
                    y=deg_to_deg_e7(HOME_LON_DEG + east / m_per_deg_lon),
                    z=100.0,
                )
            )
            continue
        items.append(
            RawItem(
                seq=len(items),
                frame=frame,
                command=mavlink2.MAV_CMD_NAV_LOITER_UNLIM if last else mavlink2.MAV_CMD_NAV_WAYPOINT,
                current=1 if not items else 0,
                param2=0.0 if last else 30.0,
                param3=-150.0 if last else pass_radius_m * (1 if k % 2 else -1) * (k % 3 != 0),
                param4=math.nan if not last else 0.0,
                x=deg_to_deg_e7(HOME_LAT_DEG + north / m_per_deg_lat),
                y=deg_to_deg_e7(HOME_LON_DEG + east / m_per_deg_lon),
                z=120.0 + 0.37 * k,
            )
        )
    if profile == Autopilot.ARDUPILOT:
        # ArduPilot NAV_WAYPOINT pass radius: never negative (formats.md §8.4).
        items = [
            it if it.command != mavlink2.MAV_CMD_NAV_WAYPOINT else _replace(it, param3=abs(it.param3)) for it in items
        ]
    fence = tuple(
        RawItem(
            seq=j,
            frame=mavlink2.MAV_FRAME_GLOBAL,
            command=mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            param1=250.0 + 10.5 * j,
            x=deg_to_deg_e7(HOME_LAT_DEG + 0.004 * (j + 1)),
            y=deg_to_deg_e7(HOME_LON_DEG - 0.003 * (j + 1)),
            mission_type=MISSION_TYPE_FENCE,
        )
        for j in range(n_fence)
    )
    return MissionPackage(
        profile=profile,
        items=tuple(items),
        fence=fence,
        home_lat_deg=HOME_LAT_DEG,
        home_lon_deg=HOME_LON_DEG,
        home_alt_m=HOME_ALT_M,
        cruise_speed_m_s=22.0,
        name=f"test-{profile}-{n_waypoints}",
    )


def _replace(item: RawItem, **changes: Any) -> RawItem:
    from dataclasses import replace

    return replace(item, **changes)


# --------------------------------------------------------------------------------------
# Vehicle in a separate process
# --------------------------------------------------------------------------------------


@dataclass
class VehicleProcess:
    """A ``python -m gcsplan.testvehicle`` child; ``url`` is the ground-station URL."""

    proc: subprocess.Popen[str]
    url: str
    port: int
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()

    def stop(self, timeout_s: float = 5.0) -> int:
        """SIGTERM, wait; return the exit code (kill if it does not exit)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout_s)
        return int(self.proc.returncode)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def param_args(values: Mapping[str, float]) -> tuple[str, ...]:
    """``--param NAME=VALUE`` arguments of ``python -m gcsplan.testvehicle`` for ``values`` (e.g. a record's)."""
    return tuple(arg for name, value in sorted(values.items()) for arg in ("--param", f"{name}={value!r}"))


@contextmanager
def vehicle_process(
    autopilot: str,
    log_dir: Path,
    *,
    extra_args: tuple[str, ...] = (),
    home: tuple[float, float, float] = (HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M),
    start_timeout_s: float = 10.0,
) -> Iterator[VehicleProcess]:
    """Start the simulated vehicle in a child process listening on a free loopback UDP port."""
    port = free_udp_port()
    log_path = log_dir / f"sim-{autopilot}-{port}.log"
    log_file = log_path.open("w", encoding="utf-8")
    cmd = [
        sys.executable,
        "-m",
        "gcsplan.testvehicle",
        "--connect",
        f"udpin://127.0.0.1:{port}",
        "--autopilot",
        autopilot,
        "--home-lat-deg",
        repr(home[0]),
        "--home-lon-deg",
        repr(home[1]),
        "--home-alt-m",
        repr(home[2]),
        *extra_args,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log_file, text=True, env=_child_env(), cwd=str(REPO))
    vehicle = VehicleProcess(proc=proc, url=f"udpout://127.0.0.1:{port}", port=port, log_path=log_path)
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + start_timeout_s
        line = ""
        while time.monotonic() < deadline:
            ready, _, _ = select.select([proc.stdout], [], [], 0.1)
            if ready:
                line = proc.stdout.readline()
                if line.startswith("sim-vehicle ready") or not line:
                    break
            if proc.poll() is not None:
                break
        if not line.startswith("sim-vehicle ready"):
            proc.kill()
            raise RuntimeError(f"sim vehicle did not start: {line!r}\n{vehicle.log()}")
        yield vehicle
    finally:
        vehicle.stop()
        log_file.close()
        if proc.stdout is not None:
            proc.stdout.close()


# --------------------------------------------------------------------------------------
# Lossy UDP relay
# --------------------------------------------------------------------------------------


class DelayLine:
    """The delay-and-loss core shared by the loopback relays: a ground station on ``gcs_url`` (UDP).

    Every frame handed to :meth:`_enqueue` is dropped with probability ``drop`` (drawn from
    ``random.Random(seed)``, one draw per frame) or delivered by :meth:`_deliver` ``delay_s`` later.
    A subclass opens its vehicle side (``_back``), says how to deliver a frame and reads both sides in
    :meth:`_receive`; the thread, the queue, the counters and the context manager live here.
    """

    def __init__(self, *, delay_s: float, drop: float, seed: int, name: str) -> None:
        self._delay_s, self._drop, self._rng = delay_s, drop, random.Random(seed)
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._back: socket.socket
        self._gcs: tuple[str, int] | None = None
        self._queue: list[tuple[float, int, Any]] = []
        self._counter = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.forwarded = 0
        self.dropped = 0

    @property
    def gcs_url(self) -> str:
        """The URL a ground station connects to."""
        return f"udpout://127.0.0.1:{self._front.getsockname()[1]}"

    def __enter__(self) -> DelayLine:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self._front.close()
        self._back.close()

    def _enqueue(self, frame: Any) -> None:
        if self._rng.random() < self._drop:
            self.dropped += 1
            return
        self._counter += 1
        heapq.heappush(self._queue, (time.monotonic() + self._delay_s, self._counter, frame))

    def _deliver(self, frame: Any) -> None:
        raise NotImplementedError

    def _receive(self, sock: socket.socket) -> bool:
        """Read one ready socket and enqueue what came; False ends the relay."""
        raise NotImplementedError

    def _run(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            while self._queue and self._queue[0][0] <= now:
                frame = heapq.heappop(self._queue)[2]
                try:
                    self._deliver(frame)
                    self.forwarded += 1
                except OSError:
                    pass
            wait = 0.01 if not self._queue else max(0.0, min(0.01, self._queue[0][0] - now))
            ready, _, _ = select.select([self._front, self._back], [], [], wait)
            for sock in ready:
                if not self._receive(sock):
                    return


class LossyUdpRelay(DelayLine):
    """Loopback UDP relay between a ground station and a vehicle listening on ``vehicle_port``.

    The ground station sends to ``gcs_url``; every packet in either direction is delayed by
    ``delay_s`` and dropped with probability ``drop``, drawn from ``random.Random(seed)``.
    ``drop_gcs_msgids``: MAVLink message ids never forwarded from the ground station.
    ``lost_to_vehicle`` / ``lost_to_gcs`` count the frames the loss drew, by MAVLink message id.
    """

    def __init__(
        self,
        vehicle_port: int,
        *,
        delay_s: float = 0.1,
        drop: float = 0.1,
        seed: int = 4,
        drop_gcs_msgids: frozenset[int] = frozenset(),
    ) -> None:
        super().__init__(delay_s=delay_s, drop=drop, seed=seed, name="lossy-relay")
        self._vehicle = ("127.0.0.1", vehicle_port)
        self._drop_gcs_msgids = drop_gcs_msgids
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        self.lost_to_vehicle: Counter[int | None] = Counter()
        self.lost_to_gcs: Counter[int | None] = Counter()

    def lost(self, msgids: frozenset[int]) -> tuple[int, int]:
        """How many frames with one of ``msgids`` the loss dropped: (towards the vehicle, towards the GCS)."""
        return (sum(n for m, n in self.lost_to_vehicle.items() if m in msgids),
                sum(n for m, n in self.lost_to_gcs.items() if m in msgids))

    def _enqueue_counted(self, frame: Any, data: bytes, lost: Counter[int | None]) -> None:
        before = self.dropped
        self._enqueue(frame)
        if self.dropped != before:
            lost[self._msgid(data)] += 1

    def __enter__(self) -> LossyUdpRelay:
        super().__enter__()
        return self

    @staticmethod
    def _msgid(data: bytes) -> int | None:
        if len(data) >= 10 and data[0] == 0xFD:
            return data[7] | (data[8] << 8) | (data[9] << 16)
        if len(data) >= 6 and data[0] == 0xFE:
            return data[5]
        return None

    def _deliver(self, frame: tuple[socket.socket, bytes, tuple[str, int]]) -> None:
        sock, data, addr = frame
        sock.sendto(data, addr)

    def _receive(self, sock: socket.socket) -> bool:
        try:
            data, addr = sock.recvfrom(65535)
        except OSError:
            return True
        if sock is self._front:
            self._gcs = (addr[0], addr[1])
            if self._msgid(data) not in self._drop_gcs_msgids:
                self._enqueue_counted((self._back, data, self._vehicle), data, self.lost_to_vehicle)
        elif self._gcs is not None:
            self._enqueue_counted((self._front, data, self._gcs), data, self.lost_to_gcs)
        return True
