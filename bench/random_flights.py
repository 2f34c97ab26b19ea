"""Random flights (thesis 2.5): Tables 2.1, 2.3-2.8, Figs. 2.2, 2.4 and 2.12-2.14, scaling.

Usage::

    python bench/random_flights.py table     [--seeds 20] [--workers 2]   # Table 2.1
    python bench/random_flights.py arrival   [--seeds 20] [--workers 2]   # arrival rule
    python bench/random_flights.py pairwise                                # Fig. 2.2
    python bench/random_flights.py fig24     [--out PNG]                  # Fig. 2.4
    python bench/random_flights.py noise     [--seeds 20] [--workers 2] [--delay-resolution 30]
    python bench/random_flights.py three_d   [--seeds 20] [--workers 2]   # Tables 2.5, 2.6
    python bench/random_flights.py entry     [--seeds 20] [--workers 2]   # Table 2.5, laws, entries
    python bench/random_flights.py sign      [--seeds 5] [--file F] [--count N] [--laws M ...]
    python bench/random_flights.py cost      [--seeds 3]                  # Table 2.6, 1 process
    python bench/random_flights.py perturbed [--seeds 10] [--workers 2]   # Table 2.7
    python bench/random_flights.py modified  [--seeds 10] [--workers 2]   # Table 2.8
    python bench/random_flights.py density   [--seeds 20] [--workers 2]   # Figs. 2.12-2.14
    python bench/random_flights.py scaling   [--sizes 20 60 200 1000 5000] [--constant-density]
                                             [--yardstick]

Each prints a Markdown table (the form used in docs/RESULTS.md).
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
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

import desim.scenarios  # noqa: E402
from desim.agents.avoidance import METHODS  # noqa: E402
from desim.agents.geometry.conflict import zem_tgo  # noqa: E402
from desim.scenarios import execute as run  # noqa: E402
from desim.sweeps.aggregate import ci_half_width  # noqa: E402

TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"
MILE = 1609.344

#: Table 2.1 of the thesis: RCA-2D near misses and efficiency (averaged over 20 runs).
THESIS_T21 = {20: (1.35, 99.09), 40: (3.75, 97.64), 60: (12.65, 96.39)}
THESIS_SGT = {20: (1.95, 99.45), 40: (7.05, 97.94), 60: (17.85, 94.38)}


#: Overrides applied to every run of a study (``--arrival-radius``).
EXTRA: dict[str, Any] = {}


def _one(overrides: dict[str, Any]) -> dict[str, Any]:
    overrides = {**EXTRA, **overrides}
    path = overrides.pop("file", TABLE)
    sc = desim.scenarios.load(path, {"trace.sample_every": 0.0, **overrides})
    s = run(sc).summary
    return {k: s[k] for k in ("near_misses", "efficiency", "efficiency_distance", "finished",
                              "wall_time_s", "decision_time_s", "uav_seconds",
                              "decision_time_per_uav_s", "spawned", "near_misses_at_entry",
                              "crowded_entries")}


def _many(jobs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    jobs = [{**EXTRA, **j} for j in jobs]
    if workers <= 1:
        return [_one(j) for j in jobs]
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_one, jobs, chunksize=1))


def _ci(xs: list[float]) -> float:
    """95 % CI half-width of the mean, Student's t (as ``desim results``)."""
    return ci_half_width(xs)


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
    from desim.agents.avoidance.rca2d import RCA2D
    from desim.agents.behaviours.avoidance import Avoidance
    from desim.agents.behaviours.homing import Homing
    from desim.agents.vehicles import Kinematic2D
    from desim.world import World

    V, w = 500 * MILE / 3600, math.radians(5)
    print("Pairwise encounters at 10 mi (Fig. 2.2): minimum separation, mi\n")
    print("| theta1, theta2 (deg) | RCA-2D (Alg. 2.3, dt = 1 s) | pure turn, R of Eq. 2.8 "
          "(dt = 0.01 s) | pure turn, R = Rmin (dt = 0.01 s) |")
    print("|---|---|---|---|")
    for t1, t2 in ((0, 0), (0, 45), (15, 45)):
        world = World(dt=1.0, model=Kinematic2D())
        for uid, p, h in ((1, (0.0, 0, 0), math.radians(t1)),
                          (2, (10 * MILE, 0, 0), math.pi - math.radians(t2))):
            far = np.array(p) + 60 * MILE * np.array([math.cos(h), math.sin(h), 0])
            world.spawn(id=uid, pos=p, heading=h, speed=V, turn_rate_max=w,
                        sensor_range=10 * MILE, dest=far)
        world.add_behaviour(Avoidance(RCA2D(r_des=6 * MILE, lam=0.5)))
        world.add_behaviour(Homing())
        best = [math.inf]

        def hook(wd, t, best=best):
            p = wd.fleet.pos[wd.fleet.live()]
            best[0] = min(best[0], float(np.linalg.norm(p[0] - p[1])))

        world.add_hook(hook)
        world.run(200.0)
        pure = [_pure_turn(t1, t2, lam) for lam in (0.5, 0.0)]
        print(f"| {t1}, {t2} | {best[0] / MILE:.2f} | {pure[0]:.2f} | {pure[1]:.2f} |")


