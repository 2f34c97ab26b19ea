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
from desim.network.messages import Confirm, Decision, Request
from desim.network.timing import deadline, exact_delay

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.protocol import Mission


class Leader:
    """The leader's part of :class:`~desim.agents.mission.protocol.Mission`."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission

    def lead(self, uid: int, tid: int):  # a SimPy process
        """Lead the prosecution of ``tid`` by ``uid`` (S1 or S2), retrying while it sees it.

        Every way the leader stops is a ``give_up`` row (``data.reason``:
        ``target_destroyed``, ``taken`` when it learnt of another coalition,
        ``out_of_sensor_range``), unless it formed a coalition.
        """
        m = self.m
        env, f, tg, tm = m.world.env, m.world.fleet, m.targets, m.timing
        request = -1
        try:
            while True:
                k = tg.index(tid)
                if not tg.alive[k] or m.taken(uid, tid):
                    self._give_up(uid, tid, request,
                                  "target_destroyed" if not tg.alive[k] else "taken")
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
                        self._give_up(uid, tid, request, "out_of_sensor_range")
                        return
                    continue
                m.tracker.stop_watching(uid)
                if f.phase[s] == SEARCH and np.all(f.resources[s, : req.size] >= req):
                    eta = m.eta(uid, tid, t0, pos, vel, t0)
                    if math.isfinite(eta):
                        self.decided(uid, tid, t0, [uid], eta, 1, s1=True)
                        return
                go_ahead = tm.go_ahead(t0)
                request = m.radio.broadcast(uid, Request(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    target_pos=(*pos, 0.0), target_vel=(*vel, 0.0), required=tuple(req),
                    token=uid, t_detect=t0))
                m.attempts += 1
                m.trace("coalition_request", uav=uid, target=tid, msg=request, origin=uid,
                        mtype="request", data={"go_ahead": go_ahead, "required": req.tolist(),
                                               "request": request})
                m.proposals[request] = []
                # LATE: proposals arriving exactly at the deadline are still counted
                yield late(env, deadline(tm.close(t0)))
                cands = [(p.origin, p.resources, p.eta) for p in m.proposals.pop(request)]
                if f.phase[s] == SEARCH and np.any((f.resources[s, : req.size] > 0) & (req > 0)):
                    own = m.eta(uid, tid, go_ahead, pos, vel, t0)
                    cands.append((uid, tuple(f.resources[s]), own))
                    m.offered.add(uid)  # not free for other requests until the decision
                c0 = time.perf_counter()
                result = form_coalition(m.algorithm, req, cands, **self._algo_kwargs())
                m.compute_s.append(time.perf_counter() - c0)
                # on the grid: with hop_delay 0 the decision goes out at the go-ahead
                # itself, and close + 0.4 ns + decide may be an ulp past it
                decide_t = max(env.now, deadline(tm.close(t0) + tm.decide))
                yield env.timeout(exact_delay(env.now, decide_t))
                members, ctime = (list(result[0]), float(result[1])) if result else ([], None)
                decision = m.radio.broadcast(uid, Decision(
                    origin=uid, go_ahead=go_ahead, hmax=tm.hmax, target=tid,
                    members=tuple(int(x) for x in members), coalition_time=ctime,
                    request=request))
                m.offered.discard(uid)
                if result:
                    plan = self.decided(uid, tid, go_ahead, members, ctime, len(cands),
                                        request=request, decision=decision)
                    if not tm.confirm:
                        return
                    confirmed = yield from self._confirm(plan, cands, req, t0)
                    if confirmed:
                        return
                else:
                    m.trace("coalition_decision", uav=uid, target=tid, msg=decision,
                            origin=uid, mtype="decision",
                            data={"members": [], "coalition_time": None,
                                  "candidates": len(cands), "request": request})
                yield env.timeout(tm.retry)
                if tg.alive[tg.index(tid)] and not m.sees(uid, tid):
                    self._give_up(uid, tid, request, "out_of_sensor_range")
                    return  # out of sensor range: forget the target
        finally:
            m.leading.pop(uid, None)
            m.offered.discard(uid)
            m.tracker.stop_watching(uid)

    def _give_up(self, uid: int, tid: int, request: int, reason: str) -> None:
        self.m.trace("give_up", uav=uid, target=tid, data={"reason": reason, "request": request})

    def _confirm(self, plan: Plan, cands: list, req: np.ndarray, t0: float):
        """The confirmation round (``coalition.confirm``): wait for the members'
        acknowledgements; with all of them, confirm; else re-plan among those who
        answered, or cancel. Returns whether a coalition was confirmed."""
        m = self.m
        env, tm = m.world.env, m.timing
        yield late(env, deadline(tm.acks_due(t0)))
        plan.acks_closed = True
        uid, tid = plan.leader, plan.target
        if uid in plan.members:
            plan.acked.add(uid)  # the leader needs no message to itself
        missing = [x for x in plan.members if x not in plan.acked]
        replanned = False
        if missing:
            left = [c for c in cands if c[0] in plan.acked]
            k = m.targets.index(tid)
            result = form_coalition(m.algorithm, req, left, **self._algo_kwargs()) \
                if left and m.targets.alive[k] else None
            if result:
                members, ctime = [int(x) for x in result[0]], float(result[1])
                self._replan(plan, members, ctime)
                replanned = True
            else:
                msg = m.radio.broadcast(uid, Confirm(origin=uid, go_ahead=plan.go_ahead,
                                                     hmax=tm.hmax, target=tid,
                                                     request=plan.request))
                m.trace("coalition_cancel", uav=uid, target=tid, msg=msg, origin=uid,
                        mtype="confirm",
                        data={**plan.ids, "missing": missing, "acked": sorted(plan.acked)})
                plan.cancelled = True
                m.cancelled += 1
                m.knowledge.forget(uid, tid)
                return False
        msg = m.radio.broadcast(uid, Confirm(
            origin=uid, go_ahead=plan.go_ahead, hmax=tm.hmax, target=tid,
            members=plan.members, coalition_time=plan.strike_t - plan.go_ahead,
            request=plan.request))
        m.trace("coalition_confirm", uav=uid, target=tid, msg=msg, origin=uid, mtype="confirm",
                data={**plan.ids, "members": list(plan.members),
                      "strike_t": plan.strike_t, "replanned": replanned, "missing": missing})
        if uid in plan.members:
            m.member.commit(uid, plan)
        return True

    def _replan(self, plan: Plan, members: list[int], ctime: float) -> None:
        """Make ``plan`` the coalition of ``members`` striking ``ctime`` after its go-ahead."""
        m = self.m
        f, tg = m.world.fleet, m.targets
        k = tg.index(plan.target)
        res = np.array([f.resources[f.slot(x)] for x in members])
        spend = consumption(tg.remaining[k], res)
        plan.members = tuple(members)
        plan.spend = {x: spend[i] for i, x in enumerate(members)}
        plan.strike_t = plan.go_ahead + ctime

    def _algo_kwargs(self) -> dict[str, Any]:
        return {"seed": self.m.rng} if self.m.algorithm == "pso" else {}

    def decided(self, leader: int, tid: int, go_ahead: float, members: list[int],
                ctime: float, n_cands: int, *, s1: bool = False, request: int = -1,
                decision: int = -1) -> Plan:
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
                    {int(x): spend[i] for i, x in enumerate(members)}, tuple(members),
                    id=m.new_plan_id(), request=request, decision=decision)
        if request >= 0:
            m.plans[request] = plan
        m.formed += 1
        m.knowledge.mark(leader, tid, plan.strike_t)
        m.trace("coalition_decision", uav=leader, target=tid, origin=leader,
                msg=decision, mtype="decision" if decision >= 0 else "",
                data={"members": [int(x) for x in members], "coalition_time": ctime,
                      "go_ahead": go_ahead, "strike_t": plan.strike_t,
                      "candidates": n_cands, "alone": s1, **plan.ids})
        if leader in plan.members and not (m.timing.confirm and not s1):
            m.member.commit(leader, plan)
        if tg.motion[k] == MANOEUVRING:
            s = f.slot(leader)
            if leader not in plan.members and f.phase[s] == SEARCH:
                to_track(f, s, tg.pos[k])  # follow it until a member sees it
                m.tracking[leader] = plan
            m.world.env.process(m.tracker.track(leader, plan))
        return plan
