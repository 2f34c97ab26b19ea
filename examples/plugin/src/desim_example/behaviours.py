"""``orbit``: every UAV circles a fixed point.

A behaviour to show the contract of :class:`desim.protocols.Behaviour`: it
proposes one acceleration per UAV, normal to the velocity, and says where it
wants control.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from desim.context import TickContext
from desim.fleet import MODE_HOMING
from desim.params import Param


class Orbit:
    """Fly a circle of ``radius`` about ``(x, y)``, counter-clockwise.

    The command is the centripetal ``V^2 / radius`` plus a proportional pull
    onto the circle, limited by each UAV's vehicle model. With priority 15 it
    outranks homing (10) and yields to avoidance (60).

    Parameters
    ----------
    x, y : float, m
        Centre.
    radius : float, m
    gain : float, 1/s
        Pull onto the circle per metre of radial error, per unit speed.
    """

    name = "orbit"
    priority = 15
    mode = MODE_HOMING
    params: ClassVar[dict[str, Param]] = {
        "x": Param("length", 0.0, doc="centre x"),
        "y": Param("length", 0.0, doc="centre y"),
        "radius": Param("length", 500.0, positive=True, doc="orbit radius"),
        "gain": Param("float", 0.01, nonnegative=True, doc="pull onto the circle, 1/s"),
    }

    def __init__(self, x: float = 0.0, y: float = 0.0, radius: float = 500.0,
                 gain: float = 0.01) -> None:
        self.centre = np.array([x, y], dtype=float)
        self.radius = float(radius)
        self.gain = float(gain)

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for ``rows`` of ``ctx.slots``: all of them want to orbit."""
        s = ctx.slots[rows]
        f = ctx.fleet
        rel = f.pos[s, :2] - self.centre
        r = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
        v = f.speed[s]
        psi = f.heading[s]
        # centripetal to the left, plus a pull inwards when outside the circle
        a = v * v / self.radius + self.gain * v * (r - self.radius)
        accel = np.zeros((s.size, 3))
        accel[:, 0] = -np.sin(psi) * a
        accel[:, 1] = np.cos(psi) * a
        return accel, np.ones(s.size, dtype=bool)