def _pure_turn(t1: float, t2: float, lam: float, dt: float = 0.01) -> float:
    """Least separation, mi, of the pure-turn experiment of 2.2.3 (Figs. 2.2 and 2.4).

    Two UAVs 10 mi apart at 500 mph, U1 heading ``t1`` deg from the line of sight and
    U2 ``t2`` deg (Fig. 2.1), both keep turning for 60 s, each in the sense of
    Step 4 of RCA-2D (against its LOS rate), with the radius of Eq. 2.8 (Rdes 6 mi;
    ``lam = 0`` gives Rmin).
    """
    from desim.agents.geometry.conflict import los_rate_2d

    V, w = 500 * MILE / 3600, math.radians(5)
    r_min = V / w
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
    return m / MILE


PAIR = ROOT / "scenarios" / "files" / "fig-2.4.toml"


def _engagement(t1: float, t2: float, overrides: dict[str, Any]) -> float:
    """Least separation, mi, of ``fig-2.4.toml`` with U1 heading ``t1`` and U2 ``t2`` deg
    (Fig. 2.1), under ``overrides``."""
    import tomllib

    doc = tomllib.loads(PAIR.read_text())
    doc["streams"][0]["heading_deg"] = float(t1)
    doc["streams"][1]["heading_deg"] = 180.0 - float(t2)
    sc = desim.scenarios.load(doc, {"trace.sample_every": 0.0, **overrides})
    return run(sc).summary["min_separation_m"] / MILE


