"""The global solution (4.4): every known stationary target assigned at once by PSO."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.coalition import GlobalProblem, consumption, solve_global
from desim.agents.mission.plans import Plan

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.protocol import Mission


def plan_globally(m: Mission, *, max_iter: int = 5000) -> None:
    """Assign every (known, stationary) target at once with the PSO of Algorithm 4.4.

    Every UAV then flies its assignments in sequence: each coalition strikes at
    the coalition time the global solution gives, each member leaving for its
    next target right after its strike. No detection or request is needed, so
    none is traced; each coalition is traced as a ``coalition_decision`` with
    ``data.global = true`` at t = 0.

    When no feasible assignment exists (the fleet's resources cannot cover the
    targets), the mission is abandoned as 4.5.2 scores it: one empty
    ``coalition_decision`` is traced, no target is struck, and the mission runs
    to its duration with 0 % completed.
    """
    f, tg = m.world.fleet, m.targets
    slots = f.live()
    ids = [int(u) for u in f.ids[slots]]
    problem = GlobalProblem.from_geometry(
        f.pos[slots, :2], f.heading[slots], f.speed[slots], f.r_min[slots],
        f.resources[slots], tg.pos, tg.requires, uav_ids=ids,
        target_ids=[int(t) for t in tg.ids])
    c0 = time.perf_counter()
    sol = solve_global(problem, seed=m.rng, max_iter=max_iter)
    m.compute_s.append(time.perf_counter() - c0)
    if not sol.feasible:  # 4.5.2: "the percentage mission accomplished is 0%"
        m.trace("coalition_decision", data={"members": [], "global": True,
                                            "coalition_time": None})
        m.global_plan = True
        return
    left = {u: f.resources[f.slot(u)].copy() for u in ids}
    for a in sol.assignments:  # in strike order
        members = [int(x) for x in a.members]
        k = tg.index(int(a.target))
        spend = consumption(tg.requires[k], np.array([left[x] for x in members]))
        for i, x in enumerate(members):
            left[x] = left[x] - spend[i]
        plan = Plan(int(a.target), members[0], 0.0, float(a.coalition_time),
                    {x: spend[i] for i, x in enumerate(members)}, tuple(members),
                    id=m.new_plan_id(),
                    committed=set(members))  # assigned by the plan itself, no message
        m.formed += 1
        for x in members:
            m.queue.setdefault(x, []).append(plan)
        m.trace("coalition_decision", target=plan.target,
                data={"members": members, "coalition_time": plan.strike_t,
                      "strike_t": plan.strike_t, "sequence": int(a.sequence), "global": True,
                      **plan.ids})
    m.global_plan = True
    for x, queue in m.queue.items():
        m.member.commit(x, queue.pop(0))
