"""Rendezvous through crossing traffic (thesis 6.2.2, Table 6.1).

Usage::

    python bench/rendezvous.py table     [--seeds 30] [--workers 2] [--set KEY=VALUE ...]
    python bench/rendezvous.py protocols [--seeds 30] [--workers 2]   # Figs. 6.6-6.9
    python bench/rendezvous.py figure    [--seed 1] [--out PNG]          # Fig. 6.13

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

import desim.scenarios  # noqa: E402
from desim.scenarios import execute as run  # noqa: E402

FILE = ROOT / "scenarios" / "files" / "table-6.1.toml"
#: Table 6.1 of the thesis: near misses and efficiency (%) by traffic density.
THESIS = {20: (0.83, 83.50), 40: (1.10, 81.53), 60: (2.63, 66.84)}


#: Overrides applied to every run (``--set``).
EXTRA: dict[str, Any] = {}


def _one(overrides: dict[str, Any]) -> dict[str, Any]:
    sc = desim.scenarios.load(FILE, {"trace.sample_every": 0.0, **EXTRA, **overrides})
    return run(sc).summary


def table(seeds: int, workers: int, counts: list[int]) -> None:
    """Table 6.1: near misses and efficiency at 20, 40 and 60 crossing UAVs."""
    jobs = [{"traffic.count": n, "avoidance.method": m, "scenario.seed": s, **EXTRA}
            for n in counts for s in range(1, seeds + 1) for m in ("rca2d", "none")]
    with ProcessPoolExecutor(workers, initializer=EXTRA.update, initargs=(EXTRA,)) as ex:
        res = list(ex.map(_one, jobs, chunksize=1))
    if EXTRA:
        print("(with " + ", ".join(f"{k} = {v}" for k, v in EXTRA.items()) + ")\n")
    print(f"Table 6.1: 4 UAVs meeting through crossing traffic, {seeds} seeds "
          "(thesis in brackets)\n")
    print("| traffic | near misses with RCA-2D | near misses without | efficiency % | "
          "rendezvous s (with / without) | arrival spread s (with / without) | "
          "runs not met in 600 s |")
    print("|---|---|---|---|---|---|---|")
    for n in counts:
        t_nm, t_eff = THESIS.get(n, ("", ""))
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


GROUP = ROOT / "scenarios" / "files" / "fig-6.6.toml"


def _group(overrides: dict[str, Any]) -> dict[str, Any]:
    return run(desim.scenarios.load(GROUP, {"trace.sample_every": 0.0, **overrides})).summary


def protocols(seeds: int, workers: int) -> None:
    """Figs. 6.6-6.9: 20 members, average or midrange consensus, global or 300 m radios."""
    cases = {"average, global": {}, "midrange, global": {"rendezvous.protocol": "midrange"},
             "average, 300 m": {"rendezvous.comm_range": 300.0},
             "midrange, 300 m": {"rendezvous.protocol": "midrange",
                                 "rendezvous.comm_range": 300.0},
             "average, global, Algorithm 2.2": {"rendezvous.path": "algorithm_2_2"},
             "average, 300 m, Algorithm 2.2": {"rendezvous.comm_range": 300.0,
                                               "rendezvous.path": "algorithm_2_2"}}
    jobs = [(c, {**o, "scenario.seed": s}) for c, o in cases.items() for s in range(1, seeds + 1)]
    with ProcessPoolExecutor(workers) as ex:
        res = list(ex.map(_group, [o for _, o in jobs], chunksize=1))
    print(f"Figs. 6.6-6.9: 20 members from a 1.5 km square, {seeds} seeds\n")
    print("| case | ETAs within 1 s at (s) | rendezvous s | arrival spread s | wanderers | "
          "not met in 300 s |")
    print("|---|---|---|---|---|---|")
    for c in cases:
        rows = [r for (cc, _), r in zip(jobs, res, strict=True) if cc == c]
        met = [r for r in rows if not math.isnan(r["rendezvous_time_s"])]
        conv = [r["eta_converged_s"] for r in rows if not math.isnan(r["eta_converged_s"])]

        def mean(xs):
            return statistics.mean(xs) if xs else math.nan
        print(f"| {c} | {mean(conv):.1f} ({len(conv)} of {len(rows)}) | "
              f"{mean([r['rendezvous_time_s'] for r in met]):.1f} | "
              f"{mean([r['arrival_spread_s'] for r in met]):.2f} | "
              f"{mean([r['wanderers'] for r in rows]):.1f} | {len(rows) - len(met)} |")


def figure(seed: int, out: Path, count: int = 40) -> None:
    """Fig. 6.13: the members' paths through the traffic with and without avoidance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from desim.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(7, 7))
    for method, style in (("none", "-"), ("rca2d", "--")):
        res = run(desim.scenarios.load(FILE, {"traffic.count": count, "avoidance.method": method,
                                        "scenario.seed": seed, "trace.sample_every": 0.5}))
        st = res.states
        for k, (uav, track) in enumerate(st[st["uav"] <= 4].groupby("uav")):
            ax.plot(track["x"], track["y"], style, color=f"C{k}", lw=1.2,
                    label=f"U{uav} {'with' if method == 'rca2d' else 'without'} avoidance")
        s = res.summary
        print(f"{method}: rendezvous at {s['rendezvous_time_s']:.1f} s, spread "
              f"{s['arrival_spread_s']:.1f} s, near misses {s['near_misses']}, "
              f"conflicts {s['conflicts']}")
    ax.plot(0, 0, "k+", ms=12)
    ax.set_aspect("equal")
    ax.set_xlim(-1000, 1000)
    ax.set_ylim(-1000, 1000)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"4 UAVs meeting through {count} crossing UAVs (seed {seed}); "
                 "solid: without avoidance, dashed: RCA-2D", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, lw=0.3)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
    print(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("study", choices=("table", "protocols", "figure"))
    p.add_argument("--seed", type=int, default=1, help="figure: the seed")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "fig-6.13.png",
                   help="figure: the PNG to write")
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--counts", type=int, nargs="+", default=list(THESIS))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the scenario file (as desim run --set)")
    a = p.parse_args()
    EXTRA.update(desim.scenarios.parse_overrides(a.set))
    if a.study == "protocols":
        protocols(a.seeds, a.workers)
    elif a.study == "figure":
        figure(a.seed, a.out)
    else:
        table(a.seeds, a.workers, a.counts)


if __name__ == "__main__":
    main()