def fig24(out: Path) -> None:
    """Fig. 2.4: least separation of the pairwise engagement against theta2 for five theta1.

    Three curves per theta1: RCA-2D as in Table 2.1 (``fig-2.4.toml``, Algorithm 2.3,
    dt = 1 s); the same file with ``lam = 0``, ``Rdes`` 1000 mi and dt = 0.1 s, so that
    both UAVs turn at Rmin for as long as they close (the tightest-turn experiment, with
    a step short enough for the closed form of Eqs. 2.9-2.14); and the pure turn with the
    radius of Eq. 2.8 (:func:`_pure_turn`, dt = 0.01 s).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from desim.atomic import atomic_path

    theta1 = (-90, -45, 0, 45, 90)
    theta2 = list(range(-90, 91, 5))
    tight = {"avoidance.lam": 0.0, "avoidance.r_des": 1000.0, "scenario.dt": 0.1}
    rows = []
    for t1 in theta1:
        for t2 in theta2:
            rows.append((t1, t2, _engagement(t1, t2, tight), _pure_turn(t1, t2, 0.5),
                         _engagement(t1, t2, {})))
    print("Fig. 2.4: least separation (mi) of a pair 10 mi apart, 500 mph\n")
    print("| theta1 deg | theta2 deg | R = Rmin (Rdes 1000 mi, lam 0, dt 0.1 s) | "
          "pure turn, R of Eq. 2.8 "
          "| RCA-2D (Rdes 6 mi, lam 0.5) |")
    print("|---|---|---|---|---|")
    for t1, t2, a, b, c in rows:
        if t2 % 15 == 0:
            print(f"| {t1} | {t2} | {a:.2f} | {b:.2f} | {c:.2f} |")
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    titles = ("R = Rmin (turn while closing)", "pure turn, R of Eq. 2.8",
              "RCA-2D, Algorithm 2.3 (Rdes 6 mi)")
    for col, (ax, title) in enumerate(zip(axes, titles, strict=True)):
        for k, t1 in enumerate(theta1):
            ys = [r[2 + col] for r in rows if r[0] == t1]
            ax.plot(theta2, ys, "-o", ms=2.5, color=f"C{k}", label=f"theta1 = {t1} deg")
        ax.axhline(5.0, color="k", lw=0.6, ls=":")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("theta2 (deg)")
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("minimum separation (mi)")
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Fig. 2.4: least separation of two UAVs 10 mi apart (500 mph, 5 deg/s); "
                 "dotted: the 5 mi requirement", fontsize=9)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    print(f"\n{out}")


def _window(overrides: dict[str, Any]) -> dict[str, float]:
    """One run, in this process, timed as a whole and over its measurement window.

    The world is built as :func:`desim.scenarios.execute` builds it and run to
    the moment the density is reached, then through the window; the state is
    not sampled and nothing is written.
    """
    sc = desim.scenarios.load(TABLE, {"trace.sample_every": 0.0, **overrides})
    t0 = time.perf_counter()
    built = sc.kind.build(sc)
    world = built.world
    rf = sc.si["random_flights"]
    t_density = (rf["count"] - 1) * rf["spawn_interval"]
    world.run(t_density)
    t1, uav_s = time.perf_counter(), world.uav_seconds
    world.run(built.until)
    t2 = time.perf_counter()
    s = built.summary()
    return {"wall": t2 - t0, "window_wall": t2 - t1, "window_s": built.until - t_density,
            "window_uav_s": world.uav_seconds - uav_s, "uav_s": world.uav_seconds,
            "near_misses": s["near_misses"], "efficiency": s["efficiency"]}


def _yardstick(n: int, seed: int, overrides: dict[str, Any]) -> float:
    """µs per UAV-tick of ``bench/reference_numpy.py`` on the same flights (its whole loop)."""
    sys.path.insert(0, str(ROOT / "bench"))
    import reference_numpy

    p = reference_numpy.load(TABLE, n, seed)
    for key, value in overrides.items():
        name = key.split(".", 1)[1]
        p[name] = value * (MILE if name.startswith("r_") else 1.0)
    t0 = time.perf_counter()
    out = reference_numpy.simulate(p)
    return (time.perf_counter() - t0) / out["uav_ticks"] * 1e6


def scaling(sizes: list[int], seeds: int, constant_density: bool = False,
            yardstick: bool = False) -> None:
    """Cost against fleet size; ``constant_density`` grows the circles as sqrt(n / 200).

    Per size: the whole run's wall time and its cost per UAV-tick, and over the
    measurement window alone (every UAV flying) the cost per UAV-tick and the
    real-time factor (simulated over wall seconds). The growth exponent ``b``
    is the least-squares slope of log(window cost per UAV-tick) on log(n): a
    tick costs as ``n^(1 + b)``. ``yardstick``: also the cost per UAV-tick of
    the plain NumPy loop of ``bench/reference_numpy.py`` on the same flights,
    run right after each run, and the ratio of the two whole-run costs.
    """
    where = ("circles grown as sqrt(n/200): constant density" if constant_density
             else "one sector: r_outer 120 mi, r_inner 100 mi")
    print(f"Scaling (RCA-2D, dt = 1 s, one process, sampling off; {where})\n")
    print("| UAVs | measured s | spawn interval s | wall s per run | step µs per UAV-tick "
          "| window µs per UAV-tick | real-time factor in the window | near misses "
          "| efficiency % |" + (" yardstick µs per UAV-tick | step / yardstick |"
                                 if yardstick else ""))
    print("|---|---|---|---|---|---|---|---|---|" + ("---|---|" if yardstick else ""))
    # untimed: load the compiled kernels, or the first run's time includes it
    _one({"random_flights.count": 20, "random_flights.measure": 60.0})
    costs = []
    for n in sizes:
        measure = 3000.0 if n <= 200 else (600.0 if n <= 1000 else 200.0)
        interval = 5.0 if n <= 200 else 5.0 * 200 / n
        grow = math.sqrt(n / 200) if constant_density and n > 200 else 1.0
        case = {"random_flights.measure": measure, "random_flights.spawn_interval": interval,
                "random_flights.r_outer": 120.0 * grow, "random_flights.r_inner": 100.0 * grow}
        rows, plain = [], []
        for s in range(1, seeds + 1):
            rows.append(_window({"random_flights.count": n, "scenario.seed": s, **case}))
            if yardstick:
                plain.append(_yardstick(n, s, case))
        wall = statistics.mean(r["wall"] for r in rows)
        step = statistics.mean(r["wall"] / r["uav_s"] for r in rows) * 1e6
        window = statistics.mean(r["window_wall"] / r["window_uav_s"] for r in rows) * 1e6
        rtf = statistics.mean(r["window_s"] / r["window_wall"] for r in rows)
        costs.append(window)
        print(f"| {n} | {measure:.0f} | {interval:.3g} | {wall:.2f} | {step:.2f} | "
              f"{window:.2f} | {rtf:.1f} | "
              f"{statistics.mean(r['near_misses'] for r in rows):.1f} | "
              f"{statistics.mean(r['efficiency'] for r in rows):.2f} |"
              + (f" {statistics.mean(plain):.2f} | {step / statistics.mean(plain):.2f} |"
                 if yardstick else ""))
    if len(sizes) > 1:
        b = float(np.polyfit(np.log(sizes), np.log(costs), 1)[0])
        print(f"\ngrowth: window cost per UAV-tick ~ n^{b:.3f}, per tick ~ n^{1 + b:.3f} "
              f"({sizes[0]} to {sizes[-1]} UAVs)")


def _cells(jobs: list[dict[str, Any]], res: list[dict[str, Any]], key: tuple[str, ...]):
    """Group results by the values of ``key`` in their job, in first-seen order."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for j, r in zip(jobs, res, strict=True):
        groups.setdefault(tuple(j.get(k) for k in key), []).append(r)
    return groups


