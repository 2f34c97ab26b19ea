"""Vehicle models, chosen by ``uav.model``.

A model integrates the fleet over one tick:
``model.step(fleet, slots, accel, dt)`` with ``accel`` the commanded
acceleration, shape (len(slots), 3), m/s^2, normal to the velocity (the
contract is :class:`desim.protocols.VehicleModel`). Models keep any extra
state they need as fleet columns (registered in ``attach``), and may sub-step
internally (a 6-DoF model integrates with RK4 sub-steps of 0.01 s inside one
tick), so callers never change.

:data:`MODELS` is the registry (entry-point group ``desim.vehicles``, or
``"package.module:ClassName"``); a model class declares ``planar`` (it keeps
each UAV at the altitude it entered at). :data:`FAMILIES` are the choices that
pick a planar or a spatial model by what the scenario needs. The flying-wing
models are registered by reference: their module (and SciPy's optimiser,
which trims them) is imported when a scenario first names one.

>>> resolve("auto", three_d=True), resolve("flying_wing", three_d=False)
('kinematic3d', 'flying_wing2d')
>>> MODELS["kinematic2d"].planar
True
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from desim.agents.vehicles.kinematic2d import Kinematic2D
from desim.agents.vehicles.kinematic3d import Kinematic3D
from desim.protocols import VehicleModel
from desim.registry import Registry

if TYPE_CHECKING:  # pragma: no cover
    from desim.agents.vehicles.flying_wing import FlyingWing, FlyingWing2D, FlyingWing3D

_FLYING_WING = "desim.agents.vehicles.flying_wing"


def check_model(obj: Any) -> str | None:
    """Why ``obj`` cannot serve as a vehicle model (None when it can)."""
    if not isinstance(obj, type):
        return "expected a class"
    for method in ("attach", "step"):
        if not callable(getattr(obj, method, None)):
            return f"it has no {method} method"
    if not isinstance(getattr(obj, "planar", None), bool):
        return "it must declare planar = True or False"
    return None


#: The vehicle models, by name.
MODELS: Registry[type[VehicleModel]] = Registry("vehicle model", "desim.vehicles",
                                                check=check_model)
for _name, _cls in (("kinematic2d", Kinematic2D), ("kinematic3d", Kinematic3D)):
    MODELS.register(_name, _cls)
MODELS.register_lazy("flying_wing2d", f"{_FLYING_WING}:FlyingWing2D")
MODELS.register_lazy("flying_wing3d", f"{_FLYING_WING}:FlyingWing3D")


def __getattr__(name: str) -> Any:
    """The flying-wing classes, imported on first use."""
    if name in ("FlyingWing", "FlyingWing2D", "FlyingWing3D"):
        value = getattr(import_module(_FLYING_WING), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Choices of ``uav.model`` that name a pair (planar, spatial) of models.
FAMILIES: dict[str, tuple[str, str]] = {
    "auto": ("kinematic2d", "kinematic3d"),
    "flying_wing": ("flying_wing2d", "flying_wing3d"),
}


def resolve(choice: str, *, three_d: bool) -> str:
    """The model name ``uav.model = choice`` flies: a family's spatial member when
    the law or the geometry is 3-D, its planar one otherwise; other names as given."""
    pair = FAMILIES.get(choice)
    if pair is None:
        return choice
    return pair[1] if three_d else pair[0]


__all__ = ["FAMILIES", "MODELS", "FlyingWing", "FlyingWing2D", "FlyingWing3D", "Kinematic2D",
           "Kinematic3D", "VehicleModel", "resolve"]
