"""No avoidance: the baseline against which avoidance laws are judged."""

from __future__ import annotations

from desim.agents.avoidance.base import AvoidanceResult, Law, OwnState
from desim.sensing import Sensed


class NoAvoidance(Law):
    """Never active; every UAV flies its lower-priority behaviour (homing)."""

    name = "none"

    def decide(self, own: OwnState, sensed: Sensed, dt: float) -> AvoidanceResult:
        """Return an inactive result for every UAV."""
        return AvoidanceResult.idle(own.speed.size)
