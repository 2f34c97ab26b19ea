"""Start-up and first-run cost: whole processes of the command line, best of N.

Usage::

    python bench/startup.py [--repeat 5] [--cold 1] [--desim .venv/bin/desim]
                            [--scenario FILE ...] [--before CHECKOUT]

For each scenario file (default: ``flood.toml``, ``table-2.1.toml`` and
``search-prosecute-10x10.toml``) times the whole process ``desim run FILE``:

- *warm*: with the kernel cache as it is (fill it first, e.g. ``desim compile``);
- *cold*: with ``NUMBA_CACHE_DIR`` set to a new empty folder for each sample,
  as the first run after a fresh install finds it (``--cold 0`` skips this);
- *after compile*: a new empty folder filled by ``desim compile`` (untimed),
  then the run: the first run after the README's install command.

With ``--before``, the same runs of another checkout of the project (``python
-m desim`` from that folder, which then imports its own tree; warm its kernel
cache first) are timed in the same rounds too, as a *before* column.

Baselines are timed in the same rounds, interleaved with the runs:
``python -c pass`` (the interpreter) and ``python -c "import numpy"``. Every
figure is the fastest of its samples (the machine's noise only ever adds
time). Prints a Markdown table (the form of docs/RESULTS.md) and, for
``desim compile`` into an empty cache, its own time.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FILES = ROOT / "scenarios" / "files"
DEFAULT = ("flood.toml", "table-2.1.toml", "search-prosecute-10x10.toml")


def _timed(cmd: list[str], env: dict[str, str] | None = None) -> float:
    """Wall seconds of one whole process (it must succeed)."""
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _cache_env(folder: str) -> dict[str, str]:
    return {**os.environ, "NUMBA_CACHE_DIR": folder}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5, help="warm samples of each command")
    p.add_argument("--cold", type=int, default=1,
                   help="cold and after-compile samples of each run (0: none)")
    p.add_argument("--desim", default=str(Path(sys.executable).with_name("desim")),
                   help="the desim console script (default: beside this Python)")
    p.add_argument("--scenario", action="append", metavar="FILE",
                   help="a scenario file (repeatable; default: the three above)")
    p.add_argument("--before", type=Path, metavar="CHECKOUT",
                   help="another checkout whose runs to time alongside (python -m desim there)")
    a = p.parse_args()
    files = [Path(f) for f in a.scenario] if a.scenario else [FILES / f for f in DEFAULT]
    out = Path(tempfile.mkdtemp(prefix="desim-startup-"))
    runs = {f.name: [a.desim, "run", str(f), "--quiet", "--out", str(out / f.stem)]
            for f in files}
    base = {"python -c pass": [sys.executable, "-c", "pass"],
            'python -c "import numpy"': [sys.executable, "-c", "import numpy"]}
    before = {}
    if a.before is not None:
        before = {f"before {f.name}": ["env", "-C", str(a.before.resolve()), sys.executable, "-m",
                                       "desim", "run", str(f.resolve()), "--quiet", "--out",
                                       str(out / f"before-{f.stem}")] for f in files}
    for cmd in (*runs.values(), *before.values()):  # fill the caches (no-op when full)
        _timed(cmd)
    warm: dict[str, list[float]] = {k: [] for k in (*base, *runs, *before)}
    for _ in range(a.repeat):  # interleaved rounds: every command sees the same noise
        for k, cmd in (*base.items(), *runs.items(), *before.items()):
            warm[k].append(_timed(cmd))
    cold: dict[str, list[float]] = {k: [] for k in runs}
    compiled: dict[str, list[float]] = {k: [] for k in runs}
    compile_s: list[float] = []
    for _ in range(a.cold):
        for k, cmd in runs.items():
            folder = tempfile.mkdtemp(prefix="desim-numba-", dir=out)
            cold[k].append(_timed(cmd, _cache_env(folder)))
            shutil.rmtree(folder)
        folder = tempfile.mkdtemp(prefix="desim-numba-", dir=out)
        compile_s.append(_timed([a.desim, "compile"], _cache_env(folder)))
        for k, cmd in runs.items():
            compiled[k].append(_timed(cmd, _cache_env(folder)))
        shutil.rmtree(folder)
    shutil.rmtree(out, ignore_errors=True)

    print(f"whole processes, s, best of {a.repeat} (warm) and of {a.cold} (cold, after "
          "compile); baselines in the same rounds")
    print()
    head = "| command | warm | cold cache | cold - warm | after `desim compile` |"
    rule = "|---|---:|---:|---:|---:|"
    if before:
        head, rule = head + " before, warm |", rule + "---:|"
    print(head)
    print(rule)
    pad = " |" if before else ""
    for k in base:
        print(f"| `{k}` | {min(warm[k]):.2f} | | | |{pad}")
    for f in files:
        k = f.name
        w = min(warm[k])
        b = f" {min(warm[f'before {k}']):.2f} |" if before else ""
        if cold[k]:
            c, m = min(cold[k]), min(compiled[k])
            print(f"| `desim run {k}` | {w:.2f} | {c:.2f} | {c - w:+.2f} | {m:.2f} |{b}")
        else:
            print(f"| `desim run {k}` | {w:.2f} | | | |{b}")
    if compile_s:
        print(f"| `desim compile` (empty cache) | | {min(compile_s):.2f} | | |{pad}")


if __name__ == "__main__":
    main()
