"""The vehicle-model interface."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from agents.fleet import Fleet


class VehicleModel(Protocol):
    """Integrates UAV motion over one tick.

    ``attach`` is called once with the fleet before the first tick, so a model
    can register its own per-UAV state columns. ``step`` advances the UAVs in
    ``slots`` by ``dt`` under the commanded acceleration ``accel`` (m/s^2,
    normal to the velocity; the model saturates it to its own limits) and
    updates ``fleet.pos``, ``fleet.vel`` and ``fleet.heading``.
    """

    name: str

    def attach(self, fleet: Fleet) -> None: ...

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None: ...
