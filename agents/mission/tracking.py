"""Following targets: a leader's updates on a manoeuvring target (5.4.3), and the
follow of a moving target near the boundary before a request (5.5.3)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from desim.agents.mission.state import STRIKE, TRACK, to_search
from desim.network.messages import TargetUpdate

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.plans import Plan
    from desim.agents.mission.protocol import Mission


class Tracker:
    """The tracking part of :class:`~desim.agents.mission.protocol.Mission`."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission

    def member_sees(self, plan: Plan) -> bool:
        """Whether a member of ``plan`` that has not struck yet is striking and sees the target."""
        m = self.m
        f = m.world.fleet
        return any(f.phase[f.slot(x)] == STRIKE and m.sees(x, plan.target)
                   for x in plan.members if x not in plan.struck)

    def track(self, leader: int, plan: Plan):  # a SimPy process
        """5.4.3: the leader floods the target's position every ``update_every`` s."""
        m = self.m
        env, tg, tm = m.world.env, m.targets, m.timing
        k = tg.index(plan.target)
        while tg.alive[k] and len(plan.struck) < len(plan.members) and not plan.cancelled:
            if m.sees(leader, plan.target) or self.member_sees(plan):
                p, v = tg.pos[k], tg.vel[k]
                m.last_seen[plan.target] = p.copy()
                m.knowledge.extend(leader, plan.target, env.now + 2 * tm.update_every)
                m.radio.broadcast(leader, TargetUpdate(
                    origin=leader, go_ahead=env.now + tm.update_every, target=plan.target,
                    target_pos=(*p, 0.0), target_vel=(*v, 0.0), t_obs=env.now))
            yield env.timeout(tm.update_every)

    def stop_watching(self, uid: int) -> None:
        """End the follow of a target near the boundary (back to the search)."""
        m = self.m
        if m.watching.pop(uid, None) is not None:
            s = m.world.fleet.slot(uid)
            if m.world.fleet.phase[s] == TRACK:
                to_search(m.world.fleet, s, drop_task=False)

    def follow(self) -> None:
        """Tracking leaders aim at their target; they stop once a member sees it."""
        m = self.m
        f, tg = m.world.fleet, m.targets
        if m.watching:
            f.aim[[f.slot(u) for u in m.watching]] = tg.pos[
                [tg.index(t) for t in m.watching.values()]]
        for leader, plan in list(m.tracking.items()):
            s = f.slot(leader)
            k = tg.index(plan.target)
            if not tg.alive[k] or self.member_sees(plan) or f.phase[s] != TRACK:
                if f.phase[s] == TRACK:
                    to_search(f, s, drop_task=False)
                del m.tracking[leader]
            else:
                f.aim[s] = tg.pos[k]