def _mean(rows: list[dict[str, Any]], k: str) -> float:
    return statistics.mean(r[k] for r in rows)


#: Tables 2.3 (position noise, mi) and 2.4 (heading noise, deg): thesis NM and efficiency.
THESIS_T23 = {0.0: (1.95, 1.35, 99.45, 99.09), 0.1: (8.65, 1.35, 99.58, 98.99),
              0.2: (12.50, 1.55, 99.79, 99.08), 0.3: (14.10, 1.95, 99.44, 99.02)}
THESIS_T24 = {0.0: (1.95, 1.35, 99.45, 99.09), 5.0: (10.40, 1.80, 99.92, 99.01),
              10.0: (13.30, 1.85, 99.96, 99.08), 15.0: (14.60, 2.25, 99.99, 99.06)}


def noise(seeds: int, workers: int, delay_resolution: float = 30.0) -> None:
    """Tables 2.3 and 2.4: 20 aircraft with noisy sensing, SGT and RCA-2D.

    SGT compares delays rounded to ``delay_resolution`` seconds (docs/SGT.md); 30 s
    is the value with which its noise-free runs give Table 2.1's SGT column, so the
    noise tables use it too.
    """
    for key, thesis, unit in (("sensing.sigma_pos", THESIS_T23, "mi"),
                              ("sensing.sigma_heading_deg", THESIS_T24, "deg")):
        jobs = [{key: sig, "avoidance.method": m, "scenario.seed": s,
                 **({"avoidance.delay_resolution": delay_resolution} if m == "sgt" else {})}
                for sig in thesis for m in ("sgt", "rca2d") for s in range(1, seeds + 1)]
        cells = _cells(jobs, _many(jobs, workers), (key, "avoidance.method"))
        table_no = "2.3" if unit == "mi" else "2.4"
        print(f"\nTable {table_no}: noise on sensed {'position' if unit == 'mi' else 'heading'}, "
              f"20 aircraft, {seeds} seeds, SGT delay resolution {delay_resolution:g} s "
              f"(thesis in brackets)\n")
        print(f"| sigma ({unit}) | NM SGT | NM RCA-2D | eff. SGT % | eff. RCA-2D % |")
        print("|---|---|---|---|---|")
        for sig, (t_nm_s, t_nm_r, t_e_s, t_e_r) in thesis.items():
            sg, rc = cells[(sig, "sgt")], cells[(sig, "rca2d")]
            print(f"| {sig:g} | {_mean(sg, 'near_misses'):.2f} ({t_nm_s}) | "
                  f"{_mean(rc, 'near_misses'):.2f} ({t_nm_r}) | "
                  f"{_mean(sg, 'efficiency'):.2f} ({t_e_s}) | "
                  f"{_mean(rc, 'efficiency'):.2f} ({t_e_r}) |")


