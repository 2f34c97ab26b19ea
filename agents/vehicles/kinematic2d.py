"""Planar kinematic UAV, Eq. (2.1), integrated as in Step 6 of 2.4.1."""

from __future__ import annotations

import numpy as np

from agents.fleet import Fleet


class Kinematic2D:
    """Constant-speed planar UAV with a turn-rate limit.

    ``x' = V cos psi, y' = V sin psi, psi' = a / V`` (Eq. 2.1) with
    ``|a| <= V^2 / Rmin``, i.e. ``|psi'| <= turn_rate_max``. One tick updates
    the heading first and then moves along the new heading (Step 6 of 2.4.1):
    ``psi += psi' dt; x += V cos(psi) dt; y += V sin(psi) dt``.

    Only the component of the commanded acceleration along the left normal
    ``(-sin psi, cos psi)`` is used; altitude stays constant.
    """

    name = "kinematic2d"

    def attach(self, fleet: Fleet) -> None:
        """Nothing to register: the model's state is the fleet's heading and speed."""

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None:
        """Advance ``slots`` by ``dt`` s under lateral acceleration ``accel`` (m/s^2)."""
        psi = fleet.heading[slots]
        V = fleet.speed[slots]
        a_lat = -np.sin(psi) * accel[:, 0] + np.cos(psi) * accel[:, 1]
        wmax = fleet.turn_rate_max[slots]
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(V > 0, a_lat / V, 0.0)
        psi = psi + np.clip(rate, -wmax, wmax) * dt
        psi = np.mod(psi + np.pi, 2.0 * np.pi) - np.pi
        vx, vy = V * np.cos(psi), V * np.sin(psi)
        fleet.heading[slots] = psi
        fleet.vel[slots, 0] = vx
        fleet.vel[slots, 1] = vy
        fleet.vel[slots, 2] = 0.0
        fleet.pos[slots, 0] += vx * dt
        fleet.pos[slots, 1] += vy * dt
