"""Running sweeps: same rows on local processes and on Dask, failures recorded, resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pyarrow.parquet as pq
import pytest

import desim.sweeps.executors
from desim.cli import main
from desim.scenarios import ScenarioError
from desim.sweeps.runner import run_sweep
from desim.sweeps.spec import load_sweep
from desim.sweeps.store import ResultStore, failed, part_files, read_results
from tests.conftest import ROOT
from tests.sweep_files import METRICS, write_sweep


def _rows(folder) -> pd.DataFrame:
    return read_results(folder).drop(columns="wall_time_s")


def test_local_processes_and_dask_give_identical_rows(tmp_path):
    from dask.distributed import Client, LocalCluster

    sw = load_sweep(write_sweep(tmp_path))
    local = run_sweep(sw, tmp_path / "local", workers=2)
    assert (local.total, local.finished, local.failed) == (8, 8, 0)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        dask = run_sweep(sw, tmp_path / "dask", scheduler=client)
    assert dask.finished == 8 and dask.executor.startswith("Dask")
    a, b = _rows(tmp_path / "local" / "short"), _rows(tmp_path / "dask" / "short")
    assert len(a) == 8 and not failed(a).any()
    pd.testing.assert_frame_equal(a, b)
    assert list(a.columns) == ["sweep", "random_flights.count", "avoidance.method", "seed",
                               *METRICS, "error", "version"]
    assert set(a["sweep"]) == {"short"} and set(a["version"]) == {desim.__version__}


def test_rows_match_single_runs(tmp_path):
    import desim.scenarios
    from desim.scenarios import execute as run
    from tests.sweep_files import SHORT

    sw = load_sweep(write_sweep(tmp_path, seeds=[3], grid={"avoidance.method": ["none"]}))
    run_sweep(sw, tmp_path, workers=0)
    row = read_results(tmp_path / "short").iloc[0]
    s = run(desim.scenarios.load(SHORT, {"avoidance.method": "none", "scenario.seed": 3})).summary
    assert row["seed"] == 3
    for m in ("near_misses", "conflicts", "spawned"):
        assert row[m] == s[m]


def test_a_failing_run_is_recorded_and_retried_on_resume(tmp_path, monkeypatch):
    real = desim.sweeps.executors.run

    def flaky(sc, out=None):
        if sc.seed == 2 and sc.given["avoidance"]["method"] == "rca2d":
            raise RuntimeError("boom")
        return real(sc, out)

    monkeypatch.setattr(desim.sweeps.executors, "run", flaky)
    sw = load_sweep(write_sweep(tmp_path))
    rep = run_sweep(sw, tmp_path, workers=0)
    assert (rep.finished, rep.failed) == (6, 2)
    assert rep.errors == {"RuntimeError: boom": 2}
    df = read_results(tmp_path / "short")
    bad = df[failed(df)]
    assert len(df) == 8 and len(bad) == 2
    assert set(bad["seed"]) == {2} and set(bad["error"]) == {"RuntimeError: boom"}
    assert bad["near_misses"].isna().all()

    monkeypatch.setattr(desim.sweeps.executors, "run", real)
    rep = run_sweep(sw, tmp_path, workers=0)
    assert (rep.skipped, rep.finished, rep.failed) == (6, 2, 0)
    df = read_results(tmp_path / "short")
    assert len(df) == 8 and not failed(df).any()  # the newest row wins
    assert len(read_results(tmp_path / "short", history=True)) == 10


def test_failed_runs_make_the_command_exit_1(tmp_path, monkeypatch, capsys):
    def broken(sc, out=None):
        raise ValueError("no luck")

    monkeypatch.setattr(desim.sweeps.executors, "run", broken)
    path = write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]})
    assert main(["sweep", str(path), "--workers", "0", "--out", str(tmp_path)]) == 1
    cap = capsys.readouterr()
    assert "1 failed" in cap.out and "ValueError: no luck" in cap.err


def test_a_metric_the_summary_lacks_stops_the_sweep(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, metrics=["near_misses", "nearmisses"]))
    with pytest.raises(ScenarioError, match=r"sweep\.metrics = .*expected names of scalar keys "
                                            r"of the run summary: .*near_misses"):
        run_sweep(sw, tmp_path, workers=0)
    assert read_results(tmp_path / "short").empty
    fixed = load_sweep(write_sweep(tmp_path, seeds=1, metrics=["near_misses"]))
    assert run_sweep(fixed, tmp_path, workers=0).finished == 4  # no rows yet: not binding


def test_another_sweep_in_the_same_folder_is_refused(tmp_path):
    run_sweep(load_sweep(write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]})),
              tmp_path, workers=0)
    other = load_sweep(write_sweep(tmp_path, seeds=1, metrics=["near_misses"]))
    with pytest.raises(ScenarioError, match="results of the same sweep"):
        run_sweep(other, tmp_path, workers=0)


def test_one_writer_per_folder(tmp_path):
    sw = load_sweep(write_sweep(tmp_path))
    with ResultStore.open(tmp_path / "x", sw.manifest()), \
            pytest.raises(ScenarioError, match="another desim sweep"), \
            ResultStore.open(tmp_path / "x", sw.manifest()):
        pass


def test_keep_runs_writes_run_folders(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]}))
    run_sweep(sw, tmp_path, workers=0, keep_runs=True)
    run_dir = tmp_path / "short" / "runs" / "avoidance.method=none,seed=1"
    assert (run_dir / "summary.json").is_file()


@pytest.mark.parametrize("linked", [False, True], ids=["product", "linked"])
def test_kill_and_resume_runs_everything_exactly_once(tmp_path, linked):
    # 40 runs of ~0.3 s on one worker; kill the whole process group once part files appear.
    if linked:  # count and measure step together: still 2 x 2 points
        path = write_sweep(tmp_path, seeds=10, grid={"avoidance.method": ["none", "rca2d"]},
                           linked=[{"random_flights.count": [4, 6],
                                    "random_flights.measure": [300.0, 240.0]}])
    else:
        path = write_sweep(tmp_path, seeds=10,
                           grid={"random_flights.count": [4, 6],
                                 "avoidance.method": ["none", "rca2d"],
                                 "random_flights.measure": [300.0]})
    out = tmp_path / "res"
    folder = out / "short"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "desim", "sweep", str(path), "--workers", "1",
           "--flush-every", "0", "--out", str(out)]
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(part_files(folder)) < 3 and proc.poll() is None:
            assert time.monotonic() < deadline, "no part files appeared"
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL  # killed mid-sweep, not finished
    before = len(pd.concat([pq.read_table(p).to_pandas() for p in part_files(folder)]))
    assert 3 <= before < 40
    torn = folder / ".part-000999-deadbeef.parquet.abc123.tmp"
    torn.write_bytes(b"PAR1 half a file")
    assert len(read_results(folder)) == before  # the torn file is not read

    sw = load_sweep(path)
    rep = run_sweep(sw, out, workers=1)
    assert rep.skipped == before and rep.finished == 40 - before and rep.failed == 0
    assert not torn.exists()
    everything = read_results(folder, history=True)
    keys = [*sw.keys, "seed"]
    assert len(everything) == 40 and not everything.duplicated(subset=keys).any()
    stored = set(zip(*(everything[k].tolist() for k in keys), strict=True))
    assert stored == {j.key for j in sw.jobs()}
    assert run_sweep(sw, out, workers=1).skipped == 40  # nothing left to do


def test_progress_bar_counts_runs_and_failures(tmp_path, capsys):
    sw = load_sweep(write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]}))
    run_sweep(sw, tmp_path, workers=0, progress=True)
    err = capsys.readouterr().err
    assert "1/1" in err and "0 failed" in err


def test_resume_of_a_linked_sweep_counts_only_its_own_tuples(tmp_path):
    # stored (count, measure) = (4, 30), (6, 60); the edited file links (4, 60), (6, 30):
    # every value is in the new grid, but no stored run is one of its points
    first = write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]},
                        linked=[{"random_flights.count": [4, 6],
                                 "random_flights.measure": [30.0, 60.0]}])
    assert run_sweep(load_sweep(first), tmp_path, workers=0).finished == 2
    swapped = load_sweep(write_sweep(tmp_path, seeds=1, grid={"avoidance.method": ["none"]},
                                     linked=[{"random_flights.count": [4, 6],
                                              "random_flights.measure": [60.0, 30.0]}]))
    rep = run_sweep(swapped, tmp_path, workers=0)
    assert (rep.total, rep.skipped, rep.finished) == (2, 0, 2)
    df = read_results(tmp_path / "short")
    assert sorted(zip(df["random_flights.count"], df["random_flights.measure"],
                      strict=True)) == [(4, 30.0), (4, 60.0), (6, 30.0), (6, 60.0)]
    again = run_sweep(swapped, tmp_path, workers=0)
    assert (again.skipped, again.finished) == (2, 0)
    # the folder's manifest follows the file that last wrote it
    assert df.attrs["linked"] == [["random_flights.count", "random_flights.measure"]]
    plain = load_sweep(write_sweep(tmp_path, seeds=1, grid={
        "avoidance.method": ["none"], "random_flights.count": [4, 6],
        "random_flights.measure": [30.0, 60.0]}))
    assert run_sweep(plain, tmp_path, workers=0).skipped == 4  # same runs, now crossed
    assert read_results(tmp_path / "short").attrs["linked"] == []


def _dask_cluster(tmp_path, worker_cmd):
    """A scheduler and one worker started as separate processes (as the README does)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("NPY_DISABLE_CPU_FEATURES", "DESIM_NATIVE_SIMD")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file",
                               str(sched_file)], env=env, cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    deadline = time.monotonic() + 60
    while not sched_file.is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    procs.append(subprocess.Popen([*worker_cmd, "--scheduler-file", str(sched_file),
                                   "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                  env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL))
    return procs, sched_file


@pytest.mark.skipif(not desim.simd._cpu_has_avx512(), reason="the CPU has no AVX-512")
def test_desim_worker_runs_the_jobs_a_plain_dask_worker_refuses(tmp_path):
    """`dask worker` loads NumPy before desim (its AVX-512 routines stay on): the jobs of a
    pinned `desim sweep` refuse it, with the way out; `desim worker` runs them, the rows
    those of local processes."""
    import json

    from dask.distributed import Client

    sw = load_sweep(write_sweep(tmp_path, seeds=1, grid={"random_flights.count": [4]}))
    local = run_sweep(sw, tmp_path / "local", workers=0)
    assert local.failed == 0
    for name, cmd in (("dask", [sys.executable, "-m", "dask", "worker"]),
                      ("desim", [sys.executable, "-m", "desim", "worker"])):
        (tmp_path / name).mkdir()
        procs, sched_file = _dask_cluster(tmp_path / name, cmd)
        try:
            address = json.loads(sched_file.read_text())["address"]
            with Client(address, timeout=60) as client:
                client.wait_for_workers(1, timeout=120)
                out = run_sweep(sw, tmp_path / f"out-{name}", scheduler=client)
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                p.wait(timeout=30)
        rows = read_results(tmp_path / f"out-{name}" / "short")
        if name == "dask":
            assert out.failed == 1
            assert "AVX-512" in rows["error"][0] and "desim worker" in rows["error"][0]
        else:
            assert out.failed == 0
            pd.testing.assert_frame_equal(_rows(tmp_path / "local" / "short"),
                                          rows.drop(columns="wall_time_s"))
