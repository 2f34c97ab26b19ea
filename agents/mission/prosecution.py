"""Flying a coalition plan: hold course until the go-ahead, then the strike path.

A leader tracking a manoeuvring target (5.4.3) flies straight at it the same way.

Members fly straight from the moment they answer a request (so they are at
the go-ahead location they predicted, 5.2.2). After the go-ahead time a member
follows the roundabout path of 4.3 with the radius the simultaneous-strike
plan chose: it turns at ``V / R`` in the planned direction until the aim point
is within one step of turn of its heading, then flies straight at it.
"""

from __future__ import annotations

import numpy as np

from agents.behaviours.base import PRIORITY
from agents.context import TickContext
from agents.fleet import MODE_PROSECUTE
from agents.geometry.angles import wrap_pi
from agents.mission.state import SEARCH, STRIKE, lateral


class Prosecution:
    """Hold, committed and strike phases of the mission (priority: prosecution)."""

    name = "prosecution"
    priority = PRIORITY["prosecution"]
    mode = MODE_PROSECUTE

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Straight flight while holding; roundabout guidance while striking."""
        f = ctx.fleet
        s = ctx.slots[rows]
        phase = f.phase[s]
        active = phase != SEARCH  # HOLD, COMMITTED, STRIKE or TRACK
        accel = np.zeros((s.size, 3))
        k = np.flatnonzero(phase >= STRIKE)  # STRIKE or TRACK
        if k.size == 0:
            return accel, active
        ss = s[k]
        xy = f.pos[ss, :2]
        aim = f.aim[ss]
        psi = f.heading[ss]
        V = f.speed[ss]
        wmax = f.turn_rate_max[ss]
        err = wrap_pi(np.arctan2(aim[:, 1] - xy[:, 1], aim[:, 0] - xy[:, 0]) - psi)
        turning = f.turn_dir[ss] != 0
        turn_rate = np.minimum(V / np.where(turning, f.turn_r[ss], 1.0), wmax)
        # the tangent is reached when the aim point comes within one step of the heading
        tangent = turning & (np.abs(err) <= turn_rate * ctx.dt)
        if tangent.any():
            f.turn_dir[ss[tangent]] = 0
            turning &= ~tangent
        rate = np.where(turning, f.turn_dir[ss] * turn_rate,
                        np.clip(err / ctx.dt, -wmax, wmax))
        accel[k] = lateral(f, ss, rate)
        return accel, active
