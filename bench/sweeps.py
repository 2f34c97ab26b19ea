"""Sweep scaling: the same batch of short random-flights runs on 1 and 2 local workers.

Usage::

    python bench/sweeps.py [--seeds 10] [--measure 600] [--dask]
    python bench/sweeps.py --grid scenarios/files/sweeps/fig-5.17.toml --seeds 4 --dask

Runs a 2 x 2 grid (random_flights.count 10, 20; avoidance.method none, rca2d)
x ``seeds`` of ``scenarios/files/table-2.1.toml`` (40 runs by default) through
``desim.sweeps.runner.run_sweep`` with 1 worker process, then 2, each into a fresh
results folder, and prints a Markdown table of wall times, speed-up and
scaling efficiency (speed-up / workers), and the share of the elapsed time
the workers spent inside runs (what the sweep machinery itself leaves idle,
whatever else loads the machine). ``--dask`` adds a Dask LocalCluster
with 2 worker processes. The result rows of every setting are checked to be
identical (wall times aside).

``--grid FILE`` runs a sweep file's own grid instead (with ``--seeds`` seeds
per point), e.g. the 15 points of Fig. 5.17's 10 x 10 missions. The last
column then shows the overhead per run of each executor: the elapsed worker
time not spent inside runs, ``(wall x workers - sum of run times) / runs``,
as a share of the mean run time.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from desim.sweeps.runner import run_sweep  # noqa: E402
from desim.sweeps.spec import load_sweep  # noqa: E402
from desim.sweeps.store import read_results  # noqa: E402

TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"


def _sweep_file(folder: Path, seeds: int, measure: float) -> Path:
    path = folder / "bench-sweep.toml"
    path.write_text(
        f'[sweep]\nname = "bench"\nscenario = "{TABLE}"\nseeds = {seeds}\n'
        'metrics = ["near_misses", "efficiency", "conflicts"]\n[grid]\n'
        '"random_flights.count" = [10, 20]\n"avoidance.method" = ["none", "rca2d"]\n'
        f'"random_flights.measure" = [{measure}]\n"trace.sample_every" = [0.0]\n')
    return path


def _load() -> str:
    try:
        return " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not available
        return "n/a"


def _gaps(tasks: list[dict]) -> list[float]:
    """Idle seconds of each Dask worker between the end of one task and the start of
    its next, from the task stream (``dask.distributed.get_task_stream``): what the
    scheduler adds per run once the workers are up."""
    by_worker: dict[str, list[tuple[float, float]]] = {}
    for task in tasks:
        spans = [(a["start"], a["stop"]) for a in task["startstops"] if a["action"] == "compute"]
        if spans:
            by_worker.setdefault(task["worker"], []).append((min(a for a, _ in spans),
                                                             max(b for _, b in spans)))
    gaps = []
    for spans in by_worker.values():
        spans.sort()
        gaps += [max(0.0, nxt[0] - cur[1]) for cur, nxt in itertools.pairwise(spans)]
    return gaps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--measure", type=float, default=600.0, help="measured s per run")
    ap.add_argument("--dask", action="store_true", help="also a Dask LocalCluster, 2 processes")
    ap.add_argument("--grid", type=Path, default=None,
                    help="a sweep file whose grid to run (with --seeds seeds per point)")
    args = ap.parse_args()
    load0 = _load()
    with tempfile.TemporaryDirectory() as tmp:
        if args.grid is not None:
            sw = load_sweep(args.grid)
            sw = dataclasses.replace(sw, seeds=range(1, args.seeds + 1))
        else:
            sw = load_sweep(_sweep_file(Path(tmp), args.seeds, args.measure))
        n = sw.n_jobs
        settings = [("local", 1), ("local", 2)] + ([("dask", 2)] if args.dask else [])
        times, busy, rows = {}, {}, []
        gaps: list[float] = []
        for where, workers in settings:
            out = Path(tmp) / f"{where}-{workers}"
            t0 = time.perf_counter()
            if where == "dask":
                from dask.distributed import Client, LocalCluster, get_task_stream

                with LocalCluster(n_workers=workers, threads_per_worker=1,
                                  dashboard_address=None) as cluster, Client(cluster) as client:
                    t0 = time.perf_counter()  # cluster start-up not counted
                    with get_task_stream(client) as stream:
                        rep = run_sweep(sw, out, scheduler=client)
                    gaps = _gaps(stream.data)
            else:
                rep = run_sweep(sw, out, workers=workers)
            times[(where, workers)] = time.perf_counter() - t0
            assert rep.finished == n and rep.failed == 0, rep.line()
            df = read_results(out / sw.name)
            busy[(where, workers)] = df["wall_time_s"].sum()
            rows.append(df.drop(columns="wall_time_s"))
        for other in rows[1:]:
            assert other.equals(rows[0]), "result rows differ between settings"
        run_s = rows[0].shape[0]
        per_run = read_results(Path(tmp) / "local-1" / sw.name)["wall_time_s"].mean()
    t1 = times[("local", 1)]
    if args.grid is not None:
        what = f"{sw.name} ({len(sw.seeds)} seeds per point)"
    else:
        what = f"random flights (count 10/20, none/rca2d, {args.measure:g} s measured)"
    print(f"{run_s} runs of {what}, mean {per_run:.2f} s per run on 1 worker\n")
    print("| executor | workers | wall s | speed-up vs 1 worker | scaling efficiency | "
          "workers busy in runs | overhead per run |")
    print("|---|---|---|---|---|---|---|")
    for (where, workers), t in times.items():
        label = "local processes" if where == "local" else "Dask LocalCluster"
        over = (t * workers - busy[(where, workers)]) / run_s
        print(f"| {label} | {workers} | {t:.1f} | {t1 / t:.2f} | {t1 / t / workers:.2f} | "
              f"{busy[(where, workers)] / (t * workers):.0%} | {over * 1e3:.0f} ms = "
              f"{over / per_run:.1%} |")
    if gaps:
        mean_gap = sum(gaps) / len(gaps)
        print(f"\nDask, between two runs on a worker (task stream, {len(gaps)} gaps): "
              f"mean {mean_gap * 1e3:.1f} ms, largest {max(gaps) * 1e3:.1f} ms = "
              f"{mean_gap / per_run:.1%} of a mean run; the overhead column also holds each "
              "worker's first import of desim and the idle tail of the last runs")
    print(f"\nload average before / after: {load0} / {_load()}")


if __name__ == "__main__":
    main()