#: Tables 2.5 / 2.6: NM, efficiency and decision time (s) of RCA-2D and RCA-3D-O.
THESIS_T25 = {20: (1.35, 0.3, 99.09, 99.35, 33, 32), 40: (3.75, 1.0, 97.64, 98.06, 100, 103),
              60: (12.65, 2.6, 96.39, 96.82, 206, 226)}


def three_d(seeds: int, workers: int) -> None:
    """Tables 2.5 and 2.6: planar random flights, RCA-2D against RCA-3D-O."""
    jobs = [{"random_flights.count": n, "avoidance.method": m, "scenario.seed": s}
            for n in THESIS_T25 for m in ("rca2d", "rca3d_o") for s in range(1, seeds + 1)]
    cells = _cells(jobs, _many(jobs, workers), ("random_flights.count", "avoidance.method"))
    print(f"Tables 2.5 and 2.6: random flights, {seeds} seeds (thesis in brackets)\n")
    print("| aircraft | NM RCA-2D | NM RCA-3D-O | eff. RCA-2D % | eff. RCA-3D-O % | "
          "decision s RCA-2D | decision s RCA-3D-O | 3D-O / 2D cost |")
    print("|---|---|---|---|---|---|---|---|")
    for n, (a, b, c, d, e, f) in THESIS_T25.items():
        r2, r3 = cells[(n, "rca2d")], cells[(n, "rca3d_o")]
        t2, t3 = _mean(r2, "decision_time_s"), _mean(r3, "decision_time_s")
        print(f"| {n} | {_mean(r2, 'near_misses'):.2f} ({a}) | {_mean(r3, 'near_misses'):.2f} "
              f"({b}) | {_mean(r2, 'efficiency'):.2f} ({c}) | {_mean(r3, 'efficiency'):.2f} "
              f"({d}) | {t2:.3f} ({e}) | {t3:.3f} ({f}) | {t3 / t2:.2f} |")


#: The laws of the Table 2.5 studies: RCA-2D, RCA-3D-O as printed, and two experiments on
#: RCA-3D-O's sign test (not the thesis' rule; agents/avoidance/rca3d.py).
LAWS_T25 = (("rca2d", "RCA-2D"), ("rca3d_o", "RCA-3D-O"), ("rca3d_o_split", "tie split"),
            ("rca3d_o_miss", "miss sign"))


def entry(seeds: int, workers: int) -> None:
    """Table 2.5 for every law of ``LAWS_T25``, with entries independent and kept clear.

    With independent entries (the thesis' test case) a UAV can enter within
    sensor range of another; ``random_flights.spawn_clearance`` of one sensor
    range (10 mi) redraws such entries, so that every near miss left is one the
    law let happen on the way. Near misses are given with their 95 % CI and, in
    parentheses, the part of pairs that met at an entry.
    """
    clear = (0.0, 10.0)
    jobs = [{"random_flights.count": n, "avoidance.method": m,
             "random_flights.spawn_clearance": c, "scenario.seed": s}
            for n in THESIS_T25 for c in clear for m, _ in LAWS_T25
            for s in range(1, seeds + 1)]
    cells = _cells(jobs, _many(jobs, workers),
                   ("random_flights.count", "random_flights.spawn_clearance", "avoidance.method"))
    print(f"Table 2.5: planar random flights, {seeds} seeds; near misses ± 95 % CI (in "
          "parentheses those of pairs that met at an entry: the younger UAV entered within "
          "10 mi of the other), efficiency %; thesis in square brackets\n")
    names = [label for _, label in LAWS_T25]
    print("| aircraft | entries | " + " | ".join(f"NM {x}" for x in names) + " | "
          + " | ".join(f"eff. {x}" for x in names) + " | crowded entries |")
    print("|---|---|" + "---|" * (2 * len(names) + 1))
    for n, (t2, t3, e2, e3, _e, _f) in THESIS_T25.items():
        thesis_nm = {"rca2d": t2, "rca3d_o": t3}
        thesis_eff = {"rca2d": e2, "rca3d_o": e3}
        for cl in clear:
            nm, eff, crowded = [], [], 0
            for m, _ in LAWS_T25:
                r = cells[(n, cl, m)]
                crowded += sum(y["crowded_entries"] for y in r)
                tn = f" [{thesis_nm[m]}]" if m in thesis_nm else ""
                te = f" [{thesis_eff[m]}]" if m in thesis_eff else ""
                nm.append(f"{_mean(r, 'near_misses'):.2f} ± "
                          f"{_ci([y['near_misses'] for y in r]):.2f} "
                          f"({_mean(r, 'near_misses_at_entry'):.2f}){tn}")
                eff.append(f"{_mean(r, 'efficiency'):.2f}{te}")
            label = "independent" if cl == 0 else f"clear by {cl:g} mi"
            print(f"| {n} | {label} | " + " | ".join(nm) + " | " + " | ".join(eff)
                  + f" | {crowded} |")


