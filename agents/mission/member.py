"""The members: answering a request, hearing the decision, the go-ahead (5.2.2, 4.3).

A free UAV with any required resource that predicts staying in range of the
sender until ``tau_G`` waits ``window`` seconds after first hearing a request,
answers the leader with the highest token (its id) with its ETA from its
go-ahead location and its resources, and flies straight until the decision.
Chosen: it keeps straight until ``tau_G`` and then flies the strike path; not
chosen or no decision by ``tau_G``: it goes back to searching. A UAV in a
coalition can lead another but not join it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.mission.state import (
    COMMITTED,
    HOLD,
    SEARCH,
    to_committed,
    to_hold,
    to_search,
    to_strike,
)
from desim.agents.mission.timing import late
from desim.agents.strike.roundabout import roundabout_path
from desim.agents.strike.simultaneous import strike_radius
from desim.agents.targets import CONSTANT, MANOEUVRING
from desim.network.messages import Decision, Delivery, Proposal, Request

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.plans import Plan
    from desim.agents.mission.protocol import Mission


class Member:
    """The members' part of :class:`~desim.agents.mission.protocol.Mission`."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission
        self.pending: defaultdict[int, list[Delivery]] = defaultdict(list)

    def free_helper(self, uid: int, req: np.ndarray) -> bool:
        """Whether ``uid`` is searching and holds some of ``req``."""
        f = self.m.world.fleet
        try:
            s = f.slot(uid)
        except KeyError:
            return False
        return bool(f.phase[s] == SEARCH
                    and np.any((f.resources[s, : req.size] > 0) & (req > 0)))

    def heard_request(self, d: Delivery) -> None:
        """A request reached ``d.uav``: queue it for the answer ``window`` s after the first."""
        m: Request = d.message  # type: ignore[assignment]
        if d.uav == m.origin or not self.free_helper(d.uav, np.asarray(m.required)):
            return
        if not self.m.radio.predicts_in_range(d.uav, d.sender, m.go_ahead):
            return
        first = not self.pending[d.uav]
        self.pending[d.uav].append(d)
        if first:
            self.m.world.env.process(self.answer(d.uav))

    def heard_proposal(self, d: Delivery) -> None:
        """A proposal reached its leader before the deadline: keep it."""
        m: Proposal = d.message  # type: ignore[assignment]
        box = self.m.proposals.get((m.leader, m.target, m.go_ahead))
        if box is not None and d.uav == m.leader:
            box.append(m)

    def answer(self, uid: int):  # a SimPy process
        """Answer the best request heard in the window, then hold until the go-ahead."""
        mi = self.m
        env, f = mi.world.env, mi.world.fleet
        yield env.timeout(mi.timing.window)
        heard = [d for d in self.pending.pop(uid, []) if d.message.go_ahead >= env.now]
        if not heard or not self.free_helper(uid, np.asarray(heard[0].message.required)):
            return
        best: Request = max((d.message for d in heard), key=lambda r: r.token)  # type: ignore
        pos = np.asarray(best.target_pos[:2])
        vel = np.asarray(best.target_vel[:2])
        eta = mi.eta(uid, best.target, best.go_ahead, pos, vel)
        if not math.isfinite(eta):
            return
        s = f.slot(uid)
        res = tuple(float(x) for x in f.resources[s])
        msg = mi.radio.broadcast(uid, Proposal(
            origin=uid, go_ahead=best.go_ahead, hmax=best.hmax, leader=best.origin,
            target=best.target, resources=res, eta=eta))
        mi.trace("proposal", uav=uid, other=best.origin, target=best.target, msg=msg,
                 origin=uid, mtype="proposal", data={"eta": eta, "resources": list(res)})
        to_hold(f, s, best.target, best.go_ahead)
        yield late(env, best.go_ahead)  # after a decision arriving exactly then
        if f.alive[s] and f.ids[s] == uid and f.phase[s] == HOLD:
            to_search(f, s)  # no decision by the go-ahead time

    def heard_decision(self, d: Delivery) -> None:
        """A decision reached ``d.uav``: commit if chosen, else back to the search."""
        mi = self.m
        m: Decision = d.message  # type: ignore[assignment]
        if m.members:
            mi.knowledge.mark(d.uav, m.target, m.go_ahead + (m.coalition_time or 0.0))
        f = mi.world.fleet
        try:
            s = f.slot(d.uav)
        except KeyError:
            return
        plan = mi.plans.get((m.target, m.go_ahead))
        if plan is not None and d.uav in plan.members and f.phase[s] == HOLD:
            self.commit(d.uav, plan)
        elif f.phase[s] == HOLD and f.task[s] == m.target:
            to_search(f, s)  # rejected: back to the search

    def commit(self, uid: int, plan: Plan) -> None:
        """``uid`` joins ``plan``: straight until its go-ahead, then the strike path."""
        f = self.m.world.fleet
        s = f.slot(uid)
        to_committed(f, s, plan.target, plan.go_ahead, plan.strike_t)
        self.m.member_plan[uid] = plan
        self.m.world.env.process(self.go(uid, plan))

    def go(self, uid: int, plan: Plan):  # a SimPy process
        """At the go-ahead: the roundabout path that arrives at the coalition time (4.3)."""
        mi = self.m
        env, f, tg = mi.world.env, mi.world.fleet, mi.targets
        yield env.timeout(max(0.0, plan.go_ahead - env.now))
        s = f.slot(uid)
        if f.phase[s] != COMMITTED:
            return
        k = tg.index(plan.target)
        mi.trace("go_ahead", uav=uid, target=plan.target, data={"strike_t": plan.strike_t})
        xy = f.positions_at(env.now, np.array([s]))[0, :2]
        psi, v, rmin = float(f.heading[s]), float(f.speed[s]), float(f.r_min[s])
        if tg.motion[k] == CONSTANT:
            aim = tg.pos[k] + tg.vel[k] * (plan.strike_t - env.now)
        else:
            aim = mi.last_seen.get(plan.target, tg.pos[k]).copy()
        if tg.motion[k] == MANOEUVRING:
            radius, turn = rmin, int(roundabout_path(xy, psi, rmin, aim).turn)
        else:
            sp = strike_radius(xy, psi, v, rmin, aim, max(plan.strike_t - env.now, 1e-9))
            radius = float(sp.radius)
            turn = 1 if bool(sp.loop) else int(roundabout_path(xy, psi, radius, aim).turn)
        to_strike(f, s, aim, radius, turn)
