"""A coalition as its members fly it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Plan:
    """A formed coalition.

    Attributes
    ----------
    target, leader : int
    go_ahead : float, s
        When the members leave for the strike.
    strike_t : float, s
        The coalition time: when they strike.
    spend : dict of int to ndarray
        What each member spends of the target's requirement
        (:func:`desim.agents.coalition.consumption`).
    members : tuple of int
    struck : set of int
        The members that have struck.
    id : int
        Unique per run, from 1: the ``data.coalition`` of its trace rows.
    request : int
        The ``msg`` id of the request it answers (-1: formed alone, S1, or by
        the global solution).
    decision : int
        The ``msg`` id of the decision's flood (-1: none).
    committed : set of int
        The members that joined it (heard the decision, or the confirmation).
    acked : set of int
        The members whose acknowledgement reached the leader (``coalition.confirm``).
    acks_closed : bool
        The leader has counted the acknowledgements.
    cancelled : bool
        The leader cancelled it for want of acknowledgements.
    """

    target: int
    leader: int
    go_ahead: float
    strike_t: float
    spend: dict[int, np.ndarray]
    members: tuple[int, ...]
    struck: set[int] = field(default_factory=set)
    id: int = -1
    request: int = -1
    decision: int = -1
    committed: set[int] = field(default_factory=set)
    acked: set[int] = field(default_factory=set)
    acks_closed: bool = False
    cancelled: bool = False

    @property
    def ids(self) -> dict[str, int]:
        """``{"coalition": id, "request": request}``, for trace rows."""
        return {"coalition": self.id, "request": self.request}

    @property
    def complete(self) -> bool:
        """Whether every decided member has joined."""
        return set(self.members) <= self.committed
