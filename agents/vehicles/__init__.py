"""Vehicle models, chosen by name.

A model integrates the fleet over one tick:
``model.step(fleet, slots, accel, dt)`` with ``accel`` the commanded
acceleration, shape (len(slots), 3), m/s^2, normal to the velocity. Models keep
any extra state they need as fleet columns (registered in ``attach``), and may
sub-step internally (a 6-DoF model integrates with RK4 sub-steps of 0.01 s
inside one tick), so callers never change.
"""

from __future__ import annotations

from agents.vehicles.base import VehicleModel
from agents.vehicles.flying_wing import FlyingWing, FlyingWing2D, FlyingWing3D
from agents.vehicles.kinematic2d import Kinematic2D
from agents.vehicles.kinematic3d import Kinematic3D

MODELS: dict[str, type[VehicleModel]] = {
    "kinematic2d": Kinematic2D,
    "kinematic3d": Kinematic3D,
    "flying_wing2d": FlyingWing2D,
    "flying_wing3d": FlyingWing3D,
}

__all__ = ["MODELS", "FlyingWing", "FlyingWing2D", "FlyingWing3D", "Kinematic2D", "Kinematic3D",
           "VehicleModel"]
