"""Point-mass kinematic UAV in space (thesis 2.1.1 and 2.4.2).

The acceleration is normal to the velocity, so the speed is constant and the
velocity vector rotates: ``v' = a`` with ``a . v = 0`` and
``|a| <= V^2 / Rmin``.
"""

from __future__ import annotations

import numpy as np

from agents.fleet import Fleet
from agents.geometry.vectors import norm


class Kinematic3D:
    """Constant-speed UAV whose velocity turns under a normal acceleration.

    One tick rotates the velocity by the angle ``|a_n| dt / V`` about
    ``v x a_n`` (exact for a constant normal acceleration over the tick, so the
    speed is kept to rounding) and then moves along the new velocity, the
    same order as Step 6 of 2.4.1. ``a_n`` is the part of the command normal to
    the velocity, saturated at ``V^2 / Rmin = V * turn_rate_max``.
    """

    name = "kinematic3d"

    def attach(self, fleet: Fleet) -> None:
        """Nothing to register: the state is the fleet's position and velocity."""

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Advance ``slots`` by ``dt`` s under acceleration ``accel`` (m/s^2)."""
        v = fleet.vel[slots]
        V = fleet.speed[slots]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(V[:, None] > 0, v / V[:, None], 0.0)
        a = accel - np.einsum("ij,ij->i", accel, u)[:, None] * u
        size = norm(a)
        safe = np.where(size > 0, size, 1.0)
        n = a / safe[:, None]  # unit normal (zero where no command)
        amag = np.minimum(size, V * fleet.turn_rate_max[slots])
        with np.errstate(divide="ignore", invalid="ignore"):
            ang = np.where(V > 0, amag * dt / V, 0.0)
        c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
        # rotation in the plane spanned by u and n (n is normal to u)
        u_new = c * u + s * n
        v_new = u_new * V[:, None]
        fleet.vel[slots] = v_new
        fleet.heading[slots] = np.arctan2(v_new[:, 1], v_new[:, 0])
        fleet.pos[slots] += v_new * dt
