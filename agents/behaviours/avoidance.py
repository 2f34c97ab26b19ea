"""Collision avoidance as the highest-priority behaviour."""

from __future__ import annotations

import numpy as np

from agents.avoidance import METHODS
from agents.avoidance.base import AvoidanceLaw, AvoidanceResult, OwnState
from agents.behaviours.base import PRIORITY
from agents.context import TickContext
from agents.fleet import MODE_AVOIDING


class Avoidance:
    """Runs an avoidance law over the fleet and records conflict starts.

    Parameters
    ----------
    law : AvoidanceLaw or str
        A law object, or a name in :data:`agents.avoidance.METHODS`.
    **params
        Passed to the law's constructor when ``law`` is a name.

    Attributes
    ----------
    last : AvoidanceResult or None
        This tick's decision (rows of ``ctx.slots``).
    new_conflicts : list of tuple
        ``(uav_id, other_id, zem, tgo)`` for UAVs that started avoiding a new
        partner at this tick; the world turns them into ``conflict`` events.
    """

    name = "avoidance"
    priority = PRIORITY["avoidance"]
    mode = MODE_AVOIDING

    def __init__(self, law: AvoidanceLaw | str, **params: float) -> None:
        self.law: AvoidanceLaw = METHODS[law](**params) if isinstance(law, str) else law
        self.last: AvoidanceResult | None = None
        self._partner_id: dict[int, int] = {}
        self.new_conflicts: list[tuple[int, int, float, float]] = []

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows`` (avoidance sees every UAV as a possible threat)."""
        f, s = ctx.fleet, ctx.slots
        own = OwnState(
            pos=f.pos[s], vel=f.vel[s], heading=f.heading[s], speed=f.speed[s],
            r_min=f.r_min[s], cooperative=f.cooperative[s],
        )
        res = self.law.decide(own, ctx.sensed(), ctx.dt)
        self.last = res
        self._note_conflicts(ctx, res)
        return res.accel[rows], res.active[rows]

    def _note_conflicts(self, ctx: TickContext, res: AvoidanceResult) -> None:
        ids = ctx.fleet.ids[ctx.slots]
        act = np.flatnonzero(res.active)
        partner_ids = ids[res.partner[act]]
        new: list[tuple[int, int, float, float]] = []
        current: dict[int, int] = {}
        for r, pid in zip(act.tolist(), partner_ids.tolist(), strict=True):
            uid = int(ids[r])
            current[uid] = pid
            if self._partner_id.get(uid) != pid:
                new.append((uid, pid, float(res.zem[r]), float(res.tgo[r])))
        self._partner_id = current
        self.new_conflicts = new
