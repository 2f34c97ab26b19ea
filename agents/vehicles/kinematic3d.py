"""Point-mass kinematic UAV in space (thesis 2.1.1 and 2.4.2).

The acceleration is normal to the velocity, so the speed is constant and the
velocity vector rotates: ``v' = a`` with ``a . v = 0`` and
``|a| <= V^2 / Rmin``.
"""

from __future__ import annotations

import math

import numpy as np

from desim.fleet import Fleet
from desim.jit import kernel


class Kinematic3D:
    """Constant-speed UAV whose velocity turns under a normal acceleration.

    One tick rotates the velocity by the angle ``|a_n| dt / V`` about
    ``v x a_n`` (exact for a constant normal acceleration over the tick, so the
    speed is kept to rounding) and then moves along the new velocity, the
    same order as Step 6 of 2.4.1. ``a_n`` is the part of the command normal to
    the velocity, saturated at ``V^2 / Rmin = V * turn_rate_max``.
    """

    name = "kinematic3d"
    planar = False

    def attach(self, fleet: Fleet) -> None:
        """Nothing to register: the state is the fleet's position and velocity."""

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Advance ``slots`` by ``dt`` s under acceleration ``accel`` (m/s^2)."""
        _step(fleet.pos, fleet.vel, fleet.heading, fleet.speed, fleet.turn_rate_max,
              np.ascontiguousarray(slots, dtype=np.int64),
              np.ascontiguousarray(accel, dtype=np.float64), float(dt))


@kernel
def _step(pos, vel, heading, speed, wmax, slots, accel, dt):  # pragma: no cover - compiled
    """One tick of :class:`Kinematic3D` for each slot, in place (see :mod:`desim.jit`)."""
    for k in range(slots.size):
        s = slots[k]
        V = speed[s]
        if V > 0.0:
            u0, u1, u2 = vel[s, 0] / V, vel[s, 1] / V, vel[s, 2] / V
        else:
            u0, u1, u2 = 0.0, 0.0, 0.0
        a0, a1, a2 = accel[k, 0], accel[k, 1], accel[k, 2]
        au = a0 * u0 + a1 * u1 + a2 * u2
        a0, a1, a2 = a0 - au * u0, a1 - au * u1, a2 - au * u2  # the normal part
        size = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if size > 0.0:
            n0, n1, n2 = a0 / size, a1 / size, a2 / size
        else:
            n0, n1, n2 = 0.0, 0.0, 0.0
        ang = min(size, V * wmax[s]) * dt / V if V > 0.0 else 0.0
        c, sn = math.cos(ang), math.sin(ang)
        # rotation in the plane spanned by u and n (n is normal to u)
        v0 = (c * u0 + sn * n0) * V
        v1 = (c * u1 + sn * n1) * V
        v2 = (c * u2 + sn * n2) * V
        vel[s, 0], vel[s, 1], vel[s, 2] = v0, v1, v2
        heading[s] = math.atan2(v1, v0)
        pos[s, 0] += v0 * dt
        pos[s, 1] += v1 * dt
        pos[s, 2] += v2 * dt
