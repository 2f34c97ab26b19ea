"""desim — a discrete-event simulator for multi-UAV missions.

The Python API in one place (docs/API.md):

>>> import desim
>>> scenario = desim.load({
...     "scenario": {"kind": "broadcast", "duration": 2.0},
...     "uavs": [{"id": 1, "pos": [0, 0]}, {"id": 2, "pos": [100, 0]}],
...     "network": {"comm_range": 150.0},
...     "broadcasts": [{"t": 0.5, "uav": 1, "go_ahead_after": 1.0}],
... })
>>> run = scenario.run(seed=1)
>>> run.trace[["t", "kind", "uav", "other"]].query("kind == 'recv'").to_dict("records")
[{'t': 0.5, 'kind': 'recv', 'uav': 2, 'other': 1}]

Importing ``desim`` loads nothing else: each name below is imported when it is
first used.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any

from desim import _source, simd

# before anything imports NumPy: the same bits on every x86-64 CPU (desim/simd.py)
simd.pin() or simd.warn_unpinned()

from desim.version import __version__  # noqa: E402

_source.install(Path(__file__).resolve().parent)

#: Public name -> the module that defines it.
_API = {
    "load": "desim.scenarios.loader",
    "Scenario": "desim.scenarios.loader",
    "ScenarioError": "desim.errors",
    "InputError": "desim.errors",
    "Run": "desim.runfolder",
    "World": "desim.world",
    "decode_data": "desim.trace",
}

__all__ = ["InputError", "Run", "Scenario", "ScenarioError", "World", "__version__", "decode_data",
           "load"]

if TYPE_CHECKING:  # pragma: no cover
    from desim.errors import InputError, ScenarioError
    from desim.runfolder import Run
    from desim.scenarios.loader import Scenario, load
    from desim.trace import decode_data
    from desim.world import World


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'desim' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
