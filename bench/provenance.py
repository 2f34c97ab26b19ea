"""Provenance studies of the coalition protocol (docs/RESULTS.md, "Provenance").

Usage::

    python bench/provenance.py spread  [--seeds 100] [--motion constant|stationary]
    python bench/provenance.py monitor [--seeds 20]     # cost of the networkx monitor

``spread``: over the 10 x 10 mission of 5.5.3, the spread of each coalition's
strike times (coalitions of two or more members) in ticks, and the largest
``|t - planned|``. ``monitor``: the same missions with the invariance monitor on
the networkx graph and with the key-based monitor it replaced
(``tests/reference_monitor.py``), best of three, whole runs.
"""

from __future__ import annotations

import desim  # (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import desim.network.radio as radio_module  # noqa: E402

TEN = ROOT / "scenarios" / "files" / "search-prosecute-10x10.toml"


def spread(seeds: int, motion: str) -> None:
    dt = 0.1
    spreads, late = [], []
    for seed in range(1, seeds + 1):
        run = desim.load(TEN, {"scenario.seed": seed, "trace.sample_every": 0.0,
                               "random.motion": motion}).run()
        st = run.trace[run.trace.kind == "strike"]
        by: dict[int, list[tuple[float, float]]] = {}
        for t, d in zip(st.t, st.data, strict=True):
            d = json.loads(d)
            by.setdefault(d["coalition"], []).append((t, d["planned_t"]))
        for v in by.values():
            if len(v) > 1:
                ts = [a for a, _ in v]
                spreads.append(max(ts) - min(ts))
                late += [abs(a - p) for a, p in v]
    ticks = Counter(np.round(np.array(spreads) / dt).astype(int).tolist())
    n = len(spreads)
    print(f"{motion} targets, {seeds} seeds: {n} coalitions of two or more members")
    print("| spread (ticks) | coalitions | cumulative % |")
    print("|---|---|---|")
    cum = 0
    for k in sorted(ticks):
        cum += ticks[k]
        print(f"| {k} | {ticks[k]} | {100 * cum / n:.1f} |")
    print(f"largest |t - planned|: {max(late):.1f} s; 99th percentile "
          f"{np.percentile(late, 99):.2f} s")


def monitor(seeds: int) -> None:
    from desim.network.dyngraph import DynamicGraph
    from tests.reference_monitor import InvarianceMonitor as KeyMonitor

    def key_monitor(env, graph=None, trace=None):
        return KeyMonitor(env, trace=trace)

    class _NoGraph:  # what the dynamic graph kept before: the change log alone
        def _skip(self, *_args):
            return None

        add_nodes_from = remove_nodes_from = add_edges_from = remove_edges_from = _skip

    class LogOnly(DynamicGraph):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            self.now = _NoGraph()

    def timed() -> float:
        t0 = time.perf_counter()
        for seed in range(1, seeds + 1):
            desim.load(TEN, {"scenario.seed": seed, "trace.sample_every": 0.0}).run()
        return time.perf_counter() - t0

    networkx_monitor = radio_module.InvarianceMonitor
    timed()  # compile and warm up
    best = {}
    for name, monitor_cls, graph_cls in (
            ("networkx graph", networkx_monitor, DynamicGraph),
            ("link keys", key_monitor, LogOnly)):
        radio_module.InvarianceMonitor = monitor_cls
        radio_module.DynamicGraph = graph_cls
        best[name] = min(timed() for _ in range(3))
    radio_module.InvarianceMonitor = networkx_monitor
    radio_module.DynamicGraph = DynamicGraph
    base = best["link keys"]
    for name, s in best.items():
        print(f"{name}: {s:.2f} s for {seeds} missions ({s / base:.3f} x the link keys)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="study", required=True)
    s = sub.add_parser("spread")
    s.add_argument("--seeds", type=int, default=100)
    s.add_argument("--motion", default="constant", choices=("constant", "stationary"))
    m = sub.add_parser("monitor")
    m.add_argument("--seeds", type=int, default=20)
    a = p.parse_args()
    if a.study == "spread":
        spread(a.seeds, a.motion)
    else:
        monitor(a.seeds)


if __name__ == "__main__":
    main()
