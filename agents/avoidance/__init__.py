"""Collision-avoidance laws, chosen by ``avoidance.method``.

Every law has the same array-in/array-out signature (see
:class:`desim.agents.avoidance.base.AvoidanceLaw`): it gets the true own state
of each UAV and the *perceived* neighbour pairs, and returns an acceleration
command, an active mask and the partner each active UAV avoids.

:data:`METHODS` is the registry of laws. Besides the built-in names below, a
scenario may name a law an installed package registers under the entry-point
group ``desim.avoidance``, or any importable class as
``"package.module:ClassName"`` (docs/API.md, "Plugins"). Each law declares
its own parameters and properties; the schema reads them from here.

>>> sorted(n for n in METHODS.builtin() if not METHODS[n].experiment)
['none', 'rca2d', 'rca3d_i', 'rca3d_o', 'sgt']
>>> METHODS["rca3d_o"].three_d, sorted(METHODS["rca2d"].params)
(True, ['lam', 'r_des'])
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from desim.agents.avoidance.base import AvoidanceLaw, AvoidanceResult, Law, OwnState
from desim.agents.avoidance.none import NoAvoidance
from desim.agents.avoidance.rca2d import RCA2D
from desim.agents.avoidance.rca3d import RCA3DI, RCA3DO, RCA3DIMiss, RCA3DOMiss, RCA3DOSplit
from desim.agents.avoidance.sgt import SGT
from desim.params import Param
from desim.registry import Registry


def check_law(obj: Any) -> str | None:
    """Why ``obj`` cannot serve as an avoidance law (None when it can)."""
    if not isinstance(obj, type):
        return "expected a class"
    if not callable(getattr(obj, "decide", None)):
        return "it has no decide(own, sensed, dt) method"
    params = getattr(obj, "params", {})
    if not isinstance(params, Mapping) or not all(isinstance(p, Param) for p in params.values()):
        return "its params must map names to desim.params.Param"
    return None


#: The avoidance laws, by name.
METHODS: Registry[type[Any]] = Registry("avoidance law", "desim.avoidance", check=check_law)
for _law in (NoAvoidance, RCA2D, RCA3DO, RCA3DI, RCA3DOSplit, RCA3DOMiss, RCA3DIMiss, SGT):
    METHODS.register(_law.name, _law)


def declared(law: type) -> dict[str, Any]:
    """A law's declared properties, with the defaults of :class:`Law` filled in."""
    return {k: getattr(law, k, getattr(Law, k))
            for k in ("params", "three_d", "uses_destination", "experiment")}


__all__ = [
    "METHODS",
    "RCA2D",
    "RCA3DI",
    "RCA3DO",
    "SGT",
    "AvoidanceLaw",
    "AvoidanceResult",
    "Law",
    "NoAvoidance",
    "OwnState",
    "RCA3DIMiss",
    "RCA3DOMiss",
    "RCA3DOSplit",
    "declared",
]
