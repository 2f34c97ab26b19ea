"""The 6-DoF flying wing (thesis Ch. 3): autopilot responses, the random-flight tables, cost.

Usage::

    python bench/flying_wing.py responses [--out docs/figures]     # Figs. 3.5, 3.6, 3.13, 3.14
    python bench/flying_wing.py tables    [--seeds 10] [--workers 2] [--only 3.5 ...]
                                          [--clearance 200] [--models flying_wing]
                                          [--set random_flights.arrival=horizontal]
                                                                   # Tables 3.4-3.7, 3.9
    python bench/flying_wing.py arrival   [--seeds 10] [--workers 2]  # arrival-radius sensitivity
    python bench/flying_wing.py misses    [--seeds 3] [--count 20] [--file table-3.6.toml]
                                          [--set uav.model=auto]   # where a 3-D table loses
    python bench/flying_wing.py homing    [--samples 300] [--tolerance 5]  # homing vs shortest
    python bench/flying_wing.py cost      [--sizes 20 60 200]      # integration cost

``tables`` runs every cell with the flying wing (``uav.model = "flying_wing"``,
as the scenario files set it) and again with the kinematic model of Ch. 2
(``uav.model = "auto"``) on the same seeds, so the effect of the vehicle can be
told from that of the geometry (``--models flying_wing`` runs the flying wing
only); ``--set SECTION.KEY=VALUE`` overrides a scenario value in every run of
the study. Each study prints Markdown (the form of
docs/RESULTS.md).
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
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flight import fly  # noqa: E402
from random_flights import _ci, _many  # noqa: E402

import desim.scenarios  # noqa: E402
from desim.atomic import atomic_path  # noqa: E402
from desim.scenarios import execute as run  # noqa: E402

FILES = ROOT / "scenarios" / "files"
d = math.radians

#: The thesis' tables: {table: (file, counts, methods, {(count, method): (NM, eff %)})}.
THESIS: dict[str, tuple[str, tuple, tuple, dict]] = {
    "3.4": ("table-3.4.toml", (20, 40, 60, 80), ("none", "rca2d"),
            {(20, "none"): (2.3, 100), (40, "none"): (8.1, 100), (60, "none"): (22.4, 100),
             (80, "none"): (36.9, 100), (20, "rca2d"): (0, 99.999), (40, "rca2d"): (0, 99.994),
             (60, "rca2d"): (0, 99.979), (80, "rca2d"): (0, 99.981)}),
    "3.5": ("table-3.5.toml", (20, 40, 60), ("none", "rca2d"),
            {(20, "none"): (218.1, 100), (40, "none"): (899.1, 100), (60, "none"): (2027.9, 100),
             (20, "rca2d"): (0.1, 96.15), (40, "rca2d"): (1.6, 89.17),
             (60, "rca2d"): (1.4, 89.11)}),
    "3.6": ("table-3.6.toml", (20, 40, 60), ("rca3d_o",),
            {(20, "rca3d_o"): (0.4, 99.92), (40, "rca3d_o"): (1.2, 99.86),
             (60, "rca3d_o"): (2.7, 99.79)}),
    "3.7 case 1": ("table-3.7-case1.toml", (40,), ("rca3d_o",), {(40, "rca3d_o"): (0.7, 99.75)}),
    "3.7 case 2": ("table-3.7-case2.toml", (40,), ("rca3d_o",), {(40, "rca3d_o"): (0.7, 99.64)}),
    "3.9": ("table-3.9.toml", (20, 40, 60), ("rca3d_o",),
            {(20, "rca3d_o"): (0.6, 99.90), (40, "rca3d_o"): (1.5, 99.82),
             (60, "rca3d_o"): (2.3, 99.75)}),
}


# -- responses (3.3.4, 3.5.4) --------------------------------------------------------
def _pulses(t: float, levels: list[tuple[float, float]]) -> float:
    """Piecewise-constant signal: ``levels`` of (end time, value), 0 after the last."""
    for end, value in levels:
        if t < end:
            return value
    return 0.0


def responses(out: Path) -> None:
    """Figs. 3.5, 3.6, 3.13, 3.14: the autopilots under bank, pitch-rate and turn-rate demands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    deg = np.degrees

    # Fig. 3.5: 3-2-1-1 bank command of +-15 deg
    b3211 = [(3, d(15)), (5, -d(15)), (6, d(15)), (7, -d(15))]
    r = fly("planar", lambda t: (_pulses(t, b3211), 0.0), 12.0, altitude=1725.0)
    cmd = np.array([_pulses(t, b3211) for t in r["t"]])
    panels = [("phi (deg)", deg(r["phi"]), deg(cmd)), ("h (m)", r["h"], None),
              ("V (m/s)", r["V"], None), ("delta_T", r["throttle"], None),
              ("delta_e (deg)", deg(r["elevator"]), None),
              ("delta_a (deg)", deg(r["aileron"]), None)]
    _panels(plt, r["t"], panels, out / "fig-3.5.png", "Fig. 3.5: 3-2-1-1 bank command, planar "
            "autopilot (dashed: command)")
    print("Fig. 3.5 (3-2-1-1 bank command, +-15 deg):")
    print(f"- altitude within {np.abs(r['h'] - 1725).max():.2f} m, airspeed within "
          f"{np.abs(r['V'] - 12).max():.3f} m/s; elevator {deg(r['elevator']).min():.1f} to "
          f"{deg(r['elevator']).max():.1f} deg, aileron {deg(r['aileron']).min():.1f} to "
          f"{deg(r['aileron']).max():.1f} deg, throttle {r['throttle'].min():.3f} to "
          f"{r['throttle'].max():.3f}")
    held = (r["t"] > 1.5) & (r["t"] < 3.0)
    print(f"- bank over 1.5-3 s: {deg(r['phi'][held]).min():.2f} to "
          f"{deg(r['phi'][held]).max():.2f} deg")

    # Fig. 3.6: steady turn rate per bank, and the transient at 10 deg
    banks = np.arange(0.0, 20.5, 2.5)
    rates = [math.degrees(fly("planar", lambda t, b=b: (d(b), 0.0), 30.0)["turn_rate"][-1])
             for b in banks]
    slope = float(np.polyfit(banks, rates, 1)[0])
    tr = fly("planar", lambda t: (d(10.0), 0.0), 5.0)
    rate = deg(tr["turn_rate"])
    final = rates[int(np.flatnonzero(banks == 10.0)[0])]  # the steady rate at 30 s
    outside = np.flatnonzero(np.abs(rate - final) > 0.05 * abs(final))
    settle = tr["t"][outside[-1] + 1] if outside.size else 0.0
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(banks, rates, "o-")
    ax[0].plot(banks, 0.75 * banks, "k--", lw=0.8, label="Eq. 3.14: 0.75 phi")
    ax[0].set_xlabel("phi (deg)")
    ax[0].set_ylabel("d/dt psi (deg/s)")
    ax[0].legend(fontsize=8)
    ax[1].plot(tr["t"], rate)
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("d/dt psi (deg/s)")
    for a in ax:
        a.grid(True, lw=0.3)
    fig.suptitle("Fig. 3.6: steady turn rate per bank angle (a), transient at 10 deg (b)",
                 fontsize=10)
    _save(plt, fig, out / "fig-3.6.png")
    print("\nFig. 3.6: steady turn rate per bank angle (deg/s at 0, 2.5, ... 20 deg):")
    print(f"- {', '.join(f'{x:.2f}' for x in rates)}; least-squares slope {slope:.3f} "
          "(thesis 0.75)")
    print(f"- at 10 deg: {final:.2f} deg/s steady, within 5 % of it from {settle:.2f} s on "
          "(thesis: settling "
          f"about 2 s); first peak {rate.max():.2f} deg/s")

    # Figs. 3.13, 3.14: pitch-rate and turn-rate doublets of +-10 deg/s for 5 s each
    doublet = [(1, 0.0), (6, d(10)), (11, -d(10))]
    for name, idx in (("fig-3.13", 0), ("fig-3.14", 1)):
        def cmd2(t, idx=idx):
            c = _pulses(t, doublet)
            return (c, 0.0) if idx == 0 else (0.0, c)
        r = fly("spatial", cmd2, 16.0, altitude=1725.0)
        demand = deg(np.array([_pulses(t, doublet) for t in r["t"]]))
        achieved = deg(np.gradient(r["gamma"] if idx == 0 else np.unwrap(r["chi"]), r["t"]))
        panels = [("d/dt gamma (deg/s)" if idx == 0 else "d/dt chi (deg/s)", achieved, demand),
                  ("delta_e (deg)", deg(r["elevator"]), None),
                  ("chi (deg)" if idx == 0 else "gamma (deg)",
                   deg(r["chi"] if idx == 0 else r["gamma"]), None),
                  ("delta_a (deg)", deg(r["aileron"]), None), ("V (m/s)", r["V"], None),
                  ("delta_T", r["throttle"], None)]
        what = "pitch-rate" if idx == 0 else "turn-rate"
        _panels(plt, r["t"], panels, out / f"{name}.png",
                f"Fig. {name[4:]}: {what} doublet, spatial autopilot (dashed: demand)")
        on = (r["t"] > 2.5) & (r["t"] < 6.0)
        angle = deg(r["gamma"] if idx == 0 else r["chi"])
        print(f"\nFig. {name[4:]} ({what} doublet, +-10 deg/s for 5 s each):")
        print(f"- achieved rate over 2.5-6 s: {achieved[on].mean():.2f} deg/s "
              f"(min {achieved[on].min():.2f}, max {achieved[on].max():.2f}); angle at 6 s "
              f"{angle[np.searchsorted(r['t'], 6.0)]:.1f} deg, at 16 s {angle[-1]:.2f} deg")
        print(f"- airspeed {r['V'].min():.2f} to {r['V'].max():.2f} m/s, throttle "
              f"{r['throttle'].min():.2f} to {r['throttle'].max():.2f}, elevator "
              f"{deg(r['elevator']).min():.1f} to {deg(r['elevator']).max():.1f} deg")
    print(f"\nFigures in {out}")


