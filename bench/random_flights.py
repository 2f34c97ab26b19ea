"""Random flights (thesis 2.5.1): Table 2.1, arrival-rule sensitivity, pairwise and scaling.

Usage::

    python bench/random_flights.py table     [--seeds 20] [--workers 2]
    python bench/random_flights.py arrival   [--seeds 20] [--workers 2]
    python bench/random_flights.py pairwise
    python bench/random_flights.py scaling   [--sizes 20 60 200 1000 5000]

Each prints a Markdown table (the form used in docs/RESULTS.md).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import scenarios  # noqa: E402
from desim.run import run  # noqa: E402

TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"
MILE = 1609.344

#: Table 2.1 of the thesis: RCA-2D near misses and efficiency (averaged over 20 runs).
THESIS_T21 = {20: (1.35, 99.09), 40: (3.75, 97.64), 60: (12.65, 96.39)}
THESIS_SGT = {20: (1.95, 99.45), 40: (7.05, 97.94), 60: (17.85, 94.38)}


def _one(overrides: dict[str, Any]) -> dict[str, Any]:
    sc = scenarios.load(TABLE, {"trace.sample_every": 0.0, **overrides})
    s = run(sc).summary
    return {k: s[k] for k in ("near_misses", "efficiency", "efficiency_distance", "finished",
                              "wall_time_s", "decision_time_s", "uav_seconds",
                              "decision_time_per_uav_s", "spawned")}


def _many(jobs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    if workers <= 1:
        return [_one(j) for j in jobs]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_one, jobs, chunksize=1))


def _ci(xs: list[float]) -> float:
    return 1.96 * statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else float("nan")


def table(seeds: int, workers: int, arrival_radius: float | None = None) -> None:
    counts = (20, 40, 60)
    methods = ("none", "rca2d")
    extra = {} if arrival_radius is None else {"random_flights.arrival_radius": arrival_radius}
    jobs = [{"random_flights.count": n, "avoidance.method": m, "scenario.seed": s, **extra}
            for n in counts for m in methods for s in range(1, seeds + 1)]
    t0 = time.perf_counter()
    res = _many(jobs, workers)
    rule = "one step" if arrival_radius is None else f"{arrival_radius:g} mi"
    print(f"Table 2.1, {seeds} seeds per cell, arrival radius {rule}, "
          f"{time.perf_counter() - t0:.0f} s wall, {workers} workers\n")
    print("| aircraft | method | near misses (ours, ±95% CI) | thesis RCA-2D | efficiency % "
          "(ours, ±95% CI) | thesis RCA-2D | eff. with d/V ideal |")
    print("|---|---|---|---|---|---|---|")
    for n in counts:
        for m in methods:
            rows = [r for j, r in zip(jobs, res, strict=True)
                    if j["random_flights.count"] == n and j["avoidance.method"] == m]
            nm = [r["near_misses"] for r in rows]
            ef = [r["efficiency"] for r in rows]
            efd = [r["efficiency_distance"] for r in rows]
            tn, te = THESIS_T21[n] if m == "rca2d" else ("", "")
            print(f"| {n} | {m} | {statistics.mean(nm):.2f} ± {_ci(nm):.2f} | {tn} | "
                  f"{statistics.mean(ef):.2f} ± {_ci(ef):.2f} | {te} | "
                  f"{statistics.mean(efd):.2f} |")


def arrival(seeds: int, workers: int) -> None:
    step = 0.1388889  # one step of travel at dt = 1 s, in miles
    radii = (step, 0.5, 1.0)
    jobs = [{"random_flights.count": 40, "random_flights.arrival_radius": r,
             "scenario.seed": s} for r in radii for s in range(1, seeds + 1)]
    res = _many(jobs, workers)
    print(f"Arrival-radius sensitivity, 40 aircraft, RCA-2D, {seeds} seeds\n")
    print("| arrival radius (mi) | near misses | efficiency % (same-rule ideal) | "
          "efficiency % (ideal d/V) |")
    print("|---|---|---|---|")
    for r in radii:
        rows = [x for j, x in zip(jobs, res, strict=True)
                if j["random_flights.arrival_radius"] == r]
        print(f"| {r:.3g} | {statistics.mean(x['near_misses'] for x in rows):.2f} | "
              f"{statistics.mean(x['efficiency'] for x in rows):.2f} | "
              f"{statistics.mean(x['efficiency_distance'] for x in rows):.2f} |")


def pairwise() -> None:
    """Fig. 2.2: minimum separation of a pair 10 mi apart, full RCA-2D vs the pure turn."""
    from agents.behaviours.avoidance import Avoidance
    from agents.behaviours.homing import Homing
    from agents.geometry.conflict import los_rate_2d, zem_tgo
    from desim.world import World

    V, w = 500 * MILE / 3600, math.radians(5)
    r_min = V / w
    print("Pairwise encounters at 10 mi (Fig. 2.2): minimum separation, mi\n")
    print("| theta1, theta2 (deg) | RCA-2D (Alg. 2.3, dt = 1 s) | pure turn, R of Eq. 2.8 "
          "(dt = 0.01 s) | pure turn, R = Rmin (dt = 0.01 s) |")
    print("|---|---|---|---|")
    for t1, t2 in ((0, 0), (0, 45), (15, 45)):
        world = World(dt=1.0)
        for uid, p, h in ((1, (0.0, 0, 0), math.radians(t1)),
                          (2, (10 * MILE, 0, 0), math.pi - math.radians(t2))):
            far = np.array(p) + 60 * MILE * np.array([math.cos(h), math.sin(h), 0])
            world.spawn(id=uid, pos=p, heading=h, speed=V, turn_rate_max=w,
                        sensor_range=10 * MILE, dest=far)
        world.add_behaviour(Avoidance("rca2d", r_des=6 * MILE, lam=0.5))
        world.add_behaviour(Homing())
        best = [math.inf]

        def hook(wd, t, best=best):
            p = wd.fleet.pos[wd.fleet.live()]
            best[0] = min(best[0], float(np.linalg.norm(p[0] - p[1])))

        world.add_hook(hook)
        world.run(200.0)
        pure = []
        for lam in (0.5, 0.0):
            dt = 0.01
            p = np.array([[0.0, 0.0], [10 * MILE, 0.0]])
            h = np.array([math.radians(t1), math.pi - math.radians(t2)])
            m = math.inf
            for _ in range(int(60 / dt)):
                v = V * np.stack([np.cos(h), np.sin(h)], 1)
                z, _ = zem_tgo((p[0] - p[1])[None], (v[0] - v[1])[None])
                R = r_min * math.exp(lam * float(z[0]) / (6 * MILE))
                s01 = los_rate_2d((p[1] - p[0])[None], (v[1] - v[0])[None])[0]
                s10 = los_rate_2d((p[0] - p[1])[None], (v[0] - v[1])[None])[0]
                h = h + np.array([-1 if s01 >= 0 else 1, -1 if s10 >= 0 else 1]) * V / R * dt
                p = p + V * np.stack([np.cos(h), np.sin(h)], 1) * dt
                m = min(m, float(np.linalg.norm(p[0] - p[1])))
            pure.append(m / MILE)
        print(f"| {t1}, {t2} | {best[0] / MILE:.2f} | {pure[0]:.2f} | {pure[1]:.2f} |")


def scaling(sizes: list[int], seeds: int, constant_density: bool = False) -> None:
    """Cost against fleet size; ``constant_density`` grows the circles as sqrt(n / 200)."""
    where = ("circles grown as sqrt(n/200): constant density" if constant_density
             else "one sector: r_outer 120 mi, r_inner 100 mi")
    print(f"Scaling (RCA-2D, dt = 1 s, one process, sampling off; {where})\n")
    print("| UAVs | measured s | spawn interval s | wall s per run | decision µs per UAV per "
          "sim s | step µs per UAV-tick | near misses | efficiency % |")
    print("|---|---|---|---|---|---|---|---|")
    for n in sizes:
        measure = 3000.0 if n <= 200 else (600.0 if n <= 1000 else 200.0)
        interval = 5.0 if n <= 200 else 5.0 * 200 / n
        grow = math.sqrt(n / 200) if constant_density and n > 200 else 1.0
        rows = [_one({"random_flights.count": n, "random_flights.measure": measure,
                      "random_flights.spawn_interval": interval, "scenario.seed": s,
                      "random_flights.r_outer": 120.0 * grow,
                      "random_flights.r_inner": 100.0 * grow})
                for s in range(1, seeds + 1)]
        wall = statistics.mean(r["wall_time_s"] for r in rows)
        dec = statistics.mean(r["decision_time_per_uav_s"] for r in rows) * 1e6
        step = statistics.mean(r["wall_time_s"] / r["uav_seconds"] for r in rows) * 1e6
        print(f"| {n} | {measure:.0f} | {interval:.3g} | {wall:.2f} | {dec:.2f} | {step:.2f} | "
              f"{statistics.mean(r['near_misses'] for r in rows):.1f} | "
              f"{statistics.mean(r['efficiency'] for r in rows):.2f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("study", choices=("table", "arrival", "pairwise", "scaling"))
    p.add_argument("--seeds", type=int, default=None)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--sizes", type=int, nargs="+", default=[20, 60, 200, 1000, 5000])
    p.add_argument("--constant-density", action="store_true",
                   help="scaling: grow the circles with the fleet (constant density)")
    p.add_argument("--arrival-radius", type=float, default=None,
                   help="table: arrival radius in miles (default: one step of travel)")
    a = p.parse_args()
    if a.study == "table":
        table(a.seeds or 20, a.workers, a.arrival_radius)
    elif a.study == "arrival":
        arrival(a.seeds or 20, a.workers)
    elif a.study == "pairwise":
        pairwise()
    else:
        scaling(a.sizes, a.seeds or 1, a.constant_density)


if __name__ == "__main__":
    main()
