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
    """

    target: int
    leader: int
    go_ahead: float
    strike_t: float
    spend: dict[int, np.ndarray]
    members: tuple[int, ...]
    struck: set[int] = field(default_factory=set)