class _Audit:
    """A law that records, for each command it gives, whether one step of it opens the miss.

    For every active UAV the 3-D zero-effort miss against its chosen threat is
    computed before and after turning its velocity through one step of the
    command (as the point-mass models do: the part normal to ``v``, capped at
    ``V^2 / R_min``), the threat flying straight. ``against`` counts the
    commands whose first-order effect closes the miss (``a . m_i < 0``).
    """

    def __init__(self, law: Any) -> None:
        self.law, self.name = law, law.name
        self.commands = self.shrink = self.against = 0
        self.opened = 0.0  # m, the change of the miss summed over the commands

    def decide(self, own: Any, sensed: Any, dt: float) -> Any:
        res = self.law.decide(own, sensed, dt)
        rows = np.flatnonzero(res.active)
        if rows.size == 0:
            return res
        j = res.partner[rows]
        v, V = own.vel[rows], own.speed[rows]
        u = v / V[:, None]
        a = res.accel[rows] - (res.accel[rows] * u).sum(axis=1)[:, None] * u
        size = np.linalg.norm(a, axis=1)
        ang = np.minimum(size, V * V / own.r_min[rows]) * dt / V
        n = a / np.where(size > 0, size, 1.0)[:, None]
        v_new = (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * n) * V[:, None]
        dp = own.pos[rows] - own.pos[j]
        before, tgo = zem_tgo(dp, v - own.vel[j])
        m = dp + (v - own.vel[j]) * tgo[:, None]  # i relative to j at closest approach
        am = (a * m).sum(axis=1)
        self.against += int(np.count_nonzero(am < -1e-9 * size * np.linalg.norm(m, axis=1)))
        after, _ = zem_tgo(dp, v_new - own.vel[j])
        self.commands += rows.size
        self.shrink += int(np.count_nonzero(after < before - 1e-6))
        self.opened += float((after - before).sum())
        return res


def sign(seeds: int, n: int = 60, path: Path = TABLE,
         laws: tuple[str, ...] = ("rca2d", "rca3d_o", "rca3d_o_miss")) -> None:
    """How often one step of a law's command shrinks the predicted miss it is avoiding.

    Runs in this process (the laws are wrapped by :class:`_Audit`): the random
    flights of ``path`` (default Table 2.1's) with ``n`` aircraft, independent
    entries, ``seeds`` seeds per law of ``laws``.
    """
    print(f"Commands that shrink the predicted miss: {path.name}, {n} aircraft, "
          f"{seeds} seeds\n")
    print("| law | avoiding UAV-steps | against the miss to first order % | one step shrinks "
          "the miss | share % | mean change of the miss per step, m | near misses |")
    print("|---|---|---|---|---|---|---|")
    for m in laws:
        cls = METHODS[m]
        audits: list[_Audit] = []

        class Audited(cls):  # type: ignore[misc, valid-type]
            # the law's declared properties (params, three_d, ...) are inherited;
            # building one gives the wrapped law
            def __new__(klass, cls: Any = cls, audits: list[_Audit] = audits,
                        **params: Any) -> Any:
                audits.append(_Audit(cls(**params)))
                return audits[-1]

        METHODS.register(m, Audited)
        try:
            nm = [_one({"file": path, "random_flights.count": n, "avoidance.method": m,
                        "scenario.seed": s})["near_misses"] for s in range(1, seeds + 1)]
        finally:
            METHODS.register(m, cls)
        c, k = sum(x.commands for x in audits), sum(x.shrink for x in audits)
        opened = sum(x.opened for x in audits) / c
        against = 100 * sum(x.against for x in audits) / c
        print(f"| {m} | {c} | {against:.2f} | {k} | {100 * k / c:.2f} | {opened:+.1f} | "
              f"{statistics.mean(nm):.2f} |")


