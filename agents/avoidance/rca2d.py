"""RCA-2D: reactive collision avoidance in the plane (Algorithms 2.1 and 2.3, 2.4.1)."""

from __future__ import annotations

import math

import numpy as np

from desim.agents.avoidance.base import AvoidanceResult, OwnState, ReactiveLaw, most_imminent
from desim.jit import kernel
from desim.sensing import Sensed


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
    (LOS rate 0) therefore both turn right (docs/MODEL.md).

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
        R = turn_radius(own.r_min[rows], th.zem, self.r_des, self.lam)
        _turn_accel(sensed.dp, sensed.vj, th.pair, own.vel, own.heading, own.speed, rows,
                    R, result.accel)
        result.active[rows] = True
        result.partner[rows] = sensed.j[th.pair]
        result.zem[rows] = th.zem
        result.tgo[rows] = th.tgo
        return result


@kernel
def _turn_accel(dp, vj, pair, vel, heading, speed, rows, R, accel):  # pragma: no cover
    """Step 4 of 2.4.1 for threat ``k`` of UAV ``rows[k]`` (pair ``pair[k]``), into ``accel``.

    The LOS rate is Eq. (2.6) (:func:`desim.agents.geometry.conflict.los_rate_2d`);
    the turn is clockwise when it is ``>= 0``, where a rate within rounding of
    zero (a head-on pair: the heading -pi has a sine of -1.2e-16, not 0) counts
    as zero. ``R`` is Eq. (2.8), computed outside (NumPy's ``exp``, as the
    array code this replaced, so that planar trajectories stay exactly the same).
    """
    for k in range(rows.size):
        p = pair[k]
        r = rows[k]
        d0 = dp[p, 0]
        d1 = dp[p, 1]
        w0 = vj[p, 0] - vel[r, 0]
        w1 = vj[p, 1] - vel[r, 1]
        r2 = d0 * d0 + d1 * d1
        rate = (d0 * w1 - d1 * w0) / r2 if r2 > 0.0 else 0.0
        scale = math.hypot(w0, w1) / max(math.hypot(d0, d1), 1e-300)
        turn = -1.0 if rate >= -1e-12 * scale else 1.0
        V = speed[r]
        a = turn * V * V / R[k]
        psi = heading[r]
        accel[r, 0] = -math.sin(psi) * a
        accel[r, 1] = math.cos(psi) * a
