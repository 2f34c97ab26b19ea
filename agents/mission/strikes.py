"""Strikes (a tick hook): a member at its closest approach strikes, spends its share
of the requirement (:func:`desim.agents.coalition.consumption`) and searches again;
the target is destroyed when its requirement is met (4.3, 5.4)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from desim.agents.mission.plans import Plan
from desim.agents.mission.state import STRIKE, to_search
from desim.agents.targets import MANOEUVRING
from desim.jit import kernel

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.protocol import Mission

#: Answers of :func:`closest_approach`.
FLY_ON, STRIKE_NOW, PURSUE = 0, 1, 2


@kernel
def closest_approach(pos, vel, speed, turn_dir, aim, slots, rows, tpos, tvel, tspeed, dt,
                     not_before):  # pragma: no cover - compiled
    """Per striking member (slot, target row): strike now at the closest approach
    (within a step of the target, and the next step would not bring it closer, so
    each member is off by half a step at most); or, on the straight leg at its aim
    point without the target there, pursue the target; or fly on. Neither before
    ``not_before[i]`` (s): a member whose path passes the target early flies on."""
    out = np.zeros(slots.size, dtype=np.int8)
    for i in range(slots.size):
        if not_before[i] > 0.0:
            continue
        s, k = slots[i], rows[i]
        reach = (speed[s] + tspeed[k]) * dt
        gx, gy = pos[s, 0] - tpos[k, 0], pos[s, 1] - tpos[k, 1]
        vx, vy = vel[s, 0] - tvel[k, 0], vel[s, 1] - tvel[k, 1]
        d_now = math.hypot(gx, gy)
        if d_now <= reach and math.hypot(gx + vx * dt, gy + vy * dt) >= d_now:
            out[i] = STRIKE_NOW
        elif turn_dir[s] == 0 and math.hypot(pos[s, 0] - aim[s, 0], pos[s, 1] - aim[s, 1]) \
                <= reach:
            out[i] = PURSUE
    return out


class Striker:
    """The strike part of :class:`~desim.agents.mission.protocol.Mission`.

    A strike is *incomplete* when some member of its coalition never joined (it
    missed the decision or the confirmation): the row says so
    (``data.incomplete``) and :attr:`incomplete` counts them. With
    ``coalition.confirm`` a member at its closest approach to a stationary or
    constant-velocity target strikes only when it senses every member that has
    not struck yet at the target (within its sensor range, and within two steps
    of that member's flight of the target); otherwise it aborts
    (``data.reason = "incomplete"``), and so do the others, each seeing the same
    absence: no coalition strikes incomplete (docs/COALITION.md, "Confirmed
    coalitions").
    """

    def __init__(self, mission: Mission) -> None:
        self.m = mission
        #: Strikes of coalitions some member of which never joined.
        self.incomplete = 0

    def __call__(self, t: float) -> None:
        m = self.m
        if m.tracking or m.watching:
            m.tracker.follow()
        f, tg = m.world.fleet, m.targets
        slots = f.live()
        striking = slots[f.phase[slots] == STRIKE]
        if striking.size == 0:
            return
        uids = f.ids[striking].tolist()
        plans = [m.member_plan[u] for u in uids]
        rows = np.array([tg.index(p.target) for p in plans], dtype=np.int64)
        dt = m.world.dt
        # what each member would do on the state at the start of the loop; a strike
        # changes no other member's answer except by destroying the target (then
        # they abort) or by hitting a manoeuvring one (handled one by one below)
        # simultaneous strikes (4.3, 5.4.2) wait for the coalition time, less a tick
        early = np.array([p.strike_t - dt - t if tg.motion[k] != MANOEUVRING else 0.0
                          for p, k in zip(plans, rows.tolist(), strict=True)])
        act = closest_approach(f.pos, f.vel, f.speed, f.turn_dir, f.aim, striking, rows,
                               tg.pos, tg.vel, tg.speed, dt, early)
        for s, uid, plan, k, a in zip(striking.tolist(), uids, plans, rows.tolist(),
                                      act.tolist(), strict=True):
            if not tg.alive[k]:  # destroyed by another coalition: nothing to spend
                self.release(uid, s)
                m.trace("abort", uav=uid, target=plan.target,
                        data={"reason": "target_destroyed", **plan.ids})
                continue
            if tg.motion[k] == MANOEUVRING:
                f.aim[s] = m.last_seen.get(plan.target, tg.pos[k])
                if m.sees(uid, plan.target):
                    f.aim[s] = tg.pos[k]
                a = int(closest_approach(f.pos, f.vel, f.speed, f.turn_dir, f.aim,
                                         np.array([s]), np.array([k]), tg.pos, tg.vel,
                                         tg.speed, dt, np.zeros(1))[0])
            if a == STRIKE_NOW:
                missing = self._absent(uid, s, plan, k) if (
                    m.timing.confirm and tg.motion[k] != MANOEUVRING) else []
                if missing:
                    self.release(uid, s)
                    m.trace("abort", uav=uid, target=plan.target,
                            data={"reason": "incomplete", **plan.ids, "missing": missing})
                    continue
                self.strike(uid, s, plan, k, t)
            elif a == PURSUE:
                f.aim[s] = tg.pos[k]  # at the aim point without the target: pursue it

    def _absent(self, uid: int, s: int, plan: Plan, k: int) -> list[int]:
        """Members of ``plan`` that have not struck and that ``uid`` does not sense at the
        target: within its sensor range, and within two steps of their own flight of
        the target. Members of a simultaneous strike reach the target within a tick
        of each other; a UAV merely searching near it (one that lost the
        confirmation) is not at it."""
        f, tg = self.m.world.fleet, self.m.targets
        sensed = float(f.sensor_range[s])
        here, aim = f.pos[s, :2], tg.pos[k]
        steps = 2.0 * self.m.world.dt
        out = []
        for x in plan.members:
            if x == uid or x in plan.struck:
                continue
            try:
                sx = f.slot(x)
            except KeyError:
                out.append(x)
                continue
            p = f.pos[sx, :2]
            if (math.hypot(*(p - here)) > sensed
                    or math.hypot(*(p - aim)) > steps * float(f.speed[sx])):
                out.append(x)
        return out

    def release(self, uid: int, s: int) -> None:
        """Back to the search after a strike or an aborted one (or on to the next target
        of a global plan)."""
        m = self.m
        to_search(m.world.fleet, s, straight=True)
        m.member_plan.pop(uid, None)
        queue = m.queue.get(uid)
        if queue:
            plan = queue.pop(0)
            plan_now = Plan(plan.target, plan.leader, m.world.now, plan.strike_t,
                            plan.spend, plan.members, plan.struck, id=plan.id,
                            committed=plan.committed)
            m.member.commit(uid, plan_now)

    def strike(self, uid: int, s: int, plan: Plan, k: int, t: float) -> None:
        """``uid`` strikes target row ``k``, spending its share of ``plan``."""
        m = self.m
        f, tg = m.world.fleet, m.targets
        spend = plan.spend.get(uid, np.zeros(f.resources.shape[1]))
        f.resources[s, : spend.size] = np.maximum(f.resources[s, : spend.size] - spend, 0.0)
        plan.struck.add(uid)
        self.release(uid, s)
        alive = bool(tg.alive[k])
        incomplete = not plan.complete
        self.incomplete += incomplete
        m.trace("strike", uav=uid, target=int(tg.ids[k]),
                data={"spent": spend.tolist(), "planned_t": plan.strike_t,
                      **plan.ids, "incomplete": incomplete})
        if alive and tg.hit(k, spend):
            tg.alive[k] = False
            tg.t_destroyed[k] = t
            m.trace("target_destroyed", target=int(tg.ids[k]), uav=uid, data=plan.ids)