def cost(seeds: int) -> None:
    """Table 2.6: decision time of the 3-D laws against RCA-2D, one process, in turn."""
    methods = ("rca2d", "rca3d_o", "rca3d_i", "rca3d_o_miss", "rca3d_i_miss")
    for m in methods:  # untimed: load the compiled kernels before the first timed run
        _one({"random_flights.count": 20, "random_flights.measure": 60.0, "avoidance.method": m})
    jobs = [{"random_flights.count": n, "avoidance.method": m, "scenario.seed": s}
            for n in THESIS_T25 for s in range(1, seeds + 1) for m in methods]
    cells = _cells(jobs, _many(jobs, 1), ("random_flights.count", "avoidance.method"))
    print(f"Table 2.6: decision time per UAV and simulated second, {seeds} seeds, one "
          "process (the laws of a seed run one after another, after an untimed warm-up)\n")
    print("| aircraft | " + " | ".join(f"{m} us" for m in methods) + " | "
          + " | ".join(f"{m} / rca2d" for m in methods[1:]) + " |")
    print("|---|" + "---|" * (2 * len(methods) - 1))
    for n in THESIS_T25:
        t = [1e6 * _mean(cells[(n, m)], "decision_time_per_uav_s") for m in methods]
        print(f"| {n} | " + " | ".join(f"{x:.2f}" for x in t) + " | "
              + " | ".join(f"{x / t[0]:.2f}" for x in t[1:]) + " |")


