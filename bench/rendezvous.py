"""Rendezvous through crossing traffic (thesis 6.2.2, Table 6.1).

Usage::

    python bench/rendezvous.py table [--seeds 30] [--workers 2]

Each seed runs ``scenarios/files/table-6.1.toml`` twice, with the members
avoiding the traffic (RCA-2D) and without (``avoidance.method = "none"``); the
traffic is the same in both (it never deviates and has its own random
stream). Efficiency is the thesis' ratio: rendezvous time without avoidance
over the time with it. Prints a Markdown table (the form of docs/RESULTS.md).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import scenarios  # noqa: E402
from desim.run import run  # noqa: E402

FILE = ROOT / "scenarios" / "files" / "table-6.1.toml"
#: Table 6.1 of the thesis: near misses and efficiency (%) by traffic density.
THESIS = {20: (0.83, 83.50), 40: (1.10, 81.53), 60: (2.63, 66.84)}


def _one(overrides: dict[str, Any]) -> dict[str, Any]:
    sc = scenarios.load(FILE, {"trace.sample_every": 0.0, **overrides})
    return run(sc).summary


def table(seeds: int, workers: int) -> None:
    """Table 6.1: near misses and efficiency at 20, 40 and 60 crossing UAVs."""
    jobs = [{"traffic.count": n, "avoidance.method": m, "scenario.seed": s}
            for n in THESIS for s in range(1, seeds + 1) for m in ("rca2d", "none")]
    with ProcessPoolExecutor(workers) as ex:
        res = list(ex.map(_one, jobs, chunksize=1))
    print(f"Table 6.1: 4 UAVs meeting through crossing traffic, {seeds} seeds "
          "(thesis in brackets)\n")
    print("| traffic | near misses with RCA-2D | near misses without | efficiency % | "
          "rendezvous s (with / without) | arrival spread s (with / without) | "
          "runs not met in 600 s |")
    print("|---|---|---|---|---|---|---|")
    for n, (t_nm, t_eff) in THESIS.items():
        rows = [(a, b) for j, a, b in zip(jobs[::2], res[::2], res[1::2], strict=True)
                if j["traffic.count"] == n]
        met = [(a, b) for a, b in rows if not (math.isnan(a["rendezvous_time_s"])
                                              or math.isnan(b["rendezvous_time_s"]))]
        eff = statistics.mean(100 * b["rendezvous_time_s"] / a["rendezvous_time_s"]
                              for a, b in met) if met else math.nan

        def mean(key, k, met=met):
            return statistics.mean(p[k][key] for p in met) if met else math.nan
        print(f"| {n} | {statistics.mean(a['near_misses'] for a, _ in rows):.2f} ({t_nm}) | "
              f"{statistics.mean(b['near_misses'] for _, b in rows):.2f} | {eff:.2f} ({t_eff}) | "
              f"{mean('rendezvous_time_s', 0):.1f} / {mean('rendezvous_time_s', 1):.1f} | "
              f"{mean('arrival_spread_s', 0):.1f} / {mean('arrival_spread_s', 1):.1f} | "
              f"{len(rows) - len(met)} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("study", choices=("table",))
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = p.parse_args()
    table(a.seeds, a.workers)


if __name__ == "__main__":
    main()
