"""``veer``: turn hard away from the nearest predicted conflict.

A deliberately simple law to show the contract of
:class:`desim.agents.avoidance.base.AvoidanceLaw`: arrays in, arrays out, no
loop over UAVs.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from desim.agents.avoidance import AvoidanceResult, Law, OwnState
from desim.agents.avoidance.base import most_imminent
from desim.params import REQUIRED, Param
from desim.sensing import Sensed


class Veer(Law):
    """Among the neighbours with ZEM <= ``r_des`` and 0 < tgo <= ``horizon``, take the
    most imminent and turn at the full turn rate away from it (to the side it is not on).

    Parameters
    ----------
    r_des : float, m
        Desired separation.
    horizon : float, s
        Conflicts further ahead are ignored.
    """

    name = "veer"
    params: ClassVar[dict[str, Param]] = {
        "r_des": Param("length", REQUIRED, positive=True, doc="desired separation"),
        "horizon": Param("time", 120.0, positive=True, doc="look-ahead, s"),
    }
    calls = 0  # for the tests: how often a law of this class decided

    def __init__(self, r_des: float, horizon: float = 120.0) -> None:
        self.r_des = float(r_des)
        self.horizon = float(horizon)

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Commands for every UAV in ``own``."""
        type(self).calls += 1
        result = AvoidanceResult.idle(own.speed.size)
        th = most_imminent(own, sensed, self.r_des, planar=True)
        near = th.tgo <= self.horizon
        rows, pair = th.rows[near], th.pair[near]
        if rows.size == 0:
            return result
        dp = sensed.dp[pair]  # where the threat is, seen from the UAV
        psi = own.heading[rows]
        left = np.cos(psi) * dp[:, 1] - np.sin(psi) * dp[:, 0] > 0  # threat on the left
        turn = np.where(left, -1.0, 1.0)  # so turn right, and the other way
        a = turn * own.speed[rows] ** 2 / own.r_min[rows]
        result.accel[rows, 0] = -np.sin(psi) * a
        result.accel[rows, 1] = np.cos(psi) * a
        result.active[rows] = True
        result.partner[rows] = sensed.j[pair]
        result.zem[rows] = th.zem[near]
        result.tgo[rows] = th.tgo[near]
        return result
