"""RCA-2D: reactive collision avoidance in the plane (Algorithms 2.1 and 2.3, 2.4.1)."""

from __future__ import annotations

import numpy as np

from agents.avoidance.base import AvoidanceResult, OwnState, ReactiveLaw, most_imminent
from agents.geometry.conflict import los_rate_2d
from agents.sensing import Sensed


def turn_radius(r_min: np.ndarray, zem: np.ndarray, r_des: float, lam: float) -> np.ndarray:
    """Required turn radius ``R = Rmin exp(lam * ZEM / Rdes)``, Eq. (2.8).

    Parameters
    ----------
    r_min : array_like, m
    zem : array_like, m
    r_des : float, m
    lam : float
        Dimensionless tuning gain (0.5 in the thesis).

    Returns
    -------
    ndarray, m
    """
    return np.asarray(r_min) * np.exp(lam * np.asarray(zem) / r_des)


class RCA2D(ReactiveLaw):
    """Turn to increase the line-of-sight rate with the most imminent threat.

    Steps 1-4 of 2.4.1: among the sensed neighbours with ``ZEM <= r_des`` and
    ``tgo > 0``, take the one with the least ``tgo``; turn clockwise
    (``Delta psi = -V/R dt``) when the LOS rate to it is ``>= 0`` and
    counter-clockwise otherwise, with ``R`` of Eq. (2.8). A head-on pair
    (LOS rate 0) therefore both turn right (DESIGN.md).

    Parameters
    ----------
    r_des : float, m
        Desired separation (6 mi in Table 2.1).
    lam : float
        Gain of Eq. (2.8) (0.5 in Table 2.1).
    """

    name = "rca2d"

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Acceleration commands for every UAV in ``own``; see the class notes."""
        n = own.speed.size
        th = most_imminent(own, sensed, self.r_des, planar=True)
        result = AvoidanceResult.idle(n)
        if th.rows.size == 0:
            return result
        rows = th.rows
        j = sensed.j[th.pair]
        rate = los_rate_2d(sensed.dp[th.pair], sensed.vj[th.pair] - own.vel[rows])
        V = own.speed[rows]
        R = turn_radius(own.r_min[rows], th.zem, self.r_des, self.lam)
        # Step 4: clockwise when the LOS rate >= 0. A rate within rounding of zero (a
        # head-on pair: the heading -pi has a sine of -1.2e-16, not 0) counts as zero.
        dv = sensed.vj[th.pair] - own.vel[rows]
        scale = np.hypot(dv[:, 0], dv[:, 1]) / np.maximum(
            np.hypot(sensed.dp[th.pair, 0], sensed.dp[th.pair, 1]), 1e-300)
        turn = np.where(rate >= -1e-12 * scale, -1.0, 1.0)
        a = turn * V * V / R
        psi = own.heading[rows]
        result.accel[rows, 0] = -np.sin(psi) * a
        result.accel[rows, 1] = np.cos(psi) * a
        result.active[rows] = True
        result.partner[rows] = j
        result.zem[rows] = th.zem
        result.tgo[rows] = th.tgo
        return result
