"""desim and BlueSky side by side on the same random flights (2.5.1).

Both simulators fly the same traffic: the circles, speed, density, spawn
interval and measurement window of ``scenarios/files/table-2.1.toml`` (or
``--file``), at ``--count`` aircraft, with the entry points and destinations
drawn from desim's ``spawn`` stream for ``--seed`` (the sequence of draws is
independent of the traffic, so both take the same entries in the same order).
BlueSky 1.1.1 runs headless through ``bench/bluesky_driver.py``, in its own
virtual environment, created and installed on demand (``--env``; the first
call downloads BlueSky from the package index and builds BlueSky's navigation
cache, which is not timed).

Each configuration runs as a whole process (interpreter start to exit), the
systems alternating, ``--repeats`` times; the table gives the best wall time
of each and its ratio to BlueSky without resolution, measured in the same
call. Near misses are pair entries into the near-miss disc inside the window,
counted the same way in both.

Usage::

    python bench/side_by_side.py [--count 200] [--seed 1] [--repeats 3] [--measure 3000]
                            [--env DIR] [--reso none mvp]
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import desim.scenarios  # noqa: E402
from desim.rng import Streams  # noqa: E402

TABLE = ROOT / "scenarios" / "files" / "table-2.1.toml"
DRIVER = ROOT / "bench" / "bluesky_driver.py"
BLUESKY = "bluesky-simulator==1.1.1"
DEFAULT_ENV = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "desim-bluesky"


def ensure_env(env: Path) -> Path:
    """The Python of a virtual environment with BlueSky 1.1.1, made on first use."""
    py = env / "bin" / "python"
    if not py.exists():
        print(f"installing {BLUESKY} into {env} (once)", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(env)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", BLUESKY], check=True)
    return py


def job(file: Path, count: int, seed: int, measure: float | None, reso: str,
        step: float | None, workdir: Path) -> dict:
    """The BlueSky driver's job: the scenario's traffic in SI units and its entries."""
    overrides = {"random_flights.count": count, "scenario.seed": seed}
    if measure is not None:
        overrides["random_flights.measure"] = measure
    sc = desim.scenarios.load(file, overrides)
    rf, uav = sc.si["random_flights"], sc.si["uav"]
    if uav["speeds"] or rf["altitude_band"] or rf["h"] or rf["spawn_clearance"]:
        raise SystemExit("bench/side_by_side.py: planar random flights with one speed only")
    dt = sc.dt
    # as many entries as the run could ever take: every aircraft arriving every step
    n = count + int((count - 1) * rf["spawn_interval"] + rf["measure"]) * 4 + 1000
    rng = Streams(seed).get("spawn")  # desim's entry stream (RandomFlights._draw)
    a = rng.uniform(0.0, 2.0 * math.pi, size=(n, 2))
    starts = rf["r_outer"] * np.column_stack((np.cos(a[:, 0]), np.sin(a[:, 0])))
    dests = rf["r_inner"] * np.column_stack((np.cos(a[:, 1]), np.sin(a[:, 1])))
    return {
        "dt": step or dt, "count": count, "spawn_interval": rf["spawn_interval"],
        "measure": rf["measure"], "speed": uav["speed"],
        "arrival_radius": rf["arrival_radius"] or uav["speed"] * dt,
        "near_miss": sc.si["metrics"]["near_miss"], "reso": reso,
        "starts": starts.tolist(), "dests": dests.tolist(), "workdir": str(workdir),
    }


def timed(cmd: list[str]) -> tuple[float, str]:
    """Wall time (s) of a whole process and its standard output."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - t0, out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--file", type=Path, default=TABLE)
    p.add_argument("--count", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--measure", type=float, default=None, help="s (default: the file's)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--env", type=Path, default=DEFAULT_ENV)
    p.add_argument("--bluesky", nargs="+", default=["none:0.05", "none:1", "mvp:1"],
                   metavar="RESO:STEP",
                   help="BlueSky runs: resolution none or mvp, and the step in s "
                        "(default: none at BlueSky's own 0.05 s and at 1 s, MVP at 1 s)")
    a = p.parse_args()
    py = ensure_env(a.env)
    tmp = Path(tempfile.mkdtemp(prefix="desim-bluesky-"))
    (a.env / "work").mkdir(exist_ok=True)
    runs: dict[str, list[str]] = {}
    for k, spec in enumerate(a.bluesky):
        reso, _, step = spec.partition(":")
        if reso not in ("none", "mvp") or not step:
            raise SystemExit(f"--bluesky: expected none:STEP or mvp:STEP, not {spec!r}")
        f = tmp / f"job-{k}.json"
        f.write_text(json.dumps(job(a.file, a.count, a.seed, a.measure, reso, float(step),
                                    a.env / "work")))
        runs[f"BlueSky 1.1.1, {'no resolution' if reso == 'none' else 'MVP'}, "
             f"step {float(step):g} s"] = [str(py), str(DRIVER), str(f)]
    desim_cmd = [sys.executable, "-m", "desim", "run", str(a.file), "--seed", str(a.seed),
                 "--set", f"random_flights.count={a.count}", "--set", "trace.sample_every=0"]
    if a.measure is not None:
        desim_cmd += ["--set", f"random_flights.measure={a.measure}"]
    for method in ("none", "rca2d"):
        runs[f"desim, {'no avoidance' if method == 'none' else 'RCA-2D'}"] = (
            [*desim_cmd, "--set", f"avoidance.method={method}", "--out", str(tmp / method)])
    subprocess.run(runs[next(iter(runs))], check=True, capture_output=True)  # navdata cache
    best: dict[str, float] = {}
    info: dict[str, dict] = {}
    for _ in range(a.repeats):
        for name, cmd in runs.items():
            wall, out = timed(cmd)
            best[name] = min(best.get(name, wall), wall)
            if name.startswith("BlueSky"):
                info[name] = json.loads(out.strip().splitlines()[-1])
            else:
                s = json.loads((Path(cmd[-1]) / "summary.json").read_text())
                info[name] = {"near_misses": s["near_misses"], "arrivals": s["finished"],
                              "loop_s": s["wall_time_s"]}
    bases = [n for n in runs if "no resolution" in n]
    print(f"Random flights, {a.count} aircraft, seed {a.seed}, best of {a.repeats} "
          "whole processes\n")
    head = "".join(f" × {n.removeprefix('BlueSky 1.1.1, ')} |" for n in bases)
    print(f"| system | wall s |{head} loop s | near misses | arrivals |")
    print("|---|---|" + "---|" * len(bases) + "---|---|---|")
    for name in runs:
        r = info[name]
        ratios = "".join(f" {best[name] / best[b]:.3f} |" for b in bases)
        loop = r.get("step_s", r["loop_s"])
        print(f"| {name} | {best[name]:.2f} |{ratios} {loop:.2f} | {r['near_misses']} | "
              f"{r['arrivals']} |")
    print("\nloop s: BlueSky's time inside its own steps (the driver's bookkeeping excluded); "
          "desim's run time (wall_time_s of the summary, imports and trace writing excluded).")


if __name__ == "__main__":
    main()
