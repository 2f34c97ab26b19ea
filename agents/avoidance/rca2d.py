"""RCA-2D: reactive collision avoidance in the plane (Algorithms 2.1 and 2.3, 2.4.1)."""

from __future__ import annotations

import math

import numpy as np

from desim.agents.avoidance.base import AvoidanceResult, OwnState, ReactiveLaw, _least_tgo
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
        Infinite where the exponent overflows (a gain so large that the law
        asks for no turn at that ZEM: ``V / R = 0``), as in the compiled RCA-2D
        pass; NumPy's overflow warning is not raised for it.
    """
    with np.errstate(over="ignore"):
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
        """Acceleration commands for every UAV in ``own``; see the class notes.

        Steps 2-4 in one compiled pass (:func:`_decide_planar`); the threat is
        the one :func:`~desim.agents.avoidance.base.most_imminent` picks.
        """
        n = own.speed.size
        if len(sensed) == 0:
            return AvoidanceResult.idle(n)
        accel, active = np.empty((n, 3)), np.empty(n, np.bool_)
        partner, zem, tgo = np.empty(n, np.int64), np.empty(n), np.empty(n)
        _decide_planar(sensed.i, sensed.j, sensed.dp, sensed.vj, own.vel, own.heading,
                       own.speed, own.r_min, own.cooperative, self.r_des, self.lam,
                       accel, active, partner, zem, tgo)
        return AvoidanceResult(accel, active, partner, zem, tgo)


@kernel
def _decide_planar(i, j, dp, vj, vel, heading, speed, r_min, cooperative, r_des, lam,
                   accel, active, partner, zem, tgo):  # pragma: no cover - compiled
    """Steps 2-4 of 2.4.1 for every UAV, into the result arrays; the number avoiding.

    The threat of each cooperative UAV is the one of least positive time to go
    with ``ZEM <= r_des``, the first in pair order among equal ones (found by
    :func:`~desim.agents.avoidance.base._least_tgo`); the turn radius is
    Eq. (2.8), ``R = Rmin exp(lam ZEM / Rdes)`` (:func:`turn_radius`), and the
    turn is Step 4: clockwise when the LOS rate of Eq. (2.6)
    (:func:`desim.agents.geometry.conflict.los_rate_2d`) is ``>= 0``, where a
    rate within rounding of zero (a head-on pair: the heading -pi has a sine
    of -1.2e-16, not 0) counts as zero. ``math.exp`` is the C library's, as
    NumPy's ``exp`` (:mod:`desim.simd`). UAVs without a threat get no
    acceleration, ``active`` False, ``partner`` -1 and NaN ``zem``, ``tgo``.
    """
    n = vel.shape[0]
    for r in range(n):
        accel[r, 0] = 0.0
        accel[r, 1] = 0.0
        accel[r, 2] = 0.0
        active[r] = False
        partner[r] = -1
        zem[r] = np.nan
        tgo[r] = np.nan
    rows, pick = np.empty(n, np.int64), np.empty(n, np.int64)
    z, t = np.empty(n), np.empty(n)
    k = _least_tgo(i, dp, vj, vel, cooperative, np.full(n, r_des), rows, pick, z, t)
    for m in range(k):
        r = rows[m]
        p = pick[m]
        zem[r] = z[m]
        tgo[r] = t[m]
        R = r_min[r] * math.exp(lam * zem[r] / r_des)
        d0 = dp[p, 0]
        d1 = dp[p, 1]
        w0 = vj[p, 0] - vel[r, 0]
        w1 = vj[p, 1] - vel[r, 1]
        r2 = d0 * d0 + d1 * d1
        rate = (d0 * w1 - d1 * w0) / r2 if r2 > 0.0 else 0.0
        scale = math.hypot(w0, w1) / max(math.hypot(d0, d1), 1e-300)
        turn = -1.0 if rate >= -1e-12 * scale else 1.0
        V = speed[r]
        a = turn * V * V / R
        psi = heading[r]
        accel[r, 0] = -math.sin(psi) * a
        accel[r, 1] = math.cos(psi) * a
        active[r] = True
        partner[r] = j[p]
    return k
