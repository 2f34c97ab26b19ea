"""Benchmarks of the network layer.

1. Flooding throughput: delivered copies per second of CPU time in a
   1000-node static unit-disk formation flooded many times, and on the
   30 x 30 grid of ``scenarios/files/flood-grid.toml`` (the trace written),
   against raw SimPy timeouts per second measured in the same process.
2. Dynamic-graph memory: bytes per link change over a 1-hour run of 100 UAVs
   on a random walk (bouncing in a square), ticked every second.
3. With ``--grid``: whole processes on ``scenarios/files/flood-grid.toml`` (900
   UAVs on a static 30 x 30 grid, 4 neighbours each, hmax 60, 40 floods covering
   the grid). Each run is a fresh interpreter, timed from its start to its exit:
   ``desim run`` of the file (every event traced, run folder written), and the
   radio alone on the file's UAVs and broadcasts with the trace written or
   without a trace. The unit is delivered copies (``recv`` rows, the radio's
   ``received``) per second of the whole process, against ``env.timeout``
   events per second of a fresh interpreter that imports SimPy and processes
   as many timeouts, also timed from start to exit. Each command runs once
   untimed first, with bytecode caching on (``PYTHONDONTWRITEBYTECODE``
   cleared), so that its modules load compiled as from an installed package.

4. With ``--mac``: the cost of the contending channel, ``desim run`` of the grid
   file under ``network.mac = "csma"`` against the ideal channel, whole
   processes alternating (``--repeats`` rounds), wall and CPU medians and their
   ratio (the target of at most 3 times, docs/RESULTS.md "Cost of the
   contending MAC"); then the same two runs in this process, warm, as a sweep
   worker runs them.

5. With ``--monitor``: the invariance monitor's own CPU time (watching copies,
   the checks at the ticks, forgetting floods) on a moving fleet with many
   floods in flight (UAVs on a turning random walk bouncing in a square, a
   flood from a random UAV every ``every`` s with its go-ahead ``go`` s later,
   hmax 5) and on the grid file (the radio alone), with the run's CPU time,
   the violations and the copies accepted. Run it from two checkouts to
   compare their monitors.

Run from the repository root::

    PYTHONPATH=. python bench/flooding.py            # full size
    PYTHONPATH=. python bench/flooding.py --quick    # a smoke run
    PYTHONPATH=. python bench/flooding.py --grid     # whole processes on the grid file
    PYTHONPATH=. python bench/flooding.py --mac      # CSMA against the ideal channel
    PYTHONPATH=. python bench/flooding.py --monitor  # the invariance monitor under load
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import gc
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import simpy

from desim.fleet import Fleet
from desim.network.dyngraph import DynamicGraph
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.trace import Trace

#: The in-process timer: CPU time of this process, s. The machine the figures come
#: from is shared with other jobs, which stretch wall time but not CPU time.
clock = time.process_time

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "scenarios" / "files" / "flood-grid.toml"


def best_of(repeats: int, fn):
    """Smallest time of ``repeats`` calls of ``fn() -> (seconds, result)``."""
    best = None
    for _ in range(repeats):
        gc.collect()
        out = fn()
        if best is None or out[0] < best[0]:
            best = out
    return best


def raw_timeouts_process(n: int) -> tuple[float, int]:
    """One process yielding ``n`` timeouts."""
    env = simpy.Environment()

    def proc():
        for _ in range(n):
            yield env.timeout(0.001)

    env.process(proc())
    t0 = clock()
    env.run()
    return clock() - t0, n


def raw_timeouts_callbacks(n: int) -> tuple[float, int]:
    """A chain of ``n`` timeouts, each scheduled by the callback of the previous one."""
    env = simpy.Environment()
    left = [n]

    def cb(_ev):
        left[0] -= 1
        if left[0]:
            env.timeout(0.001).callbacks.append(cb)

    env.timeout(0.001).callbacks.append(cb)
    t0 = clock()
    env.run()
    return clock() - t0, n


def formation(n: int, side: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0, side, (n, 2)), np.zeros(n)])


def flood_run(n: int, floods: int, *, traced: bool, seed: int = 1) -> tuple[float, dict]:
    """Flood a static formation ``floods`` times; returns the CPU time, s, and counters."""
    env, fleet = simpy.Environment(), Fleet(capacity=n)
    pos = formation(n, 6000.0, seed)
    for i in range(n):
        fleet.spawn(0.0, id=i + 1, pos=pos[i])
    trace = Trace() if traced else None
    radio = Radio(env, fleet, comm_range=400.0, hop_delay=0.05, hmax=5, trace=trace,
                  seed=seed)
    rng = np.random.default_rng(seed + 1)
    origins = rng.integers(1, n + 1, floods)

    def leaders():
        for k in range(floods):
            yield env.timeout(0.01)
            o = int(origins[k])
            radio.broadcast(o, Request(origin=o, target=k, go_ahead=env.now + 2.0))

    env.process(leaders())
    t0 = clock()
    env.run()
    wall = clock() - t0
    stats = radio.stats()
    stats["trace_rows"] = len(trace) if trace is not None else 0
    return wall, stats


def walk_step(fleet: Fleet, rng: np.random.Generator, dt: float, side: float,
              sigma_turn: float) -> None:
    """Move the live UAVs ``dt`` s straight on, bouncing off the walls of the square
    ``[0, side]^2`` (m), then turn each velocity by a normal angle of deviation
    ``sigma_turn`` (rad): one tick of the benches' random walk."""
    live = fleet.live()
    p = fleet.pos[live] + fleet.vel[live] * dt
    v = fleet.vel[live].copy()
    for ax in (0, 1):
        low, high = p[:, ax] < 0, p[:, ax] > side
        p[low, ax] = -p[low, ax]
        p[high, ax] = 2 * side - p[high, ax]
        v[low | high, ax] *= -1
    turn = rng.normal(0.0, sigma_turn, len(live))
    c, s = np.cos(turn), np.sin(turn)
    v[:, 0], v[:, 1] = c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]
    fleet.pos[live], fleet.vel[live] = p, v


