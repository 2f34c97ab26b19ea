"""Compiled per-tick kernels.

The tick path of a small fleet (a mission of 10 UAVs) is dominated by the fixed
cost of each NumPy call, a microsecond or two whatever the array size, not by
arithmetic. The few loops that run every tick are therefore written once as
plain loops over the fleet and compiled with Numba (:func:`kernel`): one call
costs about a microsecond and the loop itself runs at C speed, for 10 UAVs as
for 5000.

Kernels are pure functions of arrays: they read the fleet's columns and write
only the output arrays they are given. Each keeps its uncompiled Python source
as ``kernel.py_func``, which the tests run against the compiled one.

Setting the environment variable ``NUMBA_DISABLE_JIT=1`` runs every kernel as
plain Python (slow, but easy to step through in a debugger).

The on-disk cache of a kernel is invalidated when *its own* source file
changes, not when a kernel it calls in another module does. So kernels call
kernels of their own module only, with one exception: the interception
kernels of ``agents/strike/intercept.py`` call ``_roundabout_one`` of
``agents/strike/roundabout.py``. After editing that function, touch
``intercept.py`` (or delete the ``*.nbi`` / ``*.nbc`` files under
``__pycache__``). An installed release is unaffected: every file is new.
Small helpers such as the angle wrap are therefore written out in each kernel,
not shared across modules.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """Compile ``fn`` as a per-tick kernel.

    ``nopython`` mode, cached on disk next to the source (so a process
    compiles each kernel once per installation), NumPy's error model (a
    division by zero gives ``inf`` or ``nan`` as in array code, no
    exception) and no fast-math (results are the IEEE ones).
    """
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


__all__ = ["kernel"]
