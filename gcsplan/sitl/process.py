"""Find, start and stop an ArduPlane SITL process; stopped by pid on every exit path.

:func:`find_binary` looks for ``arduplane`` (``--sitl PATH``, then ``$GCSPLAN_ARDUPLANE``, then
``arduplane`` on ``PATH``).
:func:`start_sitl` runs it through a ``start_sitl.sh`` next to the binary (``X/start_sitl.sh``
for ``X/bin/arduplane``) or, without that script, directly as a child process; its MAVLink is TCP
``127.0.0.1:5760 + 10 N`` for instance N. Every started process is registered: :func:`sitl_running`
stops it by pid in a ``finally`` and turns SIGTERM / SIGHUP into an orderly exit, and an ``atexit``
hook stops whatever is still registered when the interpreter ends. Only pids this module started
are ever signalled, and only while ``/proc/PID/cmdline`` still names ``arduplane``.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from gcsplan.errors import GcsplanError

__all__ = [
    "ENV_BINARY",
    "SitlError",
    "SitlProcess",
    "find_binary",
    "free_instance",
    "port_listening",
    "port_of",
    "sitl_running",
    "start_sitl",
    "stop_pid",
]

#: environment variable naming the arduplane binary
ENV_BINARY = "GCSPLAN_ARDUPLANE"
#: the shared SITL's binary, relative to the repository (and to the working directory)
SHARED_BINARY = Path("..") / "shared" / "sitl" / "bin" / "arduplane"
BASE_PORT = 5760
#: instances tried by :func:`free_instance` when none is given
DEFAULT_INSTANCES = tuple(range(10))


class SitlError(GcsplanError, RuntimeError):
    """A SITL run failed: binary missing, port busy, no heartbeat, arming refused, flight timeout, ..."""


def port_of(instance: int) -> int:
    """The MAVLink TCP port of SITL instance ``instance`` (``5760 + 10 N``)."""
    return BASE_PORT + 10 * instance


def _repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def find_binary(path: str | os.PathLike[str] | None = None) -> Path:
    """The arduplane binary to run.

    ``path`` (``--sitl``) wins, then ``$GCSPLAN_ARDUPLANE``, then ``arduplane`` on ``PATH``.

    Raises
    ------
    SitlError
        Naming where it looked, when no executable was found.
    """
    if path is not None or os.environ.get(ENV_BINARY):
        given = Path(path if path is not None else os.environ[ENV_BINARY]).expanduser()
        origin = "--sitl" if path is not None else f"${ENV_BINARY}"
        if not given.is_file():
            raise SitlError(f"ArduPlane SITL binary not found: {origin} {given} does not exist")
        if not os.access(given, os.X_OK):
            raise SitlError(f"ArduPlane SITL binary is not executable: {origin} {given}")
        return given.resolve()
    tried = []
    for base in (_repo_root(), Path.cwd()):
        cand = (base / SHARED_BINARY).resolve()
        tried.append(str(cand))
        if cand.is_file() and os.access(cand, os.X_OK):
            return cand
    raise SitlError(f"ArduPlane SITL binary not found: give --sitl PATH or set ${ENV_BINARY} "
                    f"(looked in {', '.join(dict.fromkeys(tried))})")


def port_listening(port: int) -> bool:
    """True when something LISTENs on TCP ``port`` (read from /proc/net; opens no connection)."""
    want = f":{port:04X}"
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if len(cols) > 3 and cols[3] == "0A" and cols[1].endswith(want):
                return True
    return False


def free_instance(candidates: Sequence[int] = DEFAULT_INSTANCES) -> int:
    """The first instance among ``candidates`` whose port is free."""
    for n in candidates:
        if not port_listening(port_of(n)):
            return n
    raise SitlError(f"TCP ports {', '.join(str(port_of(n)) for n in candidates)} are all busy: no free SITL "
                    "instance (stop another SITL or pass --instance)")


@dataclass(frozen=True, slots=True)
class SitlProcess:
    """A running arduplane: its pid, instance, MAVLink TCP port and run folder (eeprom, ``sitl.log``)."""

    pid: int
    instance: int
    port: int
    run_dir: Path
    binary: Path

    @property
    def url(self) -> str:
        """The mavsdk URL of its MAVLink port."""
        return f"tcpout://127.0.0.1:{self.port}"

    def log_tail(self, n: int = 5) -> str:
        """The last lines of ``sitl.log``, joined by `` | `` (for one-line errors)."""
        try:
            lines = (self.run_dir / "sitl.log").read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return " | ".join(s.strip() for s in lines[-n:] if s.strip())

    def stop(self) -> None:
        """Stop it by pid (SIGTERM, then SIGKILL) and forget it."""
        stop_pid(self.pid)
        _REGISTRY.pop(self.pid, None)


_REGISTRY: dict[int, SitlProcess] = {}
_LOCK = threading.Lock()


def _is_arduplane(pid: int) -> bool:
    try:
        return b"arduplane" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def _running(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return not any(line.startswith("State:") and "Z" in line.split()[1:2] for line in status.splitlines())


def stop_pid(pid: int, *, grace_s: float = 3.0) -> None:
    """SIGTERM ``pid`` if it is an arduplane process, then SIGKILL after ``grace_s``; reaps our children."""
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 2.0)):
        if not _running(pid) or not _is_arduplane(pid):
            break
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, sig)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline and _running(pid):
            with contextlib.suppress(ChildProcessError, OSError):
                os.waitpid(pid, os.WNOHANG)
            time.sleep(0.05)
    with contextlib.suppress(ChildProcessError, OSError):
        os.waitpid(pid, os.WNOHANG)


def _stop_pidfile(path: Path) -> None:
    with contextlib.suppress(OSError, ValueError):
        stop_pid(int(path.read_text().strip()))


def _stop_registered() -> None:
    for proc in list(_REGISTRY.values()):
        proc.stop()


atexit.register(_stop_registered)


def _home_text(home: tuple[float, float, float, float]) -> str:
    lat, lon, alt, hdg = home
    return f"{lat:.8f},{lon:.8f},{alt:.2f},{hdg % 360.0:.2f}"


def _defaults_file(binary: Path) -> Path | None:
    cand = binary.parent.parent / "defaults" / "plane.parm"
    return cand if cand.is_file() else None


def _start_direct(binary: Path, home: str, instance: int, speedup: float, run_dir: Path,
                  extra_defaults: Sequence[str], timeout_s: float) -> int:
    """Run arduplane as our own child (it exits with its parent); return its pid once the port listens."""
    args = [str(binary), "--model", "plane", "--speedup", f"{speedup:g}", "--home", home, "-I", str(instance),
            "-w", "--serial0", "tcp:0"]
    defaults = [str(p) for p in ([_defaults_file(binary)] if _defaults_file(binary) else [])] + list(extra_defaults)
    if defaults:
        args += ["--defaults", ",".join(defaults)]
    with (run_dir / "sitl.log").open("ab") as log:
        child = subprocess.Popen(args, cwd=run_dir, stdin=subprocess.DEVNULL, stdout=log, stderr=log)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if child.poll() is not None:
            raise SitlError(f"arduplane exited during start-up with status {child.returncode}; see "
                            f"{run_dir / 'sitl.log'}")
        if port_listening(port_of(instance)):
            return child.pid
        time.sleep(0.1)
    child.kill()
    child.wait(5)
    raise SitlError(f"arduplane did not open TCP port {port_of(instance)} within {timeout_s:g} s")


def start_sitl(
    home: tuple[float, float, float, float],
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    run_dir: Path | None = None,
    extra_defaults: Sequence[str] = (),
    timeout_s: float = 60.0,
) -> SitlProcess:
    """Start one SITL from default parameters (wiped eeprom) at ``home`` = (lat, lon, alt AMSL m, heading deg).

    Raises
    ------
    SitlError
        The port is busy, the start script failed, or arduplane did not come up within ``timeout_s``.
    """
    port = port_of(instance)
    if port_listening(port):
        raise SitlError(f"TCP port {port} (SITL instance {instance}) is busy: another SITL or program listens "
                        "there; choose another --instance")
    run = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix=f"gcsplan-sitl{instance}-"))
    run.mkdir(parents=True, exist_ok=True)
    script = binary.parent.parent / "start_sitl.sh"
    with _LOCK:
        if script.is_file() and os.access(script, os.X_OK):
            env = dict(os.environ, SITL_HOME=_home_text(home), RUN_DIR=str(run), SITL_SPEEDUP=f"{speedup:g}",
                       SITL_INSTANCE=str(instance), SITL_WIPE="1", SITL_START_TIMEOUT=str(int(timeout_s)),
                       SITL_BIN=str(binary))
            if extra_defaults:
                env["SITL_EXTRA_DEFAULTS"] = ",".join(extra_defaults)
            try:
                p = subprocess.run([str(script)], env=env, capture_output=True, text=True, timeout=timeout_s + 30)
            except BaseException:  # interrupted while starting: stop what the script may have started
                _stop_pidfile(run / "sitl.pid")
                raise
            lines = p.stdout.strip().splitlines()
            if p.returncode != 0 or not lines or not lines[-1].isdigit():
                why = " ".join(p.stderr.split())[-400:] or f"exit status {p.returncode}"
                raise SitlError(f"SITL did not start ({script}): {why}")
            pid = int(lines[-1])
        else:
            pid = _start_direct(binary, _home_text(home), instance, speedup, run, extra_defaults, timeout_s)
        proc = SitlProcess(pid=pid, instance=instance, port=port, run_dir=run, binary=binary)
        _REGISTRY[pid] = proc
    return proc


def _raise_exit(signum: int, _frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def sitl_running(
    home: tuple[float, float, float, float],
    *,
    binary: Path,
    instance: int,
    speedup: float = 10.0,
    run_dir: Path | None = None,
    extra_defaults: Sequence[str] = (),
) -> Iterator[SitlProcess]:
    """:func:`start_sitl` as a context: the process is stopped by pid when the block ends, however it ends.

    In the main thread SIGTERM and SIGHUP become ``SystemExit(128 + signal)`` inside the block (so
    the ``finally`` runs); Ctrl-C arrives as ``KeyboardInterrupt``. The previous handlers come back
    afterwards.
    """
    previous: dict[signal.Signals, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, _raise_exit)
    try:
        proc = start_sitl(home, binary=binary, instance=instance, speedup=speedup, run_dir=run_dir,
                          extra_defaults=extra_defaults)
        try:
            yield proc
        finally:
            proc.stop()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
