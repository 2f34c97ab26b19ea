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

**Where the cache goes.** Numba puts it in ``__pycache__`` beside the source,
or else in ``~/.cache/numba`` (``NUMBA_CACHE_DIR`` overrides both). When
neither is writable (a read-only install and a read-only home), the kernels
are cached in ``<tmp>/desim-numba-<uid>`` instead, and when that cannot be
written either they compile in memory for each process. A run works in every
case; only the first call of each kernel in a process costs more.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import config

F = TypeVar("F", bound=Callable[..., Any])

_OPTIONS = {"nogil": True, "error_model": "numpy"}


def fallback_cache_dir() -> Path:
    """The cache folder used when Numba finds no writable place of its own."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"desim-numba-{uid}"


def _no_locator(exc: RuntimeError) -> bool:
    return "no locator available" in str(exc)


def kernel(fn: F) -> F:
    """Compile ``fn`` as a per-tick kernel.

    ``nopython`` mode, cached on disk (so a process compiles each kernel once
    per installation; see the module notes for where), NumPy's error model (a
    division by zero gives ``inf`` or ``nan`` as in array code, no
    exception) and no fast-math (results are the IEEE ones).
    """
    try:
        return numba.njit(cache=True, **_OPTIONS)(fn)
    except RuntimeError as exc:
        if not _no_locator(exc):
            raise
    try:  # neither __pycache__ nor the home folder is writable: a temporary folder
        folder = fallback_cache_dir()
        folder.mkdir(mode=0o700, exist_ok=True)
        config.CACHE_DIR = str(folder)
        return numba.njit(cache=True, **_OPTIONS)(fn)
    except (OSError, RuntimeError):  # nowhere to write: compile in memory, per process
        config.CACHE_DIR = ""
        return numba.njit(cache=False, **_OPTIONS)(fn)


__all__ = ["kernel"]
