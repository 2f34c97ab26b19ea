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
    STRIKE,
    TRACK,
    to_committed,
    to_hold,
    to_search,
    to_strike,
)
from desim.agents.mission.timing import last
from desim.agents.strike.roundabout import roundabout_path
from desim.agents.strike.simultaneous import strike_radius
from desim.agents.targets import CONSTANT, MANOEUVRING
from desim.network.messages import Ack, Confirm, Decision, Delivery, Proposal, Request
from desim.network.timing import deadline

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.plans import Plan
    from desim.agents.mission.protocol import Mission


#: ``data.reason`` of a ``decline`` by the phase the member is in.
_DECLINE = {SEARCH: "not_holding", HOLD: "holding_elsewhere", COMMITTED: "committed_elsewhere",
            STRIKE: "striking_elsewhere", TRACK: "tracking"}


class Member:
    """The members' part of :class:`~desim.agents.mission.protocol.Mission`.

    Every choice a member makes is a trace row with its reason (docs/COALITION.md,
    "Provenance"): ``request_ignored`` (``busy``, ``leading``, ``no_resources``,
    ``not_invariant``, ``after_go_ahead``, ``lower_token``, ``no_eta``),
    ``proposal``, ``join``, ``decline`` (named in a decision or confirmation while
    not holding for it), ``leave`` (``no_decision``, ``not_chosen``,
    ``cancelled``, ``not_confirmed``, ``no_confirmation``) and ``ack``.
    """

    def __init__(self, mission: Mission) -> None:
        self.m = mission
        self.pending: defaultdict[int, list[Delivery]] = defaultdict(list)
        #: member -> the request it answered and holds for
        self.holding: dict[int, int] = {}
        #: member -> the request whose decision it acknowledged
        self.acked: dict[int, int] = {}

    def free_helper(self, uid: int, req: np.ndarray) -> bool:
        """Whether ``uid`` is searching and holds some of ``req``."""
        return self._why_not_free(uid, req) is None

    def _why_not_free(self, uid: int, req: np.ndarray) -> str | None:
        f = self.m.world.fleet
        try:
            s = f.slot(uid)
        except KeyError:
            return "gone"
        if f.phase[s] != SEARCH:
            return "busy"
        if uid in self.m.offered:
            return "leading"  # offered itself to its own coalition, not yet decided
        if not np.any((f.resources[s, : req.size] > 0) & (req > 0)):
            return "no_resources"
        return None

    def _ignore(self, d: Delivery, reason: str, **extra: object) -> None:
        r: Request = d.message  # type: ignore[assignment]
        self.m.trace("request_ignored", uav=d.uav, other=r.origin, target=r.target, msg=d.msg,
                     origin=r.origin, mtype="request",
                     data={"reason": reason, "request": d.msg, **extra})

    def heard_request(self, d: Delivery) -> None:
        """A request reached ``d.uav``: queue it for the answer ``window`` s after the first."""
        m: Request = d.message  # type: ignore[assignment]
        if d.uav == m.origin:
            return
        why = self._why_not_free(d.uav, np.asarray(m.required))
        if why is not None:
            self._ignore(d, why)
            return
        if not self.m.radio.predicts_in_range(d.uav, d.sender, m.go_ahead):
            self._ignore(d, "not_invariant")
            return
        first = not self.pending[d.uav]
        self.pending[d.uav].append(d)
        if first:
            self.m.world.env.process(self.answer(d.uav))

    def heard_proposal(self, d: Delivery) -> None:
        """A proposal reached its leader: keep it if the proposals are still open."""
        mi = self.m
        p: Proposal = d.message  # type: ignore[assignment]
        if d.uav != p.leader:
            return
        box = mi.proposals.get(p.request)
        if box is not None:
            box.append(p)
        else:
            mi.trace("proposal_late", uav=d.uav, other=p.origin, target=p.target, msg=d.msg,
                     origin=p.origin, mtype="proposal",
                     data={"reason": "after_deadline", "request": p.request})

    def answer(self, uid: int):  # a SimPy process
        """Answer the best request heard in the window, then hold until the go-ahead."""
        mi = self.m
        env, f = mi.world.env, mi.world.fleet
        yield env.timeout(mi.timing.window)
        heard = []
        for d in self.pending.pop(uid, []):
            if d.message.go_ahead >= env.now:
                heard.append(d)
            else:
                self._ignore(d, "after_go_ahead")
        if not heard:
            return
        why = self._why_not_free(uid, np.asarray(heard[0].message.required))
        if why is not None:
            for d in heard:
                self._ignore(d, why)
            return
        chosen = max(heard, key=lambda d: d.message.token)  # type: ignore[attr-defined]
        for d in heard:
            if d is not chosen:
                self._ignore(d, "lower_token", answered=chosen.msg)
        best: Request = chosen.message  # type: ignore[assignment]
        pos = np.asarray(best.target_pos[:2])
        vel = np.asarray(best.target_vel[:2])
        eta = mi.eta(uid, best.target, best.go_ahead, pos, vel, best.t_detect)
        if not math.isfinite(eta):
            self._ignore(chosen, "no_eta")
            return
        s = f.slot(uid)
        res = tuple(float(x) for x in f.resources[s])
        msg = mi.radio.broadcast(uid, Proposal(
            origin=uid, go_ahead=best.go_ahead, hmax=best.hmax, leader=best.origin,
            target=best.target, resources=res, eta=eta, request=chosen.msg))
        mi.trace("proposal", uav=uid, other=best.origin, target=best.target, msg=msg,
                 origin=uid, mtype="proposal",
                 data={"eta": eta, "resources": list(res), "request": chosen.msg})
        to_hold(f, s, best.target, best.go_ahead)
        self.holding[uid] = chosen.msg
        # after a decision or confirmation arriving exactly then, even one sent then
        yield last(env, deadline(best.go_ahead))
        if f.alive[s] and f.ids[s] == uid and f.phase[s] == HOLD \
                and self.holding.get(uid) == chosen.msg:
            reason = "no_confirmation" if self.acked.get(uid) == chosen.msg else "no_decision"
            self._leave(uid, s, best.target, chosen.msg, reason)

    def _leave(self, uid: int, s: int, target: int, request: int, reason: str) -> None:
        to_search(self.m.world.fleet, s)
        self.holding.pop(uid, None)
        self.m.trace("leave", uav=uid, target=target, data={"reason": reason, "request": request})

    def _decline(self, uid: int, s: int, target: int, request: int, what: str) -> None:
        f = self.m.world.fleet
        self.m.trace("decline", uav=uid, target=target,
                     data={"reason": _DECLINE.get(int(f.phase[s]), "busy"), "request": request,
                           "of": what, "task": int(f.task[s])})

    def heard_decision(self, d: Delivery) -> None:
        """A decision reached ``d.uav``: join (or acknowledge) if chosen, else back to the
        search if it was holding for it."""
        mi = self.m
        m: Decision = d.message  # type: ignore[assignment]
        if d.uav == m.origin:
            return
        if m.members:
            mi.knowledge.mark(d.uav, m.target, m.go_ahead + (m.coalition_time or 0.0))
        f = mi.world.fleet
        try:
            s = f.slot(d.uav)
        except KeyError:
            return
        holding = self.holding.get(d.uav) == m.request and f.phase[s] == HOLD
        if d.uav in m.members:
            if not holding:
                self._decline(d.uav, s, m.target, m.request, "decision")
                return
            plan = mi.plans.get(m.request)
            if plan is None:  # pragma: no cover - the leader records every plan it floods
                return
            if mi.timing.confirm:
                self.acked[d.uav] = m.request
                msg = mi.radio.broadcast(d.uav, Ack(origin=d.uav, go_ahead=m.go_ahead,
                                                    hmax=m.hmax, leader=m.origin,
                                                    target=m.target, request=m.request))
                mi.trace("ack", uav=d.uav, other=m.origin, target=m.target, msg=msg,
                         origin=d.uav, mtype="ack", data={"request": m.request})
            else:
                self.commit(d.uav, plan)
        elif holding:
            self._leave(d.uav, s, m.target, m.request, "not_chosen")

    def heard_ack(self, d: Delivery) -> None:
        """An acknowledgement reached its leader: count it if the round is still open."""
        mi = self.m
        a: Ack = d.message  # type: ignore[assignment]
        if d.uav != a.leader:
            return
        plan = mi.plans.get(a.request)
        if plan is not None and not plan.acks_closed:
            plan.acked.add(a.origin)
        else:
            mi.trace("ack_late", uav=d.uav, other=a.origin, target=a.target, msg=d.msg,
                     origin=a.origin, mtype="ack", data={"request": a.request})

    def heard_confirm(self, d: Delivery) -> None:
        """The leader's confirmation (or cancellation) reached ``d.uav``."""
        mi = self.m
        c: Confirm = d.message  # type: ignore[assignment]
        if d.uav == c.origin:
            return
        f = mi.world.fleet
        try:
            s = f.slot(d.uav)
        except KeyError:
            return
        if not c.members:
            mi.knowledge.forget(d.uav, c.target)
        holding = self.holding.get(d.uav) == c.request and f.phase[s] == HOLD
        if d.uav in c.members:
            plan = mi.plans.get(c.request)
            if holding and plan is not None:
                self.commit(d.uav, plan)
            else:
                self._decline(d.uav, s, c.target, c.request, "confirmation")
        elif holding:
            self._leave(d.uav, s, c.target, c.request,
                        "cancelled" if not c.members else "not_confirmed")

    def commit(self, uid: int, plan: Plan) -> None:
        """``uid`` joins ``plan``: straight until its go-ahead, then the strike path."""
        mi = self.m
        f = mi.world.fleet
        s = f.slot(uid)
        to_committed(f, s, plan.target, plan.go_ahead, plan.strike_t)
        self.holding.pop(uid, None)
        plan.committed.add(uid)
        mi.member_plan[uid] = plan
        mi.trace("join", uav=uid, other=plan.leader, target=plan.target,
                 data={**plan.ids, "strike_t": plan.strike_t})
        mi.world.env.process(self.go(uid, plan))

    def go(self, uid: int, plan: Plan):  # a SimPy process
        """At the go-ahead: the roundabout path that arrives at the coalition time (4.3)."""
        mi = self.m
        env, f, tg = mi.world.env, mi.world.fleet, mi.targets
        yield env.timeout(max(0.0, plan.go_ahead - env.now))
        s = f.slot(uid)
        if f.phase[s] != COMMITTED or mi.member_plan.get(uid) is not plan:
            mi.trace("leave", uav=uid, target=plan.target,
                     data={"reason": "no_longer_committed", **plan.ids})
            return
        k = tg.index(plan.target)
        mi.trace("go_ahead", uav=uid, target=plan.target,
                 data={"strike_t": plan.strike_t, **plan.ids})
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
