"""Behaviours: each returns a command and an active mask for a set of UAVs.

The world's arbiter gives each UAV the command of the highest-priority active
behaviour (:data:`~desim.agents.behaviours.priority.PRIORITY`: collision
avoidance > prosecution > rendezvous > search > homing). The contract is
:class:`desim.protocols.Behaviour`.

:data:`BEHAVIOURS` is the registry of behaviours a scenario file may add in
its ``[[behaviours]]`` tables: those installed packages register under the
entry-point group ``desim.behaviours``, or any importable class named as
``"package.module:ClassName"``. The thesis' own behaviours are wired by the
scenario kinds and are not in it. A behaviour class declares ``name``,
``priority``, ``mode`` and ``params`` (:class:`desim.params.Param` by file
key; the constructor takes their SI names).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from desim.agents.behaviours.priority import PRIORITY
from desim.params import Param
from desim.registry import Registry


def check_behaviour(obj: Any) -> str | None:
    """Why ``obj`` cannot serve as a behaviour (None when it can)."""
    if not isinstance(obj, type):
        return "expected a class"
    if not callable(getattr(obj, "command", None)):
        return "it has no command(ctx, rows) method"
    for attr in ("priority", "mode"):
        v = getattr(obj, attr, None)
        if not isinstance(v, int) or isinstance(v, bool):
            return f"it must declare an integer {attr}"
    if not isinstance(getattr(obj, "name", None), str):
        return "it must declare a name"
    params = getattr(obj, "params", {})
    if not isinstance(params, Mapping) or not all(isinstance(p, Param) for p in params.values()):
        return "its params must map names to desim.params.Param"
    return None


#: Behaviours a scenario file may add, by name.
BEHAVIOURS: Registry[type] = Registry("behaviour", "desim.behaviours", check=check_behaviour)

__all__ = ["BEHAVIOURS", "PRIORITY", "check_behaviour"]
