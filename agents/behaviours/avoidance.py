"""Collision avoidance as the highest-priority behaviour."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from desim.agents.avoidance.base import AvoidanceLaw, AvoidanceResult, OwnState
from desim.agents.behaviours.priority import PRIORITY
from desim.context import TickContext
from desim.fleet import MODE_AVOIDING, Fleet
from desim.jit import kernel
from desim.sensing import Sensed


@dataclass(frozen=True)
class ConflictStarts:
    """Ids of UAVs that start avoiding, their partners, and ZEM (m) / tgo (s) then."""

    uav: np.ndarray
    other: np.ndarray
    zem: np.ndarray
    tgo: np.ndarray

    @staticmethod
    def none() -> ConflictStarts:
        e = np.empty(0)
        return ConflictStarts(e.astype(np.int64), e.astype(np.int64), e, e)


class Avoidance:
    """Runs an avoidance law over the fleet and records conflict starts.

    Parameters
    ----------
    law : AvoidanceLaw
        The law object, e.g. ``RCA2D(r_des=...)`` (the registry
        :data:`desim.agents.avoidance.METHODS` names them all).

    Attributes
    ----------
    last : AvoidanceResult or None
        This tick's decision (rows of ``ctx.slots``).
    new_conflicts : ConflictStarts
        UAVs that started avoiding a partner at this tick (after not avoiding,
        or avoiding another); the world turns them into ``conflict`` events.
    """

    name = "avoidance"
    priority = PRIORITY["avoidance"]
    mode = MODE_AVOIDING

    def __init__(self, law: AvoidanceLaw) -> None:
        if isinstance(law, str | type):
            raise TypeError("law must be a law object, e.g. RCA2D(r_des=...); "
                            "desim.agents.avoidance.METHODS names the classes")
        self.law: AvoidanceLaw = law
        self.last: AvoidanceResult | None = None
        self.new_conflicts = ConflictStarts.none()

    def attach(self, fleet: Fleet) -> None:
        """Register the ``avoiding`` column: id of the UAV being avoided, -1 if none."""
        fleet.add_column("avoiding", (), np.int64, -1)

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows``.

        Every sensed UAV is a possible threat, except that UAVs of one group
        (fleet column ``group`` >= 0, e.g. a rendezvous group, 6.2.1) do not
        avoid one another.
        """
        f, s = ctx.fleet, ctx.slots
        own = OwnState(
            pos=f.pos[s], vel=f.vel[s], heading=f.heading[s], speed=f.speed[s],
            r_min=ctx.r_min[s], cooperative=f.cooperative[s],
        )
        if getattr(self.law, "uses_destination", True):  # the progress fields (SGT)
            expected = f.d_ideal[s] if "d_ideal" in f.columns else np.full(s.size, np.nan)
            own = replace(own, dest=f.dest[s], t_spawn=f.t_spawn[s], t_expected=expected,
                          t=ctx.t)
        res = self.law.decide(own, _outside_groups(f, s, ctx.sensed()), ctx.dt)
        self.last = res
        self._note_conflicts(ctx, res)
        if rows.size == s.size:  # every row (rows ascend): the result as it is
            return res.accel, res.active
        return res.accel[rows], res.active[rows]

    def _note_conflicts(self, ctx: TickContext, res: AvoidanceResult) -> None:
        s = np.ascontiguousarray(ctx.slots, dtype=np.int64)
        n = s.size
        uav, other = np.empty(n, np.int64), np.empty(n, np.int64)
        zem, tgo = np.empty(n), np.empty(n)
        k = _conflict_starts(ctx.fleet.ids, ctx.fleet.avoiding, s, res.active, res.partner,
                             res.zem, res.tgo, uav, other, zem, tgo)
        self.new_conflicts = ConflictStarts(uav[:k], other[:k], zem[:k], tgo[:k])


@kernel
def _conflict_starts(ids, avoiding, slots, active, partner, zem, tgo,
                     uav, other, zem_out, tgo_out):  # pragma: no cover - compiled
    """Update the fleet's ``avoiding`` column; write the conflicts that start; their count.

    Row ``r`` (slot ``slots[r]``) now avoids the id of its partner row (a row
    of ``slots``), or nobody (-1) when inactive; it starts a conflict when it
    is active and that id differs from the one it avoided at the last tick.
    """
    k = 0
    for r in range(slots.size):
        s = slots[r]
        now = ids[slots[max(partner[r], 0)]] if active[r] else -1
        if active[r] and avoiding[s] != now:
            uav[k] = ids[s]
            other[k] = now
            zem_out[k] = zem[r]
            tgo_out[k] = tgo[r]
            k += 1
        avoiding[s] = now
    return k


def _outside_groups(f: Fleet, slots: np.ndarray, sensed: Sensed) -> Sensed:
    """``sensed`` without the pairs of two UAVs of one group (column ``group`` >= 0)."""
    if "group" not in f.columns or len(sensed) == 0:
        return sensed
    g = f.group[slots]
    gi = g[sensed.i]
    keep = ~((gi >= 0) & (gi == g[sensed.j]))
    if keep.all():
        return sensed
    return Sensed(sensed.i[keep], sensed.j[keep], sensed.dp[keep], sensed.vj[keep])
