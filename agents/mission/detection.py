"""Detection (a tick hook): who sees a target, who leads it, who points others at it.

A UAV that sees a live target it does not know to be taken becomes its leader
(one target at a time; the lowest id first when several appear together). A
busy UAV that sees a target floods a ``directed_search`` once (5.5.2), which
steers searching UAVs to it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from desim.agents.mission.sightings import sightings
from desim.agents.mission.state import SEARCH
from desim.network.messages import DirectedSearch

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.mission.protocol import Mission


class Detection:
    """The detection step of :class:`~desim.agents.mission.protocol.Mission`."""

    def __init__(self, mission: Mission) -> None:
        self.m = mission
        self.pointed: set[tuple[int, int]] = set()  # (uav, target) directed searches sent

    def __call__(self, t: float) -> None:
        m = self.m
        f, tg = m.world.fleet, m.targets
        slots = f.live()
        live_t = tg.alive.nonzero()[0]
        if slots.size == 0 or live_t.size == 0:
            return
        # by UAV, then target row (id order)
        rows, cols = sightings(f.pos[slots, :2], f.sensor_range[slots], tg.pos[live_t])
        if rows.size == 0:
            return
        seer = slots[rows]
        leading, pointed = m.leading, self.pointed
        for uid, phase, col, tid in zip(f.ids[seer].tolist(), f.phase[seer].tolist(),
                                        cols.tolist(), tg.ids[live_t[cols]].tolist(),
                                        strict=True):
            if uid in leading and (phase == SEARCH or (uid, tid) in pointed):
                continue  # nothing below would happen (the common case)
            if m.taken(uid, tid):
                continue
            if phase != SEARCH and (uid, tid) not in pointed:
                pointed.add((uid, tid))  # 5.5.2: a busy UAV draws searchers to it
                p = tg.pos[live_t[col]]
                tm = m.timing
                msg = m.radio.broadcast(uid, DirectedSearch(
                    origin=uid, go_ahead=t + 3 * tm.hmax * tm.hop_delay + tm.update_every,
                    target=tid, target_pos=(*p, 0.0), t_obs=t))
                m.trace("directed_search", uav=uid, target=tid, msg=msg, origin=uid,
                        mtype="directed_search", data={"x": float(p[0]), "y": float(p[1])})
            if uid in leading:
                continue
            leading[uid] = tid
            k = live_t[col]
            m.trace("detect", uav=uid, target=tid,
                    data={"x": float(tg.pos[k, 0]), "y": float(tg.pos[k, 1]),
                          "requires": tg.remaining[k].tolist()})
            m.world.env.process(m.leader.lead(uid, tid))