def _two_laws(files: dict[str, tuple], seeds: int, workers: int, title: str) -> None:
    """RCA-3D-I against RCA-3D-O, and both with the sign by the miss, on ``files``."""
    laws = ("rca3d_i", "rca3d_o", "rca3d_i_miss", "rca3d_o_miss")
    jobs = [{"file": path, "avoidance.method": m, "scenario.seed": s}
            for path in files for m in laws for s in range(1, seeds + 1)]
    cells = _cells(jobs, _many(jobs, workers), ("file", "avoidance.method"))
    print(f"{title}, {seeds} seeds (thesis in square brackets; in parentheses, the near "
          "misses of pairs that met at an entry)\n")
    print("| case | NM RCA-3D-I | NM RCA-3D-O | NM RCA-3D-I, miss sign | NM RCA-3D-O, miss sign "
          "| eff. RCA-3D-I % | eff. RCA-3D-O % | eff. RCA-3D-I, miss sign % | "
          "eff. RCA-3D-O, miss sign % |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path, (case, *thesis) in files.items():
        r = [cells[(path, m)] for m in laws]
        tn, te = [*thesis[:2], None, None], [*thesis[2:], None, None]
        nm = [f"{_mean(x, 'near_misses'):.2f} ({_mean(x, 'near_misses_at_entry'):.2f})"
              + (f" [{t}]" if t is not None else "") for x, t in zip(r, tn, strict=True)]
        eff = [f"{_mean(x, 'efficiency'):.2f}" + (f" [{t}]" if t is not None else "")
               for x, t in zip(r, te, strict=True)]
        print(f"| {case} | " + " | ".join(nm) + " | " + " | ".join(eff) + " |")


FILES = ROOT / "scenarios" / "files"


def perturbed(seeds: int, workers: int) -> None:
    """Table 2.7: perturbed random flights, 80 UAVs."""
    _two_laws({str(FILES / "table-2.7-perturbed.toml"): ("perturbed", 6.3, 6.5, 95.98, 96.31)},
              seeds, workers, "Table 2.7: perturbed random flights, 80 aircraft")


def modified(seeds: int, workers: int) -> None:
    """Table 2.8: modified random flights, cases 1-3, 80 UAVs."""
    _two_laws({str(FILES / "table-2.8-case1.toml"): (1, 2.6, 2.4, 98.62, 98.84),
               str(FILES / "table-2.8-case2.toml"): (2, 8.3, 4.6, 97.30, 96.96),
               str(FILES / "table-2.8-case3.toml"): (3, 11.8, 6.1, 96.17, 96.17)},
              seeds, workers, "Table 2.8: modified random flights, 80 aircraft")


def density(seeds: int, workers: int) -> None:
    """Figs. 2.12-2.14: near misses, efficiency and decision time from 20 to 200 UAVs."""
    sizes = list(range(20, 201, 20))
    jobs = [{"random_flights.count": n, "scenario.seed": s}
            for n in sizes for s in range(1, seeds + 1)]
    cells = _cells(jobs, _many(jobs, workers), ("random_flights.count",))
    print(f"Figs. 2.12-2.14: RCA-2D random flights, {seeds} seeds per size\n")
    print("| UAVs | near misses | efficiency % | decision s per run | "
          "decision ms per UAV per s |")
    print("|---|---|---|---|---|")
    for n in sizes:
        r = cells[(n,)]
        print(f"| {n} | {_mean(r, 'near_misses'):.2f} | {_mean(r, 'efficiency'):.2f} | "
              f"{_mean(r, 'decision_time_s'):.3f} | "
              f"{_mean(r, 'decision_time_per_uav_s') * 1e3:.4f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("study", choices=("table", "arrival", "pairwise", "fig24", "noise", "three_d",
                                      "entry", "sign", "cost", "perturbed", "modified", "density",
                                      "scaling"))
    p.add_argument("--seeds", type=int, default=None)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--sizes", type=int, nargs="+", default=[20, 60, 200, 1000, 5000])
    p.add_argument("--constant-density", action="store_true",
                   help="scaling: grow the circles with the fleet (constant density)")
    p.add_argument("--yardstick", action="store_true",
                   help="scaling: also time bench/reference_numpy.py on the same flights")
    p.add_argument("--file", type=Path, default=None,
                   help="sign: the random-flights scenario (default table-2.1.toml)")
    p.add_argument("--count", type=int, default=60, help="sign: aircraft (default 60)")
    p.add_argument("--laws", nargs="+", default=["rca2d", "rca3d_o", "rca3d_o_miss"],
                   help="sign: the avoidance methods to audit")
    p.add_argument("--delay-resolution", type=float, default=30.0,
                   help="noise: SGT's delay resolution in s (default 30, Table 2.1's match)")
    p.add_argument("--out", type=Path, default=None,
                   help="fig24: the PNG to write (default docs/figures/fig-2.4.png)")
    p.add_argument("--arrival-radius", type=float, default=None,
                   help="arrival radius in miles for every run (default: one step of travel)")
    a = p.parse_args()
    if a.study == "table":
        table(a.seeds or 20, a.workers, a.arrival_radius)
        return
    if a.arrival_radius is not None:
        EXTRA["random_flights.arrival_radius"] = a.arrival_radius
        print(f"(arrival radius {a.arrival_radius:g} mi)\n")
    if a.study == "arrival":
        arrival(a.seeds or 20, a.workers)
    elif a.study == "pairwise":
        pairwise()
    elif a.study == "fig24":
        fig24(a.out or ROOT / "docs" / "figures" / "fig-2.4.png")
    elif a.study == "cost":
        cost(a.seeds or 3)
    elif a.study == "sign":
        sign(a.seeds or 5, n=a.count, path=a.file or TABLE, laws=tuple(a.laws))
    elif a.study == "noise":
        noise(a.seeds or 20, a.workers, a.delay_resolution)
    elif a.study in ("three_d", "entry", "density"):
        globals()[a.study](a.seeds or 20, a.workers)
    elif a.study in ("perturbed", "modified"):
        globals()[a.study](a.seeds or 10, a.workers)
    else:
        scaling(a.sizes, a.seeds or 1, a.constant_density, a.yardstick)


if __name__ == "__main__":
    main()
