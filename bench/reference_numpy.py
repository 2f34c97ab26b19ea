"""The speed yardstick: random flights with RCA-2D as a plain vectorised NumPy loop.

The same random flights as ``desim run scenarios/files/table-2.1.toml`` (thesis
2.5.1: entries on the 120-mi circle, destinations on the 100-mi circle, 500 mph,
5 deg/s, a new UAV every 5 s until ``count`` fly, then one-for-one replacement on
arrival, 50 measured minutes, dt = 1 s), written in the plainest form and
without a trace: per tick one :class:`scipy.spatial.cKDTree` of the positions,
then array expressions for

* sensing: every ordered pair within the sensor range (Step 1 of 2.4.1);
* the conflict screen: time to go, Eq. (2.4), and zero-effort miss, Eq. (2.5);
  a threat has ``ZEM <= R_des`` and ``tgo > 0`` (Step 2);
* threat selection: the least ``tgo`` per UAV (Step 3, Algorithm 2.1);
* the RCA-2D turn: ``Delta psi = -/+ V / R dt`` against the sign of the LOS rate,
  Eq. (2.6), with ``R = R_min exp(lambda ZEM / R_des)``, Eq. (2.8) (Step 4);
* Dubins homing with free terminal heading for the others (Algorithm 2.2,
  Step 5), the proportional law within one step of the bearing;
* the kinematic update, heading first (Eq. 2.1, Step 6);
* arrivals within one step of travel, respawns, and near misses (entries of a
  pair into the 5-mi disc) counted in the measurement window; efficiency is
  Eq. (2.17) with the ideal time of the same arrival rule on the straight path.

Entries are drawn from the scenario's own seed stream (``spawn`` of
:class:`desim.rng.Streams`: a :class:`numpy.random.SeedSequence` of the seed and
the CRC-32 of the name), in the same order as the simulator (the build-up entry
of a tick before its arrivals and their replacements), and every formula is the
simulator's, so the two fly the same flights: for seeds 1-3 with 20, 60 and
200 UAVs their near misses and efficiencies agree to the last digit. Nothing
requires that (the yardstick only has to do the same work), but it shows the
work is the same.

The program imports only NumPy, SciPy and the standard library, reads the
scenario file with :mod:`tomllib` and understands only what this test case
uses (lengths in miles or metres, one speed, one turn-rate limit).

Usage::

    python bench/reference_numpy.py run [--count 200] [--seed 1] [--file F]
    python bench/reference_numpy.py compare [--count 200] [--repeats 5]

``compare`` runs this program and ``desim run`` on the same scenario as whole
processes, one after the other, ``--repeats`` times each, and prints the best
and median wall time of each, their ratio and both runs' near misses and
efficiency.
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
import zlib
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"
UNITS = {"m": 1.0, "mi": 1609.344, "km": 1000.0}


def load(path: Path, count: int | None, seed: int | None) -> dict[str, float]:
    """The random-flights parameters of a scenario file, SI units (m, s, rad)."""
    doc = tomllib.loads(Path(path).read_text())
    L = UNITS[doc.get("units", {}).get("length", "m")]
    rf, uav, av = doc["random_flights"], doc["uav"], doc["avoidance"]
    if av.get("method", "rca2d") != "rca2d":
        raise SystemExit("the yardstick implements RCA-2D only")
    sc = doc["scenario"]
    p = {
        "seed": int(sc.get("seed", 1) if seed is None else seed),
        "dt": float(sc.get("dt", 1.0)),
        "count": int(rf["count"] if count is None else count),
        "r_outer": rf["r_outer"] * L,
        "r_inner": rf["r_inner"] * L,
        "spawn_interval": float(rf.get("spawn_interval", 5.0)),
        "measure": float(rf["measure"]),
        "V": uav["speed"] * L,
        "w": math.radians(uav["turn_rate_max_deg"]),
        "r_sen": uav["sensor_range"] * L,
        "r_des": av["r_des"] * L,
        "lam": float(av.get("lam", 0.5)),
        "r_nm": doc["metrics"]["near_miss"] * L,
    }
    p["arrival"] = rf["arrival_radius"] * L if "arrival_radius" in rf else p["V"] * p["dt"]
    return p


def spawn_stream(seed: int) -> np.random.Generator:
    """The generator of the entries: ``Streams(seed).get("spawn")`` of :mod:`desim.rng`."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(b"spawn")]))


