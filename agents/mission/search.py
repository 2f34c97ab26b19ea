"""Random search (thesis 4.1, 4.5.1), with the heading kinematics of Eqs. (4.7)-(4.8).

The rule, which the thesis leaves open: a searching UAV flies toward a
waypoint drawn uniformly in the region; within ``reach`` of it (default its
sensor range) it draws the next. The heading follows
``psi' = k (psi_d - psi)``, ``|psi'| <= omega_max`` (Eqs. 4.7-4.8), with
``psi_d`` the bearing of the waypoint. A UAV outside the region turns back at
its minimum radius (``|psi'| = omega_max`` toward the region's centre), as in
4.5.1.
"""

from __future__ import annotations

import math

import numpy as np

from desim.agents.behaviours.priority import PRIORITY
from desim.agents.mission.state import SEARCH
from desim.agents.targets import Region
from desim.context import TickContext
from desim.fleet import MODE_SEARCH
from desim.jit import kernel


class RandomSearch:
    """Random-waypoint search inside a region.

    Parameters
    ----------
    region : Region
    rng : numpy.random.Generator
        The ``search`` stream.
    gain : float, 1/s
        ``k`` of Eq. (4.7).
    reach : float, m, optional
        Distance at which a waypoint counts as reached (default: the UAV's
        sensor range).
    """

    name = "search"
    priority = PRIORITY["search"]
    mode = MODE_SEARCH

    def __init__(self, region: Region, rng: np.random.Generator, gain: float = 1.0,
                 reach: float | None = None) -> None:
        self.region, self.rng, self.gain, self.reach = region, rng, float(gain), reach

    def _draw(self, n: int) -> np.ndarray:
        r = self.region
        return np.column_stack([self.rng.uniform(r.x_min, r.x_max, n),
                                self.rng.uniform(r.y_min, r.y_max, n)])

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for the searching UAVs among ``rows``."""
        f = ctx.fleet
        s = np.ascontiguousarray(ctx.slots[rows], dtype=np.int64)
        reach = f.sensor_range if self.reach is None else np.full(len(f.alive), self.reach)
        active, renew = _search_state(f.phase, f.pos, f.waypoint, reach, s, SEARCH)
        accel = np.zeros((s.size, 3))
        if not np.count_nonzero(active):
            return accel, active
        n_renew = np.count_nonzero(renew)
        if n_renew:
            f.waypoint[s[renew]] = self._draw(n_renew)
        r = self.region
        _search_accel(f.pos, f.heading, f.speed, f.turn_rate_max, f.waypoint, s, active,
                      self.gain, float(ctx.dt), r.x_min, r.y_min, r.x_max, r.y_max, accel)
        return accel, active


@kernel
def _search_state(phase, pos, waypoint, reach, slots, search):  # pragma: no cover - compiled
    """Which ``slots`` search, and which of those need a new waypoint (none yet, or
    within ``reach`` of it)."""
    n = slots.size
    active = np.zeros(n, dtype=np.bool_)
    renew = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        s = slots[k]
        if phase[s] != search:
            continue
        active[k] = True
        wx = waypoint[s, 0]
        renew[k] = np.isnan(wx) or math.hypot(wx - pos[s, 0], waypoint[s, 1] - pos[s, 1]) \
            <= reach[s]
    return active, renew


@kernel
def _search_accel(pos, heading, speed, wmax, waypoint, slots, active, gain, dt,
                  x_min, y_min, x_max, y_max, accel):  # pragma: no cover - compiled
    """Eqs. (4.7)-(4.8) toward the waypoint, or the minimum-radius turn back toward
    the centre outside the region; lateral acceleration into ``accel`` rows."""
    cx, cy = (x_min + x_max) / 2, (y_min + y_max) / 2
    two_pi = 2.0 * math.pi
    for k in range(slots.size):
        if not active[k]:
            continue
        s = slots[k]
        x, y, psi, w = pos[s, 0], pos[s, 1], heading[s], wmax[s]
        if x_min <= x <= x_max and y_min <= y <= y_max:
            err = (math.atan2(waypoint[s, 1] - y, waypoint[s, 0] - x) - psi + math.pi) \
                % two_pi - math.pi
            rate = min(max(gain * err, -w), w)
        else:
            back = (math.atan2(cy - y, cx - x) - psi + math.pi) % two_pi - math.pi
            if abs(back) <= w * dt:
                rate = back / dt
            else:
                rate = math.copysign(w, back) if back != 0 else 0.0
        a = speed[s] * rate
        accel[k, 0] = -math.sin(psi) * a
        accel[k, 1] = math.cos(psi) * a
