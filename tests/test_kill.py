"""What survives a kill, as real processes: a run folder is never left mixing two runs,
and a sweep whose parent alone is killed (as the OOM killer would) leaves no worker
behind and resumes at once, with every (point, seed) exactly once."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from desim import Run
from desim.errors import RunFolderError
from desim.sweeps.store import read_results
from tests.conftest import SCENARIOS

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _desim(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "desim", *args], env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, **kw)


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


def _wait_for(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_run_killed_mid_way_leaves_the_earlier_run_whole(tmp_path):
    out = tmp_path / "run"
    first = _desim("run", str(SCENARIOS / "table-2.1.toml"), "--quiet", "--out", str(out),
                   "--set", "random_flights.measure=100")
    assert first.wait(120) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    slow = _desim("run", str(SCENARIOS / "table-2.1.toml"), "--quiet", "--out", str(out),
                  "--set", "random_flights.count=60", "--set", "random_flights.measure=30000")
    time.sleep(3.0)  # well into the simulation
    slow.send_signal(signal.SIGKILL)
    slow.wait(30)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # the old run, every file of it
    Run.read(out)  # and it reads: the digests match
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "run"]
    assert all(p.startswith(".run.") for p in leftovers)  # at most a hidden temporary folder


def test_a_folder_mixing_two_runs_is_refused(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, seed in ((a, "1"), (b, "2")):  # random flights: the seed changes the trace
        p = _desim("run", str(SCENARIOS / "table-2.1.toml"), "--quiet", "--out", str(folder),
                   "--seed", seed, "--set", "random_flights.measure=60")
        assert p.wait(60) == 0
    (a / "trace.parquet").write_bytes((b / "trace.parquet").read_bytes())
    with pytest.raises(RunFolderError, match=r"trace\.parquet.*mixes two runs"):
        Run.read(a)
    p = _desim("trace", str(a))
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err
    (a / "summary.json").write_bytes(b"\xff\xfe not json")
    p = _desim("trace", str(a))
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "summary.json" in err and "Traceback" not in err
    (b / "states.parquet").write_bytes(b"PAR1 garbage")
    p = _desim("plot-run", str(b))
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "states.parquet" in err and "Traceback" not in err


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_killing_the_sweep_parent_alone_kills_its_workers_and_the_rerun_resumes(tmp_path):
    sweep = tmp_path / "kill.toml"
    sweep.write_text(textwrap.dedent(f"""
        [sweep]
        name = "kill"
        scenario = "{SCENARIOS / 'table-2.1.toml'}"
        seeds = 40
        metrics = ["near_misses", "finished"]

        [grid]
        "random_flights.count" = [6, 8]
        "random_flights.measure" = [150.0]
    """))
    out = tmp_path / "results"
    args = ("sweep", str(sweep), "--workers", "2", "--out", str(out), "--flush-every", "0")
    parent = _desim(*args)
    folder = out / "kill"
    assert _wait_for(lambda: len(list(folder.glob("part-*.parquet"))) >= 3, 120), \
        parent.stderr.read() if parent.poll() is not None else "no rows in time"
    workers = _children(parent.pid)
    assert workers, "the sweep runs no worker processes"
    os.kill(parent.pid, signal.SIGKILL)  # the parent alone
    parent.wait(30)
    assert _wait_for(lambda: not any(_alive(w) for w in workers), 15), "orphaned workers"
    n_before = len(read_results(folder))
    assert 0 < n_before < 80
    t0 = time.monotonic()
    again = _desim(*args)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert time.monotonic() - t0 < 120
    df = read_results(folder)
    assert len(df) == 80 and df["error"].isna().all()
    every = read_results(folder, history=True)
    assert len(every) == 80  # no run written twice, none lost
    assert not df.duplicated(["random_flights.count", "random_flights.measure", "seed"]).any()
