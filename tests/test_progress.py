"""Progress display: only on a terminal, only for long searches, a single updating line, Ctrl-C cancels."""

from __future__ import annotations

import io
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcsplan import load_mission, plan
from gcsplan.planner import _kernels as k
from gcsplan.planner.problem import PlanStatus, SearchProgress
from gcsplan.report.markdown import length_scale
from gcsplan.report.progress import (
    UploadProgress,
    progress_enabled,
    run_with_search_progress,
    search_progress,
)
from gcsplan.result import PlanResult

REPO = Path(__file__).resolve().parent.parent


class FakeTTY(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.fixture
def pty_stream() -> Iterator[tuple[io.TextIOWrapper, int]]:
    """A real pseudo-terminal: (text stream on the child side, master fd to read what was drawn)."""
    master, child = os.openpty()
    stream = open(child, "w", encoding="utf-8", closefd=True)  # noqa: SIM115
    try:
        yield stream, master
    finally:
        stream.close()
        os.close(master)


def read_all(fd: int) -> str:
    chunks = []
    while select.select([fd], [], [], 0.05)[0]:
        data = os.read(fd, 65536)
        if not data:
            break
        chunks.append(data)
    return b"".join(chunks).decode("utf-8")


def fake_search(seconds: float, *, watch_cancel: bool = False):  # type: ignore[no-untyped-def]
    """Work that behaves like the kernel: updates the shared array, stops when cancelled."""

    def work(p: SearchProgress) -> str:
        t0 = time.perf_counter()
        i = 0
        while time.perf_counter() - t0 < seconds:
            i += 64
            p.array[k.PR_EXPANDED] = i
            p.array[k.PR_GENERATED] = 3 * i
            p.array[k.PR_OPEN] = 7
            p.array[k.PR_BEST_F] = 612_345.0
            if watch_cancel and p.array[k.PR_CANCEL] != 0.0:
                return "cancelled"
            time.sleep(0.005)
        return "done"

    return work


def test_enabled_only_on_a_terminal_and_not_quiet(pty_stream: tuple[io.TextIOWrapper, int]) -> None:
    tty, _ = pty_stream
    assert progress_enabled(False, tty) is True
    assert progress_enabled(True, tty) is False
    assert progress_enabled(False, io.StringIO()) is False
    closed = io.StringIO()
    closed.close()
    assert progress_enabled(False, closed) is False


def test_long_search_draws_one_updating_line_on_a_pty(pty_stream: tuple[io.TextIOWrapper, int],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    tty, master = pty_stream
    monkeypatch.setenv("COLUMNS", "200")  # the line is cut to the terminal's width (pytest-xdist's workers: 80)
    with search_progress(True, stream=tty, scale=length_scale(90_000.0), node_limit=500_000, delay_s=0.05,
                         interval_s=0.02) as p:
        fake_search(0.4)(p)
    out = read_all(master)
    assert "\n" not in out, "a single line, rewritten in place"
    assert out.count("\r") >= 3
    draws = [d for d in out.split("\r") if d.strip()]
    assert draws[-1].startswith("searching: ")
    assert " expanded, " in draws[-1] and "/ 500,000 generated" in draws[-1] and "OPEN 7" in draws[-1]
    assert "best f 612.345 km" in draws[-1]
    assert out.endswith("\r") and out.rstrip("\r").endswith(" "), "the line is erased at the end"


def test_quick_search_prints_nothing() -> None:
    s = FakeTTY()
    with search_progress(True, stream=s, delay_s=1.0) as p:
        fake_search(0.05)(p)
    assert s.getvalue() == ""


def test_disabled_prints_nothing_even_when_long() -> None:
    s = FakeTTY()
    with search_progress(False, stream=s, delay_s=0.0, interval_s=0.01) as p:
        fake_search(0.1)(p)
    assert s.getvalue() == ""


def test_real_search_shares_its_progress(paper_mission_path: Path) -> None:
    mission = load_mission(paper_mission_path)
    seen: list[SearchProgress] = []

    def work(p: SearchProgress) -> PlanResult:
        seen.append(p)
        return plan(mission, p)

    r = run_with_search_progress(work, enabled=False)
    assert r.solved
    assert seen[0].expanded == r.metrics.search.expanded_nodes
    assert seen[0].generated == r.metrics.search.generated_nodes


def test_cancel_reaches_the_real_kernel(paper_mission_path: Path) -> None:
    mission = load_mission(paper_mission_path)

    def work(p: SearchProgress) -> PlanResult:
        p.cancel()
        return plan(mission, p)

    r = run_with_search_progress(work, enabled=False)
    assert r.status is PlanStatus.CANCELLED
    assert 0 < r.metrics.search.expanded_nodes <= 64 + 1


#: a process that runs a 30 s fake search under run_with_search_progress and prints what it returned
CTRL_C_CHILD = """
from gcsplan.report.progress import run_with_search_progress
from tests.test_progress import fake_search

work = fake_search(30.0, watch_cancel=True)

def started(p):
    print("started", flush=True)
    return work(p)

print(run_with_search_progress(started, enabled=False), flush=True)
"""


def test_ctrl_c_cancels_the_search_and_returns_its_result() -> None:
    """SIGINT goes to a child process (never to pytest itself); how fast it stops is tools/bench_timing.py's."""
    child = subprocess.Popen([sys.executable, "-c", CTRL_C_CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        assert child.stdout is not None and child.stdout.readline() == "started\n"
        time.sleep(0.2)  # let the main thread reach its wait loop, as a user's Ctrl-C would
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == 0, err
    assert out == "cancelled\n", "the first Ctrl-C cancels the search, whose own result is returned"


def test_errors_in_the_work_are_reraised() -> None:
    def boom(p: SearchProgress) -> None:
        raise RuntimeError("kernel exploded")

    with pytest.raises(RuntimeError, match="kernel exploded"):
        run_with_search_progress(boom, enabled=False)


def test_upload_bar() -> None:
    s = FakeTTY()
    with UploadProgress(True, stream=s, width=10) as bar:
        for i in range(0, 41):
            bar(i, 40)
        bar(40, 40)  # repeated: not redrawn
    out = s.getvalue()
    draws = out.split("\r")[1:]
    assert len(draws) == 41
    assert draws[0].startswith("upload [----------]    0/40 items   0%")
    assert draws[20].startswith("upload [#####-----]   20/40 items  50%")
    assert draws[-1] == "upload [##########]   40/40 items 100%\n"


def test_upload_bar_silent_when_disabled_and_safe_with_odd_counts() -> None:
    s = FakeTTY()
    bar = UploadProgress(False, stream=s)
    bar(1, 2)
    bar.close()
    assert s.getvalue() == ""
    s2 = FakeTTY()
    bar2 = UploadProgress(True, stream=s2, width=10)
    bar2(0, 0)
    bar2(9, 5)  # more than the total (a retry): clamped
    assert s2.getvalue().split("\r")[-1].startswith("upload [##########]    5/5 items 100%")


def test_line_is_cut_to_the_terminal_width(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "40")
    s = FakeTTY()
    bar = UploadProgress(True, stream=s, label="a very long label " * 5)
    bar(1, 3)
    assert max(len(x) for x in s.getvalue().split("\r")) <= 39
