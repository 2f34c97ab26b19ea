"""The behaviour interface and the fixed priority order."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from agents.context import TickContext

#: Larger wins. Fixed by DESIGN.md.
PRIORITY = {
    "avoidance": 60,
    "prosecution": 50,
    "rendezvous": 40,
    "directed_search": 30,
    "search": 20,
    "homing": 10,
}


class Behaviour(Protocol):
    """A strategy that proposes commands for UAVs.

    Attributes
    ----------
    name : str
    priority : int
        See :data:`PRIORITY`.
    mode : int
        The ``agents.fleet.MODE_*`` value recorded for UAVs it commands.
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
