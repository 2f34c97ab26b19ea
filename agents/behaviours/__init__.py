"""Behaviours: each returns a command and an active mask for a set of UAVs.

The world's arbiter gives each UAV the command of the highest-priority active
behaviour (DESIGN.md: collision avoidance > prosecution > rendezvous >
directed search > search > homing).
"""

from agents.behaviours.base import PRIORITY, Behaviour

__all__ = ["PRIORITY", "Behaviour"]
