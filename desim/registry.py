"""Registries: strategies chosen by name, built in or from plugins.

A :class:`Registry` maps names to objects (avoidance-law classes, vehicle-model
classes, behaviour classes, scenario kinds). A name is found, in this order:

1. among the built-in entries, registered by the module that defines them;
2. among the entry points of the registry's group (``desim.avoidance``,
   ``desim.vehicles``, ``desim.behaviours``, ``desim.kinds``) of the installed
   packages;
3. as a reference ``"package.module:Name"`` to any importable object.

A built-in entry may also be registered by reference
(:meth:`Registry.register_lazy`): its name is listed at once, and its module
imported only when the entry is first looked up, so that a registry of many
entries costs nothing to import until one is used.

Each registry may check what it finds (a law must have ``decide`` and
``params``, say); a name that cannot be found or fails the check raises
:class:`UnknownNameError`, whose message says why in one line.

The registry is the single source of truth about its entries: the scenario
schema reads the choices, and each entry's declared properties (its
``params``, whether a law is 3-D), from it.

>>> reg = Registry("colour", "desim.example-colours")
>>> reg.register("red", (255, 0, 0))
(255, 0, 0)
>>> reg["red"], "red" in reg, "blue" in reg
((255, 0, 0), True, False)
>>> reg["math:pi"]
3.141592653589793
>>> reg["blue"]
Traceback (most recent call last):
...
desim.registry.UnknownNameError: blue: expected one of "red" or a reference "package.module:Name"
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

T = TypeVar("T")


#: Whether a name resolved to a plugin's object (an entry point or a reference) in
#: this process, so that code from outside desim ran (:func:`plugins_loaded`).
_plugins_loaded = False


def plugins_loaded() -> bool:
    """Whether any registry has resolved a name to an entry point's or a reference's
    object in this process (plugin code was imported)."""
    return _plugins_loaded


class UnknownNameError(LookupError):
    """A name a registry cannot resolve; ``str()`` is one line saying why."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


def is_reference(name: str) -> bool:
    """True for a ``"package.module:Name"`` reference.

    >>> is_reference("pkg.mod:Law"), is_reference("rca2d")
    (True, False)
    """
    return ":" in name


