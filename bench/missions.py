"""Speed of search-and-prosecute missions: simulated seconds per wall second.

Usage::

    python bench/missions.py [--seeds 5] [--repeat 3]

Runs `scenarios/files/search-prosecute-10x10.toml` (10 UAVs, 10 targets, limited
radio, dt = 0.1 s) and the same with 40 UAVs and 15 targets, with state sampling
off, and prints a Markdown table (the form of docs/RESULTS.md).

A first, untimed mission loads the compiled tick kernels (``desim.jit``; a
one-off cost per process, printed first: compiling them after an edit takes a
few seconds, loading them from the on-disk cache a fraction of one).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import desim.scenarios  # noqa: E402
from desim.scenarios import execute as run  # noqa: E402

FILE = ROOT / "scenarios" / "files" / "search-prosecute-10x10.toml"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--repeat", type=int, default=3,
                   help="runs of each mission; the fastest counts (the machine's noise only "
                        "ever adds time)")
    a = p.parse_args()
    t0 = time.perf_counter()
    run(desim.scenarios.load(FILE, {"scenario.duration": 5.0, "trace.sample_every": 0.0}))
    print(f"kernel load (first mission of the process): {time.perf_counter() - t0:.2f} s\n")
    print("| UAVs x targets | seeds | mean mission time s | mean wall s | real-time factor "
          "(sim s / wall s) | CPU ms per tick |")
    print("|---|---|---|---|---|---|")
    for uavs, targets in ((10, 10), (40, 15)):
        rows = []
        for seed in range(1, a.seeds + 1):
            sc = desim.scenarios.load(FILE, {"random.uavs": uavs, "random.targets": targets,
                                       "scenario.seed": seed, "trace.sample_every": 0.0})
            runs = [run(sc).summary for _ in range(a.repeat)]
            rows.append(min(runs, key=lambda r: r["wall_time_s"]))
        sim = sum(r["sim_time_s"] for r in rows)
        wall = sum(r["wall_time_s"] for r in rows)
        ticks = sum(r["ticks"] for r in rows)
        print(f"| {uavs} x {targets} | {a.seeds} | "
              f"{statistics.mean(r['mission_time'] for r in rows):.1f} | "
              f"{statistics.mean(r['wall_time_s'] for r in rows):.2f} | {sim / wall:.0f} | "
              f"{1e3 * wall / ticks:.3f} |")


if __name__ == "__main__":
    main()
