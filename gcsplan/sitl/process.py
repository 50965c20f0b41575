"""Find, start and stop an ArduPlane SITL process; stopped by pid on every exit path.

:func:`find_binary` finds ``arduplane``: ``--sitl PATH``, then ``$GCSPLAN_ARDUPLANE``, then ``arduplane``
on ``PATH``; nothing else. :func:`start_sitl` runs the binary directly, as a child of this process (so it
also ends when this process dies: ArduPilot's SITL polls its parent every step), with the arguments
ArduPilot's ``sim_vehicle.py`` would give it: ``--model plane``, ``--speedup``, ``--home``, ``-I N``, the
defaults file(s) (:func:`defaults_file`, then any extra ``.parm`` files), ``-w`` (wiped eeprom: start from
the defaults) and ``--serial0 tcp:0`` (boot without waiting for a client); its MAVLink is TCP
``127.0.0.1:5760 + 10 N`` for instance N. Every started process is registered: :func:`sitl_running`
stops it by pid in a ``finally`` and turns SIGTERM / SIGHUP into an orderly exit, and an ``atexit``
hook stops whatever is still registered when the interpreter ends. Only pids this module started
are ever signalled, and only while ``/proc/PID/cmdline`` still names the binary.

The defaults: ArduPilot's ``plane.parm`` for the ``plane`` model (``Tools/autotest/models/plane.parm`` of
the ArduPilot source, GPLv3, which ``sim_vehicle.py -v ArduPlane`` loads) holds what the SITL plane needs
to arm and fly as gcsplan's tracking model was calibrated (INS calibration offsets, rate-loop gains,
``NAVL1_PERIOD 15``, ``AIRSPEED_CRUISE 22``, ...). It is not shipped with gcsplan; :func:`defaults_file`
finds it beside the binary: ``<bin>/../defaults/plane.parm`` (a packaged SITL: ``X/bin/arduplane`` with
``X/defaults/plane.parm``) or ``<bin>/../../../Tools/autotest/models/plane.parm`` (a binary built in an
ArduPilot tree, ``build/sitl/bin/arduplane``). Without it the binary starts from its built-in defaults.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, Protocol

from gcsplan.errors import GcsplanError

__all__ = [
    "ENV_BINARY",
    "SitlError",
    "SitlProcess",
    "defaults_file",
    "find_binary",
    "free_instance",
    "port_listening",
    "port_of",
    "register_process",
    "signals_as_exit",
    "sitl_running",
    "start_sitl",
    "stop_pid",
    "unregister_process",
]

#: environment variable naming the arduplane binary
ENV_BINARY = "GCSPLAN_ARDUPLANE"
#: the binary's name looked up on PATH
BINARY_NAME = "arduplane"
#: where :func:`defaults_file` looks for ``plane.parm``, relative to the binary's folder
DEFAULTS_BESIDE_BINARY = (Path("..") / "defaults" / "plane.parm",
                          Path("..") / ".." / ".." / "Tools" / "autotest" / "models" / "plane.parm")
BASE_PORT = 5760
#: instances tried by :func:`free_instance` when none is given
DEFAULT_INSTANCES = tuple(range(10))


class SitlError(GcsplanError, RuntimeError):
    """A SITL run failed: binary missing, port busy, no heartbeat, arming refused, flight timeout, ..."""


def port_of(instance: int) -> int:
    """The MAVLink TCP port of SITL instance ``instance`` (``5760 + 10 N``)."""
    return BASE_PORT + 10 * instance


def find_binary(path: str | os.PathLike[str] | None = None) -> Path:
    """The arduplane binary to run: ``path`` (``--sitl``), else ``$GCSPLAN_ARDUPLANE``, else ``arduplane`` on PATH.

    Raises
    ------
    SitlError
        When the given file is missing or not executable, or when none of the three names one.
    """
    if path is not None or os.environ.get(ENV_BINARY):
        given = Path(path if path is not None else os.environ[ENV_BINARY]).expanduser()
        origin = "--sitl" if path is not None else f"${ENV_BINARY}"
        if not given.is_file():
            raise SitlError(f"ArduPlane SITL binary not found: {origin} {given} does not exist")
        if not os.access(given, os.X_OK):
            raise SitlError(f"ArduPlane SITL binary is not executable: {origin} {given}")
        return given.resolve()
    on_path = shutil.which(BINARY_NAME)
    if on_path is not None:
        return Path(on_path).resolve()
    raise SitlError(f"ArduPlane SITL binary not found: give --sitl PATH, set ${ENV_BINARY} to the binary, or put "
                    f"{BINARY_NAME} on PATH")


def defaults_file(binary: Path) -> Path | None:
    """ArduPilot's ``plane.parm`` beside ``binary`` (see the module docstring), or None."""
    for rel in DEFAULTS_BESIDE_BINARY:
        cand = binary.parent / rel
        if cand.is_file():
            return cand.resolve()
    return None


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
        stop_pid(self.pid, binary=self.binary)
        unregister_process(self.pid)


class _Stoppable(Protocol):
    @property
    def pid(self) -> int: ...

    def stop(self) -> None: ...


_REGISTRY: dict[int, _Stoppable] = {}
#: the Popen of each started simulator, kept until it is stopped
_CHILDREN: dict[int, subprocess.Popen[bytes]] = {}
_LOCK = threading.Lock()


def register_process(proc: _Stoppable, child: subprocess.Popen[bytes] | None = None) -> None:
    """Remember a started simulator (ArduPlane or PX4): stopped at interpreter exit if still running."""
    _REGISTRY[proc.pid] = proc
    if child is not None:
        _CHILDREN[proc.pid] = child


