"""Flying a coalition plan: hold course until the go-ahead, then the strike path.

A leader tracking a manoeuvring target (5.4.3) flies straight at it the same way.

Members fly straight from the moment they answer a request (so they are at
the go-ahead location they predicted, 5.2.2). After the go-ahead time a member
follows the roundabout path of 4.3 with the radius the simultaneous-strike
plan chose: it turns at ``V / R`` in the planned direction until the aim point
is within one step of turn of its heading, then flies straight at it.
"""

from __future__ import annotations

import math

import numpy as np

from desim.agents.behaviours.priority import PRIORITY
from desim.agents.mission.state import SEARCH, STRIKE
from desim.context import TickContext
from desim.fleet import MODE_PROSECUTE
from desim.jit import kernel


class Prosecution:
    """Hold, committed and strike phases of the mission (priority: prosecution)."""

    name = "prosecution"
    priority = PRIORITY["prosecution"]
    mode = MODE_PROSECUTE

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Straight flight while holding; roundabout guidance while striking."""
        f = ctx.fleet
        s = np.ascontiguousarray(ctx.slots[rows], dtype=np.int64)
        accel = np.zeros((s.size, 3))
        active = _prosecute(f.phase, f.pos, f.heading, f.speed, f.turn_rate_max, f.aim,
                            f.turn_r, f.turn_dir, s, float(ctx.dt), SEARCH, STRIKE, accel)
        return accel, active


@kernel
def _prosecute(phase, pos, heading, speed, wmax, aim, turn_r, turn_dir, slots, dt,
               search, strike, accel):  # pragma: no cover - compiled
    """Rows not searching are active; those striking or tracking steer (4.3): turn at
    ``V / R`` in ``turn_dir`` until the aim point is within one step of turn of the
    heading (then ``turn_dir`` becomes 0), else straight at the aim point."""
    n = slots.size
    active = np.zeros(n, dtype=np.bool_)
    two_pi = 2.0 * math.pi
    for k in range(n):
        s = slots[k]
        p = phase[s]
        active[k] = p != search
        if p < strike:  # SEARCH, HOLD, COMMITTED: no command (straight)
            continue
        psi, v, w = heading[s], speed[s], wmax[s]
        err = (math.atan2(aim[s, 1] - pos[s, 1], aim[s, 0] - pos[s, 0]) - psi + math.pi) \
            % two_pi - math.pi
        turn_rate = min(v / turn_r[s], w) if turn_dir[s] != 0 else 0.0
        if turn_dir[s] != 0 and abs(err) <= turn_rate * dt:  # the tangent is reached
            turn_dir[s] = 0
        rate = turn_dir[s] * turn_rate if turn_dir[s] != 0 else min(max(err / dt, -w), w)
        a = v * rate
        accel[k, 0] = -math.sin(psi) * a
        accel[k, 1] = math.cos(psi) * a
    return active
