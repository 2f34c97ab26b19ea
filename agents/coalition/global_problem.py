"""The global coalition problem of 4.4 and its particle encoding, Eq. (4.18).

With every UAV and target known beforehand, the coalitions for all targets
and the order of prosecution are chosen at once. A particle is an integer
matrix ``X`` of shape ``(N, M)`` (Eq. 4.18 lays it out row by row): ``X[i, s]``
is the target UAV ``U_{i+1}`` prosecutes in its ``s``-th sequence, ``1..M``,
or 0 for search.

Evaluation (``evaluateSwarm`` of Algorithm 4.4, vectorised over particles)
----------------------------------------------------------------------------
For each sequence ``s = 1..M`` and each target ``T_j`` named in it, the UAVs
naming ``T_j`` in sequence ``s`` are its coalition. The coalition is formed if
``T_j`` was not assigned in an earlier sequence and the members' *remaining*
resources cover ``R^{T_j}``; its coalition time is the largest member ETA,
where a member's ETA is the coalition time of its previous target (0 if none)
plus its travel time from there (from its start pose if none). Members then
spend resources greedily in UAV order (:func:`~desim.agents.coalition.consumption`)
and wait at ``T_j`` until the coalition time. Within one sequence a UAV names
one target, so coalitions of one sequence are disjoint and their order does
not matter.

The fitness is the sum of coalition times (line 31; the sum over targets of
Eq. 4.4), or the largest one (the mission time of Table 4.3) with
``objective="max"``, plus ``member_cost`` seconds per UAV-target assignment.

Choices where the thesis is loose:

* Lines 36, 39 and 45 give an infeasible particle an infinite cost; here each
  fault (a coalition short of resources, a target named again after it was
  assigned, a target left unassigned at the end; a target whose only
  coalition was short counts twice) adds a constant larger than any feasible
  fitness, so infeasible particles are ranked by how far they are from
  feasibility and the swarm has a gradient to follow. A particle is feasible
  exactly when it has no fault. (Lines 25 and 44 are read as "while not
  empty" and "if not all targets are assigned".)
* A coalition member that holds none of what is still needed still flies to
  the target (the particle says so); such particles only score worse.
* Travel times come from :meth:`GlobalProblem.from_geometry` as minimum-radius
  roundabout times (Eqs. 4.14/4.15): start pose to each target, and target to
  target leaving ``T_j`` with the heading the UAV would have on arriving at
  ``T_j`` straight from its start (exact for the first leg of a chain, an
  approximation for later legs, whose arrival heading depends on the route).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

import numpy as np

from desim.agents.coalition.ptcfa import min_time_coalition, prune
from desim.agents.coalition.resources import Pool, consumption
from desim.agents.strike.roundabout import roundabout_path

Objective = Literal["sum", "max"]


@dataclass(frozen=True)
class GlobalProblem:
    """Known UAVs and targets, with every travel time precomputed.

    Attributes
    ----------
    resources : ndarray, shape (N, n)
        Initial UAV resource vectors (Eq. 4.1).
    required : ndarray, shape (M, n)
        Target requirement vectors (Eq. 4.2).
    eta_start : ndarray, shape (N, M), s
        Travel time of each UAV from its start to each target.
    eta_leg : ndarray, shape (N, M, M), s
        ``eta_leg[i, j, k]``: travel time of UAV ``i`` from target ``j`` to ``k``.
    uav_ids, target_ids : tuple
        Names used in solutions; default ``1..N`` and ``1..M``.
    """

    resources: np.ndarray
    required: np.ndarray
    eta_start: np.ndarray
    eta_leg: np.ndarray
    uav_ids: tuple[Hashable, ...] = field(default=())
    target_ids: tuple[Hashable, ...] = field(default=())

    def __post_init__(self) -> None:
        res = np.atleast_2d(np.asarray(self.resources, dtype=float))
        req = np.atleast_2d(np.asarray(self.required, dtype=float))
        n = max(res.shape[1], req.shape[1])
        res = np.pad(res, ((0, 0), (0, n - res.shape[1])))
        req = np.pad(req, ((0, 0), (0, n - req.shape[1])))
        N, M = res.shape[0], req.shape[0]
        start = np.asarray(self.eta_start, dtype=float).reshape(N, M)
        leg = np.asarray(self.eta_leg, dtype=float).reshape(N, M, M)
        for name, a in (("resources", res), ("required", req),
                        ("eta_start", start), ("eta_leg", leg)):
            if not np.all(np.isfinite(a)) or np.any(a < 0.0):
                raise ValueError(f"{name} must hold finite non-negative numbers")
        uav_ids = tuple(self.uav_ids) or tuple(range(1, N + 1))
        target_ids = tuple(self.target_ids) or tuple(range(1, M + 1))
        if len(uav_ids) != N or len(target_ids) != M:
            raise ValueError("uav_ids and target_ids must name every UAV and target")
        for name, value in (("resources", res), ("required", req), ("eta_start", start),
                            ("eta_leg", leg), ("uav_ids", uav_ids),
                            ("target_ids", target_ids)):
            object.__setattr__(self, name, value)

    @property
    def n_uavs(self) -> int:
        """N."""
        return self.resources.shape[0]

    @property
    def n_targets(self) -> int:
        """M."""
        return self.required.shape[0]

    @classmethod
    def from_geometry(
        cls,
        uav_position: np.ndarray,
        uav_heading: np.ndarray,
        uav_speed: np.ndarray | float,
        min_radius: np.ndarray | float,
        resources: np.ndarray,
        target_position: np.ndarray,
        required: np.ndarray,
        *,
        uav_ids: Sequence[Hashable] = (),
        target_ids: Sequence[Hashable] = (),
    ) -> GlobalProblem:
        """Build the problem from poses, with roundabout travel times (Eqs. 4.14/4.15).

        Parameters
        ----------
        uav_position : array_like, shape (N, 2), m
        uav_heading : array_like, shape (N,), rad
            Counter-clockwise from +x.
        uav_speed : array_like, shape (N,) or scalar, m/s
        min_radius : array_like, shape (N,) or scalar, m
        resources : array_like, shape (N, n)
        target_position : array_like, shape (M, 2), m
        required : array_like, shape (M, n)
        uav_ids, target_ids : sequence, optional

        Returns
        -------
        GlobalProblem
        """
        p = np.asarray(uav_position, dtype=float).reshape(-1, 2)
        t = np.asarray(target_position, dtype=float).reshape(-1, 2)
        N = p.shape[0]
        psi = np.broadcast_to(np.asarray(uav_heading, dtype=float), (N,))
        v = np.broadcast_to(np.asarray(uav_speed, dtype=float), (N,))
        R = np.broadcast_to(np.asarray(min_radius, dtype=float), (N,))
        first = roundabout_path(p[:, None, :], psi[:, None], R[:, None], t[None, :, :])
        start = first.length / v[:, None]
        leg = roundabout_path(t[None, :, None, :], first.exit_heading[:, :, None],
                              R[:, None, None], t[None, None, :, :]).length / v[:, None, None]
        return cls(resources, required, start, leg, tuple(uav_ids), tuple(target_ids))


class Evaluation(NamedTuple):
    """Algorithm 4.4's ``evaluateSwarm`` for a stack of particles.

    Attributes
    ----------
    fitness : ndarray, shape (P,)
        Objective plus the fault penalty; what the swarm minimises.
    objective : ndarray, shape (P,), s
        Sum (or max) of coalition times of the coalitions formed, plus the
        member cost.
    faults : ndarray of int, shape (P,)
        Number of faults; 0 means feasible.
    time : ndarray, shape (P, M), s
        Coalition time of each target, NaN if not assigned.
    sequence : ndarray of int, shape (P, M)
        Sequence (1-based) in which each target is prosecuted, 0 if not.
    members : ndarray of bool, shape (P, N, M)
        ``members[p, i, j]``: UAV ``i`` is in the coalition for target ``j``.
    """

    fitness: np.ndarray
    objective: np.ndarray
    faults: np.ndarray
    time: np.ndarray
    sequence: np.ndarray
    members: np.ndarray


def fault_penalty(problem: GlobalProblem, member_cost: float = 0.0) -> float:
    """Penalty per fault: larger than the fitness of any feasible particle, s."""
    N, M = problem.n_uavs, problem.n_targets
    longest = max(float(problem.eta_start.max(initial=0.0)),
                  float(problem.eta_leg.max(initial=0.0)))
    return 2.0 * (M * M * longest + member_cost * N * M) + 1.0


def evaluate(
    problem: GlobalProblem,
    particles: np.ndarray,
    *,
    objective: Objective = "sum",
    member_cost: float = 0.0,
) -> Evaluation:
    """Evaluate particles (Algorithm 4.4, lines 17-50), vectorised.

    Parameters
    ----------
    problem : GlobalProblem
    particles : array_like of int, shape (P, N, M) or (N, M)
        Entries in ``0..M`` (0 = search, ``j`` = target ``j``).
    objective : {"sum", "max"}
        Sum of coalition times (Algorithm 4.4) or the largest one.
    member_cost : float, s
        Added per UAV-target assignment (0 in Algorithm 4.4).

    Returns
    -------
    Evaluation
        With a leading particle axis (length 1 for a single particle).
    """
    X = np.asarray(particles)
    if X.ndim == 2:
        X = X[None]
    N, M = problem.n_uavs, problem.n_targets
    if X.shape[1:] != (N, M):
        raise ValueError(f"particles must have shape (P, {N}, {M}), got {X.shape}")
    if np.any(X < 0) or np.any(X > M):
        raise ValueError(f"particle entries must lie in 0..{M}")
    if objective not in ("sum", "max"):
        raise ValueError(f"objective must be 'sum' or 'max', got {objective!r}")
    P = X.shape[0]
    uav = np.arange(N)
    targets = np.arange(1, M + 1)
    res = np.broadcast_to(problem.resources, (P, *problem.resources.shape)).copy()
    req = problem.required                                    # (M, n)
    ready = np.zeros((P, N))
    last = np.full((P, N), -1)
    assigned = np.zeros((P, M), dtype=bool)
    faults = np.zeros(P, dtype=int)
    total = np.zeros(P)
    worst = np.zeros(P)
    n_members = np.zeros(P)
    time = np.full((P, M), np.nan)
    sequence = np.zeros((P, M), dtype=int)
    members = np.zeros((P, N, M), dtype=bool)
    for s in range(M):
        H = X[:, :, s, None] == targets                       # (P, N, M)
        named = H.any(axis=1)                                 # (P, M)
        faults += (named & assigned).sum(axis=1)              # line 39
        active = named & ~assigned
        legs = np.where((last < 0)[..., None], problem.eta_start[None],
                        problem.eta_leg[uav[None, :], np.maximum(last, 0)])
        eta = ready[..., None] + legs                         # (P, N, M)
        inside = H & active[:, None, :]
        ctime = np.where(inside, eta, -np.inf).max(axis=1)    # line 31, (P, M)
        pooled = np.einsum("pij,pik->pjk", inside.astype(float), res)
        formed = active & np.all(pooled >= req[None], axis=2)  # line 30
        faults += (active & ~formed).sum(axis=1)              # line 36
        member = inside & formed[:, None, :]                  # (P, N, M)
        ctime_f = np.where(formed, ctime, 0.0)
        total += ctime_f.sum(axis=1)
        worst = np.maximum(worst, ctime_f.max(axis=1))
        n_members += member.sum(axis=(1, 2))
        time = np.where(formed, ctime, time)
        sequence = np.where(formed, s + 1, sequence)
        members |= member
        assigned |= formed                                    # line 32
        # Line 33: members spend resources greedily in UAV order.
        given = member[..., None] * res[:, :, None, :]        # (P, N, M, n)
        before = np.cumsum(given, axis=1) - given
        spent = np.clip(req[None, None] - before, 0.0, given).sum(axis=2)
        res -= spent
        busy = member.any(axis=2)
        which = member.argmax(axis=2)
        ready = np.where(busy, np.take_along_axis(ctime_f, which, axis=1), ready)
        last = np.where(busy, which, last)
    faults += (~assigned).sum(axis=1)                         # line 45
    value = (total if objective == "sum" else worst) + member_cost * n_members
    fitness = value + fault_penalty(problem, member_cost) * faults
    return Evaluation(fitness, value, faults, time, sequence, members)


class Assignment(NamedTuple):
    """One coalition of a global solution.

    Attributes
    ----------
    target : hashable
        Target id.
    sequence : int
        Sequence (1-based) in which its coalition strikes.
    members : tuple
        UAV ids, in UAV order.
    coalition_time : float, s
        Strike time, measured from the start of the mission.
    """

    target: Hashable
    sequence: int
    members: tuple[Hashable, ...]
    coalition_time: float


def assignments(problem: GlobalProblem, particle: np.ndarray) -> tuple[Assignment, ...]:
    """Coalitions a particle forms, in strike order (sequence, then time)."""
    ev = evaluate(problem, particle)
    out = []
    for j in range(problem.n_targets):
        if ev.sequence[0, j] == 0:
            continue
        ids = tuple(problem.uav_ids[i] for i in np.flatnonzero(ev.members[0, :, j]))
        out.append(Assignment(problem.target_ids[j], int(ev.sequence[0, j]), ids,
                              float(ev.time[0, j])))
    out.sort(key=lambda a: (a.sequence, a.coalition_time))
    return tuple(out)


def to_records(items: Sequence[Assignment]) -> list[dict[str, Any]]:
    """Flat rows (one per target and member) for ``pandas.DataFrame``."""
    return [
        {"target": a.target, "sequence": a.sequence, "uav": u,
         "coalition_time": a.coalition_time}
        for a in items for u in a.members
    ]


def greedy_particle(problem: GlobalProblem) -> np.ndarray:
    """A particle built by PTCFA target by target, earliest coalition first.

    Repeatedly, for every target not yet assigned, PTCFA (Algorithms 4.1 +
    4.2) picks a coalition from the UAVs' remaining resources and current
    ETAs (previous coalition time plus travel); the target whose coalition
    strikes first is assigned, in the first sequence free for all its
    members. Stops when every target is assigned or none can be.

    Returns
    -------
    ndarray of int, shape (N, M)
        Feasible when every target could be assigned.
    """
    N, M = problem.n_uavs, problem.n_targets
    X = np.zeros((N, M), dtype=int)
    res = problem.resources.copy()
    ready = np.zeros(N)
    last = np.full(N, -1)
    used = np.zeros(N, dtype=int)                 # sequences taken per UAV
    left = set(range(M))
    uav = np.arange(N)
    while left:
        legs = np.where((last < 0)[:, None], problem.eta_start,
                        problem.eta_leg[uav, np.maximum(last, 0)])
        eta = ready[:, None] + legs               # (N, M)
        best = None
        for j in sorted(left):
            pool = Pool(list(range(N)), res, eta[:, j], problem.required[j])
            stage1 = min_time_coalition(pool)
            if stage1 is None:
                continue
            # A target that needs nothing still needs someone to strike it.
            members = np.sort(prune(pool, stage1)) if pool.required.any() else stage1[:1]
            tau = float(eta[members, j].max())
            if best is None or tau < best[0]:
                best = (tau, j, members)
        if best is None:
            break
        tau, j, members = best
        seq = int(used[members].max())
        X[members, seq] = j + 1
        used[members] = seq + 1
        res[members] -= consumption(problem.required[j], res[members])
        ready[members] = tau
        last[members] = j
        left.discard(j)
    return X
