"""No avoidance: the baseline against which avoidance laws are judged."""

from __future__ import annotations

from agents.avoidance.base import AvoidanceResult, OwnState
from agents.sensing import Sensed


class NoAvoidance:
    """Never active; every UAV flies its lower-priority behaviour (homing)."""

    name = "none"

    def __init__(self, **_params: float) -> None:
        pass

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Return an inactive result for every UAV."""
        return AvoidanceResult.idle(own.speed.size)
