"""Find, start and stop a PX4 SITL (the PX4 firmware with its built-in SIH simulator); stopped by pid.

:func:`find_px4` finds the firmware: ``--px4 PATH``, then ``$GCSPLAN_PX4``, then ``px4`` on ``PATH``. PATH may
name the ``px4`` binary itself or a folder holding ``bin/px4`` or ``runtime/bin/px4`` (the shared
``px4-sitl/`` folder); PX4's start-up scripts are the ``etc/`` folder beside ``bin/``.

:func:`start_px4` runs the binary as a child of this process, as PX4's own ``px4-sitl`` start script does:
airframe ``10041_sihsim_airplane`` (``PX4_SYS_AUTOSTART``), the SIH simulator, home from ``PX4_HOME_LAT`` /
``PX4_HOME_LON`` / ``PX4_HOME_ALT``, lockstep speed-up ``PX4_SIM_SPEED_FACTOR``, the .ulg logger off, in a
fresh run folder (parameters, stored mission, ``px4.log``). PX4's shell runs its module commands through
``px4-<module>`` links to the binary; a copied firmware folder may hold them as text files (``px4``), so the run
folder gets its own ``bin/`` of real links. Ports of instance N: PX4 listens for the ground station on UDP
``18570 + N`` (:attr:`Px4Process.gcs_url`) and talks to the API port ``14540 + N`` from ``14580 + N``
(:attr:`Px4Process.url`, mavsdk's end). Every started process is registered with
:mod:`gcsplan.sitl.process` (stopped by pid in a ``finally`` and at exit, only while ``/proc/PID/cmdline``
still names it).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from gcsplan.sitl.process import SitlError, register_process, signals_as_exit, stop_pid, unregister_process

__all__ = ["ENV_PX4", "Px4Process", "find_px4", "free_px4_instance", "px4_running", "start_px4"]

#: environment variable naming the PX4 SITL (binary or folder)
ENV_PX4 = "GCSPLAN_PX4"
#: the fixed-wing SIH airframe (ROMFS ``etc/init.d-posix/airframes/10041_sihsim_airplane``)
AIRFRAME = 10041
GCS_BASE_PORT = 18570
API_BASE_PORT = 14540
API_SOURCE_BASE_PORT = 14580
#: ``Startup script returned successfully``: PX4's rcS finished
_READY = b"Startup script returned successfully"
_FAILED = b"Startup script returned with return value"


def _binary_in(folder: Path) -> Path | None:
    for rel in ("bin/px4", "runtime/bin/px4", "build/px4_sitl_default/bin/px4"):
        cand = folder / rel
        if cand.is_file():
            return cand
    return None


def find_px4(path: str | os.PathLike[str] | None = None) -> Path:
    """The PX4 binary: ``path`` (``--px4``), else ``$GCSPLAN_PX4``, else ``px4`` on PATH (module doc).

    Raises
    ------
    SitlError
        When the given path holds no px4 binary, it is not executable, its ``etc/`` folder is missing, or
        nothing names one.
    """
    if path is not None or os.environ.get(ENV_PX4):
        given = Path(path if path is not None else os.environ[ENV_PX4]).expanduser()
        origin = "--px4" if path is not None else f"${ENV_PX4}"
        binary = _binary_in(given) if given.is_dir() else given
        if binary is None or not binary.is_file():
            raise SitlError(f"PX4 SITL not found: {origin} {given} is neither the px4 binary nor a folder holding "
                            "bin/px4 or runtime/bin/px4")
    else:
        on_path = shutil.which("px4")
        if on_path is None:
            raise SitlError(f"PX4 SITL not found: give --px4 PATH, set ${ENV_PX4} to the px4 binary or its folder, "
                            "or put px4 on PATH")
        binary, origin = Path(on_path), "PATH"
    binary = binary.resolve()
    if not os.access(binary, os.X_OK):
        raise SitlError(f"PX4 SITL binary is not executable: {origin} {binary}")
    if not (binary.parent.parent / "etc" / "init.d-posix" / "rcS").is_file():
        raise SitlError(f"PX4 SITL at {binary} has no etc/init.d-posix/rcS beside its bin/ folder (PX4's ROMFS)")
    return binary


def _udp_bound(port: int) -> bool:
    want = f":{port:04X}"
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        if any(len(cols) > 1 and cols[1].endswith(want) for cols in (r.split() for r in rows)):
            return True
    return False


def _instance_busy(instance: int) -> bool:
    return (_udp_bound(GCS_BASE_PORT + instance) or _udp_bound(API_SOURCE_BASE_PORT + instance)
            or (Path(f"/tmp/px4_lock-{instance}").exists() and _lock_held(instance)))


def _lock_held(instance: int) -> bool:
    """PX4 keeps ``/tmp/px4_lock-N`` while instance N runs (a stale file from a killed run is no instance)."""
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                args = (proc / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if args and args[0].endswith(b"px4") and b"-i" in args:
                k = args.index(b"-i")
                if k + 1 < len(args) and args[k + 1] == str(instance).encode():
                    return True
    return False


def free_px4_instance(candidates: tuple[int, ...] = tuple(range(10))) -> int:
    """The first PX4 instance among ``candidates`` whose ports are free."""
    for n in candidates:
        if not _instance_busy(n):
            return n
    raise SitlError(f"PX4 instances {candidates[0]}..{candidates[-1]} are all busy (UDP 18570+N / 14580+N bound)")


@dataclass(frozen=True, slots=True)
class Px4Process:
    """A running PX4 SITL: its pid, instance, run folder and the binary link it runs."""

    pid: int
    instance: int
    run_dir: Path
    binary: Path

    @property
    def url(self) -> str:
        """mavsdk's end of the API link (PX4 sends from 14580 + N to 14540 + N)."""
        return f"udpin://127.0.0.1:{API_BASE_PORT + self.instance}"

    @property
    def gcs_url(self) -> str:
        """pymavlink's end of the ground-station link (PX4 listens on 18570 + N; send a heartbeat first)."""
        return f"udpout:127.0.0.1:{GCS_BASE_PORT + self.instance}"

    def log_tail(self, n: int = 5) -> str:
        """The last lines of ``px4.log``, joined by `` | ``."""
        try:
            lines = (self.run_dir / "px4.log").read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return " | ".join(s.strip() for s in lines[-n:] if s.strip())

    def stop(self) -> None:
        """Stop it by pid (SIGTERM: PX4 shuts down cleanly; SIGKILL after 5 s) and forget it."""
        stop_pid(self.pid, grace_s=5.0, binary=self.binary)
        unregister_process(self.pid)


