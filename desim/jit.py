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

**Loaded on first call.** Importing a module that defines kernels imports
neither Numba nor compiles anything: :func:`kernel` returns a :class:`Kernel`,
which imports Numba and builds the dispatcher when it is first called (or
asked for a dispatcher attribute such as ``signatures``). At that moment every
kernel of the same module is swapped in that module's namespace for its
dispatcher, so that kernels calling kernels compile, and the module's own
calls reach the dispatcher directly. A run that calls no kernel never loads
Numba (about half a second of start-up: its import and its compiler's set-up
on the first call, even when the kernel comes from the cache).

**Small runs stay interpreted.** A kernel declared ``kernel(interpret_first=True)``
(a short loop of exact arithmetic and C-library maths, whose Python source
gives the compiled result bit for bit, tested) runs as its Python source while
Numba is not loaded, until such kernels have taken :data:`INTERPRET_BUDGET`
seconds in the process; then Numba is loaded and from the next call on every
kernel runs compiled. As in renting before buying, a long run loses at most
that budget, and a short one (a flood study of a few UAVs, some hundred
ticks) never pays Numba's fixed cost. A scenario that can tell it will run long
loads Numba before its run instead (:func:`load`; a broadcast over a
contending MAC of many frames, ``desim.scenarios.broadcast.COMPILED_FRAMES``,
unless its fleet is at rest over the unit disk, when its frames make no
compiled call).
Any other kernel loads Numba on its first call.

**Cold caches.** The first time a process has to compile a kernel (its cache
holds no matching entry: a new install, an edited source), it prints one line
``compiling kernels, once`` on stderr: compiling takes seconds where loading
takes milliseconds. ``desim compile`` (:func:`desim.scenarios.warmup.warm_up`)
fills the cache for every kernel ahead of time.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_OPTIONS = {"nogil": True, "error_model": "numpy"}

#: The line printed on stderr before the first compilation in a process.
COMPILING = "compiling kernels, once"

_announced = False
_compiled = 0  # compilations (cache misses) in this process, nested ones included

#: Seconds that ``interpret_first`` kernels may run as Python in a process
#: before Numba is loaded (about half its fixed cost: its import and set-up).
INTERPRET_BUDGET = 0.25

_interpreted_s = 0.0  # spent so far in interpreted calls (outermost ones only)
_depth = 0  # interpreted calls in progress (a kernel calling kernels)


