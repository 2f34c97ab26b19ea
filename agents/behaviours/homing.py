"""Homing to a destination by the Dubins path with free terminal heading.

Algorithm 2.2 and Step 5 of 2.4.1, vectorised over the fleet.
"""

from __future__ import annotations

import numpy as np

from agents.behaviours.base import PRIORITY
from agents.context import TickContext
from agents.fleet import MODE_HOMING
from agents.geometry.angles import wrap_pi
from agents.geometry.vectors import cross, norm

_UP = np.array([0.0, 0.0, 1.0])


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


def dubins_accel_3d(
    pos: np.ndarray,
    vel: np.ndarray,
    dest: np.ndarray,
    r_min: np.ndarray,
    turn_rate_max: np.ndarray,
    dt: float,
    gain: float = 1.0,
) -> np.ndarray:
    """Acceleration that follows the Dubins path in the plane of velocity and destination.

    Step 7 of 2.4.2: in the plane through the UAV, its velocity and the
    destination, with x along ``d = p_t - p``, the heading is
    ``psi = arccos(v . d / (|v| |d|))`` and C+ is centred at
    ``(Rmin sin psi, -Rmin cos psi)``. The UAV turns at ``V^2 / Rmin`` toward the
    destination (along ``d_perp``, the part of ``d`` normal to ``v``) unless the
    destination lies strictly inside C+, when it turns away (C-). Within one
    step of turn of the destination's direction the proportional law of
    :func:`dubins_heading_change` applies. (The thesis writes the C+ test as
    ``|(x_c, y_c - |d|)| > Rmin``; the destination is at ``(|d|, 0)``, so the
    distance ``|(x_c - |d|, y_c)|`` is used.) For planar motion this is exactly
    the 2-D law.

    Parameters
    ----------
    pos, vel, dest : ndarray, shape (n, 3)
        m, m/s, m.
    r_min : ndarray, m
    turn_rate_max : ndarray, rad/s
    dt : float, s
    gain : float, 1/s

    Returns
    -------
    ndarray, shape (n, 3), m/s^2
    """
    d = dest - pos
    dist = norm(d)
    V = norm(vel)
    safe_v = np.where(V > 0, V, 1.0)
    u = vel / safe_v[:, None]
    along = np.einsum("ij,ij->i", d, u)
    perp = d - along[:, None] * u
    pn = norm(perp)
    behind = pn <= 1e-9 * np.maximum(dist, 1.0)
    if np.count_nonzero(behind):  # destination dead ahead or behind: the horizontal normal
        alt = cross(_UP, u[behind])
        alt_n = norm(alt)
        alt[alt_n <= 1e-12] = [1.0, 0.0, 0.0]
        perp[behind] = alt
        pn[behind] = norm(alt)
    dperp = perp / pn[:, None]
    psi = np.arccos(np.clip(along / np.where(dist > 0, dist, 1.0), -1.0, 1.0))
    xc, yc = r_min * np.sin(psi), -r_min * np.cos(psi)
    # frame: x along d, heading psi above the x axis; C+ (turning toward the axis) is
    # centred on the right of the velocity; the destination is at (dist, 0)
    inside = np.hypot(xc - dist, yc) <= r_min
    step = turn_rate_max * dt
    rate = np.where(inside, -turn_rate_max, turn_rate_max)
    near = (psi <= step) & (along > 0)
    rate = np.where(near, np.minimum(gain * psi, turn_rate_max), rate)
    return dperp * (V * rate)[:, None]


class Homing:
    """Fly to ``fleet.dest`` along the Dubins path (Algorithm 2.2).

    Active for every UAV that has a destination. The command is the lateral
    acceleration ``V * Delta psi / dt`` along the left normal of the velocity.

    Parameters
    ----------
    gain : float, 1/s
        Proportional gain near the desired heading (thesis: 1).
    planar : bool
        True: the heading law of Step 5 of 2.4.1 (horizontal plane). False: the
        3-D law of Step 7 of 2.4.2, in the plane of velocity and destination.
    """

    name = "homing"
    priority = PRIORITY["homing"]
    mode = MODE_HOMING

    def __init__(self, gain: float = 1.0, *, planar: bool = True) -> None:
        self.gain = float(gain)
        self.planar = bool(planar)

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows``."""
        f = ctx.fleet
        s = ctx.slots[rows]
        dest = f.dest[s]
        active = ~np.isnan(dest[:, 0])
        if not self.planar:
            everyone = np.count_nonzero(active) == s.size  # the common case: skip the mask
            pos = f.pos[s]
            accel = dubins_accel_3d(
                pos, f.vel[s], dest if everyone else np.where(active[:, None], dest, pos),
                f.r_min[s], f.turn_rate_max[s], ctx.dt, self.gain,
            )
            if not everyone:
                accel[~active] = 0.0
            return accel, active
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