def _panels(plt, t, panels, path: Path, title: str) -> None:
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for ax, (label, y, ref) in zip(axes.T.ravel(), panels, strict=True):
        ax.plot(t, y)
        if ref is not None:
            ax.plot(t, ref, "k--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    _save(plt, fig, path)


def _save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


# -- the random-flight tables (3.4.2, 3.6) ---------------------------------------------
def tables(seeds: int, workers: int, only: list[str] | None, clearance: float = 0.0,
           models: tuple[str, ...] = ("flying_wing", "auto"),
           overrides: dict[str, object] | None = None) -> None:
    """Tables 3.4-3.7 and 3.9 with the flying wing, and the kinematic model on the same seeds.

    ``clearance`` > 0 redraws entries closer than that (m) to the traffic;
    ``models`` are the ``uav.model`` values run; ``overrides`` are scenario
    values set in every run.
    """
    chosen = {k: v for k, v in THESIS.items() if not only or k.split()[0] in only or k in only}
    jobs = []
    for name, (file, counts, methods, _) in chosen.items():
        for n in counts:
            for m in methods:
                for model in models:
                    if m == "none" and model == "auto":
                        continue  # without avoidance both models fly the same straight lines
                    jobs += [{"file": str(FILES / file), **(overrides or {}),
                              "random_flights.count": n,
                              "avoidance.method": m, "uav.model": model, "scenario.seed": s,
                              "random_flights.spawn_clearance": clearance,
                              "_table": name} for s in range(1, seeds + 1)]
    t0 = time.perf_counter()
    res = _many([{k: v for k, v in j.items() if k != "_table"} for j in jobs], workers)
    entries = (f"entries clear of the traffic by {clearance:g} m"
               f" ({sum(r['crowded_entries'] for r in res)} could not be placed)"
               if clearance > 0 else "entries independent of the traffic")
    setting = "".join(f", {k} = {v}" for k, v in (overrides or {}).items())
    print(f"Tables 3.4-3.7, 3.9: {seeds} seeds per cell, {entries}{setting}, {len(jobs)} runs, "
          f"{time.perf_counter() - t0:.0f} s wall, {workers} workers. Near misses ± 95% CI, "
          "in parentheses those of pairs that met at an entry; thesis in square brackets.\n")
    print("| table | UAVs | method | near misses, flying wing | efficiency %, flying wing | "
          "near misses, kinematic | efficiency %, kinematic | arrivals per run |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (_, counts, methods, thesis) in chosen.items():
        for n in counts:
            for m in methods:
                def cell(model, n=n, m=m, name=name):
                    return [r for j, r in zip(jobs, res, strict=True)
                            if j["_table"] == name and j["random_flights.count"] == n
                            and j["avoidance.method"] == m and j["uav.model"] == model]
                fw, km = cell("flying_wing"), cell("auto")
                if not (fw or km):
                    continue
                tn, te = thesis[(n, m)]
                fw_nm = fw_ef = ""
                if fw:
                    nm = [r["near_misses"] for r in fw]
                    ef = [r["efficiency"] for r in fw]
                    entry = statistics.mean(r["near_misses_at_entry"] for r in fw)
                    fw_nm = f"{statistics.mean(nm):.2f} ± {_ci(nm):.2f} ({entry:.2f}) [{tn}]"
                    fw_ef = f"{statistics.mean(ef):.2f} ± {_ci(ef):.2f} [{te}]"
                k_nm = (f"{statistics.mean(r['near_misses'] for r in km):.2f} "
                        f"({statistics.mean(r['near_misses_at_entry'] for r in km):.2f})"
                        if km else "")
                k_ef = f"{statistics.mean(r['efficiency'] for r in km):.2f}" if km else ""
                print(f"| {name} | {n} | {m} | {fw_nm} | {fw_ef} | {k_nm} | {k_ef} | "
                      f"{statistics.mean(r['finished'] for r in fw or km):.0f} |")


def _destinations(spawns, r_inner: float, h: float) -> dict[int, np.ndarray]:
    """Destinations of the spawned UAVs, from their entry point and heading (m).

    A UAV enters heading at its destination, a point of the inner circle: of
    the two points where the entry ray meets that circle, the one whose
    distance matches the traced ideal time (within one step) is taken.
    """
    out = {}
    for row in spawns.itertuples():
        s = np.array([row.x, row.y])
        u = np.array([math.cos(row.heading), math.sin(row.heading)])
        b = float(s @ u)
        disc = b * b - (float(s @ s) - r_inner**2)
        ts = [t for t in (-b - math.sqrt(max(disc, 0.0)), -b + math.sqrt(max(disc, 0.0)))
              if t > 0]
        d_ideal = row.ideal_distance
        t = min(ts, key=lambda t: abs(math.hypot(t, h) - d_ideal))
        out[row.uav] = np.array([*(s + t * u), h])
    return out


def misses(seeds: int, count: int, file: str, overrides: dict[str, object]) -> None:
    """Where the efficiency of a 3-D random-flight table is lost, flight by flight.

    For every flight that arrived in the window: its share of the lost
    efficiency, its first closest approach to the destination (within its
    ideal time + 15 s), the offsets from the destination there, and whether a
    conflict (an avoidance start) came in the 10 s before it. From the state
    samples at 1 s.
    """
    from desim.trace import decode_data

    rows = []
    t0 = time.perf_counter()
    for seed in range(1, seeds + 1):
        sc = desim.scenarios.load(FILES / file, {"random_flights.count": count,
                                                 "scenario.seed": seed,
                                                 "trace.sample_every": 1.0, **overrides})
        res = run(sc)
        s, tr, st = res.summary, res.to_pandas(), res.states
        rf = sc.si["random_flights"]
        arrive = decode_data(tr[tr["kind"] == "arrive"])
        arrive = arrive[(arrive["t"] >= s["t_density_s"])
                        & (arrive["t"] <= s["t_density_s"] + s["measured_s"])]
        sp = decode_data(tr[tr["kind"] == "spawn"]).rename(
            columns={"data.x": "x", "data.y": "y", "data.heading": "heading"})
        sp = sp.set_index("uav")
        ideal_of = dict(zip(arrive["uav"], arrive["data.ideal_time"], strict=True))
        sp = sp.loc[sp.index.isin(arrive["uav"])]
        sp["ideal_distance"] = [ideal_of[u] * sp.at[u, "data.speed"] + s["arrival_radius_m"]
                                for u in sp.index]
        dests = _destinations(sp.reset_index(), rf["r_inner"], rf["h"])
        conf = tr[tr["kind"] == "conflict"]
        by_uav = dict(tuple(st.groupby("uav")))
        for u, ideal, actual in zip(arrive["uav"], arrive["data.ideal_time"],
                                    arrive["data.flight_time"], strict=True):
            su = by_uav[u]
            p = su[["x", "y", "z"]].to_numpy() - dests[u]
            t = su["t"].to_numpy()
            t_in = float(sp.at[u, "t"])
            gap = np.where(t <= t_in + ideal + 15.0, np.sqrt((p**2).sum(axis=1)), np.inf)
            k = int(np.argmin(gap))
            cu = conf.loc[conf["uav"] == u, "t"].to_numpy()
            rows.append({"ratio": ideal / actual, "excess": actual - ideal,
                         "gap": gap[k],
                         "close": bool((gap[t <= t_in + ideal + 10.0] <= 30.0).any()),
                         "dz": abs(p[k, 2]), "dh": math.hypot(p[k, 0], p[k, 1]),
                         "conflict": bool(((cu > t[k] - 10.0) & (cu <= t[k] + 1.0)).any()),
                         "zmax": float(np.abs(su["z"].to_numpy() - dests[u][2]).max())})
    ratio = np.array([r["ratio"] for r in rows])
    loss = 1.0 - ratio
    bad = ratio < 0.9
    pick = [r for r, b in zip(rows, bad, strict=True) if b]

    def med(key):
        return float(np.median([r[key] for r in pick])) if pick else float("nan")

    setting = ", ".join(f"{k} = {v}" for k, v in overrides.items()) or "as the file sets"
    print(f"{file}, {count} UAVs, {seeds} seeds, {setting}: {len(rows)} flights, "
          f"{time.perf_counter() - t0:.0f} s wall\n")
    print("| efficiency % | flights below 90 % | their share of the loss | of them, within 30 m "
          "of the destination by the ideal time + 10 s | of them, a conflict in the 10 s before "
          "the closest approach | median miss there, vertical / horizontal m | median largest "
          "altitude offset m | loss share of flights more than 45 s late |")
    print("|---|---|---|---|---|---|---|---|")
    late = np.array([r["excess"] for r in rows]) > 45.0
    print(f"| {100 * ratio.mean():.2f} | {bad.sum()} ({100 * bad.mean():.1f} %) | "
          f"{loss[bad].sum() / max(loss.sum(), 1e-12):.2f} | {sum(r['close'] for r in pick)} | "
          f"{sum(r['conflict'] for r in pick)} | {med('dz'):.1f} / {med('dh'):.1f} | "
          f"{med('zmax'):.0f} | {loss[late].sum() / max(loss.sum(), 1e-12):.2f} |")


def _shortest_time(x: float, y: float, r: float, speed: float, radius: float) -> float:
    """Least time to come within ``radius`` of ``(x, y)`` from the origin heading +x, s.

    Paths of one arc then a straight line, or of two arcs of opposite senses,
    all of turn radius ``r`` (the free-terminal Dubins paths), searched over
    the first arc in steps of 0.5 deg (so within about 0.05 s).
    """
    if math.hypot(x, y) <= radius:
        return 0.0
    arc = np.radians(np.arange(0.0, 360.0, 0.5))
    best = math.inf
    for sense in (1.0, -1.0):
        px, py = r * np.sin(arc), sense * r * (1.0 - np.cos(arc))
        hx, hy = np.cos(arc), sense * np.sin(arc)
        near = np.flatnonzero(np.hypot(px - x, py - y) <= radius)
        if near.size:  # on the first arc
            best = min(best, r * arc[near[0]])
        rx, ry = x - px, y - py
        along, off = rx * hx + ry * hy, np.abs(ry * hx - rx * hy)
        ok = (off <= radius) & (along >= 0.0)
        if ok.any():  # then straight
            best = min(best, float((r * arc + along - np.sqrt(np.maximum(
                radius**2 - off**2, 0.0)))[ok].min()))
        cx, cy = px + sense * r * hy, py - sense * r * hx  # the opposite turn's centre
        for i in np.flatnonzero(np.abs(np.hypot(x - cx, y - cy) - r) <= radius):
            vx, vy = px[i] - cx[i], py[i] - cy[i]
            c, sn = np.cos(-sense * arc), np.sin(-sense * arc)
            j = np.flatnonzero(np.hypot(cx[i] + c * vx - sn * vy - x,
                                        cy[i] + sn * vx + c * vy - y) <= radius)
            if j.size:  # then the opposite arc
                best = min(best, r * (arc[i] + arc[j[0]]))
    return best / speed


def homing(samples: int, tolerance: float) -> None:
    """3-D homing (Step 7 of 2.4.2) of one point mass at the Ch. 3 scale against the shortest path.

    A point mass at 12 m/s and 10 deg/s (turn radius 69 m) starts level
    along +x with its destination drawn uniformly in a box around it
    (x in [-60, 150] m, y in [-40, 40] m, z in [-25, 25] m: the offsets a
    UAV deflected near its destination has), and homes to within 5 m at
    ``dt = 0.1 s`` with the given homing tolerance. Its time is set against
    the shortest free-terminal Dubins path to the same point (the law flies
    in the plane of its velocity and the destination, which a lone point mass
    never leaves).
    """
    from desim.agents.behaviours.homing import dubins_accel_3d
    from desim.agents.vehicles.kinematic3d import Kinematic3D
    from desim.fleet import Fleet

    speed, rate, dt, radius = 12.0, math.radians(10.0), 0.1, 5.0
    r_min = speed / rate
    rng = np.random.default_rng(0)
    dests = np.column_stack([rng.uniform(-60, 150, samples), rng.uniform(-40, 40, samples),
                             rng.uniform(-25, 25, samples)])
    model = Kinematic3D()
    times = []
    for dest in dests:
        f = Fleet()
        f.spawn(0.0, pos=[0.0, 0.0, 0.0], vel=[speed, 0.0, 0.0], speed=speed, dest=dest,
                turn_rate_max=rate)
        slots = np.array([0])
        t = 0.0
        while np.linalg.norm(f.pos[0] - dest) > radius and t < 600.0:
            a = dubins_accel_3d(f.pos[slots], f.vel[slots], f.dest[slots], np.array([r_min]),
                                np.array([rate]), dt, 1.0, tolerance)
            model.step(f, slots, a, dt)
            t += dt
        times.append(t)
    times = np.array(times)
    best = np.array([_shortest_time(d[0], math.hypot(d[1], d[2]), r_min, speed, radius)
                     for d in dests])
    late = times - best
    print(f"3-D homing of a lone point mass, {samples} destinations near it, homing tolerance "
          f"{tolerance:g} m, arrival within {radius:g} m\n")
    print("| mean time s | mean shortest s | later than the shortest by > 5 s | by > 20 s | "
          "by > 35 s (a loop) | most s |")
    print("|---|---|---|---|---|---|")
    print(f"| {times.mean():.1f} | {best.mean():.1f} | {(late > 5).sum()} | {(late > 20).sum()} | "
          f"{(late > 35).sum()} | {late.max():.0f} |")


def arrival(seeds: int, workers: int) -> None:
    """Tables 3.5 and 3.6 at 40 UAVs against the arrival radius (the homing tolerance with it)."""
    radii = (5.0, 10.0, 20.0)
    cases = (("3.5", "table-3.5.toml"), ("3.6", "table-3.6.toml"))
    jobs = [{"file": str(FILES / file), "random_flights.count": 40,
             "random_flights.arrival_radius": r, "uav.homing_tolerance": r, "scenario.seed": s}
            for _, file in cases for r in radii for s in range(1, seeds + 1)]
    t0 = time.perf_counter()
    res = _many(jobs, workers)
    print(f"Arrival-radius sensitivity, 40 UAVs, flying wing, {seeds} seeds, "
          f"{time.perf_counter() - t0:.0f} s wall (thesis in square brackets)\n")
    print("| table | law | arrival radius m | near misses (at entry) | efficiency % (±95% CI) |")
    print("|---|---|---|---|---|")
    for name, file in cases:
        _, _, methods, thesis = THESIS[name]
        law = methods[-1]  # the file's law
        for r in radii:
            rows = [x for j, x in zip(jobs, res, strict=True)
                    if j["file"].endswith(file) and j["random_flights.arrival_radius"] == r]
            ef = [x["efficiency"] for x in rows]
            tn, te = thesis[(40, law)]
            print(f"| {name} | {law} | {r:g} | "
                  f"{statistics.mean(x['near_misses'] for x in rows):.2f} "
                  f"({statistics.mean(x['near_misses_at_entry'] for x in rows):.2f}) [{tn}] | "
                  f"{statistics.mean(ef):.2f} ± {_ci(ef):.2f} [{te}] |")


# -- cost ------------------------------------------------------------------------------
def cost(sizes: list[int]) -> None:
    """Wall time of the integration per UAV and simulated second, flying wing and kinematic."""
    base = {"trace.sample_every": 0.0, "random_flights.measure": 300.0}
    for model in ("flying_wing", "auto"):  # untimed: load the compiled kernels
        run(desim.scenarios.load(FILES / "table-3.5.toml", {**base, "uav.model": model,
                                                      "random_flights.measure": 20.0}))
    print("Integration cost, Table 3.5 geometry scaled to constant density, RCA-2D, dt = 0.1 s "
          "(RK4 at 0.01 s inside each tick), one process, 300 s measured\n")
    print("| UAVs | model | integrate µs per UAV per sim s | decision µs per UAV per sim s | "
          "wall s |")
    print("|---|---|---|---|---|")
    for n in sizes:
        grow = math.sqrt(n / 20)
        for model in ("flying_wing", "auto"):
            sc = desim.scenarios.load(FILES / "table-3.5.toml", {
                **base, "uav.model": model, "random_flights.count": n,
                "random_flights.spawn_interval": 5.0 * 20 / n,
                "random_flights.r_outer": 500.0 * grow, "random_flights.r_inner": 400.0 * grow})
            s = run(sc).summary
            integ = s["timers_s"]["integrate"] / s["uav_seconds"] * 1e6
            print(f"| {n} | {'flying wing' if model == 'flying_wing' else 'kinematic'} | "
                  f"{integ:.1f} | {s['decision_time_per_uav_s'] * 1e6:.1f} | "
                  f"{s['wall_time_s']:.1f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("study", choices=("responses", "tables", "arrival", "misses", "homing",
                                     "cost"))
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--only", nargs="+", default=None,
                   help="tables: which (3.4 3.5 3.6 3.7 3.9)")
    p.add_argument("--clearance", type=float, default=0.0,
                   help="tables: redraw entries closer than this (m) to the traffic")
    p.add_argument("--models", nargs="+", default=["flying_wing", "auto"],
                   choices=("flying_wing", "auto"),
                   help="tables: uav.model values to run (auto: the point masses of Ch. 2)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="tables, misses: override a scenario value")
    p.add_argument("--count", type=int, default=20, help="misses: the aircraft density")
    p.add_argument("--samples", type=int, default=300, help="homing: destinations drawn")
    p.add_argument("--tolerance", type=float, default=5.0, help="homing: homing tolerance, m")
    p.add_argument("--file", default="table-3.6.toml", help="misses: the scenario file")
    p.add_argument("--sizes", type=int, nargs="+", default=[20, 60, 200])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    a = p.parse_args()
    if a.study == "responses":
        responses(a.out)
    elif a.study == "tables":
        tables(a.seeds, a.workers, a.only, a.clearance, tuple(a.models),
               desim.scenarios.parse_overrides(a.overrides))
    elif a.study == "arrival":
        arrival(a.seeds, a.workers)
    elif a.study == "misses":
        misses(a.seeds, a.count, a.file, desim.scenarios.parse_overrides(a.overrides))
    elif a.study == "homing":
        homing(a.samples, a.tolerance)
    else:
        cost(a.sizes)


if __name__ == "__main__":
    main()