def walk_memory(n: int = 100, hours: float = 1.0, dt: float = 1.0, side: float = 3000.0,
                comm_range: float = 400.0, speed: float = 20.0, seed: int = 2) -> dict:
    """Dynamic-graph memory for a random walk bouncing in a square, one update per tick."""
    rng = np.random.default_rng(seed)
    fleet = Fleet(capacity=n)
    for i in range(n):
        fleet.spawn(0.0, id=i + 1, pos=[*rng.uniform(0, side, 2), 0.0],
                    heading=rng.uniform(0, 2 * np.pi), speed=speed)
    graph = DynamicGraph(fleet, comm_range=comm_range)
    ticks = round(hours * 3600 / dt)
    links_per_tick = 0
    t0 = clock()
    for k in range(ticks + 1):
        graph.update(k * dt)
        links_per_tick += graph.n_links
        walk_step(fleet, rng, dt, side, 0.2)
        fleet.t_tick = (k + 1) * dt
    wall = clock() - t0
    changes = graph.n_changes
    return {
        "uavs": n,
        "ticks": ticks + 1,
        "changes": changes,
        "bytes_allocated": graph.nbytes,
        "bytes_used": graph.edges.nbytes_used,
        "bytes_per_change": graph.nbytes / max(changes, 1),
        "bytes_used_per_change": graph.edges.nbytes_used / max(changes, 1),
        "mean_links": links_per_tick / (ticks + 1),
        "snapshot_bytes": links_per_tick * 8,
        "update_ms": 1e3 * wall / (ticks + 1),
    }


def moving_floods(n: int, go: float, every: float, *, duration: float = 120.0,
                  dt: float = 0.1, side: float = 3000.0, seed: int = 2) -> dict:
    """A moving fleet flooded often (section 5 above): CPU seconds of the run and
    of the radio's tick hook, violations and accepted copies."""
    rng = np.random.default_rng(seed)
    env, fleet = simpy.Environment(), Fleet(capacity=n)
    for i in range(n):
        fleet.spawn(0.0, id=i + 1, pos=[*rng.uniform(0, side, 2), 0.0],
                    heading=rng.uniform(0, 2 * np.pi), speed=20.0)
    radio = Radio(env, fleet, comm_range=400.0, hop_delay=0.05, hmax=5, seed=seed)
    spent = timed_monitor(radio.monitor)

    def ticks():
        k = 0
        while True:
            yield env.timeout(dt)
            k += 1
            walk_step(fleet, rng, dt, side, 0.05)
            fleet.t_tick = k * dt
            radio.on_tick(fleet.t_tick)

    def floods():
        while True:
            yield env.timeout(every)
            o = int(rng.integers(1, n + 1))
            radio.broadcast(o, Request(origin=o, target=0, go_ahead=env.now + go))

    env.process(ticks())
    env.process(floods())
    t0 = clock()
    env.run(until=duration)
    return {"run_s": clock() - t0, "monitor_s": spent[0],
            "violations": len(radio.monitor.violations), "accepted": radio.stats()["accepted"]}