def _link_farm(binary: Path, run_dir: Path) -> Path:
    """``run_dir/bin`` with ``px4`` linked to ``binary`` and every ``px4-<module>`` linked to ``px4``.

    (PX4 itself links ``run_dir/etc`` to the ROMFS folder it is given.)
    """
    bin_dir = run_dir / "bin"
    bin_dir.mkdir(parents=True, exist_ok=True)
    link = bin_dir / "px4"
    if not link.exists():
        link.symlink_to(binary)
    for src in binary.parent.iterdir():
        if not src.name.startswith("px4-"):
            continue
        dest = bin_dir / src.name
        if dest.exists() or dest.is_symlink():
            continue
        if src.is_symlink() or (src.stat().st_size < 16 and src.read_bytes().strip() == b"px4"):
            dest.symlink_to("px4")
        else:
            shutil.copyfile(src, dest)
    return link


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when this process dies, even by SIGKILL (Linux ``PR_SET_PDEATHSIG``;
    PX4 does not watch its parent as ArduPilot's SITL does)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the finally / atexit stop remains
        pass


def px4_environment(home: tuple[float, float, float], *, speedup: float) -> dict[str, str]:
    """The environment PX4's start-up reads (module doc)."""
    lat, lon, alt = home
    env = dict(os.environ)
    env.update(PX4_SYS_AUTOSTART=str(AIRFRAME), PX4_SIM_MODEL="sihsim_airplane", PX4_SIMULATOR="sihsim",
               PX4_HOME_LAT=f"{lat:.8f}", PX4_HOME_LON=f"{lon:.8f}", PX4_HOME_ALT=f"{alt:.2f}",
               PX4_SIM_SPEED_FACTOR=f"{speedup:g}", PX4_PARAM_SDLOG_MODE="-1")
    return env


def start_px4(
    home: tuple[float, float, float],
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    run_dir: Path | None = None,
    timeout_s: float = 60.0,
) -> Px4Process:
    """Start one PX4 SITL from default parameters at ``home`` = (lat, lon, alt AMSL m); wait for its start-up.

    Raises
    ------
    SitlError
        The instance is busy, or px4 exited or did not finish its start-up script within ``timeout_s``.
    """
    if _instance_busy(instance):
        raise SitlError(f"PX4 instance {instance} is busy (UDP {GCS_BASE_PORT + instance} or "
                        f"{API_SOURCE_BASE_PORT + instance} bound): choose another --instance")
    run = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix=f"gcsplan-px4{instance}-"))
    run.mkdir(parents=True, exist_ok=True)
    run = run.resolve()
    link = _link_farm(binary, run)
    log_path = run / "px4.log"
    args = [str(link), "-d", "-i", str(instance), "-w", str(run), str(binary.parent.parent / "etc")]
    with log_path.open("ab") as log:
        log.write(f"# {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} {' '.join(args)}\n".encode())
        log.flush()
        child = subprocess.Popen(args, cwd=run, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                 env=px4_environment(home, speedup=speedup), start_new_session=True,
                                 preexec_fn=_die_with_parent)
    proc = Px4Process(pid=child.pid, instance=instance, run_dir=run, binary=link)
    register_process(proc, child)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            text = log_path.read_bytes()
            if _READY in text:
                return proc
            if child.poll() is not None or _FAILED in text:
                raise SitlError(f"px4 failed during start-up (status {child.poll()}); see {log_path}: "
                                f"{proc.log_tail()}")
            if time.monotonic() > deadline:
                raise SitlError(f"px4 did not finish its start-up within {timeout_s:g} s; see {log_path}")
            time.sleep(0.1)
    except BaseException:
        proc.stop()
        raise


@contextlib.contextmanager
def px4_running(
    home: tuple[float, float, float],
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    run_dir: Path | None = None,
) -> Iterator[Px4Process]:
    """:func:`start_px4` as a context: stopped by pid when the block ends, however it ends (SIGTERM and SIGHUP
    become ``SystemExit`` in the main thread, as for ArduPlane)."""
    with signals_as_exit():
        proc = start_px4(home, binary=binary, instance=instance, speedup=speedup, run_dir=run_dir)
        try:
            yield proc
        finally:
            proc.stop()
