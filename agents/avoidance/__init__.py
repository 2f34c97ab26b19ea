"""Collision-avoidance laws, chosen by ``avoidance.method``.

Every law has the same array-in/array-out signature (see
:class:`agents.avoidance.base.AvoidanceLaw`): it gets the true own state of
each UAV and the *perceived* neighbour pairs, and returns an acceleration
command, an active mask and the partner each active UAV avoids.
"""

from __future__ import annotations

from agents.avoidance.base import AvoidanceLaw, AvoidanceResult
from agents.avoidance.none import NoAvoidance
from agents.avoidance.rca2d import RCA2D
from agents.avoidance.rca3d import RCA3DI, RCA3DO, RCA3DIMiss, RCA3DOMiss, RCA3DOSplit
from agents.avoidance.sgt import SGT

METHODS: dict[str, type[AvoidanceLaw]] = {
    "none": NoAvoidance,
    "rca2d": RCA2D,
    "rca3d_o": RCA3DO,
    "rca3d_i": RCA3DI,
    "rca3d_o_split": RCA3DOSplit,
    "rca3d_o_miss": RCA3DOMiss,
    "rca3d_i_miss": RCA3DIMiss,
    "sgt": SGT,
}

__all__ = [
    "METHODS",
    "RCA2D",
    "RCA3DI",
    "RCA3DO",
    "SGT",
    "AvoidanceLaw",
    "AvoidanceResult",
    "NoAvoidance",
    "RCA3DIMiss",
    "RCA3DOMiss",
    "RCA3DOSplit",
]