def fallback_cache_dir() -> Path:
    """The cache folder used when Numba finds no writable place of its own."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"desim-numba-{uid}"


def _no_locator(exc: RuntimeError) -> bool:
    return "no locator available" in str(exc)


def _announce_compilations() -> None:
    """Print :data:`COMPILING` on stderr at the first cache miss of this process.

    Numba triggers its ``numba:compile`` event only when it compiles (a kernel
    loaded from the cache does not), so the line appears exactly when a
    kernel takes seconds rather than milliseconds.
    """
    from numba.core import event

    class _Notice(event.Listener):
        def on_start(self, _event: Any) -> None:
            global _announced, _compiled
            _compiled += 1
            if not _announced:
                _announced = True
                print(COMPILING, file=sys.stderr, flush=True)

        def on_end(self, _event: Any) -> None:
            pass

    event.register("numba:compile", _Notice())


_numba: Any = None


def _load_numba() -> Any:
    """Import Numba (once per process) and start announcing compilations."""
    global _numba
    if _numba is None:
        import numba

        _announce_compilations()
        _numba = numba
    return _numba


def _njit(fn: Callable[..., Any]) -> Any:
    """The Numba dispatcher of ``fn``, cached on disk where a place can be written."""
    numba = _load_numba()
    from numba.core import config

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


#: Every kernel defined so far, in the order of definition.
_ALL: list[Kernel] = []


class Kernel:
    """A per-tick kernel whose Numba dispatcher is built on first use.

    Calling it calls the dispatcher (compiling or loading from the cache on
    the first call, as Numba does); any other attribute is the dispatcher's
    (``signatures``, ``inspect_types`` ...), except ``py_func``, the Python
    source, which needs no Numba.

    Parameters
    ----------
    fn : callable
        The kernel's Python source, a module-level function.
    interpret_first : bool
        Run ``fn`` itself while Numba is not loaded and the interpreted
        budget lasts (see the module notes).
    """

    def __init__(self, fn: Callable[..., Any], *, interpret_first: bool = False) -> None:
        self.py_func = fn
        self.interpret_first = interpret_first
        self.__name__ = fn.__name__
        self.__qualname__ = fn.__qualname__
        self.__module__ = fn.__module__
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn
        self._dispatcher: Any = None
        _ALL.append(self)

    @property
    def dispatcher(self) -> Any:
        """The Numba dispatcher (built, with those of the module's other kernels, now)."""
        if self._dispatcher is None:
            _materialise(self.py_func.__globals__)
        return self._dispatcher

    def _build(self) -> Any:
        if self._dispatcher is None:
            self._dispatcher = _njit(self.py_func)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        if self.interpret_first and _numba is None and _interpreted_s < INTERPRET_BUDGET:
            return _interpret(self.py_func, args)
        return self.dispatcher(*args)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "_dispatcher":
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        state = "loaded" if self._dispatcher is not None else "not loaded"
        return f"<kernel {self.__module__}.{self.__qualname__} ({state})>"


def _interpret(fn: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    """Call a kernel's Python source, adding its time to the interpreted budget."""
    global _interpreted_s, _depth
    if _depth:
        return fn(*args)
    _depth += 1
    t0 = time.perf_counter()
    try:
        return fn(*args)
    finally:
        _depth -= 1
        _interpreted_s += time.perf_counter() - t0


def _materialise(namespace: dict[str, Any], done: set[int] | None = None) -> None:
    """Build the dispatcher of every kernel named in a module's ``namespace`` and put
    it there in the kernel's place (Numba resolves the kernels a kernel calls
    from its module's globals, and needs dispatchers there); the same for the
    modules of kernels it imported from elsewhere, whose own calls Numba
    resolves in their modules."""
    done = set() if done is None else done
    if id(namespace) in done:
        return
    done.add(id(namespace))
    for name, value in list(namespace.items()):
        if isinstance(value, Kernel):
            namespace[name] = value._build()
            _materialise(value.py_func.__globals__, done)


def kernel(fn: F | None = None, *, interpret_first: bool = False) -> Any:
    """Compile ``fn`` as a per-tick kernel (``@kernel`` or ``@kernel(interpret_first=True)``).

    ``nopython`` mode, cached on disk (so a process compiles each kernel once
    per installation; see the module notes for where), NumPy's error model (a
    division by zero gives ``inf`` or ``nan`` as in array code, no
    exception) and no fast-math (results are the IEEE ones). Nothing is
    imported or compiled until the first call (:class:`Kernel`); with
    ``interpret_first``, not before the interpreted budget is spent.
    """
    if fn is None:
        return lambda f: Kernel(f, interpret_first=interpret_first)
    return Kernel(fn)


def load() -> None:
    """Load Numba now: from here on every kernel runs compiled, none interpreted."""
    _load_numba()


def numba_loaded() -> bool:
    """Whether Numba is loaded in this process (then a kernel call costs no start-up):
    for code that has an array path too and takes the kernel only when it is free."""
    return _numba is not None


def compilations() -> int:
    """Kernels compiled (not found in the cache) in this process so far."""
    return _compiled


def kernels() -> list[Kernel]:
    """Every kernel of the modules imported so far, by module and name."""
    return sorted(_ALL, key=lambda k: (k.__module__, k.__qualname__))


def loaded(k: Kernel) -> bool:
    """Whether ``k`` has a compiled (or cache-loaded) specialisation in this process."""
    return k._dispatcher is not None and bool(k._dispatcher.signatures)


__all__ = ["COMPILING", "INTERPRET_BUDGET", "Kernel", "compilations", "fallback_cache_dir",
           "kernel", "kernels", "load", "loaded", "numba_loaded"]