def timed_monitor(monitor: Any) -> list[float]:
    """Add the CPU time of ``monitor``'s watching, checks and forgetting to the
    one-element list returned (its methods wrapped on the instance)."""
    spent = [0.0]
    for name in ("watch_many", "check", "_close"):
        method = getattr(monitor, name)

        def timed(*args: Any, _method: Any = method) -> Any:
            t0 = clock()
            try:
                return _method(*args)
            finally:
                spent[0] += clock() - t0

        setattr(monitor, name, timed)
    return spent


def monitor_main(repeats: int) -> None:
    """The invariance monitor under load (section 5), best of ``repeats`` per case."""
    for n, go, every in ((200, 5.0, 0.5), (200, 20.0, 0.1), (400, 5.0, 0.05), (100, 60.0, 0.1)):
        runs = [moving_floods(n, go, every) for _ in range(repeats)]
        best = min(runs, key=lambda r: r["run_s"])
        print(f"{n} UAVs, a flood every {every} s, go-ahead {go} s: monitor "
              f"{min(r['monitor_s'] for r in runs):.3f} s of a {best['run_s']:.2f} s run (CPU, "
              f"best of {repeats}); {best['violations']:,} violations, "
              f"{best['accepted']:,} copies accepted")
    grid = [grid_radio(GRID, traced=False, timed=True) for _ in range(repeats)]
    print(f"grid file, the radio alone, no trace: monitor "
          f"{min(g['monitor_s'] for g in grid):.3f} s of a {min(g['wall'] for g in grid):.2f} s "
          f"run (CPU, best of {repeats}); {grid[0]['accepted']:,} copies accepted")


def grid_radio(path: Path, *, traced: bool, out: Path | None = None,
               timed: bool = False) -> dict:
    """The radio alone on a broadcast file's UAVs, network and broadcasts.

    No world and no ticks: the UAVs of the grid file do not move, so no link
    changes and the radio's per-copy path is all that runs. With ``traced``
    every ``send``, ``recv``, ``relay`` and ``drop`` is traced and the trace
    written to ``out / "trace.parquet"``. Returns :meth:`Radio.stats` with
    ``trace_rows`` and ``wall``, the CPU seconds from the first event to the
    trace written, and with ``timed`` ``monitor_s``, the invariance monitor's
    share of them (:func:`timed_monitor`).
    """
    doc = tomllib.loads(path.read_text())  # metres and seconds, the file's units
    env, fleet = simpy.Environment(), Fleet(capacity=len(doc["uavs"]))
    for u in doc["uavs"]:
        fleet.spawn(0.0, id=u["id"], pos=[*u["pos"], 0.0][:3])
    net = doc["network"]
    trace = Trace() if traced else None
    radio = Radio(env, fleet, comm_range=net["comm_range"], hop_delay=net["hop_delay"],
                  hmax=net["hmax"], loss=net["loss"], trace=trace, seed=doc["scenario"]["seed"])
    spent = timed_monitor(radio.monitor) if timed else None

    def flood(b: dict):
        yield env.timeout(b["t"])
        radio.broadcast(b["uav"], Request(origin=b["uav"], target=b.get("target", 0),
                                          go_ahead=b["t"] + b["go_ahead_after"]))

    for b in doc["broadcasts"]:
        env.process(flood(b))
    t0 = clock()
    env.run(until=doc["scenario"]["duration"])
    if trace is not None and out is not None:
        trace.write(out / "trace.parquet")
    stats = radio.stats()
    stats["trace_rows"] = len(trace) if trace is not None else 0
    stats["wall"] = clock() - t0  # the run and the trace's writing, CPU s
    if spent is not None:
        stats["monitor_s"] = spent[0]
    return stats


_RAW = """
import simpy, sys
n = int(sys.argv[1])
env = simpy.Environment()
if sys.argv[2] == "process":
    def proc():
        for _ in range(n):
            yield env.timeout(0.001)
    env.process(proc())
else:
    left = [n]
    def cb(_ev):
        left[0] -= 1
        if left[0]:
            env.timeout(0.001).callbacks.append(cb)
    env.timeout(0.001).callbacks.append(cb)
env.run()
"""