def simulate(p: dict[str, float]) -> dict[str, float]:
    """One run of the random flights; near misses, efficiency % and counts.

    State is kept in arrays of capacity ``count`` (a free row is reused by the
    next entry); UAV ids only key the near-miss pairs.
    """
    n, dt, V, w = int(p["count"]), p["dt"], p["V"], p["w"]
    r_min, r_des, lam = V / w, p["r_des"], p["lam"]
    step = w * dt  # the largest heading change of a tick, rad
    t_density = (n - 1) * p["spawn_interval"]
    t_end = t_density + p["measure"]
    rng = spawn_stream(int(p["seed"]))

    pos = np.zeros((n, 2))
    psi = np.zeros(n)
    dest = np.zeros((n, 2))
    t_in = np.zeros(n)
    ideal = np.zeros(n)
    ids = np.full(n, -1, np.int64)
    alive = np.zeros(n, bool)
    inside = np.empty(0, np.int64)  # keys of the pairs inside the near-miss disc
    next_id = 1
    near_misses = 0
    ratios: list[float] = []
    spawned = 0
    uav_ticks = 0  # UAVs integrated, summed over the ticks

    def spawn(t: float) -> None:
        nonlocal next_id, spawned
        s = int(np.flatnonzero(~alive)[0])
        a_out, a_in = rng.uniform(0.0, 2.0 * math.pi, size=2)
        start = np.array([p["r_outer"] * math.cos(a_out), p["r_outer"] * math.sin(a_out)])
        goal = np.array([p["r_inner"] * math.cos(a_in), p["r_inner"] * math.sin(a_in)])
        d = float(np.hypot(*(goal - start)))
        pos[s], dest[s] = start, goal
        psi[s] = math.atan2(goal[1] - start[1], goal[0] - start[0])
        t_in[s] = t
        ideal[s] = max(0, math.ceil((d - p["arrival"]) / (V * dt) - 1e-9)) * dt
        ids[s] = next_id
        alive[s] = True
        next_id += 1
        spawned += 1

    entries = 0
    dpsi = np.zeros(0)  # heading change of each UAV flying at the last tick, rad
    k = 0
    while True:
        t = k * dt
        if k > 0:  # Step 6: heading first, then position (every UAV flying at the last tick)
            live = np.flatnonzero(alive)
            psi[live] = (psi[live] + dpsi + math.pi) % (2.0 * math.pi) - math.pi
            pos[live, 0] += V * np.cos(psi[live]) * dt
            pos[live, 1] += V * np.sin(psi[live]) * dt
            uav_ticks += live.size
        while entries < n and entries * p["spawn_interval"] <= t + 1e-9:
            spawn(t)  # the build-up: one entry every spawn_interval
            entries += 1
        # arrivals, then replacements at once
        live = np.flatnonzero(alive)
        gap = pos[live] - dest[live]
        done = live[np.einsum("ij,ij->i", gap, gap) <= p["arrival"] ** 2]
        for s in done:
            if t_density <= t <= t_end:
                ratios.append(ideal[s] / (t - t_in[s]))
        alive[done] = False
        if t < t_end:
            for _ in range(done.size):
                spawn(t)
        live = np.flatnonzero(alive)
        P, H, uid = pos[live], psi[live], ids[live]
        tree = cKDTree(P)
        # near misses: pairs that came inside the disc since the last tick
        pairs = tree.query_pairs(p["r_nm"], output_type="ndarray")
        a, b = uid[pairs[:, 0]], uid[pairs[:, 1]]
        keys = (np.minimum(a, b) << 32) | np.maximum(a, b)
        if t_density <= t <= t_end:
            near_misses += int(np.count_nonzero(~np.isin(keys, inside)))
        inside = keys
        if t >= t_end:
            break
        # Steps 1-3: sensed pairs, ZEM / tgo screen, the least tgo per UAV
        vel = V * np.stack([np.cos(H), np.sin(H)], axis=1)
        pairs = tree.query_pairs(p["r_sen"], output_type="ndarray")
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        dp, dv = P[i] - P[j], vel[i] - vel[j]  # own minus neighbour
        vv = np.einsum("ij,ij->i", dv, dv)
        with np.errstate(divide="ignore", invalid="ignore"):
            tgo = np.where(vv > 1e-12, -np.einsum("ij,ij->i", dp, dv) / vv, -np.inf)
        miss = dp + dv * np.where(np.isfinite(tgo), tgo, 0.0)[:, None]
        zem = np.sqrt(np.einsum("ij,ij->i", miss, miss))
        threat = np.flatnonzero((zem <= r_des) & (tgo > 0.0))
        order = threat[np.lexsort((tgo[threat], i[threat]))]
        rows, first = np.unique(i[order], return_index=True)
        pick = order[first]
        # Step 5: Dubins homing, C+ unless the destination is strictly inside it
        D = dest[live] - P
        c, sn = np.cos(H), np.sin(H)
        side = np.where(c * D[:, 1] - sn * D[:, 0] > 0.0, 1.0, -1.0)
        centre = P + (side * r_min)[:, None] * np.stack([-sn, c], axis=1)
        inside_c = np.hypot(*(centre - dest[live]).T) <= r_min
        err = (np.arctan2(D[:, 1], D[:, 0]) - H + math.pi) % (2.0 * math.pi) - math.pi
        dpsi = np.where(np.abs(err) <= step, np.clip(err * dt, -step, step),
                        np.where(inside_c, -side, side) * step)
        # Step 4: turn against the LOS rate of the threat, radius of Eq. (2.8)
        rel_p, rel_v = -dp[pick], -dv[pick]  # neighbour minus own
        r2 = np.einsum("ij,ij->i", rel_p, rel_p)
        rate = (rel_p[:, 0] * rel_v[:, 1] - rel_p[:, 1] * rel_v[:, 0]) / r2
        scale = np.hypot(*rel_v.T) / np.sqrt(r2)
        turn = np.where(rate >= -1e-12 * scale, -1.0, 1.0)
        R = r_min * np.exp(lam * zem[pick] / r_des)
        dpsi[rows] = np.clip(turn * V / R, -w, w) * dt
        k += 1
    return {"near_misses": near_misses,
            "efficiency": 100.0 * float(np.mean(ratios)) if ratios else float("nan"),
            "finished": len(ratios), "spawned": spawned, "ticks": k + 1,
            "uav_ticks": uav_ticks}


