"""The leader (a SimPy process per detection, 5.2.2).

S1: it holds every required resource and is free: it strikes alone at once.
S2: it floods a request with the go-ahead time ``tau_G``, collects proposals
until the proposal deadline, adds itself when it can help, runs the coalition
algorithm, and ``decide`` seconds later floods the decision (empty when
infeasible: it then retries after ``retry`` s while it still sees the target,
and forgets it otherwise). A moving target about to reach the boundary is
followed first, until its course keeps it ``margin`` inside (5.5.3).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from desim.agents.coalition import consumption, form_coalition
from desim.agents.mission.plans import Plan
from desim.agents.mission.state import SEARCH, to_track
from desim.agents.mission.timing import late
from desim.agents.strike.intercept import region_exit
from desim.agents.targets import MANOEUVRING, STATIONARY
from desim.network.messages import Decision, Request
from desim.network.timing import exact_delay

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.protocol import Mission


class Leader:
    """The leader's part of :class:`~desim.agents.mission.protocol.Mission`."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission

    def lead(self, uid: int, tid: int):  # a SimPy process
        """Lead the prosecution of ``tid`` by ``uid`` (S1 or S2), retrying while it sees it."""
        m = self.m
        env, f, tg, tm = m.world.env, m.world.fleet, m.targets, m.timing
        try:
            while True:
                k = tg.index(tid)
                if not tg.alive[k] or m.taken(uid, tid):
                    return
                t0 = env.now
                req = tg.remaining[k].copy()
                s = f.slot(uid)
                pos, vel = tg.pos[k].copy(), tg.vel[k].copy()
                if (tg.motion[k] != STATIONARY and m.margin > 0
                        and tg.speed[k] * region_exit(pos, vel, tg.region.bounds)
                        < m.margin):
                    # 5.5.3: a moving target about to reach the boundary turns at random
                    # there; follow it until its course keeps it `margin` m inside
                    if f.phase[s] == SEARCH:
                        to_track(f, s)
                        m.watching[uid] = tid
                    yield env.timeout(exact_delay(env.now, env.now + tm.update_every))
                    if not m.sees(uid, tid):
                        return
                    continue
                m.tracker.stop_watching(uid)
                if f.phase[s] == SEARCH and np.all(f.resources[s, : req.size] >= req):
                    eta = m.eta(uid, tid, t0, pos, vel)
                    if math.isfinite(eta):
                        self.decided(uid, tid, t0, [uid], eta, 1, s1=True)
                        return
                go_ahead = tm.go_ahead(t0)
                msg = m.radio.broadcast(uid, Request(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    target_pos=(*pos, 0.0), target_vel=(*vel, 0.0), required=tuple(req),
                    token=uid, t_detect=t0))
                m.attempts += 1
                m.trace("coalition_request", uav=uid, target=tid, msg=msg, origin=uid,
                        mtype="request", data={"go_ahead": go_ahead, "required": req.tolist()})
                key = (uid, tid, go_ahead)
                m.proposals[key] = []
                # LATE: proposals arriving exactly at the deadline are still counted
                yield late(env, tm.close(t0))
                cands = [(p.origin, p.resources, p.eta) for p in m.proposals.pop(key)]
                if f.phase[s] == SEARCH and np.any((f.resources[s, : req.size] > 0) & (req > 0)):
                    own = m.eta(uid, tid, go_ahead, pos, vel)
                    cands.append((uid, tuple(f.resources[s]), own))
                c0 = time.perf_counter()
                result = form_coalition(m.algorithm, req, cands, **self._algo_kwargs())
                m.compute_s.append(time.perf_counter() - c0)
                yield env.timeout(exact_delay(env.now, env.now + tm.decide))
                members, ctime = (list(result[0]), float(result[1])) if result else ([], None)
                m.radio.broadcast(uid, Decision(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    members=tuple(int(x) for x in members), coalition_time=ctime))
                if result:
                    self.decided(uid, tid, go_ahead, members, ctime, len(cands))
                    return
                m.trace("coalition_decision", uav=uid, target=tid, origin=uid,
                        data={"members": [], "coalition_time": None, "candidates": len(cands)})
                yield env.timeout(tm.retry)
                if not m.sees(uid, tid):
                    return  # out of sensor range: forget the target
        finally:
            m.leading.pop(uid, None)
            m.tracker.stop_watching(uid)

    def _algo_kwargs(self) -> dict[str, Any]:
        return {"seed": self.m.rng} if self.m.algorithm == "pso" else {}

    def decided(self, leader: int, tid: int, go_ahead: float, members: list[int],
                ctime: float, n_cands: int, *, s1: bool = False) -> None:
        """Record a feasible coalition and commit the members the leader can reach locally.

        (Wall-clock compute times stay out of the trace, which must be the same
        for the same seed; they are summarised in ``mean_coalition_compute_s``.)
        """
        m = self.m
        f, tg = m.world.fleet, m.targets
        k = tg.index(tid)
        res = np.array([f.resources[f.slot(x)] for x in members])
        spend = consumption(tg.remaining[k], res)
        plan = Plan(tid, leader, go_ahead, go_ahead + ctime,
                    {int(x): spend[i] for i, x in enumerate(members)}, tuple(members))
        m.plans[(tid, go_ahead)] = plan
        m.formed += 1
        m.knowledge.mark(leader, tid, plan.strike_t)
        m.trace("coalition_decision", uav=leader, target=tid, origin=leader,
                data={"members": [int(x) for x in members], "coalition_time": ctime,
                      "go_ahead": go_ahead, "strike_t": plan.strike_t,
                      "candidates": n_cands, "alone": s1})
        if leader in plan.members:
            m.member.commit(leader, plan)
        if tg.motion[k] == MANOEUVRING:
            s = f.slot(leader)
            if leader not in plan.members and f.phase[s] == SEARCH:
                to_track(f, s, tg.pos[k])  # follow it until a member sees it
                m.tracking[leader] = plan
            m.world.env.process(m.tracker.track(leader, plan))
