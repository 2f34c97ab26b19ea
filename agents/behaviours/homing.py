"""Homing to a destination by the Dubins path with free terminal heading.

Algorithm 2.2 and Step 5 of 2.4.1, vectorised over the fleet.
"""

from __future__ import annotations

import numpy as np

from agents.behaviours.base import PRIORITY
from agents.context import TickContext
from agents.fleet import MODE_HOMING
from agents.geometry.angles import wrap_pi


def dubins_heading_change(
    pos: np.ndarray,
    heading: np.ndarray,
    dest: np.ndarray,
    r_min: np.ndarray,
    turn_rate_max: np.ndarray,
    dt: float,
    gain: float = 1.0,
) -> np.ndarray:
    """Heading change over one step that follows the free-terminal Dubins path.

    Step 5 of 2.4.1: turn at the maximum rate along ``C+`` (the minimum-radius
    circle tangent to the velocity on the side of the destination), or along
    ``C-`` when the destination lies strictly inside ``C+`` (Fig. 2.5(b)).
    Within one step of the desired heading a proportional law
    ``Delta psi = gain (psi_d - psi) dt`` takes over (the thesis uses gain 1
    and a band of 1e-6 rad; a band of one step of turn avoids chattering at
    ``dt = 1 s`` - DESIGN.md).

    Parameters
    ----------
    pos : ndarray, shape (n, 2+), m
    heading : ndarray, shape (n,), rad
    dest : ndarray, shape (n, 2+), m
    r_min : ndarray, shape (n,), m
    turn_rate_max : ndarray, shape (n,), rad/s
    dt : float, s
    gain : float, 1/s
        Gain of the proportional law near the desired heading.

    Returns
    -------
    ndarray, shape (n,), rad
        Heading change over ``dt``, ``|.| <= turn_rate_max * dt``.
    """
    dx = dest[:, 0] - pos[:, 0]
    dy = dest[:, 1] - pos[:, 1]
    c, s = np.cos(heading), np.sin(heading)
    step = turn_rate_max * dt
    err = wrap_pi(np.arctan2(dy, dx) - heading)
    left = (c * dy - s * dx) > 0.0  # sgn_z(v x (p_t - p)) > 0: C+ is on the left
    D = np.where(left, 1.0, -1.0)
    xc = pos[:, 0] - D * r_min * s
    yc = pos[:, 1] + D * r_min * c
    inside = np.hypot(xc - dest[:, 0], yc - dest[:, 1]) <= r_min
    dpsi = np.where(inside, -D, D) * step
    near = np.abs(err) <= step
    prop = np.clip(gain * err * dt, -step, step)
    return np.where(near, prop, dpsi)


class Homing:
    """Fly to ``fleet.dest`` along the Dubins path (Algorithm 2.2).

    Active for every UAV that has a destination. The command is the lateral
    acceleration ``V * Delta psi / dt`` along the left normal of the velocity.

    Parameters
    ----------
    gain : float, 1/s
        Proportional gain near the desired heading (thesis: 1).
    """

    name = "homing"
    priority = PRIORITY["homing"]
    mode = MODE_HOMING

    def __init__(self, gain: float = 1.0) -> None:
        self.gain = float(gain)

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows``."""
        f = ctx.fleet
        s = ctx.slots[rows]
        dest = f.dest[s]
        active = ~np.isnan(dest[:, 0])
        psi = f.heading[s]
        dpsi = dubins_heading_change(
            f.pos[s], psi, np.where(active[:, None], dest, f.pos[s]),
            f.r_min[s], f.turn_rate_max[s], ctx.dt, self.gain,
        )
        a = np.where(active, f.speed[s] * dpsi / ctx.dt, 0.0)
        accel = np.zeros((s.size, 3))
        accel[:, 0] = -np.sin(psi) * a
        accel[:, 1] = np.cos(psi) * a
        return accel, active