def unregister_process(pid: int) -> None:
    """Forget a stopped simulator (its Popen learns it was reaped, and never warns it was left running)."""
    _REGISTRY.pop(pid, None)
    child = _CHILDREN.pop(pid, None)
    if child is not None:
        child.poll()


def _is_arduplane(pid: int, binary: Path | None = None) -> bool:
    """``/proc/PID/cmdline`` names arduplane (or starts with ``binary``, a binary of another name)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"arduplane" in cmdline or (binary is not None and cmdline.split(b"\0")[0] == os.fsencode(binary))


def _running(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return not any(line.startswith("State:") and "Z" in line.split()[1:2] for line in status.splitlines())


def stop_pid(pid: int, *, grace_s: float = 3.0, binary: Path | None = None) -> None:
    """SIGTERM ``pid`` if it is an arduplane process (or runs ``binary``), then SIGKILL after ``grace_s``.

    Reaps our children.
    """
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 2.0)):
        if not _running(pid) or not _is_arduplane(pid, binary):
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


def _stop_registered() -> None:
    for proc in list(_REGISTRY.values()):
        proc.stop()


atexit.register(_stop_registered)


def _home_text(home: tuple[float, float, float, float]) -> str:
    lat, lon, alt, hdg = home
    return f"{lat:.8f},{lon:.8f},{alt:.2f},{hdg % 360.0:.2f}"


def sitl_arguments(binary: Path, *, home: str, instance: int, speedup: float,
                   extra_defaults: Sequence[str] = ()) -> list[str]:
    """The command line of one SITL from wiped eeprom (what ``sim_vehicle.py -v ArduPlane`` would run).

    ``--defaults`` lists :func:`defaults_file` (when found) then ``extra_defaults``, applied in that order.
    """
    found = defaults_file(binary)
    defaults = ([str(found)] if found is not None else []) + [str(p) for p in extra_defaults]
    args = [str(binary), "--model", "plane", "--speedup", f"{speedup:g}", "--home", home, "-I", str(instance)]
    if defaults:
        args += ["--defaults", ",".join(defaults)]
    # SERIAL0 (MAVLink, TCP 5760+10N): the firmware's own default "tcp:0:wait" halts the boot until a client
    # connects; "tcp:0" boots at once and a client may connect (and reconnect) at any time
    return [*args, "-w", "--serial0", "tcp:0"]


def _accepts(port: int) -> bool:
    """True when a TCP connect to ``127.0.0.1:port`` succeeds (closed at once; SITL then takes the next client)."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=3.0):
            return True
    except OSError:
        return False


def _start_direct(args: list[str], instance: int, run_dir: Path, timeout_s: float) -> int:
    """Run arduplane as our own child; return its pid once its MAVLink port accepts connections.

    Its own session (``setsid``): a Ctrl-C at the terminal reaches this process, whose ``finally`` stops it.
    """
    log_path = run_dir / "sitl.log"
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    with log_path.open("ab") as log:
        log.write(f"# {stamp} {' '.join(args)}\n".encode())
        log.flush()
        child = subprocess.Popen(args, cwd=run_dir, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                 start_new_session=True)
    port = port_of(instance)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if child.poll() is not None:
                tail = " | ".join(s.strip() for s in log_path.read_text(errors="replace").splitlines()[-5:]
                                  if s.strip())
                raise SitlError(f"arduplane exited during start-up with status {child.returncode}; see {log_path}"
                                f"{': ' + tail if tail else ''}")
            if port_listening(port) and _accepts(port):
                _CHILDREN[child.pid] = child
                return child.pid
            time.sleep(0.1)
        raise SitlError(f"arduplane did not accept connections on TCP 127.0.0.1:{port} within {timeout_s:g} s; "
                        f"see {log_path}")
    except BaseException:  # failed or interrupted while starting: stop it
        if child.poll() is None:
            child.kill()
            child.wait(5)
        raise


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

    The command line is :func:`sitl_arguments`; the run folder (default: a new temporary one) holds the
    eeprom, ArduPilot's logs and ``sitl.log`` (its stdout and stderr).

    Raises
    ------
    SitlError
        The port is busy, or arduplane exited or did not accept connections within ``timeout_s``.
    """
    port = port_of(instance)
    if port_listening(port):
        raise SitlError(f"TCP port {port} (SITL instance {instance}) is busy: another SITL or program listens "
                        "there; choose another --instance")
    run = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix=f"gcsplan-sitl{instance}-"))
    run.mkdir(parents=True, exist_ok=True)
    args = sitl_arguments(binary, home=_home_text(home), instance=instance, speedup=speedup,
                          extra_defaults=extra_defaults)
    with _LOCK:
        pid = _start_direct(args, instance, run.resolve(), timeout_s)
        proc = SitlProcess(pid=pid, instance=instance, port=port, run_dir=run, binary=binary)
        _REGISTRY[pid] = proc
    return proc


def _raise_exit(signum: int, _frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def signals_as_exit() -> Iterator[None]:
    """In the main thread, SIGTERM and SIGHUP become ``SystemExit(128 + signal)`` inside the block (so that a
    ``finally`` stops what the block started); the previous handlers come back afterwards."""
    previous: dict[signal.Signals, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, _raise_exit)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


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
    with signals_as_exit():
        proc = start_sitl(home, binary=binary, instance=instance, speedup=speedup, run_dir=run_dir,
                          extra_defaults=extra_defaults)
        try:
            yield proc
        finally:
            proc.stop()