#: The timed processes' environment: bytecode caching on. An installed package has
#: its modules compiled (``pip install`` writes them); a shell that sets
#: ``PYTHONDONTWRITEBYTECODE`` would have every process of this checkout compile
#: the modules edited since their bytecode was last written (some 60 ms here).
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def whole_process(cmd: list[str], repeats: int, *, warm: bool = True) -> tuple[float, float]:
    """Smallest wall time and smallest CPU time (user + system), s, of ``repeats``
    runs of ``cmd``, each from its start to its exit (after one untimed run that
    writes the bytecode, unless ``warm`` is false).

    The CPU time is the child's own, so it varies less than the wall time on a
    machine shared with other jobs.
    """
    if warm:
        subprocess.run(cmd, check=True, cwd=ROOT, env=_ENV, stdout=subprocess.DEVNULL)
    wall = cpu = float("inf")
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, env=_ENV, stdout=subprocess.DEVNULL)
        wall = min(wall, time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = min(cpu, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall, cpu


def raw_whole_process(n: int, repeats: int) -> tuple[float, float]:
    """:func:`whole_process` of a fresh interpreter doing ``n`` raw SimPy timeouts
    (the faster of one process yielding them and a chain of callbacks)."""
    runs = [whole_process([sys.executable, "-c", _RAW, str(n), how], repeats)
            for how in ("process", "callback")]
    return min(w for w, _ in runs), min(c for _, c in runs)


def grid_main(repeats: int) -> None:
    """Whole-process flooding rates on the grid file against raw SimPy (section 3 above)."""
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        cases = [
            ("desim run, every event traced, run folder written",
             [py, "-m", "desim", "run", str(GRID), "--out", f"{tmp}/run", "--quiet"]),
            ("radio alone, every event traced, trace written",
             [py, str(Path(__file__).resolve()), "--grid-child", "traced", "--out", tmp]),
            ("radio alone, no trace",
             [py, str(Path(__file__).resolve()), "--grid-child", "untraced"]),
            ("(start-up alone: desim run's imports)",
             [py, "-c", "import desim.cli, desim.scenarios, desim.runfolder"]),
        ]
        stats = grid_radio(GRID, traced=True, out=Path(tmp))
        copies, rows = stats["received"], stats["trace_rows"]
        print(f"grid file {GRID.name}: {copies:,} delivered copies, {stats['transmissions']:,} "
              f"transmissions, {rows:,} radio trace rows; best of {repeats}, wall and CPU")
        raw, raw_cpu = raw_whole_process(copies, repeats)
        print(f"raw SimPy, fresh interpreter, {copies:,} timeouts: {raw:6.3f} s "
              f"({raw_cpu:6.3f} s CPU) = {copies / raw:10,.0f} timeouts/s")
        for label, cmd in cases:
            wall, cpu = whole_process(cmd, repeats)
            print(f"{label:50s}: {wall:6.3f} s ({cpu:6.3f} s CPU) = {copies / wall:9,.0f} "
                  f"copies/s = {100 * raw / wall:5.1f} % of raw ({100 * raw_cpu / cpu:5.1f} % "
                  "by CPU time)")


def mac_main(repeats: int) -> None:
    """CSMA against the ideal channel on the grid file, whole processes (section 4)."""
    py = sys.executable
    times: dict[str, list[tuple[float, float]]] = {"ideal": [], "csma": []}
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {mac: [py, "-m", "desim", "run", str(GRID), "--set", f"network.mac={mac}",
                      "--out", f"{tmp}/{mac}", "--quiet"] for mac in times}
        for cmd in cmds.values():  # untimed: the bytecode, and the kernels' cache
            subprocess.run(cmd, check=True, cwd=ROOT, env=_ENV, stdout=subprocess.DEVNULL)
        for _ in range(repeats):
            for mac, cmd in cmds.items():  # alternating, so a slow spell falls on both
                times[mac].append(whole_process(cmd, 1, warm=False))
    med = {mac: (float(np.median([w for w, _ in ts])), float(np.median([c for _, c in ts])))
           for mac, ts in times.items()}
    for mac, ts in times.items():
        print(f"{mac:5s}: wall " + ", ".join(f"{w:.2f}" for w, _ in ts)
              + " s; CPU " + ", ".join(f"{c:.2f}" for _, c in ts) + " s")
    print(f"CSMA / ideal, medians: {med['csma'][0] / med['ideal'][0]:.2f} (wall), "
          f"{med['csma'][1] / med['ideal'][1]:.2f} (CPU); target: at most 3")
    warm = warm_runs(repeats)
    print("in one warm process (a sweep worker's case: imports and Numba's set-up paid "
          "before), CPU s per run: " + "; ".join(
              f"{mac} " + ", ".join(f"{c:.2f}" for c in ts) for mac, ts in warm.items())
          + f"; CSMA / ideal, medians: "
          f"{float(np.median(warm['csma'])) / float(np.median(warm['ideal'])):.2f}")


def warm_runs(repeats: int) -> dict[str, list[float]]:
    """CPU seconds of ``Scenario.run`` of the grid file under each channel in this
    process, alternating, after one untimed run of each (trace and run folder
    written)."""
    from desim.scenarios import load

    times: dict[str, list[float]] = {"ideal": [], "csma": []}
    scenarios = {mac: load(GRID, {"network.mac": mac}) for mac in times}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats + 1):
            for mac, sc in scenarios.items():
                gc.collect()
                t0 = clock()
                sc.run(out=f"{tmp}/{mac}-{k}")
                if k:  # the first round loads what the runs need
                    times[mac].append(clock() - t0)
    return times


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--grid", action="store_true",
                    help="whole processes on scenarios/files/flood-grid.toml")
    ap.add_argument("--mac", action="store_true",
                    help="CSMA against the ideal channel on the grid file, whole processes")
    ap.add_argument("--monitor", action="store_true",
                    help="the invariance monitor on a moving fleet with many floods in flight")
    ap.add_argument("--grid-child", choices=("traced", "untraced"), help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.grid_child:
        grid_radio(GRID, traced=args.grid_child == "traced", out=args.out)
        return
    if args.grid:
        grid_main(args.repeats)
        return
    if args.mac:
        mac_main(args.repeats)
        return
    if args.monitor:
        monitor_main(args.repeats)
        return
    n_raw = 20_000 if args.quick else 1_000_000
    floods = 10 if args.quick else 200
    repeats = 1 if args.quick else args.repeats

    w, n = best_of(repeats, lambda: raw_timeouts_process(n_raw))
    raw_proc = n / w
    w, n = best_of(repeats, lambda: raw_timeouts_callbacks(n_raw))
    raw_cb = n / w
    print(f"raw SimPy, one process yielding timeouts : {raw_proc:12,.0f} timeouts/s")
    print(f"raw SimPy, timeouts with a callback      : {raw_cb:12,.0f} timeouts/s")
    raw = max(raw_proc, raw_cb)
    for traced in (True, False):
        w, s = best_of(repeats, lambda traced=traced: flood_run(1000, floods, traced=traced))
        rate = s["received"] / w
        label = "with trace" if traced else "no trace  "
        print(f"flooding 1000 UAVs x {floods} floods, {label}: {rate:12,.0f} copies/s "
              f"= {100 * rate / raw:5.1f} % of raw ({s['received']:,} copies, "
              f"{s['transmissions']:,} transmissions, {s['accepted']:,} accepted, "
              f"{s['trace_rows']:,} trace rows, {w:.2f} s)")
    with tempfile.TemporaryDirectory() as tmp:
        for traced in (True, False):
            s = best_of(repeats, lambda traced=traced: (
                (st := grid_radio(GRID, traced=traced, out=Path(tmp)))["wall"], st))[1]
            rate = s["received"] / s["wall"]
            label = "with trace" if traced else "no trace  "
            print(f"flooding the 30 x 30 grid x 40 floods, {label}: {rate:12,.0f} copies/s "
                  f"= {100 * rate / raw:5.1f} % of raw ({s['received']:,} copies, "
                  f"{s['trace_rows']:,} trace rows written, {s['wall']:.2f} s)")
    m = walk_memory(hours=0.05 if args.quick else 1.0)
    print(f"dynamic graph, {m['uavs']} UAVs, {m['ticks']:,} ticks of 1 s: "
          f"{m['changes']:,} link changes, {m['bytes_allocated']:,} bytes allocated "
          f"= {m['bytes_per_change']:.1f} bytes/change "
          f"({m['bytes_used_per_change']:.0f} used); mean {m['mean_links']:.0f} links/tick, "
          f"a snapshot per tick would take {m['snapshot_bytes']:,} bytes; "
          f"{m['update_ms']:.2f} ms/update")


if __name__ == "__main__":
    main()