def import_reference(name: str) -> Any:
    """The object a ``"package.module:Name"`` reference names.

    ``Name`` may be dotted (``"pkg.mod:Outer.Inner"``).

    Raises
    ------
    UnknownNameError
        When the module does not import or has no such attribute.
    """
    module_name, _, attr = name.partition(":")
    if not module_name or not attr:
        raise UnknownNameError(f'{name}: expected a reference "package.module:Name"')
    try:
        obj: Any = importlib.import_module(module_name)
    except Exception as exc:  # any import failure of a plugin is bad input here
        raise UnknownNameError(f"{name}: cannot import {module_name} "
                          f"({type(exc).__name__}: {exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise UnknownNameError(f"{name}: module {module_name} has no {attr}") from None
    return obj


class Registry(Generic[T]):
    """Objects by name: built-ins, entry points of ``group``, and references.

    Parameters
    ----------
    what : str
        What the entries are, for messages ("avoidance law").
    group : str
        Entry-point group that installed packages register under.
    check : callable, optional
        ``check(obj) -> str | None``: a one-line reason when ``obj`` cannot
        serve as an entry (applied to entry points and references; built-ins
        are checked by the tests).
    """

    def __init__(self, what: str, group: str, *,
                 check: Callable[[Any], str | None] | None = None) -> None:
        self.what = what
        self.group = group
        self._check = check
        self._builtin: dict[str, T] = {}
        self._lazy: dict[str, str] = {}  # built-in name -> "package.module:Name", not loaded
        self._plugins: dict[str, Any] | None = None  # entry points, listed on first need
        self._resolved: dict[str, T] = {}

    # -- building ----------------------------------------------------------
    def register(self, name: str, obj: T) -> T:
        """Add a built-in entry; returns ``obj`` (so it can decorate a class)."""
        if is_reference(name):
            raise ValueError(f"a registered name has no ':' ({name!r})")
        self._builtin[name] = obj
        self._lazy.pop(name, None)
        self._resolved.pop(name, None)
        return obj

    def register_lazy(self, name: str, reference: str) -> None:
        """Add a built-in entry by its ``"package.module:Name"`` reference.

        The module is imported when the entry is first looked up (a module that
        registers the entry itself when imported may name it here too).

        >>> reg = Registry("constant", "desim.example-constants")
        >>> reg.register_lazy("pi", "math:pi")
        >>> reg.names(), reg.is_builtin("pi"), reg["pi"]
        (('pi',), True, 3.141592653589793)
        """
        if is_reference(name):
            raise ValueError(f"a registered name has no ':' ({name!r})")
        if not is_reference(reference):
            raise ValueError(f'expected a reference "package.module:Name", got {reference!r}')
        self._lazy[name] = reference
        self._builtin.pop(name, None)
        self._resolved.pop(name, None)

    def _load_builtin(self, name: str) -> T:
        """Import a built-in entry registered by reference and keep it."""
        reference = self._lazy[name]
        obj = import_reference(reference)
        self._builtin[name] = obj
        self._lazy.pop(name, None)
        return obj

    # -- looking up --------------------------------------------------------
    def builtin(self) -> dict[str, T]:
        """The built-in entries, by name (a copy; imports those registered by reference)."""
        for name in list(self._lazy):
            self._load_builtin(name)
        return dict(self._builtin)

    def builtin_names(self) -> tuple[str, ...]:
        """The built-in names, sorted (imports nothing)."""
        return tuple(sorted({*self._builtin, *self._lazy}))

    def names(self) -> tuple[str, ...]:
        """Built-in names, then the entry points' (sorted within each)."""
        builtin = self.builtin_names()
        plugins = sorted(n for n in self._entry_points() if n not in builtin)
        return (*builtin, *plugins)

    def is_builtin(self, name: str) -> bool:
        """True for a name registered by desim itself."""
        return name in self._builtin or name in self._lazy

    def __getitem__(self, name: str) -> T:
        if name in self._builtin:
            return self._builtin[name]
        if name in self._lazy:
            return self._load_builtin(name)
        if name in self._resolved:
            return self._resolved[name]
        if is_reference(name):
            obj = import_reference(name)
        else:
            ep = self._entry_points().get(name)
            if ep is None:
                raise UnknownNameError(f"{name}: expected {self.choices()}")
            try:
                obj = ep.load()
            except Exception as exc:
                raise UnknownNameError(f"{name}: the entry point {ep.value} of {self.group} "
                                  f"does not load ({type(exc).__name__}: {exc})") from None
        global _plugins_loaded
        _plugins_loaded = True
        reason = self._check(obj) if self._check else None
        if reason:
            raise UnknownNameError(f"{name}: not a usable {self.what} ({reason})")
        self._resolved[name] = obj
        return obj

    def get(self, name: str, default: T | None = None) -> T | None:
        """``self[name]``, or ``default`` when it does not resolve."""
        try:
            return self[name]
        except UnknownNameError:
            return default

    def why(self, name: str) -> str:
        """Why ``name`` does not resolve, in a phrase ("" when it does)."""
        try:
            self[name]
        except UnknownNameError as exc:
            return exc.message.partition(": ")[2]
        return ""

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.get(name) is not None

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def choices(self) -> str:
        """The expectation in messages: the names, or a reference."""
        names = self.names()
        if not names:
            return (f'a reference "package.module:Name" (or an entry point of {self.group}; '
                    "none is installed)")
        quoted = ", ".join(f'"{n}"' for n in names)
        return f'one of {quoted} or a reference "package.module:Name"'

    def _entry_points(self) -> dict[str, Any]:
        if self._plugins is None:
            self._plugins = {ep.name: ep for ep in entry_points(group=self.group)}
        return self._plugins

    def __repr__(self) -> str:
        return f"Registry({self.what!r}, {self.group!r}, builtin={list(self.builtin_names())})"


__all__ = ["Registry", "UnknownNameError", "import_reference", "is_reference", "plugins_loaded"]
