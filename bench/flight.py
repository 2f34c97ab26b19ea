"""One flying wing under direct autopilot demands: the response studies of Ch. 3.

:func:`fly` integrates one UAV of :mod:`desim.agents.vehicles.flying_wing`
from trimmed level flight, commanding the autopilot rather than the guidance
(Figs. 3.5, 3.6, 3.13, 3.14). ``bench/flying_wing.py responses`` draws the
figures with it, and ``tests/test_flying_wing.py`` checks the responses.
"""

from __future__ import annotations

import desim  # noqa: F401  (before NumPy, as `desim run` does: NumPy keeps off its AVX-512 paths)

# isort: split
import math

import numpy as np

from desim.agents.vehicles.airframe import Airframe
from desim.agents.vehicles.autopilot import Gains
from desim.agents.vehicles.flying_wing import (
    N_STATE,
    SUBSTEP,
    FlyingWing,
    derivatives,
    level_state,
    rk4_step,
)


def fly(autopilot: str, command, duration: float, *, speed: float = 12.0,
        altitude: float = 0.0, airframe: Airframe | None = None, gains: Gains | None = None,
        substep: float = SUBSTEP) -> dict[str, np.ndarray]:
    """Fly one UAV from trimmed level flight under direct autopilot demands.

    For the response studies of 3.3.4 and 3.5.4 (Figs. 3.5, 3.6, 3.13, 3.14),
    which command the autopilot rather than the guidance.

    Parameters
    ----------
    autopilot : {"planar", "spatial"}
    command : callable
        ``command(t) -> (c1, c2)`` at time ``t`` (s). Planar: ``c1`` is the bank
        angle (rad, positive right wing down), ``c2`` is ignored. Spatial:
        ``c1`` is the flight-path angle rate and ``c2`` the course rate (rad/s,
        positive clockwise seen from above, as the thesis' psi).
    duration : float, s
    speed, altitude : float, m/s and m
        The trimmed flight to start from and hold.

    Returns
    -------
    dict of ndarray
        At every RK4 step from 0: ``t`` (s); ``phi``, ``theta``, ``psi``,
        ``alpha``, ``beta``, ``gamma`` (``theta - alpha``) and ``chi`` (course)
        in rad; ``turn_rate`` (psi', rad/s); ``V`` (m/s); ``north``, ``east``,
        ``h`` (m); ``elevator``, ``aileron`` (rad) and ``throttle`` applied.
    """
    model = FlyingWing(autopilot, airframe=airframe, gains=gains, substep=substep)
    tr = model.trim(speed)
    x = level_state(speed, np.array([0.0, 0.0, altitude]), 0.0, tr)
    ref = np.array([speed, altitude, tr.alpha, tr.elevator, tr.throttle, 0.0, 0.0])
    n = max(1, math.ceil(duration / substep - 1e-9))
    h = duration / n
    k1, k2, k3, k4, tmp = (np.empty(N_STATE) for _ in range(5))
    applied = np.empty(3)
    rows = np.empty((n + 1, 16))
    for i in range(n + 1):
        t = i * h
        c1, c2 = command(t)
        ref[5], ref[6] = c1, c2
        derivatives(x, ref, model.code, model.airframe_params, model.gains_params, k1,
                    applied)
        V = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
        alpha = math.atan2(x[2], x[0])
        rows[i] = (t, x[6], x[7], x[8], alpha, math.asin(x[1] / V), x[7] - alpha,
                   math.atan2(k1[10], k1[9]), k1[8], V, x[9], x[10], x[11], *applied)
        if i < n:
            rk4_step(x, ref, model.code, model.airframe_params, model.gains_params, h, k1, k2,
                     k3, k4, tmp, applied)
    names = ("t", "phi", "theta", "psi", "alpha", "beta", "gamma", "chi", "turn_rate", "V",
             "north", "east", "h", "elevator", "aileron", "throttle")
    return {k: rows[:, j].copy() for j, k in enumerate(names)}
