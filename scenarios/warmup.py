"""Fill the compiled-kernel cache ahead of the first run (``desim compile``).

Numba compiles a kernel for the argument types of its first call and caches
the result on disk (:mod:`desim.jit`); a process that finds it there loads it
in milliseconds, one that does not compiles it for a second or more. The
first run after an install would pay for every kernel it calls. :func:`warm_up`
runs, shortened, the bundled scenario files of :data:`WARM_UP`, which between
them call every kernel from the code paths of real runs (so with the same
argument types and array layouts), with Numba loaded from the start so that
nothing runs interpreted. ``tests/test_startup.py`` checks that after it no
bundled scenario compiles anything more.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from desim.jit import compilations, kernels
from desim.jit import load as load_numba

#: Folder of the bundled scenario files.
FILES = Path(__file__).resolve().parent / "files"

#: Bundled files whose short runs call every kernel, with what each adds.
WARM_UP: tuple[tuple[str, str], ...] = (
    ("array-flow-all.toml", "the 6-DoF flying wing, planar homing"),
    ("ex-4.5.1.toml", "search, prosecution, sightings, strikes, roundabout paths"),
    ("ex-5.5.1.toml", "interception, moving targets, radio links and their changes"),
    ("fig-2.4.toml", "RCA-2D"),
    ("fig-3.15.toml", "3-D homing"),
    ("flood-csma.toml", "a contended channel's frames with path loss"),
    ("flood-csma-disk.toml", "a contended channel's frames over the unit disk"),
    ("perpendicular-flow.toml", "the 3-D kinematic model"),
    ("table-2.8-case1.toml", "RCA-3D-O"),
)


def shortened(sc: Any) -> dict[str, Any]:
    """Overrides that cut a scenario's run to a few hundred ticks, whatever its kind."""
    kind = sc.kind.name
    if kind == "random_flights":
        return {"random_flights.measure": 200.0, "random_flights.count": 10}
    if kind == "streams":
        return {"scenario.duration": min(sc.si["scenario"]["duration"], 100 * sc.dt)}
    if kind == "rendezvous":
        return {"scenario.duration": min(sc.si["scenario"]["duration"], 300 * sc.dt)}
    return {}


@dataclass(frozen=True)
class WarmUp:
    """What :func:`warm_up` did.

    Attributes
    ----------
    runs : int
        Scenario runs made.
    kernels : int
        Kernels defined by the modules imported (all of them, after the runs).
    compiled : int
        Kernels compiled because the cache had no entry for them (nested
        compilations included); 0 when the cache was already full.
    seconds : float
        Wall time, s.
    """

    runs: int
    kernels: int
    compiled: int
    seconds: float

    def line(self) -> str:
        """One line for the command line."""
        what = (f"compiled {self.compiled} kernel specialisations" if self.compiled
                else "all loaded from the cache")
        return (f"{self.kernels} kernels ready ({what}; {self.runs} short runs, "
                f"{self.seconds:.1f} s)")


def warm_up(files: tuple[tuple[str, str], ...] = WARM_UP) -> WarmUp:
    """Run the files of :data:`WARM_UP` shortened, compiling every kernel they call.

    Returns
    -------
    WarmUp
    """
    from desim.scenarios.execute import execute
    from desim.scenarios.loader import load

    t0 = time.perf_counter()
    load_numba()
    before = compilations()
    for name, _why in files:
        path = FILES / name
        execute(load(path, shortened(load(path))))
    return WarmUp(runs=len(files), kernels=len(kernels()),
                  compiled=compilations() - before, seconds=time.perf_counter() - t0)


__all__ = ["FILES", "WARM_UP", "WarmUp", "shortened", "warm_up"]
