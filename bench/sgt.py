"""SGT against RCA-2D on random flights (thesis Tables 2.1 and 2.2).

Usage::

    python bench/sgt.py [--seeds 5] [--counts 20 40 60] [--workers 1]
                        [--delay-resolution 1 30]

For every aircraft count and seed it runs RCA-2D, SGT at each delay resolution
(the first is the law's default) and SGT with the factored Step 5 marginal
(same decisions, for the cost only), and prints one row per run, then a
Markdown summary: near misses and efficiency next to Table 2.1's SGT columns,
and the decision time with the SGT / RCA-2D ratio next to Table 2.2's.
Decision time is the wall time of the guidance loop (avoidance, homing and the
neighbour search), as in 2.5.1; run with ``--workers 1`` on a quiet machine
for timings that compare.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import desim.scenarios  # noqa: E402
from desim.agents.avoidance.sgt import DELAY_RESOLUTION, SGT  # noqa: E402

TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"

#: Table 2.1, SGT columns: near misses, efficiency % (20 runs each).
THESIS_SGT = {20: (1.95, 99.45), 40: (7.05, 97.94), 60: (17.85, 94.38)}
#: Table 2.1, RCA-2D columns.
THESIS_RCA = {20: (1.35, 99.09), 40: (3.75, 97.64), 60: (12.65, 96.39)}
#: Table 2.2: computation time per run, s (SGT, RCA-2D).
THESIS_TIME = {20: (638.0, 33.0), 40: (1611.0, 100.0), 60: (2819.0, 206.0)}


def _label(job: dict[str, Any]) -> str:
    if job["method"] == "rca2d":
        return "rca2d"
    tag = f"sgt res={job['delay_resolution']:g}s"
    return tag + (" factored" if job["marginal"] == "factored" else "")


def _one(job: dict[str, Any]) -> dict[str, Any]:
    sc = desim.scenarios.load(TABLE, {
        "random_flights.count": job["count"], "scenario.seed": job["seed"],
        "avoidance.method": job["method"], "trace.sample_every": 0.0,
    })
    built = sc.kind.build(sc)
    world = built.world
    if job["method"] == "sgt":
        avoid = next(b for b in world.behaviours if b.name == "avoidance")
        avoid.law = SGT(r_nm=avoid.law.r_nm, delay_resolution=job["delay_resolution"],
                        marginal=job["marginal"])
    wall0 = time.perf_counter()
    world.run(built.until)
    wall = time.perf_counter() - wall0
    s = built.summary()
    return {**job, "label": _label(job), "near_misses": s["near_misses"],
            "efficiency": s["efficiency"], "finished": s["finished"],
            "decision_s": world.decision_time, "avoidance_s": world.timers["avoidance"],
            "wall_s": wall, "ticks": world.ticks}


def _jobs(counts: list[int], seeds: int, resolutions: list[float]) -> list[dict[str, Any]]:
    jobs = []
    for n in counts:
        for seed in range(1, seeds + 1):
            base = {"count": n, "seed": seed}
            jobs.append({**base, "method": "rca2d", "delay_resolution": 0.0, "marginal": ""})
            jobs.extend({**base, "method": "sgt", "delay_resolution": r, "marginal": "enumerate"}
                        for r in resolutions)
            jobs.append({**base, "method": "sgt", "delay_resolution": resolutions[0],
                         "marginal": "factored"})
    return jobs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--counts", type=int, nargs="+", default=[20, 40, 60])
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--delay-resolution", type=float, nargs="+",
                   default=[DELAY_RESOLUTION, 30.0],
                   help="SGT delay resolutions (s) to run; the first also runs factored")
    a = p.parse_args()
    jobs = _jobs(a.counts, a.seeds, a.delay_resolution)
    t0 = time.perf_counter()
    if a.workers <= 1:
        res = [_one(j) for j in jobs]
    else:
        with ProcessPoolExecutor(a.workers) as ex:
            res = list(ex.map(_one, jobs, chunksize=1))
    print(f"SGT vs RCA-2D, random flights (scenarios/files/table-2.1.toml), {a.seeds} seeds, "
          f"{a.workers} worker(s), {time.perf_counter() - t0:.0f} s wall\n")
    print("Per run:\n")
    print("| aircraft | seed | law | near misses | efficiency % | decision s | "
          "avoidance s | ms per tick |")
    print("|---|---|---|---|---|---|---|---|")
    for r in res:
        print(f"| {r['count']} | {r['seed']} | {r['label']} | {r['near_misses']} | "
              f"{r['efficiency']:.2f} | {r['decision_s']:.2f} | {r['avoidance_s']:.2f} | "
              f"{1e3 * r['decision_s'] / r['ticks']:.3f} |")
    labels = list(dict.fromkeys(r["label"] for r in res))
    print("\nMeans (thesis: 20 runs; SGT and RCA-2D columns of Table 2.1):\n")
    print("| aircraft | law | near misses | thesis | efficiency % | thesis | decision s | "
          "ratio to RCA-2D | thesis ratio (Table 2.2) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in a.counts:
        rows = {lab: [r for r in res if r["count"] == n and r["label"] == lab] for lab in labels}
        t_rca = statistics.mean(r["decision_s"] for r in rows["rca2d"])
        ts, tr = THESIS_TIME[n] if n in THESIS_TIME else (float("nan"),) * 2
        for lab in labels:
            rr = rows[lab]
            nm = statistics.mean(r["near_misses"] for r in rr)
            ef = statistics.mean(r["efficiency"] for r in rr)
            dt = statistics.mean(r["decision_s"] for r in rr)
            ref = THESIS_RCA if lab == "rca2d" else THESIS_SGT
            tn, te = ref.get(n, ("", ""))
            ratio = "1" if lab == "rca2d" else f"{dt / t_rca:.1f}"
            tratio = "1" if lab == "rca2d" else f"{ts / tr:.1f}"
            print(f"| {n} | {lab} | {nm:.2f} | {tn} | {ef:.2f} | {te} | {dt:.2f} | {ratio} | "
                  f"{tratio} |")


if __name__ == "__main__":
    main()
