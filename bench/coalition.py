"""Decision time of the coalition algorithms, next to Figs. 4.23-4.24.

PTCFA and OCFA time per coalition for growing numbers of candidates (the
thesis: under 1 ms for both), the single-target PSO of the registry, and the
global PSO (Algorithm 4.4, 5000 iterations) per solve. Instances follow 4.5.2:
three resource types, target needs drawn from 0..3 per type, UAV holdings
from 0..M/2 (``plenty``, M = 10 targets) or from 0..1 (``scarce``, which makes
coalitions large and stage 2 of OCFA work hard); ETAs uniform on 10-300 s.

Run from the repository root::

    PYTHONPATH=. python bench/coalition.py [--quick]
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import argparse
import platform
import time
from collections.abc import Callable

import numpy as np
import scipy

from desim.agents.coalition import (
    GlobalProblem,
    evaluate,
    greedy_particle,
    ocfa,
    pso,
    ptcfa,
    solve_global,
)


def instance(rng: np.random.Generator, n: int, top: int):
    required = rng.integers(0, 4, 3)
    while not required.any():
        required = rng.integers(0, 4, 3)
    res = rng.integers(0, top + 1, (n, 3))
    eta = rng.uniform(10.0, 300.0, n)
    return required, [(i + 1, res[i], float(eta[i])) for i in range(n)]


def per_call(fn: Callable[[], object], budget: float) -> float:
    """Median wall time of one call, s, over repeats filling about ``budget`` s."""
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-7)
    reps = int(np.clip(budget / once, 3, 2000))
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_two_stage(quick: bool) -> list[str]:
    rng = np.random.default_rng(2011)
    rows = ["| holdings | candidates | PTCFA ms | OCFA ms | PSO-1 ms | PTCFA size | OCFA size |",
            "|---|---:|---:|---:|---:|---:|---:|"]
    counts = [5, 10, 20, 40] if quick else [5, 10, 20, 40, 80, 160]
    instances = 5 if quick else 20
    for label, top in (("plenty", 5), ("scarce", 1)):
        for n in counts:
            tp, to, ts, sp, so = [], [], [], [], []
            for _ in range(instances):
                req, cands = instance(rng, n, top)
                a, b = ptcfa(req, cands), ocfa(req, cands)
                if a is None:
                    continue
                tp.append(per_call(lambda req=req, cands=cands: ptcfa(req, cands), 0.05))
                to.append(per_call(lambda req=req, cands=cands: ocfa(req, cands), 0.05))
                if n <= 40:
                    ts.append(per_call(lambda req=req, cands=cands: pso(req, cands, seed=0),
                                       0.05))
                sp.append(len(a[0]))
                so.append(len(b[0]))
            pso_ms = f"{1e3 * np.mean(ts):.1f}" if ts else "-"
            rows.append(f"| {label} | {n} | {1e3 * np.mean(tp):.3f} | {1e3 * np.mean(to):.3f} | "
                        f"{pso_ms} | {np.mean(sp):.2f} | {np.mean(so):.2f} |")
    return rows


def bench_global(quick: bool) -> list[str]:
    rows = ["| UAVs | targets | iterations | s per solve | ms per iteration | feasible "
            "| sum of coalition times, s: sequential PTCFA -> PSO |",
            "|---:|---:|---:|---:|---:|---|---|"]
    sizes = [(4, 4), (5, 5), (10, 5)] if quick else [(4, 4), (5, 5), (10, 5), (10, 10),
                                                     (20, 5), (20, 10)]
    for N, M in sizes:
        rng = np.random.default_rng(N * 100 + M)
        while True:  # redraw until the team holds enough in total
            res = rng.integers(0, M // 2 + 1, (N, 3))
            req = rng.integers(0, 4, (M, 3))
            if np.all(res.sum(axis=0) >= req.sum(axis=0)):
                break
        problem = GlobalProblem.from_geometry(
            rng.uniform(0, 1000, (N, 2)), rng.uniform(-np.pi, np.pi, N), 10.0, 50.0,
            res, rng.uniform(0, 1000, (M, 2)), req)
        iters = 1000 if quick else 5000
        t0 = time.perf_counter()
        sol = solve_global(problem, seed=1, max_iter=iters)
        dt = time.perf_counter() - t0
        plan = evaluate(problem, greedy_particle(problem))
        rows.append(f"| {N} | {M} | {sol.iterations} | {dt:.2f} | "
                    f"{1e3 * dt / sol.iterations:.2f} | {sol.feasible} | "
                    f"{plan.objective[0]:.1f} -> {sol.objective:.1f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    args = parser.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {scipy.__version__}, {platform.processor() or platform.machine()}")
    print()
    print("Decision time per coalition (mean over instances of the median per call):")
    print("\n".join(bench_two_stage(args.quick)))
    print()
    print("Global PSO (Algorithm 4.4, swarm 40, stall 100, seed 1), one solve each:")
    print("\n".join(bench_global(args.quick)))


if __name__ == "__main__":
    main()
