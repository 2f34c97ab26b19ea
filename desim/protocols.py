"""What the world's tick calls: the behaviour and vehicle-model contracts.

A :class:`Behaviour` proposes commands for the UAVs no higher-priority
behaviour claimed; a :class:`VehicleModel` integrates the fleet under the
chosen commands. Both are structural (:class:`typing.Protocol`): any object
with these attributes and methods plugs in, and the world never asks for a
base class. The behaviours and models of the thesis live in
:mod:`desim.agents`; docs/API.md shows how to write one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from desim.context import TickContext
    from desim.fleet import Fleet


class Behaviour(Protocol):
    """A strategy that proposes commands for UAVs.

    Attributes
    ----------
    name : str
        Names its wall-time counter in ``World.timers``.
    priority : int
        Larger wins: the world's arbiter gives each UAV the command of the
        highest-priority behaviour that is active for it.
    mode : int
        The ``desim.fleet.MODE_*`` value recorded for the UAVs it commands.

    A behaviour may also have ``attach(fleet)``, called once when it is added
    to a world, to register the per-UAV fleet columns it keeps.
    """

    name: str
    priority: int
    mode: int

    def command(self, ctx: TickContext, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commands for the UAVs in ``rows``.

        Parameters
        ----------
        ctx : TickContext
            This tick's view of the fleet (live slots, sensing).
        rows : ndarray of int
            Rows of ``ctx.slots`` that no higher-priority behaviour claimed.

        Returns
        -------
        accel : ndarray, shape (len(rows), 3), m/s^2
            Commanded acceleration, normal to the velocity.
        active : ndarray of bool, shape (len(rows),)
            Where this behaviour wants control.
        """
        ...


class VehicleModel(Protocol):
    """Integrates UAV motion over one tick.

    ``attach`` is called once with the fleet before the first tick, so a model
    can register its own per-UAV state columns. ``step`` advances the UAVs in
    ``slots`` by ``dt`` under the commanded acceleration ``accel`` (m/s^2,
    normal to the velocity; the model saturates it to its own limits) and
    updates ``fleet.pos``, ``fleet.vel`` and ``fleet.heading``.

    Attributes
    ----------
    name : str
        Recorded in ``summary.json`` as ``vehicle_model``.
    planar : bool
        True when the model keeps every UAV at the altitude it entered at.
    """

    name: str
    planar: bool

    def attach(self, fleet: Fleet) -> None: ...

    def step(self, fleet: Fleet, slots: np.ndarray, accel: np.ndarray, dt: float) -> None: ...
