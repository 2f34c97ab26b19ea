"""Global coalition solution by particle swarm optimisation, Algorithm 4.4 (4.4).

Decision variables: the integer particle of Eq. (4.18), an ``(N, M)`` matrix
whose entry ``(i, s)`` is the target UAV ``i`` prosecutes in its ``s``-th
sequence (0 = search). Fitness: the sum of coalition times over all targets,
with resources depleted after each strike (see
:mod:`desim.agents.coalition.global_problem`).

Swarm update, Eqs. (4.16)-(4.17): ``v <- chi (w v + c1 r1 (p - x) + c2 r2 (g - x))``,
``x <- round(x + v)``, with ``c1 = c2 = 0.5``, ``chi = 1`` and the inertia
``w`` falling linearly from 0.7 to 0.4 over ``max_iter`` iterations (4.5.2).
Choices the thesis leaves open:

* Positions start uniform on ``0..M``, velocities uniform on ``[-M, M]`` and
  are clamped there; rounded positions are clipped to ``0..M`` (so line 19's
  validity test always passes).
* One particle of the first swarm is built by PTCFA target by target
  (:func:`~desim.agents.coalition.global_problem.greedy_particle`): random swarms
  almost never found a feasible particle with five or more targets, and with
  it the answer is never worse than that sequential PTCFA plan.
* With rounded positions a swarm collapses onto its best particle within tens
  of iterations and then stops moving, so a swarm whose best has not improved
  for ``stall`` iterations is re-seeded at random, the best particle so far
  being kept. (Without re-seeding the swarm missed the brute-force optimum on
  7 of 81 small random instances even with all 5000 iterations; with it, on
  none.)
* The search ends after ``max_iter`` iterations (5000, as in 4.5.2) or,
  optionally, once the overall best has not improved for ``patience``
  iterations.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.coalition.global_problem import (
    Assignment,
    GlobalProblem,
    Objective,
    assignments,
    evaluate,
    greedy_particle,
    to_records,
)
from desim.agents.coalition.resources import Candidate, Coalition, covers, pool

if TYPE_CHECKING:
    import pandas as pd

Seed = None | int | np.random.Generator


@dataclass(frozen=True)
class GlobalSolution:
    """Best particle found by :func:`solve_global`.

    Attributes
    ----------
    particle : ndarray of int, shape (N, M)
        Eq. (4.18), entries ``0..M``.
    feasible : bool
        Every target is prosecuted with enough resources.
    objective : float, s
        Fitness without penalty: sum (or max) of coalition times plus member cost.
    mission_time : float, s
        Largest coalition time (``inf`` if infeasible).
    assignments : tuple of Assignment
        Coalitions in strike order.
    iterations : int
        Swarm iterations run.
    history : ndarray, shape (iterations,)
        Best fitness after each iteration.
    """

    particle: np.ndarray
    feasible: bool
    objective: float
    mission_time: float
    assignments: tuple[Assignment, ...]
    iterations: int
    history: np.ndarray

    def to_pandas(self) -> pd.DataFrame:
        """One row per target and member: target, sequence, uav, coalition_time."""
        import pandas

        return pandas.DataFrame(to_records(self.assignments),
                            columns=["target", "sequence", "uav", "coalition_time"])


def solve_global(
    problem: GlobalProblem,
    *,
    seed: Seed = None,
    swarm: int = 40,
    max_iter: int = 5000,
    stall: int | None = 100,
    c1: float = 0.5,
    c2: float = 0.5,
    chi: float = 1.0,
    w: tuple[float, float] = (0.7, 0.4),
    patience: int | None = None,
    warm_start: bool = True,
    objective: Objective = "sum",
    member_cost: float = 0.0,
) -> GlobalSolution:
    """Coalitions and prosecution order for all known targets, Algorithm 4.4.

    Parameters
    ----------
    problem : GlobalProblem
        UAV resources, target requirements and travel times.
    seed : None, int or numpy.random.Generator
        Source of the initial swarm and of ``r1, r2``.
    swarm : int
        Number of particles ``S``.
    max_iter : int
        ``nIterations``.
    stall : int or None
        Iterations without improvement of the swarm's best after which the
        swarm is re-seeded at random (the best particle over all swarms is
        kept and returned); None: never re-seed.
    patience : int or None
        Stop when the best particle over all swarms has not improved for this
        many iterations; None: run all ``max_iter``.
    warm_start : bool
        Put the particle of :func:`~desim.agents.coalition.global_problem.greedy_particle`
        (PTCFA target by target) into the first swarm; the rest is random.
    c1, c2 : float
        Cognitive and social parameters, Eq. (4.16).
    chi : float
        Constriction factor, Eq. (4.16).
    w : (float, float)
        Inertia weight at the first and at the last iteration.
    objective : {"sum", "max"}
        Sum of coalition times (Algorithm 4.4) or the mission time.
    member_cost : float, s
        Cost added per UAV-target assignment (breaks ties toward smaller
        coalitions; 0 in Algorithm 4.4).

    Returns
    -------
    GlobalSolution
    """
    if swarm < 1 or max_iter < 1:
        raise ValueError("swarm and max_iter must be at least 1")
    rng = np.random.default_rng(seed)
    N, M = problem.n_uavs, problem.n_targets
    shape = (swarm, N, M)

    def fit(x: np.ndarray) -> np.ndarray:
        return evaluate(problem, x.astype(int), objective=objective,
                        member_cost=member_cost).fitness

    def fresh(elite: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x0 = rng.integers(0, M + 1, size=shape).astype(float)
        if elite is not None:
            x0[0] = elite
        return x0, rng.uniform(-M, M, size=shape), fit(x0)

    x, v, f = fresh(greedy_particle(problem) if warm_start else None)
    best_x, best_f = x.copy(), f.copy()               # personal bests
    k = int(np.argmin(f))
    s_x, s_f = x[k].copy(), float(f[k])               # swarm best, lines 4-8
    g_x, g_f = s_x.copy(), s_f                        # best over restarts
    history = np.empty(max_iter)
    quiet = 0                                         # swarm best unchanged
    idle = 0                                          # overall best unchanged
    it = 0
    w0, w1 = w
    for it in range(1, max_iter + 1):
        history[it - 1] = g_f
        if it == max_iter or (patience is not None and idle >= patience):  # line 9
            break
        if stall is not None and quiet >= stall:
            x, v, f = fresh(None)
            best_x, best_f = x.copy(), f.copy()
            k = int(np.argmin(f))
            s_x, s_f = x[k].copy(), float(f[k])
            quiet = 0
            if s_f < g_f:
                g_x, g_f = s_x.copy(), s_f
                idle = 0
        inertia = w0 + (w1 - w0) * (it - 1) / max(max_iter - 2, 1)
        r1 = rng.random(shape)
        r2 = rng.random(shape)
        v = chi * (inertia * v + c1 * r1 * (best_x - x) + c2 * r2 * (s_x - x))  # Eq. 4.16
        v = np.clip(v, -M, M)
        x = np.clip(np.rint(x + v), 0, M)             # Eq. 4.17 and line 14
        f = fit(x)                                    # line 3
        better = f < best_f
        best_x[better], best_f[better] = x[better], f[better]
        k = int(np.argmin(f))
        quiet = 0 if f[k] < s_f else quiet + 1
        if f[k] <= s_f:                               # line 5
            s_x, s_f = x[k].copy(), float(f[k])
        idle += 1
        if s_f < g_f:
            g_x, g_f = s_x.copy(), s_f
            idle = 0
    particle = g_x.astype(int)
    ev = evaluate(problem, particle, objective=objective, member_cost=member_cost)
    feasible = bool(ev.faults[0] == 0)
    mission = float(np.nanmax(ev.time[0])) if feasible and M else (0.0 if feasible else np.inf)
    return GlobalSolution(particle, feasible, float(ev.objective[0]), mission,
                          assignments(problem, particle), it, history[:it].copy())


def pso(
    required: Sequence[float] | np.ndarray,
    candidates: Iterable[Candidate],
    *,
    seed: Seed = None,
    swarm: int = 40,
    max_iter: int = 5000,
    stall: int | None = 100,
    patience: int | None = 500,
    member_cost: float = 1e-3,
) -> Coalition | None:
    """One coalition by PSO: Algorithm 4.4 with a single target.

    The particle has one entry per candidate (1 = join, 0 = keep searching)
    and the fitness is the coalition time plus ``member_cost`` per member, so
    among coalitions with the same time the smaller is preferred.

    Parameters
    ----------
    required : array_like, shape (m,)
        Target requirement ``R^T``.
    candidates : iterable of (uav_id, resources, eta)
        As for :func:`desim.agents.coalition.ptcfa`; ETA in s.
    seed : None, int or numpy.random.Generator
    swarm, max_iter, stall, patience
        As for :func:`solve_global` (here the search stops once the best has
        not improved for ``patience`` iterations).
    member_cost : float, s
        Cost per member added to the coalition time.

    Returns
    -------
    (members, coalition_time) or None
        Members in ascending ETA (then input) order and their largest ETA in
        s; ``([], 0.0)`` when nothing is required; None when the candidates
        cannot cover the requirement or the swarm found no covering coalition.

    Examples
    --------
    >>> table = [("U1", (2, 1), 123), ("U2", (1, 3), 47), ("U3", (1, 1), 63),
    ...          ("U4", (2, 0), 172), ("U5", (3, 2), 207), ("U6", (0, 2), 96)]
    >>> pso((5, 3), table, seed=1)
    (['U2', 'U1', 'U4'], 172.0)
    """
    p = pool(required, candidates)
    if not p.required.any():
        return [], 0.0
    if not p.ids or not covers(p.resources.sum(axis=0), p.required):
        return None
    problem = GlobalProblem(p.resources, p.required[None], p.eta[:, None],
                            np.zeros((len(p.ids), 1, 1)))
    sol = solve_global(problem, seed=seed, swarm=swarm, max_iter=max_iter, stall=stall,
                       patience=patience, member_cost=member_cost)
    if not sol.feasible:
        return None
    chosen = np.flatnonzero(sol.particle[:, 0] == 1)
    chosen = chosen[np.argsort(p.eta[chosen], kind="stable")]
    ids: list[Hashable] = [p.ids[k] for k in chosen]
    return ids, float(p.eta[chosen].max())
