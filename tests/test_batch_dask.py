"""Batches on a dask.distributed cluster: ``gcsplan plan A.yaml B.yaml DIR --dask ADDRESS``.

Against a LocalCluster of two worker processes started here: the same files, summary and exit code as ``-j 2``
(the same :func:`gcsplan.app.batch.run_job`), failures isolated the same way, the kernels warmed on each worker.
Skipped where dask.distributed is not installed (the ``dask`` extra; the ``test`` extra brings it).
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcsplan.cli import main
from tests.helpers import small_mission, write_mission

distributed = pytest.importorskip("distributed")

MISSION_FILES = ("mission.plan", "mission.waypoints", "trajectory.geojson")
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """Two single-threaded worker processes on this machine, as a remote cluster would have."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as lc:
        yield lc


def _fingerprints(out: Path) -> dict[str, str]:
    """Every output file's SHA-256 (``trajectory.json`` without its measured times): ``tools/bench_batch.py``'s."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
    from bench_batch import fingerprints

    return fingerprints(out)


def _summary(text: str, out: Path) -> list[str]:
    """The summary table with the measured times, the output folder and the column padding taken out."""
    lines = [line for line in text.splitlines() if not line.startswith("gcsplan plan:")]
    return [" ".join(re.sub(r"\d+\.\d+ (ms|s)\b", "T", line).replace(str(out), "OUT").split()) for line in lines]


def test_each_worker_warms_the_kernels_once(cluster: Any) -> None:
    """Run first on the fresh workers: a batch (here of no mission) registers the plugin that loads the kernels."""
    from gcsplan.app.batch import _dask_client, run_batch_dask

    def compiled_kernels() -> int:
        from gcsplan.planner._kernels.paper_search import weighted_astar

        return len(weighted_astar.signatures)

    client: Any = _dask_client(cluster.scheduler_address)
    try:
        assert set(client.run(compiled_kernels).values()) == {0}, "nothing ran on the workers yet"
        assert run_batch_dask([], cluster.scheduler_address) == []
        loaded = client.run(compiled_kernels)
    finally:
        client.close()
    assert len(loaded) == 2 and all(n >= 1 for n in loaded.values()), loaded


def test_dask_batch_equals_process_pool(tmp_path: Path, cluster: Any, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "missions"
    folder.mkdir()
    for name in ("alpha", "bravo"):
        write_mission(folder, small_mission(name=name), f"{name}.yaml")
    inside = {"lat_deg": 47.0003, "lon_deg": 8.01, "heading_deg": 90.0}  # in the zone: start_in_zone
    write_mission(folder, small_mission(name="inside", start=inside), "inside.yaml")
    (folder / "broken.yaml").write_text("name: broken\nstart: {lat_deg: 95}\n", encoding="utf-8")

    rc_j = main(["plan", str(folder), "-j", "2", "--no-figures", "-o", str(tmp_path / "pool")])
    pool = capsys.readouterr()
    address = cluster.scheduler_address
    rc_d = main(["plan", str(folder), "--dask", address, "--no-figures", "-o", str(tmp_path / "dask")])
    dask = capsys.readouterr()

    assert rc_j == rc_d == 1, "two missions fail (one unreadable, one starting in a zone): exit 1 both ways"
    assert f"(dask {cluster.scheduler_address}, " in dask.out and "(2 processes, " in pool.out
    assert "4 missions, 2 written, 2 failed" in dask.out
    assert _summary(dask.out, tmp_path / "dask") == _summary(pool.out, tmp_path / "pool")
    assert dask.err.replace(str(tmp_path / "dask"), "OUT") == pool.err.replace(str(tmp_path / "pool"), "OUT")
    fp_pool, fp_dask = _fingerprints(tmp_path / "pool"), _fingerprints(tmp_path / "dask")
    assert fp_dask == fp_pool
    assert {f"{n}/{f}" for n in ("alpha", "bravo") for f in MISSION_FILES} <= fp_dask.keys()
    assert "inside/trajectory.json" in fp_dask and "inside/mission.plan" not in fp_dask
    assert not (tmp_path / "dask" / "broken").exists()


def test_dask_missing_is_one_line(tmp_path: Path) -> None:
    mission = write_mission(tmp_path, small_mission(name="alpha"), "alpha.yaml")
    code = ("import sys; sys.modules['distributed'] = None; from gcsplan.cli import main; "
            f"sys.exit(main(['plan', {str(mission)!r}, '--dask', 'tcp://127.0.0.1:1', '--no-figures', "
            f"'-o', {str(tmp_path / 'out')!r}]))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120,
                          check=False)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        "error: --dask: dask.distributed is not installed; install gcsplan's dask extra (pip install "
        "'gcsplan[dask]') or plan the batch with -j"]
    assert not (tmp_path / "out").exists()