def run(args: argparse.Namespace) -> None:
    p = load(args.file, args.count, args.seed)
    t0 = time.perf_counter()
    out = simulate(p)
    out["wall_loop_s"] = time.perf_counter() - t0
    print(json.dumps(out))


def _timed(cmd: list[str], cwd: Path) -> tuple[float, str]:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, done.stdout


def compare(args: argparse.Namespace) -> None:
    """Both programs as whole processes, alternating, ``repeats`` times each."""
    py = sys.executable
    desim_run = [py, "-m", "desim", "run", str(args.file), "--set",
             f"random_flights.count={args.count}"]
    ref = [py, str(Path(__file__).resolve()), "run", "--file", str(args.file),
           "--count", str(args.count)]
    walls: dict[str, list[float]] = {"reference": [], "desim": []}
    outs: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            order = ("reference", "desim") if r % 2 == 0 else ("desim", "reference")
            for name in order:
                cmd = ref if name == "reference" else [*desim_run, "--out", f"{tmp}/run-{r}"]
                wall, outs[name] = _timed(cmd, ROOT)
                walls[name].append(wall)
    mine = json.loads(outs["reference"].strip().splitlines()[-1])
    summary = {}
    for line in outs["desim"].splitlines():
        parts = line.split()
        if len(parts) == 2:
            summary[parts[0]] = parts[1]
    best = {k: min(v) for k, v in walls.items()}
    print(f"{args.file.name}, {args.count} UAVs, whole processes, {args.repeats} runs each, "
          f"alternating\n")
    print("| program | best wall s | median wall s | near misses | efficiency % |")
    print("|---|---|---|---|---|")
    print(f"| NumPy yardstick (bench/reference_numpy.py) | {best['reference']:.2f} | "
          f"{statistics.median(walls['reference']):.2f} | {mine['near_misses']} | "
          f"{mine['efficiency']:.2f} |")
    print(f"| desim run (trace, metrics, run folder) | {best['desim']:.2f} | "
          f"{statistics.median(walls['desim']):.2f} | {summary.get('near_misses', '?')} | "
          f"{float(summary.get('efficiency', 'nan')):.2f} |")
    print(f"\ndesim / yardstick, best of {args.repeats}: "
          f"{best['desim'] / best['reference']:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("run", "compare"))
    ap.add_argument("--file", type=Path, default=TABLE, help="random-flights scenario (TOML)")
    ap.add_argument("--count", type=int, default=200, help="aircraft (default 200)")
    ap.add_argument("--seed", type=int, default=None, help="run: the seed (default the file's)")
    ap.add_argument("--repeats", type=int, default=5, help="compare: runs of each program")
    args = ap.parse_args()
    if args.what == "run":
        run(args)
    else:
        compare(args)


if __name__ == "__main__":
    main()
