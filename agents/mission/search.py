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

import numpy as np

from agents.behaviours.base import PRIORITY
from agents.context import TickContext
from agents.fleet import MODE_SEARCH
from agents.geometry.angles import wrap_pi
from agents.mission.state import SEARCH, lateral
from agents.targets import Region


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
        s = ctx.slots[rows]
        active = f.phase[s] == SEARCH
        s_act = s[active]
        accel = np.zeros((s.size, 3))
        if s_act.size == 0:
            return accel, active
        xy = f.pos[s_act, :2]
        wp = f.waypoint[s_act]
        reach = f.sensor_range[s_act] if self.reach is None else np.full(s_act.size, self.reach)
        renew = np.isnan(wp[:, 0]) | (np.hypot(*(wp - xy).T) <= reach)
        if renew.any():
            wp[renew] = self._draw(int(renew.sum()))
            f.waypoint[s_act] = wp
        psi = f.heading[s_act]
        wmax = f.turn_rate_max[s_act]
        err = wrap_pi(np.arctan2(wp[:, 1] - xy[:, 1], wp[:, 0] - xy[:, 0]) - psi)
        rate = np.clip(self.gain * err, -wmax, wmax)
        outside = ~self.region.inside(xy)
        if outside.any():
            c = self.region.centre
            back = wrap_pi(np.arctan2(c[1] - xy[outside, 1], c[0] - xy[outside, 0])
                           - psi[outside])
            rate[outside] = np.where(np.abs(back) <= wmax[outside] * ctx.dt,
                                     back / ctx.dt, np.sign(back) * wmax[outside])
        accel[active] = lateral(f, s_act, rate)
        return accel, active
